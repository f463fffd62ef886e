"""The study server's start-up options, shared by ``python -m server.serve`` and ``socnav serve``.

Light on purpose (argparse only): the command line builds its parser from here without
importing the server.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of :func:`main` (where to listen, the data folder, the demo, logging)."""
    parser.add_argument("--host", default=None, help="address to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=None, help="port (default 8000; 0 picks one)")
    parser.add_argument("--data-dir", type=Path, default=None,
                        help="folder of the database and the stimulus videos (default var/data)")
    parser.add_argument("--public-url", default=None,
                        help="the URL participants reach the server at (printed links)")
    parser.add_argument("--no-demo", action="store_true", help="do not create the demo study")
    parser.add_argument("--access-log", action="store_true",
                        help="log every request (uvicorn's access log shows client addresses)")
    parser.add_argument("--log-level", default="info",
                        choices=["critical", "error", "warning", "info", "debug"])


def settings_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`~server.settings.Settings` fields the parsed options set (unset ones are
    left to the environment and the defaults)."""
    return {key: value for key, value in (
        ("host", args.host), ("port", args.port), ("data_dir", args.data_dir),
        ("public_url", args.public_url)) if value is not None}
