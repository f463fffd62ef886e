"""A throwaway PostgreSQL server for the tests (used by the fixtures at the end of conftest.py).

:class:`PostgresServer` runs ``initdb`` into a fresh folder under the system temp dir, starts
``postgres`` on it (TCP on 127.0.0.1 at a free port, its unix socket in that folder, trust
authentication: nothing outside this machine can reach it), hands out databases
(:meth:`PostgresServer.create_database`, optionally copied from a template database) and, on
:meth:`PostgresServer.stop`, shuts the server down and deletes the folder.

``initdb`` and ``postgres`` refuse to run as root: as root, they run as the unprivileged
``postgres`` OS user (``runuser -u postgres --``), which owns the folder.

The server binaries come from Debian's ``postgresql`` package (``/usr/lib/postgresql/*/bin``,
installed by ``make test``), or from ``PATH``. Missing binaries (or a missing ``psycopg``) are a
test failure that says to run ``make test``, never a silent skip.
"""

from __future__ import annotations

import glob
import os
import pwd
import re
import shutil
import socket
import subprocess
import tempfile
import time
import uuid
from pathlib import Path
from typing import Optional

MISSING_HINT = ("run `make test` (it installs Debian's postgresql package as root, and the "
                "`test` extra with psycopg)")

#: Settings of the throwaway cluster. fsync=off: the data is deleted at the end anyway.
SERVER_OPTIONS = {"listen_addresses": "127.0.0.1", "max_connections": "300", "fsync": "off",
                  "full_page_writes": "off", "log_min_messages": "warning", "TimeZone": "UTC"}


class PostgresUnavailable(RuntimeError):
    """The server binaries or the driver are missing (the message says how to get them)."""


def _version_key(path: str) -> tuple[int, ...]:
    match = re.search(r"/postgresql/([0-9.]+)/", path)
    return tuple(int(p) for p in match.group(1).split(".") if p) if match else (0,)


def find_bindir() -> Path:
    """The folder with ``initdb``, ``pg_ctl`` and ``postgres`` (newest Debian version first)."""
    candidates = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"), key=_version_key, reverse=True)
    on_path = shutil.which("initdb")
    if on_path:
        candidates.append(on_path)
    for initdb in candidates:
        bindir = Path(initdb).parent
        if all(os.access(bindir / name, os.X_OK) for name in ("initdb", "pg_ctl", "postgres")):
            return bindir
    raise PostgresUnavailable(
        "PostgreSQL server binaries not found (no /usr/lib/postgresql/*/bin/initdb, no initdb "
        f"on PATH): {MISSING_HINT}")


