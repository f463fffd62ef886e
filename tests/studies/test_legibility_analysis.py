"""The Figure 5.8 analysis of response rows."""

import json

import numpy as np
import pytest

from studies.legibility.analysis import (THESIS_REFERENCE, analyse, error_rate_correlation,
                                         mixed_model, plot_fig_5_8, robust_fit)

COMPLEXITIES = np.linspace(1.585, 4.25, 15)


def _rows(slope=0.03, participants=30, seed=0, error=0.15):
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(participants):
        offset = rng.normal(0.0, 0.03)
        for i, c in enumerate(COMPLEXITIES):
            duration = 6.0 + i * 0.6
            rows.append({
                "participant_id": f"p{p}", "stimulus_id": f"s{i}", "complexity": float(c),
                "duration_s": duration, "passing_time_s": (0.4 + 0.05 * c) * duration,
                "correct": bool(rng.random() > error),
                "response_s": (0.2 + slope * c + offset + rng.normal(0.0, 0.03)) * duration,
                "answer": "left", "ignored": object(),
            })
    return rows


@pytest.fixture(scope="module")
def result():
    return analyse(_rows())


def test_recovers_a_positive_slope(result):
    fit = result["correct_time_fit"]
    assert result["status"] == "ok"
    assert fit["status"] == "ok" and fit["method"].startswith("RLM")
    assert fit["slope"] > 0 and fit["p"] < 0.01 and fit["p_t"] < 0.01 and fit["t"] > 3
    assert fit["slope"] == pytest.approx(0.03, abs=0.01)
    band = fit["band"]
    assert len(band["x"]) == len(band["fit"]) == len(band["lower"]) == 50
    assert all(lo <= f <= hi for lo, f, hi in zip(band["lower"], band["fit"], band["upper"]))
    assert band["x"][0] == pytest.approx(COMPLEXITIES[0])


def test_per_stimulus_summaries(result):
    stimuli = result["stimuli"]
    assert len(stimuli) == 15 and result["n_participants"] == 30 and result["n_rows"] == 450
    first = stimuli[0]
    assert first["n_responses"] == 30
    assert 0.0 <= first["error_rate"] <= 1.0
    assert first["passing_time_norm"] == pytest.approx(0.4 + 0.05 * COMPLEXITIES[0])
    assert first["median_correct_time_norm"] == pytest.approx(
        first["median_correct_time_s"] / first["duration_s"])
    assert [s["complexity"] for s in stimuli] == sorted(s["complexity"] for s in stimuli)


def test_passing_time_and_error_rate(result):
    passing = result["passing_time_fit"]
    assert passing["status"] == "ok" and passing["slope"] == pytest.approx(0.05, abs=1e-6)
    assert passing["ols"]["slope"] == pytest.approx(0.05, abs=1e-6)
    err = result["error_rate"]
    assert err["status"] == "ok"
    assert err["pearson_r2"] == pytest.approx(err["pearson_r"] ** 2)
    for key in ("pearson_p", "spearman_rho", "spearman_p"):
        assert err[key] is not None


def test_mixed_model_runs(result):
    mm = result["mixed_model"]
    assert mm["status"] == "ok", mm["message"]
    assert mm["n_groups"] == 30 and mm["n_obs"] > 300
    assert mm["slope"] > 0 and mm["p"] < 0.01 and mm["slope_se"] > 0
    assert mm["z"] == pytest.approx(mm["slope"] / mm["slope_se"])
    pooled = mm["pooled_ols_cluster"]
    assert pooled["status"] == "ok" and pooled["slope"] == pytest.approx(mm["slope"], abs=0.01)


def test_mixed_model_without_a_participant_effect_reports_instead_of_raising():
    rows = _rows(participants=12, seed=4)
    rng = np.random.default_rng(1)
    for r in rows:  # no per-participant offset at all: the group variance is ~0
        r["response_s"] = (0.2 + 0.03 * r["complexity"] + rng.normal(0, 0.03)) * r["duration_s"]
    mm = mixed_model(rows)
    assert mm["status"] in ("ok", "not_converged")
    assert mm["pooled_ols_cluster"]["slope"] > 0
    json.dumps(analyse(rows), allow_nan=False)


def test_result_is_strict_json(result):
    text = json.dumps(result, allow_nan=False)
    assert json.loads(text)["reference"]["correct_time_fit"]["slope"] == 0.0236
    assert THESIS_REFERENCE["passing_time_fit"]["t"] == 1.93
    assert THESIS_REFERENCE["error_rate"]["p"] == 0.7185


