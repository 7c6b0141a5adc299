"""`wiregrasp grasp`: detector-driven episodes end to end (CSV, JSON, video), and refusals."""

import csv
import json
import statistics
from collections import Counter

import numpy as np
import pytest

from controller.loop import REASONS


@pytest.fixture(scope="module")
def run(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("grasp")
    p = cli("grasp", "--episodes", "2", "--seed", "7", "--out", str(out / "report"),
             "--json", str(out / "s.json"), "--video", str(out / "ep.mp4"), "--quiet")
    return p, out


@pytest.mark.slow
def test_the_default_detector_in_the_loop_writes_rows_and_their_summary(run):
    p, out = run
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "s.json").read_text())
    assert json.loads((out / "report" / "summary.json").read_text()) == s
    assert s["episodes"] == 2 and s["source"]["method"] == "ahsl-plus"  # the default
    assert "by_wind" not in s and "by mean wind" not in p.stdout  # the fixed world is calm
    assert not (out / "report" / "by_wind.png").exists()
    with (out / "report" / "episodes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["seed"] for r in rows] == ["7", "8"] and [r["set"] for r in rows] == ["A", "B"]
    won = [r for r in rows if r["success"] == "1"]
    assert s["successes"] == len(won) and s["success_rate"] == len(won) / 2
    assert s["failures"] == dict(Counter(r["reason"] for r in rows if r["success"] != "1"))
    if won:
        assert s["median_time_to_grasp_s"] == pytest.approx(
            statistics.median(float(r["time_to_grasp_s"]) for r in won))
    for r in rows:
        assert r["reason"] in REASONS and (r["reason"] == "grasped") == (r["success"] == "1")
        assert 0.9 < float(r["found_rate"]) <= 1.0  # ahsl-plus sees the wire on most frames
    # what the loop achieves with the bundled model: both grasped.  README: 200 of 200, a
    # failure rate below 3 / 200 (the rule of three); on 2 episodes the binomial SE at 0.985
    # is 0.086, and 3 SE below is 0.73 of them: 2 (1 of 2 is 0.5)
    assert s["successes"] == 2, rows
    # the command prints the same figures
    assert f"{s['success_rate']:.3f}" in p.stdout
    (by_set,) = [line for line in p.stdout.splitlines() if "by set" in line]
    assert all(f"{r['set']} {int(r['success'])}/1" in by_set for r in rows), by_set


@pytest.mark.slow
def test_video_has_every_step_of_episode_0_with_overlay(run):
    import imageio.v2 as imageio

    p, out = run
    with (out / "report" / "episodes.csv").open() as fh:
        first = next(csv.DictReader(fh))
    with imageio.get_reader(out / "ep.mp4", format="FFMPEG") as r:
        n = r.count_frames()
        frame = r.get_data(0)
    # one frame per 20 Hz control step, then the last one held for a second
    assert n == round(20 * float(first["sim_time_s"])) + 20
    assert frame.shape == (480, 640, 3)  # the 320 x 240 camera, doubled
    # the caption's white text is drawn on the top rows
    assert np.mean(np.all(frame[:30] > 240, axis=-1)) > 0.005


@pytest.mark.parametrize("args, needle", [
    (["--episodes", "0"], "--episodes"),
    (["--video", "x.avi"], ".mp4"),
    (["--noise-theta", "1"], "--features oracle"),
    (["--features", "oracle", "--method", "hough"], "--features detector"),
    (["--method", "hough", "--model", "m.npz"], "trained methods"),
    (["--model", "missing.npz"], "missing.npz"),
    (["--dropout", "1.5", "--features", "oracle"], "--dropout"),
    (["--seed", "-3"], "--seed"),
    (["--vision-process", "--workers", "2", "--episodes", "2"], "--workers 1"),
    (["--vision-process", "--features", "oracle"], "--features detector"),
    (["--vision-process", "--method", "rangefinder"], "reads no image"),
    (["--wind", "3"], "--dynamics hanging"),
    (["--dynamics", "hanging", "--wind", "-2"], "--wind"),
    (["--dynamics", "swinging"], "--dynamics"),
])
def test_bad_arguments_exit_2_with_one_line(refusal, tmp_path, monkeypatch, args, needle):
    monkeypatch.chdir(tmp_path)
    p = refusal("grasp", "--out", str(tmp_path / "r"), *args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
    assert not (tmp_path / "r" / "episodes.csv").exists()


def test_the_hanging_robot_in_the_loop_reports_by_wind(cli, tmp_path):
    p = cli("grasp", "--features", "oracle", "--episodes", "2", "--seed", "1003", "--dynamics",
            "hanging", "--out", str(tmp_path / "r"), "--json", str(tmp_path / "s.json"),
            "--quiet")
    assert p.returncode == 0, p.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["dynamics"] == "hanging" and s["wind_mps"] is None
    assert sum(v["episodes"] for v in s["by_wind"].values()) == 2
    assert sum(v["episodes"] for v in s["by_vibration"].values()) == 2
    with (tmp_path / "r" / "episodes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert all(0.0 <= float(r["wind_mps"]) <= 10.7 for r in rows)
    assert all(float(r["roll_period_estimate_s"]) > 0.5 for r in rows)
    assert "by mean wind" in p.stdout and "by the wire's motion" in p.stdout
    assert (tmp_path / "r" / "by_wind.png").stat().st_size > 5_000
