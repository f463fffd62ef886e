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
    assert {row["planner"] for row in data["rows"]} == {"HTTG", "HTTG-settle"}
    assert rows[2]["outcomes"] == 2 and rows[3]["outcomes"] == 8
    assert rows[3]["thesis_success"] == 99.75
    for key in ("success", "classes_realised", "arrived", "collision_free", "mean_steps",
                "seconds_per_scene"):
        assert 0 <= rows[2][key] <= 100 or key in ("mean_steps", "seconds_per_scene")
    assert rows[2]["success"] == 100.0  # two agents pass on either side
    assert (out / "table_7_1.png").stat().st_size > 0


def test_bench_httg_chomp_quick_writes_table_7_2(tmp_path, capsys):
    out = tmp_path / "chomp"
    assert main(["bench", "httg-chomp", "--quick", "--no-progress", "--out", str(out)]) == 0
    assert "Table 7.2" in capsys.readouterr().out
    data = _results(out)
    planners = {row["planner"]: row for row in data["rows"]}
    assert set(planners) == {"CHOMP", "HTTG", "HTTG-settle"}
    for row in planners.values():
        assert row["problems"] == 12 and 0 <= row["success"] <= 100 and row["seconds"] > 0
    assert planners["CHOMP"]["thesis_success"] == 78.80
    assert planners["HTTG"]["seconds_batched"] > 0 and data["speedup"] > 0
    assert (out / "table_7_2.png").stat().st_size > 0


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
    assert set(cell["summaries"]) == {"TANP", "ORCA"}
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
