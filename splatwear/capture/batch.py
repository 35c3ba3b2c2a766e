"""``splatwear capture batch``: a manifest of garments → a wardrobe folder, each garment a chain
of Ray tasks (docs/batch.md).

Each garment's stages (:data:`STAGES`: prepare → fit #1 → align → template → fit #2 →
cleanup) are one Ray task each, chained by their results, so Ray schedules, places and retries
them (``max_retries``: a task whose worker died runs again; a stage's own error is not retried:
the same inputs fail the same way). A task runs one stage through
:func:`~splatwear.capture.pipeline.run_capture` with ``until``, so the stages' own keys make a
run again skip what is done. The driver (this process) only waits: it records each garment
(status, stage times, quality numbers) in the wardrobe's ``wardrobe.json``
(:mod:`splatwear.garment.wardrobe_index`) as soon as it ends. Each running task writes its
state (stage, pid, host, attempt) into ``WARDROBE/.batch/NAME.json``, which
``capture batch --status`` reads from another shell.
"""

from __future__ import annotations

import copy
import csv
import json
import logging
import os
import socket
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from splatwear.capture.build import STAGES as BUILD_STAGES
from splatwear.config import Config
from splatwear.errors import InputError, SplatwearError
from splatwear.garment.wardrobe_index import FINISHED, read_index, write_contact_sheet, write_index
from splatwear.outputs import atomic_file, check_not_input, files_digest, is_ours, mark, settings_digest
from splatwear.progress import progress_bar, stage_line

__all__ = ["STAGES", "Job", "read_manifest", "run_batch", "run_stage", "batch_status", "import_ray", "start_ray", "RAY_MISSING"]

STAGES = ("prepare", *BUILD_STAGES)
LABELS = {"prepare": "prepare", "fit1": "fit #1", "world": "align", "template": "template", "fit2": "fit #2", "garment": "cleanup"}
FIT_STAGES = ("fit1", "fit2")  # the stages that ask for a GPU where the cluster has one
COLUMNS = ("source", "kind", "name", "height", "transform", "settings")
LIVE = ".batch"  # WARDROBE/.batch/NAME.json: the state of a garment's running task
RAY_MISSING = "capture batch runs on Ray, which is not installed: pip install 'splatwear[batch]'"


@dataclass
class Job:
    """One manifest row: the garment ``name`` of ``kind`` captured from ``source`` (absolute),
    placed by ``height`` (m) or ``transform`` (4×4), with ``settings`` ({section: {field: value}},
    a TOML row's) and ``overrides`` (``section.field=value`` strings, a CSV row's) over the
    command's configuration."""

    name: str
    kind: str
    source: Path
    height: float | None = None
    transform: list | None = None
    settings: dict = field(default_factory=dict)
    overrides: list = field(default_factory=list)
    where: str = ""  # "MANIFEST: row N", for messages


def import_ray():
    """The ``ray`` module, or a :class:`SplatwearError` telling how to install it."""
    try:
        import ray
    except ImportError:
        raise SplatwearError(RAY_MISSING) from None
    return ray


# --- the manifest ---------------------------------------------------------------------------


def _transform(value, where: str) -> list | None:
    """16 numbers (a string of them, a flat list or 4 rows) → a 4×4 list, checked."""
    from splatwear.capture.world import Similarity

    if value in (None, ""):
        return None
    try:
        flat = [float(x) for x in value.replace(",", " ").split()] if isinstance(value, str) else [
            float(x) for row in value for x in (row if isinstance(row, list) else [row])]  # fmt: skip
    except (TypeError, ValueError):
        raise SplatwearError(f"{where}: transform: cannot read 16 numbers from {value!r}") from None
    if len(flat) != 16:
        raise SplatwearError(f"{where}: transform needs 16 numbers (a 4×4 matrix, row-major), got {len(flat)}")
    matrix = [flat[i : i + 4] for i in range(0, 16, 4)]
    Similarity.from_matrix(matrix)
    return matrix


