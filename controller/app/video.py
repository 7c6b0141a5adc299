"""An episode as an MP4: every camera frame with the lines and the controller's state drawn on it.

Green: the true line (the oracle's); magenta: the detector's raw line on this frame; cyan: the
line the controller used (after the tracker).  The caption gives time, state, the features used
and the truth; the last frame says how the episode ended.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import imageio.v2 as imageio
import numpy as np

from conventions import atomic_path
from sim.contact import draw_line, draw_text

__all__ = ["EpisodeVideo", "record_episode"]

SCALE = 2


def _text(img: np.ndarray, text: str, org: tuple[int, int], colour=(255, 255, 255),
          size: float = 0.5) -> None:
    draw_text(img, text, org, colour, size)


class EpisodeVideo:
    """Collects annotated frames (``on_step`` of :func:`controller.loop.run_episode`)."""

    def __init__(self, title: str = ""):
        self.title = title
        self.frames: list[np.ndarray] = []

    def on_step(self, obs: dict, info: dict, step: dict) -> None:
        img = np.ascontiguousarray(obs["image"].copy())
        if step.get("has_wire"):
            draw_line(img, step["true_theta_deg"], step["true_lambda_px"], (0, 255, 0))
        if step.get("det_found"):
            draw_line(img, step["det_theta_deg"], step["det_lambda_px"], (255, 0, 255))
        if step.get("found"):
            draw_line(img, step["theta_deg"], step["lambda_px"], (0, 220, 255))
        img = cv2.resize(img, None, fx=SCALE, fy=SCALE, interpolation=cv2.INTER_NEAREST)
        state = step["state"].upper()
        _text(img, f"t {step['t']:5.2f} s  {state}  {self.title}", (8, 20))
        if step.get("found"):
            used = f"used: th {step['theta_deg']:+6.1f} deg  la {step['lambda_px']:+7.1f} px"
        else:
            used = "used: no wire"
        _text(img, used, (8, 42), (0, 220, 255))
        if step.get("has_wire"):
            true = (f"true: th {step['true_theta_deg']:+6.1f} deg  la "
                    f"{step['true_lambda_px']:+7.1f} px  d {1000 * step['true_depth_m']:.0f} mm")
        else:
            true = "true: wire not in view"
        _text(img, true, (8, 64), (0, 255, 0))
        if "success" in step:
            _text(img, "GRASPED" if step["success"] else "NOT GRASPED",
                  (8, img.shape[0] - 12), (0, 255, 0) if step["success"] else (255, 80, 80), 0.8)
        self.frames.append(img)

    def write(self, path: str | Path, fps: int = 20, ending: str = "") -> Path:
        """Write the MP4 (H.264 by imageio-ffmpeg), atomically; the last frame is held 1 s
        with ``ending`` written on it."""
        if not self.frames:
            raise ValueError("no frames recorded")
        last = self.frames[-1].copy()
        if ending:
            _text(last, ending, (8, last.shape[0] - 40), (255, 255, 0), 0.5)
        frames = self.frames[:-1] + [last] * fps
        path = Path(path)
        with atomic_path(path, suffix=path.suffix or ".mp4") as tmp, imageio.get_writer(
                tmp, fps=fps, codec="libx264", quality=7, macro_block_size=16,
                format="FFMPEG") as w:
            for f in frames:
                w.append_data(f)
        return path


def record_episode(runner, task, path: str | Path) -> tuple[dict, list]:
    """Play ``task`` with ``runner`` (:class:`controller.app.episodes.EpisodeRunner`) and write its
    video to ``path``; returns the episode's (row, steps) like ``runner.run``."""
    video = EpisodeVideo(f"{task.spec.label}, set {task.set}, seed {task.seed}")
    row, steps = runner.run(task, on_step=video.on_step)
    video.write(path, ending=f"{row['reason']}: {row['last_transition'][:60]}")
    return row, steps
