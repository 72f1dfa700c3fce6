"""Shared fixtures: the default config and the generated C built once per session into tmp.

Tests name a controller build by its role; its prefix, files and macros come from the committed
generated/manifest.json (:data:`MANIFEST`), never from a literal.

``EHS_TEST_GENERATED=<folder>`` points the suite (:data:`GENERATED`) at another copy of
generated/, as mutation testing (``python -m verify.mutants``) does with a mutated one: the
byte-for-byte guard is then skipped (the copy is deliberately not what the generator writes),
and the tests marked ``drift`` (those that fail on any byte change of the folder) are to be
deselected with ``-m "not drift"``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import NamedTuple

import pytest

from codegen import config, emit, manifest, scenario
from verify import build

REPO = Path(__file__).resolve().parents[1]
GENERATED_ENV = "EHS_TEST_GENERATED"
# the folder under test: generated/, or a (mutated) copy of it named by $EHS_TEST_GENERATED
OTHER_GENERATED = os.environ.get(GENERATED_ENV) or None
GENERATED = Path(OTHER_GENERATED).resolve() if OTHER_GENERATED else REPO / "generated"
PAPER = REPO / "configs" / "paper.toml"


def _guard() -> str | None:
    """Why generated/ cannot be tested (it must hold the C of configs/paper.toml: the tests'
    numbers are that scenario's), as the guard's one line; None if it can. A folder named by
    $EHS_TEST_GENERATED need only have a readable manifest."""
    if OTHER_GENERATED:  # its manifest was read at import (MANIFEST)
        return None
    try:
        emit.require_current(GENERATED, scenario.load(PAPER), "configs/paper.toml")
    except ValueError as e:
        return f"error: {e}"
    return None


def pytest_configure(config) -> None:
    problem = _guard()
    if problem is not None:
        pytest.exit(problem, returncode=2)  # before any test module is collected


# Read at collection, as the build matrix parametrises tests by it (None: pytest_configure
# has stopped the session already).
try:
    MANIFEST = manifest.load(GENERATED)
except manifest.StaleError as e:
    if OTHER_GENERATED:  # no guard would say why: stop here, one line
        raise pytest.UsageError(f"{GENERATED_ENV}={OTHER_GENERATED}: {e}") from None
    MANIFEST = None
IN_CI = os.environ.get("CI", "").lower() == "true"


def require_tool(name: str) -> str:
    """Path of a command-line tool; skip locally when it is missing, fail in CI."""
    path = shutil.which(name)
    if path is None:
        message = f"{name} not found on PATH (.ci/run installs it)"
        if IN_CI:
            pytest.fail(message)
        pytest.skip(message)
    return path


@pytest.fixture(scope="session")
def cfg() -> config.Config:
    return scenario.load(REPO / "configs" / "paper.toml")


@pytest.fixture(scope="session")
def cffi_cache(tmp_path_factory) -> Path:
    """The session's cffi build folder (worker processes load the extension from it)."""
    return tmp_path_factory.mktemp("cffi")


class Compiled(NamedTuple):
    ffi: object
    lib: object
    manifest: manifest.Manifest


@pytest.fixture(scope="session")
def compiled(cffi_cache) -> Compiled:
    """generated/ plus the simulator, compiled into a pytest temporary folder, with the
    manifest it was built from."""
    ffi, lib = build.build(GENERATED, cffi_cache)
    m = build.manifest_of(lib)
    assert m.builds == MANIFEST.builds, "generated/ was regenerated during the session"
    return Compiled(ffi, lib, m)


@pytest.fixture(scope="session")
def clib(compiled):
    """(ffi, lib) of :func:`compiled`."""
    return compiled.ffi, compiled.lib


def build_params(keep=lambda b: True) -> list:
    """The manifest's controller builds for which ``keep`` holds, as pytest params (id: role)."""
    return [pytest.param(b, id=b.role) for b in MANIFEST.builds if keep(b)]


@pytest.fixture(params=build_params())
def ctrl_build(request) -> manifest.BuildEntry:
    """Each controller build of generated/ in turn (its manifest entry)."""
    return request.param
