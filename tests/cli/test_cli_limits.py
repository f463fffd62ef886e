"""Command-line edges (issue 9, finding 7): counts, sizes, seeds, planner parameters,
generators and coordinates are bounded; a violation exits with status 2 and a message naming
the argument, never a traceback. In-process (``socnav.cli.main``) so the cases stay fast, plus
one real subprocess for the exit status and stderr of the installed entry point."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Sequence

import numpy as np
import pytest

from socnav.cli import main

ROOT = Path(__file__).resolve().parents[2]


def run(argv: Sequence[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    try:
        status = main(list(argv))
    except SystemExit as exit_:  # argparse
        status = exit_.code
    captured = capsys.readouterr()
    return int(status or 0), captured.err


@pytest.mark.parametrize("argv, names", [
    (["sim", "--agents", "1000000", "--planner", "straight"], ["--agents", "10000"]),
    (["sim", "--agents", "99999999999999999999999"], ["--agents"]),
    (["sim", "--agents", "0"], ["--agents"]),
    (["sim", "--seed", "-1"], ["--seed", "[0,"]),
    (["sim", "--seed", "9" * 5000], ["--seed"]),
    (["braid", "complexity", "--strands", "99999999999999999999", "--", "1"], ["--strands"]),
    (["sim", "--params", '{"evil":{}}'], ["unknown planner 'evil'", "known:", "straight"]),
    (["sim", "--planner", "straight", "--params", '{"straight":{"evil":1}}'], ["evil", "known"]),
    (["sim", "--planner", "sm", "--params", '{"sm":{"lam":1e308}}'], ["lam"]),
    (["braid", "trajectories", "x.npz", "--angle", "1e308"], ["--angle"]),
    (["braid", "trajectories", "x.npz", "--window", "inf"], ["--window"]),
])
def test_bounded_arguments_are_refused_by_argparse(argv, names, capsys) -> None:
    status, err = run(argv, capsys)
    assert status == 2
    assert "Traceback" not in err
    for name in names:
        assert name in err, (name, err)


@pytest.mark.parametrize("argv, names", [
    # An impossible crowd is refused by the generator's capacity check, naming the field.
    (["sim", "--agents", "3000", "--planner", "straight"], ["n=3000", "at most 26"]),
    (["sim", "--agents", "200", "--scenario", "random_crossing", "--planner", "straight"],
     ["n=200", "at most"]),
    (["sim", "--agents", "40", "--scenario", "hallway", "--planner", "straight"], ["n=40", "at most"]),
    (["sim", "--agents", "3", "--planner", "sm,,sf"], ["empty parts"]),
    (["sim", "--agents", "3", "--planner", "straight", "--params", '{"sm": {}}'], ["params"]),
    (["braid", "complexity", "--strands", "4", "--", "1,,2"], ["empty generator"]),
    (["braid", "complexity", "--strands", "4", "--", "1,"], ["empty generator"]),
    (["braid", "complexity", "--strands", "4", "--", "1" * 40], ["too long"]),
])
def test_user_errors_exit_2_with_a_message(argv, names, capsys) -> None:
    status, err = run(argv, capsys)
    assert status == 2
    assert err.startswith("socnav: error:") and "Traceback" not in err
    for name in names:
        assert name in err, (name, err)


def test_coordinates_beyond_any_workspace_are_refused(tmp_path, capsys) -> None:
    positions = np.zeros((5, 2, 2))
    positions[:, 0, 0] = np.linspace(-1.0, 1.0, 5) * 1e308
    positions[:, 1, 0] = -positions[:, 0, 0]
    path = tmp_path / "far.npz"
    np.savez(path, positions=positions, times=np.arange(5) * 0.1)
    status, err = run(["braid", "trajectories", str(path)], capsys)
    assert status == 2 and "beyond" in err and "Traceback" not in err


def test_bounds_leave_ordinary_runs_alone(capsys) -> None:
    assert run(["braid", "complexity", "--strands", "4", "--", "1,-2", "1"], capsys)[0] == 0
    assert run(["sim", "--agents", "3", "--planner", "straight", "--seed", str(2**63 - 1),
                "--params", '{"straight": {}}'], capsys)[0] == 0


@pytest.mark.slow
def test_the_entry_point_exits_2_without_a_traceback() -> None:
    done = subprocess.run([sys.executable, "-m", "socnav", "sim", "--agents", "1000000",
                           "--planner", "straight"], cwd=ROOT, capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and "--agents" in done.stderr
