"""Running the server: ``socnav serve`` (:func:`serve`), the server's own entry point
``python -m server.serve`` (:func:`main`, the same options; what ``socnav bench server`` starts
in a child process) and an in-process server for tests (:class:`BackgroundServer`).

``socnav serve`` upgrades the database, ensures the demo study (designing and rendering its
videos on the first run), prints the participant and dashboard URLs and how to create a
researcher account, then runs uvicorn. uvicorn's access log is off by default because it
prints client addresses, which the study does not keep.
"""

from __future__ import annotations

import argparse
import logging
import socket
import sys
import threading
import time
from typing import Any, Optional, Sequence

import uvicorn

from planners.errors import SocnavError
from server.serve_options import add_arguments, settings_overrides
from server.settings import Settings

log = logging.getLogger(__name__)


class ServeError(SocnavError):
    """The server could not start (bad address, port in use, database trouble)."""


def bind_socket(host: str = "127.0.0.1", port: int = 0) -> socket.socket:
    """A listening TCP socket (``SO_REUSEADDR``); ``port=0`` picks a free port."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        raise ServeError(f"cannot listen on {host}:{port}: {error.strerror or error}") from None
    sock.listen(2048)
    sock.set_inheritable(True)
    return sock


class BackgroundServer:
    """A uvicorn server for an app, in a background thread (tests, benchmarks).

    ``with BackgroundServer(app) as server: httpx.get(server.url + "/api/health")``. ``port=0``
    picks a free port; a stopped server can be started again on the same port with a new app.
    """

    def __init__(self, app: Any, *, host: str = "127.0.0.1", port: int = 0,
                 log_level: str = "warning") -> None:
        self.app = app
        self.host = host
        self.port = port
        self.log_level = log_level
        self._server: Optional[uvicorn.Server] = None
        self._thread: Optional[threading.Thread] = None
        self._socket: Optional[socket.socket] = None

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    def start(self, timeout_s: float = 20.0) -> str:
        """Start serving; returns the base URL once the app's startup has finished."""
        self._socket = bind_socket(self.host, self.port)
        self.port = self._socket.getsockname()[1]
        # proxy_headers off: forwarded headers are read by the app, from trusted proxies only
        # (server.ratelimit.client_address, Settings.trusted_proxies).
        config = uvicorn.Config(self.app, log_level=self.log_level, access_log=False,
                                lifespan="on", timeout_graceful_shutdown=5, proxy_headers=False)
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._server.run, kwargs={"sockets": [self._socket]},
                                        name=f"uvicorn-{self.port}", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self._server.started:
            if not self._thread.is_alive():
                raise ServeError("the server thread stopped during startup")
            if time.monotonic() > deadline:
                raise ServeError(f"the server did not start within {timeout_s} s")
            time.sleep(0.01)
        return self.url

    def stop(self, timeout_s: float = 20.0) -> None:
        """Stop gracefully (in-flight requests finish) and close the listening socket."""
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout_s)
        if self._socket is not None:
            self._socket.close()
        self._server = self._thread = self._socket = None

    def __enter__(self) -> "BackgroundServer":
        self.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()


def serve(settings: Settings, *, demo: bool = True, access_log: bool = False,
          log_level: str = "info", out: Any = None) -> int:
    """Upgrade the database, ensure the demo study, print the URLs and run uvicorn (blocking)."""
    from server.app import create_app
    from server.db import Database, upgrade
    from server.demo import DemoStudyError, ensure_demo_study

    out = out or sys.stdout
    try:
        settings.ensure_dirs()
    except OSError as error:
        raise ServeError(f"cannot create the data folder {settings.data_dir}: {error}") from None
    database = Database.from_settings(settings)
    try:
        upgrade(database)
    except Exception as error:  # noqa: BLE001 - report any database failure plainly
        raise ServeError(f"cannot open or upgrade the database "
                         f"{database.url.render_as_string(hide_password=True)}: {error}") from error
    if demo:
        try:
            info = ensure_demo_study(settings, database=database, progress=True)
            if info.missing_files:
                print(f"warning: {len(info.missing_files)} demo video(s) are missing from "
                      f"{settings.stimuli_dir}", file=sys.stderr)
        except DemoStudyError as error:
            print(f"warning: no demo study: {error}", file=sys.stderr)
    sock = bind_socket(settings.host, settings.port)
    port = sock.getsockname()[1]
    base = settings.public_url.rstrip("/") if settings.public_url else f"http://{settings.host}:{port}"
    print(f"socnav study server, database {database.url.render_as_string(hide_password=True)}", file=out)
    print(f"  participant page: {base}/study/{settings.demo_slug}", file=out)
    print(f"  dashboard:        {base}/dashboard", file=out)
    print(f"  researcher login: create one with `socnav admin create-user USERNAME"
          f"{'' if str(settings.data_dir) == 'var/data' else f' --data-dir {settings.data_dir}'}`",
          file=out)
    out.flush()
    app = create_app(settings, database=database)
    config = uvicorn.Config(app, log_level=log_level, access_log=access_log, lifespan="on",
                            timeout_graceful_shutdown=10, proxy_headers=False)
    try:
        uvicorn.Server(config).run(sockets=[sock])
    finally:
        sock.close()
        database.dispose()
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m server.serve [--host H] [--port P] [--data-dir D] [--no-demo] ...``.

    :class:`Settings` come from the environment (``SOCNAV_*``, ``DATABASE_URL``) with the
    options over them; then :func:`serve`. A user error (:class:`ServeError`, any
    :class:`~planners.errors.SocnavError`) exits with status 2 and its message on stderr.
    """
    parser = argparse.ArgumentParser(prog="python -m server.serve",
                                     description="Run the study server.")
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return serve(Settings(**settings_overrides(args)), demo=not args.no_demo,
                     access_log=args.access_log, log_level=args.log_level)
    except SocnavError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
