"""Quality measures on hand-built trajectories with known answers, and on real episodes."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planners import metrics
from planners.metrics import (average_acceleration, collision_onsets, counted_segments, energy,
                              episode_metrics,
                              experiment_time, minimum_clearance, path_efficiency,
                              path_irregularity, path_lengths, times_to_goal,
                              topological_complexity)
from planners.scenarios import antipodal
from planners.sim import simulate


def one_agent(points):
    """``(k, 2)`` waypoints -> ``(k, 1, 2)`` positions of one agent."""
    return np.asarray(points, dtype=float)[:, None, :]


def resample(points, per_segment):
    """Subdivide every segment of a polyline into ``per_segment`` equal pieces."""
    points = np.asarray(points, dtype=float)
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        for k in range(1, per_segment + 1):
            out.append(a + (b - a) * k / per_segment)
    return np.array(out)


DETOUR = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]
DETOUR_PI = math.pi / (2.0 * math.sqrt(2.0))  # U = pi/4 + pi/4 + pi/2 over L = 2 sqrt 2


def test_straight_line_has_no_irregularity_and_full_efficiency():
    pos = one_agent(resample([[-2.0, 1.0], [2.0, -1.0]], 40))
    goal = np.array([[2.0, -1.0]])
    assert path_irregularity(pos, goal)[0] == pytest.approx(0.0, abs=1e-12)
    assert path_efficiency(pos)[0] == pytest.approx(1.0)
    assert path_lengths(pos)[0] == pytest.approx(math.hypot(4.0, 2.0))


def test_detour_of_known_geometry():
    goal = np.array([[2.0, 0.0]])
    for per_segment in (1, 7, 100):
        pos = one_agent(resample(DETOUR, per_segment))
        assert path_irregularity(pos, goal)[0] == pytest.approx(DETOUR_PI, rel=1e-9)
        assert path_efficiency(pos)[0] == pytest.approx(2.0 / (2.0 * math.sqrt(2.0)))


def test_turning_back_counts_both_rotations():
    # Goal at x = 2; the agent first walks 1 m away (divergence pi), then turns back (pi).
    pos = one_agent([[0.0, 0.0], [-1.0, 0.0], [2.0, 0.0]])
    assert path_irregularity(pos, np.array([[2.0, 0.0]]))[0] == pytest.approx(2 * math.pi / 4)


def test_stationary_samples_change_nothing():
    goal = np.array([[2.0, 0.0]])
    moving = resample(DETOUR, 5)
    paused = np.vstack([moving[:1], moving[:1], moving[:4], moving[3:4], moving[3:4], moving[4:]])
    assert path_irregularity(one_agent(paused), goal)[0] == pytest.approx(DETOUR_PI)
    assert math.isnan(path_irregularity(one_agent([[0.0, 0.0]] * 3), goal)[0])  # never moved


def test_turning_to_a_new_goal_is_not_unnecessary():
    pos = one_agent([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 0.5], [1.0, 1.0]])
    goals = np.array([[[1.0, 0.0]]] * 2 + [[[1.0, 1.0]]] * 3)  # changes at sample 2
    assert path_irregularity(pos, goals)[0] == pytest.approx(0.0, abs=1e-12)
    # Against the final goal only, the first leg diverges by 45 degrees and more.
    assert path_irregularity(pos, np.array([[1.0, 1.0]]))[0] > 0.5


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=2, max_size=6),
       st.integers(2, 5))
def test_irregularity_does_not_depend_on_sampling(waypoints, per_segment):
    points = np.array(waypoints, dtype=float)
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    goal = points[-1] + np.array([0.37, -0.21])  # never on the path's vertices
    if np.any(steps < 1e-3):
        return
    coarse = path_irregularity(one_agent(points), goal[None, :])[0]
    fine = path_irregularity(one_agent(resample(points, per_segment)), goal[None, :])[0]
    # Exact unless a segment passes (almost) through the goal, where phi jumps by pi.
    to_goal = goal - points[:-1]
    seg = np.diff(points, axis=0)
    cross = np.abs(seg[:, 0] * to_goal[:, 1] - seg[:, 1] * to_goal[:, 0]) / steps
    if np.any(cross < 1e-3):
        return
    assert fine == pytest.approx(coarse, rel=1e-7, abs=1e-9)
    assert coarse >= 0.0


def test_only_segments_up_to_arrival_count():
    times = np.arange(6) * 1.0
    pos = one_agent([[0, 0], [1, 0], [2, 0], [2, 1], [3, 1], [3, 3]])  # wanders after t = 2
    counted = counted_segments(times, np.array([2.0]))
    assert counted[:, 0].tolist() == [True, True, False, False, False]
    assert path_lengths(pos, counted)[0] == pytest.approx(2.0)
    assert path_irregularity(pos, np.array([[2.0, 0.0]]), counted)[0] == pytest.approx(0.0)
    assert path_efficiency(pos, counted)[0] == pytest.approx(1.0)
    assert counted_segments(times, np.array([np.nan])).all()


def test_energy_of_constant_speed():
    times = np.linspace(0.0, 4.0, 41)
    pos = one_agent(np.column_stack([0.5 * times, np.zeros_like(times)]))
    assert energy(pos, times)[0] == pytest.approx(0.5 ** 2 * 4.0)
    assert average_acceleration(pos, times)[0] == pytest.approx(0.0, abs=1e-12)


def test_acceleration_of_uniform_acceleration():
    times = np.linspace(0.0, 2.0, 21)
    x = 0.5 * 0.8 * times ** 2  # 0.8 m/s^2
    pos = one_agent(np.column_stack([x, np.zeros_like(x)]))
    assert average_acceleration(pos, times)[0] == pytest.approx(0.8)


def test_clearance_of_two_passing_agents():
    times = np.linspace(0.0, 4.0, 41)
    a = np.column_stack([-2.0 + times, np.zeros_like(times)])
    b = np.column_stack([2.0 - times, np.ones_like(times)])
    pos = np.stack([a, b], axis=1)
    clearance, sample, i, j = minimum_clearance(pos, np.array([0.3, 0.3]))
    assert clearance == pytest.approx(1.0 - 0.6)
    assert (sample, i, j) == (20, 0, 1)
    assert minimum_clearance(pos[:, :1], np.array([0.3]))[0] == math.inf
    # They swap sides along x: one crossing, the braid sigma_1^(+-1) on two strands.
    from planners.topology import Braid

    braid = Braid.from_trajectories(pos, times, perturb_on_coincidence=True)
    assert len(braid.word) == 1
    assert topological_complexity(pos, times) == pytest.approx(braid.complexity())
    assert topological_complexity(pos, times) > 0.0


def test_collision_onsets_count_each_start_of_an_overlap_once():
    # agents 0 and 1 (radius 0.3) meet at samples 2-3, part, and meet again at sample 5;
    # agent 2 overlaps agent 0 from the start (not an onset) and leaves
    x = np.array([2.0, 1.0, 0.5, 0.5, 1.0, 0.4])
    pos = np.zeros((6, 3, 2))
    pos[:, 1, 0] = x
    pos[:, 2] = [[0.0, 0.4], [0.0, 0.5], [0.0, 3.0], [0.0, 3.0], [0.0, 3.0], [0.0, 3.0]]
    onsets = collision_onsets(pos, np.array([0.3, 0.3, 0.3]))
    assert onsets.dtype == np.int64
    assert onsets.tolist() == [[2, 0, 1], [5, 0, 1]]
    assert collision_onsets(pos, 0.3).tolist() == onsets.tolist()  # a scalar radius
    touching = pos.copy()
    touching[:, 1, 0] = 0.6  # exactly r_i + r_j apart: touching is not overlapping
    assert collision_onsets(touching[:, :2], 0.3).shape == (0, 3)
    assert collision_onsets(pos[:1], 0.3).shape == (0, 3)
    assert collision_onsets(pos[:, :1], 0.3).shape == (0, 3)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 6), st.integers(2, 30))
def test_collision_onsets_of_a_trajectory_are_those_of_its_steps(seed, n, samples):
    """Counting over the whole trajectory equals counting step by step (as the simulation
    and the live sandbox do)."""
    rng = np.random.default_rng(seed)
    pos = np.cumsum(rng.normal(0, 0.2, (samples, n, 2)), axis=0)
    radii = rng.uniform(0.1, 0.5, n)
    whole = collision_onsets(pos, radii)
    stepwise = [[k, i, j] for k in range(1, samples)
                for _, i, j in collision_onsets(pos[k - 1:k + 1], radii).tolist()]
    assert whole.tolist() == stepwise
    assert np.all(whole[:, 1] < whole[:, 2])


def test_times():
    assert np.isnan(times_to_goal(np.array([1.5, np.nan]))[1])
    assert experiment_time(np.array([0.0, 0.1, 0.2])) == pytest.approx(0.2)


def test_vectorised_over_agents():
    times = np.arange(3) * 1.0
    pos = np.stack([one_agent(DETOUR)[:, 0], one_agent([[0, 0], [1, 0], [2, 0]])[:, 0]], axis=1)
    values = path_irregularity(pos, np.array([[2.0, 0.0], [2.0, 0.0]]))
    assert values == pytest.approx([DETOUR_PI, 0.0])
    assert energy(pos, times) == pytest.approx([2 * 2.0, 2 * 1.0])


def test_bad_shapes_are_rejected():
    with pytest.raises(ValueError, match=r"\(T, n, 2\)"):
        path_lengths(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="goals"):
        path_irregularity(np.zeros((3, 2, 2)), np.zeros((3, 2)))


def test_episode_metrics_of_a_real_episode_are_json_ready():
    episode = simulate(antipodal(4, seed=3, planner="orca"))
    m = episode_metrics(episode)
    json.dumps(m, allow_nan=False)
    assert m["n"] == 4 and m["arrivals"] == 4 and m["collisions"] == 0 and m["success"]
    assert m["complexity"] == pytest.approx(topological_complexity(episode.positions,
                                                                   episode.times))
    assert m["path_irregularity"] == pytest.approx(np.mean(m["path_irregularity_per_agent"]))
    assert 0.0 < m["path_efficiency"] <= 1.0
    assert m["minimum_clearance"] > 0.0
    assert m["experiment_time"] == pytest.approx(max(m["time_to_goal"]))
    for key in ("average_acceleration", "energy", "path_length", "mean_time_to_goal"):
        assert math.isfinite(m[key])


def test_straight_walker_alone_is_regular():
    episode = simulate(antipodal(1, seed=0, planner="straight"))
    m = episode_metrics(episode)
    assert m["path_irregularity"] == pytest.approx(0.0, abs=1e-9)
    assert m["path_efficiency"] == pytest.approx(1.0)
    assert m["complexity"] == 0.0 and m["minimum_clearance"] is None
    assert metrics.MIN_STEP > 0


def test_turning_rate_counts_heading_changes_only():
    from planners.metrics import turning_rate

    goal = np.array([[2.0, 0.0]])
    # Detour: turn pi/4 at the start and pi/2 at the corner over 2 sqrt 2 metres.
    for per_segment in (1, 10):
        pos = one_agent(resample(DETOUR, per_segment))
        assert turning_rate(pos, goal)[0] == pytest.approx(0.75 * math.pi / (2 * math.sqrt(2)))
    assert turning_rate(one_agent([[0, 0], [1, 0], [2, 0]]), goal)[0] == pytest.approx(0.0)


def test_three_readings_of_path_irregularity_on_known_geometry():
    from planners.metrics import PATH_IRREGULARITY_READINGS, mean_divergence

    assert set(PATH_IRREGULARITY_READINGS) == {"divergence_variation", "excess_turning",
                                               "mean_divergence"}
    detour = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])[:, None, :]
    goal = np.array([[2.0, 0.0]])
    values = {name: float(f(detour, goal)[0])
              for name, (f, _, _) in PATH_IRREGULARITY_READINGS.items()}
    length = 2.0 * math.sqrt(2.0)
    assert values["divergence_variation"] == pytest.approx(math.pi / length)
    assert values["excess_turning"] == pytest.approx((math.pi / 4 + math.pi / 2) / length)
    assert values["mean_divergence"] == pytest.approx(3.0 * math.pi / 16.0)
    # a walk perpendicular to a far goal diverges by pi/2 all along; a straight walk by 0
    side = np.stack([np.linspace(0, 1, 11), np.zeros(11)], axis=1)[:, None, :]
    assert mean_divergence(side, np.array([[0.0, 1e6]]))[0] == pytest.approx(math.pi / 2, abs=1e-5)
    assert mean_divergence(side, np.array([[2.0, 0.0]]))[0] == pytest.approx(0.0)
