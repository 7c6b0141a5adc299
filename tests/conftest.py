"""Headless rendering for every test (MUJOCO_GL must be set before mujoco is first imported),
and the ``cli`` fixture: the ``wiregrasp`` command in a fresh process."""

import os
import subprocess
import sys

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


def _run_cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "controller.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


@pytest.fixture(scope="session")
def cli():
    """``cli(*args)``: run ``wiregrasp ARGS`` in a subprocess; a CompletedProcess."""
    return _run_cli
