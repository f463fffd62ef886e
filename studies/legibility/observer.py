"""A model observer: a synthetic participant that predicts the passing side from momentum.

The observer watches the red and blue agents (the prefix of the episode up to the current
video time) and accumulates evidence about the sign of their angular momentum about their
centre of mass, thesis eqs. (5.3)-(5.5) with unit masses::

    r_C = (q_red + q_blue) / 2,   L = (q_red - r_C) x v_red + (q_blue - r_C) x v_blue
        = (1/2) d x d_dot,        d = q_blue - q_red

``L_z > 0`` is a counterclockwise rotation of the pair, which is "left" in
:data:`studies.legibility.stimuli.PASSING_SIDE_CONVENTION` (blue passes on red's left). The
evidence of one observed interval ``[t_{k-1}, t_k]`` is the momentum-implied turn of the
relative bearing, ``dtheta_k = integral of 2 L_z / |d|^2 dt`` (computed exactly for motion that is
linear between samples: ``atan2(d_{k-1} x d_k, d_{k-1} . d_k)``), perceived with Gaussian noise::

    x_k = x_{k-1} + dtheta_k + noise * sqrt(t_k - t_{k-1}) * N(0, 1)      (radians)

a drift-diffusion process whose noiseless value is ``2 pi`` times the pair's winding number so
far. The observer's confidence that blue passes on the left is ``P_k = sigmoid(gain * x_k)``; it
answers at the first observation where ``max(P_k, 1 - P_k) >= threshold``, after a non-decision
``latency``. If it never gets there it answers its best guess when the video ends. Entangled
(high-complexity) scenes make the pair's bearing wander both ways, so the observer is slower
and errs more often there; with ``noise=0`` and the whole episode it always recovers the sign
of the winding number, i.e. the truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from planners.errors import SocnavError

__all__ = ["ObserverError", "Decision", "ModelObserver", "pair_momentum", "bearing_increments",
           "momentum_side"]


class ObserverError(SocnavError, ValueError):
    """Bad observer parameters or a stimulus it cannot watch."""


def pair_momentum(positions: np.ndarray, velocities: np.ndarray, red: int, blue: int) -> np.ndarray:
    """``L_z`` of the red-blue pair about its centre of mass (eqs. 5.3-5.5, unit masses).

    Args:
        positions, velocities: ``(T, n, 2)`` metres and m/s.

    Returns:
        ``(T,)`` m^2/s; positive is counterclockwise (blue passing on red's left).
    """
    q_r, q_b = positions[:, red], positions[:, blue]
    v_r, v_b = velocities[:, red], velocities[:, blue]
    c = (q_r + q_b) / 2.0
    r_r, r_b = q_r - c, q_b - c
    return (r_r[:, 0] * v_r[:, 1] - r_r[:, 1] * v_r[:, 0]
            + r_b[:, 0] * v_b[:, 1] - r_b[:, 1] * v_b[:, 0])


def bearing_increments(positions: np.ndarray, red: int, blue: int) -> np.ndarray:
    """``(T-1,)`` radians: the turn of ``d = q_blue - q_red`` over each sample interval,
    i.e. the integral of ``2 L_z / |d|^2`` for motion linear between samples."""
    d = positions[:, blue] - positions[:, red]
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = np.sum(d[:-1] * d[1:], axis=1)
    return np.arctan2(cross, dot)


def momentum_side(positions: np.ndarray, red: int, blue: int) -> str:
    """The side implied by the whole record (no noise): sign of the integrated ``2 L_z/|d|^2``."""
    total = float(bearing_increments(np.asarray(positions, dtype=float), red, blue).sum())
    return "left" if total > 0 else "right" if total < 0 else "none"


@dataclass(frozen=True)
class Decision:
    """What the observer did on one trial.

    Attributes:
        answer: ``"left"`` | ``"right"``.
        response_s: seconds from the first frame to the answer (decision time + latency).
        decided_at_s: video time of the decision (before the latency).
        confidence: ``max(P, 1 - P)`` at the decision.
        timed_out: True when the threshold was never reached and the answer is the best guess
            at the end of the video.
    """

    answer: str
    response_s: float
    decided_at_s: float
    confidence: float
    timed_out: bool


class ModelObserver:
    """A drift-diffusion observer of the pair's angular momentum (see the module docstring).

    Args:
        noise: diffusion of the perceived bearing evidence, radians per sqrt(second), >= 0.
        threshold: confidence needed to answer, in (0.5, 1).
        rng: the generator of the noise (default ``np.random.default_rng(0)``).
        gain: log-odds per radian of perceived bearing drift, > 0.
        latency: non-decision time added to every response, seconds, >= 0.
        start_s: the observer ignores motion before this video time (seconds), >= 0.

    ``decide(stimulus) -> (answer, response_s)`` is the interface of the bot client.
    """

    def __init__(self, noise: float = 0.08, threshold: float = 0.9,
                 rng: np.random.Generator | None = None, *, gain: float = 8.0,
                 latency: float = 0.35, start_s: float = 0.0) -> None:
        for name, value in (("noise", noise), ("gain", gain), ("latency", latency),
                            ("start_s", start_s)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ObserverError(f"{name} must be a finite number >= 0, got {value!r}")
        if gain <= 0:
            raise ObserverError(f"gain must be > 0, got {gain!r}")
        if not (isinstance(threshold, (int, float)) and 0.5 < threshold < 1.0):
            raise ObserverError(f"threshold must be in (0.5, 1), got {threshold!r}")
        self.noise = float(noise)
        self.threshold = float(threshold)
        self.gain = float(gain)
        self.latency = float(latency)
        self.start_s = float(start_s)
        self.rng = rng if rng is not None else np.random.default_rng(0)

    @staticmethod
    def _watch(stimulus: Any) -> tuple[np.ndarray, np.ndarray, int, int]:
        if isinstance(stimulus, Mapping):
            from studies.legibility.stimuli import Stimulus

            stimulus = Stimulus.from_dict(stimulus)
        try:
            episode = stimulus.get_episode()
            red, blue = int(stimulus.red), int(stimulus.blue)
        except AttributeError:
            raise ObserverError(f"expected a Stimulus, got {type(stimulus).__name__}") from None
        return episode.times, episode.positions, red, blue

    def evidence(self, times: np.ndarray, positions: np.ndarray, red: int, blue: int,
                 *, noisy: bool = True) -> np.ndarray:
        """The accumulated evidence ``x_k`` (radians) at each sample time, ``(T,)``, ``x_0 = 0``.

        Args:
            times: ``(T,)`` seconds; positions: ``(T, n, 2)`` metres (the observed prefix).
            noisy: add the diffusion noise (draws from ``rng``).
        """
        t = np.asarray(times, dtype=float)
        dtheta = bearing_increments(np.asarray(positions, dtype=float), red, blue)
        dtheta = np.where(t[1:] > self.start_s, dtheta, 0.0)
        if noisy and self.noise > 0:
            dtheta = dtheta + self.noise * np.sqrt(np.diff(t)) * self.rng.standard_normal(dtheta.size)
        return np.concatenate([[0.0], np.cumsum(dtheta)])

    def posterior_left(self, times: np.ndarray, positions: np.ndarray, red: int, blue: int,
                       *, noisy: bool = True) -> np.ndarray:
        """``P(blue passes on red's left)`` after each observed sample, ``(T,)``."""
        x = self.evidence(times, positions, red, blue, noisy=noisy)
        return 1.0 / (1.0 + np.exp(-self.gain * x))

    def trial(self, stimulus: Any) -> Decision:
        """Watch one stimulus (a :class:`~studies.legibility.stimuli.Stimulus` or its dict)."""
        times, positions, red, blue = self._watch(stimulus)
        return self.watch(times, positions, red, blue)

    def watch(self, times: np.ndarray, positions: np.ndarray, red: int, blue: int) -> Decision:
        """Watch raw trajectories: ``times (T,)`` seconds, ``positions (T, n, 2)`` metres."""
        times = np.asarray(times, dtype=float)
        positions = np.asarray(positions, dtype=float)
        if times.ndim != 1 or times.size < 2 or positions.shape[:1] != times.shape:
            raise ObserverError(f"need >= 2 samples with matching times {times.shape} and "
                                f"positions {positions.shape}")
        x = self.evidence(times, positions, red, blue)
        bound = math.log(self.threshold / (1.0 - self.threshold)) / self.gain
        hits = np.flatnonzero(np.abs(x) >= bound)
        if hits.size:
            k = int(hits[0])
            timed_out = False
        else:
            k = x.size - 1
            timed_out = True
        value = float(x[k])
        if value == 0.0:
            answer = "left" if self.rng.random() < 0.5 else "right"
        else:
            answer = "left" if value > 0 else "right"
        p = 1.0 / (1.0 + math.exp(-self.gain * abs(value)))
        decided = float(times[k] - times[0])
        return Decision(answer=answer, response_s=decided + self.latency, decided_at_s=decided,
                        confidence=p, timed_out=timed_out)

    def decide(self, stimulus: Any) -> tuple[str, float]:
        """``(answer, response_s)``: ``"left"``/``"right"`` and seconds since the first frame."""
        d = self.trial(stimulus)
        return d.answer, d.response_s

    def full_information_side(self, stimulus: Any) -> str:
        """The side from the whole episode without noise (equals the winding sign)."""
        times, positions, red, blue = self._watch(stimulus)
        return momentum_side(positions, red, blue)
