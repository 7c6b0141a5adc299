"""Contact sheets: frames with their labels (and optionally detections) drawn on them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from conventions import line_from_theta_lambda

from .dataset import write_png

__all__ = ["draw_line", "draw_text", "annotate", "contact_sheet"]


def draw_line(img: np.ndarray, theta_deg: float, lambda_px: float, colour, thickness=1) -> None:
    """Draw the image line (θ, λ) of docs/CONVENTIONS.md §1 across ``img`` in place."""
    h, w = img.shape[:2]
    (u0, v0), (du, dv) = line_from_theta_lambda(theta_deg, lambda_px, w, h)
    s = 2.0 * (h + w)
    p0 = (int(round(u0 - s * du)), int(round(v0 - s * dv)))
    p1 = (int(round(u0 + s * du)), int(round(v0 + s * dv)))
    cv2.line(img, p0, p1, colour, thickness, cv2.LINE_AA)


_OUTLINE = tuple((dx, dy) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dx or dy)


def draw_text(img: np.ndarray, text: str, org: tuple[int, int], colour=(255, 255, 255),
              size: float = 0.4) -> None:
    """Draw ``text`` in place at ``org`` (its baseline's left end), in ``colour`` with a black
    outline one pixel wide, legible on sky and wire alike.  The outline is the same thin text
    drawn at the eight one-pixel offsets: a thicker stroke would not do, since OpenCV 5 sets
    thick text wider (its glyphs' advances grow with the thickness), so the outline would
    drift away from the letters along the line."""
    x, y = org
    for dx, dy in _OUTLINE:
        cv2.putText(img, text, (x + dx, y + dy), cv2.FONT_HERSHEY_SIMPLEX, size, (0, 0, 0), 1,
                    cv2.LINE_AA)
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, size, colour, 1, cv2.LINE_AA)


def annotate(image: np.ndarray, row: dict, detection: dict | None = None,
             mask: np.ndarray | None = None) -> np.ndarray:
    """A copy of ``image`` with the wire's outline, the true line (green), the detected line
    (magenta) and a caption."""
    img = np.ascontiguousarray(image.copy())
    if mask is not None:
        contours, _ = cv2.findContours((mask > 127).astype(np.uint8), cv2.RETR_EXTERNAL,
                                       cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(img, contours, -1, (255, 220, 0), 1)
    if int(row["has_wire"]):
        draw_line(img, float(row["theta_deg"]), float(row["lambda_px"]), (0, 255, 0))
        th, la = float(row["theta_deg"]), float(row["lambda_px"])
        text = f"{row.get('set', '')} th={th:.1f} la={la:.0f}"
    else:
        text = f"{row.get('set', '')} no wire"
    if detection is not None and detection.get("found"):
        draw_line(img, detection["theta_deg"], detection["lambda_px"], (255, 0, 255))
    text += f" {row.get('light_bucket', '')}"
    draw_text(img, text, (4, img.shape[0] - 6))
    return img


def contact_sheet(tiles: Sequence[np.ndarray], path: str | Path, columns: int = 4) -> Path:
    """Tile equally sized RGB images into one PNG at ``path``."""
    if not tiles:
        raise ValueError("no frames to put on a contact sheet")
    h, w = tiles[0].shape[:2]
    rows = -(-len(tiles) // columns)
    sheet = np.full((rows * (h + 2), columns * (w + 2), 3), 255, np.uint8)
    for k, t in enumerate(tiles):
        r, c = divmod(k, columns)
        sheet[r * (h + 2):r * (h + 2) + h, c * (w + 2):c * (w + 2) + w] = t
    path = Path(path)
    write_png(path, sheet)
    return path
