"""Output paths never destroy what is not ours (issue 13): --overwrite replaces only an earlier
output of the same kind, staging names are unique and never someone else's, the final move never
replaces what appeared meanwhile, and symbolic links are not written through."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest

from roughtrac_ros.bag.io import BagReader, BagWriter
from roughtrac_ros.cli import main
from roughtrac_ros.outputs import OutputError, OutputKind, Staged, rename_no_replace, sidecar_of

from needs import needs

BAG = Path(__file__).resolve().parents[1] / "bags" / "rough1_310kPa_3mps"


def replay(capsys, *argv: str) -> tuple[int, str]:
    code = main(["replay", str(BAG), *argv])
    return code, capsys.readouterr().err


@needs("rosbags")
def test_overwrite_refuses_a_folder_that_is_not_a_bag(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "notes.txt").write_text("mine")
    code, err = replay(capsys, "-o", "docs", "--overwrite")
    assert code == 2 and "is not a replay bag roughtrac wrote" in err
    assert (docs / "notes.txt").read_text() == "mine"
    # an earlier output bag is replaced, and only that
    assert replay(capsys, "-o", "out")[0] == 0
    (tmp_path / "out" / "extra.txt").write_text("x")  # a bag folder with a stranger in it is not ours either
    code, err = replay(capsys, "-o", "out", "--overwrite")
    assert code == 2 and (tmp_path / "out" / "extra.txt").exists()
    (tmp_path / "out" / "extra.txt").unlink()
    assert replay(capsys, "-o", "out", "--overwrite")[0] == 0


@needs("rosbags")
def test_a_stale_partial_beside_the_output_is_left_alone(tmp_path, capsys):
    stale = tmp_path / ".out.partial"
    stale.mkdir()
    (stale / "keep").write_text("someone's")
    code, err = replay(capsys, "-o", str(tmp_path / "out"))
    assert code == 0, err
    assert (stale / "keep").read_text() == "someone's"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".out.partial", "out"]  # our own staging is gone


@needs("rosbags")
@pytest.mark.parametrize("target", [".", "..", "/", ""])
def test_dot_names_are_refused_without_leftovers(tmp_path, capsys, monkeypatch, target):
    monkeypatch.chdir(tmp_path)
    code, err = replay(capsys, "-o", target)
    assert code == 2 and "names no replay bag" in err and "internal error" not in err
    assert list(tmp_path.iterdir()) == []


@needs("rosbags")
def test_a_symlinked_output_is_refused(tmp_path, capsys):
    (tmp_path / "link.mcap").symlink_to(tmp_path / "elsewhere.mcap")
    code, err = replay(capsys, "-o", str(tmp_path / "link.mcap"))
    assert code == 2 and "symbolic link" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.mcap"]


@needs("rosbags")
def test_a_file_that_appears_during_the_run_is_not_replaced(tmp_path):
    target = tmp_path / "out"
    writer = BagWriter(target)
    target.write_text("appeared meanwhile")
    with pytest.raises(OutputError, match="appeared while roughtrac was writing it"):
        writer.close()
    assert target.read_text() == "appeared meanwhile" and sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@needs("rosbags")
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


@needs("rosbags")
def test_a_name_ending_in_mcap_gives_one_file(tmp_path, capsys):
    assert replay(capsys, "-o", str(tmp_path / "run.mcap"))[0] == 0
    assert (tmp_path / "run.mcap").is_file() and sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]
    with BagReader(tmp_path / "run.mcap", expected={"traction/state": None}) as bag:
        assert sum(1 for _ in bag.raw()) >= 10


@needs("rosbags")
def test_report_and_sweep_never_overwrite_unasked_nor_through_a_planted_link(tmp_path, capsys):
    planted = tmp_path / "victim.txt"
    planted.write_text("precious")
    (tmp_path / ".r.html.partial").symlink_to(planted)
    assert main(["report", str(BAG), "-o", str(tmp_path / "r.html")]) == 0
    assert planted.read_text() == "precious" and (tmp_path / ".r.html.partial").is_symlink()
    assert sidecar_of(tmp_path / "r.html").is_file()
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
    staged = Staged(tmp_path / "f.txt", OutputKind("text"), False)
    assert staged.path.exists() and staged.path.name.startswith(".f.txt.")
    staged.discard()
    assert list(tmp_path.iterdir()) == [] and not os.path.lexists(staged.path)


# ------------------------------------------------------------ ownership is positive proof (issue 16)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

FILE_KINDS = ["sweep CSV", "sweep plot", "plot", "profile", "report", "tyre file", "tyre fit plot"]
# The first bytes a user's file of each format may well start with (and the markers the old
# checks trusted): none of them makes the file ours.
FORMAT_HEADS = [b"", b"x_m,height_m\n0,0\n", b"\x93NUMPY\x01\x00v\x00", b"\x89PNG\r\n\x1a\nroughtrac",
                b"curve,pressure_pa,road,", b'<meta name="generator" content="roughtrac">', b"# roughtrac tyre fit\n"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(what=st.sampled_from(FILE_KINDS), head=st.sampled_from(FORMAT_HEADS), body=st.binary(max_size=200),
       flip=st.integers(min_value=0, max_value=10_000))
def test_only_a_file_roughtrac_wrote_as_that_kind_is_ours(tmp_path, what, head, body, flip):
    kind = OutputKind(what)
    import tempfile

    folder = Path(tempfile.mkdtemp(dir=tmp_path))
    user = folder / "user.out"
    user.write_bytes(head + body)
    assert not kind.owns(user)  # a user's file of the same format
    with pytest.raises(OutputError, match="not a .* roughtrac wrote"):
        from roughtrac_ros.outputs import write_text

        write_text(user, "ours", kind, overwrite=True)
    assert user.read_bytes() == head + body
    ours = folder / "ours.out"
    staged = Staged(ours, kind, overwrite=False)
    staged.path.write_bytes(head + body + b"!")
    staged.commit()
    assert kind.owns(ours) and not OutputKind(what + " other").owns(ours)  # ours, and only as this kind
    data = bytearray(ours.read_bytes())
    data[flip % len(data)] ^= 0x01
    ours.write_bytes(bytes(data))
    assert not kind.owns(ours)  # edited since we wrote it: no longer ours to replace


def _user_mcap(path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer

    from roughtrac_ros.bag.io import typestore

    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        con = w.add_connection("/a", "std_msgs/msg/Float64", typestore=typestore())
        w.write(con, 1, b"\x00\x01\x00\x00" + b"\x00" * 8)


@needs("rosbags")
def test_replay_never_overwrites_its_input_nor_a_users_bag(tmp_path, capsys, monkeypatch):
    """The hostile tester's case and its kin: a copy of a sample as -o of its own replay, a sample
    bag (roughtrac wrote it, but as a sample, not a replay), a user's rosbag2 folder of both
    storages and a user's lone .mcap: none is replaced, even with --overwrite."""
    import shutil

    monkeypatch.chdir(tmp_path)
    shutil.copytree(BAG, "in1")
    before = sorted((p.name, p.read_bytes()) for p in Path("in1").iterdir())
    assert main(["replay", "in1", "-o", "in1", "--overwrite"]) == 2
    assert "input of this run" in capsys.readouterr().err
    assert main(["replay", "in1", "-o", "in1/inside", "--overwrite"]) == 2
    assert sorted((p.name, p.read_bytes()) for p in Path("in1").iterdir()) == before
    shutil.copytree(BAG.parent / "flat_34kPa_3mps", "user_sqlite")  # a sqlite3 bag folder
    _user_mcap(tmp_path / "user_folder")  # a rosbag2 folder that rosbags (as ros2 bag would) wrote
    _user_mcap(tmp_path / "lone")
    lone = next(Path("lone").glob("*.mcap")).rename("user.mcap")
    for victim in ("user_sqlite", "user_folder", "user.mcap"):
        snapshot = sorted(p.read_bytes() for p in Path(victim).rglob("*") if p.is_file()) if Path(victim).is_dir() else lone.read_bytes()
        capsys.readouterr()
        assert main(["replay", "in1", "-o", victim, "--overwrite"]) == 2, victim
        assert "is not a replay bag roughtrac wrote" in capsys.readouterr().err
        after = sorted(p.read_bytes() for p in Path(victim).rglob("*") if p.is_file()) if Path(victim).is_dir() else lone.read_bytes()
        assert after == snapshot, victim
    assert main(["replay", "in1", "-o", "mine.mcap"]) == 0
    assert main(["replay", "in1", "-o", "mine.mcap", "--overwrite"]) == 0  # our own replay output: replaced


