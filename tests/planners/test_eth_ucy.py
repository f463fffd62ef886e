"""ETH/UCY loader, windows of co-present pedestrians and their braids (real shared files)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planners.datasets import Recording, load_eth_ucy, window_braids
from planners.errors import CoincidentProjection, DatasetError, SocnavError
from planners.topology import Braid

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "eth_ucy"
HOTEL = DATA / "biwi_hotel.txt"
ZARA = DATA / "crowds_zara01.txt"


def test_the_shared_recordings_are_there():
    """CI lays ../shared beside the clone; without it the tests below would mean nothing."""
    assert HOTEL.exists() and ZARA.exists(), f"shared data not found at {DATA}"


@pytest.fixture(scope="module")
def hotel() -> Recording:
    return load_eth_ucy(HOTEL)


@pytest.fixture(scope="module")
def zara() -> Recording:
    return load_eth_ucy(ZARA)


@pytest.mark.parametrize("name, peds, first, last", [("hotel", 390, 1, 18061), ("zara", 148, 0, 9000)])
def test_real_files_load(name, peds, first, last, request):
    rec: Recording = request.getfixturevalue(name)
    assert rec.dt == pytest.approx(0.4)  # estimated from the velocity columns
    assert rec.ids.size == peds == len(rec.tracks)
    assert rec.frames[0] == first and rec.frames[-1] == last
    assert np.all(np.diff(rec.frames) == 10)
    assert rec.times[1] == pytest.approx(0.4)
    rows = sum(tr.frames.size for tr in rec.tracks.values())
    assert rows == int(rec.present.sum()) == (6544 if name == "hotel" else 5005)
    # dense array agrees with the tracks
    tr = rec.tracks[int(rec.ids[3])]
    k = (tr.frames - rec.frames[0]) // 10
    assert np.array_equal(rec.positions[k, 3], tr.positions)
    assert np.all(np.isnan(rec.positions[~rec.present]))


@pytest.mark.parametrize("seconds", [2.0, 4.0, 8.0])
def test_real_windows_are_co_present(zara, seconds):
    windows = list(zara.windows(seconds))
    assert windows
    m = round(seconds / zara.dt)
    for w in windows:
        assert w.positions.shape == (m + 1, w.ids.size, 2) and w.ids.size >= 2
        assert np.all(np.isfinite(w.positions))
        assert w.times[-1] - w.times[0] == pytest.approx(seconds)
        for pid in w.ids:
            frames = set(zara.tracks[int(pid)].frames.tolist())
            assert set(w.frames.tolist()) <= frames
    starts = [w.start_time for w in windows]
    assert all(b - a >= seconds - 1e-9 for a, b in zip(starts, starts[1:]))


def test_real_windows_need_perturbation_and_window_braids_handle_it(hotel, zara):
    hits = 0
    for rec in (hotel, zara):
        for w in rec.windows(4.0):
            try:
                Braid.from_trajectories(w.positions, w.times)
            except CoincidentProjection:
                hits += 1
    assert hits >= 2  # exactly repeated coordinates occur in the real annotations
    rows = window_braids(zara, 4.0)
    assert len(rows) == len(list(zara.windows(4.0)))
    for ids, braid, c in rows:
        assert len(ids) == braid.n and set(ids) <= set(zara.ids.tolist())
        assert c == pytest.approx(braid.complexity()) and c >= 0.0
    assert max(r.complexity for r in rows) > 1.0
    assert sum(len(r.braid) for r in rows) > 100


def test_real_window_braid_matches_final_order(zara):
    for row in window_braids(zara, 8.0):
        w = row.window
        order_end = tuple(int(w.ids[a]) for a in np.argsort(w.positions[-1, :, 0]))
        p = row.braid.permutation()
        assert tuple(row.ids[j] for j in np.argsort(p)) == order_end


# -- synthetic files -------------------------------------------------------------------------


def _write(tmp_path: Path, rows: list[str], name: str = "scene.txt") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(rows) + "\n")
    return path


def _line(frame, ped, x, y, vx=1.0, vy=0.0):
    return f"{frame}\t{ped}\t{x:.3f}\t{y:.3f}\t{vx:.3f}\t{vy:.3f}"


def test_gap_breaks_co_presence(tmp_path):
    rows = []
    for k in range(8):
        rows.append(_line(10 * k, 1, 0.4 * k, 0.0))
        rows.append(_line(10 * k, 2, 5.0 - 0.4 * k, 1.0, -1.0))
        if k != 5:  # pedestrian 3 is missing frame 50
            rows.append(_line(10 * k, 3, 0.4 * k, 3.0))
    rec = load_eth_ucy(_write(tmp_path, rows))
    assert rec.dt == pytest.approx(0.4)
    windows = list(rec.windows(1.2))  # 3 intervals -> samples 0-3, 3-6
    assert [w.frames[0] for w in windows] == [0, 30]
    assert windows[0].ids.tolist() == [1, 2, 3]
    assert windows[1].ids.tolist() == [1, 2]
    # ped 1 and 2 cross (x: 0->2.8 and 5->2.2) with 1 left and below (smaller y) -> negative
    rows_b = window_braids(rec, 2.8)
    assert len(rows_b) == 1 and rows_b[0].ids == (1, 2)
    assert rows_b[0].braid.word == (-1,)
    assert list(rec.windows(100.0)) == []
    with pytest.raises(DatasetError, match="positive"):
        list(rec.windows(-1.0))
    with pytest.raises(DatasetError, match="shorter than one frame"):
        list(rec.windows(0.1))


def test_empty_frames_are_kept_on_the_grid(tmp_path):
    rows = [_line(0, 1, 0, 0), _line(0, 2, 1, 1), _line(30, 1, 1.2, 0), _line(30, 2, 2, 1),
            _line(40, 1, 1.6, 0), _line(40, 2, 2.4, 1)]
    rec = load_eth_ucy(_write(tmp_path, rows))
    assert rec.frames.tolist() == [0, 10, 20, 30, 40]
    assert not rec.present[1:3].any()
    assert [w.frames[0] for w in rec.windows(0.4)] == [30]


@pytest.mark.parametrize(
    "rows, pattern",
    [
        (["0 1 0.0 0.0 0.0 0.0", "10 1 0.0 0.0 0.0"], r"scene\.txt:2: expected 6 columns"),
        (["0 1 0.0 0.0 0.0 0.0", "", "10 1 abc 0.0 0.0 0.0"], r"scene\.txt:3: non-numeric value 'abc'"),
        (["0.5 1 0.0 0.0 0.0 0.0"], r"scene\.txt:1: frame and pedestrian_id must be integers"),
        (["0 1 nan 0.0 0.0 0.0"], r"scene\.txt:1: non-finite"),
        (["0 1 0 0 0 0", "0 1 1 1 0 0"], "duplicate row for frame 0, pedestrian_id 1"),
        (["0 1 0 0 0 0", "10 1 0 0 0 0", "20 1 0 0 0 0", "25 2 0 0 0 0"], "frame 25 is off the frame grid"),
        (["# only a comment"], "no data rows"),
    ],
)
def test_malformed_files_name_file_and_line(tmp_path, rows, pattern):
    path = _write(tmp_path, rows)
    with pytest.raises(DatasetError, match=pattern) as info:
        load_eth_ucy(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, SocnavError) and isinstance(info.value, ValueError)


def test_missing_file(tmp_path):
    with pytest.raises(DatasetError, match="file not found"):
        load_eth_ucy(tmp_path / "nope.txt")


def test_dt_fallback_and_override(tmp_path):
    rows = [_line(10 * k, p, k + p, p, 0.0) for k in range(3) for p in (1, 2)]
    path = _write(tmp_path, rows)
    assert load_eth_ucy(path).dt == 0.4  # no velocity information: nominal 2.5 Hz
    assert load_eth_ucy(path, dt=0.5).times[-1] == pytest.approx(1.0)
    with pytest.raises(DatasetError, match="dt must be"):
        load_eth_ucy(path, dt=-1.0)


def test_from_arrays_with_absent_agents():
    t = np.arange(5) * 0.1
    pos = np.zeros((5, 3, 2))
    pos[:, :, 0] = np.arange(3)[None, :] + t[:, None]
    pos[:, :, 1] = np.arange(3)[None, :]
    pos[2, 1] = np.nan
    rec = Recording.from_arrays(pos, t, ids=np.array([7, 8, 9]))
    assert rec.dt == pytest.approx(0.1)
    ws = list(rec.windows(0.4))
    assert len(ws) == 1 and ws[0].ids.tolist() == [7, 9]
    with pytest.raises(DatasetError, match="evenly spaced"):
        Recording.from_arrays(pos, np.array([0, 0.1, 0.3, 0.4, 0.5]))
    bad = pos.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(DatasetError, match="only one coordinate"):
        Recording.from_arrays(bad, t)
