"""`wiregrasp reproduce --quick` writes every file with every row (about 1.5 minutes)."""

import csv
import json

import pytest

from controller.reproduce import BETAS, run


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    results = run(out, quick=True, workers=2, progress=False)
    return out, results


def test_every_file_is_written(quick):
    out, _ = quick
    for name in ("table2.md", "figure13.csv", "figure13.png", "table3.md", "figure14.png",
                 "report.md", "results.json"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    for png in ("figure13.png", "figure14.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_every_row_is_there(quick):
    out, results = quick
    t2 = (out / "table2.md").read_text().splitlines()
    assert sum(line.startswith(("| A |", "| B |")) for line in t2) == 2
    with open(out / "figure13.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["beta"]) for r in rows] == list(BETAS)
    assert all(0 <= float(r["accuracy_A"]) <= 1 and 0 <= float(r["accuracy_B"]) <= 1
               for r in rows)
    t3 = (out / "table3.md").read_text()
    for name in ("Hough", "HOG + SVM", "LBP + FCM", "Range sensors", "AHSL"):
        assert name in t3
    report = (out / "report.md").read_text()
    for finding in ("Adaptive filter better than fixed", "best β near 0.2",
                    "AHSL ahead of every baseline", "B easier than A"):
        assert finding in report
    saved = json.loads((out / "results.json").read_text())
    assert set(saved["table3"]) == {"hough", "hog-svm", "lbp-fcm", "rangefinder", "ahsl"}
    assert saved["table2"].keys() == {"off", "fixed", "adaptive"}
    assert len(saved["figure13"]) == 21
    assert results["wall_s"] < 240
