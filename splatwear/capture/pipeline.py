"""``splatwear capture run``: a video (or an already prepared dataset folder) → a ``.garment``
in one go: prepare → fit → build, with one progress display and resumable stages.

Prepare (:func:`splatwear.capture.prepare.prepare_capture`: frames, masks, camera poses) writes
a dataset folder inside the work folder; it is skipped when that folder was prepared from the
same bytes of ``source`` with the same settings (its marker's key), and skipped altogether when
``source`` is itself a dataset (our folder, a transforms.json or a COLMAP project). The build's stages resume the same way
(:mod:`splatwear.capture.build`).
"""

from __future__ import annotations

from pathlib import Path

from splatwear.capture.build import build_garment, check_build, work_in
from splatwear.config import Config
from splatwear.errors import InputError, SplatwearError
from splatwear.outputs import read_marker
from splatwear.progress import stage_line

__all__ = ["run_capture", "is_dataset"]


def is_dataset(path: str | Path) -> bool:
    """Whether ``path`` is a dataset :func:`~splatwear.capture.dataset.load_dataset` reads
    (our folder, a transforms.json or its folder, a COLMAP project)."""
    p = Path(path)
    if p.is_file():
        return p.name == "transforms.json"
    return any((p / name).exists() for name in ("dataset.json", "transforms.json", "sparse", "cameras.txt", "cameras.bin"))


def run_capture(source: str | Path, kind: str, out: str | Path, config: Config | None = None, work: str | Path | None = None,
                prepare_options: dict | None = None, until: str | None = None, **build_options) -> dict:  # fmt: skip
    """Prepare ``source`` unless it is a dataset (with ``prepare_options``: the mask and frame
    options of :func:`~splatwear.capture.prepare.prepare_capture`; none: automatic masks), then
    :func:`build_garment` into ``out``; returns the build's report (``capture.json``) with the
    dataset folder used. Everything the build checks up front is checked before the prepare step
    too; the prepared dataset is reused only while its key
    (:func:`~splatwear.capture.prepare.prepare_key`) matches. ``until``: "prepare" stops after
    the prepare step (returning only ``dataset_folder`` and ``skipped``: whether it had nothing
    to do), a build stage is passed on to :func:`build_garment`."""
    config = config or Config()
    source = Path(source)
    if not source.exists():
        raise InputError(source, "capture source does not exist")
    out, work = check_build(kind, out, work, build_options.get("height"), build_options.get("transform"),
                            build_options.get("overwrite", False), [source])  # fmt: skip
    options = {k: v for k, v in (prepare_options or {}).items() if v not in (None, False)}
    if is_dataset(source):
        if options:
            raise SplatwearError(f"{source} is already a prepared dataset: the prepare options ({', '.join(sorted(options))}) "
                                 "apply to a video or a photo folder")  # fmt: skip
        if until == "prepare":
            return {"dataset_folder": str(source), "skipped": True}
        return {**build_garment(source, kind, out, config, work=work, until=until, **build_options), "dataset_folder": str(source)}
    try:
        from splatwear.capture.prepare import prepare_capture, prepare_key  # imported only for videos
    except ModuleNotFoundError as exc:
        if exc.name != "splatwear.capture.prepare":
            raise
        raise SplatwearError(f"{source} is not a dataset and this splatwear cannot prepare videos yet") from None
    dataset = work / "dataset"
    with work_in(work):
        key = prepare_key(source, config.prepare, **{k: v for k, v in options.items() if k != "sam2_config"})
        reused = (read_marker(dataset) or {}).get("key") == key
        if reused:
            stage_line(f"capture run: prepare skipped: {dataset} was prepared from the same video and settings")
        else:
            prepare_capture(source, dataset, config.prepare, overwrite=True, capture=config.capture, report_config=config.report,
                            show_progress=build_options.get("show_progress"), **options)  # fmt: skip
    if until == "prepare":
        return {"dataset_folder": str(dataset), "skipped": reused}
    report = build_garment(dataset, kind, out, config, work=work, inputs=[source], until=until, **build_options)
    return {**report, "dataset_folder": str(dataset)}
