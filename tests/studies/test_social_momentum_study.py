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
import numpy as np

from studies.social_momentum import (THESIS_TABLE_5_1, Claim, PlannerSpec, StudyError,
                                     StudyResults, evaluate_claims, format_report,
                                     parse_planner_spec, run_study, scenario_seed)
from studies.social_momentum.protocol import FIELDS, TESTED_METRICS
from studies.social_momentum.statistics import cell_results, common_scenes, paired_tests

ROOT = Path(__file__).resolve().parents[2]
THESIS_PLANNERS = ("SM", "SF", "ORCA")
REQUIRED_KEYS = {"complexity", "path_irregularity", "paired", "completion", "collision_rate",
                 "common_scenes", "population", "lower_bound", "collisions", "orca_sensitivity",
                 "wall_seconds"}


def _planners():
    """The study's planners; all three must be registered."""
    assert {"sm", "sf", "orca"} <= set(available())
    return THESIS_PLANNERS


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    results = run_study(quick=True, scenarios=5, out=out, workers=2, progress=False,
                        planners=_planners())
    return results, out


def _finite(value):
    return isinstance(value, (int, float)) and math.isfinite(value)


@pytest.mark.slow
def test_quick_results_have_the_documented_structure(quick):
    record, _ = quick
    assert isinstance(record, StudyResults)
    results = record.to_dict()
    labels = _planners()
    sizes = ["3", "4", "5", "6"]
    assert REQUIRED_KEYS <= set(results)
    assert results["config"]["scenarios"] == 5 and results["config"]["quick"]
    for metric in ("complexity", "path_irregularity"):
        assert list(results[metric]) == list(labels)
        for label in labels:
            assert list(results[metric][label]) == sizes
            for n, cell in results[metric][label].items():
                assert set(cell) == {"mean", "sd", "scenes"}
                assert cell["scenes"] == results["common_scenes"][n]
                assert _finite(cell["mean"]) and _finite(cell["sd"])
                assert cell["mean"] >= 0.0
    for label in labels:
        for n in sizes:
            assert 0.0 <= results["completion"][label][n] <= 1.0
            assert results["common_scenes"][n] <= results["completed"][label][n]
            assert results["completion"][label][n] == results["completed"][label][n] / 5
    pairs = {f"{a}_vs_{b}" for i, a in enumerate(labels) for b in labels[i + 1:]}
    assert set(results["paired"]) == pairs
    for per_size in results["paired"].values():
        assert list(per_size) == sizes
        for n, per_metric in per_size.items():
            assert set(per_metric) == set(TESTED_METRICS)
            for row in per_metric.values():
                assert set(row) == {"t", "p", "wilcoxon_p", "effect_size", "scenes"}
                assert row["scenes"] == results["common_scenes"][n]
                assert _finite(row["t"]) and 0.0 <= row["p"] <= 1.0
                assert 0.0 <= row["wilcoxon_p"] <= 1.0
    config = results["config"]
    assert config["planners"] == list(labels)
    assert config["SM"]["planner"] == "sm" and config["SM"]["params"]["unestablished"] == "zero"
    assert config["ORCA"]["params"]["boundary"] == "obstacle"
    assert results["orca_sensitivity"] is None  # run_study's default; the CLI runs it
    assert set(results["lower_bound"]) == set(sizes)
    assert all(_finite(v) and v > 0 for v in results["lower_bound"].values())
    for label in labels:
        assert set(results["collisions"][label]) == set(sizes)
        assert all(isinstance(v, int) and v >= 0 for v in results["collisions"][label].values())
    assert _finite(results["wall_seconds"]) and results["wall_seconds"] > 0


