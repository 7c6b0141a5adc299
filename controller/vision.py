"""A detector in a process of its own: the vision node apart from the control node.

On a robot the camera's detector and the arm's controller are separate programs. In one Python
process they share one interpreter lock: the detector's Python work and the env's (physics
bookkeeping, scene update, sky and sensor model) take turns even on two cores, and every short
call that lets the lock go (a GL or OpenCV call, a large NumPy operation) waits up to a switch
interval to get it back while the other thread runs Python.  :class:`DetectorProcess` runs the
detector in a child process instead, so the two overlap on the machine's cores; the loop's
latency (``controller.loop.run_episode``, ``latency_steps`` ≥ 1) already gives the detector a
control period to work in.

The child gets a copy of the detector (pickled once, at start) and answers ``detect(image)``
for one frame at a time, in order, so the answers are the ones the detector gives in this
process, frame for frame: the same episode either way.  The child is started with the
``spawn`` method (never a fork of a process that may hold a GL context) and ends with
:meth:`DetectorProcess.close`, with the parent, or when the object is collected.
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
import signal
from collections.abc import Callable
from multiprocessing.connection import wait

import numpy as np

__all__ = ["DetectorProcess", "VisionProcessError"]


class VisionProcessError(RuntimeError):
    """The detector's process could not start, or ended while it was asked for a frame."""


def _serve(conn, payload: bytes, initializer) -> None:
    """The child: run ``initializer``, load the detector, answer frames until told to stop.
    Ctrl-C is the parent's to handle: it stops this process (or the pipe's end does)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        initializer()
    det = pickle.loads(payload)
    conn.send(("ready", getattr(det, "name", type(det).__name__)))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the parent went away
            return
        if msg is None:
            return
        image, kwargs = msg
        try:
            answer = ("ok", det.detect(image, **kwargs))
        except Exception as exc:  # noqa: BLE001 - handed to the caller, who re-raises it
            try:
                pickle.dumps(exc)
            except Exception:  # noqa: BLE001 - an exception that cannot travel
                exc = VisionProcessError(f"{type(exc).__name__}: {exc}")
            answer = ("error", exc)
        try:
            conn.send(answer)
        except OSError:  # the parent went away
            return


class DetectorProcess:
    """``detect(image)`` of ``detector`` (anything with ``detect`` that pickles), computed in a
    child process.  ``initializer``: a module-level function the child runs first (e.g. one
    BLAS and OpenCV thread).  An error the detector raises (a bad image) is raised here."""

    def __init__(self, detector, *, initializer: Callable[[], None] | None = None,
                 start_timeout_s: float = 120.0):
        try:
            payload = pickle.dumps(detector)
        except Exception as exc:  # noqa: BLE001 - reported as what it means here
            raise VisionProcessError(f"the detector cannot be sent to a process of its own "
                                     f"({type(exc).__name__}: {exc})") from None
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, args=(child, payload, initializer),
                                 name="wiregrasp-vision", daemon=True)
        self._proc.start()
        child.close()
        ready = wait([self._conn, self._proc.sentinel], start_timeout_s)
        try:
            if self._conn not in ready:
                raise EOFError
            _, self.name = self._conn.recv()
        except EOFError:
            code = self._proc.exitcode
            self.close()
            raise VisionProcessError(
                "the detector's process " + (f"did not start within {start_timeout_s:g} s"
                                             if code is None else
                                             f"ended while starting (exit code {code})")
                + "; a script that starts one must guard its entry point with "
                "if __name__ == '__main__'") from None

    def detect(self, image, **kwargs):
        if self._proc is None:
            raise VisionProcessError("the detector's process was closed")
        try:
            self._conn.send((np.ascontiguousarray(image), kwargs))
            kind, value = self._conn.recv()
        except (EOFError, BrokenPipeError, ConnectionResetError):
            raise VisionProcessError(f"the detector's process ended (exit code "
                                     f"{self._proc.exitcode})") from None
        if kind == "error":
            raise value
        return value

    @property
    def pid(self) -> int | None:
        """The child's process id (None once closed)."""
        return self._proc.pid if self._proc is not None else None

    @property
    def alive(self) -> bool:
        return self._proc is not None and self._proc.is_alive()

    def close(self) -> None:
        """Stop the child and wait for it (a second call does nothing)."""
        proc, self._proc = getattr(self, "_proc", None), None
        if proc is None:
            return
        try:
            self._conn.send(None)
        except (OSError, ValueError):
            pass
        proc.join(timeout=10)
        if proc.is_alive():
            proc.terminate()
            proc.join(timeout=5)
        self._conn.close()

    def __enter__(self) -> DetectorProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass
