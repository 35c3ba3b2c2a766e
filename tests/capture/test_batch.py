"""``capture batch`` on a local Ray with 2 worker CPUs: three test-sized synthetic captures and
one broken video → three garments done, one failed with its reason, a wardrobe index of three;
a worker killed mid-stage (by its pid) is retried; a second run does no work. The manifest's
checks and the missing-Ray message need no Ray."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest

from splatwear.config import Config, SynthCaptureConfig

NAMES = ("alpha", "bravo", "charlie")
ROWS = [("alpha", "singlet", "alpha", "", ""), ("bravo", "singlet", "bravo", "", "capture_build.seed=1"),
        ("broken.mp4", "tee", "broken", "", ""), ("charlie", "singlet", "charlie", "", "")]  # source,kind,name,height,settings


def _tiny_config() -> Config:
    """Test-sized stages (the capture-batch bench's), fit #1 long enough to be caught running."""
    from splatwear.bench.capture_batch import small_stages

    config = small_stages(Config())
    config.batch.workers, config.batch.thumbnail_size, config.batch.poll_seconds = 2, 48, 0.1
    return config


def _processes_with(marker: str) -> list[int]:
    """The pids (this one left out) whose environment holds ``marker``: what a Ray started with
    it in its environment left running."""
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            try:
                if marker.encode() in (d / "environ").read_bytes():
                    found.append(int(d.name))
            except OSError:
                continue
    return found


def _as_in_a_terminal() -> None:
    """In the child before exec: SIGINT as a terminal's command has it (default). A test run started in
    the background of a non-interactive shell (`cmd &`) inherits SIGINT ignored, and Python keeps an
    ignored SIGINT ignored: the Ctrl-C below would then never arrive."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _gone(marker: str, seconds: float = 15.0) -> list[int]:
    """The processes still holding ``marker`` after waiting up to ``seconds`` for them to end."""
    deadline = time.time() + seconds
    while _processes_with(marker) and time.time() < deadline:
        time.sleep(0.2)
    return _processes_with(marker)


def _tiny_json(path) -> str:
    """The test-sized settings of :func:`_tiny_config` as a --config file."""
    config = _tiny_config()
    keys = {"capture_build": ("fit1_iterations", "template_iterations", "fit2_iterations", "template_vertices", "template_samples",
                              "fit2_spacing", "turntable_size", "template_min_opacity", "world_iterations", "world_yaw_starts",
                              "world_scale_steps", "world_scale_refinements"),
            "fit": ("eval_every",), "batch": ("workers", "thumbnail_size", "poll_seconds")}  # fmt: skip
    path.write_text(json.dumps({section: {k: getattr(getattr(config, section), k) for k in names} for section, names in keys.items()}))
    return str(path)


def _manifest(root, rows, name: str = "catalogue.csv") -> str:
    path = root / name
    path.write_text("source,kind,name,height,settings\n" + "".join(",".join(r) + "\n" for r in rows))
    return str(path)


@pytest.fixture(scope="module")
def catalogue(tmp_path_factory):
    """A folder with three copies of one tiny synthetic capture (the second with its own seed in
    its settings), a broken video and the manifest naming all four."""
    from splatwear.capture.synth import synth_capture

    root = tmp_path_factory.mktemp("catalogue")
    synth = SynthCaptureConfig(long_side=48, views_per_ring=4, rings=(-0.1, 0.2), supersample=1, points=400, seed=1)
    synth_capture("singlet", root / "alpha", synth, show_progress=False)
    for name in NAMES[1:]:
        shutil.copytree(root / "alpha", root / name)
    (root / "broken.mp4").write_bytes(b"\x00\x00\x00\x18ftypmp42" + os.urandom(2000))
    return root, _manifest(root, ROWS)


@pytest.fixture(scope="module")
def first_run(catalogue):
    """The batch in a thread while this one kills the worker running a fit #1 (by the pid in
    its live state file) once: (summary, the killed garment's name, the wardrobe)."""
    pytest.importorskip("ray")
    from splatwear.capture.batch import run_batch

    root, manifest = catalogue
    out = root / "wardrobe"
    box = {}
    marker = f"SPLATWEAR_BATCH_TEST={uuid.uuid4().hex}"
    os.environ["SPLATWEAR_BATCH_TEST"] = marker.partition("=")[2]  # Ray's processes inherit it

    def work():
        try:
            box["summary"] = run_batch(manifest, out, _tiny_config(), show_progress=False)
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            box["error"] = exc

    thread = threading.Thread(target=work)
    thread.start()
    killed = None
    deadline = time.time() + 150
    while thread.is_alive() and killed is None and time.time() < deadline:
        for name in NAMES:
            try:
                live = json.loads((out / ".batch" / f"{name}.json").read_text())
            except (OSError, ValueError):
                continue
            if live["stage"] == "fit1" and live["state"] == "running" and time.time() - live["started"] > 0.5:
                os.kill(live["pid"], signal.SIGKILL)
                killed = name
                break
        time.sleep(0.05)
    thread.join(timeout=300)
    del os.environ["SPLATWEAR_BATCH_TEST"]
    assert not thread.is_alive(), "the batch did not end"
    if "error" in box:
        raise box["error"]
    import ray

    assert not ray.is_initialized() and _gone(marker) == []  # Ray shut down, none of its processes left
    return box["summary"], killed, out


@pytest.mark.slow
def test_batch_captures_three_and_fails_the_broken_one_alone(first_run):
    from splatwear.garment import load_garment
    from splatwear.garment.wardrobe_index import index_garments, read_index

    summary, killed, out = first_run
    by_name = {r["name"]: r for r in summary["garments"]}
    assert (summary["done"], summary["failed"], summary["skipped"]) == (3, 1, 0)
    broken = by_name["broken"]
    assert broken["status"] == "failed" and broken["failed_stage"] == "prepare"
    assert broken["reason"] and "\n" not in broken["reason"] and "broken.mp4" in broken["reason"]
    listed = index_garments(out)
    assert list(listed) == list(NAMES)
    for name in NAMES:
        record = by_name[name]
        assert set(record["stages"]) == {"prepare", "fit1", "world", "template", "fit2", "garment"}
        assert record["stages"]["fit1"]["work_seconds"] > 0 and record["stages"]["prepare"]["skipped"]
        q = record["quality"]
        assert q["psnr_heldout"] > 10.0 and q["vertices"] == len(load_garment(listed[name]).vertices)
        assert 0 < q["chamfer_mm"] < 200 and q["min_angle_deg"] > 0
        assert (out / record["thumbnail"]).is_file()
    assert read_index(out)["state"] == "finished"
    assert (out / "contact_sheet.png").is_file()
    # the per-garment seed reached the stages: bravo's fit differs from alpha's identical data
    assert by_name["bravo"]["quality"]["gaussians"] != by_name["alpha"]["quality"]["gaussians"] or \
        by_name["bravo"]["quality"]["psnr_heldout"] != by_name["alpha"]["quality"]["psnr_heldout"]  # fmt: skip


@pytest.mark.slow
def test_a_killed_worker_is_retried_and_its_garment_finishes(first_run):
    summary, killed, _ = first_run
    assert killed is not None, "no fit #1 was caught running"
    record = next(r for r in summary["garments"] if r["name"] == killed)
    assert record["status"] == "done" and record["stages"]["fit1"]["attempt"] == 2


@pytest.mark.slow
def test_a_second_run_does_no_work(first_run, catalogue, capsys):
    from splatwear.cli import main

    _, _, out = first_run
    _, manifest = catalogue
    before = {n: (out / f"{n}.garment" / "gaussians.ply").stat().st_mtime_ns for n in NAMES}
    config = _tiny_json(out.parent / "tiny.json")
    t0 = time.perf_counter()
    code = main(["capture", "batch", manifest, "--out", str(out), "--config", config])
    seconds = time.perf_counter() - t0
    text = capsys.readouterr().out
    assert code == 1  # the broken video still fails (alone)
    assert "3 skipped" in text and "0 done" in text and "Ray not started" in text
    assert seconds < 15
    assert {n: (out / f"{n}.garment" / "gaussians.ply").stat().st_mtime_ns for n in NAMES} == before
    assert main(["capture", "batch", "--status", str(out)]) == 0
    status = capsys.readouterr().out.splitlines()
    assert "batch finished" in status[0] and "3 skipped" in status[0] and "1 failed" in status[0]
    assert any("broken" in line and "failed" in line for line in status)


@pytest.mark.slow
def test_ctrl_c_stops_cleanly_and_loses_no_finished_garment(first_run, catalogue, tmp_path):
    """Ctrl-C (SIGINT to the command's whole process group, as a terminal sends it) while a new
    garment's fit #1 runs in a copy of the finished wardrobe: exit 130, the new garment recorded
    as interrupted, the three finished ones still there and listed, no Ray process left."""
    from splatwear.garment import load_garment
    from splatwear.garment.wardrobe_index import index_garments, read_index

    _, _, finished = first_run
    root, _ = catalogue
    out = tmp_path / "wardrobe"
    shutil.copytree(finished, out)
    # delta's fit #1 runs 100× the test's iterations (minutes), a wide window to be caught running in
    rows = [(str(root / source), *rest) for source, *rest in ROWS] + [(str(root / "alpha"), "singlet", "delta", "", "capture_build.seed=2;capture_build.fit1_iterations=6000")]
    manifest = _manifest(tmp_path, rows, "more.csv")
    marker = uuid.uuid4().hex
    env = {**os.environ, "SPLATWEAR_BATCH_TEST": marker}
    command = [sys.executable, "-m", "splatwear", "capture", "batch", manifest, "--out", str(out),
               "--config", _tiny_json(tmp_path / "tiny.json")]  # fmt: skip
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                               preexec_fn=_as_in_a_terminal)
    deadline = time.time() + 120
    while time.time() < deadline and process.poll() is None:
        live = {}
        try:
            live = json.loads((out / ".batch" / "delta.json").read_text())
        except (OSError, ValueError):
            pass
        if live.get("stage") == "fit1" and live.get("state") == "running":
            break
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert _gone(f"SPLATWEAR_BATCH_TEST={marker}") == []
    records = {r["name"]: r for r in read_index(out)["garments"]}
    assert read_index(out)["state"] == "interrupted" and records["delta"]["status"] == "interrupted"
    assert list(index_garments(out)) == list(NAMES)
    for name in NAMES:
        load_garment(out / f"{name}.garment")


