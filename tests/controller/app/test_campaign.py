"""`wiregrasp campaign --quick`: every file, a row for every method, and workers change nothing."""

import csv
import json

import pytest

from controller.campaign import CAMPAIGN_SOURCES, noise_threshold, run_campaign, tolerance_specs

WALL = ("wall_s", "realtime_factor")


def _rows(path):
    with open(path) as fh:
        return [{k: v for k, v in r.items() if k not in WALL} for r in csv.DictReader(fh)]


@pytest.fixture(scope="module")
def quick(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("campaign")
    p = cli("campaign", "--out", out / "c", "--quick", "--workers", "2", "--quiet", timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    return out / "c", p


def test_quick_campaign_writes_every_file_with_every_method(quick):
    out, p = quick
    for name in ("campaign.md", "campaign.csv", "campaign.json", "tolerance.png"):
        assert (out / name).stat().st_size > 0, name
    res = json.loads((out / "campaign.json").read_text())
    assert set(res["methods"]) == set(CAMPAIGN_SOURCES)
    md = (out / "campaign.md").read_text()
    for name in CAMPAIGN_SOURCES:
        assert f"| {name} |" in md
        assert res["methods"][name]["episodes"] == 2
    rows = _rows(out / "campaign.csv")
    studies = {r["study"] for r in rows}
    assert studies == {"method", "noise", "dropout", "bias"}
    assert len(rows) == 2 * len(CAMPAIGN_SOURCES) + 2 * len(tolerance_specs(quick=True))
    # every method played the same two episodes
    for name in CAMPAIGN_SOURCES:
        sel = [r for r in rows if r["study"] == "method" and r["source"] == name]
        assert [(r["seed"], r["set"]) for r in sel] == [("5000", "A"), ("5001", "B")]
    # the still-frame accuracy of every detector on both sets
    for m in CAMPAIGN_SOURCES[1:]:
        assert set(res["still"][m]) == {"A", "B"}
    # with the truth the arm grasps
    assert res["methods"]["oracle"]["successes"] == 2
    assert "Success falls below 0.95" in md and "campaign.md" in p.stdout


def test_one_worker_gives_the_same_rows_as_two(quick, tmp_path):
    out, _ = quick
    run_campaign(tmp_path / "one", quick=True, workers=1, progress=False,
                 sources=("rangefinder",), tolerance=False, still_frames=2)
    two = [r for r in _rows(out / "campaign.csv") if r["source"] == "rangefinder"]
    one = _rows(tmp_path / "one" / "campaign.csv")
    assert one == two and len(one) == 2


@pytest.mark.parametrize("levels, rates, want", [
    ([0, 2, 4], [1.0, 1.0, 0.9], 2 + (1.0 - 0.95) / 0.1 * 2),
    ([0, 2, 4], [1.0, 1.0, 1.0], None),
    ([0, 2], [0.5, 0.2], 0.0),
])
def test_noise_threshold_interpolates(levels, rates, want):
    got = noise_threshold(levels, rates)
    assert (got is None and want is None) or got == pytest.approx(want)
