"""``socnav sim --crowd FILE --replace ID`` and ``--out run.mcap``, through a subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[2]
ZARA = ROOT / ".." / "shared" / "data" / "eth_ucy" / "crowds_zara01.txt"


def socnav(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "socnav", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


@pytest.mark.slow
def test_crowd_run_prints_metrics_and_braid_and_writes_mcap(tmp_path):
    out = tmp_path / "run.mcap"
    done = socnav("sim", "--crowd", str(ZARA), "--replace", "10", "--planner", "sm",
                  "--out", str(out), "--json")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    robot = result["robots"][0]
    assert robot["id"] == 10 and robot["planner"] == "sm" and robot["success"] is True
    assert robot["minimum_distance_to_person"] is not None and robot["time"] > 0
    assert result["braid"]["complexity"] is not None and 0 in result["braid"]["agents"]
    with out.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert {s.name for s in summary.schemas.values()} >= {"foxglove.SceneUpdate"}
    assert summary.statistics.message_count > 100


@pytest.mark.slow
def test_plain_run_prints_the_community_metrics():
    done = socnav("sim", "--agents", "3", "--seed", "1")
    assert done.returncode == 0, done.stderr
    assert "community metric set" in done.stdout and "space_compliance" in done.stdout


@pytest.mark.slow
def test_unknown_id_and_file_are_clear_errors(tmp_path):
    done = socnav("sim", "--crowd", str(ZARA), "--replace", "999")
    assert done.returncode == 2 and "no pedestrian 999 in crowds_zara01.txt" in done.stderr
    assert "Traceback" not in done.stderr
    done = socnav("sim", "--crowd", str(tmp_path / "none.txt"), "--replace", "1")
    assert done.returncode == 2 and "none.txt" in done.stderr and "Traceback" not in done.stderr
    done = socnav("sim", "--replace", "1")
    assert done.returncode == 2 and "--crowd" in done.stderr
