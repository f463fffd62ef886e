"""``socnav serve``: run the study server.

    socnav serve [--host 127.0.0.1] [--port 8000] [--data-dir var/data] [--no-demo]

The database is ``DATABASE_URL`` when set (e.g. ``postgresql+psycopg://...``), else an SQLite
file in the data folder; it is upgraded in place at every start. On the first run the demo
study is designed and its videos rendered (with a progress bar).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``socnav serve``."""
    parser = subparsers.add_parser(
        "serve", help="run the study server (participant page, dashboard, API)",
        description="Run the study server: upgrade the database, ensure the demo study, serve.")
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
    parser.set_defaults(func=run_serve)


def run_serve(args: argparse.Namespace) -> int:
    """Handler of ``socnav serve``."""
    from server.serve import serve
    from server.settings import Settings

    overrides = {key: value for key, value in (
        ("host", args.host), ("port", args.port), ("data_dir", args.data_dir),
        ("public_url", args.public_url)) if value is not None}
    settings = Settings(**overrides)
    return serve(settings, demo=not args.no_demo, access_log=args.access_log,
                 log_level=args.log_level)


def main(argv: list[str] | None = None) -> int:
    """``python -m socnav.serve_cli [options]``: ``socnav serve`` without the other commands."""
    import sys

    from socnav.cli import run_handler

    parser = argparse.ArgumentParser(prog="socnav serve")
    commands = parser.add_subparsers(dest="command", required=True)
    add_parser(commands)
    return run_handler(parser.parse_args(["serve", *(sys.argv[1:] if argv is None else argv)]))


if __name__ == "__main__":
    raise SystemExit(main())
