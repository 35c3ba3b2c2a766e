"""``splatwear capture run``: a video (or an already prepared dataset folder) → a ``.garment``
in one go: prepare → fit → build, with one progress display and resumable stages.

Prepare (:func:`splatwear.capture.prepare.prepare_capture`: frames, masks, camera poses) writes
a dataset folder inside the work folder; it is skipped when that folder already holds a
complete dataset (``dataset.json``), and skipped altogether when ``source`` is itself a dataset
(our folder, a transforms.json or a COLMAP project). The build's stages resume the same way
(:mod:`splatwear.capture.build`).
"""

from __future__ import annotations

from pathlib import Path

from splatwear.capture.build import build_garment, work_folder
from splatwear.config import Config
from splatwear.errors import InputError, SplatwearError

__all__ = ["run_capture", "is_dataset"]


def is_dataset(path: str | Path) -> bool:
    """Whether ``path`` is a dataset :func:`~splatwear.capture.dataset.load_dataset` reads
    (our folder, a transforms.json or its folder, a COLMAP project)."""
    p = Path(path)
    if p.is_file():
        return p.name == "transforms.json"
    return any((p / name).exists() for name in ("dataset.json", "transforms.json", "sparse", "cameras.txt", "cameras.bin"))


def run_capture(source: str | Path, kind: str, out: str | Path, config: Config | None = None, work: str | Path | None = None,
                **build_options) -> dict:  # fmt: skip
    """Prepare ``source`` unless it is a dataset, then :func:`build_garment` into ``out``;
    returns the build's report (``capture.json``) with the dataset folder used."""
    config = config or Config()
    source = Path(source)
    if not source.exists():
        raise InputError(source, "capture source does not exist")
    out = Path(out)
    work = Path(work) if work is not None else work_folder(out if out.suffix == ".garment" else out.with_name(out.name + ".garment"))
    if is_dataset(source):
        dataset = source
    else:
        dataset = work / "dataset"
        if not (dataset / "dataset.json").is_file():
            try:
                from splatwear.capture.prepare import prepare_capture  # imported only for videos
            except ModuleNotFoundError as exc:
                if exc.name != "splatwear.capture.prepare":
                    raise
                raise SplatwearError(f"{source} is not a dataset and this splatwear cannot prepare videos yet") from None
            dataset = Path(prepare_capture(source, dataset, getattr(config, "prepare", None)))
    report = build_garment(dataset, kind, out, config, work=work, **build_options)
    return {**report, "dataset_folder": str(dataset)}
