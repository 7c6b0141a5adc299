"""The detector commands end to end: train, evaluate, detect, and the bundled model's accuracy."""

import json

import numpy as np
import pytest

import detector
from sim.dataset import open_dataset, write_png
from sim.generate import generate

# The bundled model measured 0.3 to 0.45 on fresh 500-frame sets A and B (see README); a small
# set is noisy, so the bar sits well below that yet far above the 0.12 that answering
# "no wire" on every frame would score.
MIN_BUNDLED_ACCURACY = 0.22


@pytest.fixture(scope="module")
def small_sets(tmp_path_factory):
    root = tmp_path_factory.mktemp("sets")
    for s in ("A", "B"):
        generate(s, 30, 4242, root / s, workers=1, progress=False)
    return root


@pytest.mark.slow
def test_bundled_model_accuracy_on_fresh_frames(small_sets):
    det = detector.load()
    accs = []
    for s in ("A", "B"):
        ds = open_dataset(small_sets / s)
        res = detector.evaluate(det.detect, ds.frames(), method="ahsl")
        accs.append(res["accuracy"])
    assert np.mean(accs) >= MIN_BUNDLED_ACCURACY, accs


@pytest.mark.slow
def test_train_evaluate_detect_round_trip(cli, small_sets, tmp_path):
    model = tmp_path / "m.npz"
    r = cli("train", "--data", str(small_sets / "A"), "--out", str(model), "--per-image", "20",
             "--frames-per-set", "12", "--mining-rounds", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    assert detector.load(model).params.beta == 0.2
    out = tmp_path / "eval.json"
    r = cli("evaluate", "--data", str(small_sets / "B"), "--model", str(model), "--json",
             str(out), "--limit", "8", "--quiet")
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
    r = cli("detect", "--model", str(model), str(img))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 1
    rec = json.loads(lines[0])
    d = det.detect(open_dataset(small_sets / "A").image(0))
    assert rec == {"image": str(img), "found": d.found, "theta_deg": d.theta_deg,
                   "lambda_px": d.lambda_px}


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
