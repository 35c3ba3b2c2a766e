"""The output rule (splatwear.outputs): outputs checked before any work, existing ones refused
unless overwrite, overwrite never deleting what splatwear did not make, atomic replacement."""

from __future__ import annotations

import json
import os
import stat

import pytest

from splatwear.errors import SplatwearError
from splatwear.outputs import (
    atomic_file,
    check_output_file,
    check_output_folder,
    discard_temp,
    files_digest,
    is_ours,
    mark,
    remove_ours,
    replace_folder,
    temp_folder,
)


def _user_folder(path):
    path.mkdir(parents=True)
    (path / "holiday.jpg").write_bytes(b"mine")
    return path


def _our_folder(path, what="dataset"):
    path.mkdir(parents=True)
    (path / "data.txt").write_text("old")
    mark(path, what)
    return path


def test_an_existing_folder_needs_overwrite_and_our_marker(tmp_path):
    user = _user_folder(tmp_path / "photos")
    with pytest.raises(SplatwearError, match="pass --overwrite"):
        check_output_folder(user, "dataset")
    with pytest.raises(SplatwearError, match="not made by splatwear"):
        check_output_folder(user, "dataset", overwrite=True)
    ours = _our_folder(tmp_path / "ds")
    assert check_output_folder(ours, "dataset", overwrite=True) == ours
    with pytest.raises(SplatwearError, match="holds a splatwear dataset, not a garment"):
        check_output_folder(ours, "garment", overwrite=True)
    (tmp_path / "empty").mkdir()
    check_output_folder(tmp_path / "empty", "dataset")  # empty: nothing to lose
    (tmp_path / "file").write_text("x")
    with pytest.raises(SplatwearError, match="is a file"):
        check_output_folder(tmp_path / "file", "dataset", overwrite=True)


def test_an_output_never_is_or_contains_an_input(tmp_path, monkeypatch):
    source = _our_folder(tmp_path / "a" / "src")  # even a folder of ours
    for out in (source, tmp_path / "a", tmp_path):
        with pytest.raises(SplatwearError, match="is the input|contains the input"):
            check_output_folder(out, "dataset", overwrite=True, inputs=[source])
    monkeypatch.chdir(tmp_path / "a")
    with pytest.raises(SplatwearError, match="contains the input"):
        check_output_folder(".", "dataset", overwrite=True, inputs=["src"])
    inside = _our_folder(source / "sub")
    check_output_folder(source / "new", "dataset", inputs=[source])  # a new folder inside an input is fine
    with pytest.raises(SplatwearError, match="lies inside the input"):
        check_output_folder(inside, "dataset", overwrite=True, inputs=[source])  # replacing one is not
    with pytest.raises(SplatwearError, match="is the input"):
        check_output_file(tmp_path / "clip.bvh", overwrite=True, inputs=[tmp_path / "clip.bvh"])


def test_files_need_overwrite_and_stay_files(tmp_path):
    (tmp_path / "x.png").write_bytes(b"old")
    with pytest.raises(SplatwearError, match="exists: pass --overwrite"):
        check_output_file(tmp_path / "x.png")
    assert check_output_file(tmp_path / "x.png", overwrite=True) == tmp_path / "x.png"
    (tmp_path / "d.png").mkdir()
    with pytest.raises(SplatwearError, match="is a folder"):
        check_output_file(tmp_path / "d.png", overwrite=True)
    with pytest.raises(SplatwearError, match=r"expected a \.ply file"):
        check_output_file(tmp_path / "y.png", suffixes=(".ply",))
    with pytest.raises(SplatwearError, match="is a file, not a folder"):
        check_output_file(tmp_path / "x.png" / "inside.png")


def test_remove_ours_refuses_a_user_folder(tmp_path):
    user = _user_folder(tmp_path / "photos")
    with pytest.raises(SplatwearError, match="refusing to delete"):
        remove_ours(user)
    assert (user / "holiday.jpg").read_bytes() == b"mine"
    ours = _our_folder(tmp_path / "ds")
    remove_ours(ours)
    assert not ours.exists()


def test_replace_folder_swaps_atomically_and_keeps_the_old_on_failure(tmp_path, monkeypatch):
    old = _our_folder(tmp_path / "ds")
    new = temp_folder(old)
    (new / "data.txt").write_text("new")
    mark(new, "dataset")
    replace_folder(new, old)
    assert (old / "data.txt").read_text() == "new" and not new.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]  # nothing left beside it
    failing = temp_folder(old)
    mark(failing, "dataset")
    real_replace = os.replace

    def replace(src, dst):
        if str(src) == str(failing):
            raise OSError("disk full")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(OSError, match="disk full"):
        replace_folder(failing, old)
    monkeypatch.undo()
    discard_temp(failing)
    assert (old / "data.txt").read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["ds"]
    user = _user_folder(tmp_path / "photos")
    with pytest.raises(SplatwearError, match="refusing to replace"):
        replace_folder(temp_folder(user), user)
    assert (user / "holiday.jpg").exists()


def test_discard_temp_touches_only_its_own_temporaries(tmp_path):
    user = _user_folder(tmp_path / "photos")
    discard_temp(user)
    assert user.exists()
    tmp = temp_folder(tmp_path / "out")
    discard_temp(tmp)
    assert not tmp.exists()


def test_atomic_file_replaces_only_on_success_with_normal_permissions(tmp_path):
    path = tmp_path / "a.json"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_file(path) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash")
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["a.json"]
    umask = os.umask(0o022)
    try:
        with atomic_file(path) as tmp:
            tmp.write_text("new")
    finally:
        os.umask(umask)
    assert path.read_text() == "new" and stat.S_IMODE(path.stat().st_mode) == 0o644


def test_legacy_garment_assets_count_as_ours(tmp_path):
    legacy = tmp_path / "old.garment"
    legacy.mkdir()
    (legacy / "garment.json").write_text(json.dumps({"format_version": 1, "layer_hint": "inner", "counts": {}}))
    assert is_ours(legacy, "garment") and not is_ours(legacy, "dataset")
    fake = tmp_path / "fake"
    fake.mkdir()
    (fake / "dataset.json").write_text(json.dumps({"format": "splatwear-capture", "frames": []}))  # hand-written: not ours
    assert not is_ours(fake)


def test_files_digest_follows_content_not_markers(tmp_path):
    folder = _user_folder(tmp_path / "photos")
    before = files_digest([folder], "settings")
    mark(folder, "dataset")
    assert files_digest([folder], "settings") == before
    assert files_digest([folder], "other settings") != before
    (folder / "holiday.jpg").write_bytes(b"changed")
    assert files_digest([folder], "settings") != before
