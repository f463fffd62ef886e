"""The ``socnav`` command end to end, through a real subprocess."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from planners.episode import Episode

ROOT = Path(__file__).resolve().parents[2]


def socnav(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "socnav", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.slow
def test_help_lists_every_command():
    done = socnav("--help")
    assert done.returncode == 0
    for command in ("braid", "sim", "study", "admin", "serve", "bench"):
        assert command in done.stdout
    bench = socnav("bench", "--help")
    for benchmark in ("social-momentum", "speed", "server", "sandbox"):
        assert benchmark in bench.stdout


def test_sim_prints_metrics_and_braid_and_saves_the_episode(tmp_path):
    out = tmp_path / "ep.npz"
    done = socnav("sim", "--scenario", "antipodal", "--agents", "5", "--planner", "sm",
                  "--seed", "3", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "complexity" in done.stdout and "path_irregularity" in done.stdout
    assert "braid word" in done.stdout
    episode = Episode.load(out)
    assert episode.n == 5 and episode.scenario.seed == 3
    assert episode.scenario.planner_of() == ["sm"] * 5


def test_sim_mixed_population_as_json():
    done = socnav("sim", "--agents", "4", "--planner", "sm:1,sf:3", "--seed", "2", "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["metrics"]["n"] == 4
    assert all(isinstance(g, int) and g != 0 and abs(g) < 4 for g in data["braid"])


@pytest.mark.slow
@pytest.mark.parametrize("args, message", [
    (("sim", "--agents", "4", "--planner", "bogus"), "unknown planner"),
    (("sim", "--agents", "4", "--planner", "sm:1,sf:2"), "add up to 3"),
    (("sim", "--agents", "3", "--params", '{"sm": {"lam": 7}}'), "sm.params.lam"),
    (("sim", "--agents", "3", "--params", '{"sm": {"nonsense": 1}}'), "unknown parameter"),
    (("sim", "--agents", "0"), "must be in [1, 10000]"),
    (("sim", "--scenario", "maze"), "invalid choice"),
    (("braid", "complexity", "--strands", "3", "--", "0"), "invalid"),
])
def test_bad_input_exits_2_with_a_message_and_no_traceback(args, message):
    done = socnav(*args)
    assert done.returncode == 2
    assert message in done.stderr
    assert "Traceback" not in done.stderr