@pytest.mark.slow
def test_quick_writes_results_json_and_figures(quick):
    results, out = quick
    with (out / "results.json").open() as handle:
        saved = json.load(handle)
    assert REQUIRED_KEYS <= set(saved)
    assert saved == results.to_dict()
    assert list(saved) == list(results.to_dict())
    assert saved["files"][0] == str(out / "results.json")
    for name in ("fig_5_5_complexity", "fig_5_6_path_irregularity", "community_metrics"):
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
    assert cell.episodes == 5 and len(cell.samples["complexity"]) == 5
    assert results.mean("complexity", "SM", 4) == cell.summaries["complexity"].mean
    test = results.find_test("complexity", 4, "SM_vs_SF")
    assert test is not None and (test.reference, test.other, test.pair) == ("SM", "SF",
                                                                            "SM_vs_SF")
    assert results.find_test("complexity", 4, "SM-SF") == test  # Table 5.1's name
    assert results.find_test("complexity", 4, "SF_vs_SM") is None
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
    assert "Paired tests" in report and "Lower Bound" in report and "Wall time" in report
    assert "Claims of section 5.3.1.3" in report
    assert "-11.561" in report  # Table 5.1, 6 agents, SM-SF, complexity
    for reading in ("divergence_variation", "excess_turning", "mean_divergence"):
        assert reading in report
    assert len(results.claims) >= 6
    assert all(c.reproduced in (True, False) for c in results.claims)
    assert all("completed" in c.population for c in results.claims)


def test_the_community_metric_set_is_reported_over_the_common_scenes(quick):
    results, out = quick
    report = format_report(results)
    assert "Community metric set (Francis et al. 2023)" in report
    assert "minimum_time_to_collision" in report and "ADDITIONS that ignore wall contact" in report
    saved = json.loads((out / "results.json").read_text())
    for name in ("community_agent_spl", "community_jerk_avg", "community_success"):
        assert name in saved["metrics"]
    cell = results.cells["SM"][4]
    spl = cell.summaries["community_agent_spl"]
    assert spl.episodes == results.common_scenes[4] and 0.0 < spl.mean <= 1.0
    # Francis et al.'s success counts the wall contact every antipodal arrival makes
    assert cell.summaries["community_success"].mean == 0.0


def _rows(complexity, arrivals):
    rows = np.zeros((len(complexity), len(FIELDS)))
    rows[:, FIELDS.index("complexity")] = complexity
    rows[:, FIELDS.index("path_irregularity")] = complexity
    rows[:, FIELDS.index("arrivals")] = arrivals
    return rows


def test_statistics_use_only_the_scenes_every_planner_completed():
    # B timed out in scene 2 with a truncated braid of 0.5 (below any complete braid): that
    # scene leaves A's and B's means and every test; completion counts it
    data = {"A": {3: _rows([2.0, 3.0, 9.0, 2.5], [3, 3, 3, 3])},
            "B": {3: _rows([1.0, 2.2, 0.5, 1.4], [3, 3, 2, 3])}}
    common = common_scenes(data, 3)
    assert common.tolist() == [True, True, False, True]
    a = cell_results(data["A"][3], 3, common)
    b = cell_results(data["B"][3], 3, common)
    assert a.summaries["complexity"].mean == pytest.approx(2.5)
    assert a.summaries["complexity"].episodes == 3
    assert b.summaries["complexity"].mean == pytest.approx(4.6 / 3)
    assert b.summaries_all["complexity"].mean == pytest.approx(5.1 / 4)  # with the truncated one
    assert (a.completion, b.completion) == (1.0, 0.75)
    (row,) = [t for t in paired_tests(data, ["A", "B"], [3]) if t.metric == "complexity"]
    assert row.scenes == 3 and row.pair == "A_vs_B"
    diff = np.array([1.0, 0.8, 1.1])
    assert row.t == pytest.approx(diff.mean() / (diff.std(ddof=1) / np.sqrt(3)))
    assert row.effect_size == pytest.approx(diff.mean() / diff.std(ddof=1))
    assert row.wilcoxon_p is not None and 0 < row.wilcoxon_p <= 1


