"""Output paths never destroy what is not ours (issue 13): --overwrite replaces only an earlier
output of the same kind, staging names are unique and never someone else's, the final move never
replaces what appeared meanwhile, and symbolic links are not written through."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

pytest.importorskip("rosbags")

from roughtrac_ros.bag.io import BagReader, BagWriter  # noqa: E402
from roughtrac_ros.cli import main  # noqa: E402
from roughtrac_ros.outputs import OutputError, Staged, file_starts_with, rename_no_replace  # noqa: E402

BAG = Path(__file__).resolve().parents[1] / "bags" / "rough1_310kPa_3mps"


def replay(capsys, *argv: str) -> tuple[int, str]:
    code = main(["replay", str(BAG), *argv])
    return code, capsys.readouterr().err


def test_overwrite_refuses_a_folder_that_is_not_a_bag(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "notes.txt").write_text("mine")
    code, err = replay(capsys, "-o", "docs", "--overwrite")
    assert code == 2 and "is not a bag roughtrac wrote" in err
    assert (docs / "notes.txt").read_text() == "mine"
    # an earlier output bag is replaced, and only that
    assert replay(capsys, "-o", "out")[0] == 0
    (tmp_path / "out" / "extra.txt").write_text("x")  # a bag folder with a stranger in it is not ours either
    code, err = replay(capsys, "-o", "out", "--overwrite")
    assert code == 2 and (tmp_path / "out" / "extra.txt").exists()
    (tmp_path / "out" / "extra.txt").unlink()
    assert replay(capsys, "-o", "out", "--overwrite")[0] == 0


def test_a_stale_partial_beside_the_output_is_left_alone(tmp_path, capsys):
    stale = tmp_path / ".out.partial"
    stale.mkdir()
    (stale / "keep").write_text("someone's")
    code, err = replay(capsys, "-o", str(tmp_path / "out"))
    assert code == 0, err
    assert (stale / "keep").read_text() == "someone's"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.partial", "out"]  # our own staging is gone


@pytest.mark.parametrize("target", [".", "..", "/", ""])
def test_dot_names_are_refused_without_leftovers(tmp_path, capsys, monkeypatch, target):
    monkeypatch.chdir(tmp_path)
    code, err = replay(capsys, "-o", target)
    assert code == 2 and "names no bag" in err and "internal error" not in err
    assert list(tmp_path.iterdir()) == []


def test_a_symlinked_output_is_refused(tmp_path, capsys):
    (tmp_path / "link.mcap").symlink_to(tmp_path / "elsewhere.mcap")
    code, err = replay(capsys, "-o", str(tmp_path / "link.mcap"))
    assert code == 2 and "symbolic link" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.mcap"]


def test_a_file_that_appears_during_the_run_is_not_replaced(tmp_path):
    target = tmp_path / "out"
    writer = BagWriter(target)
    target.write_text("appeared meanwhile")
    with pytest.raises(OutputError, match="appeared while roughtrac was writing it"):
        writer.close()
    assert target.read_text() == "appeared meanwhile" and sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_two_writers_to_one_output_never_mix(tmp_path):
    target = tmp_path / "out"
    first, second = BagWriter(target), BagWriter(target)
    assert first.staged.path != second.staged.path  # unique staging names
    first.write_raw("/a", "std_msgs/msg/Float64", 1, b"\x00\x01\x00\x00" + b"\x00" * 8)
    second.write_raw("/b", "std_msgs/msg/Float64", 1, b"\x00\x01\x00\x00" + b"\x00" * 8)
    first.close()
    with pytest.raises(OutputError):
        second.close()  # the second finds the first's bag and leaves it whole
    with BagReader(target, expected={}) as bag:
        assert set(bag.connections) == {"a"}


def test_a_name_ending_in_mcap_gives_one_file(tmp_path, capsys):
    assert replay(capsys, "-o", str(tmp_path / "run.mcap"))[0] == 0
    assert (tmp_path / "run.mcap").is_file() and sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]
    with BagReader(tmp_path / "run.mcap", expected={"traction/state": None}) as bag:
        assert sum(1 for _ in bag.raw()) >= 10


def test_report_and_sweep_never_overwrite_unasked_nor_through_a_planted_link(tmp_path, capsys):
    planted = tmp_path / "victim.txt"
    planted.write_text("precious")
    (tmp_path / ".r.html.partial").symlink_to(planted)
    assert main(["report", str(BAG), "-o", str(tmp_path / "r.html")]) == 0
    assert planted.read_text() == "precious" and (tmp_path / ".r.html.partial").is_symlink()
    capsys.readouterr()
    assert main(["report", str(BAG), "-o", str(tmp_path / "r.html")]) == 2 and "--overwrite" in capsys.readouterr().err
    assert main(["sweep", "slip", "--out", str(tmp_path / "s"), "--points", "5"]) == 0
    assert main(["sweep", "slip", "--out", str(tmp_path / "s"), "--points", "5"]) == 2
    assert main(["sweep", "slip", "--out", str(tmp_path / "s"), "--points", "5", "--overwrite"]) == 0
    (tmp_path / "x.csv").write_text("not a sweep")
    capsys.readouterr()
    assert main(["sweep", "slip", "--out", str(tmp_path / "x"), "--no-plot", "--overwrite"]) == 2
    assert "is not a sweep CSV roughtrac wrote" in capsys.readouterr().err and (tmp_path / "x.csv").read_text() == "not a sweep"


def test_rename_no_replace_is_atomic_between_racers(tmp_path):
    sources = []
    for i in range(8):
        d = tmp_path / f"s{i}"
        d.mkdir()
        (d / "who").write_text(str(i))
        sources.append(d)
    wins, errors = [], []

    def move(src: Path) -> None:
        try:
            rename_no_replace(src, tmp_path / "target")
            wins.append(src)
        except FileExistsError:
            errors.append(src)

    threads = [threading.Thread(target=move, args=(s,)) for s in sources]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(wins) == 1 and len(errors) == 7
    assert (tmp_path / "target" / "who").read_text() == wins[0].name[1:]


def test_a_staged_file_is_discarded_on_failure(tmp_path):
    staged = Staged(tmp_path / "f.txt", "text", False, file_starts_with(b"x"), folder=False)
    assert staged.path.exists() and staged.path.name.startswith(".f.txt.")
    staged.discard()
    assert list(tmp_path.iterdir()) == [] and not os.path.lexists(staged.path)
