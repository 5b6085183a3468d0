"""Perception of the hose-transport rig: Algorithm 4.1 and the hose-state curvature, eq. 4.2.

One RGB frame of the overhead camera in, the robots' boxes and the hose segments between them
out (thesis 4.3.2). Robots: a specular-free (SF) image (eq. 4.1) in a region of interest around
each previous box, the regions of highest B in it, grown by hue over the box's less lit sides.
Hose: dark pixels of the original frame, labelled, small regions and regions not joining two
robot boxes dropped, skeletonised, forks into the hose's own shadow pruned. Segment ``S_i``
(i = 1, 2) joins robots ``i−1`` and ``i`` (zero-based, :mod:`cinav.hose.state`).

No threshold is an absolute grey level or pixel count tuned to one renderer: grey-level
thresholds come from the frame itself (Otsu, medians and quantiles of the region searched, the
sensor noise estimated from it), size rules are fractions of the robot's expected size in pixels
from the camera model (:meth:`OverheadCamera.expected_robot_size_px`). The same rules read both
renderers of the rig (:func:`cinav.hose.camera.render` and MuJoCo's,
:func:`cinav.hose.mujoco_backend.render_mujoco`, whose overhead lamp leaves the boxes' sides dark
and casts sharp hose shadows). :class:`PerceptionParams` documents each rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from skimage.morphology import skeletonize

from cinav.config import Config
from cinav.errors import ConfigError, InputError
from cinav.hose.camera import OverheadCamera, default_config, hose_heights, robot_corners
from cinav.hose.state import HoseGeometry, HoseState

__all__ = [
    "Perception",
    "PerceptionParams",
    "curvature",
    "perceive",
    "specular_free",
    "true_curvature",
]


@dataclass(frozen=True)
class PerceptionParams(Config):
    """The rules of Algorithm 4.1, relative to the frame and to the expected robot size.

    ``s`` below is the side (px) of a robot's silhouette at the task area's centre and ``A`` its
    area (px²), from the camera model.

    Attributes
    ----------
    roi_margin : float
        Step 1: each robot's ROI is its previous box grown by ``roi_margin · s`` on every side
        (robots move about 1 cm, under a pixel, between 10 Hz frames; the margin covers far more).
    robot_level_fraction : float
        Step 2(c): the "highest intensity in the B channel" level of a ROI is the SF-B quantile
        above which ``robot_level_fraction`` of the robot pixels expected there lie (0.5: the
        median robot pixel).
    robot_threshold : float
        Step 2(c): robot pixels are those with SF-B above ``background + robot_threshold ·
        (level − background)``, the background being the ROI's median SF-B.
    robot_grow_noise : float
        Step 2(c), growth by hue: the regions above ``robot_threshold`` grow into the pixels
        connected to them whose blue margin ``B − max(R, G)`` exceeds the ROI's median margin by
        ``robot_grow_noise`` times the sensor noise (estimated from the ROI itself, from the
        differences of neighbouring pixels). The box's sides are far less lit than its roof
        under an overhead lamp but keep its hue, so the region is the whole silhouette, centrally
        symmetric about the projection of the box's centre; the floor (white or yellowish), the
        shadows on it, the hose and the grey caster are not blue. ``0``: no growth.
    min_blue_contrast : float
        Step 2(c): a ROI holds no robot when its highest SF-B level exceeds its background by
        less than this (grey levels of 255; 8 is 3 % of the range, well above sensor noise,
        far below any blue object).
    min_robot_area, max_robot_area : float
        Step 2(c): a blue region is a robot when its area lies in ``[min, max] · A``.
    robot_height_m : float
        The robot box's height; a box silhouette is centrally symmetric about the projection of
        the box's centre, so the region's centroid is taken on the plane ``z = robot_height/2``
        when mapped to the floor.
    hose_kernel : float
        Step 3(a): the local background of the hose is a grey closing with a square of side
        ``hose_kernel · s`` (wider than the hose, narrower than a robot).
    min_hose_contrast : float
        Step 3(a): dark pixels are darker than their local background by the frame's Otsu
        threshold on the relative darkness, and by at least ``min_hose_contrast`` (so that tile
        grout and noise are never "hose" when no hose is in view).
    robot_exclusion : float
        Step 3: pixels within ``robot_exclusion · s`` (at least 1 px) of a robot region are not
        hose (the rim of the box, mixed with the floor, is darker than the floor; the region
        grown by hue covers the box's dark sides, so the rim is about a pixel).
    robot_touch : float
        Step 3(b): a hose region "connects" a robot when it reaches within ``robot_touch · s`` of
        its region (the hose can fade where it crosses the box's own shadow).
    min_segment_px : float
        Step 3(b): skeleton regions with fewer than ``min_segment_px · s`` pixels are dropped.
        A region that touches one robot only is a piece of hose cut off where the hose passes
        close by or under that robot's box: it is added to that robot's segment (at the middle
        robot, to the segment whose region comes nearest).
    fork_length : float
        Step 3(b), after thinning: where two or more end branches shorter than
        ``fork_length · s`` meet at one junction, all but the darkest are dropped. Under a sharp
        lamp the hose climbing onto a caster casts its shadow a few pixels beside it, dark
        enough to be segmented with it: the skeleton forks into a "<" at the robot and the
        fork's tip would set eq. 4.2's maximum distance. The shadowed floor is less dark than
        the hose. The region's pixels nearest to a dropped branch (the shadow) are then left
        out and the region thinned again, so that the junction does not lean towards the
        shadow. ``0``: no pruning.
    hose_segment_m : float
        Length of hose between two robots (half the 2 m hose, 4.2.1): the hose is searched
        within half of it (in pixels, with 50 % allowance for the perspective) around the
        robots' boxes.
    floor_exclusion_m : float
        Floor curvature only: skeleton points closer than this to a robot on the floor are left
        out (there the hose climbs onto the caster and is not on the floor plane).
    """

    roi_margin: float = 1.0
    robot_level_fraction: float = 0.5
    robot_threshold: float = 0.4
    robot_grow_noise: float = 3.0
    min_blue_contrast: float = 8.0
    min_robot_area: float = 0.25
    max_robot_area: float = 4.0
    robot_height_m: float = HoseGeometry().robot_height_m
    hose_kernel: float = 0.3
    min_hose_contrast: float = 0.2
    robot_exclusion: float = 0.04
    robot_touch: float = 0.4
    min_segment_px: float = 1.0
    fork_length: float = 0.4
    hose_segment_m: float = 1.0
    floor_exclusion_m: float = 0.13

    def __post_init__(self) -> None:
        positive = (
            "roi_margin",
            "robot_threshold",
            "hose_kernel",
            "min_segment_px",
            "hose_segment_m",
            "robot_height_m",
            "robot_exclusion",
            "robot_touch",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name}: expected > 0, got {getattr(self, name)}")
        if not 0 < self.robot_level_fraction < 1:
            raise ConfigError("robot_level_fraction: expected a value in (0, 1)")
        for name in ("robot_grow_noise", "fork_length"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"{name}: expected >= 0, got {getattr(self, name)}")
        if not 0 < self.min_robot_area < self.max_robot_area:
            raise ConfigError("min_robot_area, max_robot_area: expected 0 < min < max")
        if not self.floor_exclusion_m >= 0 or not self.min_blue_contrast >= 0:
            raise ConfigError("floor_exclusion_m, min_blue_contrast: expected values >= 0")
        if not 0 <= self.min_hose_contrast < 1:
            raise ConfigError("min_hose_contrast: expected a value in [0, 1)")


@dataclass
class Perception:
    """The output of one perception step (Algorithm 4.1) and the curvatures (eq. 4.2).

    Attributes
    ----------
    boxes : ndarray, shape (3, 4)
        Pixel boxes ``(u0, v0, u1, v1)`` of robots 0 (leader), 1, 2; a NaN row where a robot
        was not found.
    centroids : ndarray, shape (3, 2)
        Robot positions ``p_i`` (centroids of the regions), pixels ``(u, v)``.
    segments : list
        ``S_1`` (robots 0-1) and ``S_2`` (robots 1-2): (m, 2) int skeleton pixels ``(u, v)``, or
        None.
    curvature : ndarray, shape (2,)
        Eq. 4.2 in the image; NaN where a segment was not found.
    curvature_floor : ndarray, shape (2,)
        Eq. 4.2 on the floor, through the camera's homography.
    """

    boxes: np.ndarray
    centroids: np.ndarray
    segments: list
    curvature: np.ndarray
    curvature_floor: np.ndarray

    @property
    def found(self) -> np.ndarray:
        """Which robots were found, shape (3,) bool."""
        return np.all(np.isfinite(self.boxes), axis=1)


def curvature(segment_points: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> float:
    """Hose-state curvature ``c = d_h / d_r`` of a segment (thesis eq. 4.2).

    Parameters
    ----------
    segment_points : ndarray, shape (m, 2)
        Points ``s_j`` of the segment (pixels or metres).
    p1, p2 : ndarray, shape (2,)
        The two robots' positions, same coordinates.

    Returns
    -------
    float
        ``max_j dist(s_j, L(p1, p2)) / ||p1 − p2||``; NaN when the robots coincide or there are
        no points.

    Examples
    --------
    >>> import numpy as np
    >>> curvature(np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.0]]), [0.0, 0.0], [2.0, 0.0])
    0.25
    """
    pts = np.asarray(segment_points, dtype=float)
    a = np.asarray(p1, dtype=float).reshape(-1)
    b = np.asarray(p2, dtype=float).reshape(-1)
    if pts.ndim != 2 or pts.shape[1] != 2 or a.shape != (2,) or b.shape != (2,):
        raise InputError(
            f"segment_points, p1, p2: expected (m, 2), (2,), (2,), got {pts.shape}, {a.shape}, "
            f"{b.shape}"
        )
    d = b - a
    d_r = float(np.hypot(d[0], d[1]))
    if len(pts) == 0 or not d_r > 0 or not np.isfinite(d_r):
        return float("nan")
    cross = (pts[:, 0] - a[0]) * d[1] - (pts[:, 1] - a[1]) * d[0]
    return float(np.max(np.abs(cross)) / d_r / d_r)


def specular_free(rgb: np.ndarray) -> np.ndarray:
    """Specular-free image of eq. 4.1: HSV value channel replaced by ``max − min``, back to RGB.

    White and grey pixels (the floor, the reflections of the white light) become black; coloured
    ones keep their hue and saturation with an intensity equal to their distance from the grey
    axis (thesis 4.3.2, figure 4.3).
    """
    arr = np.asarray(rgb)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise InputError(f"rgb: expected an (h, w, 3) uint8 image, got {arr.shape} {arr.dtype}")
    hsv = cv2.cvtColor(arr, cv2.COLOR_RGB2HSV)
    r, g, b = cv2.split(arr)
    hsv[..., 2] = cv2.subtract(cv2.max(cv2.max(r, g), b), cv2.min(cv2.min(r, g), b))
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)


# -- robots ------------------------------------------------------------------------------------
def _blue_regions(image, roi, n_expected, area_px, par):
    """Candidate robot regions in a ROI: (area, centroid, box, contour) in image pixels."""
    u0, v0, u1, v1 = roi
    r, g, b = cv2.split(np.ascontiguousarray(image[v0:v1, u0:u1]))
    # SF-B (eq. 4.1): HSV keeps hue and saturation, V becomes max − min, so every channel is
    # scaled by (max − min) / max: the B channel of specular_free without its 8-bit hue rounding.
    mx = cv2.max(cv2.max(r, g), b)
    chroma = cv2.subtract(mx, cv2.min(cv2.min(r, g), b))
    sf_b = cv2.divide(b, mx, scale=1.0, dtype=cv2.CV_32F)
    sf_b = cv2.multiply(sf_b, chroma, dtype=cv2.CV_32F)
    sf_b = cv2.convertScaleAbs(sf_b)  # rounds to uint8
    roi_area = sf_b.size
    # Quantiles of a uint8 image from its histogram (exact, and faster than sorting).
    cdf = np.cumsum(cv2.calcHist([sf_b], [0], None, [256], [0, 256]).ravel()) / roi_area
    background = float(np.searchsorted(cdf, 0.5))
    frac = min(0.5, par.robot_level_fraction * n_expected * area_px / roi_area)
    level = float(np.searchsorted(cdf, 1.0 - frac))
    if level - background < par.min_blue_contrast:  # nothing blue stands out in this ROI
        return []
    thr = background + par.robot_threshold * (level - background)
    _, mask = cv2.threshold(sf_b, thr, 1, cv2.THRESH_BINARY)
    if par.robot_grow_noise > 0:
        # Growth by hue: the regions above ``thr`` grow into the connected pixels whose B exceeds
        # both R and G by more than the sensor noise (the box's dark sides are still blue; the
        # floor, its shadows, the hose and the caster are not).
        # Only around the regions above ``thr`` (a box's sides reach less than a robot's size
        # beyond its roof): the whole frame costs several milliseconds.
        pad = int(np.ceil(np.sqrt(area_px)))
        x, y, bw, bh = cv2.boundingRect(mask)
        x0, y0 = max(x - pad, 0), max(y - pad, 0)
        x1, y1 = min(x + bw + pad, mask.shape[1]), min(y + bh + pad, mask.shape[0])
        bb = b[y0:y1, x0:x1]
        beta = cv2.subtract(bb, cv2.max(r[y0:y1, x0:x1], g[y0:y1, x0:x1]))
        bcdf = np.cumsum(cv2.calcHist([beta], [0], None, [256], [0, 256]).ravel()) / beta.size
        low = float(np.searchsorted(bcdf, 0.5)) + par.robot_grow_noise * _noise_sigma(bb)
        _, grow = cv2.threshold(beta, low, 1, cv2.THRESH_BINARY)
        seed = mask[y0:y1, x0:x1]
        n, lab = cv2.connectedComponents(cv2.bitwise_or(grow, seed), None, 8)
        seeded = np.zeros(n, np.uint8)
        seeded[lab[seed > 0]] = 1
        seeded[0] = 0
        mask[y0:y1, x0:x1] = seeded[lab]
    # Close the gaps the hose and the caster cut into the roof (narrower than hose_kernel · s).
    k = max(3, round(par.hose_kernel * np.sqrt(area_px)) | 1)
    mask = cv2.morphologyEx(
        mask, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    )
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = []
    for c in contours:
        m = cv2.moments(c)
        area = m["m00"] + 0.5 * len(c)  # polygon through pixel centres + the half-pixel rim
        if not par.min_robot_area * area_px <= area <= par.max_robot_area * area_px:
            continue
        if m["m00"] <= 0:
            continue
        cu, cv_ = m["m10"] / m["m00"] + u0, m["m01"] / m["m00"] + v0
        x, y, w, h = cv2.boundingRect(c)
        box = np.array([x + u0, y + v0, x + u0 + w - 1, y + v0 + h - 1], dtype=float)
        out.append((area, np.array([cu, cv_]), box, c + np.array([u0, v0])))
    return out


def _noise_sigma(channel: np.ndarray) -> float:
    """Sensor noise (grey levels) of one channel: robust spread of neighbouring differences.

    The median absolute difference of horizontal neighbours is ``0.674 · √2 σ`` for Gaussian
    noise on a smooth background (edges are a small minority of a ROI); read from the histogram
    with linear interpolation inside the median's bin (the differences are integers).
    """
    if channel.shape[1] < 2:
        return 0.0
    diff = cv2.absdiff(channel[:, 1:], channel[:, :-1])
    hist = cv2.calcHist([diff], [0], None, [256], [0, 256]).ravel()
    cdf = np.cumsum(hist) / max(diff.size, 1)
    k = int(np.searchsorted(cdf, 0.5))
    below = cdf[k - 1] if k > 0 else 0.0
    # Bin k holds the values in [k - 0.5, k + 0.5) once rounding is undone.
    med = k - 0.5 + (0.5 - below) / max(cdf[k] - below, 1e-12) if k > 0 else 0.5 * 0.5 / cdf[0]
    return float(med / (0.674 * np.sqrt(2.0)))


def _grow(box, margin, w, h):
    return (
        int(max(0, np.floor(box[0] - margin))),
        int(max(0, np.floor(box[1] - margin))),
        int(min(w, np.ceil(box[2] + margin) + 1)),
        int(min(h, np.ceil(box[3] + margin) + 1)),
    )


def _find_robots(image, previous, cam, par, side, area_px):
    h, w = image.shape[:2]
    boxes = np.full((3, 4), np.nan)
    cents = np.full((3, 2), np.nan)
    contours = [None, None, None]
    prev_ok = previous is not None and np.any(previous.found)
    if prev_ok:
        margin = par.roi_margin * side
        for i in range(3):
            if not previous.found[i]:
                continue
            roi = _grow(previous.boxes[i], margin, w, h)
            cands = _blue_regions(image, roi, 1, area_px, par)
            if not cands:
                continue
            # The region closest to the previous position (largest on ties).
            dist = [np.linalg.norm(c[1] - previous.centroids[i]) - 1e-3 * c[0] for c in cands]
            best = cands[int(np.argmin(dist))]
            boxes[i], cents[i], contours[i] = best[2], best[1], best[3]
        # A robot lost in the previous frame (or here) is searched in the whole frame.
        if np.all(np.isfinite(boxes[:, 0])):
            return boxes, cents, contours
    cands = _blue_regions(image, (0, 0, w, h), 3, area_px, par)
    taken = [c for c in contours if c is not None]
    taken_cents = [cents[i] for i in range(3) if contours[i] is not None]
    free = [c for c in cands if all(np.linalg.norm(c[1] - tc) > 0.5 * side for tc in taken_cents)]
    free.sort(key=lambda c: -c[0])
    missing = [i for i in range(3) if contours[i] is None]
    free = free[: len(missing)]
    if not taken and len(free) > 0:
        # Identities by the transport direction: the leader is the most advanced (largest x).
        xs = [cam.image_to_floor(c[1][None, :], z=par.robot_height_m / 2)[0, 0] for c in free]
        order = np.argsort(xs)[::-1]
        for slot, k in zip(missing, order, strict=False):
            boxes[slot], cents[slot], contours[slot] = free[k][2], free[k][1], free[k][3]
    elif free:
        # Fill the missing identities with the new regions, nearest previous position first.
        for slot in missing:
            if not free:
                break
            ref = (
                previous.centroids[slot] if previous is not None and previous.found[slot] else None
            )
            if ref is None:
                k = 0
            else:
                k = int(np.argmin([np.linalg.norm(c[1] - ref) for c in free]))
            boxes[slot], cents[slot], contours[slot] = free[k][2], free[k][1], free[k][3]
            free.pop(k)
    return boxes, cents, contours


# -- hose --------------------------------------------------------------------------------------
def _hose_segments(image, contours, boxes, par, side, px_per_m):
    """Steps 3(a)-(e): the skeleton pixels (u, v) of S_1 and S_2, or None."""
    h, w = image.shape[:2]
    found = [c is not None for c in contours]
    if sum(found) < 2:
        return [None, None]
    k = max(3, round(par.hose_kernel * side) | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))
    # Only the area around the robots is searched: their boxes' hull grown by half a hose
    # segment (no point of a segment lies farther than that from both its robots), and by half
    # their span in pixels where the perspective makes that larger.
    ok = np.array(found)
    span = np.nanmax(boxes[ok, 2:], axis=0) - np.nanmin(boxes[ok, :2], axis=0)
    grow = max(0.5 * float(np.max(span)), 0.5 * par.hose_segment_m * px_per_m) + side
    lo = np.maximum(np.nanmin(boxes[ok, :2], axis=0) - grow, 0).astype(int)
    hi = np.minimum(np.nanmax(boxes[ok, 2:], axis=0) + grow + 1, [w, h]).astype(int)
    r, g, b = cv2.split(np.ascontiguousarray(image[lo[1] : hi[1], lo[0] : hi[0]]))
    val = cv2.max(cv2.max(r, g), b)  # HSV value: the hose is dark in every channel
    closed = cv2.morphologyEx(val, cv2.MORPH_CLOSE, kernel)
    dark = cv2.subtract(closed, val)
    rel = (dark.astype(np.float32) / np.maximum(closed, 1).astype(np.float32) * 255.0).astype(
        np.uint8
    )
    otsu, _ = cv2.threshold(rel, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    thr = max(otsu, par.min_hose_contrast * 255.0)
    mask = (rel > thr).astype(np.uint8)
    # Robot regions (filled, grown) are not hose; the hose "connects" the robots it touches.
    # ``zones`` holds bit j where robot j's region grown by ``2 excl + 1`` px lies (touching).
    excl = max(1, round(par.robot_exclusion * side))
    zones = np.zeros_like(mask)
    touch = max(excl + 1, round(par.robot_touch * side))
    pad = touch + 2
    for j, c in enumerate(contours):
        if c is None:
            continue
        x, y, bw, bh = cv2.boundingRect(c)
        x0, y0 = max(x - lo[0] - pad, 0), max(y - lo[1] - pad, 0)
        x1 = min(x - lo[0] + bw + pad, mask.shape[1])
        y1 = min(y - lo[1] + bh + pad, mask.shape[0])
        if x1 <= x0 or y1 <= y0:
            continue
        rm = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.drawContours(rm, [c - lo - [x0, y0]], -1, 1, thickness=-1)
        inner = cv2.dilate(rm, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * excl + 1,) * 2))
        outer = cv2.dilate(rm, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * touch + 1,) * 2))
        mask[y0:y1, x0:x1][inner > 0] = 0
        zones[y0:y1, x0:x1] |= (outer > 0).astype(np.uint8) << j
    # Labelled on the bounding box of the mask's pixels only (a tenth of the search area):
    # labels come in raster order, so they are those of the whole area.
    bx, by, bw_, bh_ = cv2.boundingRect(mask)
    labels = np.zeros(mask.shape, np.int32)
    if bw_ and bh_:
        n, box_labels, stats, _ = cv2.connectedComponentsWithStats(
            np.ascontiguousarray(mask[by : by + bh_, bx : bx + bw_]), connectivity=8
        )
        labels[by : by + bh_, bx : bx + bw_] = box_labels
        stats[:, 0] += bx
        stats[:, 1] += by
    else:
        n, stats = 1, np.zeros((1, 5), np.int32)
    segments = [None, None]
    best_size = [0, 0]
    main = [0, 0]  # the label of each segment's component
    pieces = []  # (label, robot, skeleton pixels) of components touching one robot only
    for lab in range(1, n):
        x, y, bw, bh, area = stats[lab]
        if area < par.min_segment_px * side:
            continue
        sub = labels[y : y + bh, x : x + bw] == lab
        bits = int(np.bitwise_or.reduce(zones[y : y + bh, x : x + bw][sub]))
        touches = [bool(bits >> j & 1) for j in range(3)]
        wanted = [s for s in range(2) if touches[s] and touches[s + 1] and area > best_size[s]]
        if not wanted and sum(touches) != 1:
            continue
        skel = skeletonize(np.pad(sub, 1))
        dk = np.pad(rel[y : y + bh, x : x + bw], 1)
        if par.fork_length > 0:
            before = skel.copy()
            if _prune_forks(skel, dk, par.fork_length * side):
                # The shadow's pixels (those nearest to a dropped branch) leave the region,
                # which is thinned again: the junction no longer leans towards the shadow.
                dropped = before & ~skel
                _, near = cv2.distanceTransformWithLabels(
                    (~before).astype(np.uint8), cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_PIXEL
                )
                lab_dropped = np.zeros(near.max() + 1, bool)
                lab_dropped[near[dropped]] = True
                region = np.pad(sub, 1) & ~lab_dropped[near]
                skel = skeletonize(region)
                _prune_forks(skel, dk, par.fork_length * side)
        vv, uu = np.nonzero(skel)
        pix = np.column_stack([uu + x - 1 + lo[0], vv + y - 1 + lo[1]]).astype(int)
        if sum(touches) == 1:
            pieces.append((lab, touches.index(True), pix))
            continue
        for s in wanted:
            if sum(touches) > 2:
                # The two segments touch each other (a fold, a crossing): keep the skeleton's
                # geodesic path between the two robots of this segment.
                zone = zones[pix[:, 1] - lo[1], pix[:, 0] - lo[0]]
                near = [(zone >> j & 1) > 0 for j in (s, s + 1)]
                keep = _geodesic_path(pix, near[0], near[1])
                seg = pix[keep]
            else:
                seg = pix
            if len(seg) < par.min_segment_px * side:
                continue
            segments[s] = seg
            best_size[s] = area
            main[s] = lab
    # Where the hose passes close by a robot (or under its silhouette, hidden by the box), the
    # robot's exclusion zone cuts it: the piece beyond the cut touches that robot only. A piece
    # at an end robot (0 or 2) belongs to that robot's one segment; at the middle robot, to the
    # segment whose component comes nearest to it.
    for _, j, pix in pieces:
        cands = [s for s in (j - 1, j) if 0 <= s < 2 and segments[s] is not None]
        if len(cands) == 2:
            dist = []
            for s in cands:
                ys, xs = np.nonzero(labels == main[s])
                d2 = (xs[:, None] + lo[0] - pix[None, :, 0]) ** 2 + (
                    ys[:, None] + lo[1] - pix[None, :, 1]
                ) ** 2
                dist.append(d2.min())
            cands = [cands[int(np.argmin(dist))]]
        if cands:
            segments[cands[0]] = np.vstack([segments[cands[0]], pix])
    return segments


_NEIGHBOURS = np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], np.float32)


def _prune_forks(skel: np.ndarray, darkness: np.ndarray, max_len: float) -> bool:
    """Drop, in place, all but the darkest of the short end branches that meet at one junction.

    A skeleton's end branch shorter than ``max_len`` px is a spur. Where two or more spurs meet
    at one junction the hose forked into a dark neighbour: under a sharp lamp, its own shadow
    where the hose climbs onto a caster and leaves the floor. The hose is darker than its shadow
    (relative darkness ``darkness``, same shape as ``skel``): the darkest spur of the fork is
    kept, the others dropped. A single spur at a junction (the hose's end, a thinning artefact)
    is kept. Returns whether a spur was dropped.
    """
    nb = cv2.filter2D(skel.astype(np.float32), -1, _NEIGHBOURS, borderType=cv2.BORDER_CONSTANT)
    nb = np.rint(nb).astype(np.int32) * skel
    ends = np.argwhere(nb == 1)
    if len(ends) < 2:
        return False
    # The walk looks pixels up in Python sets and dicts, not in the arrays: each step asks for
    # 8 neighbours, and numpy's scalar indexing cost ~3 ms a frame here.
    vs, us = np.nonzero(skel)
    pixels = list(zip(vs.tolist(), us.tolist(), strict=True))
    on = set(pixels)
    degree = dict(zip(pixels, nb[vs, us].tolist(), strict=True))
    steps = [(dv, du) for dv in (-1, 0, 1) for du in (-1, 0, 1) if dv or du]
    spurs = []  # (junction (v, u), pixels, mean darkness)
    for v, u in ends.tolist():
        path = [(v, u)]
        in_path = {(v, u)}
        prev = None
        cur = (v, u)
        junction = None
        while len(path) <= max_len:
            cv_, cu = cur
            nxt = [
                q
                for q in ((cv_ + dv, cu + du) for dv, du in steps)
                if q in on and q != prev and q not in in_path
            ]
            if not nxt:
                break  # an isolated short piece, not a spur
            if len(nxt) > 1 or degree[nxt[0]] > 2:
                junction = nxt[0] if len(nxt) == 1 else cur
                break
            prev, cur = cur, nxt[0]
            path.append(cur)
            in_path.add(cur)
        if junction is None:
            continue
        if junction == cur:
            path = path[:-1]
        if not path:
            continue
        pv, pu = np.array(path).T
        spurs.append((junction, (pv, pu), float(np.mean(darkness[pv, pu]))))
    used = [False] * len(spurs)
    pruned = False
    for i, (ji, _, _) in enumerate(spurs):
        if used[i]:
            continue
        group = [
            k
            for k in range(i, len(spurs))
            if not used[k] and max(abs(spurs[k][0][0] - ji[0]), abs(spurs[k][0][1] - ji[1])) <= 2
        ]
        for k in group:
            used[k] = True
        if len(group) < 2:
            continue
        keep = max(group, key=lambda k: spurs[k][2])
        for k in group:
            if k != keep:
                skel[spurs[k][1]] = False
                pruned = True
    return pruned


def _geodesic_path(pix: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Skeleton pixels on a shortest 8-connected path from the ``start`` to the ``end`` set."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    if not np.any(start) or not np.any(end):
        return np.zeros(len(pix), bool)
    lo = pix.min(axis=0) - 1
    shape = tuple(pix.max(axis=0) - lo + 2)
    grid = np.full(shape, -1, dtype=np.int64)
    grid[pix[:, 0] - lo[0], pix[:, 1] - lo[1]] = np.arange(len(pix))
    row_parts, col_parts, wt_parts = [], [], []
    for du in (-1, 0, 1):
        for dv in (-1, 0, 1):
            if du == 0 and dv == 0:
                continue
            j = grid[pix[:, 0] - lo[0] + du, pix[:, 1] - lo[1] + dv]
            ok = j >= 0
            row_parts.append(np.flatnonzero(ok))
            col_parts.append(j[ok])
            wt_parts.append(np.full(int(ok.sum()), np.hypot(du, dv)))
    rows = np.concatenate(row_parts)
    cols = np.concatenate(col_parts)
    wts = np.concatenate(wt_parts)
    graph = coo_matrix((wts, (rows, cols)), shape=(len(pix), len(pix))).tocsr()
    d_a = dijkstra(graph, indices=np.flatnonzero(start), min_only=True)
    d_b = dijkstra(graph, indices=np.flatnonzero(end), min_only=True)
    total = d_a + d_b
    best = np.min(total)
    if not np.isfinite(best):
        return np.zeros(len(pix), bool)
    return total <= best + 1.5


def perceive(
    image: np.ndarray,
    previous: Perception | None = None,
    camera: OverheadCamera | None = None,
    params: PerceptionParams | None = None,
) -> Perception:
    """One perception step of the hose-transport rig (thesis Algorithm 4.1, eq. 4.2).

    Parameters
    ----------
    image : ndarray, shape (h, w, 3), uint8
        RGB frame ``X_k``.
    previous : Perception, optional
        The step ``k − 1``; its boxes centre the ROIs and keep the robots' identities. Without it
        (or for a robot it lost) the whole frame is searched and identities are given by the
        transport direction: the leader is the most advanced robot on the floor.
    camera : OverheadCamera, optional
        Gives the robot's expected size in pixels, the transport direction and the floor
        homography. Defaults to ``OverheadCamera()``.
    params : PerceptionParams, optional

    Returns
    -------
    Perception

    Notes
    -----
    Algorithm 4.1 step by step: (1) a ROI per robot, the previous box grown by
    ``roi_margin``; (2) SF image of the ROI (eq. 4.1, :func:`specular_free`), its B channel
    thresholded between the ROI's background and its highest values, grown by hue (B above R
    and G by more than the noise) over the box's less lit sides, the region closest to the
    previous box kept, its centroid ``p_i``; (3) dark pixels of the original frame (darker than
    their local background, Otsu on the relative darkness), robot regions removed, connected
    components labelled, small ones and those not touching two robot regions dropped (pieces cut
    off beside one robot rejoin its segment), the rest skeletonised (skimage), short forks into
    the hose's shadow pruned to their darkest branch. Labelling before thinning gives the same
    components as the thesis's order (thinning keeps connectivity) and thins only the
    components kept.

    The thesis's Algorithm 4.1 thresholds the SF-B channel alone; under an overhead lamp a
    box's sides read about half its roof's SF-B, and a threshold at a fraction of the roof's
    level loses the darkest side, moving the centroid off the box centre's projection by up to
    3 px (a curvature error up to 0.03). Growing by hue keeps the thesis's intent (the blue
    regions are the robots) and finds the whole, centrally symmetric silhouette.

    Eq. 4.2 is computed on the skeleton pixels and the centroids in the image, and on the floor:
    skeleton pixels through the homography of the plane at the hose's radius, centroids through
    that of the plane at half the robot's height (the silhouette of a box is centrally symmetric
    about its centre's projection), skeleton points within ``floor_exclusion_m`` of a robot left
    out (the hose climbs onto the caster there).
    """
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise InputError(
            f"image: expected an (h, w, 3) uint8 RGB image, got {arr.shape} {arr.dtype}"
        )
    if previous is not None and not isinstance(previous, Perception):
        raise InputError(f"previous: expected a Perception or None, got {type(previous).__name__}")
    cam = camera or default_config(OverheadCamera)
    if arr.shape[:2] != (cam.height, cam.width):
        raise InputError(
            f"image: expected {cam.height}×{cam.width} pixels for this camera, got {arr.shape[:2]}"
        )
    par = params or default_config(PerceptionParams)
    side, area_px = cam.expected_robot_size_px()
    boxes, cents, contours = _find_robots(arr, previous, cam, par, side, area_px)
    px_per_m = cam.focal_px / float(cam.depth(np.array([[*cam.target_xy, 0.0]]))[0])
    segments = _hose_segments(arr, contours, boxes, par, side, 1.5 * px_per_m)
    c_img = np.full(2, np.nan)
    c_floor = np.full(2, np.nan)
    g = default_config(HoseGeometry)
    for s, seg in enumerate(segments):
        if seg is None:
            continue
        p1, p2 = cents[s], cents[s + 1]
        c_img[s] = curvature(seg, p1, p2)
        f1, f2 = cam.image_to_floor(np.vstack([p1, p2]), z=par.robot_height_m / 2.0)
        pts = cam.image_to_floor(seg.astype(float), z=g.hose_diameter_m / 2.0)
        far = (np.linalg.norm(pts - f1, axis=1) > par.floor_exclusion_m) & (
            np.linalg.norm(pts - f2, axis=1) > par.floor_exclusion_m
        )
        if np.any(far):
            c_floor[s] = curvature(pts[far], f1, f2)
        else:
            c_floor[s] = curvature(pts, f1, f2)
    return Perception(boxes, cents, segments, c_img, c_floor)


def true_curvature(
    state: HoseState, camera: OverheadCamera | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 4.2 from the true state: what a perfect perception would measure.

    Returns
    -------
    image : ndarray, shape (2,)
        In the image: the hose centre line (nodes at their rendered heights, 8 points per
        segment) projected, the points hidden inside a robot's silhouette left out, against the
        projections of the robot boxes' centres (z = height / 2).
    floor : ndarray, shape (2,)
        On the floor: the hose nodes of each segment against the robots' (x, y).
    """
    cam = camera or OverheadCamera()
    g = state.geometry
    hose = np.asarray(state.hose, dtype=float)
    robots = np.asarray(state.robots, dtype=float)
    att = g.attach_nodes
    z = hose_heights(state)
    t = np.linspace(0.0, 1.0, 8, endpoint=False)
    dense = hose[:-1, None, :] * (1 - t)[None, :, None] + hose[1:, None, :] * t[None, :, None]
    dz = z[:-1, None] * (1 - t)[None, :] + z[1:, None] * t[None, :]
    dense = np.concatenate([dense.reshape(-1, 2), hose[-1:]])
    dz = np.concatenate([dz.reshape(-1), z[-1:]])
    node_of = np.concatenate([np.repeat(np.arange(len(hose) - 1), len(t)), [len(hose) - 1]])
    uv = cam.project(np.column_stack([dense, dz]))
    hidden = np.zeros(len(uv), bool)
    for box in robot_corners(robots, g):
        hull = cv2.convexHull(cam.project(box).astype(np.float32))[:, 0, :].astype(float)
        hidden |= _inside_convex(uv, hull)
    p_img = cam.project(np.column_stack([robots[:, :2], np.full(3, g.robot_height_m / 2.0)]))
    c_img = np.full(2, np.nan)
    c_floor = np.full(2, np.nan)
    for s in range(2):
        sel = (node_of >= att[s]) & (node_of < att[s + 1]) & ~hidden
        if np.any(sel):
            c_img[s] = curvature(uv[sel], p_img[s], p_img[s + 1])
        c_floor[s] = curvature(hose[att[s] : att[s + 1] + 1], robots[s, :2], robots[s + 1, :2])
    return c_img, c_floor


def _inside_convex(points: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """Which points (n, 2) lie inside or on a convex polygon (k, 2), either orientation."""
    edge = np.roll(hull, -1, axis=0) - hull
    rel = points[:, None, :] - hull[None, :, :]
    cross = edge[None, :, 0] * rel[:, :, 1] - edge[None, :, 1] * rel[:, :, 0]
    return np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)
