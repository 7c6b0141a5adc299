"""The detector commands end to end: train, evaluate, detect, and the bundled model's accuracy."""

import json
import math

import cv2
import numpy as np
import pytest

import detector
from controller.app.evaluation import evaluate_dataset, format_evaluation, same_frames, worst_frames
from sim.dataset import open_dataset, write_png
from sim.generate import generate

# Floors of the bundled models on the fresh sets below (60 frames each of A and B, seed 4242),
# each 3 binomial standard errors, SE = sqrt(p (1 - p) / 60), below what it measures there
# in world 1 (on 500-frame sets ahsl-plus scores 0.888 on A and 0.908 on B, the paper's AHSL
# 0.618 / 0.628, Hough 0.594 / 0.468: docs/detection.md): answering "no wire" on every frame
# would score about 0.1.
PLUS_MIN = 0.71  # ahsl-plus: 0.850 on A (51 of 60), 0.867 on B (52), SE 0.046 / 0.044
# its lead over Hough on the same frames, paired: ahsl-plus alone right on 22 frames of A and
# Hough alone on 1 (0.350 ahead), 25 and 1 on B (0.400); the paired difference's SE,
# sqrt(b + c - (b - c)^2 / n) / n, is 0.066 on A and 0.067 on B
PLUS_OVER_HOUGH = {"A": 0.15, "B": 0.19}
PLUS_ORACLE_MIN = 0.81  # ahsl-plus's line step on oracle patches: 0.917 / 0.967 (SE 0.036)
# the paper's AHSL: 0.417 / 0.567, SE 0.064
AHSL_MIN = 0.22
# its line step on oracle patches: 0.917 / 0.950, SE 0.036
AHSL_ORACLE_MIN = 0.81
# the two line steps on the same oracle patches: on A each alone right on 2 frames, on B
# ahsl-plus's alone on 1 (paired SE 0.033 / 0.017): 3 SE below the lead is -0.10 on A, so
# the data support "not behind by more than 6 frames of 60", not a lead
ORACLE_PLUS_OVER_AHSL = -0.10
TRAINED_MIN = 0.54  # ahsl-plus trained by default on 40 + 40 other frames: 0.717 / 0.817, SE 0.058


@pytest.fixture(scope="module")
def small_sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("sets")
    for s in ("A", "B"):
        generate(s, 60, 4242, root / s, workers=1, progress=False)
    return root


def _accuracy(method, ds, model=None, oracle=False):
    return evaluate_dataset(method, ds, model, progress=False, oracle_patches=oracle)["accuracy"]


# (the sets are rendered for the quick tests below too; scoring them takes a second a set)
@pytest.mark.parametrize("s", ["A", "B"])
def test_bundled_models_on_fresh_frames(small_sets, s):
    ds = small_sets / s
    plus, ahsl, hough = (_accuracy(m, ds) for m in ("ahsl-plus", "ahsl", "hough"))
    assert plus >= PLUS_MIN and plus >= hough + PLUS_OVER_HOUGH[s], (plus, hough)
    assert ahsl >= AHSL_MIN, ahsl


@pytest.mark.parametrize("s", ["A", "B"])
def test_oracle_patches_give_each_line_steps_ceiling(small_sets, s):
    ds = small_sets / s
    plus, ahsl = (_accuracy(m, ds, oracle=True) for m in ("ahsl-plus", "ahsl"))
    assert plus >= PLUS_ORACLE_MIN and ahsl >= AHSL_ORACLE_MIN, (plus, ahsl)
    # the band step centres the line between the wire's edges; RANSAC through the patch
    # centres (an inlier band as wide as the wire, its line then placed on the band the same
    # way) comes close: its fixed no-wire rule turns away the shortest pieces, 2 frames of
    # each set here, too few to tell the two apart beyond their sampling error
    assert plus >= ahsl + ORACLE_PLUS_OVER_AHSL, (plus, ahsl)


