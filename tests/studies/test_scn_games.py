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
    assert "NAMED VARIANT 'stay'" in text and "livelock" in text
    for path, actions in ((out, "thesis"), (out / "stay", "stay")):
        data = json.loads((path / "results.json").read_text())
        assert data["study"] == "scn-games" and data["config"]["actions"] == actions
        cell = data["cells"]["3"]
        games = cell["games"]
        for planner in ("scn", "greedy"):
            assert set(cell["outcomes"][planner]) == {"completed", "deadlock", "livelock"}
            assert sum(cell["outcomes"][planner].values()) == games
        assert cell["collisions"] == {"scn": 0, "greedy": 0}
        done, every = cell["analyses"]["completed"], cell["analyses"]["all"]
        assert every["pairs"] == games
        assert done["pairs"] <= min(o["completed"] for o in cell["outcomes"].values())
        for key in ("entropy", "progress", "time", "free"):
            assert set(every[key]) >= {"mean_a", "mean_b", "t", "p", "pairs", "stars"}
        assert set(every["entropy_profile"]) == {"scn", "greedy"}
        assert len(every["entropy_tests"]) == len(every["entropy_profile"]["scn"])
        assert GamesResults.from_dict(data).to_dict() == data
        for name in ("scn_games_n3.png", "scn_games_times.png", "scn_games_times.svg"):
            assert (path / name).stat().st_size > 0
    assert (out / "scn_games_actions_n3.png").stat().st_size > 0
    assert "completion SCN / GREEDY" in (out / "actions.txt").read_text()


def test_unfinished_games_are_censored_in_the_all_games_analysis():
    """The stay variant freezes GREEDY: the thesis' analysis drops those games, the all-games
    one counts each unfinished agent's time to destination as max_rounds."""
    from studies.scn import run_games_study

    res = run_games_study(games=6, agents=(3,), actions="stay", workers=1, progress=False,
                          max_rounds=20)
    cell = res.cells[3]
    unfinished = cell.games - cell.outcomes["greedy"]["completed"]
    assert unfinished > 0  # seed 0's first games: GREEDY freezes head-on
    assert cell.analyses["all"].pairs == 6 > cell.completed.pairs
    spread = cell.analyses["all"].time_spread["greedy"]
    assert spread.p75 == 20  # unfinished agents censored at max_rounds
    keys = {c.key for c in res.claims}
    assert {"time_n3", "time_n3_all"} <= keys


def test_bad_agents_exit_2(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "scn-games", "--agents", "1"])
    assert exit_.value.code == 2
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "scn-games", "--actions", "wait"])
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


def test_scn_antipodal_bench_reports_outcomes(tmp_path, capsys):
    out = tmp_path / "ap"
    assert main(["bench", "scn-antipodal", "--agents", "3", "--seeds", "1", "--first-seed", "2",
                 "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "completed" in text and "frozen" in text
    data = json.loads((out / "results.json").read_text())
    cell = data["cells"]["3"]
    assert cell["episodes"] == 1
    assert cell["completed"] + cell["frozen"] + cell["moving"] == 1
    assert data["episodes"][0]["outcome"] in ("completed", "frozen", "moving")