@pytest.mark.slow
def test_view_and_demo_read_the_wardrobe_index(first_run):
    from splatwear.cli.view import wardrobe_items

    _, _, out = first_run
    (out / "stray.garment").mkdir(exist_ok=True)  # not in the index: not offered
    items = wardrobe_items("cpu", [out])
    assert [n for n in items if items[n].endswith(".garment")] == list(NAMES)


def test_the_manifest_is_checked_before_any_work(tmp_path):
    from splatwear.capture.batch import job_config, read_manifest
    from splatwear.errors import SplatwearError

    (tmp_path / "a").mkdir()
    good = tmp_path / "m.csv"
    good.write_text("source,kind,name,height,settings\na,tee,one,1.2,fit.iterations=5; capture_build.seed=3\nmissing.mp4,vest,two,,\n")
    jobs = read_manifest(good)
    assert [j.name for j in jobs] == ["one", "two"] and jobs[0].source == (tmp_path / "a").absolute()
    mine = job_config(Config(), jobs[0])
    assert jobs[0].height == 1.2 and (mine.fit.iterations, mine.capture_build.seed) == (5, 3)
    assert job_config(Config(), jobs[1]).fit.iterations == Config().fit.iterations
    toml = tmp_path / "m.toml"
    toml.write_text('[[garment]]\nsource = "a"\nkind = "tee"\nname = "one"\ntransform = [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n'
                    '[garment.settings.fit]\niterations = 7\n')  # fmt: skip
    (job,) = read_manifest(toml)
    assert job.transform[3] == [0.0, 0.0, 0.0, 1.0] and job_config(Config(), job).fit.iterations == 7
    bad_rows = {
        "source,kind\na,tee\n": "header",
        "source,kind,name\na,dress,x\n": "kind",
        "source,kind,name\na,tee,x\na,tee,x\n": "twice",
        "source,kind,name\na,tee,../x\n": "name",
        "source,kind,name,height\na,tee,x,9\n": "height",
        "source,kind,name,settings\na,tee,x,fit.nonsense=1\n": "unknown field",
        "source,kind,name,colour\na,tee,x,red\n": "unknown column",
    }
    for text, word in bad_rows.items():
        good.write_text(text)
        with pytest.raises(SplatwearError, match=word):
            read_manifest(good)


def test_without_ray_the_command_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    import sys

    from splatwear.cli import main

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray → ImportError
    (tmp_path / "m.csv").write_text("source,kind,name\na,tee,one\n")
    assert main(["capture", "batch", str(tmp_path / "m.csv"), "--out", str(tmp_path / "w")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'splatwear[batch]'" in err[0]
    assert not (tmp_path / "w").exists()


def test_an_unrelated_folder_is_not_taken_for_a_wardrobe(tmp_path):
    pytest.importorskip("ray")
    from splatwear.capture.batch import run_batch
    from splatwear.errors import SplatwearError

    (tmp_path / "a").mkdir()
    (tmp_path / "m.csv").write_text("source,kind,name\na,tee,one\n")
    mine = tmp_path / "photos"
    mine.mkdir()
    (mine / "holiday.jpg").write_bytes(b"x")
    with pytest.raises(SplatwearError, match="not a wardrobe"):
        run_batch(tmp_path / "m.csv", mine, Config())
    assert sorted(p.name for p in mine.iterdir()) == ["holiday.jpg"]
