"""The point filters of Algorithm 3.1: reliability R_i = I_i·D_i (eq. 3.1) and the floor.

"Nearby surfaces reflect light with more strength than a far away one, so it can be expected
some kind of balance which will keep the values of R_i of valid measurements clustered while
ambiguous measurements will have outlying low values of R_i" (chapter 3). The dataset's
clouds were "filtered with a confidence value of 6×10⁶" (E.2). Units: I in the camera's
amplitude counts, D in mm; :class:`cinav.tof.camera.SR3000` documents how our simulated
amplitude counts are scaled so that this threshold does what the thesis says.

The thesis fixes the threshold for its camera and rooms. :func:`adaptive_threshold` is our rule
for other data, in the thesis's own terms: valid measurements cluster, ambiguous ones are
*outlying low* values, so the threshold is a robust lower outlier bound of log R (median minus
``k`` robust standard deviations, from the median absolute deviation), never above the
thesis's 6·10⁶ times ``cap`` (so that a scene of uniformly bright returns is not cut in half).

The floor filter keeps points above a safe height (10 mm) in the robot frame (z up, floor
at 0).
"""

from __future__ import annotations

import numpy as np

from cinav.errors import ConfigError
from cinav.tof.mount import RAW_TO_UPRIGHT, Mount

__all__ = [
    "RELIABILITY_THRESHOLD",
    "SAFE_HEIGHT_MM",
    "adaptive_threshold",
    "filter_points",
    "floor_mask",
    "reliability",
    "reliability_mask",
]

RELIABILITY_THRESHOLD = 6e6
SAFE_HEIGHT_MM = 10.0


def reliability(amplitude: np.ndarray, distance: np.ndarray) -> np.ndarray:
    """R_i = I_i · D_i (eq. 3.1) as float64, same shape as the inputs.

    >>> reliability(np.array([100, 10]), np.array([1000, 500])).tolist()
    [100000.0, 5000.0]
    """
    return np.asarray(amplitude, dtype=np.float64) * np.asarray(distance, dtype=np.float64)


def adaptive_threshold(
    amplitude: np.ndarray, distance: np.ndarray, k: float = 3.0, *, cap: float = 1.0
) -> float:
    """The lower-outlier bound of R = I·D for one frame: ``exp(median − k·1.4826·MAD)`` of
    log R over the pixels with a return, at most ``cap · 6·10⁶``.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> amp = rng.normal(4000, 400, 1000).clip(1)
    >>> amp[:50] = 5.0  # ambiguous returns
    >>> t = adaptive_threshold(amp, np.full(1000, 2000.0))
    >>> bool(5.0 * 2000 < t < 3000 * 2000)
    True
    """
    r = reliability(amplitude, distance)
    r = r[(r > 0) & np.isfinite(r)]
    if r.size == 0:
        return float(RELIABILITY_THRESHOLD * cap)
    lr = np.log(r)
    med = np.median(lr)
    mad = 1.4826 * np.median(np.abs(lr - med))
    return float(min(np.exp(med - k * mad), RELIABILITY_THRESHOLD * cap))


def reliability_mask(
    amplitude: np.ndarray, distance: np.ndarray, threshold: float = RELIABILITY_THRESHOLD
) -> np.ndarray:
    """True where the pixel is reliable: R_i ≥ threshold (and a non-zero distance)."""
    return (reliability(amplitude, distance) >= threshold) & (np.asarray(distance) > 0)


def floor_mask(points_robot: np.ndarray, safe_height: float = SAFE_HEIGHT_MM) -> np.ndarray:
    """True for points (…, 3), robot frame (z up, floor at 0), above ``safe_height``
    (same unit as the points, mm by default)."""
    return np.asarray(points_robot)[..., 2] > safe_height


def filter_points(
    amplitude: np.ndarray,
    distance: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    *,
    mount: Mount | None = None,
    threshold: float | str = RELIABILITY_THRESHOLD,
    safe_height_mm: float = SAFE_HEIGHT_MM,
) -> tuple[np.ndarray, np.ndarray]:
    """One frame's filtered cloud (Algorithm 3.1 steps 2–3), mm.

    Returns ``(camera, robot)``, each (k, 3) float64: the kept points in the upright camera
    frame (x right, y down, z forward; the data of E.2's secuenciaPuntos is "rotated 90° CCW")
    and in the robot frame. ``threshold`` is R's lower bound, or ``"adaptive"`` for
    :func:`adaptive_threshold` of this frame.
    """
    mount = mount or Mount()
    if isinstance(threshold, str):
        if threshold != "adaptive":
            raise ConfigError(f"threshold: expected a number or 'adaptive', got {threshold!r}")
        threshold = adaptive_threshold(amplitude, distance)
    raw = np.stack([np.asarray(a, dtype=np.float64) for a in (x, y, z)], axis=-1)
    keep = reliability_mask(amplitude, distance, threshold)
    pts = raw[keep]
    robot = mount.camera_to_robot(pts, unit=1e-3)
    fl = floor_mask(robot, safe_height_mm)
    return pts[fl] @ RAW_TO_UPRIGHT.T, robot[fl]
