"""The vision baselines (issue 4): hough, hog-svm, lbp-fcm behind AHSL's interface."""

import math

import numpy as np
import pytest
from conftest import BAD_IMAGES, draw_frame, drawn_samples  # noqa: I001

import detector
from detector.baselines import hogsvm, lbpfcm

WIRE_FRAMES = [(-28, 40, False, 11), (30, -70, False, 12), (5, 60, True, 13), (-12, 15, False, 14)]


@pytest.fixture(scope="module")
def hog_svm():
    """A HOG + SVM detector trained on a few drawn frames (truth given for the thresholds)."""
    specs = [(-20, 30, True), (10, -40, False), (35, 0, True), (-5, 70, False), (0, -10, True),
             (25, 50, False)]  # fmt: skip
    samples = drawn_samples(specs, np.random.default_rng(7))
    return detector.train_hog_svm(samples, rng=0)


@pytest.fixture(scope="module", params=["hough", "hog-svm", "lbp-fcm"])
def baseline(request, hog_svm):
    if request.param == "hough":
        return detector.HoughDetector()
    if request.param == "lbp-fcm":
        return detector.LbpFcmDetector()
    return hog_svm


def test_names_follow_conventions(baseline):
    assert baseline.name in ("hough", "hog-svm", "lbp-fcm")
    for name in detector.baselines.__all__:
        assert hasattr(detector.baselines, name)


@pytest.mark.parametrize("th,lam,bright,seed", WIRE_FRAMES)
def test_finds_clean_wire(baseline, th, lam, bright, seed):
    img, _, label = draw_frame(th, lam, rng=seed, bright=bright)
    d = baseline.detect(img)
    assert d.found, baseline.name
    assert abs(d.theta_deg - th) <= 3 and abs(d.lambda_px - lam) <= 5, (d.theta_deg, d.lambda_px)
    assert detector.is_correct(d.found, d.theta_deg, d.lambda_px, label)
    assert d.endpoints_uv.shape == (2, 2)
    assert d.centres_uv.shape == (d.n_positives, 2) and d.inliers.shape == (d.n_positives,)
    assert d.n_inliers == int(d.inliers.sum())


@pytest.mark.parametrize("seed", [77, 78, 79])
def test_no_wire_frame(baseline, seed):
    img, _, _ = draw_frame(rng=seed, has_wire=False)
    d = baseline.detect(img)
    assert not d.found and d.theta_deg == 0 and d.lambda_px == 1000


def test_constant_image_is_no_wire(baseline):
    for value in (0, 128, 255):
        d = baseline.detect(np.full((240, 320), value, np.uint8))
        assert not d.found and d.lambda_px == 1000 and d.theta_deg == 0


def test_grey_colour_float_agree(baseline):
    img, _, _ = draw_frame(8, 12, rng=5, bright=False)
    grey = img[:, :, 0]
    a, b = baseline.detect(img), baseline.detect(grey)
    c = baseline.detect(grey.astype(np.float64) / 255.0)
    assert a.found
    assert (a.theta_deg, a.lambda_px) == (b.theta_deg, b.lambda_px) == (c.theta_deg, c.lambda_px)


def test_same_rng_same_answer(baseline):
    img, _, _ = draw_frame(-18, 25, rng=3, bright=False)
    a, b = baseline.detect(img, rng=4), baseline.detect(img, rng=4)
    assert (a.found, a.theta_deg, a.lambda_px) == (b.found, b.theta_deg, b.lambda_px)


@pytest.mark.parametrize(
    "bad,words",
    BAD_IMAGES,
)
def test_bad_images(baseline, bad, words):
    with pytest.raises(detector.DetectorError) as exc:
        baseline.detect(bad)
    assert words in str(exc.value)


def test_patch_baselines_need_one_patch(hog_svm):
    for det in (hog_svm, detector.LbpFcmDetector()):
        with pytest.raises(detector.DetectorError, match="smaller"):
            det.detect(np.zeros((8, 8), np.uint8))
    assert not detector.HoughDetector().detect(np.zeros((8, 8), np.uint8)).found


def test_unknown_parameters_are_named():
    with pytest.raises(detector.DetectorError, match="valid: blur_ksize"):
        detector.HoughDetector(canny=3)
    with pytest.raises(detector.DetectorError, match="unknown lbp-fcm parameter"):
        detector.LbpFcmDetector(c=3)
    with pytest.raises(detector.DetectorError, match="odd"):
        detector.HoughDetector(blur_ksize=4)


