"""Make the two small synthetic handheld phone clips the capture tests read (``capture synth
--video``), each with its truth: ``synth_video/`` — the sample tee ``pigeons`` on a mannequin
before a plain backdrop (32 frames, 288×512, half an orbit; tests/capture/test_prepare_end_to_end.py
and test_prepare_sam2.py) — and ``synth_room/`` — the black tee ``bad_books`` in a lived-in room
(40 frames, 288×512, half an orbit; the automatic-mask test). Run from the repository root:

    python tests/data/capture/make_synth_clips.py

Each folder keeps ``orbit.mp4``, ``video_masks/`` and the video part of ``truth.json``.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

from splatwear.capture.synth import synth_capture
from splatwear.config import SynthCaptureConfig

HERE = Path(__file__).resolve().parent
CLIPS = {  # folder: (garment, config)
    "synth_video": ("pigeons", SynthCaptureConfig(long_side=512, supersample=1, views_per_ring=1, rings=(0.05,), video_frames=32,
                                                  video_fps=8, video_render_long_side=512, video_long_side=512, video_turns=0.5,
                                                  backdrop="plain", seed=4)),
    "synth_room": ("bad_books", SynthCaptureConfig(long_side=256, views_per_ring=1, rings=(0.05,), video_frames=40, video_fps=8,
                                                   video_render_long_side=512, video_long_side=512, video_turns=0.5,
                                                   backdrop="room", seed=4)),
}  # fmt: skip


def main() -> None:
    for name, (garment, config) in CLIPS.items():
        target = HERE / name
        with tempfile.TemporaryDirectory() as tmp:
            folder = synth_capture(garment, Path(tmp) / "synth", config, video=True)
            truth = json.loads((folder / "truth.json").read_text())
            shutil.rmtree(target / "video_masks", ignore_errors=True)
            shutil.copytree(folder / "video_masks", target / "video_masks")
            shutil.copy(folder / "orbit.mp4", target / "orbit.mp4")
            (target / "truth.json").write_text(json.dumps({"garment": truth["garment"], "video": truth["video"]}, indent=1))


if __name__ == "__main__":
    main()
