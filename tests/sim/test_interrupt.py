"""Ctrl-C during ``wiregrasp generate --workers 2``: the parent says it was interrupted, in one
line, and no worker prints a traceback; the same command then resumes to the complete set.

A terminal's Ctrl-C sends SIGINT to every process of the command's process group, its workers
too: the test starts the command in a group of its own and signals that group.  Which process
takes it first is a race, so the test also signals the workers alone first, at two moments
(while they import and set up their renderer, and while they render): a worker that took it
would print a traceback and die whatever the parent does next.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim.dataset import open_dataset
from sim.distributed import interrupts_held
from sim.generate import generate

COUNT = 30
SEED = 17
COMMAND = [sys.executable, "-m", "controller.app.cli", "generate", "--set", "A", "--count",
           str(COUNT), "--seed", str(SEED), "--workers", "2", "--quiet"]
BOUND_S = 300.0  # generous: the machine may be busy


def _as_from_a_terminal() -> None:
    """In the command's process before it starts: Ctrl-C at its default, as a command typed at
    a terminal has it.  A suite run in the background by a shell without job control ignores
    SIGINT, and a child inherits that: the command would rightly ignore the test's Ctrl-C and
    run to its end (exit 0, nothing on stderr)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _parts(out: Path) -> int:
    return len(list((out / ".parts").glob("*.json")))


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _workers(pid: int) -> list[int]:
    """The command's worker processes (multiprocessing's resource tracker is not one)."""
    found = []
    for child in _children(pid):
        try:
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmdline:
            found.append(child)
    return found


def _wait_for(proc: subprocess.Popen, ready, what: str) -> None:
    """Poll, within a generous bound, until ``ready()``; fail if the command ends first."""
    deadline = time.monotonic() + BOUND_S
    while not ready():
        if proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"the command ended (exit {proc.returncode}) before {what}:\n{err}")
        if time.monotonic() > deadline:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            pytest.fail(f"not {what} within {BOUND_S:g} s")
        time.sleep(0.005)


def _ctrl_c(proc: subprocess.Popen) -> tuple[int, str]:
    """SIGINT to the command's whole group, as a terminal's Ctrl-C; its exit status and
    stderr."""
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=BOUND_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("the command did not end after Ctrl-C")
    return proc.returncode, err


def _interrupted_run(out: Path, moment: str) -> tuple[int, str]:
    """One run of the command, Ctrl-C'd at ``moment``; its exit status and stderr."""
    proc = subprocess.Popen([*COMMAND, "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_as_from_a_terminal)
    have = _parts(out)
    if moment == "pool starting":  # the folder's first run: the manifest comes just before
        _wait_for(proc, (out / "manifest.json").exists, "the manifest was written")
        return _ctrl_c(proc)
    if moment == "workers starting":
        _wait_for(proc, lambda: len(_workers(proc.pid)) == 2, "two workers started")
    else:
        _wait_for(proc, lambda: _parts(out) >= have + 3, "3 more frames were written")
    workers = _workers(proc.pid)
    for pid in workers:
        os.kill(pid, signal.SIGINT)
    now = _parts(out)
    _wait_for(proc, lambda: _parts(out) >= now + 3,
              "3 more frames were written after the workers' SIGINT")
    assert _workers(proc.pid) == workers, f"{moment}: a worker died of SIGINT"
    return _ctrl_c(proc)


@pytest.mark.slow
def test_ctrl_c_with_workers_is_one_line_and_the_run_resumes(tmp_path):
    # before: now and then a worker's traceback (or its "Process SpawnPoolWorker-2:" header)
    # came with the parent's line
    if not Path(f"/proc/{os.getpid()}/task/{os.getpid()}/children").exists():
        pytest.skip("needs /proc/PID/task/PID/children to find the workers")
    out = tmp_path / "set"
    for moment in ("pool starting", "workers starting", "workers rendering"):
        code, err = _interrupted_run(out, moment)
        lines = err.strip().splitlines()
        assert code == 2 and "Traceback" not in err, (moment, code, err)
        assert len(lines) == 1 and lines[0].startswith("wiregrasp generate: interrupted"), \
            (moment, err)
        assert _parts(out) < COUNT
    done = subprocess.run([*COMMAND, "--out", str(out)], capture_output=True, text=True,
                          timeout=BOUND_S)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert len(open_dataset(out)) == COUNT
    # the set made at once: nothing a terminated worker was writing is left behind
    at_once = tmp_path / "at_once"
    generate("A", COUNT, SEED, at_once, workers=1, progress=False)
    for sub in ("labels.csv", "manifest.json", "images/000004.png", "masks/000029.png"):
        assert (out / sub).read_bytes() == (at_once / sub).read_bytes()
    assert sorted(p.relative_to(out) for p in out.rglob("*")) == \
        sorted(p.relative_to(at_once) for p in at_once.rglob("*"))


def test_a_ctrl_c_ignored_by_the_command_is_ignored_while_workers_start():
    # before: the block that holds Ctrl-C back while workers start put its own handler in
    # place of an ignored SIGINT, so a command run in the background (SIGINT ignored) was
    # interrupted if the signal came then, and at no other moment
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        try:
            with interrupts_held():
                os.kill(os.getpid(), signal.SIGINT)
        except KeyboardInterrupt:
            pytest.fail("an ignored Ctrl-C was raised when the workers had started")
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


def test_a_ctrl_c_while_workers_start_is_raised_when_they_have():
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with interrupts_held():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.01)  # held back: the block is not left early
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)