def require_psycopg() -> None:
    try:
        import psycopg  # noqa: F401
    except ImportError as error:
        raise PostgresUnavailable(f"the psycopg driver is not installed ({error}): {MISSING_HINT}") from None


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class PostgresServer:
    """One throwaway PostgreSQL cluster; :meth:`start` it, then :meth:`stop` it (deletes it)."""

    user = "postgres"  # the database superuser initdb creates (trust auth, loopback only)

    def __init__(self, bindir: Optional[Path] = None) -> None:
        require_psycopg()
        self.bindir = bindir or find_bindir()
        self.root: Optional[Path] = None
        self.port = 0
        self.started = False
        self._os_user: Optional[pwd.struct_passwd] = None
        if os.geteuid() == 0:
            try:
                self._os_user = pwd.getpwnam("postgres")
            except KeyError:
                raise PostgresUnavailable(
                    f"running as root but there is no `postgres` OS user to run the server as: {MISSING_HINT}"
                ) from None

    # ------------------------------------------------------------------ paths, commands

    @property
    def data_dir(self) -> Path:
        assert self.root is not None
        return self.root / "data"

    @property
    def socket_dir(self) -> Path:
        assert self.root is not None
        return self.root / "socket"

    @property
    def log_file(self) -> Path:
        assert self.root is not None
        return self.root / "server.log"

    def _command(self, *args: str) -> list[str]:
        if self._os_user is not None:
            return ["runuser", "-u", self._os_user.pw_name, "--", *args]
        return list(args)

    def _run(self, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
        return subprocess.run(self._command(*args), capture_output=True, text=True, timeout=timeout,
                              cwd=self.root)

    def log_tail(self, chars: int = 3000) -> str:
        try:
            return self.log_file.read_text(errors="replace")[-chars:]
        except OSError:
            return "(no server log)"

    # ------------------------------------------------------------------ life cycle

    def start(self, attempts: int = 3) -> "PostgresServer":
        # Under the system temp dir (world-traversable /tmp), not pytest's 0700 tmp_path: the
        # postgres OS user must reach it.
        self.root = Path(tempfile.mkdtemp(prefix="socnav-pg-"))
        self.socket_dir.mkdir(mode=0o700)
        if self._os_user is not None:
            for path in (self.root, self.socket_dir):
                os.chown(path, self._os_user.pw_uid, self._os_user.pw_gid)
        done = self._run(str(self.bindir / "initdb"), "-D", str(self.data_dir), "-U", self.user,
                         "--auth=trust", "--encoding=UTF8", "--locale=C", "--no-sync", timeout=120)
        if done.returncode != 0:
            raise RuntimeError(f"initdb failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
        for attempt in range(attempts):  # another process may take the free port meanwhile
            self.port = _free_port()
            options = " ".join(
                [f"-p {self.port}", f"-k {self.socket_dir}"]
                + [f"-c {key}={value}" for key, value in SERVER_OPTIONS.items()])
            done = self._run(str(self.bindir / "pg_ctl"), "-D", str(self.data_dir), "-l",
                             str(self.log_file), "-o", options, "-w", "-t", "60", "start", timeout=90)
            if done.returncode == 0:
                self.started = True
                return self
            if attempt == attempts - 1:
                raise RuntimeError(f"pg_ctl start failed ({done.returncode}):\n{done.stdout}\n"
                                   f"{done.stderr}\n--- server log ---\n{self.log_tail()}")
            time.sleep(0.2)
        raise AssertionError("unreachable")

    def stop(self) -> None:
        """Stop the server (fast shutdown: open connections are cut) and delete its folder."""
        try:
            if self.started:
                done = self._run(str(self.bindir / "pg_ctl"), "-D", str(self.data_dir), "-m",
                                 "fast", "-w", "-t", "60", "stop", timeout=90)
                if done.returncode != 0:  # leave nothing running
                    self._run(str(self.bindir / "pg_ctl"), "-D", str(self.data_dir), "-m",
                              "immediate", "-w", "stop", timeout=60)
                self.started = False
        finally:
            if self.root is not None:
                shutil.rmtree(self.root, ignore_errors=True)
                self.root = None

    def __enter__(self) -> "PostgresServer":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ databases

    def url(self, database: str = "postgres", *, driver: str = "postgresql+psycopg") -> str:
        """A SQLAlchemy URL of ``database`` on this server (TCP, 127.0.0.1)."""
        return f"{driver}://{self.user}@127.0.0.1:{self.port}/{database}"

    def admin_execute(self, *statements: str) -> None:
        """Run statements on the maintenance database, outside a transaction (CREATE DATABASE)."""
        import psycopg

        with psycopg.connect(host="127.0.0.1", port=self.port, user=self.user, dbname="postgres",
                             autocommit=True, connect_timeout=10) as connection:
            for statement in statements:
                connection.execute(statement)

    def create_database(self, name: Optional[str] = None, *, template: str = "template0") -> str:
        """Create a database (a copy of ``template``, which must have no open connections);
        returns its SQLAlchemy URL."""
        name = name or f"t_{uuid.uuid4().hex[:16]}"
        self.admin_execute(f'CREATE DATABASE "{name}" TEMPLATE "{template}"')
        return self.url(name)

    def drop_database(self, name: str) -> None:
        self.admin_execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