# -- hough ----------------------------------------------------------------------------------


def test_hough_borders_are_a_plausible_pair():
    det = detector.HoughDetector()
    img, _, _ = draw_frame(20, -30, rng=21, bright=False, width=26.0)
    gray = img[:, :, 0]
    seg = det.segments(gray)
    pair = det.best_pair(seg)
    assert pair is not None
    (a, b) = seg[list(pair)]
    ang = [math.degrees(math.atan2(s[2] - s[0], s[3] - s[1])) % 180 for s in (a, b)]
    diff = abs(ang[0] - ang[1])
    assert min(diff, 180 - diff) <= 3
    d = det.detect(img)
    assert d.n_inliers == 2 and d.inliers.sum() == 2 and d.n_patches == 0


# -- hog-svm --------------------------------------------------------------------------------


def test_vectorised_hog_equals_skimage():
    from skimage.feature import hog

    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, size=(60, 80)).astype(np.uint8)
    img[10:30, 20:50] = 200  # flat areas and sharp edges: zero gradients and bin boundaries
    frame = draw_frame(15, 0, rng=1)[0][:, :, 0]
    for image in (img, frame):
        h, w = image.shape
        boxes = np.stack([rng.integers(0, h - 12, 25), rng.integers(0, w - 12, 25)], axis=1)
        ours = detector.hog_features(image, boxes)
        assert ours.shape == (25, 36)
        for k, (r, c) in enumerate(boxes):
            ref = hog(image[r : r + 12, c : c + 12], orientations=9, pixels_per_cell=(6, 6),
                      cells_per_block=(2, 2), block_norm="L2-Hys")  # fmt: skip
            np.testing.assert_allclose(ours[k], ref, atol=1e-6, rtol=0)
    # other layouts too (several blocks, uneven orientation bins)
    boxes = np.array([[0, 0], [5, 7], [40, 60]])
    for m, ppc, cpb, o in [(16, 4, 2, 9), (15, 5, 2, 4), (12, 4, 3, 6)]:
        ours = detector.hog_features(img, boxes, m, orientations=o, pixels_per_cell=ppc,
                                     cells_per_block=cpb)  # fmt: skip
        for k, (r, c) in enumerate(boxes):
            ref = hog(img[r : r + m, c : c + m], orientations=o, pixels_per_cell=(ppc, ppc),
                      cells_per_block=(cpb, cpb), block_norm="L2-Hys")  # fmt: skip
            np.testing.assert_allclose(ours[k], ref, atol=1e-6, rtol=0)


def test_hog_svm_save_load_identical(hog_svm, tmp_path):
    path = hog_svm.save(tmp_path / "hog.npz")
    again = detector.load_hog_svm(path)
    assert again.params == hog_svm.params and again.name == "hog-svm"
    for k in range(3):
        img, _, _ = draw_frame(7 * k - 5, 15 * k - 10, rng=40 + k, bright=bool(k % 2))
        a, b = hog_svm.detect(img), again.detect(img)
        assert (a.found, a.theta_deg, a.lambda_px) == (b.found, b.theta_deg, b.lambda_px)
        np.testing.assert_array_equal(a.centres_uv, b.centres_uv)
    with np.load(path, allow_pickle=False) as z:
        import json

        meta = json.loads(str(z["metadata"][()]))
    assert meta["method"] == "hog-svm" and meta["format"] == "wiregrasp-detector"
    assert meta["params"]["min_inliers"] == hog_svm.params.min_inliers


