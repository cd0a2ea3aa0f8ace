"""Output paths: checked before any work, written atomically, several staged together."""

from __future__ import annotations

import os

import pytest

from evstereo.errors import OutputPathError
from evstereo.fileio import (
    atomic_path,
    atomic_paths,
    check_output_folder,
    check_output_path,
    check_output_paths,
    remove_stale_parts,
    write_text_atomic,
)


def test_check_output_path_accepts_new_and_existing_files(tmp_path):
    assert check_output_path(tmp_path / "a" / "b" / "out.npy") == tmp_path / "a" / "b" / "out.npy"
    (tmp_path / "old.txt").write_text("x")
    assert check_output_path(tmp_path / "old.txt").name == "old.txt"
    assert not (tmp_path / "a").exists()  # checking creates nothing


def test_a_folder_is_not_an_output_file(tmp_path):
    with pytest.raises(OutputPathError, match="it is a folder"):
        check_output_path(tmp_path)


def test_a_path_under_a_regular_file(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputPathError, match=r"file is a file, not a folder"):
        check_output_path(tmp_path / "file" / "deeper" / "out.h5")
    with pytest.raises(OutputPathError, match="it is a file, not a folder"):
        check_output_folder(tmp_path / "file")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        check_output_folder(tmp_path / "file" / "sub")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_folder_without_write_permission(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(OutputPathError, match="no permission"):
            check_output_path(locked / "out.txt")
    finally:
        locked.chmod(0o700)


def test_one_path_named_twice(tmp_path):
    with pytest.raises(OutputPathError, match="named twice"):
        check_output_paths(tmp_path / "a.png", None, tmp_path / "." / "a.png")


def test_atomic_path_refuses_a_folder_before_the_block_runs(tmp_path):
    ran = []
    with pytest.raises(OutputPathError, match="it is a folder"), atomic_path(tmp_path):
        ran.append(True)
    assert ran == [] and list(tmp_path.iterdir()) == []


def test_atomic_paths_write_all_or_nothing(tmp_path):
    with atomic_paths(tmp_path / "a.txt", tmp_path / "sub" / "b.txt") as (a, b):
        a.write_text("A")
        b.write_text("B")
    assert (tmp_path / "a.txt").read_text() == "A" and (
        tmp_path / "sub" / "b.txt"
    ).read_text() == "B"
    with (
        pytest.raises(RuntimeError),
        atomic_paths(tmp_path / "c.txt", tmp_path / "d.txt") as (c, d),
    ):
        c.write_text("C")
        raise RuntimeError("the second output failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "sub"]


def test_atomic_paths_check_every_path_first(tmp_path):
    (tmp_path / "d.png").mkdir()
    with pytest.raises(OutputPathError, match="d.png: it is a folder"):
        with atomic_paths(tmp_path / "d.npy", tmp_path / "d.png"):
            pytest.fail("the block must not run")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.png"]


def test_remove_stale_parts_only_removes_this_files_temporaries(tmp_path):
    write_text_atomic(tmp_path / "checkpoint.pt", "x")
    (tmp_path / ".checkpoint.pt.abc.part").write_text("")
    (tmp_path / ".other.pt.abc.part").write_text("")
    removed = remove_stale_parts(tmp_path / "checkpoint.pt")
    assert [p.name for p in removed] == [".checkpoint.pt.abc.part"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [".other.pt.abc.part", "checkpoint.pt"]


def test_write_result_files_writes_both_pages(tmp_path):
    import json

    from evstereo.fileio import write_result_files

    md = write_result_files(tmp_path / "new", "page", {"a": [1, 2]}, "# title\n")
    assert md == tmp_path / "new" / "page.md" and md.read_text() == "# title\n"
    assert json.loads((tmp_path / "new" / "page.json").read_text()) == {"a": [1, 2]}
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == ["page.json", "page.md"]