def _rows(path: Path) -> list[tuple[str, dict]]:
    """(where, raw row) of every garment in the CSV or TOML manifest ``path``."""
    if path.suffix.lower() == ".toml":
        import tomllib

        try:
            doc = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise InputError(path, f"cannot parse the manifest: {exc}") from None
        tables = doc.get("garment")
        if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
            raise InputError(path, "a TOML manifest lists its garments as [[garment]] tables")
        return [(f"{path}: garment {i + 1}", t) for i, t in enumerate(tables)]
    if path.suffix.lower() != ".csv":
        raise InputError(path, "a manifest is a .csv or a .toml file")
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in reader.fieldnames or []]
        if not {"source", "kind", "name"} <= set(header):
            raise InputError(path, f"the first line must be the header source,kind,name (optional: height,transform,settings), got {','.join(header)!r}")
        rows = []
        for row in reader:
            row = {k.strip(): (v or "").strip() for k, v in row.items() if k is not None}
            if any(row.values()):
                rows.append((f"{path}: row {reader.line_num}", {k: v for k, v in row.items() if v != ""}))
        return rows


def read_manifest(path: str | Path) -> list[Job]:
    """The garments of the manifest ``path`` (docs/batch.md): every row checked (columns, kind,
    a unique file-safe name, height or transform, settings known to :class:`Config`) before any
    work. Sources are relative to the manifest's folder; a missing one fails its garment alone."""
    from splatwear.capture.build import check_placement
    from splatwear.capture.template import TEMPLATE_KINDS

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "manifest does not exist")
    jobs, names = [], set()
    for where, row in _rows(path):
        unknown = sorted(set(row) - set(COLUMNS))
        if unknown:
            raise SplatwearError(f"{where}: unknown column(s) {', '.join(unknown)} (known: {', '.join(COLUMNS)})")
        missing = [c for c in ("source", "kind", "name") if not row.get(c)]
        if missing:
            raise SplatwearError(f"{where}: {', '.join(missing)} missing")
        name, kind = str(row["name"]), str(row["kind"])
        if name.startswith(".") or any(not (c.isalnum() or c in "-_.") for c in name):
            raise SplatwearError(f"{where}: name {name!r}: use letters, digits, '-', '_' and '.' (not first)")
        if name in names:
            raise SplatwearError(f"{where}: the name {name!r} is used twice")
        if kind not in TEMPLATE_KINDS:
            raise SplatwearError(f"{where}: kind must be one of {', '.join(TEMPLATE_KINDS)}, got {kind!r}")
        try:
            height = None if row.get("height") in (None, "") else float(row["height"])
        except ValueError:
            raise SplatwearError(f"{where}: height must be a number of metres, got {row['height']!r}") from None
        transform = _transform(row.get("transform"), where)
        try:
            check_placement(height, transform)
        except SplatwearError as exc:
            raise SplatwearError(f"{where}: {exc}") from None
        settings = row.get("settings") or {}
        overrides = [part.strip() for part in settings.split(";") if part.strip()] if isinstance(settings, str) else []
        if not isinstance(settings, (dict, str)):
            raise SplatwearError(f"{where}: settings must be a table {{section: {{field: value}}}}")
        job = Job(name, kind, (path.parent / str(row["source"])).absolute(), height, transform,
                  settings if isinstance(settings, dict) else {}, overrides, where)  # fmt: skip
        job_config(Config(), job)  # unknown names and bad types refused here
        names.add(name)
        jobs.append(job)
    if not jobs:
        raise InputError(path, "the manifest lists no garments")
    return jobs


def job_config(config: Config, job: Job) -> Config:
    """The command's configuration with the row's own settings over it."""
    try:
        return copy.deepcopy(config).update(job.settings, source="settings").override(job.overrides)
    except SplatwearError as exc:
        raise SplatwearError(f"{job.where}: {exc}") from None


