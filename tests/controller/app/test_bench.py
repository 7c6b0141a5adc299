"""``wiregrasp bench`` on a tiny input: its figures are there, finite, positive and consistent
(speed itself is what the bench reports, not what a test checks)."""

import math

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
    assert r["overhead_workers_1"] == pytest.approx(
        r["bare_render_fps"] / r["generate_fps_workers_1"] - 1.0)
    printed = capsys.readouterr().out
    assert f"{r['bare_render_fps']:.1f} frames/s" in printed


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
def test_loop_bench_figures(capsys):
    # one episode of the oracle with its image and of ahsl-plus in one process (the command
    # plays every source; `wiregrasp bench --only loop`)
    r = bench.bench_loop(1, 2024, sources=("oracle_rendered", "ahsl-plus"))
    assert set(r) == {"oracle_rendered", "ahsl-plus"}
    for k, v in r.items():
        assert v["episodes"] == 1 and _positive(v["realtime_factor"]), k
        assert v["steps"] > 50 and all(x >= 0 for x in v["stages_ms"].values()), k
        # the host's speed cancels: each source against the oracle with its image, same run
        assert v["relative_to_oracle_rendered"] == pytest.approx(
            v["realtime_factor"] / r["oracle_rendered"]["realtime_factor"]), k
    # the detector's stage is there for ahsl-plus and (nearly) nothing for the oracle
    assert r["ahsl-plus"]["stages_ms"]["detector"] > 10 * r["oracle_rendered"]["stages_ms"][
        "detector"]
    assert "ahsl-plus" in bench.stage_table(r)
