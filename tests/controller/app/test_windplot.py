"""Success by mean wind: the summary's buckets, their table and their plot."""

import math

from controller.app.episodes import summarise
from controller.app.windplot import by_wind_lines, plot_by_wind


def _row(seed, wind, amp, ok, dynamics="hanging"):
    return {"seed": seed, "set": "A", "dynamics": dynamics, "success": int(ok),
            "reason": "grasped" if ok else "closed on nothing",
            "time_to_grasp_s": "7.0" if ok else "", "realtime_factor": "2",
            "found_rate": "", "wind_mps": wind, "vibration_amplitude_mm": amp}


def test_buckets_split_by_wind_and_by_the_wires_motion(tmp_path):
    rows = [_row(1, 0.5, 0.0, True), _row(2, 1.9, 0.0, True), _row(3, 3.0, 2.0, False),
            _row(4, 9.5, 0.0, True), _row(5, 10.7, 5.0, False)]
    s = summarise(rows)
    assert {k: (v["successes"], v["episodes"]) for k, v in s["by_wind"].items()} == {
        "0-2 m/s": (2, 2), "2-4 m/s": (0, 1), ">=8 m/s": (1, 2)}
    assert {k: (v["successes"], v["episodes"]) for k, v in s["by_vibration"].items()} == {
        "still wire": (3, 3), "vibrating wire": (0, 2)}
    assert math.isnan(s["by_wind"]["2-4 m/s"]["median_time_to_grasp_s"])
    lines = by_wind_lines({"oracle": s})
    assert lines[0] == "| mean wind | oracle |" and "| 0-2 m/s | 2/2 |" in lines
    assert "| vibrating wire | 0/2 |" in lines
    png = plot_by_wind({"oracle": s}, tmp_path / "w.png")
    assert png.stat().st_size > 5_000


def test_the_fixed_worlds_rows_have_no_wind_buckets():
    # before: the fixed world's rows, calm (wind 0), were put in the 0-2 m/s bucket
    rows = [_row(1, 0.0, 0.0, True, dynamics="fixed"), _row(2, 0.0, 0.0, False, "fixed")]
    s = summarise(rows)
    assert "by_wind" not in s and by_wind_lines({"x": s}) == []
    # an earlier version's rows, without their dynamics: the fixed world's had no wind
    old = [{k: v for k, v in _row(1, "", "", True).items() if k != "dynamics"}]
    assert "by_wind" not in summarise(old)
    older_hanging = [{k: v for k, v in _row(1, 3.0, 0.0, True).items() if k != "dynamics"}]
    assert summarise(older_hanging)["by_wind"]["2-4 m/s"]["episodes"] == 1
