"""HTTG (thesis section 7.1.5): batched rollouts realise their winding specifications."""

from __future__ import annotations

import numpy as np
import pytest

from planners.httg import HTTGParams, all_specifications, generate_all, pair_indices, rollout
from planners.topology.winding import winding_numbers

HEAD_ON_STARTS = np.array([[-2.0, 0.05], [2.0, -0.05]])
HEAD_ON_GOALS = np.array([[2.0, 0.05], [-2.0, -0.05]])


def test_all_specifications_enumerate_every_sign_tuple():
    for n in (1, 2, 3, 4):
        specs = all_specifications(n)
        pairs = n * (n - 1) // 2
        assert specs.shape == (2 ** pairs, pairs)
        assert set(np.unique(specs)) <= {-1, 1}
        assert len({tuple(row) for row in specs}) == 2 ** pairs


@pytest.mark.parametrize("side", [-1, 1])
def test_two_agents_pass_on_the_specified_side(side):
    result = rollout(HEAD_ON_STARTS, HEAD_ON_GOALS, np.array([1.0, 1.0]), np.array([[side]]))
    assert result.success.all()
    assert result.arrived.all()
    # a head-on exchange turns the pair by half a revolution, either way
    assert result.windings[0, 0] == pytest.approx(0.5 * side, abs=0.1)
    assert np.sign(result.windings[0, 0]) == side


def test_realised_windings_match_the_kernel_winding_numbers():
    starts = np.array([[-2.0, 0.3], [2.0, 0.0], [0.2, -2.2]])
    goals = np.array([[2.0, -0.3], [-2.0, 0.1], [-0.1, 2.2]])
    result = generate_all(starts, goals, np.array([1.0, 0.9, 1.1]))
    iu, ju = pair_indices(3)
    for b in range(result.specs.shape[0]):
        w = winding_numbers(result.positions[:, b])
        np.testing.assert_allclose(result.windings[b], w[iu, ju], atol=1e-9)


def test_three_agents_realise_every_topology_of_a_crossing():
    angles = np.deg2rad([90.0, 210.0, 330.0]) + 0.1
    starts = 2.5 * np.column_stack([np.cos(angles), np.sin(angles)])
    result = generate_all(starts, -starts, np.array([1.0, 0.95, 1.05]), record=False)
    assert result.specs.shape == (8, 3)
    assert result.success.all(), result.windings


def test_batched_rows_are_independent_of_each_other():
    speeds = np.array([1.0, 1.0])
    together = rollout(HEAD_ON_STARTS, HEAD_ON_GOALS, speeds, np.array([[-1], [1]]))
    alone = rollout(HEAD_ON_STARTS, HEAD_ON_GOALS, speeds, np.array([[1]]))
    np.testing.assert_allclose(together.windings[1], alone.windings[0])
    np.testing.assert_array_equal(together.steps[1], alone.steps[0])


def test_padding_agents_that_interact_with_no_one_change_nothing():
    speeds = np.array([1.0, 1.0])
    plain = rollout(HEAD_ON_STARTS, HEAD_ON_GOALS, speeds, np.array([[1]]))
    far = np.array([[500.0, 500.0]])
    starts = np.vstack([HEAD_ON_STARTS, far])
    goals = np.vstack([HEAD_ON_GOALS, far])
    interacts = np.zeros((1, 3, 3), dtype=bool)
    interacts[0, :2, :2] = True
    padded = rollout(starts, goals, np.array([1.0, 1.0, 0.0]), np.array([[1, 1, 1]]),
                     interacts=interacts)
    np.testing.assert_allclose(padded.positions[:, :, :2], plain.positions)


def test_agents_move_at_most_their_speed_and_stop_at_their_goals():
    params = HTTGParams()
    result = rollout(HEAD_ON_STARTS, HEAD_ON_GOALS, np.array([1.0, 0.5]), np.array([[1]]),
                     params)
    steps = np.linalg.norm(np.diff(result.positions, axis=0), axis=-1)  # (T, 1, 2)
    assert np.all(steps <= np.array([1.0, 0.5]) * params.dt + 1e-9)
    np.testing.assert_allclose(result.positions[-1, 0], HEAD_ON_GOALS,
                               atol=params.goal_tolerance)


def test_the_settle_variant_frees_agents_circling_near_their_destinations():
    # neighbours at the start, so neighbours at their (antipodal) destinations too: with the
    # thesis' policy the vortex keeps them circling there; the named variant lets them land
    starts = np.array([[-2.497, -0.117], [-2.116, -1.331]])
    speeds = np.array([1.213, 0.779])
    spec = np.array([[1]])
    thesis = rollout(starts, -starts, speeds, spec, record=False)
    settle = rollout(starts, -starts, speeds, spec, HTTGParams(settle_distance=1.0),
                     record=False)
    assert not thesis.arrived.all() and thesis.steps[0] == HTTGParams().max_steps
    assert settle.success.all()
