"""``socnav serve``: run the study server.

    socnav serve [--host 127.0.0.1] [--port 8000] [--data-dir var/data] [--no-demo]

The database is ``DATABASE_URL`` when set (e.g. ``postgresql+psycopg://...``), else an SQLite
file in the data folder; it is upgraded in place at every start. The server answers at once;
on the first run the demo study is designed and its videos rendered in the background (progress
bars with fixed totals here, a "being prepared" page at ``/study/demo`` and the build's progress
on the dashboard meanwhile). The options are the server's
own (:mod:`server.serve_options`, also ``python -m server.serve``).
"""

from __future__ import annotations

import argparse

from server.serve_options import add_arguments, settings_overrides


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``socnav serve``."""
    parser = subparsers.add_parser(
        "serve", help="run the study server (participant page, dashboard, API)",
        description="Run the study server: upgrade the database, ensure the demo study, serve.")
    add_arguments(parser)
    parser.set_defaults(func=run_serve)


def run_serve(args: argparse.Namespace) -> int:
    """Handler of ``socnav serve``."""
    from server.serve import serve  # the server (uvicorn, FastAPI) only when it is run
    from server.settings import Settings

    return serve(Settings(**settings_overrides(args)), demo=not args.no_demo,
                 access_log=args.access_log, log_level=args.log_level)
