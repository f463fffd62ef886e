"""Checking an uploaded episode file before anything of it is inflated: :func:`check_episode_npz`.

An episode file (:meth:`planners.episode.Episode.save`) is a zip of ``.npy`` members. Deflate
compresses a run of zeros about a thousand times, so a 32 MiB upload could inflate to tens of
GiB. Before :meth:`Episode.load` reads it, :func:`check_episode_npz` reads only

- the zip's central directory: every member's name and declared uncompressed size (Python's
  :mod:`zipfile`, which :func:`numpy.load` uses, never inflates a member past its declared
  size, so the declared sizes bound what the load can allocate), and
- each member's ``.npy`` header (the first few hundred bytes of the member, through
  :func:`numpy.lib.format.read_magic` / ``read_array_header_*``): its dtype and shape,

and refuses a file whose members would inflate to more than ``max_inflated_bytes``, that
holds more agents than the sandbox's websocket accepts (``protocol.MAX_AGENTS``) or more samples
than its longest run (``protocol.MAX_SAMPLES``), or whose arrays are not the episode's (names,
dtypes, shapes). Each refusal names the limit.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from planners.errors import SocnavError

#: The members of an episode file and the shape each has (``T`` samples, ``n`` agents, ``m``
#: collisions, ``P`` planner groups; ``()`` for the JSON metadata string).
EPISODE_MEMBERS: dict[str, tuple[str, ...]] = {
    "meta": (),
    "times": ("T",),
    "positions": ("T", "n", "2"),
    "velocities": ("T", "n", "2"),
    "goals": ("T", "n", "2"),
    "arrival_times": ("n",),
    "collisions": ("m", "3"),
    "planner_seconds": ("T", "P"),
}
#: The longest ``.npy`` header read (numpy writes 128 bytes or a few multiples of it).
MAX_HEADER_BYTES = 4096


class UploadRefused(SocnavError):
    """An uploaded episode file beyond the limits, or not an episode file; the message says
    which limit."""


def _mib(size: float) -> str:
    return f"{size / 2**20:.1f} MiB"


def _header(archive: zipfile.ZipFile, info: zipfile.ZipInfo) -> tuple[tuple[int, ...], np.dtype]:
    """``(shape, dtype)`` from a member's ``.npy`` header (inflating only the header)."""
    with archive.open(info) as member:
        try:
            version = np.lib.format.read_magic(member)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(
                    member, max_header_size=MAX_HEADER_BYTES)
            elif version in ((2, 0), (3, 0)):
                shape, _, dtype = np.lib.format.read_array_header_2_0(
                    member, max_header_size=MAX_HEADER_BYTES)
            else:
                raise ValueError(f"unknown .npy version {version}")
        except (ValueError, EOFError, OSError, SyntaxError) as error:
            raise UploadRefused(f"member {info.filename!r} is not a .npy array ({error})") from None
    return tuple(int(x) for x in shape), dtype


def check_episode_npz(path: str | Path, *, max_agents: int, max_samples: int,
                      max_inflated_bytes: int) -> dict[str, Any]:
    """Refuse (:class:`UploadRefused`) an episode file beyond the limits, reading only the zip
    directory and the members' ``.npy`` headers; returns ``{"samples", "agents",
    "inflated_bytes"}`` of an accepted file.

    Args:
        path: the uploaded file (on disk).
        max_agents: the most agents (``n``) an episode may have.
        max_samples: the most samples (``T``) an episode may have.
        max_inflated_bytes: the most bytes its members may inflate to, in total.
    """
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError, ValueError) as error:
        raise UploadRefused(f"not an episode file (not a zip archive: {error})") from None
    with archive:
        infos = archive.infolist()
        names = {info.filename for info in infos}
        expected = {f"{name}.npy" for name in EPISODE_MEMBERS}
        if len(infos) != len(names) or names != expected:
            extra = sorted(names - expected)[:5]
            missing = sorted(expected - names)
            raise UploadRefused(
                "not an episode file: it must hold exactly the members "
                f"{', '.join(sorted(expected))}"
                + (f"; unexpected: {', '.join(map(repr, extra))}" if extra else "")
                + (f"; missing: {', '.join(missing)}" if missing else "")
                + ("; a member appears twice" if len(infos) != len(names) else ""))
        inflated = sum(info.file_size for info in infos)
        if inflated > max_inflated_bytes:
            raise UploadRefused(
                f"the episode file would inflate to {_mib(inflated)}; the limit is "
                f"{_mib(max_inflated_bytes)} of arrays (at most {max_agents} agents and "
                f"{max_samples} samples)")
        sizes: dict[str, int] = {}
        for info in infos:
            name = info.filename[:-len(".npy")]
            shape, dtype = _header(archive, info)
            if dtype.hasobject:
                raise UploadRefused(f"member {name!r} holds Python objects ({dtype}); episode "
                                    f"files hold numbers and one JSON string")
            pattern = EPISODE_MEMBERS[name]
            if len(shape) != len(pattern):
                raise UploadRefused(f"member {name!r} has shape {shape}; an episode's {name} "
                                    f"is ({', '.join(pattern)})")
            nbytes = math.prod(shape) * dtype.itemsize
            if nbytes > info.file_size:
                raise UploadRefused(f"member {name!r} declares {nbytes} bytes of data but "
                                    f"holds at most {info.file_size}")
            for symbol, size in zip(pattern, shape):
                if symbol.isdigit():
                    if size != int(symbol):
                        raise UploadRefused(f"member {name!r} has shape {shape}; an episode's "
                                            f"{name} is ({', '.join(pattern)})")
                elif sizes.setdefault(symbol, size) != size:
                    raise UploadRefused(f"member {name!r} has {size} along {symbol!r}, other "
                                        f"members {sizes[symbol]}")
        agents, samples = sizes.get("n", 0), sizes.get("T", 0)
        if agents > max_agents:
            raise UploadRefused(f"the episode has {agents} agents; the sandbox shows at most "
                                f"{max_agents}")
        if samples > max_samples:
            raise UploadRefused(f"the episode has {samples} samples; the sandbox shows at most "
                                f"{max_samples}")
    return {"samples": samples, "agents": agents, "inflated_bytes": inflated}


__all__ = ["EPISODE_MEMBERS", "UploadRefused", "check_episode_npz"]
