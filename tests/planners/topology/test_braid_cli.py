"""``socnav braid`` handlers (called directly) and, when the full CLI builds, end to end."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planners.errors import DatasetError, InvalidBraid, SocnavError
from socnav.braid_cli import add_parser, parse_word

REPO = Path(__file__).resolve().parents[3]
ZARA = REPO / ".." / "shared" / "data" / "eth_ucy" / "crowds_zara01.txt"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="socnav")
    add_parser(parser.add_subparsers(dest="command", required=True))
    return parser


def _run(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    return args.func(args)


def test_complexity_command(capsys):
    assert _run(["braid", "complexity", "--strands", "3", "--", "-2", "-1"]) == 0
    assert capsys.readouterr().out == "1.5850\n"
    assert _run(["braid", "complexity", "-n", "3", "--reduced", "--", "2", "1", "-1", "-1"]) == 0
    assert capsys.readouterr().out.splitlines() == ["2.0000", "reduced: 2 -1"]
    assert _run(["braid", "complexity", "-n", "4"]) == 0
    assert capsys.readouterr().out == "0.0000\n"
    assert parse_word(["1,-2", "3"]) == (1, -2, 3)


def test_complexity_command_errors():
    with pytest.raises(InvalidBraid, match=r"word\[1\]=3 is invalid for a braid on n=3"):
        _run(["braid", "complexity", "--strands", "3", "--", "1", "3"])
    with pytest.raises(InvalidBraid, match="'x' is not an integer"):
        _run(["braid", "complexity", "--strands", "3", "--", "x"])


def _write_npz(path: Path, **arrays) -> Path:
    np.savez(path, **arrays)
    return path


def test_trajectories_npz(tmp_path, capsys):
    t = np.array([0.0, 1.0, 2.0])
    pos = np.array([
        [[-1.0, 0.0], [1.0, 0.0]],
        [[0.1, 1.0], [-0.1, -1.0]],
        [[1.0, 0.0], [-1.0, 0.0]],
    ])
    path = _write_npz(tmp_path / "ep.npz", positions=pos, times=t, meta=np.array("{}"))
    assert _run(["braid", "trajectories", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("# start_s")
    assert lines[1].split("\t") == ["0.00", "2.00", "0,1", "1", "1.5850"]
    assert _run(["braid", "trajectories", str(path), "--window", "1", "--angle", "0"]) == 0
    rows = capsys.readouterr().out.splitlines()[1:]
    assert [r.split("\t")[3] for r in rows] == ["1", "e"]


def test_trajectories_errors(tmp_path):
    with pytest.raises(DatasetError, match="file not found"):
        _run(["braid", "trajectories", str(tmp_path / "missing.npz")])
    bad = _write_npz(tmp_path / "bad.npz", xy=np.zeros(3))
    with pytest.raises(DatasetError, match="lacks the array"):
        _run(["braid", "trajectories", str(bad)])
    text = tmp_path / "bad.txt"
    text.write_text("0 1 2\n")
    with pytest.raises(DatasetError, match=r"bad\.txt:1"):
        _run(["braid", "trajectories", str(text), "--format", "eth-ucy"])
    with pytest.raises(SocnavError):
        _run(["braid", "trajectories", str(text), "--format", "npz"])


def test_trajectories_eth_ucy(capsys):
    assert _run(["braid", "trajectories", str(ZARA), "--window", "8"]) == 0
    rows = [r.split("\t") for r in capsys.readouterr().out.splitlines()[1:]]
    assert len(rows) == 28
    assert rows[0][:3] == ["0.00", "8.00", "8,6,5,4,3,2,1"]
    assert all(float(r[4]) >= 0 for r in rows)


@pytest.mark.slow
def test_end_to_end_subprocess(tmp_path):
    py = sys.executable
    done = subprocess.run([py, "-m", "socnav", "braid", "complexity", "--strands", "3", "--", "2", "-1"],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "2.0000"
    done = subprocess.run([py, "-m", "socnav", "braid", "complexity", "--strands", "3", "--", "3"],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert done.returncode == 2 and "word[0]=3" in done.stderr
    done = subprocess.run([py, "-m", "socnav", "braid", "trajectories", str(tmp_path / "none.npz")],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert done.returncode == 2 and "file not found" in done.stderr
