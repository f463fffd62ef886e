"""How TANP's predictions are rolled out, compared on tuning scenes (issue 24, item 4).

Runs the thesis-literal TANP (the kernel's defaults, overridden per configuration) on Fig. 7.6
scenes drawn from :data:`~.protocol.TUNING_SEED` (never the evaluation seed) and counts, per
configuration: episodes with a collision of a measured agent, episodes where every measured
agent arrived, the share of replanning cycles (with at least one reactive agent) in which
eq. 7.16's energy term decides the choice (:func:`planners.policies.tanp.energy_decides`),
and the share of rollouts that stopped before every agent of the local system arrived (the
safety cap, or the horizon). Usage::

    python -m studies.tanp.rollout_tuning CONFIG[,CONFIG...] SCENES [FIRST] [WORKERS]

scenes ``FIRST .. SCENES - 1`` per n = 2, 3, 4 and condition.
"""

from __future__ import annotations

import multiprocessing
import sys
from typing import Any

import numpy as np

from studies.tanp import protocol as P

__all__ = ["CONFIGS", "run_episode", "run_rollout_tuning", "summarise"]

#: TANP parameter overrides compared (the default: rollouts to the destinations, dt 0.4 s,
#: settling predictions, k_rep 10000).
CONFIGS: dict[str, dict[str, Any]] = {
    "default": {},
    "destinations_k1000": {"k_rep": 1000.0},
    "destinations_dt02_k1000": {"k_rep": 1000.0, "prediction_dt": 0.2},
    "destinations_alwayson_k1000": {"k_rep": 1000.0, "settling": False},
    "horizon3_former": {"rollout_to": "horizon", "horizon": 3.0, "prediction_dt": 0.2,
                        "settling": False},
    "horizon3_k1000": {"rollout_to": "horizon", "horizon": 3.0, "prediction_dt": 0.2,
                       "k_rep": 1000.0},
    "horizon6_k1000": {"rollout_to": "horizon", "horizon": 6.0, "prediction_dt": 0.2,
                       "k_rep": 1000.0},
}


def run_episode(task: tuple[str, int, str, int]) -> dict[str, Any]:
    """One tuning episode ``(config, n, condition, scene index)``: its counts (see the module
    docstring); ``collided`` and ``arrived`` are of the measured agents (all of them in the
    homogeneous condition, agent 0 otherwise)."""
    from planners.sim import Simulation
    from studies.tanp.runners import episode_measures

    label, n, condition, index = task
    seed = P.scenario_seed(P.TUNING_SEED, "tanp", n, index)
    sim = Simulation(P.tanp_scenario(n, seed, condition, "tanp", CONFIGS[label]))
    tanp = sim.planners[0]
    cycles = decided = capped = rollouts = 0
    while not sim.done:
        sim.step()
        for agent in tanp.diagnostics()["agents"]:
            if agent["reactive"]:
                cycles += 1
                decided += agent["energy_decides"]
                capped += sum(agent["capped"])
                rollouts += len(agent["capped"])
    homogeneous = condition == "homogeneous"
    measured = np.arange(n) if homogeneous else np.array([0])
    measures = episode_measures(sim.episode(), measured, homogeneous)
    return {"config": label, "n": n, "condition": condition, "index": index,
            "cycles": cycles, "energy_decides": decided, "capped": capped,
            "rollouts": rollouts, "collided": bool(measures[4]), "arrived": bool(measures[5])}


def run_rollout_tuning(labels: list[str], scenes: int, first: int = 0, workers: int = 2,
                       agents: tuple[int, ...] = P.TANP_AGENTS,
                       conditions: tuple[str, ...] = P.CONDITIONS) -> list[dict[str, Any]]:
    """Every configuration of ``labels`` on tuning scenes ``first .. scenes - 1`` per number
    of ``agents`` and condition; one :func:`run_episode` row per episode."""
    tasks = [(label, n, c, i) for label in labels for n in agents for c in conditions
             for i in range(first, scenes)]
    if workers <= 1:
        return [run_episode(t) for t in tasks]
    with multiprocessing.get_context().Pool(workers) as pool:
        return list(pool.imap(run_episode, tasks))


def summarise(rows: list[dict[str, Any]]) -> list[str]:
    """One line per configuration: episodes, collision and arrival episodes, % of cycles the
    energy decides, % of rollouts that stopped before every agent arrived."""
    lines = []
    for label in dict.fromkeys(r["config"] for r in rows):
        mine = [r for r in rows if r["config"] == label]
        cycles = max(1, sum(r["cycles"] for r in mine))
        rollouts = max(1, sum(r["rollouts"] for r in mine))
        lines.append(f"{label}: episodes {len(mine)}, collision {sum(r['collided'] for r in mine)}"
                     f", arrived {sum(r['arrived'] for r in mine)}, energy decides "
                     f"{100 * sum(r['energy_decides'] for r in mine) / cycles:.1f} % of "
                     f"{cycles} cycles, rollouts short of the destinations "
                     f"{100 * sum(r['capped'] for r in mine) / rollouts:.1f} %")
    return lines


if __name__ == "__main__":  # pragma: no cover - the command line
    args = sys.argv[1:]
    result = run_rollout_tuning(args[0].split(","), int(args[1]),
                                int(args[2]) if len(args) > 2 else 0,
                                int(args[3]) if len(args) > 3 else 2)
    print("\n".join(summarise(result)))