def test_a_flat_relation_is_not_significant():
    fit = analyse(_rows(slope=0.0, seed=3))["correct_time_fit"]
    assert fit["p"] > 0.001


@pytest.mark.parametrize("rows", [
    [],
    _rows()[:3],                                     # one participant, three stimuli
    [dict(r, complexity=2.0) for r in _rows(participants=3)],   # constant complexity
    [dict(r, correct=False) for r in _rows(participants=3)],    # nobody is ever right
    [{"participant_id": "p"}, {"foo": 1}, "not a row"],          # garbage
    [dict(r, response_s=float("nan")) for r in _rows(participants=2)],
])
@pytest.mark.slow
def test_degenerate_input_gives_a_status_not_an_exception(rows, tmp_path):
    out = analyse(rows)
    assert out["status"] in ("ok", "insufficient_data")
    json.dumps(out, allow_nan=False)
    assert out["messages"]
    plot_fig_5_8(out, tmp_path / "degenerate.png")


def test_one_stimulus_is_insufficient():
    out = analyse([r for r in _rows() if r["stimulus_id"] == "s0"])
    assert out["status"] == "insufficient_data"
    assert out["correct_time_fit"]["status"] == "insufficient_data"
    assert out["mixed_model"]["status"] == "insufficient_data"


def test_too_few_groups_for_the_mixed_model():
    mm = mixed_model(_rows(participants=2))
    assert mm["status"] == "insufficient_data" and mm["n_groups"] == 2


def test_constant_error_rate_has_no_correlation():
    out = error_rate_correlation([1, 2, 3, 4], [0.1, 0.1, 0.1, 0.1])
    assert out["status"] == "insufficient_data"


def test_ols_and_rlm_agree_on_clean_data():
    x = np.linspace(0, 1, 10)
    y = 2 + 3 * x + np.random.default_rng(0).normal(0, 0.01, 10)
    ols, rlm = robust_fit(x, y, method="ols"), robust_fit(x, y, method="rlm")
    assert ols["slope"] == pytest.approx(rlm["slope"], abs=0.02)
    assert ols["p"] == ols["p_t"] and rlm["p"] == rlm["p_normal"]


def test_rlm_resists_an_outlier():
    x = np.arange(10.0)
    y = 1 + 0.5 * x
    y[9] = 100.0
    assert robust_fit(x, y, method="rlm")["slope"] == pytest.approx(0.5, abs=0.05)


def test_plot_writes_png_and_svg(result, tmp_path):
    png = plot_fig_5_8(result, tmp_path / "fig.png")
    svg = plot_fig_5_8(result, tmp_path / "fig.svg")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in svg.read_bytes()[:2000]


def test_an_exact_fit_has_a_slope_and_says_it_has_no_test(tmp_path):
    """Points exactly on a line: some releases give a standard error of 0 (t and p undefined),
    others 1e-17 (t of 1e15); both are the status "exact fit: no test", never a crash."""
    x = np.linspace(1.585, 4.25, 8)
    for method in ("rlm", "ols"):
        fit = robust_fit(x, 0.4 + 0.05 * x, method=method)
        assert fit["status"] == "ok" and fit["test_status"] == "exact_fit"
        assert fit["slope"] == pytest.approx(0.05) and fit["band"]["fit"]
        assert all(not np.isfinite(fit[k]) for k in ("t", "p", "p_normal", "p_t"))
        assert fit["message"].startswith("exact fit: no test")
    noisy = robust_fit(x, 0.4 + 0.05 * x + np.random.default_rng(0).normal(0, 0.01, x.size))
    assert noisy["test_status"] == "ok" and np.isfinite(noisy["t"]) and noisy["message"] == ""
    rows = [dict(r, passing_time_s=(0.4 + 0.05 * r["complexity"]) * r["duration_s"])
            for r in _rows(participants=4)]
    out = analyse(rows)
    assert out["passing_time_fit"]["test_status"] == "exact_fit"
    assert out["passing_time_fit"]["t"] is None and out["passing_time_fit"]["ols"]["p"] is None
    assert any(m.startswith("passing_time_fit: exact_fit: exact fit: no test") for m in out["messages"])
    json.dumps(out, allow_nan=False)
    png = plot_fig_5_8(out, tmp_path / "exact.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
