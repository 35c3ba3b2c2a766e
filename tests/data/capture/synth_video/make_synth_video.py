"""Make this folder: a small synthetic handheld phone clip of the sample tee ``pigeons`` on a
mannequin before a plain backdrop (``capture synth --video``), with its truth, for
tests/capture/test_prepare_end_to_end.py. Run from the repository root:

    python tests/data/capture/synth_video/make_synth_video.py

Keeps ``orbit.mp4``, ``video_masks/`` and the video part of ``truth.json``.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

from splatwear.capture.synth import synth_capture
from splatwear.config import SynthCaptureConfig

HERE = Path(__file__).resolve().parent
CONFIG = SynthCaptureConfig(long_side=512, supersample=1, views_per_ring=1, rings=(0.05,), video_frames=32, video_fps=8,
                            video_turns=0.5, backdrop="plain", seed=4)  # fmt: skip


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = synth_capture("pigeons", Path(tmp) / "synth", CONFIG, video=True)
        truth = json.loads((folder / "truth.json").read_text())
        shutil.rmtree(HERE / "video_masks", ignore_errors=True)
        shutil.copytree(folder / "video_masks", HERE / "video_masks")
        shutil.copy(folder / "orbit.mp4", HERE / "orbit.mp4")
        (HERE / "truth.json").write_text(json.dumps({"garment": truth["garment"], "video": truth["video"]}, indent=1))


if __name__ == "__main__":
    main()