@needs("rosbags")
def test_every_file_command_refuses_a_users_file_of_its_format(tmp_path, capsys):
    import numpy as np

    examples = Path(__file__).resolve().parents[1] / "config" / "tyres" / "examples"
    tyre_args = ["tyre", "fit", "--load-deflection", str(examples / "load_deflection.csv"), "--footprint",
                 str(examples / "footprint.csv"), "--drop", str(examples / "drop.csv"), "--name", "t", "--outer-radius", "0.374",
                 "--section-height", "0.17", "--width", "0.114"]
    np.save(tmp_path / "user.npy", np.zeros((10, 2)))
    (tmp_path / "user.csv").write_text("x_m,height_m\n0,0\n0.1,0.001\n")
    (tmp_path / "sw.csv").write_text("curve,pressure_pa,road,slip,eta_n\nmine,1,2,3,4\n")
    (tmp_path / "user.html").write_text('<html><meta name="generator" content="roughtrac">my notes</html>')
    (tmp_path / "user.yaml").write_text("# roughtrac tyre fit\nname: my tyre\n")
    cases = [
        (["profile", str(tmp_path / "user.npy"), "--road", "C"], "user.npy"),
        (["profile", str(tmp_path / "user.csv"), "--road", "C"], "user.csv"),
        (["sweep", "slip", "--out", str(tmp_path / "sw"), "--no-plot", "--points", "5"], "sw.csv"),
        (["report", str(BAG), "-o", str(tmp_path / "user.html")], "user.html"),
        ([*tyre_args, "-o", str(tmp_path / "user.yaml"), "--no-plot"], "user.yaml"),
        ([*tyre_args, "-o", str(examples / "drop.csv"), "--no-plot"], None),  # an input of the run
    ]
    for argv, victim in cases:
        path = tmp_path / victim if victim else examples / "drop.csv"
        before = path.read_bytes()
        capsys.readouterr()
        assert main([*argv, "--overwrite"]) == 2, argv
        err = capsys.readouterr().err
        assert "roughtrac wrote" in err or "input of this run" in err, err
        assert path.read_bytes() == before
    # our own outputs of each kind are replaced with --overwrite, and only with it
    for argv, name in ((["profile", str(tmp_path / "p.npy"), "--road", "C"], "p.npy"),
                       ([*tyre_args, "-o", str(tmp_path / "t.yaml")], "t.yaml")):
        assert main(argv) == 0 and main(argv) == 2 and main([*argv, "--overwrite"]) == 0
        assert sidecar_of(tmp_path / name).is_file()