def test_planner_specs_parse_labels_names_and_parameters():
    assert parse_planner_spec("SMT=sm:n_headings=31,lam=0.6,normalise=none") == PlannerSpec(
        "SMT", "sm", {"n_headings": 31, "lam": 0.6, "normalise": "none"})
    assert parse_planner_spec("SM-KR") == PlannerSpec("SM-KR", "sm-kr", {})
    assert parse_planner_spec("ORCA=orca:boundary=none,pref_noise=0") == PlannerSpec(
        "ORCA", "orca", {"boundary": "none", "pref_noise": 0})
    for bad in ("=sm", "SM=", "SM=sm:lam", "SM:lam=1"):
        with pytest.raises(StudyError):
            parse_planner_spec(bad)


@pytest.mark.slow
def test_same_scenarios_for_every_worker_count(tmp_path):
    kwargs = dict(scenarios=2, agents=(3, 4), seed=7, progress=False, planners=_planners())
    one = run_study(workers=1, **kwargs)
    two = run_study(workers=2, out=tmp_path, **kwargs)
    assert one.to_dict()["samples"] == two.to_dict()["samples"]
    seeds = one.to_dict()["config"]["scenario_seeds"]
    assert seeds["3"] == [scenario_seed(7, 3, s) for s in range(2)]
    assert len(set(seeds["3"] + seeds["4"])) == 4
    assert one.files == () and len(two.files) == 7  # results.json + 3 figures as PNG and SVG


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


@pytest.mark.slow
def test_cli_quick_end_to_end(tmp_path):
    assert _planners() == THESIS_PLANNERS
    out = tmp_path / "cli"
    done = _socnav("--quick", "--out", str(out), "--workers", "2", "--no-progress",
                   "--agents", "3,4", "--sensitivity-scenarios", "1")
    assert done.returncode == 0, done.stderr
    assert "Paired tests" in done.stdout and "Claims of section 5.3.1.3" in done.stdout
    assert str(out / "results.json") in done.stdout
    saved = json.loads((out / "results.json").read_text())
    assert saved["config"]["quick"] is True and saved["config"]["planners"] == ["SM", "SF", "ORCA"]
    table = saved["orca_sensitivity"]
    assert table["scenarios"] == 1 and len(table["cells"]) == 4 * 3 * 2
    assert {(c["time_horizon"], c["noise"]) for c in table["cells"]} == {
        (h, s) for h in (0.5, 1.0, 2.0, 5.0) for s in (0.0, 0.2, 0.5)}
    assert all(0.0 <= c["completion"] <= 1.0 for c in table["cells"])
    assert "ORCA sensitivity" in done.stdout


@pytest.mark.slow
def test_cli_planner_variants_side_by_side(tmp_path):
    out = tmp_path / "variants"
    done = _socnav("--quick", "--scenarios", "2", "--agents", "3", "--out", str(out),
                   "--workers", "1", "--no-progress", "--sensitivity-scenarios", "0",
                   "--planner", "SM=sm", "--planner", "KR=sm-kr:lam=0.4",
                   "--planner", "ORCA=orca")
    assert done.returncode == 0, done.stderr
    saved = json.loads((out / "results.json").read_text())
    assert list(saved["complexity"]) == ["SM", "KR", "ORCA"]
    assert saved["config"]["KR"] == {"planner": "sm-kr", "params": {
        **saved["config"]["SM"]["params"], "lam": 0.4, "unestablished": "keep_right"}}
    assert set(saved["paired"]) == {"SM_vs_KR", "SM_vs_ORCA", "KR_vs_ORCA"}
    assert saved["orca_sensitivity"] is None
    assert "an ADDITION to the thesis" in done.stdout


@pytest.mark.parametrize("spec", ["SM=nope", "SM=sm:lam=7", "SM=sm:lam"])
@pytest.mark.slow
def test_cli_rejects_bad_planners(spec, tmp_path):
    done = _socnav("--quick", "--planner", spec, "--out", str(tmp_path / "bad"), timeout=60)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr and "error" in done.stderr


@pytest.mark.slow
@pytest.mark.parametrize("agents", ["x", "3,x", "1,3", "3,3", ""])
def test_cli_rejects_bad_agents(agents, tmp_path):
    done = _socnav("--quick", "--agents", agents, "--out", str(tmp_path / "bad"), timeout=60)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    assert "--agents" in done.stderr
    assert not (tmp_path / "bad").exists()
