"""The lock files in requirements/ agree with pyproject.toml and with the environment under test.

`make lock` writes them (pip-tools); every install path installs from them with hashes. These
checks need no network: they read pyproject.toml, the two locks and the installed packages'
metadata. When one fails, run `make lock` (and commit both locks), then `make test`.
"""

from __future__ import annotations

import re
import sysconfig
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
RUN_LOCK = ROOT / "requirements" / "run.txt"
TEST_LOCK = ROOT / "requirements" / "test.txt"
#: Packages a lock pins that nothing requires at run time: the project's build backend
#: (pip-compile --all-build-deps), installed so that `pip install --no-build-isolation -e .`
#: needs nothing unpinned.
BUILD_ONLY = {"setuptools", "wheel"}
#: Installed in every virtual environment by Python itself, not by the lock.
NOT_LOCKED = {"pip", "socnav"}
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+?)\s*(\\)?$")


def read_lock(path: Path) -> dict[str, tuple[str, frozenset[str]]]:
    """``{canonical name: (version, hashes)}`` of a pip-compile lock written with hashes."""
    pins: dict[str, tuple[str, set[str]]] = {}
    current = None
    for line in path.read_text().splitlines():
        match = _PIN.match(line)
        if match:
            current = canonicalize_name(match.group(1))
            assert current not in pins, f"{path.name} pins {current} twice"
            pins[current] = (match.group(2), set())
            continue
        stripped = line.strip()
        if stripped.startswith("--hash=sha256:") and current is not None:
            pins[current][1].add(stripped.split(":", 1)[1].rstrip(" \\"))
        elif stripped and not stripped.startswith("#"):
            raise AssertionError(f"{path.name}: a line that is not a pin or hash: {line!r}")
    return {name: (version, frozenset(hashes)) for name, (version, hashes) in pins.items()}


def project_requirements(*extras: str) -> list[Requirement]:
    """pyproject.toml's dependencies plus those of the named extras."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    lines = list(project["dependencies"])
    for extra in extras:
        lines += project["optional-dependencies"][extra]
    return [Requirement(line) for line in lines]


def closure(requirements: list[Requirement]) -> set[str]:
    """Every package the requirements need in this interpreter, from the installed metadata
    (markers evaluated, the extras asked for followed)."""
    seen: set[tuple[str, str]] = set()
    names: set[str] = set()
    todo = [(req, "") for req in requirements]
    while todo:
        req, via_extra = todo.pop()
        env = dict(default_environment(), extra=via_extra)
        if req.marker is not None and not req.marker.evaluate(env):
            continue
        name = canonicalize_name(req.name)
        names.add(name)
        for extra in {""} | set(req.extras):
            if (name, extra) in seen:
                continue
            seen.add((name, extra))
            for line in metadata.requires(name) or []:
                todo.append((Requirement(line), extra))
    return names


@pytest.fixture(scope="module")
def run_lock():
    return read_lock(RUN_LOCK)


@pytest.fixture(scope="module")
def test_lock():
    return read_lock(TEST_LOCK)


@pytest.mark.parametrize("lock_path, extras", [(RUN_LOCK, ()), (TEST_LOCK, ("test",))],
                         ids=["run", "test"])
def test_every_requirement_of_pyproject_is_pinned_within_its_range(lock_path, extras):
    pins = read_lock(lock_path)
    env = default_environment()
    for req in project_requirements(*extras):
        if req.marker is not None and not req.marker.evaluate(env):
            continue
        name = canonicalize_name(req.name)
        assert name in pins, f"{req} is in pyproject.toml but not in {lock_path.name}: make lock"
        version = pins[name][0]
        assert req.specifier.contains(version, prereleases=True), (
            f"{lock_path.name} pins {name}=={version}, outside pyproject.toml's {req}: make lock")


def test_every_pin_carries_hashes(run_lock, test_lock):
    for lock in (run_lock, test_lock):
        assert all(hashes for _, hashes in lock.values())


def test_the_runtime_lock_is_the_test_lock_cut_down(run_lock, test_lock):
    """A package in both locks has one version (and the same files): `make run` and `make test`
    run the server on the same releases."""
    for name, pin in run_lock.items():
        assert test_lock.get(name) == pin, f"{name}: run.txt {pin[0]} vs test.txt {test_lock.get(name, ('-',))[0]}"


@pytest.mark.parametrize("lock_path, extras", [(RUN_LOCK, ()), (TEST_LOCK, ("test",))],
                         ids=["run", "test"])
def test_the_lock_is_exactly_what_pyproject_needs(lock_path, extras):
    """Nothing missing (every dependency of a dependency pinned) and nothing stale (every pin
    needed by pyproject.toml's requirements, or the build backend)."""
    pins = set(read_lock(lock_path))
    needed = closure(project_requirements(*extras))
    assert not needed - pins, f"needed but not pinned in {lock_path.name}: {sorted(needed - pins)}"
    stale = pins - needed - BUILD_ONLY
    assert not stale, f"pinned in {lock_path.name} but needed by nothing: {sorted(stale)}"


def test_the_environment_under_test_is_the_test_lock(test_lock):
    """The suite runs on the locked releases: every installed distribution is pinned at the
    version installed, and every pin is installed."""
    # Only the environment's own site-packages: Ray, once imported, puts the packages it
    # vendors (ray/thirdparty_files: psutil, colorama) on sys.path.
    site = {Path(sysconfig.get_path(key)).resolve() for key in ("purelib", "platlib")}
    installed = {canonicalize_name(d.metadata["Name"]): d.version for d in metadata.distributions()
                 if Path(str(d.locate_file(""))).resolve() in site}
    wrong = {name: (version, test_lock[name][0]) for name, version in installed.items()
             if name in test_lock and test_lock[name][0] != version}
    assert not wrong, f"installed vs locked: {wrong}; rebuild the environment (make clean; make test)"
    extra = set(installed) - set(test_lock) - NOT_LOCKED
    assert not extra, f"installed but not in the lock: {sorted(extra)} (make clean; make test)"
    missing = set(test_lock) - set(installed)
    assert not missing, f"locked but not installed: {sorted(missing)}"


@pytest.mark.parametrize("path", ["Makefile", "Dockerfile"])
def test_every_install_path_installs_from_a_lock(path):
    """make (run, test, install) and the Docker image install the locked files with their hashes,
    and the project itself without resolving anything."""
    text = (ROOT / path).read_text()
    assert "--require-hashes" in text and "requirements/run.txt" in text
    assert re.search(r"pip install[^\n]*--no-deps[^\n]*-e \.", text), f"{path}: the project is not installed --no-deps"
    assert not re.search(r"pip install(?![^\n]*(--require-hashes|--no-deps))", text), (
        f"{path}: a pip install that resolves from the registry")
    if path == "Makefile":
        assert "requirements/test.txt" in text
