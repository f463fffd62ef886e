"""Recorded interaction sessions for the tests: sessions made through :mod:`server.interaction.store`
whose trials are run by :class:`~server.interaction.live.LiveTrial` with scripted drivers (each
human walks to its station, with noise) and stored as the live server stores them."""

from __future__ import annotations

from typing import Any

import numpy as np

from planners.lab import STATIONS
from server.interaction import store
from server.interaction.design import TELEOP, resolve_conditions
from server.interaction.live import LiveTrial, trial_protocol


def drive_to_targets(trial: LiveTrial, rng: np.random.Generator, agents: range) -> None:
    """Command every agent of ``agents`` toward its target station (gain 3/s, noise 0.2 m/s)."""
    frame = trial.frame()
    for agent in agents:
        target = frame["targets"][agent]
        goal = STATIONS[target] if target >= 0 else np.zeros(2)
        offset = goal - np.asarray(frame["positions"][agent])
        trial.command(agent, offset * 3.0 + rng.normal(0.0, 0.2, 2))


def record_sessions(database: Any, *, sessions: int = 2, seconds: float = 12.0,
                    seed: int = 0) -> list[str]:
    """``sessions`` sessions of 3 seats, every trial run and stored, two Likert items rated
    (random ratings) per seat and trial; their codes."""
    rng = np.random.default_rng(seed)
    codes = []
    for _ in range(sessions):
        with database.session() as db:
            code = store.create_session(db, title="recorded", seats=3, trial_seconds=seconds,
                                        conditions=resolve_conditions(None)).code
        with database.session() as db:
            grants = [store.join(db, code) for _ in range(3)]
        with database.read_session() as db:
            row = store.get_session(db, code)
            trials = [(t.id, t.number, t.planner, t.seed) for t in store.trials_of(db, row.id)]
        for trial_id, number, planner, trial_seed in trials:
            with database.session() as db:
                store.begin_trial(db, trial_id)
            teleop = planner == TELEOP
            live = LiveTrial(trial_protocol(humans=3, duration=seconds, dt=0.1, planner=planner,
                                            params={}), seed=trial_seed % 2 ** 32,
                             teleoperated=teleop)
            for agent in range(4):
                live.set_connected(agent, True)
            while not live.done:
                drive_to_targets(live, rng, range(0 if teleop else 1, 4))
                live.step()
            with database.session() as db:
                store.insert_states(db, live.take_rows().as_dicts(trial_id))
                store.finish_trial(db, trial_id, status="done", last_step=live.step_index,
                                   events=live.events(), timing={})
            with database.session() as db:
                for grant in grants:
                    seat = store.seat_by_secret(db, code, grant.secret)
                    store.store_answers(db, seat, number,
                                        {"Safe": int(rng.integers(1, 6)),
                                         "Calm": int(rng.integers(1, 6))})
        codes.append(code)
    return codes
