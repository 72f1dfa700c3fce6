"""Shared fixtures: the default config and the generated C built once per session into tmp."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from codegen import config
from verify import build

REPO = Path(__file__).resolve().parents[1]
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
    return config.load(REPO / "configs" / "paper.toml")


@pytest.fixture(scope="session")
def cffi_cache(tmp_path_factory) -> Path:
    """The session's cffi build folder (worker processes load the extension from it)."""
    return tmp_path_factory.mktemp("cffi")


@pytest.fixture(scope="session")
def clib(cffi_cache):
    """(ffi, lib) of generated/ plus the simulator, compiled into a pytest temporary folder."""
    return build.build(REPO / "generated", cffi_cache)
