"""The model file: one ``.npz`` of plain arrays plus JSON metadata; loads without unpickling.

Arrays (float64): ``support_vectors`` (S, d), ``dual_coef`` (S,), ``intercept`` (1,),
``scale_mean`` (d,), ``scale_std`` (d,); and ``metadata``, a 0-d unicode array holding a JSON
object with: ``format`` ("wiregrasp-detector"), ``format_version`` (1), ``method`` ("ahsl"),
``params`` (filter, beta, m, P, R, C, gamma, scaler, ransac_threshold_px, ransac_iterations,
min_positives, min_inliers, max_abs_theta_deg; ``min_share`` and ``centre_pairs`` when saved by a
version that has them, else 0 and false) and ``training`` (a summary of the training run).

Read with ``np.load(path, allow_pickle=False)``; any missing key, wrong shape, foreign or
corrupt file raises :class:`DetectorError` naming the file. Written atomically (a temporary
file in the same directory, then ``os.replace``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from conventions import atomic_path

from ._validate import DetectorError, check_model_method, read_npz

__all__ = ["FORMAT", "FORMAT_VERSION", "ARRAY_KEYS", "save_model_file", "load_model_file"]

FORMAT = "wiregrasp-detector"
FORMAT_VERSION = 1
ARRAY_KEYS = ("support_vectors", "dual_coef", "intercept", "scale_mean", "scale_std")
PARAM_KEYS = (
    "filter", "beta", "m", "P", "R", "C", "gamma", "scaler", "ransac_threshold_px",
    "ransac_iterations", "min_positives", "min_inliers", "max_abs_theta_deg", "class_weight_pos",
)  # fmt: skip


def save_model_file(path, arrays: dict, metadata: dict) -> Path:
    """Write ``arrays`` (ARRAY_KEYS) and ``metadata`` (JSON-able) to ``path`` atomically."""
    path = Path(path)
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, **metadata}
    payload = {k: np.asarray(arrays[k], dtype=np.float64) for k in ARRAY_KEYS}
    payload["metadata"] = np.array(json.dumps(meta, sort_keys=True))
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **payload)
    return path


def load_model_file(path, method: str = "ahsl",
                    param_keys: tuple[str, ...] = PARAM_KEYS) -> tuple[dict, dict]:
    """(arrays as float64, metadata) from a model file of ``method``, validated.

    Any problem raises DetectorError naming the file: missing, not an npz, missing arrays or
    metadata, another format, version or method, incomplete ``param_keys``, inconsistent or
    non-finite arrays.
    """
    path = Path(path)
    if not path.is_file():
        raise DetectorError(
            f"model file {path} does not exist; train one with `wiregrasp train --method "
            f"{method} --data DIR --out MODEL` or pass an existing --model"
        )
    bad = f"model file {path} is not a wiregrasp {method} model"
    z = read_npz(path, bad)
    check_model_method(z, path, method, FORMAT)
    missing = [k for k in (*ARRAY_KEYS, "metadata") if k not in z]
    if missing:
        raise DetectorError(f"{bad} (missing {', '.join(missing)}); retrain it")
    try:
        arrays = {k: np.array(z[k], dtype=np.float64) for k in ARRAY_KEYS}
        meta = json.loads(str(z["metadata"][()]))
    except (ValueError, TypeError) as exc:
        raise DetectorError(f"{bad} ({type(exc).__name__}: {exc}); retrain it") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise DetectorError(f"{bad} (metadata format is not {FORMAT!r})")
    if meta.get("format_version") != FORMAT_VERSION:
        raise DetectorError(
            f"model file {path} has format version {meta.get('format_version')!r}; this code "
            f"reads version {FORMAT_VERSION}: retrain it with `wiregrasp train`"
        )
    if meta.get("method") != method:  # (another method's model: check_model_method above)
        raise DetectorError(f"{bad} (its metadata names no method); retrain it")
    params = meta.get("params")
    if not isinstance(params, dict) or any(k not in params for k in param_keys):
        raise DetectorError(f"{bad} (metadata params incomplete); retrain it")
    sv, dc = arrays["support_vectors"], arrays["dual_coef"]
    d = sv.shape[1] if sv.ndim == 2 else -1
    ok = (
        sv.ndim == 2
        and dc.shape == (sv.shape[0],)
        and arrays["intercept"].shape == (1,)
        and arrays["scale_mean"].shape == (d,)
        and arrays["scale_std"].shape == (d,)
        and all(np.all(np.isfinite(a)) for a in arrays.values())
    )
    if not ok:
        raise DetectorError(f"model file {path} has inconsistent arrays; retrain it")
    return arrays, meta