def job_key(job: Job, config: Config) -> str:
    """What a finished garment was made from: its source's bytes, kind, placement and every
    setting but the batch's own (a garment whose key still matches is skipped)."""
    settings = {k: v for k, v in job_config(config, job).to_dict().items() if k != "batch"}
    return settings_digest("capture batch", files_digest([job.source]), job.kind, job.height, job.transform, settings)


# --- one stage, in a Ray worker -------------------------------------------------------------


def _write_live(path: Path, state: dict) -> None:
    with atomic_file(path) as tmp:
        tmp.write_text(json.dumps(state))


def _read_json(path: Path) -> dict | None:
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    line = text[0] if text else ""
    return line if isinstance(exc, SplatwearError) else f"{type(exc).__name__}: {line}"


def _garment_summary(job: Job, report: dict, config: Config, wardrobe: Path) -> dict:
    """The quality numbers of a finished garment (Chamfer to ``truth_mesh.npz`` where the source
    folder has one) and its thumbnail, written into the wardrobe."""
    from splatwear.garment.wardrobe_index import thumbnail, write_thumbnail

    mesh = report["mesh"]
    quality = {"psnr_heldout": report.get("psnr_heldout"), "vertices": mesh["vertices"], "triangles": mesh["triangles"],
               "min_angle_deg": mesh["min_angle_deg"], "gaussians": report["gaussians"]}  # fmt: skip
    truth = job.source / "truth_mesh.npz"
    if truth.is_file():
        import numpy as np

        from splatwear.capture import chamfer_mm
        from splatwear.garment import load_garment

        garment = load_garment(report["garment"])
        with np.load(truth) as m:
            scored = chamfer_mm(garment.vertices.double().numpy(), garment.triangles.numpy(), m["vertices"].astype(np.float64), m["triangles"])
        quality["chamfer_mm"] = scored["chamfer_mm"]
    image = thumbnail(report["garment"], config.batch.thumbnail_size)
    return {"quality": quality, "thumbnail": write_thumbnail(wardrobe, job.name, image), "warnings": report.get("warnings", [])}


def run_stage(job: Job, stage: str, config: Config, wardrobe: str, run: str, device: str, previous: dict | None) -> dict:
    """Run ``stage`` of ``job`` (the body of one Ray task; ``previous``: the result of the stage
    before, whose failure is passed on without work). Returns ``status`` (ok / failed with a
    one-line ``reason``), ``seconds`` (wall, in the task), ``work_seconds`` (the stage's own
    time), ``skipped`` (done before with the same inputs), ``attempt`` (1 + the times this run's
    task died in it) and, after the last stage, the garment's quality numbers."""
    if previous is not None and previous["status"] != "ok":
        return previous
    from splatwear.capture.pipeline import run_capture

    wardrobe_dir = Path(wardrobe)
    live = wardrobe_dir / LIVE / f"{job.name}.json"
    before = _read_json(live) or {}
    same = before.get("run") == run and before.get("stage") == stage and before.get("state") == "running"
    attempt = int(before.get("attempt", 1)) + 1 if same else 1
    state = {"run": run, "stage": stage, "state": "running", "pid": os.getpid(), "host": socket.gethostname(), "attempt": attempt,
             "started": time.time()}  # fmt: skip
    _write_live(live, state)
    import torch

    torch.set_num_threads(max(1, config.batch.stage_cpus))
    t0 = time.perf_counter()
    result = {"status": "ok", "stage": stage, "attempt": attempt, "host": state["host"]}
    try:
        report = run_capture(job.source, job.kind, wardrobe_dir / f"{job.name}.garment", config, name=job.name, height=job.height,
                             transform=job.transform, overwrite=True, show_progress=False, device=device,
                             until=None if stage == "garment" else stage)  # fmt: skip
        if stage == "prepare":
            result["skipped"] = report["skipped"]
        elif stage == "garment":
            result.update(_garment_summary(job, report, config, wardrobe_dir))
            result["work_seconds"] = 60 * (report["minutes"] - sum(float(s.get("stage_minutes", 0)) for s in report["stages"].values()))
        else:
            record = report["stages"][stage]
            result["skipped"] = bool(record.get("skipped"))
            result["work_seconds"] = 0.0 if result["skipped"] else 60 * float(record.get("stage_minutes", 0.0))
    except Exception as exc:  # noqa: BLE001 - a broken video or a bug deep in a stage fails this garment alone
        result.update(status="failed", reason=_one_line(exc))
    result["seconds"] = time.perf_counter() - t0
    _write_live(live, {**state, "state": "done" if result["status"] == "ok" else "failed", "seconds": result["seconds"]})
    return result


