"""Floor calibration of the global camera from 4 clicked corners (thesis C.4.3, 4.3.1, 4.3.3).

C.4.3: "A GUI provided access to the configuration of a image acquisition device which provided
global perception." The perception of chapter 4 (:func:`cinav.hose.perception.perceive`) needs a
camera model: the homographies of the floor and of the planes at the hose's and the robots'
heights (eq. 4.2 on the floor, the robots' distance ``d_r``), the expected robot size in pixels.
The operator clicks the 4 corners of a rectangle of known size on the floor; the homography
floor → image they give, with the focal length (known or assumed) and the principal point at
the image centre, fixes the camera's pose (Zhang's decomposition ``H ~ K [r1 r2 t]``), and
:class:`CalibratedCamera` is the default :class:`~cinav.hose.camera.OverheadCamera` with that
pose: every plane's homography follows from it, not just the floor's.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cinav.errors import InputError
from cinav.hose.camera import OverheadCamera

__all__ = ["CalibratedCamera", "calibrate_floor"]


@dataclass(frozen=True)
class CalibratedCamera(OverheadCamera):
    """An :class:`~cinav.hose.camera.OverheadCamera` with a pose found by calibration.

    Attributes
    ----------
    rotation_rows : tuple of 3 tuples of 3 floats
        World → camera rotation (rows: the camera's right, down and forward axes in the world).
    centre_m : tuple of 3 floats
        Optical centre in the world (m).

    Notes
    -----
    ``tilt_deg``, ``stand_height_m`` and ``target_xy`` are derived from the pose (the optical
    axis' depression angle, the centre's height, and the floor point the axis meets), so that
    the base class's size rules (``expected_robot_size_px`` at ``target_xy``) still hold.
    """

    rotation_rows: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0),) * 3
    centre_m: tuple[float, float, float] = (0.0, 0.0, 1.0)

    @property
    def rotation(self) -> np.ndarray:
        return np.array(self.rotation_rows, dtype=float)

    @property
    def centre(self) -> np.ndarray:
        return np.array(self.centre_m, dtype=float)


def _points(value: object, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected 4 points (x, y), got {value!r}") from None
    if arr.shape != (4, 2) or not np.isfinite(arr).all():
        raise InputError(f"{name}: expected 4 finite points (x, y), got shape {arr.shape}")
    return arr


def _convex(quad: np.ndarray) -> bool:
    """Whether the 4 points, in order, are the corners of a convex quadrilateral."""
    d = np.roll(quad, -1, axis=0) - quad
    cross = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    return bool(np.all(cross > 1e-9) or np.all(cross < -1e-9))


def calibrate_floor(
    image_points: object,
    floor_points: object,
    *,
    width: int = 640,
    height: int = 480,
    focal_px: float = 420.0,
) -> CalibratedCamera:
    """The camera whose floor homography maps ``floor_points`` onto ``image_points``.

    Parameters
    ----------
    image_points : array_like, shape (4, 2)
        The clicked corners ``(u, v)`` in pixels, in the order of ``floor_points``.
    floor_points : array_like, shape (4, 2)
        The same corners on the floor ``(x, y)`` in metres (a rectangle of known size, e.g.
        the task area's corners marked on the floor).
    width, height : int
        Image size (px).
    focal_px : float
        Focal length (px): the default camera's, or the real camera's from its data sheet.

    Returns
    -------
    CalibratedCamera

    Raises
    ------
    InputError
        When either set of points is not a convex quadrilateral, or the corners lie behind the
        camera.

    Examples
    --------
    >>> from cinav.hose.camera import OverheadCamera
    >>> floor = np.array([[-1.0, -0.5], [2.0, -0.5], [2.0, 0.5], [-1.0, 0.5]])
    >>> cam = calibrate_floor(OverheadCamera().floor_to_image(floor), floor)
    >>> bool(np.allclose(cam.floor_homography(), OverheadCamera().floor_homography(), atol=1e-6))
    True
    """
    img = _points(image_points, "image_points")
    flo = _points(floor_points, "floor_points")
    for name, quad in (("image_points", img), ("floor_points", flo)):
        if not _convex(quad):
            raise InputError(
                f"{name}: the 4 corners must be given in order round a convex quadrilateral"
            )
    if focal_px <= 0:
        raise InputError(f"focal_px: expected a focal length > 0, got {focal_px}")
    h = cv2.getPerspectiveTransform(flo.astype(np.float32), img.astype(np.float32))
    k = np.array([[focal_px, 0, (width - 1) / 2.0], [0, focal_px, (height - 1) / 2.0], [0, 0, 1]])
    b = np.linalg.solve(k, h)
    lam = 2.0 / (np.linalg.norm(b[:, 0]) + np.linalg.norm(b[:, 1]))
    if b[2, 2] * lam < 0:  # the floor origin must lie in front of the camera
        lam = -lam
    r1, r2, t = lam * b[:, 0], lam * b[:, 1], lam * b[:, 2]
    u, _, vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    r = u @ vt
    if np.linalg.det(r) < 0:
        r = -r
    centre = -r.T @ t
    forward = r[2]
    if centre[2] <= 0 or forward[2] >= 0:
        raise InputError("image_points: these corners put the camera below the floor")
    s = -centre[2] / forward[2]
    target = centre[:2] + s * forward[:2]
    tilt = float(np.degrees(np.arcsin(np.clip(-forward[2], -1.0, 1.0))))
    cam = CalibratedCamera(
        width=int(width),
        height=int(height),
        focal_px=float(focal_px),
        stand_height_m=float(centre[2]),
        tilt_deg=min(90.0, max(5.0, tilt)),
        target_xy=(float(target[0]), float(target[1])),
        rotation_rows=tuple((float(a), float(b), float(c)) for a, b, c in r),
        centre_m=(float(centre[0]), float(centre[1]), float(centre[2])),
    )
    if np.any(cam.depth(np.column_stack([flo, np.zeros(4)])) <= 0):
        raise InputError("image_points: these corners lie behind the camera")
    return cam
