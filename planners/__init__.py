"""The kernel: braid topology, workspaces and scenarios, the simulation loop, planners, metrics.

Knows nothing of files beyond episodes, HTTP or screens. See ``planners.topology``,
``planners.world``, ``planners.scenarios``, ``planners.sim``, ``planners.policies`` and
``planners.metrics``.
"""
