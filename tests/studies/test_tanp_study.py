"""The chapter-7 studies through the real ``socnav bench`` entry points, in quick mode."""

from __future__ import annotations

import json

import pytest

from socnav.cli import main


def _results(folder):
    return json.loads((folder / "results.json").read_text())


def test_bench_httg_quick_writes_table_7_1(tmp_path, capsys):
    out = tmp_path / "httg"
    assert main(["bench", "httg", "--quick", "--agents", "2,3", "--no-progress",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Table 7.1" in text and "thesis" in text and "Findings" in text
    data = _results(out)
    assert data["study"] == "httg" and data["quick"] is True
    rows = {row["n"]: row for row in data["rows"] if row["planner"] == "HTTG"}
    assert {row["planner"] for row in data["rows"]} == {"HTTG", "HTTG-always-on"}
    assert rows[2]["outcomes"] == 2 and rows[3]["outcomes"] == 8
    assert rows[3]["thesis_success"] == 99.75
    for key in ("success", "classes_realised", "sign_correct", "arrived", "collision_free"):
        assert 0 <= rows[2][key] <= 100
    for row in rows.values():  # realised is sign and arrival together
        assert row["classes_realised"] <= min(row["sign_correct"], row["arrived"])
    assert rows[2]["success"] == 100.0  # two agents pass on either side
    assert data["params"]["HTTG"]["dt"] == 0.1
    assert (out / "table_7_1.png").stat().st_size > 0


@pytest.mark.slow
def test_bench_httg_chomp_quick_writes_table_7_2(tmp_path, capsys):
    out = tmp_path / "chomp"
    assert main(["bench", "httg-chomp", "--quick", "--no-progress", "--out", str(out)]) == 0
    assert "Table 7.2" in capsys.readouterr().out
    data = _results(out)
    planners = {row["planner"]: row for row in data["rows"]}
    assert set(planners) == {"CHOMP", "HTTG", "HTTG-always-on"} | {
        f"CHOMP-surrogate l={w}" for w in (100, 300, 1000, 3000)}
    for row in planners.values():
        assert row["problems"] == 12 and 0 <= row["success"] <= 100 and row["seconds"] > 0
    assert planners["CHOMP"]["thesis_success"] == 78.80
    assert data["chomp_params"]["CHOMP"]["topology"] == "exact"
    # problems right at the start count as iteration 0 and are successes
    assert planners["CHOMP"]["success"] >= planners["CHOMP"]["already"] > 0
    assert planners["HTTG"]["seconds_batched"] > 0 and data["speedup"] > 0
    assert planners["HTTG"]["arrived"] >= planners["HTTG"]["success"]
    assert (out / "table_7_2.png").stat().st_size > 0


@pytest.mark.slow
def test_bench_tanp_quick_writes_fig_7_6(tmp_path, capsys):
    out = tmp_path / "tanp"
    assert main(["bench", "tanp", "--quick", "--scenarios", "2", "--agents", "2", "--workers", "1",
                 "--no-progress",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Fig. 7.6" in text and "ORCA tuned like TANP" in text
    data = _results(out)
    assert [c["condition"] for c in data["cells"]] == ["homogeneous", "straight", "intent"]
    cell = data["cells"][0]
    assert set(cell["summaries"]) == {"TANP", "TANP+additions", "ORCA"}
    assert set(cell["tests_additions"]) == set(cell["tests"])
    assert data["planners"]["TANP"]["params"]["heading"] == "velocity"  # the thesis
    assert data["planners"]["TANP+additions"]["params"]["ignore_arrived"] is True
    assert set(cell["tests"]) == {"experiment_time", "safety", "path_efficiency", "acceleration"}
    assert len(cell["samples"]["TANP"]["safety"]) == 2
    assert data["planners"]["ORCA"]["params"]["max_speed_factor"] == 1.0
    assert (out / "fig_7_6.png").stat().st_size > 0
    # the community metric set of the measured agents, beside Fig. 7.6's measures
    assert "Community metric set (Francis et al. 2023)" in text
    community = cell["community"]["TANP"]
    assert community["path_length"]["count"] == 2 and community["path_length"]["mean"] > 0
    assert 0.0 <= community["agent_spl"]["mean"] <= community["agent_success"]["mean"] <= 1.0


def test_bench_tanp_rejects_bad_arguments(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "tanp", "--scenarios", "1"])
    assert exit_.value.code == 2


#: Table 7.1's figures may move this much (percentage points) when the HTTG step is halved.
DT_TOLERANCE = 5.0


@pytest.mark.slow
def test_table_7_1_is_converged_in_the_time_step():
    from studies.tanp import protocol as P
    from studies.tanp import run_httg_study

    figures = {}
    for dt in (0.1, 0.05):
        variants = {"HTTG": P.httg_variants(dt)["HTTG"]}
        results = run_httg_study(scenarios=4, agents=[3, 4], progress=False, variants=variants)
        figures[dt] = {row.n: row for row in results.rows}
    assert figures[0.05][4].mean_steps > 1.5 * figures[0.1][4].mean_steps  # a finer step
    for n in (3, 4):
        coarse, fine = figures[0.1][n], figures[0.05][n]
        for key in ("sign_correct", "arrived", "classes_realised"):
            assert abs(getattr(coarse, key) - getattr(fine, key)) <= DT_TOLERANCE, (n, key)
        assert coarse.arrived == fine.arrived == 100.0


def test_bench_httg_takes_the_time_step(tmp_path, capsys):
    out = tmp_path / "httg"
    assert main(["bench", "httg", "--quick", "--agents", "2", "--dt", "0.05", "--no-progress",
                 "--out", str(out)]) == 0
    params = _results(out)["params"]
    for label in ("HTTG", "HTTG-always-on"):  # the 60 s cap stays 60 s
        assert params[label]["dt"] == 0.05 and params[label]["max_steps"] == 1200
    capsys.readouterr()
    for bad in ("0", "-0.1", "x", "2"):
        with pytest.raises(SystemExit) as exit_info:
            main(["bench", "httg", "--quick", "--dt", bad])
        assert exit_info.value.code == 2
