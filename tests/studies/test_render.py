"""Stimulus videos: decodable H.264 MP4, content cache, atomic writes."""

import dataclasses
import hashlib
import os

import av
import numpy as np
import pytest

from planners.scenarios import antipodal
from planners.sim import simulate
from studies.legibility.render import (COLOURS, RenderError, content_key, frame_positions,
                                       render_stimulus)
from studies.legibility.stimuli import Stimulus

SIZE = 96
SECONDS = 2.0


@pytest.fixture(scope="module")
def short_episode():
    """The first 2 s of a 3-agent ORCA run (a short clip keeps the test fast)."""
    ep = simulate(antipodal(3, seed=1, planner="orca"))
    k = int(round(SECONDS / ep.scenario.dt)) + 1
    return dataclasses.replace(ep, times=ep.times[:k], positions=ep.positions[:k],
                               velocities=ep.velocities[:k], goals=ep.goals[:k],
                               planner_seconds=ep.planner_seconds[:k])


def _near(image, colour, tol=40):
    return np.all(np.abs(image.astype(int) - np.array(colour)) <= tol, axis=-1)


def test_render_produces_a_decodable_h264_mp4(short_episode, tmp_path):
    video = render_stimulus(short_episode, 0, 1, tmp_path, size=SIZE, fps=30)
    assert not video.cached
    assert video.path.parent == tmp_path and video.path.name == f"{video.sha256}.mp4"
    data = video.path.read_bytes()
    assert hashlib.sha256(data).hexdigest() == video.sha256
    assert data.find(b"moov") < data.find(b"mdat")  # +faststart: the index comes first
    expected = int(round(short_episode.duration * 30)) + 1
    assert video.frames == expected
    with av.open(str(video.path)) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264"
        assert stream.average_rate == 30
        assert (stream.width, stream.height) == (SIZE, SIZE)
        assert stream.codec_context.pix_fmt == "yuv420p"
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    assert abs(len(frames) - SECONDS * 30) <= 2
    middle = frames[len(frames) // 2]
    assert _near(middle, COLOURS["red"]).sum() >= 10
    assert _near(middle, COLOURS["blue"]).sum() >= 10
    assert _near(middle, COLOURS["other"], tol=20).sum() >= 10  # the third agent is grey
    print(f"render: {video.frames} frames of {SIZE}px in {video.seconds_to_render:.2f} s "
          f"({video.frames_per_second:.0f} frames/s)")


def test_cache_reuses_the_file_without_rendering(short_episode, tmp_path):
    first = render_stimulus(short_episode, 0, 1, tmp_path, size=SIZE)
    mtime = os.stat(first.path).st_mtime_ns
    calls = []
    second = render_stimulus(short_episode, 0, 1, tmp_path, size=SIZE,
                             progress=lambda done, total: calls.append(done))
    assert second.cached and not calls
    assert second.path == first.path and second.sha256 == first.sha256
    assert second.content_key == first.content_key and second.frames == first.frames
    assert os.stat(second.path).st_mtime_ns == mtime
    other = render_stimulus(short_episode, 1, 0, tmp_path, size=SIZE)  # colours swapped
    assert not other.cached and other.content_key != first.content_key
    assert other.sha256 != first.sha256


def test_content_key_depends_on_the_inputs(short_episode):
    base = content_key(short_episode, 0, 1, size=SIZE, fps=30)
    assert base == content_key(short_episode, 0, 1, size=SIZE, fps=30)
    assert base != content_key(short_episode, 0, 1, size=SIZE + 2, fps=30)
    assert base != content_key(short_episode, 0, 1, size=SIZE, fps=25)
    moved = dataclasses.replace(short_episode, positions=short_episode.positions + 1e-9)
    assert base != content_key(moved, 0, 1, size=SIZE, fps=30)


def test_an_interrupted_render_leaves_no_file(short_episode, tmp_path):
    def crash(done, total):
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        render_stimulus(short_episode, 0, 1, tmp_path, size=SIZE, progress=crash)
    leftovers = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert leftovers == []
    # and the next call renders from scratch
    video = render_stimulus(short_episode, 0, 1, tmp_path, size=SIZE)
    assert not video.cached and video.path.is_file()


def test_progress_reports_every_frame(short_episode, tmp_path):
    seen = []
    video = render_stimulus(short_episode, 0, 2, tmp_path, size=32, fps=10,
                            progress=lambda done, total: seen.append((done, total)))
    assert seen == [(k, video.frames) for k in range(1, video.frames + 1)]


def test_a_set_reports_frames_and_videos(short_episode, tmp_path):
    from studies.legibility.render import render_stimulus_set

    def stimulus(key, red, blue):
        return Stimulus(id=key, seed=1, planner="orca", n=3, complexity=1.0, red=red, blue=blue,
                        truth="left", passing_time_s=1.0, duration_s=short_episode.duration,
                        episode=short_episode)

    seen = []
    videos = render_stimulus_set([stimulus("a", 0, 1), stimulus("b", 1, 0)], tmp_path, size=32,
                                 fps=10, progress=False, on_progress=lambda *a: seen.append(a))
    frames = videos["a"].frames
    assert seen == ([(0, 2, k, frames) for k in range(1, frames + 1)] + [(1, 2, 0, 0)]
                    + [(1, 2, k, frames) for k in range(1, frames + 1)] + [(2, 2, 0, 0)])
    seen.clear()
    render_stimulus_set([stimulus("a", 0, 1)], tmp_path, size=32, fps=10, progress=False,
                        on_progress=lambda *a: seen.append(a))
    assert seen == [(1, 1, 0, 0)]  # cached: no frames, the video counted


def test_render_a_stimulus_uses_its_pair(short_episode, tmp_path):
    stimulus = Stimulus(id="x", seed=1, planner="orca", n=3, complexity=1.0, red=2, blue=0,
                        truth="left", passing_time_s=1.0, duration_s=short_episode.duration,
                        episode=short_episode)
    video = render_stimulus(stimulus, out_dir=tmp_path, size=SIZE)
    assert video.content_key == content_key(short_episode, 2, 0, size=SIZE, fps=30)


@pytest.mark.parametrize("kwargs", [{"size": 95}, {"size": 8}, {"fps": 0}])
def test_bad_video_settings_raise(short_episode, tmp_path, kwargs):
    with pytest.raises(RenderError):
        render_stimulus(short_episode, 0, 1, tmp_path, **kwargs)


@pytest.mark.parametrize("red, blue", [(0, 0), (0, 3), (-1, 0)])
def test_bad_agent_indices_raise(short_episode, tmp_path, red, blue):
    with pytest.raises(RenderError):
        render_stimulus(short_episode, red, blue, tmp_path, size=SIZE)


def test_frame_positions_interpolate_linearly():
    times = np.array([0.0, 1.0])
    positions = np.array([[[0.0, 0.0]], [[3.0, -3.0]]])
    out = frame_positions(times, positions, fps=4)
    assert out.shape == (5, 1, 2)
    assert np.allclose(out[:, 0, 0], [0.0, 0.75, 1.5, 2.25, 3.0])
    assert np.allclose(out[:, 0, 1], -out[:, 0, 0])
