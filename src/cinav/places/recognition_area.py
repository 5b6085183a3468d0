"""The recognition area of one stored view: thesis appendix C.4.1, figure C.12.

"a simple program that captured one single view, generating a map position with it, and
then acquiring a new frame and trying localization against the single stored position …
1. The robot is placed in the center of the graduated sheet. … moved … forward, backwards,
left and right … Recognition area was calculated using as references the farthest point in
every direction in which the reference position was recognized. … localization is more
robust against displacements along the optical axis than lateral translations … an
elliptical form … radii … between 10 and 70 cm."

:func:`recognition_area` does that in the simulated building: one view stored at a pose,
queries rendered on a cross of 2 cm steps over the 1 m² sheet (and, optionally, on the
full 2 cm grid), at a few heading offsets; each query is tested by the strict LHAM, the
tolerant LHAM and HOG.

Decisions
---------
* **Radii** are the thesis's: the farthest recognised point in each of the four directions
  (recognised points need not be contiguous); along the axis = mean of forward and
  backward, across = mean of left and right.
* **HOG** always has a nearest stored view; with one stored view a threshold decides. A
  query is recognised when its HOG distance to the stored view is below the median
  distance between the stored view and the views 60 cm away (the map spacing of 2.3.2)
  forward, backward, left and right: it looks more like the stored view than the
  neighbouring map positions do.
* **Ellipse** of the grid: the recognised grid points' second moments (a uniform ellipse of
  semi-axis a has variance a²/4 along it): semi-axes ``2·√eigenvalue``, oriented by the
  eigenvectors.
* The query views have their own sensor noise (another noise seed than the stored view).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cinav.places.view_memory import DualLHAMMemory

__all__ = [
    "AREA_METHODS",
    "AreaResult",
    "PoseArea",
    "area_poses",
    "fit_ellipse",
    "recognition_area",
]

AREA_METHODS = ("strict", "tolerant", "hog")
DIRECTIONS = ("forward", "backward", "left", "right")


def area_poses(n: int = 20) -> np.ndarray:
    """``n`` stored poses (x m, y m, θ rad) along walk 02's route on the third floor.

    Lab, corridor 1 (1.2 m from each wall), hall 1, corridor 2, hall 2: evenly spaced along
    :data:`cinav.simulate.building.NOMINAL_PATHS` ``[2]``, facing along it, none within
    0.7 m of a corner.
    """
    from cinav.simulate.building import NOMINAL_PATHS

    P = NOMINAL_PATHS[2]
    seg = np.hypot(*np.diff(P, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    out: list[tuple[float, float, float]] = []
    for t in np.linspace(0.0, s[-1], 4 * n):
        k = min(int(np.searchsorted(s, t, side="right")) - 1, len(seg) - 1)
        if min(t - s[k], s[k + 1] - t) < 0.7:
            continue
        a, b = P[k], P[k + 1]
        x, y = a + (b - a) * (t - s[k]) / seg[k]
        out.append((float(x), float(y), float(math.atan2(b[1] - a[1], b[0] - a[0]))))
    idx = np.linspace(0, len(out) - 1, n).round().astype(int)
    return np.array([out[i] for i in idx])


@dataclass
class PoseArea:
    """The recognition area around one stored pose, per method and heading offset."""

    pose: tuple[float, float, float]
    heading_offset_deg: float
    radii: dict[str, dict[str, float]]  # method → direction → farthest recognised (m)
    grid: dict[str, np.ndarray] | None = field(default=None, repr=False)  # method → mask

    def along(self, method: str) -> float:
        r = self.radii[method]
        return 0.5 * (r["forward"] + r["backward"])

    def across(self, method: str) -> float:
        r = self.radii[method]
        return 0.5 * (r["left"] + r["right"])


@dataclass
class AreaResult:
    """Every stored pose's area; :meth:`summary` gives the radii's distribution."""

    offsets_m: np.ndarray  # the cross / grid offsets along one axis
    areas: list[PoseArea]
    tolerance: float

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for h in sorted({a.heading_offset_deg for a in self.areas}):
            sel = [a for a in self.areas if a.heading_offset_deg == h]
            for m in AREA_METHODS:
                al = np.array([a.along(m) for a in sel])
                ac = np.array([a.across(m) for a in sel])
                out[f"{m} @ {h:g}°"] = {
                    "poses": len(sel),
                    "along_median_m": float(np.median(al)),
                    "along_q25_q75_m": [float(np.quantile(al, 0.25)), float(np.quantile(al, 0.75))],
                    "along_range_m": [float(al.min()), float(al.max())],
                    "across_median_m": float(np.median(ac)),
                    "across_q25_q75_m": [
                        float(np.quantile(ac, 0.25)),
                        float(np.quantile(ac, 0.75)),
                    ],
                    "across_range_m": [float(ac.min()), float(ac.max())],
                    "along_gt_across": float(np.mean(al > ac)),
                }
        return out

    def as_dict(self) -> dict[str, Any]:
        return {
            "tolerance": self.tolerance,
            "offsets_m": self.offsets_m.tolist(),
            "summary": self.summary(),
            "areas": [
                {
                    "pose": list(a.pose),
                    "heading_offset_deg": a.heading_offset_deg,
                    "radii": a.radii,
                    "ellipse": None
                    if a.grid is None
                    else {m: fit_ellipse(self.offsets_m, a.grid[m]) for m in AREA_METHODS},
                }
                for a in self.areas
            ],
        }


def fit_ellipse(offsets_m: np.ndarray, mask: np.ndarray) -> dict[str, float] | None:
    """Moment ellipse of the recognised grid points (module docstring); None if < 3 points.

    ``mask[i, j]``: recognised at ``along = offsets_m[i]``, ``across = offsets_m[j]``.
    Returns the semi-axes (m), the angle of the major axis from the optical axis (rad) and
    the centre.
    """
    ii, jj = np.nonzero(np.asarray(mask, dtype=bool))
    if ii.size < 3:
        return None
    X = np.column_stack([offsets_m[ii], offsets_m[jj]])
    c = X.mean(axis=0)
    w, V = np.linalg.eigh(np.cov((X - c).T, bias=True))
    a, b = 2.0 * np.sqrt(np.maximum(w[::-1], 0.0))
    major = V[:, 1]
    return {
        "semi_major_m": float(a),
        "semi_minor_m": float(b),
        "angle_rad": float(math.atan2(major[1], major[0])),
        "centre_along_m": float(c[0]),
        "centre_across_m": float(c[1]),
    }


class _Tester:
    """The three recognisers of one stored view."""

    def __init__(self, stored: np.ndarray, neighbours: list[np.ndarray], tolerance: float):
        from cinav.places.baselines import prepare_frames
        from cinav.places.features import hog_features

        self._prep = lambda f: prepare_frames([f], (256, 144))
        self._hog = hog_features
        self.strict = DualLHAMMemory(tolerance=0.0).fit([stored])
        self.tolerant = DualLHAMMemory(tolerance=tolerance).fit([stored])
        self.h0 = hog_features(self._prep(stored))[0]
        d = [np.linalg.norm(hog_features(self._prep(f))[0] - self.h0) for f in neighbours]
        self.hog_threshold = float(np.median(d))

    def __call__(self, view: np.ndarray) -> dict[str, bool]:
        e = self.strict.encode(view)
        h = self._hog(self._prep(view))[0]
        return {
            "strict": bool(self.strict.recognise(e)[0]),
            "tolerant": bool(self.tolerant.recognise(e)[0]),
            "hog": bool(np.linalg.norm(h - self.h0) < self.hog_threshold),
        }


def recognition_area(
    poses: np.ndarray | None = None,
    *,
    step_m: float = 0.02,
    half_m: float = 0.5,
    heading_offsets_deg: tuple[float, ...] = (0.0,),
    grid_poses: int = 0,
    tolerance: float = 0.4,
    building_seed: int = 0,
    scene: Any = None,
) -> AreaResult:
    """The recognition area of a view stored at each of ``poses`` (module docstring).

    Parameters
    ----------
    poses : (n, 3) x m, y m, θ rad on the third floor, optional
        Default :func:`area_poses` (20).
    step_m, half_m : float
        The sheet: offsets ``−half_m … half_m`` in steps of ``step_m`` (2 cm over 1 m²).
    heading_offsets_deg : tuple of float
        The queries' heading minus the stored view's (the cross at each).
    grid_poses : int
        The full grid (every offset pair) for the first ``grid_poses`` poses, offset 0.
    tolerance : float
        Of the tolerant LHAM.
    building_seed : int
        Of the third floor (:func:`~cinav.simulate.building.floor3`).
    scene : cinav.simulate.render.Scene, optional
        Another scene to measure in (then ``poses`` must be given).
    """
    from cinav.places.robot_runs import _lab_scene

    P = area_poses() if poses is None else np.asarray(poses, dtype=np.float64)
    scene = _lab_scene(int(building_seed)) if scene is None else scene
    k = round(half_m / step_m)
    offs = np.arange(-k, k + 1) * step_m
    areas = []
    for n, (x, y, th) in enumerate(P):
        c, s = math.cos(th), math.sin(th)

        def at(along: float, across: float, dh: float = 0.0, seed: int = 1, th=th, c=c, s=s,
               x=x, y=y) -> np.ndarray:  # fmt: skip
            q = (x + along * c - across * s, y + along * s + across * c, th + math.radians(dh))
            return scene.render(q, noise_seed=seed)

        stored = at(0.0, 0.0, seed=0)
        nb = [at(0.6, 0), at(-0.6, 0), at(0, 0.6), at(0, -0.6)]
        test = _Tester(stored, nb, tolerance)
        for dh in heading_offsets_deg:
            radii = {m: dict.fromkeys(DIRECTIONS, 0.0) for m in AREA_METHODS}
            for d, (ua, uc) in zip(DIRECTIONS, ((1, 0), (-1, 0), (0, 1), (0, -1)), strict=True):
                for i in range(0 if dh else 1, k + 1):
                    r = test(at(ua * i * step_m, uc * i * step_m, dh, seed=2 + i))
                    for m, ok in r.items():
                        if ok:
                            radii[m][d] = i * step_m
            grid = None
            if n < grid_poses and dh == 0:
                grid = {m: np.zeros((offs.size, offs.size), dtype=bool) for m in AREA_METHODS}
                for i, a in enumerate(offs):
                    for j, b in enumerate(offs):
                        for m, ok in test(at(a, b, seed=3 + i * offs.size + j)).items():
                            grid[m][i, j] = ok
            areas.append(PoseArea((float(x), float(y), float(th)), float(dh), radii, grid))
    return AreaResult(offs, areas, float(tolerance))
