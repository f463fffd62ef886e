"""Braid topology of multi-agent trajectories (thesis chapters 3, 5 and 7).

* :mod:`.braids` -- :class:`Braid` words, braids from trajectories, the sign convention.
* :mod:`.dynnikov` -- loop coordinates, generator action, complexity index, entropy.
* :mod:`.winding` -- pairwise winding numbers and passing sides.
* :mod:`.permutohedron` -- orders along the projection line, minimal transposition paths,
  the Lower Bound braid.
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
]