# --- the driver -----------------------------------------------------------------------------


def _check_wardrobe(out: Path, jobs: list[Job], manifest: Path) -> None:
    """A new or empty folder, or one an earlier batch made (resumed); never a source's folder."""
    if out.exists() and not out.is_dir():
        raise SplatwearError(f"--out {out} is a file: give a folder")
    check_not_input(out, [manifest, *(j.source for j in jobs)])
    if out.is_dir() and any(out.iterdir()) and not is_ours(out, "wardrobe"):
        raise SplatwearError(f"--out {out} is not empty and not a wardrobe made by capture batch: choose a new or empty folder")


def _ray_reason(exc, stage: str, config: Config) -> str:
    """One line for a task that Ray could not finish (its worker or node lost past the retries)."""
    ray = import_ray()
    if isinstance(exc, ray.exceptions.TaskCancelledError):
        return f"{LABELS[stage]}: cancelled"
    if isinstance(exc, (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError, ray.exceptions.LocalRayletDiedError)):
        return f"{LABELS[stage]}: the worker died {config.batch.max_retries + 1} times ({type(exc).__name__})"
    cause = getattr(exc, "cause", None)
    return f"{LABELS[stage]}: {_one_line(cause if cause is not None else exc)}"


class _Display:
    """Progress: a bar per running garment and one overall on a terminal, a line per stage
    otherwise (see :mod:`splatwear.progress`), nothing when ``show`` is False."""

    def __init__(self, total: int, show: bool | None):
        self.lines = show is None and not sys.stderr.isatty()
        self.show = False if self.lines else show
        self.bars: dict[str, tuple] = {}  # name → (its progress_bar context, the bar)
        self.labels: dict[str, str] = {}  # name → the stage its bar shows
        self._overall = progress_bar(total, "capture batch", enabled=self.show)
        self.overall = self._overall.__enter__()

    def running(self, name: str, stage: str, attempt: int) -> None:
        if name not in self.bars and not self.lines:
            context = progress_bar(len(STAGES), name, initial=STAGES.index(stage), enabled=self.show)
            self.bars[name] = (context, context.__enter__())
        label = LABELS[stage] + (f" (attempt {attempt})" if attempt > 1 else "")
        if name in self.bars and self.labels.get(name) != label:
            self.labels[name] = label
            self.bars[name][1].set_postfix_str(label)

    def stage_done(self, name: str, result: dict) -> None:
        if name in self.bars:
            self.bars[name][1].update(1)
        if self.lines:
            what = "skipped (done before, or nothing to do)" if result.get("skipped") else f"done in {result['seconds']:.0f} s"
            if result["status"] != "ok":
                what = f"failed: {result['reason']}"
            stage_line(f"capture batch: {name}: {LABELS[result['stage']]} {what}")

    def finished(self, record: dict) -> None:
        if record["name"] in self.bars:
            context, _ = self.bars.pop(record["name"])
            context.__exit__(None, None, None)
        self.overall.update(1)
        if self.lines:
            reason = f": {record['reason']}" if record.get("reason") else ""
            stage_line(f"capture batch: {record['name']} {record['status']}{reason}")

    def close(self) -> None:
        for context, _ in self.bars.values():
            context.__exit__(None, None, None)
        self._overall.__exit__(None, None, None)


