"""Fixtures shared by several test files."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest


@pytest.fixture
def cmake_on_path(monkeypatch) -> str:
    """The cmake that fmpy's build_platform_binary runs: the virtual environment's (the `cmake`
    package of the `test` extra), else one on PATH. Without either the test fails: a fresh
    machine with `pip install -e '.[test]'` has it, so the rebuild tests never skip."""
    venv_bin = Path(sys.executable).parent
    cmake = shutil.which("cmake", path=str(venv_bin)) or shutil.which("cmake")
    if cmake is None:
        pytest.fail("cmake not found: `pip install -e '.[test]'` installs it into the virtual environment")
    monkeypatch.setenv("PATH", str(Path(cmake).parent) + os.pathsep + os.environ.get("PATH", ""))
    return cmake
