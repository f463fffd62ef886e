"""Loader for ETH / UCY pedestrian annotations and windows of co-present pedestrians.

File format (one row per pedestrian per annotated frame, whitespace separated)::

    frame  pedestrian_id  x_m  y_m  vx_m_per_s  vy_m_per_s

Positions are metres in the scene's world frame; velocities metres per second.

Time base, derived from the data: the *frame step* is the most common difference between
consecutive distinct frame numbers (10 in the shared files), and the time between annotated
frames ``dt`` is the least-squares slope of the displacement between consecutive annotations
of the same pedestrian against the mean of their annotated velocities, rounded to 0.01 s
(0.401 s and 0.400 s for the two shared files, hence 0.40 s: the 2.5 Hz of the README).
When the velocity columns carry no information (all zero) ``dt`` falls back to
:data:`NOMINAL_DT`. Times are ``(frame - first_frame) / frame_step * dt`` seconds.

Frames form a regular grid ``first_frame + k * frame_step``; grid frames without rows (nobody
annotated) are kept as empty samples, so a pedestrian missing from a frame in the middle of a
window is not co-present over that window.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planners.errors import CoincidentProjection, DatasetError, InvalidBraid
from planners.topology.braids import DEFAULT_PROJECTION_ANGLE, Braid

__all__ = [
    "NOMINAL_DT",
    "Track",
    "Window",
    "Recording",
    "load_eth_ucy",
    "window_braids",
    "default_data_dir",
]

#: Seconds between annotated frames in the ETH/UCY releases (2.5 Hz), used when the
#: velocity columns cannot be used to estimate it.
NOMINAL_DT = 0.4


def default_data_dir() -> Path:
    """``shared/data/eth_ucy`` next to the repository (``<repo>/../shared/data/eth_ucy``)."""
    return Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "eth_ucy"


@dataclass(frozen=True)
class Track:
    """One pedestrian's annotations, sorted by frame.

    Attributes:
        ped_id: pedestrian id from the file.
        frames: shape ``(k,)`` frame numbers.
        positions: shape ``(k, 2)`` metres, world frame.
        velocities: shape ``(k, 2)`` metres per second, as annotated.
    """

    ped_id: int
    frames: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray


@dataclass(frozen=True)
class Window:
    """Pedestrians present in every sample of a time window.

    Attributes:
        start_time: seconds, time of the first sample.
        times: shape ``(T,)`` seconds.
        frames: shape ``(T,)`` frame numbers.
        ids: shape ``(k,)`` pedestrian ids (``k >= 2`` by default), increasing.
        positions: shape ``(T, k, 2)`` metres, world frame; ``positions[:, m]`` is ``ids[m]``.
    """

    start_time: float
    times: np.ndarray
    frames: np.ndarray
    ids: np.ndarray
    positions: np.ndarray


@dataclass(frozen=True)
class Recording:
    """A recording on a regular frame grid, with agents entering and leaving.

    Attributes:
        source: where it came from (file path or a label).
        frames: shape ``(F,)`` frame numbers of the regular grid.
        times: shape ``(F,)`` seconds from the first frame.
        dt: seconds between consecutive grid frames.
        ids: shape ``(P,)`` pedestrian ids, increasing.
        positions: shape ``(F, P, 2)`` metres, NaN where the pedestrian is absent.
        present: shape ``(F, P)`` bool.
        tracks: per-pedestrian annotations keyed by id.
    """

    source: str
    frames: np.ndarray
    times: np.ndarray
    dt: float
    ids: np.ndarray
    positions: np.ndarray
    present: np.ndarray
    tracks: dict[int, Track] = field(default_factory=dict, repr=False)

    @classmethod
    def from_arrays(
        cls,
        positions: np.ndarray,
        times: np.ndarray,
        ids: np.ndarray | None = None,
        source: str = "<arrays>",
    ) -> Recording:
        """A recording from dense arrays (e.g. a simulator episode).

        Args:
            positions: shape ``(T, n, 2)`` metres; NaN rows mark absent agents.
            times: shape ``(T,)`` seconds, strictly increasing and evenly spaced.
            ids: shape ``(n,)`` agent ids (default ``0..n-1``).
            source: label used in messages.
        """
        pos = np.asarray(positions, dtype=float)
        t = np.asarray(times, dtype=float)
        if pos.ndim != 3 or pos.shape[2] != 2:
            raise DatasetError(f"{source}: positions must have shape (T, n, 2), got {pos.shape}")
        if t.shape != (pos.shape[0],):
            raise DatasetError(
                f"{source}: times must have shape ({pos.shape[0]},) to match positions, got {t.shape}"
            )
        if t.size and not np.all(np.isfinite(t)):
            raise DatasetError(f"{source}: times contains non-finite values")
        steps = np.diff(t)
        if np.any(steps <= 0):
            bad = int(np.argmax(steps <= 0))
            raise DatasetError(f"{source}: times must be strictly increasing (times[{bad}] >= times[{bad + 1}])")
        dt = float(np.median(steps)) if steps.size else NOMINAL_DT
        if steps.size and not np.allclose(steps, dt, rtol=1e-6, atol=1e-9):
            raise DatasetError(f"{source}: times must be evenly spaced (steps from {steps.min()} to {steps.max()} s)")
        n = pos.shape[1]
        agent_ids = np.arange(n) if ids is None else np.asarray(ids).astype(int)
        if agent_ids.shape != (n,):
            raise DatasetError(f"{source}: ids must have shape ({n},), got {agent_ids.shape}")
        finite = np.isfinite(pos)
        if np.any(finite[..., 0] != finite[..., 1]):
            raise DatasetError(f"{source}: positions has a NaN in only one coordinate")
        present = finite[..., 0]
        return cls(
            source=source,
            frames=np.arange(pos.shape[0]),
            times=t,
            dt=dt,
            ids=agent_ids,
            positions=np.where(present[..., None], pos, np.nan),
            present=present,
        )

    @property
    def duration(self) -> float:
        """Seconds from the first to the last grid frame."""
        return float(self.times[-1] - self.times[0]) if self.times.size else 0.0

    def windows(
        self, seconds: float, stride: float | None = None, min_agents: int = 2
    ) -> Iterator[Window]:
        """Consecutive time windows and the pedestrians present in every sample of each.

        Window ``k`` spans samples ``k*s .. k*s + m`` (inclusive) where
        ``m = round(seconds / dt)`` and ``s = round(stride / dt)`` (default ``s = m``, so
        consecutive windows share their boundary sample and their braids concatenate).
        Windows with fewer than ``min_agents`` co-present pedestrians are skipped.

        Args:
            seconds: window duration in seconds (at least one ``dt``).
            stride: seconds between window starts (default ``seconds``).
            min_agents: smallest number of co-present pedestrians to yield a window.

        Yields:
            :class:`Window` objects in time order.
        """
        try:
            seconds = float(seconds)
        except (TypeError, ValueError):
            raise DatasetError(f"window seconds must be a number, got seconds={seconds!r}") from None
        if not math.isfinite(seconds) or seconds <= 0:
            raise DatasetError(f"window seconds must be a positive number, got seconds={seconds!r}")
        m = int(round(seconds / self.dt))
        if m < 1:
            raise DatasetError(
                f"window seconds={seconds} is shorter than one frame interval dt={self.dt} s"
            )
        s = m if stride is None else int(round(stride / self.dt))
        if s < 1:
            raise DatasetError(f"window stride={stride!r} s is shorter than dt={self.dt} s")
        F = self.frames.size
        if F < m + 1:
            return
        starts = np.arange(0, F - m, s)
        # all_present[k, p]: pedestrian p present in every sample of window k (vectorised with
        # a cumulative count of absences).
        absent = np.concatenate(
            [np.zeros((1, self.ids.size), dtype=np.int64), np.cumsum(~self.present, axis=0)]
        )
        all_present = (absent[starts + m + 1] - absent[starts]) == 0
        for k, start in enumerate(starts):
            cols = np.nonzero(all_present[k])[0]
            if cols.size < min_agents:
                continue
            sl = slice(int(start), int(start) + m + 1)
            yield Window(
                start_time=float(self.times[start]),
                times=self.times[sl],
                frames=self.frames[sl],
                ids=self.ids[cols],
                positions=self.positions[sl][:, cols, :],
            )


def _fail(path: Path, line: int | None, message: str) -> DatasetError:
    where = f"{path}:{line}" if line is not None else str(path)
    return DatasetError(f"{where}: {message}")


def _parse(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Rows of the file as (int (R, 2) frame/id, float (R, 4) x y vx vy), validated."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise _fail(path, None, "file not found") from None
    except IsADirectoryError:
        raise _fail(path, None, "is a directory, expected an ETH/UCY text file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise _fail(path, None, f"cannot read: {exc}") from None
    ints: list[tuple[int, int]] = []
    floats: list[tuple[float, float, float, float]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) != 6:
            raise _fail(
                path, lineno,
                f"expected 6 columns (frame ped_id x y vx vy), found {len(parts)}: {line!r}",
            )
        try:
            values = [float(p) for p in parts]
        except ValueError:
            bad = next(p for p in parts if not _is_float(p))
            raise _fail(path, lineno, f"non-numeric value {bad!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise _fail(path, lineno, f"non-finite value in {line!r}")
        frame, ped = values[0], values[1]
        if not frame.is_integer() or not ped.is_integer():
            raise _fail(path, lineno, f"frame and pedestrian_id must be integers, got {parts[0]!r} {parts[1]!r}")
        ints.append((int(frame), int(ped)))
        floats.append((values[2], values[3], values[4], values[5]))
    if not ints:
        raise _fail(path, None, "no data rows")
    return np.array(ints, dtype=np.int64), np.array(floats, dtype=float)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _estimate_dt(keys: np.ndarray, vals: np.ndarray, frame_step: int) -> float:
    """Seconds per frame step from displacements vs annotated velocities (least squares)."""
    order = np.lexsort((keys[:, 0], keys[:, 1]))
    k, v = keys[order], vals[order]
    consecutive = (k[1:, 1] == k[:-1, 1]) & (k[1:, 0] - k[:-1, 0] == frame_step)
    disp = (v[1:, :2] - v[:-1, :2])[consecutive]
    vel = 0.5 * (v[1:, 2:] + v[:-1, 2:])[consecutive]
    denom = float(np.sum(vel * vel))
    if disp.size == 0 or denom <= 1e-12:
        return NOMINAL_DT
    dt = float(np.sum(disp * vel)) / denom
    if not math.isfinite(dt) or dt <= 0:
        return NOMINAL_DT
    return max(round(dt, 2), 0.01)


def load_eth_ucy(path: str | Path, dt: float | None = None) -> Recording:
    """Load an ETH/UCY annotation file.

    Args:
        path: the text file (``frame ped_id x y vx vy`` rows).
        dt: seconds between annotated frames; default: estimated from the data (see module
            docstring).

    Returns:
        The :class:`Recording` on the regular frame grid.

    Raises:
        DatasetError: missing/unreadable file, malformed line (the message names file and
            line), duplicate ``(frame, pedestrian_id)`` rows, or frames off the grid.
    """
    p = Path(path)
    keys, vals = _parse(p)
    order = np.lexsort((keys[:, 1], keys[:, 0]))
    keys, vals = keys[order], vals[order]
    # Row numbers (1-based, counting only data rows) are not line numbers when there are
    # comments, so duplicates are reported by frame and id.
    dup = np.nonzero(np.all(keys[1:] == keys[:-1], axis=1))[0]
    if dup.size:
        f, i = keys[dup[0]]
        raise _fail(p, None, f"duplicate row for frame {f}, pedestrian_id {i}")
    uframes = np.unique(keys[:, 0])
    if uframes.size > 1:
        diffs = np.diff(uframes)
        values, counts = np.unique(diffs, return_counts=True)
        frame_step = int(values[np.argmax(counts)])
        off = (uframes - uframes[0]) % frame_step != 0
        if off.any():
            raise _fail(
                p, None,
                f"frame {int(uframes[np.argmax(off)])} is off the frame grid "
                f"{int(uframes[0])} + k*{frame_step}",
            )
    else:
        frame_step = 1
    if dt is None:
        dt = _estimate_dt(keys, vals, frame_step)
    elif not (math.isfinite(dt) and dt > 0):
        raise DatasetError(f"dt must be a positive number of seconds, got dt={dt!r}")
    frames = np.arange(uframes[0], uframes[-1] + 1, frame_step, dtype=np.int64)
    ids = np.unique(keys[:, 1])
    fi = (keys[:, 0] - uframes[0]) // frame_step
    pi = np.searchsorted(ids, keys[:, 1])
    positions = np.full((frames.size, ids.size, 2), np.nan)
    positions[fi, pi] = vals[:, :2]
    present = np.zeros((frames.size, ids.size), dtype=bool)
    present[fi, pi] = True
    tracks: dict[int, Track] = {}
    by_ped = np.lexsort((keys[:, 0], keys[:, 1]))
    kp, vp = keys[by_ped], vals[by_ped]
    bounds = np.flatnonzero(np.diff(kp[:, 1])) + 1
    for chunk_k, chunk_v in zip(np.split(kp, bounds), np.split(vp, bounds)):
        ped = int(chunk_k[0, 1])
        tracks[ped] = Track(ped, chunk_k[:, 0].copy(), chunk_v[:, :2].copy(), chunk_v[:, 2:].copy())
    times = (frames - frames[0]) / frame_step * float(dt)
    return Recording(
        source=str(p),
        frames=frames,
        times=times,
        dt=float(dt),
        ids=ids,
        positions=positions,
        present=present,
        tracks=tracks,
    )


@dataclass(frozen=True)
class WindowBraid:
    """The braid of one window: strands are pedestrians ordered along the projection line.

    Attributes:
        window: the window.
        ids: pedestrian id of each strand, shape ``(k,)`` (``braid.agent_order`` mapped to ids).
        braid: the braid (``crossing_times`` in the recording's seconds).
        complexity: its complexity index.
    """

    window: Window
    ids: tuple[int, ...]
    braid: Braid
    complexity: float

    def __iter__(self) -> Iterator[object]:
        """Unpack as ``(ids, braid, complexity)``."""
        return iter((self.ids, self.braid, self.complexity))


def window_braids(
    recording: Recording,
    seconds: float,
    angle: float = DEFAULT_PROJECTION_ANGLE,
    *,
    stride: float | None = None,
    min_agents: int = 2,
    skip_undefined: bool = False,
) -> list[WindowBraid]:
    """Braid and complexity of every window of co-present pedestrians.

    Uses :meth:`Braid.from_trajectories` with ``perturb_on_coincidence=True``.

    Args:
        recording: the recording.
        seconds: window duration (see :meth:`Recording.windows`).
        angle: projection line angle, radians from the x axis.
        stride: seconds between window starts (default ``seconds``).
        min_agents: fewest co-present pedestrians per window.
        skip_undefined: skip (instead of raising) windows whose braid is undefined because
            two pedestrians coincide.

    Returns:
        One :class:`WindowBraid` per window (unpacks as ``(ids, braid, complexity)``).
    """
    out: list[WindowBraid] = []
    for w in recording.windows(seconds, stride=stride, min_agents=min_agents):
        try:
            braid = Braid.from_trajectories(
                w.positions, w.times, angle, perturb_on_coincidence=True
            )
        except (CoincidentProjection, InvalidBraid) as exc:
            if skip_undefined:
                continue
            raise DatasetError(
                f"{recording.source}: window starting at t={w.start_time:.2f} s "
                f"(frame {int(w.frames[0])}): {exc}"
            ) from exc
        assert braid.agent_order is not None
        ids = tuple(int(w.ids[a]) for a in braid.agent_order)
        out.append(WindowBraid(w, ids, braid, braid.complexity()))
    return out