@pytest.mark.slow
def test_the_default_train_gives_a_usable_model(cli, small_sets, tmp_path):
    for s, seed in (("A", 4343), ("B", 4344)):
        generate(s, 40, seed, tmp_path / s, workers=1, progress=False)
    model = tmp_path / "m.npz"
    r = cli("train", "--data", str(tmp_path / "A"), str(tmp_path / "B"), "--out", str(model),
            "--quiet")
    assert r.returncode == 0, r.stderr
    assert "trained ahsl-plus on 80 frames" in r.stdout
    for s in ("A", "B"):
        ds = open_dataset(small_sets / s)
        none = sum(not int(r["has_wire"]) for r in ds.rows) / len(ds)
        acc = _accuracy("ahsl-plus", small_sets / s, str(model))
        assert acc >= TRAINED_MIN and acc > none + 0.5, (s, acc, none)


@pytest.mark.parametrize("count, seed, outcome", [
    (3, 77, "trained ahsl-plus on 3 frames"),
    (4, 80, "line hypotheses, all wrong"),  # nothing for the frame decision to learn from
])
def test_training_on_a_few_frames_trains_or_says_why(refusal, tmp_path, count, seed, outcome):
    # on a handful of frames the model is trained, or refused in one line with what to do:
    # never a traceback (scikit-learn's, before)
    few = tmp_path / "few"
    generate("B", count, seed, few, workers=1, progress=False)
    p = refusal("train", "--data", str(few), "--out", str(tmp_path / "m.npz"), "--quiet")
    if p.returncode == 0:
        assert outcome in p.stdout and detector.plus.load(tmp_path / "m.npz")
    else:
        lines = p.stderr.strip().splitlines()
        assert p.returncode == 2 and len(lines) == 1 and outcome in lines[0], p.stderr
        assert "train on more frames" in lines[0] and not (tmp_path / "m.npz").exists()


def test_a_data_set_given_twice_is_refused(refusal, small_sets, tmp_path):
    a = small_sets / "A"
    p = refusal("train", "--data", str(a), f"{a}/", "--out", str(tmp_path / "d.npz"))
    assert p.returncode == 2 and "is given twice" in p.stderr.strip().splitlines()[0]
    assert not (tmp_path / "d.npz").exists()


