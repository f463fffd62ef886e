"""Stimulus videos: served only from the stimulus folder, by content-addressed name, with Range."""

from __future__ import annotations

import hashlib
import os

import pytest


@pytest.fixture
def video(settings) -> tuple[str, bytes]:
    data = bytes(range(256)) * 40  # 10240 bytes
    name = hashlib.sha256(data).hexdigest() + ".mp4"
    (settings.stimuli_dir / name).write_bytes(data)
    return name, data


def test_serves_a_stimulus_with_caching_headers(client, video) -> None:
    name, data = video
    response = client.get(f"/media/stimuli/{name}")
    assert response.status_code == 200
    assert response.content == data
    assert response.headers["content-type"] == "video/mp4"
    assert "immutable" in response.headers["cache-control"]
    assert response.headers.get("accept-ranges") == "bytes"


def test_range_requests(client, video) -> None:
    name, data = video
    response = client.get(f"/media/stimuli/{name}", headers={"Range": "bytes=100-199"})
    assert response.status_code == 206
    assert response.content == data[100:200]
    assert response.headers["content-range"] == f"bytes 100-199/{len(data)}"
    tail = client.get(f"/media/stimuli/{name}", headers={"Range": "bytes=-10"})
    assert tail.status_code == 206 and tail.content == data[-10:]
    unsatisfiable = client.get(f"/media/stimuli/{name}", headers={"Range": "bytes=99999-"})
    assert unsatisfiable.status_code == 416


def test_head(client, video) -> None:
    name, data = video
    response = client.head(f"/media/stimuli/{name}")
    assert response.status_code == 200
    assert int(response.headers["content-length"]) == len(data)
    assert response.content == b""


@pytest.mark.parametrize("path", [
    "/media/stimuli/" + "A" * 64 + ".mp4",            # upper-case hex
    "/media/stimuli/" + "a" * 63 + ".mp4",            # too short
    "/media/stimuli/" + "a" * 64 + ".webm",           # other extension
    "/media/stimuli/" + "a" * 64 + ".mp4",            # well-formed but absent
    "/media/stimuli/..%2Fsocnav.sqlite3",
    "/media/stimuli/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
    "/media/stimuli/..%252F..%252Fsocnav.sqlite3",
    "/media/stimuli/",
])
def test_refuses_anything_else(client, video, path) -> None:
    assert client.get(path).status_code == 404


def test_does_not_follow_links_out_of_the_folder(client, settings, tmp_path) -> None:
    secret = tmp_path / "secret.mp4"
    secret.write_bytes(b"not a stimulus")
    name = hashlib.sha256(b"link").hexdigest() + ".mp4"
    os.symlink(secret, settings.stimuli_dir / name)
    assert client.get(f"/media/stimuli/{name}").status_code == 404
    folder = hashlib.sha256(b"folder").hexdigest() + ".mp4"
    (settings.stimuli_dir / folder).mkdir()
    assert client.get(f"/media/stimuli/{folder}").status_code == 404


def test_stimulus_path_unit(tmp_path) -> None:
    from server.api.routes.media import stimulus_path

    name = "0" * 64 + ".mp4"
    assert stimulus_path(tmp_path, name) is None
    (tmp_path / name).write_bytes(b"x")
    assert stimulus_path(tmp_path, name) == (tmp_path / name).resolve()
    assert stimulus_path(tmp_path, "../" + name) is None
    assert stimulus_path(tmp_path, name + "\n") is None
