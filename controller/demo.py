"""``wiregrasp demo``: the main job on defaults.

Today it generates a small labelled set A and set B, runs the bundled AHSL detector on them when
a bundled model exists, and writes a contact sheet with the true line (green) and the detected
line (magenta) on every frame, plus a summary.  The closed-loop grasp joins it when the
controller lands (issue 5).
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["run"]


def run(args) -> dict:
    import detector
    from sim.contact import annotate, contact_sheet
    from sim.dataset import open_dataset
    from sim.generate import generate

    out = Path(args.out)
    summary: dict = {"sets": {}}
    try:
        det = detector.load(None)
    except detector.DetectorError:
        det = None
    tiles = []
    for s in ("A", "B"):
        gs = generate(s, args.frames, args.seed, out / f"set_{s}", progress=not args.quiet)
        ds = open_dataset(out / f"set_{s}")
        entry = {"frames": len(ds), "frames_per_s": round(gs.fps, 1)}
        if det is not None:
            res = detector.evaluate(det.detect, ds.frames(), method="ahsl")
            entry.update(accuracy=res["accuracy"], correct=res["correct"],
                         ms_per_frame=res["ms_per_frame"])
        summary["sets"][s] = entry
        for i in range(min(len(ds), 8)):
            image = ds.image(i)
            d = det.detect(image).as_dict() if det is not None else None
            tiles.append(annotate(image, ds.rows[i], d, ds.mask(i)))
    sheet = contact_sheet(tiles, out / "contact_sheet.png", columns=4)
    summary["contact_sheet"] = str(sheet)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"{'set':<4}{'frames':>8}{'accuracy':>10}{'ms/frame':>10}")
    for s, e in summary["sets"].items():
        acc = f"{e['accuracy']:.3f}" if "accuracy" in e else "-"
        ms = f"{e['ms_per_frame']:.1f}" if "ms_per_frame" in e else "-"
        print(f"{s:<4}{e['frames']:>8}{acc:>10}{ms:>10}")
    if det is None:
        print("no bundled detector model yet (assets/models/ahsl_default.npz): labels only")
    print(f"contact sheet: {sheet}")
    return summary