@pytest.mark.slow
def test_gallery_draws_the_worst_frames_and_each_frame_has_its_groups(cli, small_sets, tmp_path):
    png, out = tmp_path / "worst.png", tmp_path / "eval.json"
    r = cli("evaluate", "--data", str(small_sets / "B"), "--limit", "10", "--gallery", str(png),
            "--json", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "by the wire's halves in view: " in r.stdout
    assert "by where the visible wire's middle is: " in r.stdout
    res = json.loads(out.read_text())
    ds = open_dataset(small_sets / "B")
    halves, middle = res["by"]["halves"], res["by"]["middle"]
    assert sum(g["n"] for g in halves.values()) == sum(g["n"] for g in middle.values()) == 10
    assert set(halves) <= {"both halves in view", "one half hidden", "no wire"}
    assert set(middle) <= {"visible middle on the axis", "visible middle off the axis",
                           "no wire"}
    for rec, row in zip(res["frames"], ds.rows, strict=False):
        assert (rec["halves"] == "no wire") == (not int(row["has_wire"]))
        assert (rec["middle"] == "no wire") == (not int(row["has_wire"]))
    # the frames it gets wrong (no correct one) in rows of four tiles, the worst first: its
    # tile is that frame, drawn on
    wrong = res["n"] - res["correct"]
    assert 0 < wrong < 10
    sheet = cv2.cvtColor(cv2.imread(str(png)), cv2.COLOR_BGR2RGB)
    rows = math.ceil(wrong / 4)  # tiles four abreast, with thin borders between them
    assert rows * 240 <= sheet.shape[0] <= rows * 260 and 4 * 320 <= sheet.shape[1] <= 4 * 340
    worst = worst_frames(res["frames"])[0]
    tile = sheet[:240, :320]
    same = [np.mean(tile == ds.image(k)) for k in range(10)]
    assert int(np.argmax(same)) == worst["index"] and max(same) > 0.8, same


@pytest.mark.slow
def test_train_evaluate_detect_round_trip(cli, small_sets, tmp_path):
    model = tmp_path / "m.npz"
    r = cli("train", "--method", "ahsl", "--data", str(small_sets / "A"), "--out", str(model),
            "--per-image", "20", "--frames-per-set", "12", "--mining-rounds", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    assert detector.load(model).params.beta == 0.2
    out = tmp_path / "eval.json"
    r = cli("evaluate", "--method", "ahsl", "--data", str(small_sets / "B"), "--model",
            str(model), "--json", str(out), "--limit", "8", "--quiet")
    assert r.returncode == 0, r.stderr
    res = json.loads(out.read_text())
    # the command's figures are the library's on the same 8 frames
    ds = open_dataset(small_sets / "B")
    det = detector.load(model)
    here = detector.evaluate(det.detect, [(ds.image(i), ds.rows[i]) for i in range(8)])
    assert res["method"] == "ahsl" and res["n"] == 8
    for key in ("correct", "accuracy", "misses", "wrong_line", "false_alarms"):
        assert res[key] == here[key], key
    assert res["accuracy"] == res["correct"] / 8
    img = small_sets / "A" / "images" / "000000.png"
    r = cli("detect", "--method", "ahsl", "--model", str(model), str(img))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 1
    rec = json.loads(lines[0])
    d = det.detect(open_dataset(small_sets / "A").image(0))
    assert rec == {"image": str(img), "found": d.found, "theta_deg": d.theta_deg,
                   "lambda_px": d.lambda_px}


def test_a_16_bit_image_file_is_read_as_its_8_bit_values(cli, small_sets, tmp_path):
    # camera drivers save raw frames as 16-bit PNG or TIFF: an 8-bit frame saved with 16 bits
    # (v * 257) gives the answer of the 8-bit frame
    src = small_sets / "A" / "images" / "000003.png"
    wide = tmp_path / "frame16.png"
    assert cv2.imwrite(str(wide), cv2.imread(str(src), cv2.IMREAD_UNCHANGED).astype(np.uint16)
                       * np.uint16(257))
    r = cli("detect", str(src), str(wide))
    assert r.returncode == 0, r.stderr
    a, b = (json.loads(line) for line in r.stdout.strip().splitlines())
    assert a.pop("image") == str(src) and b.pop("image") == str(wide)
    assert a == b and a["found"]


@pytest.mark.parametrize("make_bad, needle", [("missing", "does not exist"),
                                             ("garbage", "bad.npz"),
                                             ("image", "nothing.png")])
def test_bad_model_or_image_is_one_line_exit_2(refusal, tmp_path, make_bad, needle):
    img = tmp_path / "frame.png"
    write_png(img, np.full((240, 320, 3), 128, np.uint8))
    model = tmp_path / "bad.npz"
    args = ["detect", "--model", str(model), str(img)]
    if make_bad == "garbage":
        model.write_bytes(b"not a model at all")
    elif make_bad == "image":
        args = ["detect", str(tmp_path / "nothing.png")]
    r = refusal(*args)
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr, r.stderr


def test_the_text_report_says_nan_nowhere():
    # a set whose frames all show the wire has no no-wire group: "-", not "nan"
    found = detector.Detection(True, 5.0, 10.0)
    wire = {"has_wire": 1, "theta_deg": 5.0, "lambda_px": 10.0, "wire_width_px": 18.0,
            "depth_m": 0.2, "set": "A", "obstacle": "none", "light_bucket": "normal"}
    text = format_evaluation(detector.evaluate(lambda d: d, [(found, wire)] * 3))
    assert "nan" not in text and "no-wire - (n=0)" in text and "wire 1.000 (n=3)" in text


def test_a_model_is_told_apart_only_from_sets_whose_frames_differ():
    assert same_frames(1, 2) and same_frames([1, 2], 2) and same_frames(2, 2)
    assert not same_frames(0, 2) and not same_frames([0, 1], 2)
