"""``socnav bench scn-crowd --quick`` writes results.json with the documented keys and the figures."""

from __future__ import annotations

import json

import pytest
from socnav.cli import main
from studies.scn.crowd import EXPERIMENTS, CrowdResults


@pytest.mark.slow
def test_quick_crowd_study_writes_results_and_figures(tmp_path, capsys):
    pytest.importorskip("torch")  # SCN plans with the learned model by default
    out = tmp_path / "crowd"
    assert main(["bench", "scn-crowd", "--quick", "--scenarios", "2", "--out", str(out),
                 "--workers", "1", "--no-progress", "--entropy-model", "analytic",
                 "--diameter", "6"]) == 0
    text = capsys.readouterr().out
    assert "1SCNv3SF" in text and "paired t-test" in text
    data = json.loads((out / "results.json").read_text())
    assert data["study"] == "scn-crowd" and data["scenarios"] == 2
    assert set(data["times"]) == {"4SF", "1SCNv3SF", "3SF"}
    assert set(data["entropy_profile"]) == set(EXPERIMENTS)
    assert set(data["time_tests"]) == {"1SCNv3SF-4SF", "1SCNv3SF-3SF"}
    assert set(data["time_tests_unpaired"]) == set(data["time_tests"])
    assert data["diameter"] == 6.0 and "on a 6 m circle" in text
    assert data["scn_params"]["warmup_steps"] == 5
    assert data["scn_params"]["model"] == "learned"  # chapter 4's SCN by default
    assert "SCN plans with the learned seq2seq model" in text
    assert data["entropy_model"] == "analytic" and "NAMED VARIANT: chapter 3's analytic" in text
    for profile in data["entropy_profile"].values():
        assert all(h >= 0 for h in profile)
    # 3 strands hold fewer strategies than 4: the B_3 experiments start lower
    assert data["entropy_profile"]["3SF"][0] < data["entropy_profile"]["4SF"][0]
    assert data["entropy_profile"]["1SCNv3SF-1SCN"][0] == data["entropy_profile"]["3SF"][0]
    assert CrowdResults.from_dict(data).to_dict() == data
    # agent 0 (SCN, or its SF stand-in) scored by the community metric set
    assert "community metric set (Francis et al. 2023)" in text
    assert set(data["community"]) == {"4SF", "1SCNv3SF"}
    scn = data["community"]["1SCNv3SF"]
    assert scn["path_length"] > 0 and 0 <= scn["agent_spl"] <= scn["agent_success"] <= 1
    for name in ("scn_crowd_time.png", "scn_crowd_entropy.svg"):
        assert (out / name).stat().st_size > 0


def test_unpaired_student_test_and_the_diameter_bound(capsys):
    from scipy import stats
    from studies.scn.statistics import independent_p

    a, b = [5.1, 6.0, 5.5, float("nan"), 6.2], [6.3, 6.9, 7.4, 6.6]
    assert independent_p(a, b) == pytest.approx(stats.ttest_ind(a[:3] + a[4:], b).pvalue)
    assert independent_p([1.0], b) is None and independent_p([2.0, 2.0], [2.0, 2.0]) is None
    with pytest.raises(SystemExit):
        main(["bench", "scn-crowd", "--diameter", "1"])
    assert "must be in [2, 20]" in capsys.readouterr().err
