"""Correctness and accuracy per docs/CONVENTIONS.md §1 (paper §3.2, eq. 18)."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping

import numpy as np

__all__ = ["THETA_TOL_DEG", "LAMBDA_TOL_PX", "theta_error_deg", "is_correct", "evaluate"]

THETA_TOL_DEG = 3.0
LAMBDA_TOL_PX = 5.0


def theta_error_deg(theta_deg: float, true_theta_deg: float) -> float:
    """|Δθ| modulo 180 degrees: a line's direction is θ modulo a half turn, so +89.5 and
    -89.5 are 1 degree apart."""
    d = abs(float(theta_deg) - float(true_theta_deg)) % 180.0
    return min(d, 180.0 - d)


def is_correct(found: bool, theta_deg: float, lambda_px: float, label: Mapping) -> bool:
    """Correct: on a wire frame, found with |Δθ| ≤ 3° (modulo 180°) and |Δλ| ≤ 5 px; on a
    frame without a wire, not found."""
    if not int(label["has_wire"]):
        return not found
    return bool(
        found
        and theta_error_deg(theta_deg, label["theta_deg"]) <= THETA_TOL_DEG
        and abs(float(lambda_px) - float(label["lambda_px"])) <= LAMBDA_TOL_PX
    )


def evaluate(
    detect_fn: Callable, frames: Iterable[tuple[np.ndarray, Mapping]], *, method: str = "ahsl"
) -> dict:
    """Run ``detect_fn(image) -> Detection`` over ``(image, label)`` pairs and score it.

    ``label`` has docs/CONVENTIONS.md §3 keys ``has_wire, theta_deg, lambda_px`` and optionally
    ``light_bucket``. Returns a JSON-able dict: method, n, correct, accuracy, ms_per_frame
    (time inside ``detect_fn`` only), by_light_bucket {bucket: {n, correct, accuracy}},
    wire / no_wire {n, correct, accuracy}, misses (wire frames reported as no wire),
    wrong_line (wire found outside tolerance), false_alarms (no-wire frames with a wire
    reported), mean_abs_dtheta_deg / mean_abs_dlambda_px over wire frames that were found.
    """
    n = correct = misses = wrong = false_alarms = 0
    dtheta: list[float] = []
    dlambda: list[float] = []
    buckets: dict[str, list[int]] = {}
    groups = {"wire": [0, 0], "no_wire": [0, 0]}
    elapsed = 0.0
    for image, label in frames:
        t0 = time.perf_counter()
        d = detect_fn(image)
        elapsed += time.perf_counter() - t0
        ok = is_correct(d.found, d.theta_deg, d.lambda_px, label)
        has = bool(int(label["has_wire"]))
        n += 1
        correct += ok
        g = groups["wire" if has else "no_wire"]
        g[0] += 1
        g[1] += ok
        if has and not d.found:
            misses += 1
        elif has and d.found:
            dtheta.append(theta_error_deg(d.theta_deg, label["theta_deg"]))
            dlambda.append(abs(float(d.lambda_px) - float(label["lambda_px"])))
            wrong += not ok
        elif d.found:
            false_alarms += 1
        if label.get("light_bucket") not in (None, ""):
            b = buckets.setdefault(str(label["light_bucket"]), [0, 0])
            b[0] += 1
            b[1] += ok

    def acc(c, k):
        return float(c / k) if k else float("nan")

    return {
        "method": method,
        "n": n,
        "correct": int(correct),
        "accuracy": acc(correct, n),
        "ms_per_frame": 1000.0 * elapsed / n if n else float("nan"),
        "by_light_bucket": {
            k: {"n": v[0], "correct": v[1], "accuracy": acc(v[1], v[0])}
            for k, v in sorted(buckets.items())
        },
        "wire": {"n": groups["wire"][0], "correct": groups["wire"][1],
                 "accuracy": acc(groups["wire"][1], groups["wire"][0])},
        "no_wire": {"n": groups["no_wire"][0], "correct": groups["no_wire"][1],
                    "accuracy": acc(groups["no_wire"][1], groups["no_wire"][0])},
        "misses": misses,
        "wrong_line": wrong,
        "false_alarms": false_alarms,
        "mean_abs_dtheta_deg": float(np.mean(dtheta)) if dtheta else float("nan"),
        "mean_abs_dlambda_px": float(np.mean(dlambda)) if dlambda else float("nan"),
    }  # fmt: skip
