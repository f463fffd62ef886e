"""Episodes as MCAP with Foxglove's schemas, read back with the mcap library."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.reader import make_reader

from planners.export_mcap import braid_summary, write_mcap
from planners.scenarios import antipodal
from planners.sim import simulate


@pytest.fixture(scope="module")
def episode():
    return simulate(antipodal(4, seed=3, planner="sm"))


def _read(path):
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        messages = [(c.topic, s.name, json.loads(m.data), m.log_time)
                    for s, c, m in reader.iter_messages()]
    return summary, metadata, messages


def test_schemas_channels_and_counts(tmp_path, episode):
    path = tmp_path / "run.mcap"
    written = write_mcap(episode, path)
    summary, metadata, messages = _read(path)
    names = {schema.name for schema in summary.schemas.values()}
    assert names == {"foxglove.SceneUpdate", "foxglove.FrameTransform", "foxglove.PoseInFrame"}
    assert all(s.encoding == "jsonschema" for s in summary.schemas.values())
    counts = {c.topic: summary.statistics.channel_message_counts.get(cid, 0)
              for cid, c in summary.channels.items()}
    T, n = episode.times.size, episode.n
    assert counts["/agents"] == T and counts["/tf"] == T * n
    assert counts["/goals"] == 1 and counts["/braid"] == 1
    assert all(counts[f"/agent_{i}/pose"] == T for i in range(n))
    assert counts == written["messages"]
    # the poses are the episode's positions, at the episode's times
    poses = [(m, t) for topic, _, m, t in messages if topic == "/agent_2/pose"]
    k = T // 2
    assert poses[k][1] == round(episode.times[k] * 1e9)
    assert poses[k][0]["pose"]["position"]["x"] == pytest.approx(episode.positions[k, 2, 0])
    braid = braid_summary(episode)
    assert json.loads(metadata["socnav"]["braid_word"]) == braid["word"]
    assert json.loads(metadata["socnav"]["complexity"]) == pytest.approx(braid["complexity"])
    strands = [m for topic, _, m, _ in messages if topic == "/braid"][0]["entities"]
    assert {e["id"] for e in strands} >= {f"strand_{i}" for i in range(n)}
    top = max(p["z"] for p in strands[0]["lines"][0]["points"])
    assert top > 0  # time runs upward


def test_absent_agents_get_no_messages(tmp_path, episode):
    from dataclasses import replace

    positions = episode.positions.copy()
    positions[:5, 1] = np.nan
    gappy = replace(episode, positions=positions)
    write_mcap(gappy, tmp_path / "gap.mcap", braid=braid_summary(gappy, [0, 2, 3]))
    summary, _, messages = _read(tmp_path / "gap.mcap")
    counts = {c.topic: summary.statistics.channel_message_counts.get(cid, 0)
              for cid, c in summary.channels.items()}
    assert counts["/agent_1/pose"] == episode.times.size - 5
    first = [m for topic, _, m, _ in messages if topic == "/agents"][0]
    assert "agent_1" not in {e["id"] for e in first["entities"]}
    assert {d["id"] for d in first["deletions"]} == {"agent_1"}
