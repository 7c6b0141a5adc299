"""``wiregrasp bench`` on a tiny input: its figures are there, finite, positive and consistent
(speed itself is what the bench reports, not what a test checks)."""

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from controller.app import bench


def _positive(x) -> bool:
    return isinstance(x, float | int) and math.isfinite(x) and x > 0


@pytest.mark.slow
def test_sim_bench_figures(capsys):
    figures = bench.run(only="sim", frames=2, progress=False)
    assert set(figures) == {"sim"}
    r = figures["sim"]
    for key in ("bare_render_fps", "generate_fps_workers_1", "generate_fps_workers_2"):
        assert _positive(r[key]), key
    for w in (1, 2):
        per = r[f"generate_ms_per_frame_workers_{w}"]
        assert per and all(_positive(v) for v in per.values()), per
    assert math.isfinite(r["overhead_workers_1"])
    printed = capsys.readouterr().out
    for key in ("bare_render_fps", "generate_fps_workers_1", "generate_fps_workers_2"):
        assert f"{r[key]:.1f} frames/s" in printed, key
    assert f"{100 * r['overhead_workers_1']:.0f}%" in printed


def test_detector_bench_figures(capsys):
    figures = bench.run(only="detector", frames=2, progress=False)
    assert set(figures) == {"detector"}
    r = figures["detector"]
    assert r["n_frames"] == 2 and r["size"] == "320x240"  # one fresh frame of A and one of B
    for key in ("fast_fps", "reference_fps", "speedup", "hough_fps"):
        assert _positive(r[key]), key
    assert r["patch_label_agreement"] >= 0.99  # the bundled model: fast path = reference path
    assert r["table"] in capsys.readouterr().out


@pytest.mark.slow
def test_loop_bench_figures(capsys, monkeypatch):
    # one episode of the oracle with its image and of ahsl-plus in one process (the command
    # plays every source; `wiregrasp bench --only loop`); ahsl-plus's detections counted
    from detector.plus.detector import AhslPlus

    calls = []
    real = AhslPlus.detect

    def counted(self, image, **kwargs):
        calls.append(image.shape)
        return real(self, image, **kwargs)

    monkeypatch.setattr(AhslPlus, "detect", counted)
    r = bench.bench_loop(1, 2024, sources=("oracle_rendered", "ahsl-plus", "ahsl-plus_hanging"))
    assert set(r) == {"oracle_rendered", "ahsl-plus", "ahsl-plus_hanging"}
    for k, v in r.items():
        assert v["episodes"] == 1 and _positive(v["realtime_factor"]), k
        assert v["steps"] > 50 and all(x >= 0 for x in v["stages_ms"].values()), k
        assert set(v["stages_ms"]) == set(bench.STAGES), k
        assert _positive(v["relative_to_oracle_rendered"]), k
        # the processor time: at least the step's own (the loop's thread), and the factor it
        # would allow on every core is above the one measured, which cannot beat it
        assert v["cpu_ms_per_step"] > 0 and 0 < v["cores_used"] <= bench._cores() + 0.1, k
        assert v["cpu_bound_realtime_factor"] >= 0.9 * v["realtime_factor"], k
    # each source against the oracle with its image, same run: that one is 1 against itself
    assert r["oracle_rendered"]["relative_to_oracle_rendered"] == 1.0
    # the detector stage is ahsl-plus's on its camera frames, one a control step (the oracle
    # with its image never calls it)
    assert len(calls) == r["ahsl-plus"]["steps"] + r["ahsl-plus_hanging"]["steps"]
    assert set(calls) == {(240, 320, 3)}
    assert "ahsl-plus" in bench.stage_table(r)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")
def test_processor_time_counts_the_processes_named():
    # a child that does a fixed piece of work; its time is counted once it is named (read
    # before it is waited for: an ended child keeps its figures until then)
    child = subprocess.Popen([sys.executable, "-c", "sum(i * i for i in range(3_000_000))"])
    os.waitid(os.P_PID, child.pid, os.WEXITED | os.WNOWAIT)  # ended, not yet waited for
    mine = bench._cpu_seconds()
    both = bench._cpu_seconds((child.pid,))
    child.wait()
    assert both - mine > 0.05
    assert bench._cpu_seconds((child.pid,)) - bench._cpu_seconds() < 0.05  # gone: nothing
