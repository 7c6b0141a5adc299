"""Headless rendering for every test (MUJOCO_GL must be set before mujoco is first imported);
the property tests' examples derived from their own text, so every run tries the same ones (a
test that fails, fails on every machine); the ``cli`` fixture: the ``wiregrasp`` command in a
fresh process; and ``refusal``: the command run in this process on arguments it must refuse
(quick: no interpreter start-up)."""

import os
import subprocess
import sys
from dataclasses import dataclass

import pytest
from hypothesis import settings

os.environ.setdefault("MUJOCO_GL", "egl")
settings.register_profile("wiregrasp", derandomize=True, deadline=None)
settings.load_profile("wiregrasp")


def _run_cli(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "controller.app.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd)


@pytest.fixture(scope="session")
def cli():
    """``cli(*args)``: run ``wiregrasp ARGS`` in a subprocess; a CompletedProcess."""
    return _run_cli


@dataclass(frozen=True)
class Outcome:
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def refusal(capsys):
    """``refusal(*args)``: ``controller.app.cli.main(ARGS)`` in this process, its exit status
    (argparse's SystemExit included) and what it printed; an uncaught exception fails the test,
    as a traceback would."""
    from controller.app.cli import main

    def run(*args):
        capsys.readouterr()
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:
            code = exc.code
        out = capsys.readouterr()
        return Outcome(code, out.out, out.err)

    return run
