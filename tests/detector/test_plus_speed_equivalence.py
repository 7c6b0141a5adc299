"""The ahsl-plus feature helpers' fast forms equal their straightforward definitions."""

import cv2
import numpy as np

from detector import plusfeat


def _lbp8_reference(gray):
    p = np.pad(gray, 1, mode="edge")
    h, w = gray.shape
    c = p[1:h + 1, 1:w + 1]
    code = np.zeros((h, w), np.uint8)
    for k, (dy, dx) in enumerate(((0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1),
                                  (1, 0), (1, 1))):
        code |= (p[1 + dy:h + 1 + dy, 1 + dx:w + 1 + dx] >= c).astype(np.uint8) << k
    return plusfeat._lbp8_lut()[code]


def _box_means_reference(cs, k, step, off, gr, gc):
    bh, bw = cs.shape[0] - 1, cs.shape[1] - 1
    r0 = off + step * np.arange(gr)
    c0 = off + step * np.arange(gc)
    r1, c1 = np.clip(r0 + k, 0, bh), np.clip(c0 + k, 0, bw)
    r0, c0 = np.clip(r0, 0, bh), np.clip(c0, 0, bw)
    a, b = cs[r1], cs[r0]
    s = a[:, c1] - b[:, c1] - a[:, c0] + b[:, c0]
    n = ((r1 - r0)[:, None] * (c1 - c0)[None, :])[..., None]
    return (s / np.maximum(n, 1)).reshape(gr * gc, -1)


def test_integral_equals_cv2_integral_bit_for_bit():
    rng = np.random.default_rng(3)
    block = (rng.standard_normal((80, 106, 21)) * 10.0 ** rng.uniform(-3, 4, 21)) \
        .astype(np.float32)
    cs = plusfeat._integral(block)
    for k in range(0, 21, 4):
        ref = cv2.integral(np.ascontiguousarray(block[..., k:k + 4]), sdepth=cv2.CV_64F)
        ref = ref[..., None] if ref.ndim == 2 else ref
        assert np.array_equal(cs[..., k:k + ref.shape[2]], ref)


def test_box_means_equal_the_indexed_form():
    rng = np.random.default_rng(4)
    cs = plusfeat._integral(rng.random((80, 106, 5)).astype(np.float32))
    gr, gc = plusfeat.grid_shape(240, 320)
    for k, off in ((4, 0), (12, -4)):
        assert np.array_equal(plusfeat._box_means(cs, k, 3, off, gr, gc),
                              _box_means_reference(cs, k, 3, off, gr, gc))


def test_lbp_equals_the_numpy_definition():
    rng = np.random.default_rng(5)
    gray = rng.integers(0, 256, (61, 47), dtype=np.uint8)
    gray[10:20, 5:30] = 128  # ties: neighbours equal to the centre count as >=
    assert np.array_equal(plusfeat._lbp8(gray), _lbp8_reference(gray))
