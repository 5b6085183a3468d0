"""The overhead camera of the hose-transport rig and its default renderer (thesis 4.3.1, 4.3.2).

"One camera was placed in a 2.5 meters high mobile stand, facing down in an angle of around
60° and capturing about 2-3 meters of the floor in front of it" (4.3.1). The thesis does not say
from which direction the 60° is measured; we read "facing down in an angle of around 60°" as the
*depression* angle, measured down from the horizontal (a camera tilted 60° from the vertical,
30° below the horizontal, would sit 4.3 m from the area it sees, and the robots, 15 cm long,
would be a dozen pixels wide). The stand stands beside the transport line, looking across it
(towards +y), so that the transport direction (+x) runs along the image's horizontal, the goal
on the right; the optical axis meets the floor at the centre of the task area.

The renderer draws what the perception of 4.3.2 assumes: a bright floor "close to the white
color" with "the yellowish color of the floor's tiles" (C.4.3), "white, uniform illumination,
which may produce strong reflections" (a white specular highlight), blue robots (SR1 boxes of
15 × 14 × 10 cm, table C.4, with the cabinet caster on the roof, C.4.3), the dark 1 cm hose lying
on the floor and climbing onto the robots' roofs where it is attached, soft shadows and sensor
noise. It uses numpy and OpenCV only; the floor (tiles, highlight) depends on the camera alone
and is computed once per camera and kept.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol, TypeVar

import cv2
import numpy as np
from numpy.typing import ArrayLike

from cinav._checks import check_int, check_random_state, check_real
from cinav.config import Config
from cinav.errors import ConfigError, InputError
from cinav.hose.state import HoseGeometry, HoseState

_C = TypeVar("_C")

__all__ = [
    "OverheadCamera",
    "RenderParams",
    "drawable_state",
    "hose_heights",
    "render",
    "render_overlay",
    "robot_corners",
]


@dataclass(frozen=True)
class OverheadCamera(Config):
    """A pinhole camera on a stand, looking down across the transport line (thesis 4.3.1).

    Attributes
    ----------
    width, height : int
        Image size in pixels (640 × 480, a USB camera of the time).
    focal_px : float
        Focal length in pixels (square pixels, principal point at the image centre). 420 px is a
        horizontal field of view of 75°: the floor x ∈ [-1.2, 2.1] m, y ∈ [-0.6, 0.6] m of the
        task area fits with at least 40 px of margin.
    stand_height_m : float
        Height of the optical centre above the floor (2.5 m, 4.3.1 and 4.2.1).
    tilt_deg : float
        Depression angle of the optical axis below the horizontal ("facing down in an angle of
        around 60°", 4.3.1; see the module docstring for this reading).
    target_xy : tuple of float
        Floor point (m) the optical axis meets; the stand is placed behind it along -y.

    Notes
    -----
    World frame of :mod:`cinav.hose.state` (x forward, y left, z up). Camera frame: x right,
    y down, z along the optical axis; image u to the right (along +x of the world), v down.
    """

    width: int = 640
    height: int = 480
    focal_px: float = 420.0
    stand_height_m: float = 2.5
    tilt_deg: float = 60.0
    target_xy: tuple[float, float] = (0.45, 0.0)

    def __post_init__(self) -> None:
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ConfigError(
                f"width, height: expected positive sizes, got {self.width}×{self.height}"
            )
        if not self.focal_px > 0:
            raise ConfigError(f"focal_px: expected a positive focal length, got {self.focal_px}")
        if not self.stand_height_m > 0:
            raise ConfigError(f"stand_height_m: expected > 0, got {self.stand_height_m}")
        if not 5.0 <= self.tilt_deg <= 90.0:
            raise ConfigError(
                f"tilt_deg: expected a depression angle in [5, 90]°, got {self.tilt_deg}"
            )

    # -- geometry ---------------------------------------------------------------------------
    # K, R and the centre are fixed for a (frozen) camera; the renderer and the perception ask
    # for them dozens of times a frame, so they are computed once per camera (_camera_geometry)
    # and the properties hand out copies.
    @property
    def intrinsics(self) -> np.ndarray:
        """The 3 × 3 matrix K."""
        return _camera_geometry(self)[0].copy()

    @property
    def rotation(self) -> np.ndarray:
        """World → camera rotation R (rows: the camera's right, down and forward axes)."""
        return _camera_geometry(self)[1].copy()

    @property
    def centre(self) -> np.ndarray:
        """Optical centre in the world (m)."""
        return _camera_geometry(self)[2].copy()

    def depth(self, points_world: np.ndarray) -> np.ndarray:
        """Distance of points (n, 3) along the optical axis (m)."""
        pts = _points(points_world, 3, "points_world")
        _, rot, centre = _camera_geometry(self)
        return (pts - centre) @ rot[2]

    def project(self, points_world: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of world points.

        Parameters
        ----------
        points_world : ndarray, shape (n, 3)
            Points in metres; they must lie in front of the camera.

        Returns
        -------
        ndarray, shape (n, 2)
        """
        pts = _points(points_world, 3, "points_world")
        k, rot, centre = _camera_geometry(self)
        cam = (pts - centre) @ rot.T
        if np.any(cam[:, 2] <= 1e-9):
            raise InputError("points_world: some points lie behind the camera")
        u = k[0, 0] * cam[:, 0] / cam[:, 2] + k[0, 2]
        v = k[1, 1] * cam[:, 1] / cam[:, 2] + k[1, 2]
        return np.column_stack([u, v])

    def plane_homography(self, z: float = 0.0) -> np.ndarray:
        """Homography from the image to the horizontal plane at height ``z`` (m).

        Returns the 3 × 3 matrix ``H`` with ``(x, y, 1) ~ H (u, v, 1)``, normalised to
        ``H[2, 2] = 1``.
        """
        return _plane_homography(self, float(z)).copy()

    def floor_homography(self) -> np.ndarray:
        """Homography image → floor (z = 0); see :meth:`plane_homography`."""
        return self.plane_homography(0.0)

    def image_to_floor(self, uv: np.ndarray, z: float = 0.0) -> np.ndarray:
        """Floor (or plane ``z``) coordinates (n, 2) of pixels (n, 2) through the homography."""
        pts = _points(uv, 2, "uv")
        h = _plane_homography(self, float(z))
        xyw = np.column_stack([pts, np.ones(len(pts))]) @ h.T
        return xyw[:, :2] / xyw[:, 2:3]

    def floor_to_image(self, xy: np.ndarray, z: float = 0.0) -> np.ndarray:
        """Pixels (n, 2) of floor (or plane ``z``) points (n, 2)."""
        pts = _points(xy, 2, "xy")
        return self.project(np.column_stack([pts, np.full(len(pts), float(z))]))

    def expected_robot_size_px(self, geometry: HoseGeometry | None = None) -> tuple[float, float]:
        """Side (px) and silhouette area (px²) of a robot at the centre of the task area.

        The scale on which the perception's size rules are set (its thresholds are relative to
        it, never absolute pixel counts).
        """
        return _robot_size_px(self, geometry or default_config(HoseGeometry))


@functools.cache
def default_config(cls: type[_C]) -> _C:
    """The default instance of a frozen config class, built once.

    The configs check every field on construction (a few hundred µs); the renderer and the
    perception took a fresh default one per frame when none was given.
    """
    return cls()


@functools.lru_cache(maxsize=32)
def _camera_geometry(cam: OverheadCamera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K, R and the optical centre of ``cam`` (read-only arrays, computed once per camera)."""
    k = np.array(
        [
            [cam.focal_px, 0.0, (cam.width - 1) / 2.0],
            [0.0, cam.focal_px, (cam.height - 1) / 2.0],
            [0.0, 0.0, 1.0],
        ]
    )
    t = np.deg2rad(cam.tilt_deg)
    forward = np.array([0.0, np.cos(t), -np.sin(t)])
    right = np.array([1.0, 0.0, 0.0])
    down = np.cross(forward, right)
    rot = np.vstack([right, down, forward])
    back = cam.stand_height_m / np.tan(t)
    centre = np.array([cam.target_xy[0], cam.target_xy[1] - back, cam.stand_height_m])
    for a in (k, rot, centre):
        a.flags.writeable = False
    return k, rot, centre


@functools.lru_cache(maxsize=128)
def _plane_homography(cam: OverheadCamera, z: float) -> np.ndarray:
    k, r, centre = _camera_geometry(cam)
    t = -r @ centre
    floor_to_image = k @ np.column_stack([r[:, 0], r[:, 1], z * r[:, 2] + t])
    h = np.linalg.inv(floor_to_image)
    h = h / h[2, 2]
    h.flags.writeable = False
    return h


@functools.lru_cache(maxsize=32)
def _robot_size_px(cam: OverheadCamera, g: HoseGeometry) -> tuple[float, float]:
    corners = robot_corners(np.array([[*cam.target_xy, 0.0]]), g)[0]
    uv = cam.project(corners).astype(np.float32)
    area = float(cv2.contourArea(cv2.convexHull(uv)))
    return float(np.sqrt(area)), area


def _points(value: object, cols: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1 and arr.shape[0] == cols:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != cols:
        raise InputError(f"{name}: expected an (n, {cols}) array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected finite values")
    return arr


# -- the scene ---------------------------------------------------------------------------------
def robot_corners(robots: np.ndarray, geometry: HoseGeometry | None = None) -> np.ndarray:
    """The 8 corners (m) of each robot's box: shape (n, 8, 3); corners 0-3 on the floor.

    Corner order per level: front-left, front-right, rear-right, rear-left.
    """
    g = geometry or default_config(HoseGeometry)
    rob = np.asarray(robots, dtype=float).reshape(-1, 3)
    hl, hw = g.robot_length_m / 2.0, g.robot_width_m / 2.0
    local = np.array([[hl, hw], [hl, -hw], [-hl, -hw], [-hl, hw]])
    c, s = np.cos(rob[:, 2]), np.sin(rob[:, 2])
    x = rob[:, 0:1] + c[:, None] * local[:, 0] - s[:, None] * local[:, 1]
    y = rob[:, 1:2] + s[:, None] * local[:, 0] + c[:, None] * local[:, 1]
    out = np.empty((len(rob), 8, 3))
    out[:, :4, 0] = x
    out[:, 4:, 0] = x
    out[:, :4, 1] = y
    out[:, 4:, 1] = y
    out[:, :4, 2] = 0.0
    out[:, 4:, 2] = g.robot_height_m
    return out


#: Height of the hose where it rests on the caster, above the roof (m).
CASTER_HEIGHT_M = 0.012


def hose_heights(state: HoseState, drape_m: float = 0.05) -> np.ndarray:
    """Height (m) of every hose node's centre line: on the floor, climbing onto the casters.

    The physics is planar; the renderer lifts the hose where it is attached: at an attachment
    node it rests on the caster (roof + ``CASTER_HEIGHT_M``); it stays on the roof while above
    the robot's footprint (within half a robot length of the robot's centre) and comes down to
    the floor over ``drape_m`` beyond it.
    """
    g = state.geometry
    hose = np.asarray(state.hose, dtype=float)
    r = g.hose_diameter_m / 2.0
    top = g.robot_height_m + CASTER_HEIGHT_M + r
    d = np.linalg.norm(hose[:, None, :] - np.asarray(state.robots)[None, :, :2], axis=2).min(axis=1)
    over = np.clip((d - g.robot_length_m / 2.0) / drape_m, 0.0, 1.0)
    return r + (top - r) * (1.0 - over) ** 2


@dataclass(frozen=True)
class RenderParams(Config):
    """Appearance of the rendered scene (RGB colours 0-255).

    The defaults follow 4.3.2's assumptions: a bright, slightly yellow floor of 30 cm tiles with
    faint grout, a white specular highlight reflecting a ceiling lamp, saturated blue robots, a
    dark grey hose, soft shadows, Gaussian sensor noise of ``noise_sigma`` grey levels.

    The noise is read from a bank of Gaussian noise drawn once from ``noise_seed`` (one frame
    plus 64 pixels each way); each frame takes it at an offset drawn from the ``rng`` given to
    :func:`render` (4096 different noise fields; drawing 0.9 million normals per frame would
    cost more than the rest of the frame).

    Attributes
    ----------
    floor_rgb : (int, int, int)
        Colour of the floor tiles.
    tile_m : float
        Side of a floor tile (m).
    grout_m : float
        Width of the grout lines between tiles (m).
    grout_darkening : float
        Fraction by which the grout darkens the floor.
    tile_jitter : float
        Relative brightness variation from tile to tile.
    lamp_xyz : (float, float, float)
        Position of the ceiling lamp (m): the highlight and the shadows' direction.
    highlight_sigma_m : float
        Spread of the lamp's specular highlight on the floor (m).
    highlight_strength : float
        Strength of the highlight (fraction of the way to white at its peak).
    robot_top_rgb : (int, int, int)
        Colour of a robot's lit roof.
    robot_side_shade : (float, float)
        Brightness of a robot's two pairs of opposite side faces, relative to its roof.
    caster_rgb : (int, int, int)
        Colour of the caster the hose climbs onto.
    hose_rgb : (int, int, int)
        Colour of the hose.
    shadow_strength : float
        Darkening of the floor in the robots' and the hose's shadows, in [0, 1).
    shadow_blur_m : float
        Softness of the shadows' edges (m).
    noise_sigma : float
        Standard deviation of the sensor noise (grey levels).
    noise_seed : int
        Seed of the noise bank.
    """

    floor_rgb: tuple[int, int, int] = (232, 222, 186)
    tile_m: float = 0.30
    grout_m: float = 0.004
    grout_darkening: float = 0.08
    tile_jitter: float = 0.025
    lamp_xyz: tuple[float, float, float] = (0.6, 1.8, 3.2)
    highlight_sigma_m: float = 0.30
    highlight_strength: float = 0.9
    robot_top_rgb: tuple[int, int, int] = (38, 72, 190)
    robot_side_shade: tuple[float, float] = (0.82, 0.7)
    caster_rgb: tuple[int, int, int] = (150, 150, 150)
    hose_rgb: tuple[int, int, int] = (32, 32, 36)
    shadow_strength: float = 0.35
    shadow_blur_m: float = 0.03
    noise_sigma: float = 2.5
    noise_seed: int = 7

    def __post_init__(self) -> None:
        if not self.tile_m > 0 or not 0 <= self.grout_m < self.tile_m:
            raise ConfigError("tile_m, grout_m: expected tile_m > 0 and 0 <= grout_m < tile_m")
        if self.noise_sigma < 0:
            raise ConfigError(f"noise_sigma: expected >= 0, got {self.noise_sigma}")
        if not 0 <= self.shadow_strength < 1:
            raise ConfigError(f"shadow_strength: expected [0, 1), got {self.shadow_strength}")
        for name in ("floor_rgb", "robot_top_rgb", "caster_rgb", "hose_rgb"):
            value = getattr(self, name)
            if (
                not isinstance(value, (tuple, list))
                or len(value) != 3
                or not all(check_int(f"{name}[{i}]", v) <= 255 for i, v in enumerate(value))
            ):
                raise ConfigError(f"{name}: expected an RGB triple of 0-255 ints, got {value!r}")
            object.__setattr__(self, name, tuple(value))
        for name, n in (("lamp_xyz", 3), ("robot_side_shade", 2)):
            value = getattr(self, name)
            if not isinstance(value, (tuple, list)) or len(value) != n:
                raise ConfigError(f"{name}: expected {n} numbers, got {value!r}")
            for i, v in enumerate(value):
                check_real(f"{name}[{i}]", v, low=-np.inf)
            object.__setattr__(self, name, tuple(value))
        for name in ("grout_darkening", "tile_jitter", "highlight_sigma_m", "highlight_strength",
                     "shadow_blur_m"):  # fmt: skip
            check_real(name, getattr(self, name))
        check_int("noise_seed", self.noise_seed)


_NOISE_PAD = 64


@functools.lru_cache(maxsize=8)
def _background(camera: OverheadCamera, params: RenderParams) -> tuple[np.ndarray, ...]:
    """The floor image (tiles and highlight) and the noise bank of one camera (cached)."""
    hgt, wid = camera.height, camera.width
    uu, vv = np.meshgrid(np.arange(wid, dtype=float), np.arange(hgt, dtype=float))
    xy = camera.image_to_floor(np.column_stack([uu.ravel(), vv.ravel()]))
    x, y = xy[:, 0].reshape(hgt, wid), xy[:, 1].reshape(hgt, wid)
    tile = params.tile_m
    ix, iy = np.floor(x / tile), np.floor(y / tile)
    fx, fy = x - ix * tile, y - iy * tile
    # Grout: a band of grout_m around each tile, antialiased by the pixel's floor footprint.
    edge = np.minimum(np.minimum(fx, tile - fx), np.minimum(fy, tile - fy))
    pix = np.hypot(np.gradient(x, axis=1), np.gradient(y, axis=0)) + 1e-9
    grout = np.clip((params.grout_m / 2.0 - edge) / pix + 0.5, 0.0, 1.0)
    hashed = np.sin(ix * 12.9898 + iy * 78.233) * 43758.5453
    jitter = (hashed - np.floor(hashed) - 0.5) * 2.0 * params.tile_jitter
    shade = (1.0 + jitter) * (1.0 - params.grout_darkening * grout)
    # Specular highlight: the lamp's mirror image below the floor, seen from the camera.
    lamp = np.asarray(params.lamp_xyz, dtype=float)
    cam = camera.centre
    mirror = np.array([lamp[0], lamp[1], -lamp[2]])
    s = cam[2] / (cam[2] - mirror[2])
    spot = cam[:2] + s * (mirror[:2] - cam[:2])
    d2 = (x - spot[0]) ** 2 + (y - spot[1]) ** 2
    spec = params.highlight_strength * np.exp(-d2 / (2.0 * params.highlight_sigma_m**2))
    # Diffuse fall-off of the light with the distance to the lamp's foot.
    foot = (x - lamp[0]) ** 2 + (y - lamp[1]) ** 2
    diffuse = 0.88 + 0.12 * np.exp(-foot / (2.0 * 1.5**2))
    base = np.asarray(params.floor_rgb, dtype=float)[None, None, :]
    floor = base * (shade * diffuse)[..., None]
    floor = floor * (1.0 - spec[..., None]) + 255.0 * spec[..., None]
    floor_u8 = np.clip(floor + 0.5, 0, 255).astype(np.uint8)
    rng = np.random.default_rng(params.noise_seed)
    noise = rng.normal(0.0, params.noise_sigma, (hgt + _NOISE_PAD, wid + _NOISE_PAD, 3))
    pos = np.clip(np.round(noise), 0, 255).astype(np.uint8)
    neg = np.clip(np.round(-noise), 0, 255).astype(np.uint8)
    for arr in (floor_u8, pos, neg):
        arr.setflags(write=False)
    return floor_u8, pos, neg


def drawable_state(state) -> tuple[np.ndarray, np.ndarray]:
    """``state``'s robots (3, 3) and hose (n ≥ 2, 2) as float arrays, checked finite.

    Shared by both renderers; raises :class:`InputError` naming what is wrong.
    """
    robots = np.asarray(state.robots, dtype=float)
    hose = np.asarray(state.hose, dtype=float)
    if robots.shape != (3, 3) or hose.ndim != 2 or hose.shape[1] != 2 or len(hose) < 2:
        raise InputError(
            f"state: expected robots (3, 3) and hose (n, 2), got {robots.shape} and {hose.shape}"
        )
    if not (np.all(np.isfinite(robots)) and np.all(np.isfinite(hose))):
        raise InputError("state: robots and hose must be finite")
    return robots, hose


def render(
    state: HoseState,
    camera: OverheadCamera | None = None,
    *,
    rng: object = None,
    params: RenderParams | None = None,
) -> np.ndarray:
    """Render the overhead camera's view of a hose state (thesis 4.3.1, figure 4.2).

    Parameters
    ----------
    state : HoseState
        Robots and hose to draw.
    camera : OverheadCamera, optional
        Defaults to ``OverheadCamera()``.
    rng : None, int or numpy.random.Generator
        Draws the sensor noise (the offset into a fixed noise bank); same seed, same image.
    params : RenderParams, optional
        Colours, floor, highlight, shadows, noise.

    Returns
    -------
    ndarray, shape (height, width, 3), uint8
        RGB image.

    Notes
    -----
    Painter's algorithm: floor, blurred shadows (robot footprints and the hose), then the hose
    pieces and the robots from the farthest to the nearest (a robot's raised hose pieces, the
    ones on its caster, after the robot). Robots are boxes: roof and the sides facing the camera,
    the caster as a grey disc on the roof. The hose is drawn node to node with a thickness equal
    to its projected diameter (at least one pixel, antialiased).
    """
    cam = camera or default_config(OverheadCamera)
    par = params or default_config(RenderParams)
    gen = check_random_state(rng)
    robots, hose = drawable_state(state)
    g = state.geometry
    floor, pos, neg = _background(cam, par)
    img = floor.copy()
    hgt, wid = cam.height, cam.width

    corners = robot_corners(robots, g)
    # Shadows: robot footprints (slightly enlarged) and the hose, blurred, darkening the floor.
    foot = corners[:, :4, :].copy()
    foot[:, :, :2] = robots[:, None, :2] + 1.15 * (foot[:, :, :2] - robots[:, None, :2])
    foot_uv = cam.project(foot.reshape(-1, 3)).reshape(3, 4, 2)
    z = hose_heights(state)
    hose_uv = cam.project(np.column_stack([hose, z]))
    shadow_uv = cam.floor_to_image(hose)
    lo = np.floor(np.minimum(foot_uv.reshape(-1, 2).min(0), shadow_uv.min(0))).astype(int) - 12
    hi = np.ceil(np.maximum(foot_uv.reshape(-1, 2).max(0), shadow_uv.max(0))).astype(int) + 12
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [wid, hgt])
    if np.all(hi > lo):
        sh = np.zeros((hi[1] - lo[1], hi[0] - lo[0]), np.float32)
        for quad in foot_uv:
            cv2.fillConvexPoly(sh, np.round((quad - lo) * 16).astype(np.int32), 1.0, cv2.LINE_AA, 4)
        # Pixels per metre at the task area's centre set the hose shadow's width and the blur.
        px_per_m = cam.focal_px / float(cam.depth(np.array([[*cam.target_xy, 0.0]]))[0])
        thick = max(1, round(px_per_m * g.hose_diameter_m))
        pts = np.round((shadow_uv - lo) * 16).astype(np.int32)
        cv2.polylines(sh, [pts], False, 0.5, thick, cv2.LINE_AA, 4)
        blur_px = px_per_m * par.shadow_blur_m
        sh = cv2.GaussianBlur(sh, (0, 0), max(0.5, blur_px))
        roi = img[lo[1] : hi[1], lo[0] : hi[0]]
        att = 1.0 - par.shadow_strength * np.clip(sh, 0.0, 1.0)
        roi[:] = np.clip(roi * att[..., None] + 0.5, 0, 255).astype(np.uint8)

    # Items for the painter's algorithm: (depth, kind, index).
    depth_nodes = cam.depth(np.column_stack([hose, z]))
    seg_depth = 0.5 * (depth_nodes[:-1] + depth_nodes[1:])
    robot_depth = cam.depth(np.column_stack([robots[:, :2], np.full(3, g.robot_height_m / 2)]))
    raised = z > (g.hose_diameter_m / 2.0 + 1e-4)
    seg_raised = raised[:-1] | raised[1:]
    owner = np.argmin(
        np.linalg.norm(
            0.5 * (hose[:-1, None, :] + hose[1:, None, :]) - robots[None, :, :2], axis=2
        ),
        axis=1,
    )
    # A raised piece is drawn just after the robot it climbs on.
    key = np.where(seg_raised, robot_depth[owner] - 1e-6, seg_depth)
    items = [(float(d), 1, i) for i, d in enumerate(key)]
    items += [(float(d), 0, i) for i, d in enumerate(robot_depth)]
    items.sort(key=lambda it: (-it[0], it[1]))
    hose_px = cam.focal_px * g.hose_diameter_m / seg_depth
    hose_col = tuple(int(c) for c in par.hose_rgb)
    shift = 4
    hose_fix = np.round(hose_uv * (1 << shift)).astype(np.int32)
    visible = _visible_faces(cam, corners)
    top = np.asarray(par.robot_top_rgb, dtype=float)
    for _, kind, i in items:
        if kind == 1:
            cv2.line(
                img,
                tuple(hose_fix[i]),
                tuple(hose_fix[i + 1]),
                hose_col,
                max(1, round(hose_px[i])),
                cv2.LINE_AA,
                shift,
            )
        else:
            _draw_robot(img, cam, corners[i], robots[i], visible[i], top, par, g, shift)

    if par.noise_sigma > 0:
        dy, dx = gen.integers(0, _NOISE_PAD, size=2)
        # cv2 reads the strided windows of the noise bank as they lie (no copies)
        img = cv2.add(img, pos[dy : dy + hgt, dx : dx + wid])
        img = cv2.subtract(img, neg[dy : dy + hgt, dx : dx + wid])
    return img


_FACES = (
    (4, 5, 6, 7),  # roof
    (0, 1, 5, 4),  # front (+x of the robot)
    (1, 2, 6, 5),  # right
    (2, 3, 7, 6),  # rear
    (3, 0, 4, 7),  # left
)


def _visible_faces(cam: OverheadCamera, corners: np.ndarray) -> list[list[int]]:
    cam_c = _camera_geometry(cam)[2]
    out = []
    for box in corners:
        centre = box.mean(axis=0)
        faces = []
        for k, f in enumerate(_FACES):
            fc = box[list(f)].mean(axis=0)
            if np.dot(fc - centre, cam_c - fc) > 0:
                faces.append(k)
        out.append(faces)
    return out


def _draw_robot(img, cam, box, robot, faces, top, par, g, shift) -> None:
    uv = np.round(cam.project(box) * (1 << shift)).astype(np.int32)
    for k in faces:
        if k == 0:
            col = top
        else:
            # Side faces: lit by the overhead light at a grazing angle; the ones facing the
            # camera straight darker than the others.
            col = top * par.robot_side_shade[0 if k in (1, 3) else 1]
        cv2.fillConvexPoly(
            img, uv[list(_FACES[k])], tuple(float(c) for c in col), cv2.LINE_AA, shift
        )
    # Caster bearing: a grey disc of 2.5 cm radius on the roof.
    ang = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    disc = np.column_stack(
        [
            robot[0] + 0.025 * np.cos(ang),
            robot[1] + 0.025 * np.sin(ang),
            np.full(16, g.robot_height_m + 0.002),
        ]
    )
    duv = np.round(cam.project(disc) * (1 << shift)).astype(np.int32)
    cv2.fillConvexPoly(img, duv, tuple(int(c) for c in par.caster_rgb), cv2.LINE_AA, shift)


class _Overlaid(Protocol):
    """What :func:`render_overlay` reads of a perception (``segments`` is optional)."""

    @property
    def boxes(self) -> ArrayLike: ...

    @property
    def curvature(self) -> ArrayLike: ...


def render_overlay(
    image: np.ndarray,
    perception: _Overlaid,
    state_labels: list[str] | None = None,
) -> np.ndarray:
    """Draw the thesis's overlays (figure 4.5) on a copy of ``image``.

    Robot boxes in green with their state text (``state_labels[i]``, e.g. ``"cruise"``) and the
    curvature ``c_i`` of the segment ahead of each follower, detected hose segments in red.

    Parameters
    ----------
    image : ndarray, shape (h, w, 3), uint8
        RGB frame.
    perception : cinav.hose.perception.Perception
        Any object with ``boxes`` (n, 4), ``segments`` (list of (m, 2) (u, v) or None) and
        ``curvature`` (n - 1,).
    state_labels : list of str, optional
        One label per robot.
    """
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise InputError(
            f"image: expected an (h, w, 3) uint8 RGB image, got {arr.shape} {arr.dtype}"
        )
    out = arr.copy()
    h, w = out.shape[:2]
    for seg in getattr(perception, "segments", []):
        if seg is None or len(seg) == 0:
            continue
        s = np.asarray(seg, dtype=int)
        ok = (s[:, 0] >= 0) & (s[:, 0] < w) & (s[:, 1] >= 0) & (s[:, 1] < h)
        out[s[ok, 1], s[ok, 0]] = (255, 0, 0)
    boxes = np.asarray(perception.boxes, dtype=float)
    curv = np.asarray(perception.curvature, dtype=float)
    font = cv2.FONT_HERSHEY_SIMPLEX
    for i, b in enumerate(boxes):
        if not np.all(np.isfinite(b)):
            continue
        p0 = (int(b[0]), int(b[1]))
        p1 = (int(np.ceil(b[2])), int(np.ceil(b[3])))
        cv2.rectangle(out, p0, p1, (0, 200, 0), 1, cv2.LINE_AA)
        lines = [f"R{i + 1}"]
        if state_labels is not None and i < len(state_labels) and state_labels[i]:
            lines[0] += f" {state_labels[i]}"
        if i >= 1 and i - 1 < len(curv) and np.isfinite(curv[i - 1]):
            lines.append(f"c{i}={curv[i - 1]:.2f}")
        for k, text in enumerate(lines):
            org = (p0[0], max(10, p0[1] - 4 - 12 * (len(lines) - 1 - k)))
            cv2.putText(out, text, org, font, 0.38, (0, 0, 0), 2, cv2.LINE_AA)
            cv2.putText(out, text, org, font, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
    return out
