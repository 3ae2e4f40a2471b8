"""The lock file pins what the tests run on (issue 18).

``requirements/lock.txt`` (made by ``make lock`` with ``uv pip compile``)
must pin, to one exact version, every requirement that ``pyproject.toml``
declares for the package, each of its extras and the build backend, and each
pin must satisfy the declared range. Run by ``make test``, the environment
under test must be the locked one; ``make test-latest`` runs on the newest
releases instead and sets ``PIPETRACK_UNLOCKED=1``, which skips that check.
"""

from __future__ import annotations

import os
import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements" / "lock.txt"
PYPROJECT = ROOT / "pyproject.toml"


def _declared() -> list[Requirement]:
    project = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))
    reqs = [Requirement(r) for r in project["project"]["dependencies"]]
    for extra in project["project"].get("optional-dependencies", {}).values():
        reqs.extend(Requirement(r) for r in extra)
    reqs.extend(Requirement(r) for r in project["build-system"]["requires"])
    return reqs


def _locked() -> dict[str, list[Requirement]]:
    pins: dict[str, list[Requirement]] = {}
    for raw in LOCK.read_text(encoding="utf-8").splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        req = Requirement(line)
        pins.setdefault(canonicalize_name(req.name), []).append(req)
    return pins


def _applies(req: Requirement) -> bool:
    return req.marker is None or req.marker.evaluate(dict(default_environment()))


def _pinned_version(req: Requirement) -> str:
    (spec,) = req.specifier
    assert spec.operator == "==", f"{req}: the lock must pin with =="
    return spec.version


def test_lock_pins_each_line_to_one_exact_version() -> None:
    for reqs in _locked().values():
        for req in reqs:
            _pinned_version(req)


@pytest.mark.parametrize("declared", _declared(), ids=str)
def test_every_declared_requirement_is_locked_within_its_range(declared: Requirement) -> None:
    pins = _locked().get(canonicalize_name(declared.name))
    assert pins, f"{declared.name} is declared in pyproject.toml but not in the lock: make lock"
    for pin in pins:
        version = _pinned_version(pin)
        assert declared.specifier.contains(version, prereleases=True), (
            f"lock pins {declared.name}=={version}, outside pyproject's {declared.specifier}"
        )


@pytest.mark.skipif(
    os.environ.get("PIPETRACK_UNLOCKED") == "1", reason="make test-latest: newest releases"
)
def test_the_environment_under_test_is_the_locked_one() -> None:
    wrong = []
    for name, reqs in _locked().items():
        for req in filter(_applies, reqs):
            want = _pinned_version(req)
            try:
                have = metadata.version(name)
            except metadata.PackageNotFoundError:
                have = "missing"
            if have != want:
                wrong.append(f"{name}: locked {want}, installed {have}")
    assert not wrong, "environment differs from requirements/lock.txt: " + "; ".join(wrong)