class _Garment:
    """The driver's view of one garment's chain of tasks."""

    def __init__(self, job: Job, refs: list, record: dict):
        self.job, self.refs, self.record, self.index = job, refs, record, 0

    @property
    def current(self):
        return self.refs[self.index]


def start_ray(ray, address: str | None, workers: int) -> dict:
    """``ray.init``: a new local Ray of ``workers`` CPUs, or the cluster at ``address``; Ray's own
    log lines reach the terminal only with ``--verbose``."""
    from splatwear.console import quiet_native_output, verbose

    t0 = time.perf_counter()
    local = address in (None, "local")
    options = dict(include_dashboard=False, log_to_driver=verbose(), logging_level=logging.INFO if verbose() else logging.ERROR)
    if local:
        options.update(num_cpus=workers, object_store_memory=100 * 2**20)
    try:
        with quiet_native_output():  # Ray's processes inherit the silenced descriptor for good
            ray.init(address="local" if local else address, **options)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise SplatwearError(f"cannot start or reach Ray at {address or 'this machine'}: {_one_line(exc)}") from None
    resources = ray.cluster_resources()
    return {"address": "local" if local else address, "cpus": resources.get("CPU", 0), "gpus": resources.get("GPU", 0),
            "init_seconds": time.perf_counter() - t0}  # fmt: skip


def _index(out: Path, state: str, records: dict, driver: dict, started: float, ray_info: dict | None) -> None:
    write_index(out, {"state": state, "driver": driver, "ray": ray_info, "started": started, "updated": time.time(),
                      "garments": list(records.values())})  # fmt: skip


def run_batch(manifest: str | Path, out: str | Path, config: Config | None = None, address: str | None = None,
              workers: int | None = None, show_progress: bool | None = None, retry_failed: bool = False) -> dict:  # fmt: skip
    """Capture every garment of ``manifest`` into the wardrobe ``out`` (see the module
    docstring); ``address``: a Ray cluster ("auto", HOST:PORT) instead of a new local Ray of
    ``workers`` CPUs (default ``batch.workers``, 0: all cores). Garments finished before with the
    same key are skipped without starting Ray, and so are ones that failed with the same key in
    a stage's own error unless ``retry_failed`` (a lost worker's failure is always retried). Returns the summary: counts per status, the
    records, seconds, Ray's resources. Ctrl-C cancels the running tasks, records what finished
    and re-raises."""
    config = config or Config()
    ray = import_ray()
    manifest = Path(manifest)
    jobs = read_manifest(manifest)
    out = Path(out)
    _check_wardrobe(out, jobs, manifest)
    t0, started = time.perf_counter(), time.time()
    out.mkdir(parents=True, exist_ok=True)
    if not is_ours(out, "wardrobe"):
        mark(out, "wardrobe")
    earlier = {r["name"]: r for r in (read_index(out) or {"garments": []})["garments"]}
    records = dict(earlier)
    todo = []
    for job in jobs:
        base = {"name": job.name, "kind": job.kind, "source": str(job.source), "garment": f"{job.name}.garment"}
        if not job.source.exists():
            records[job.name] = {**base, "status": "failed", "failed_stage": "prepare", "reason": f"{job.source}: capture source does not exist"}
            continue
        key = job_key(job, config)
        before = earlier.get(job.name, {})
        same = before.get("key") == key
        if same and before.get("status") in FINISHED and is_ours(out / base["garment"], "garment"):
            records[job.name] = {**before, "status": "skipped"}
        elif same and before.get("status") == "failed" and not before.get("transient") and not retry_failed:
            records[job.name] = before  # the same inputs would fail the same way
        else:
            previous = {"previous": before.get("previous", before)} if before.get("status") in FINISHED or "previous" in before else {}
            records[job.name] = {**base, "key": key, "status": "queued", "stages": {}, **previous}
            todo.append(job)
    run = uuid.uuid4().hex
    driver = {"pid": os.getpid(), "host": socket.gethostname(), "run": run, "manifest": str(manifest.absolute())}
    ray_info = None
    if todo:
        ray_info = start_ray(ray, address, workers or config.batch.workers or os.cpu_count() or 1)
        try:
            _run_jobs(ray, todo, records, out, config, driver, started, ray_info, show_progress)
        finally:
            ray.shutdown()
    _index(out, "finished", records, driver, started, ray_info)
    write_contact_sheet(out, [records[j.name] for j in jobs], config.batch.thumbnail_size, config.batch.contact_columns)
    listed = [records[j.name] for j in jobs]
    counts = {s: sum(r["status"] == s for r in listed) for s in ("done", "skipped", "failed")}
    return {"wardrobe": str(out), **counts, "garments": listed, "seconds": time.perf_counter() - t0, "ray": ray_info}


