"""Captions on contact sheets, galleries and videos: the outline hugs the letters."""

import cv2
import numpy as np

from sim.contact import draw_text


def test_a_caption_outline_stays_on_its_letters():
    text = "#428 A wrong line: d_th 78.5 d_la 201 (half hidden)"
    img = np.full((40, 400, 3), 128, np.uint8)
    draw_text(img, text, (4, 30))
    # the letters' own footprint: the same text, thin, alone
    glyphs = np.zeros((40, 400), np.uint8)
    cv2.putText(glyphs, text, (4, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.4, 255, 1, cv2.LINE_AA)
    near = cv2.dilate((glyphs > 0).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    outline = np.all(img < 60, axis=2)
    assert outline.sum() > 200 and np.all(img[glyphs > 200] > 200)  # white letters
    # every dark outline pixel is within a pixel of a letter; with a thick black stroke under
    # the thin white text, OpenCV 5 sets the black text wider, drifting off the letters
    assert np.all(near[outline])
    assert np.all(img[~near] == 128)
