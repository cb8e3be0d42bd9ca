"""The argument types of :mod:`usv_mj.cli.args` and the one-line error handling of :func:`usv_mj.cli.main`.

References: each bound is probed at its edge and one step past it; the path types against file-system states
built for the purpose in a temporary folder (a file, a folder, a file used as a folder, a folder without write
permission); the seed range against :func:`usv_mj.sim.rng.stream_key`, which must take exactly the seeds the
command line takes, and whose key layout (seed in the low 32 bits, stream CRC-32 in the high 32) is recomputed
here from its formula to show why seeds of 2**32 and more are refused.
"""

from __future__ import annotations

import argparse
import os
import zlib
from pathlib import Path

import numpy as np
import pytest

from usv_mj import cli
from usv_mj.cli import args as types
from usv_mj.sim import rng


def refused(parse, text: str, match: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=match):
        parse(text)


def tree(root: Path) -> list[str]:
    """Every path under ``root``, relative: the file-system state a check must leave as it found it."""
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.fixture
def place(tmp_path, monkeypatch):
    """A temporary working folder holding ``notes.txt`` (a file) and ``folder/`` (an empty folder)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notes.txt").write_text("not a folder\n")
    (tmp_path / "folder").mkdir()
    return tmp_path


def unwritable_folder(place: Path) -> Path:
    """A folder this process may not write into: mode 0o555, or ``/proc/self`` when running as root."""
    if os.geteuid() != 0:
        folder = place / "locked"
        folder.mkdir(mode=0o555)
        return folder
    if os.path.isdir("/proc/self") and not os.access("/proc/self", os.W_OK):
        return Path("/proc/self")
    pytest.skip("no folder is write-protected from root here")


# ------------------------------------------------------------------------------------------------ numbers


class TestNumbers:
    def test_integer_bounds_are_inclusive(self):
        parse = types.integer(1, 5)
        assert (parse("1"), parse("5")) == (1, 5)
        for text in ("0", "6", "1.5", "abc", "", "0x3", "nan"):
            refused(parse, text, r"must be an integer in \[1, 5\], got")

    def test_integer_without_upper_bound(self):
        parse = types.integer(0)
        assert parse(str(10**30)) == 10**30
        refused(parse, "-1", r"must be an integer >= 0, got '-1'")

    def test_number_open_and_closed_ends(self):
        closed = types.number(0.0, 1.0)
        assert (closed("0"), closed("1"), closed("1e-300")) == (0.0, 1.0, 1e-300)
        refused(closed, "1.0000001", r"must be a finite number in \[0, 1\], got 1.0000001")
        opened = types.number(0.0, 1.0, low_open=True, high_open=True, unit="s")
        assert opened("0.5") == 0.5
        for text in ("0", "1", "-0.0"):
            refused(opened, text, r"must be a finite number in \(0, 1\) s")

    @pytest.mark.parametrize("text", ["nan", "NaN", "inf", "-inf", "1e999", "-1e999", "abc", ""])
    def test_finite_refuses_what_is_not_a_finite_number(self, text):
        refused(types.finite, text, "must be a finite number")

    def test_finite_takes_any_finite_float(self):
        assert [types.finite(t) for t in ("-1.7e308", "0", "5e-324", "3")] == [-1.7e308, 0.0, 5e-324, 3.0]

    def test_a_pasted_megabyte_gives_a_short_message(self):
        for parse in (types.integer(0, 10), types.finite):
            with pytest.raises(argparse.ArgumentTypeError) as info:
                parse("9" * 100_000 + "x")
            assert len(str(info.value)) <= 160


# -------------------------------------------------------------------------------------------------- seeds


class TestSeed:
    def test_the_range_is_zero_to_two_to_the_32(self):
        assert types.SEED_BOUND == rng.SEED_BOUND == 2**32
        assert (types.seed("0"), types.seed("4294967295")) == (0, 2**32 - 1)
        for text in ("-1", "4294967296", str(2**64), "1.0", "1e3", "nan", "abc"):
            refused(types.seed, text, r"must be an integer in \[0, 4294967295\]")

    def test_stream_key_takes_the_same_range(self):
        for seed in (0, 1, 2**32 - 1, np.uint32(7), np.int64(2**32 - 1)):
            rng.stream_key(seed, "x")
        for seed in (-1, 2**32, 2**64, True, 1.0):
            with pytest.raises(ValueError, match=r"must be an integer in \[0, 2\*\*32\)"):
                rng.stream_key(seed, "x")

    def test_a_seed_past_the_range_would_alias_another_stream(self):
        """Why the bound: key = splitmix64(seed ^ crc32(stream) << 32), so a seed with high bits set would equal
        a smaller seed of another stream; below 2**32 the (seed, stream) -> key map is one-to-one."""
        a, b = "randomize/mass", "sensors/gnss"
        alias = 5 ^ ((zlib.crc32(a.encode()) ^ zlib.crc32(b.encode())) << 32)
        key_formula = rng._splitmix64(np.uint64(alias) ^ np.uint64(zlib.crc32(b.encode()) << 32))
        assert key_formula == rng.stream_key(5, a)  # the collision the bound rules out
        with pytest.raises(ValueError):
            rng.stream_key(alias, b)
        keys = {int(rng.stream_key(s, n)) for s in (0, 1, 5, 2**32 - 1) for n in (a, b)}
        assert len(keys) == 8


# -------------------------------------------------------------------------------------------------- paths


class TestOutputFile:
    def test_new_and_existing_files_in_a_writable_folder(self, place):
        parse = types.output_file(".png")
        (place / "old.png").write_bytes(b"")
        assert parse("new.png") == Path("new.png") and parse("folder/x.PNG") == Path("folder/x.PNG")
        assert parse("old.png") == Path("old.png")

    @pytest.mark.parametrize(("text", "match"), [
        ("folder", r"'folder' is a folder; give a file name"),
        ("notes.txt/plot.png", r"'notes.txt' is a file, so 'notes.txt/plot.png' cannot be written inside it"),
        ("notes.txt/a/b/plot.png", r"'notes.txt' is a file, so 'notes.txt/a/b/plot.png' cannot be written"),
        ("missing/plot.png", r"folder 'missing' of 'missing/plot.png' does not exist"),
        ("plot.jpg", r"'plot.jpg' must end in .png or .svg"),
    ])
    def test_refused(self, place, text, match):
        before = tree(place)
        refused(types.output_file(".png", ".svg"), text, match)
        assert tree(place) == before

    def test_any_name_without_suffixes(self, place):
        assert types.output_file()("trajectory") == Path("trajectory")

    def test_a_folder_without_write_permission(self, place):
        locked = unwritable_folder(place)
        refused(types.output_file(), str(locked / "x.csv"), r"cannot create .* is not writable")

    @pytest.mark.skipif(os.geteuid() == 0, reason="root may write any file")
    def test_a_read_only_file(self, place):
        (place / "ro.csv").write_text("")
        (place / "ro.csv").chmod(0o444)
        refused(types.output_file(), "ro.csv", r"'ro.csv' exists and is not writable")


class TestOutputDir:
    def test_new_nested_and_existing_folders(self, place):
        assert types.output_dir("runs/a/b") == Path("runs/a/b") and types.output_dir("folder") == Path("folder")
        assert tree(place) == ["folder", "notes.txt"]  # checked, not created

    @pytest.mark.parametrize(("text", "match"), [
        ("notes.txt", r"'notes.txt' is a file, not a folder"),
        ("notes.txt/run", r"'notes.txt' is a file, so folder 'notes.txt/run' cannot be made inside it"),
    ])
    def test_refused(self, place, text, match):
        refused(types.output_dir, text, match)

    def test_a_folder_without_write_permission(self, place):
        locked = unwritable_folder(place)
        refused(types.output_dir, str(locked), r"is not writable")
        refused(types.output_dir, str(locked / "run"), r"cannot create folder .* is not writable")


class TestInputFile:
    def test_a_readable_file(self, place):
        assert types.input_file("notes.txt") == Path("notes.txt")

    @pytest.mark.parametrize(("text", "match"), [
        ("missing.npz", r"no file 'missing.npz'"),
        ("folder", r"'folder' is a folder, not a file"),
        ("notes.txt/x", r"no file 'notes.txt/x'"),
    ])
    def test_refused(self, place, text, match):
        refused(types.input_file, text, match)


# ------------------------------------------------------------------------------------------ the one handler


def one_error_line(capsys, command: str) -> str:
    out, err = capsys.readouterr()
    assert out == "" and err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith(f"usv-mj {command}: error: "), err
    return err


class TestMain:
    def test_a_usage_error_is_one_line_with_a_pointer_to_help(self, capsys):
        assert cli.main(["plan", "--start", "1"]) == 2
        err = one_error_line(capsys, "plan")
        assert "argument --start: expected 2 arguments" in err and "(see usv-mj plan --help)" in err

    def test_help_exits_0(self, capsys):
        assert cli.main(["colregs", "--help"]) == 0
        assert "--own" in capsys.readouterr().out

    @pytest.mark.parametrize(("error", "match"), [
        (PermissionError(13, "Permission denied", "/data/x.csv"), "'/data/x.csv': permission denied"),
        (IsADirectoryError(21, "Is a directory", "out"), "'out': is a directory"),
        (OSError(28, "No space left on device"), "No space left on device"),
        (ValueError("first line\n  second line"), "first line; second line"),
    ])
    def test_a_user_error_raised_by_a_command_is_one_line(self, monkeypatch, capsys, error, match):
        def fail(args):
            raise error

        monkeypatch.setattr("usv_mj.cli.colregs.run", fail)
        assert cli.main(["colregs", "--own", "0", "0", "1", "0", "--target", "9", "0", "1", "0"]) == 2
        assert match in one_error_line(capsys, "colregs")

    def test_a_bug_keeps_its_traceback(self, monkeypatch):
        def bug(args):
            raise KeyError("internal")

        monkeypatch.setattr("usv_mj.cli.colregs.run", bug)
        with pytest.raises(KeyError, match="internal"):
            cli.main(["colregs", "--own", "0", "0", "1", "0", "--target", "9", "0", "1", "0"])

    def test_one_line(self):
        assert cli.one_line("a\n\n  b \nc") == "a; b; c" and cli.one_line("plain") == "plain"


# ------------------------------------------------------------------------------------------------- limits


def test_the_grid_cell_limit_is_exact_and_checked_before_allocating():
    from usv_mj.planning import OccupancyGrid, OccupancyGridConfig
    from usv_mj.planning.grid import MAX_GRID_CELLS

    side = int(MAX_GRID_CELLS**0.5)  # 2000 × 2000 cells of 1 m: exactly the limit
    assert OccupancyGrid.from_obstacles((), (), (side, side), OccupancyGridConfig(resolution=1.0)).shape == (side, side)
    for size, resolution in [((side, side + 1), 1.0), ((1e300, 1e300), 1e-300), ((1000.0, 1000.0), 1e-6)]:
        with pytest.raises(ValueError, match=r"cells, more than the limit of 4,000,000"):
            OccupancyGrid.from_obstacles((), (), size, OccupancyGridConfig(resolution=resolution))