def _run_jobs(ray, todo: list[Job], records: dict, out: Path, config: Config, driver: dict, started: float, ray_info: dict,
              show_progress: bool | None) -> None:  # fmt: skip
    """Submit every garment's chain of stage tasks and follow them until all ended."""
    gpu = ray_info["gpus"] > 0 and config.batch.fit_gpus > 0
    task = ray.remote(run_stage)
    garments: dict = {}
    for job in todo:
        job_cfg = ray.put(job_config(config, job))
        previous, refs = None, []
        for stage in STAGES:
            on_gpu = gpu and stage in FIT_STAGES
            previous = task.options(num_cpus=config.batch.stage_cpus, num_gpus=config.batch.fit_gpus if on_gpu else 0,
                                    max_retries=config.batch.max_retries, retry_exceptions=False, name=f"{job.name}/{stage}").remote(
                job, stage, job_cfg, str(out), driver["run"], "cuda" if on_gpu else "cpu", previous)  # fmt: skip
            refs.append(previous)
        garments[job.name] = _Garment(job, refs, records[job.name])
    _index(out, "running", records, driver, started, ray_info)
    display = _Display(len(todo), show_progress)
    try:
        while garments:
            by_ref = {g.current: g for g in garments.values()}
            ready, _ = ray.wait(list(by_ref), num_returns=len(by_ref), timeout=config.batch.poll_seconds)
            for ref in ready:
                g = by_ref[ref]
                stage = STAGES[g.index]
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    result = {"status": "failed", "stage": stage, "reason": _ray_reason(exc, stage, config), "seconds": 0.0,
                              "transient": True}  # fmt: skip
                display.stage_done(g.job.name, result)
                if _record_stage(g, result):
                    if g.record["status"] == "done" and not (out / g.record["garment"]).is_dir():
                        g.record.update(status="failed", failed_stage="garment", transient=True,
                                        reason=f"written on {result.get('host')}, but {out / g.record['garment']} is not there: "
                                               "on a cluster the wardrobe must be shared storage")  # fmt: skip
                    del garments[g.job.name]
                    display.finished(g.record)
                    _index(out, "running", records, driver, started, ray_info)
            for g in garments.values():
                live = _read_json(out / LIVE / f"{g.job.name}.json") or {}
                if live.get("run") == driver["run"] and live.get("state") == "running" and live.get("stage") == STAGES[g.index]:
                    g.record["status"] = "running"
                    display.running(g.job.name, live["stage"], int(live.get("attempt", 1)))
    except KeyboardInterrupt:
        _interrupt(ray, garments, records, out, driver, started, ray_info)
        raise
    finally:
        display.close()


