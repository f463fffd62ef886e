"""``socnav bench scn-games --quick`` writes results.json with the documented keys and the figures."""

from __future__ import annotations

import json

import pytest

from socnav.cli import main
from studies.scn.records import GamesResults
from studies.sweep import run_tasks, task_seed


@pytest.mark.slow
def test_quick_games_study_writes_results_and_figures(tmp_path, capsys):
    out = tmp_path / "games"
    assert main(["bench", "scn-games", "--quick", "--agents", "3", "--out", str(out),
                 "--workers", "1", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "time to get free" in text and "GREEDY" in text
    data = json.loads((out / "results.json").read_text())
    assert data["study"] == "scn-games"
    cell = data["cells"]["3"]
    for key in ("entropy", "progress", "time", "free"):
        assert set(cell[key]) >= {"mean_a", "mean_b", "t", "p", "pairs", "stars"}
    assert set(cell["entropy_profile"]) == {"scn", "greedy"}
    assert cell["collisions"] == {"scn": 0, "greedy": 0}
    assert cell["pairs"] + max(cell["deadlocks"].values()) >= 1
    assert len(cell["entropy_tests"]) == len(cell["entropy_profile"]["scn"])
    assert GamesResults.from_dict(data).to_dict() == data
    for name in ("scn_games_n3.png", "scn_games_times.png", "scn_games_times.svg"):
        assert (out / name).stat().st_size > 0


def test_bad_agents_exit_2(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "scn-games", "--agents", "1"])
    assert exit_.value.code == 2


def _square(x: int) -> int:
    return x * x


def test_sweep_same_results_with_any_worker_count():
    tasks = list(range(7))
    assert run_tasks(_square, tasks, workers=1, progress=False) == [t * t for t in tasks]
    assert run_tasks(_square, tasks, workers=2, progress=False) == [t * t for t in tasks]
    assert task_seed(0, 3, 1) == task_seed(0, 3, 1) != task_seed(0, 3, 2)


@pytest.mark.slow
def test_ray_backend_gives_the_local_results():
    """A local Ray instance (Ray is a test dependency) gives the process pool's results."""
    from studies.scn import run_games_study

    local = run_games_study(games=4, agents=(3,), workers=2, progress=False).to_dict()
    remote = run_games_study(games=4, agents=(3,), ray="local", progress=False).to_dict()
    for d in (local, remote):
        d.pop("wall_seconds")
        d["config"].pop("backend")
    assert local == remote