def test_a_users_sros2_keystore_is_not_ours(tmp_path, capsys):
    pytest.importorskip("cryptography")
    ks = tmp_path / "ks"
    (ks / "enclaves").mkdir(parents=True)
    (ks / "public").mkdir()
    (ks / "enclaves" / "governance.p7s").write_text("theirs")
    (ks / "public" / "ca.cert.pem").write_text("theirs")
    assert main(["keystore", "create", str(ks), "--overwrite"]) == 2
    assert "is not a keystore roughtrac wrote" in capsys.readouterr().err
    assert (ks / "public" / "ca.cert.pem").read_text() == "theirs"
    assert main(["keystore", "create", str(tmp_path / "mine")]) == 0
    assert main(["keystore", "create", str(tmp_path / "mine"), "--overwrite"]) == 0
    key = next((tmp_path / "mine").rglob("key.pem"))
    assert key.stat().st_mode & 0o077 == 0  # private keys stay the owner's


@needs("rosbags")
def test_outputs_follow_the_umask(tmp_path, capsys):
    old = os.umask(0o022)
    try:
        assert main(["profile", str(tmp_path / "p.csv"), "--road", "C"]) == 0
        assert replay(capsys, "-o", str(tmp_path / "b"))[0] == 0
    finally:
        os.umask(old)
    assert (tmp_path / "p.csv").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "b").stat().st_mode & 0o777 == 0o755
    assert all(p.stat().st_mode & 0o777 == 0o644 for p in (tmp_path / "b").iterdir())
