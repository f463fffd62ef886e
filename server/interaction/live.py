"""One running trial of an interaction session: :class:`LiveTrial`.

It wraps a :class:`planners.lab.LabTrial` (the room, the stations, the gong cycle) whose humans
are driven by people: each human agent's velocity is the one its participant's keys command
(``(2,)`` m/s, at most the agent's preferred speed), passed to the simulation as an override
every step, so the humans' planner never moves them. The robot (agent 0) runs the condition's
planner, or in the TE condition the researcher's keys drive it the same way.

An agent whose driver is disconnected (a dropped browser; no researcher page in TE) is **held**:
commanded zero velocity, and its recorded states are marked ``held``. Commands are clipped so
no disc leaves the room (the kernel does not clamp overrides).

Frames (what the pages draw) and rows (what the database records) are made here; nothing in
this module waits, sleeps or touches the network or the database.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from planners.lab import ROBOT, ROOM_SIDE, STATIONS, LabProtocol, LabTrial

__all__ = ["LiveTrial", "StepRows", "ONLINE_GOAL_TOLERANCE", "trial_protocol"]

#: An online participant reaches a station within this distance of its point, metres (a named
#: variant: the simulated protocol's 0.15 m is fiddly to hit with a keyboard).
ONLINE_GOAL_TOLERANCE = 0.3


@dataclass
class StepRows:
    """Recorded states, one row per agent per step: columns as the ``interaction_state``
    table. Arrays of equal length ``R``."""

    step: list[np.ndarray] = field(default_factory=list)
    agent: list[np.ndarray] = field(default_factory=list)
    state: list[np.ndarray] = field(default_factory=list)  # (n, 4): x, y, vx, vy
    station: list[np.ndarray] = field(default_factory=list)
    held: list[np.ndarray] = field(default_factory=list)

    def __len__(self) -> int:
        return sum(a.size for a in self.step)

    def as_dicts(self, trial_id: int) -> list[dict[str, Any]]:
        """The rows as ``interaction_state`` insert parameters."""
        if not self.step:
            return []
        step = np.concatenate(self.step).tolist()
        agent = np.concatenate(self.agent).tolist()
        state = np.concatenate(self.state).tolist()
        station = np.concatenate(self.station).tolist()
        held = np.concatenate(self.held).tolist()
        return [{"trial_id": trial_id, "step": s, "disc": a, "x": q[0], "y": q[1], "vx": q[2],
                 "vy": q[3], "station": st, "held": h}
                for s, a, q, st, h in zip(step, agent, state, station, held)]


class LiveTrial:
    """A lab trial driven step by step by people's commands.

    Args:
        protocol: the trial's :class:`~planners.lab.LabProtocol` (``humans`` = the seats).
        seed: the trial's seed (start stations, station choices, task times).
        teleoperated: the robot is driven by the researcher's commands (TE).
    """

    def __init__(self, protocol: LabProtocol, *, seed: int, teleoperated: bool) -> None:
        self.protocol = protocol
        self.teleoperated = teleoperated
        self.lab = LabTrial(protocol, seed=seed, human_control=self._control)
        n = self.lab.scenario.n
        self.n = n
        self.commands = np.zeros((n, 2))
        #: whether each agent's driver is connected (the robot's planner always is)
        self.connected = np.zeros(n, dtype=bool)
        self.connected[ROBOT] = not teleoperated
        self.seq = np.zeros(n, dtype=np.int64)      # the newest command's number per agent
        self.applied = np.zeros(n, dtype=np.int64)  # the number applied by the last step
        self._held_now = ~self.connected
        speeds = np.asarray(self.lab.scenario.preferred_speeds, dtype=float)
        self.max_speed = speeds
        self.rows = StepRows()
        self.step_seconds: list[float] = []
        self._gongs_sent = 0
        self._record(held=np.zeros(n, dtype=bool))  # step 0: the start, nobody held yet

    # ----------------------------------------------------------------- commands

    def driven(self) -> np.ndarray:
        """The agents people drive: the humans, and the robot in TE."""
        mask = np.ones(self.n, dtype=bool)
        mask[ROBOT] = self.teleoperated
        return mask

    def command(self, agent: int, velocity: Any, seq: int = 0) -> None:
        """Agent ``agent``'s driver commands ``velocity`` (m/s; scaled down to the agent's
        preferred speed; a non-finite value is refused with ``ValueError``)."""
        if not 0 <= agent < self.n or not self.driven()[agent]:
            raise ValueError(f"agent {agent} is not driven by a person in this trial")
        v = np.asarray(velocity, dtype=float).reshape(2)
        if not np.all(np.isfinite(v)):
            raise ValueError("a velocity must be two finite numbers (m/s)")
        speed = float(np.hypot(*v))
        if speed > self.max_speed[agent]:
            v = v * (self.max_speed[agent] / speed)
        self.commands[agent] = v
        self.seq[agent] = max(int(seq), int(self.seq[agent]))

    def set_connected(self, agent: int, connected: bool) -> None:
        """The driver of ``agent`` connected or dropped (a dropped one's agent is held)."""
        if not 0 <= agent < self.n or not self.driven()[agent]:
            return
        self.connected[agent] = connected
        if not connected:
            self.commands[agent] = 0.0

    def _control(self, trial: LabTrial, snapshot: Any) -> Mapping[int, np.ndarray]:
        driven = self.driven()
        v = np.where(self.connected[:, None], self.commands, 0.0)
        self._held_now = driven & ~self.connected
        # Clip so the next position stays in the room (the discs' edges inside the walls).
        pos = np.asarray(snapshot.positions, dtype=float)
        half = ROOM_SIDE / 2.0 - np.asarray(self.lab.scenario.radii, dtype=float)[:, None]
        target = np.clip(pos + v * self.protocol.dt, -half, half)
        v = (target - pos) / self.protocol.dt
        self.applied = self.seq.copy()
        return {int(a): v[a] for a in np.flatnonzero(driven)}

    # ----------------------------------------------------------------- stepping

    @property
    def step_index(self) -> int:
        return int(self.lab.sim.step_index)

    @property
    def done(self) -> bool:
        return self.lab.done

    def step(self) -> None:
        """One simulation step (``dt`` seconds of the trial), recorded."""
        started = time.perf_counter()
        self.lab.step()
        self.step_seconds.append(time.perf_counter() - started)
        self._record(held=self._held_now.copy())

    def _record(self, *, held: np.ndarray) -> None:
        k = self.step_index
        snap = self.lab.sim.snapshot()
        state = np.column_stack([snap.positions, snap.velocities]).astype(float)
        self.rows.step.append(np.full(self.n, k, dtype=np.int64))
        self.rows.agent.append(np.arange(self.n, dtype=np.int64))
        self.rows.state.append(state)
        self.rows.station.append(self.lab.target.astype(np.int64).copy())
        self.rows.held.append(held.astype(bool))

    def take_rows(self) -> StepRows:
        """The rows recorded since the last call (handed over; the trial keeps none)."""
        rows, self.rows = self.rows, StepRows()
        return rows

    # ----------------------------------------------------------------- what pages see

    def frame(self) -> dict[str, Any]:
        """The state the pages draw: ``positions`` ``(n, 2)`` m, each agent's target station
        (-1: the centre), whether it stands at it and seconds until its task there is done,
        held agents, the last command number applied per agent (for latency), the time and
        the time left (s), and ``gong`` when the robot gonged since the last frame."""
        lab = self.lab
        snap = lab.sim.snapshot()
        now = float(lab.sim.time)
        ready = np.where(np.isfinite(lab.ready_at), np.maximum(lab.ready_at - now, 0.0), -1.0)
        gong = len(lab.gongs) > self._gongs_sent
        self._gongs_sent = len(lab.gongs)
        return {"type": "frame", "step": self.step_index, "t": round(now, 3),
                "left": round(max(self.protocol.duration - now, 0.0), 2),
                "positions": np.round(snap.positions, 3).tolist(),
                "targets": lab.target.tolist(), "at": lab.at_station.tolist(),
                "pending": lab.pending.tolist(), "ready": np.round(ready, 1).tolist(),
                "held": self._held_now.tolist(), "acks": self.applied.tolist(),
                "gongs": len(lab.gongs), "gong": gong}

    def layout(self) -> dict[str, Any]:
        """What does not change during the trial: the room, the stations, the radii."""
        return {"room": ROOM_SIDE, "stations": STATIONS.tolist(),
                "radii": np.asarray(self.lab.scenario.radii).tolist(), "robot": ROBOT,
                "n": self.n, "dt": self.protocol.dt, "duration": self.protocol.duration,
                "teleoperated": self.teleoperated}

    def events(self) -> dict[str, Any]:
        """The protocol's gongs (s) and departures, as stored with the trial."""
        lab = self.lab
        return {"gongs": [round(float(g), 4) for g in lab.gongs],
                "visits": [{"time": round(v.time, 4), "agent": v.agent, "station": v.station,
                            "origin": v.origin, "rule_break": v.rule_break}
                           for v in lab.visits]}


def trial_protocol(*, humans: int, duration: float, dt: float, planner: str,
                   params: Mapping[str, Any]) -> LabProtocol:
    """The :class:`~planners.lab.LabProtocol` of an online trial: the robot's planner (or
    ``straight``, never consulted, under teleoperation), humans whose planner is never
    consulted either (``straight``: every step overrides them), the online goal tolerance."""
    from server.interaction.design import TELEOP

    teleop = planner == TELEOP
    return LabProtocol(robot_planner="straight" if teleop else planner,
                       robot_params={} if teleop else dict(params), human_planner="straight",
                       humans=humans, duration=duration, dt=dt,
                       goal_tolerance=ONLINE_GOAL_TOLERANCE)
