"""The kernel: braid topology, workspaces and scenarios, the simulation loop, planners, metrics.

Knows nothing of files beyond episodes, HTTP or screens. See ``planners.topology``,
``planners.world``, ``planners.scenarios``, ``planners.sim``, ``planners.policies`` and
``planners.metrics``.
"""

# Importing the planner modules fills the registry (planners.registry) before any scenario is
# checked against it.
from planners import policies as _policies  # noqa: E402,F401


def check_planner(name: str, **options):
    """:func:`planners.conformance.check_planner` (imported on first use: it runs simulations)."""
    from planners.conformance import check_planner as check

    return check(name, **options)
