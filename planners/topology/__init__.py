"""Braid topology of multi-agent trajectories (thesis chapters 3, 5 and 7).

* :mod:`.braids` -- :class:`Braid` words, braids from trajectories, the sign convention.
* :mod:`.dynnikov` -- loop coordinates, generator action, complexity index, entropy.
* :mod:`.winding` -- pairwise winding numbers and passing sides.
* :mod:`.permutohedron` -- orders along the projection line, minimal transposition paths,
  the Lower Bound braid.
* :mod:`.strategies` -- candidate joint strategies of section 3.3: Yen's K shortest
  permutation paths per final order, all sign assignments.
* :mod:`.inference` -- the analytic belief over joint strategies of section 3.2 (eqs.
  3.9-3.21) and its entropy (eq. 3.23).
"""

from planners.topology.braids import (DEFAULT_PROJECTION_ANGLE, PERTURBATION_ANGLES,
                                      POSITIVE_CROSSING, PROJECTION, Braid)
from planners.topology.dynnikov import (
    act,
    complexity,
    curve_diagram_norm,
    entropy,
    intersections_with_axis,
    log2_int,
    loop_coordinates_of_E,
)
from planners.topology.permutohedron import (
    EXACT_SEARCH_MAX_INVERSIONS,
    count_minimal_paths,
    inversion_count,
    joint_strategies,
    lower_bound_braid,
    minimal_transposition_paths,
    order_permutation,
    path_orders,
    permutation_braid,
    relative_permutation,
)
from planners.topology.winding import passing_side, winding_numbers
from planners.topology.strategies import (DEFAULT_K, StrategySet, generator_index,
                                          k_shortest_transposition_paths, permutohedron_graph,
                                          plan_strategies, signed_words)
from planners.topology.inference import (
    AnalyticBelief,
    analytic_belief,
    angular_momentum_eq_3_20,
    assignment_probabilities_eq_3_13,
    final_permutation_probabilities_eq_3_12,
    generator_probabilities_eq_3_17,
    goal_probabilities_eq_3_14,
    score_permutations_algorithm_1,
    sign_probabilities_eq_3_21,
    strategy_entropy_eq_3_23,
    strategy_probabilities_eq_3_8,
    swap_probabilities_eq_3_18,
)

loop_coordinates = loop_coordinates_of_E

__all__ = [
    "Braid",
    "DEFAULT_PROJECTION_ANGLE",
    "POSITIVE_CROSSING",
    "PROJECTION",
    "PERTURBATION_ANGLES",
    "act",
    "complexity",
    "curve_diagram_norm",
    "entropy",
    "intersections_with_axis",
    "log2_int",
    "loop_coordinates",
    "loop_coordinates_of_E",
    "winding_numbers",
    "passing_side",
    "order_permutation",
    "relative_permutation",
    "inversion_count",
    "minimal_transposition_paths",
    "count_minimal_paths",
    "path_orders",
    "permutation_braid",
    "joint_strategies",
    "lower_bound_braid",
    "EXACT_SEARCH_MAX_INVERSIONS",
    "DEFAULT_K",
    "StrategySet",
    "generator_index",
    "k_shortest_transposition_paths",
    "permutohedron_graph",
    "plan_strategies",
    "signed_words",
    "AnalyticBelief",
    "analytic_belief",
    "angular_momentum_eq_3_20",
    "assignment_probabilities_eq_3_13",
    "final_permutation_probabilities_eq_3_12",
    "generator_probabilities_eq_3_17",
    "goal_probabilities_eq_3_14",
    "score_permutations_algorithm_1",
    "sign_probabilities_eq_3_21",
    "strategy_entropy_eq_3_23",
    "strategy_probabilities_eq_3_8",
    "swap_probabilities_eq_3_18",
]