def test_bad_hog_svm_model_files(hog_svm, trained, tmp_path):
    with pytest.raises(detector.DetectorError, match="does not exist"):
        detector.load_hog_svm(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(np.random.default_rng(0).bytes(2000))
    with pytest.raises(detector.DetectorError, match="junk.npz"):
        detector.load_hog_svm(junk)
    good = hog_svm.save(tmp_path / "good.npz").read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good[: len(good) // 2])
    with pytest.raises(detector.DetectorError, match="cut.npz"):
        detector.load_hog_svm(cut)
    ahsl = trained.save(tmp_path / "ahsl.npz")
    with pytest.raises(detector.DetectorError, match="not 'hog-svm'"):
        detector.load_hog_svm(ahsl)
    with pytest.raises(detector.DetectorError, match="not 'ahsl'"):
        detector.load(tmp_path / "good.npz")
    arr = tmp_path / "bare.npy"
    np.save(arr, np.zeros(3))
    with pytest.raises(detector.DetectorError, match="bare .npy"):
        detector.load_hog_svm(arr)


def test_hog_svm_training_input_checks():
    img, mask, label = draw_frame(0, 0, rng=2)
    boxes, labels = detector.sample_boxes(mask, 12, n_pos=10, n_neg=10, rng=0)
    with pytest.raises(detector.DetectorError, match="sample 0"):
        detector.train_hog_svm([(img, boxes)])
    with pytest.raises(detector.DetectorError, match="labels"):
        detector.train_hog_svm([(img, boxes, labels[:-1])])
    with pytest.raises(detector.DetectorError, match="both wire"):
        detector.train_hog_svm([(img, boxes, -np.abs(labels))])
    with pytest.raises(detector.DetectorError, match="no training patches"):
        detector.train_hog_svm([(img, boxes, np.zeros_like(labels))])


# -- lbp-fcm --------------------------------------------------------------------------------


def test_fcm_recovers_two_blobs():
    rng = np.random.default_rng(1)
    a = rng.normal([0.0, 0.0, 0.0], 0.3, size=(120, 3))
    b = rng.normal([4.0, -3.0, 2.0], 0.3, size=(40, 3))
    X = np.concatenate([a, b])
    centres, U, n_iter = detector.fuzzy_cmeans(X, 2, 2.0, rng=5)
    assert U.shape == (160, 2) and 1 <= n_iter <= 100
    np.testing.assert_allclose(U.sum(axis=1), 1.0)
    labels = U.argmax(axis=1)
    assert len(set(labels[:120])) == 1 and len(set(labels[120:])) == 1 and labels[0] != labels[-1]
    k_a = labels[0]
    np.testing.assert_allclose(centres[k_a], a.mean(axis=0), atol=0.1)
    np.testing.assert_allclose(centres[1 - k_a], b.mean(axis=0), atol=0.1)
    again = detector.fuzzy_cmeans(X, 2, 2.0, rng=5)
    np.testing.assert_array_equal(again[1], U)
    with pytest.raises(detector.DetectorError, match="fuzzifier"):
        detector.fuzzy_cmeans(X, 2, 1.0)


def test_texture_features_against_direct_computation():
    img, _, _ = draw_frame(10, 5, rng=9)
    gray = img[:, :, 0]
    det = detector.LbpFcmDetector()
    boxes = detector.grid_boxes(240, 320, 12)[::97]
    X = lbpfcm.texture_features(gray, boxes, det.params)
    codes = detector.lbp(gray, 8, 1)

    def entropy(values, n):
        p = np.bincount(values.ravel(), minlength=n) / values.size
        p = p[p > 0]
        return float(-(p * np.log2(p)).sum())

    for k, (r, c) in enumerate(boxes):
        q = gray[r : r + 12, c : c + 12].astype(np.int64) // 16
        assert X[k, 0] == pytest.approx(entropy(q, 16))
        assert X[k, 1] == pytest.approx(entropy(q[:, :-1] * 16 + q[:, 1:], 256))
        assert X[k, 3] == pytest.approx(entropy(codes[r : r + 12, c : c + 12].astype(int), 10))
        assert 0.0 <= X[k, 2] <= 1.0


def test_module_docstrings_name_their_parameters():
    for mod, names in ((hogsvm, ("orientations", "pixels_per_cell", "cells_per_block")),
                       (lbpfcm, tuple(lbpfcm.DEFAULTS)[:2])):  # fmt: skip
        for name in names:
            assert name in mod.__doc__


def test_make_baseline(hog_svm, tmp_path):
    from detector.baselines import VISION_BASELINES, make_baseline

    assert make_baseline("hough").name == "hough"
    assert make_baseline("lbp-fcm", min_inliers=20).params["min_inliers"] == 20
    path = hog_svm.save(tmp_path / "h.npz")
    assert make_baseline("hog-svm", model=path).params == hog_svm.params
    with pytest.raises(detector.DetectorError, match="model=PATH"):
        make_baseline("hog-svm")
    with pytest.raises(detector.DetectorError, match="hough, hog-svm, lbp-fcm"):
        make_baseline("ahsl")
    assert VISION_BASELINES == ("hough", "hog-svm", "lbp-fcm")