def _record_stage(g: _Garment, result: dict) -> bool:
    """Fold a stage's ``result`` into the garment's record; whether the garment has ended."""
    stage, record = STAGES[g.index], g.record
    record["stages"][stage] = {k: result[k] for k in ("seconds", "work_seconds", "skipped", "attempt", "host") if k in result}
    if result["status"] != "ok":
        record.update(status="failed", failed_stage=stage, reason=result["reason"], transient=result.get("transient", False))
        return True
    g.index += 1
    if g.index < len(STAGES):
        return False
    record.update(status="done", quality=result["quality"], thumbnail=result["thumbnail"], warnings=result["warnings"],
                  finished=time.time())  # fmt: skip
    record.pop("previous", None)
    return True


def _interrupt(ray, garments: dict, records: dict, out: Path, driver: dict, started: float, ray_info: dict) -> None:
    """Ctrl-C: cancel every unfinished task (a running one gets KeyboardInterrupt, so a garment
    being published is either all there or not at all), record them as interrupted."""
    refs = [ref for g in garments.values() for ref in g.refs[g.index :]]
    for ref in refs:
        ray.cancel(ref)
    ray.wait(refs, num_returns=len(refs), timeout=10.0)
    for g in garments.values():
        g.record.update(status="interrupted", failed_stage=STAGES[g.index], reason=f"interrupted in {LABELS[STAGES[g.index]]}")
    _index(out, "interrupted", records, driver, started, ray_info)
    done = sum(r["status"] == "done" for r in records.values())
    stage_line(f"capture batch: interrupted: {done} garment(s) done, {len(garments)} not finished; run the same command again to resume")


# --- --status -------------------------------------------------------------------------------


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def batch_status(folder: str | Path) -> list[str]:
    """Lines describing the batch of the wardrobe ``folder``: its state (running, with the
    driver's pid; finished; interrupted; stopped without finishing), then one line per garment
    (status, the running stage and since when, the reason of a failure)."""
    folder = Path(folder)
    doc = read_index(folder)
    if doc is None:
        raise SplatwearError(f"--status {folder}: no wardrobe.json in it (not a capture batch wardrobe)")
    driver = doc.get("driver") or {}
    state = doc.get("state", "?")
    if state == "running" and driver.get("host") == socket.gethostname() and not _alive(int(driver.get("pid", 0))):
        state = "stopped without finishing (its process is gone): run it again to resume"
    elif state == "running":
        state = f"running (pid {driver.get('pid')} on {driver.get('host')})"
    counts = {}
    for r in doc["garments"]:
        counts[r.get("status")] = counts.get(r.get("status"), 0) + 1
    lines = [f"{folder}: batch {state}; " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))]
    width = max(len(str(r["name"])) for r in doc["garments"]) if doc["garments"] else 4
    for r in doc["garments"]:
        detail = ""
        if r.get("status") == "running":
            live = _read_json(folder / LIVE / f"{r['name']}.json") or {}
            since = time.time() - float(live.get("started", time.time()))
            attempt = f", attempt {live['attempt']}" if live.get("attempt", 1) > 1 else ""
            detail = f"{LABELS.get(live.get('stage'), live.get('stage'))} for {since:.0f} s on {live.get('host')}{attempt}"
        elif r.get("status") in FINISHED and r.get("quality"):
            q = r["quality"]
            chamfer = f", Chamfer {q['chamfer_mm']:.1f} mm" if q.get("chamfer_mm") is not None else ""
            seconds = sum(s.get("seconds", 0.0) for s in r.get("stages", {}).values())
            detail = f"PSNR {q['psnr_heldout']:.2f} dB{chamfer}, {q['vertices']} vertices, min angle {q['min_angle_deg']:.1f}°, {seconds:.0f} s"
        elif r.get("reason"):
            detail = r["reason"]
        lines.append(f"  {r['name']:<{width}}  {r.get('status', '?'):<11} {detail}".rstrip())
    return lines
