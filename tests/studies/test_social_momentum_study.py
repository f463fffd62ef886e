"""The section 5.3.1 study end to end: quick mode, results.json, figures, report and CLI.

``run_study`` returns a typed :class:`StudyResults`; the structure tests read its JSON form
(``to_dict()``, what ``results.json`` holds).
"""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from planners.errors import SocnavError
from planners.policies import available
from studies.social_momentum import (THESIS_TABLE_5_1, Claim, StudyError, StudyResults,
                                     evaluate_claims, format_report, run_study, scenario_seed)

ROOT = Path(__file__).resolve().parents[2]
THESIS_PLANNERS = ("SM", "SF", "ORCA")
REQUIRED_KEYS = {"complexity", "path_irregularity", "ttests", "lower_bound", "collisions",
                 "wall_seconds"}


def _planners():
    """The study's planners; all three must be registered."""
    assert {"sm", "sf", "orca"} <= set(available())
    return THESIS_PLANNERS


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    results = run_study(quick=True, out=out, workers=2, progress=False, planners=_planners())
    return results, out


def _finite(value):
    return isinstance(value, (int, float)) and math.isfinite(value)


def test_quick_results_have_the_documented_structure(quick):
    record, _ = quick
    assert isinstance(record, StudyResults)
    results = record.to_dict()
    labels = _planners()
    sizes = ["3", "4", "5", "6"]
    assert REQUIRED_KEYS <= set(results)
    assert results["config"]["scenarios"] == 10 and results["config"]["quick"]
    for metric in ("complexity", "path_irregularity"):
        assert list(results[metric]) == list(labels)
        for label in labels:
            assert list(results[metric][label]) == sizes
            for cell in results[metric][label].values():
                assert set(cell) == {"mean", "sd"}
                assert _finite(cell["mean"]) and _finite(cell["sd"])
                assert cell["mean"] >= 0.0
    pairs = {f"{labels[0]}-{other}" for other in labels[1:]}
    assert len(results["ttests"]) == 2 * 4 * len(pairs)
    for row in results["ttests"]:
        assert set(row) == {"metric", "n", "pair", "t", "p"}
        assert row["metric"] in ("complexity", "path_irregularity")
        assert row["n"] in (3, 4, 5, 6) and row["pair"] in pairs
        assert _finite(row["t"]) and 0.0 <= row["p"] <= 1.0
    assert set(results["lower_bound"]) == set(sizes)
    assert all(_finite(v) and v > 0 for v in results["lower_bound"].values())
    for label in labels:
        assert set(results["collisions"][label]) == set(sizes)
        assert all(isinstance(v, int) and v >= 0 for v in results["collisions"][label].values())
    assert _finite(results["wall_seconds"]) and results["wall_seconds"] > 0


def test_quick_writes_results_json_and_figures(quick):
    results, out = quick
    with (out / "results.json").open() as handle:
        saved = json.load(handle)
    assert REQUIRED_KEYS <= set(saved)
    assert saved == results.to_dict()
    assert list(saved) == list(results.to_dict())
    assert saved["files"][0] == str(out / "results.json")
    for name in ("fig_5_5_complexity", "fig_5_6_path_irregularity"):
        for suffix in (".png", ".svg"):
            path = out / (name + suffix)
            assert path.is_file() and path.stat().st_size > 1000, path
    assert (out / "fig_5_5_complexity.png").read_bytes()[:4] == b"\x89PNG"
    assert b"<svg" in (out / "fig_5_6_path_irregularity.svg").read_bytes()[:2000]


def test_results_json_reads_back_to_the_same_record_and_report(quick):
    results, out = quick
    saved = json.loads((out / "results.json").read_text())
    again = StudyResults.from_dict(saved)
    assert again.to_dict() == saved
    assert json.loads(json.dumps(again.to_dict())) == saved
    assert format_report(again) == format_report(results)
    assert again.cells == results.cells and again.ttests == results.ttests
    assert again.lower_bounds == results.lower_bounds and again.claims == results.claims


