"""`wiregrasp grasp`: detector-driven episodes end to end (CSV, JSON, video), and refusals."""

import csv
import json

import numpy as np
import pytest


@pytest.fixture(scope="module")
def run(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("grasp")
    p = cli("grasp", "--episodes", "2", "--seed", "7", "--out", str(out / "report"),
             "--json", str(out / "s.json"), "--video", str(out / "ep.mp4"), "--quiet")
    return p, out


def test_ahsl_in_the_loop_writes_csv_json_and_video(run):
    p, out = run
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "s.json").read_text())
    for key in ("episodes", "successes", "success_rate", "median_time_to_grasp_s", "failures",
                "realtime_factor_median"):
        assert key in s
    assert s["episodes"] == 2 and s["source"]["method"] == "ahsl"
    with (out / "report" / "episodes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["seed"] for r in rows] == ["7", "8"] and [r["set"] for r in rows] == ["A", "B"]
    assert all(r["reason"] for r in rows) and float(rows[0]["found_rate"]) > 0.5
    # measured: both seeds grasped with the bundled model (README); one may fail on another
    # machine's floating point, not both
    assert s["successes"] >= 1, rows
    assert json.loads((out / "report" / "summary.json").read_text())["episodes"] == 2
    assert "ahsl" in p.stdout and "median" in p.stdout


def test_video_has_every_frame_with_overlay(run):
    import imageio.v2 as imageio

    p, out = run
    with imageio.get_reader(out / "ep.mp4", format="FFMPEG") as r:
        n = r.count_frames()
        first = r.get_data(0)
    assert n > 40 and first.shape == (480, 640, 3)
    # the caption's white text is drawn on the top rows
    assert np.mean(np.all(first[:30] > 240, axis=-1)) > 0.005


@pytest.mark.parametrize("args, needle", [
    (["--episodes", "0"], "--episodes"),
    (["--video", "x.avi"], ".mp4"),
    (["--noise-theta", "1"], "--features oracle"),
    (["--features", "oracle", "--method", "hough"], "--features detector"),
    (["--method", "hough", "--model", "m.npz"], "trained methods"),
    (["--model", "missing.npz"], "missing.npz"),
    (["--dropout", "1.5", "--features", "oracle"], "--dropout"),
    (["--seed", "-3"], "--seed"),
])
def test_bad_arguments_exit_2_with_one_line(cli, tmp_path, args, needle):
    p = cli("grasp", "--out", str(tmp_path / "r"), *args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
    assert not (tmp_path / "r" / "episodes.csv").exists()
