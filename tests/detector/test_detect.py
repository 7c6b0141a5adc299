import numpy as np
import pytest
from conftest import BAD_IMAGES, draw_frame  # noqa: I001

import detector


@pytest.mark.parametrize("th,lam,bright", [(12, -25, True), (-28, 40, False), (30, -70, False)])
def test_detects_held_out_wire(trained, th, lam, bright):
    img, _, label = draw_frame(th, lam, rng=th + 1000, bright=bright)
    d = trained.detect(img)
    assert d.found
    assert abs(d.theta_deg - th) <= 3 and abs(d.lambda_px - lam) <= 5
    assert d.n_inliers >= trained.params.min_inliers
    assert d.centres_uv.shape == (d.n_positives, 2) and d.endpoints_uv.shape == (2, 2)
    assert detector.is_correct(d.found, d.theta_deg, d.lambda_px, label)


def test_no_wire_frame(trained):
    img, _, _ = draw_frame(rng=77, has_wire=False)
    d = trained.detect(img)
    assert not d.found and d.theta_deg == 0 and d.lambda_px == 1000


def test_grey_colour_and_float_agree(trained):
    img, _, _ = draw_frame(8, 12, rng=5)
    grey = img[:, :, 0]
    a, b = trained.detect(img), trained.detect(grey)
    c = trained.detect(grey.astype(np.float64) / 255.0)
    assert a.found and (a.theta_deg, a.lambda_px) == (b.theta_deg, b.lambda_px)
    assert (c.theta_deg, c.lambda_px) == (b.theta_deg, b.lambda_px)


def test_constant_image_is_no_wire(trained):
    d = trained.detect(np.full((240, 320), 128, np.uint8))
    assert not d.found and d.lambda_px == 1000


@pytest.mark.parametrize(
    "bad,words",
    [*BAD_IMAGES, (np.zeros((8, 8), np.uint8), "smaller")],
)
def test_bad_images(trained, bad, words):
    with pytest.raises(detector.DetectorError, match=None) as exc:
        trained.detect(bad)
    assert words in str(exc.value)
    assert isinstance(exc.value, ValueError)


def test_save_load_identical(trained, tmp_path):
    path = trained.save(tmp_path / "m.npz")
    again = detector.load(path)
    assert again.params == trained.params
    for k in range(3):
        img, _, _ = draw_frame(5 * k, 10 * k, rng=k)
        a, b = trained.detect(img), again.detect(img)
        assert (a.found, a.theta_deg, a.lambda_px) == (b.found, b.theta_deg, b.lambda_px)
    # np.load without pickles works on it
    with np.load(path, allow_pickle=False) as z:
        assert "metadata" in z.files


def test_bad_model_files(tmp_path):
    with pytest.raises(detector.DetectorError, match="does not exist"):
        detector.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(np.random.default_rng(0).bytes(2000))
    with pytest.raises(detector.DetectorError, match="junk.npz"):
        detector.load(junk)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, a=np.arange(3))
    with pytest.raises(detector.DetectorError, match="foreign.npz"):
        detector.load(foreign)
    npy = tmp_path / "arr.npy"
    np.save(npy, np.arange(3))
    with pytest.raises(detector.DetectorError, match="arr.npy"):
        detector.load(npy)


def test_truncated_model(trained, tmp_path):
    path = trained.save(tmp_path / "m.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(detector.DetectorError, match="m.npz"):
        detector.load(path)


def test_missing_bundled_model_says_train(monkeypatch, tmp_path):
    import detector.core as core

    monkeypatch.setattr(core, "default_model_path", lambda: tmp_path / "none.npz")
    with pytest.raises(detector.DetectorError, match="wiregrasp train"):
        detector.load()


def test_training_input_errors():
    img, mask, label = draw_frame(0, 0, rng=1)
    boxes, labels = detector.sample_boxes(mask, 12, rng=0)
    with pytest.raises(detector.DetectorError, match="inside"):
        detector.train([(img, boxes + 400, labels)])
    with pytest.raises(detector.DetectorError, match="both"):
        detector.train([(img, boxes[labels > 0], labels[labels > 0])])
    with pytest.raises(detector.DetectorError, match="filter"):
        detector.train([(img, boxes, labels)], filter="median")


def test_evaluate_and_bench(trained):
    frames = [draw_frame(10, 20, rng=3)[::2], draw_frame(rng=4, has_wire=False)[::2]]
    frames = [(f[0], f[1]) for f in frames]
    res = detector.evaluate(trained.detect, frames)
    for key in ("method", "n", "correct", "accuracy", "ms_per_frame", "by_light_bucket"):
        assert key in res
    assert res["n"] == 2 and res["accuracy"] == 1.0
    out = detector.run_bench([f[0] for f in frames], trained, rng=0, repeat=1, reference_frames=1)
    assert out["patch_label_agreement"] >= 0.99 and out["speedup"] > 1
    assert "frames/s" in out["table"]


def test_choose_thresholds():
    recs = [{"n_positives": 40, "n_inliers": 30, "fit_ok": True, "has_wire": True},
            {"n_positives": 6, "n_inliers": 3, "fit_ok": False, "has_wire": False}]  # fmt: skip
    a, b, acc = detector.choose_thresholds(recs)
    assert acc == 1.0 and (6 < a <= 40 or 3 < b <= 30)