def test_records_answer_by_planner_and_size(quick):
    results, _ = quick
    assert results.labels == list(THESIS_PLANNERS) and results.sizes == [3, 4, 5, 6]
    cell = results.cells["SM"][4]
    assert cell.episodes == 10 and len(cell.samples["complexity"]) == 10
    assert results.mean("complexity", "SM", 4) == cell.summaries["complexity"].mean
    test = results.find_test("complexity", 4, "SM-SF")
    assert test is not None and (test.reference, test.other, test.pair) == ("SM", "SF", "SM-SF")
    assert results.find_test("complexity", 4, "SF-SM") is None
    claims = evaluate_claims(results)
    assert all(isinstance(c, Claim) for c in claims) and tuple(claims) == results.claims


def test_lower_bound_is_log2_3_for_antipodal_scenarios(quick):
    results, _ = quick
    for bound in results.lower_bounds.values():
        assert bound.mean == pytest.approx(math.log2(3))
        assert bound.minimum == bound.maximum == pytest.approx(math.log2(3))


def test_report_names_the_thesis_values_and_the_claims(quick):
    results, _ = quick
    report = format_report(results)
    assert "Paired t-tests" in report and "Lower Bound" in report and "Wall time" in report
    assert "Claims of section 5.3.1.3" in report
    assert "-11.561" in report  # Table 5.1, 6 agents, SM-SF, complexity
    assert len(results.claims) >= 6
    assert all(c.reproduced in (True, False) for c in results.claims)


def test_same_scenarios_for_every_worker_count(tmp_path):
    kwargs = dict(scenarios=2, agents=(3, 4), seed=7, progress=False, planners=_planners())
    one = run_study(workers=1, **kwargs)
    two = run_study(workers=2, out=tmp_path, **kwargs)
    assert one.to_dict()["samples"] == two.to_dict()["samples"]
    seeds = one.to_dict()["config"]["scenario_seeds"]
    assert seeds["3"] == [scenario_seed(7, 3, s) for s in range(2)]
    assert len(set(seeds["3"] + seeds["4"])) == 4
    assert one.files == () and len(two.files) == 5


def test_unregistered_planner_is_named():
    with pytest.raises(StudyError, match="NOPE") as info:
        run_study(scenarios=2, agents=(3,), planners=("ORCA", "NOPE"), progress=False)
    assert isinstance(info.value, SocnavError)


@pytest.mark.parametrize("kwargs", [dict(agents=(1,)), dict(agents=()), dict(scenarios=1),
                                    dict(workers=0)])
def test_bad_arguments_raise_study_errors(kwargs):
    with pytest.raises(StudyError):
        run_study(progress=False, planners=("ORCA",), **kwargs)


def test_thesis_table_is_complete():
    assert len(THESIS_TABLE_5_1) == 16
    assert {(r["n"], r["pair"]) for r in THESIS_TABLE_5_1} == {
        (n, p) for n in (3, 4, 5, 6) for p in ("SM-SF", "SM-ORCA")}


def _socnav(*args, timeout=120):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "socnav", "bench", "social-momentum", *args],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)


def test_cli_quick_end_to_end(tmp_path):
    assert _planners() == THESIS_PLANNERS
    out = tmp_path / "cli"
    done = _socnav("--quick", "--out", str(out), "--workers", "2", "--no-progress")
    assert done.returncode == 0, done.stderr
    assert "Paired t-tests" in done.stdout and "Claims of section 5.3.1.3" in done.stdout
    assert str(out / "results.json") in done.stdout
    assert json.loads((out / "results.json").read_text())["config"]["quick"] is True


@pytest.mark.parametrize("agents", ["x", "3,x", "1,3", "3,3", ""])
def test_cli_rejects_bad_agents(agents, tmp_path):
    done = _socnav("--quick", "--agents", agents, "--out", str(tmp_path / "bad"), timeout=60)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert "--agents" in done.stderr
    assert not (tmp_path / "bad").exists()
