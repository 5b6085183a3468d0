"""Joint navigation walks: the robot of C.4.2 recording its three sensors at every frame.

C.4.2: "acquire a frame from the 3D camera and ask the robot for odometry data of the
position … and an image from the on-board optical camera". The thesis recorded its optical
walks (appendix D) and its ToF walks (appendix E) apart; a *nav walk* records both from one
drive through one geometry, the third floor of :func:`cinav.simulate.building.floor3`:

1. **Route.** A polyline of the floor plan (:data:`ROUTES`) that revisits places, so loops
   can close: ``loop`` (two laps of the laboratory), ``figure8`` (two loops of hall 1 that
   cross in its middle), ``out-and-back`` (from the lab down corridor 1, a turn on the spot,
   and back). Corners are rounded by circular arcs of ``corner_radius_m``; a reversal is a
   turn on the spot. A frame is taken after ``frame_spacing_m`` of travel or
   ``max_turn_deg`` of turn, whichever first (the capture rule of
   :class:`cinav.simulate.tof_walk.CaptureModel`).
2. **ToF.** The building's segments become the rectangles of the ToF ray caster
   (:func:`building_rects`: each vertical segment a rectangle of its reflectance, the
   glass specular, a floor and a ceiling over the plan), cast from the SR-3000 on its
   mount (:class:`cinav.tof.mount.Mount`) and measured by :func:`cinav.tof.camera.measure`:
   the same walls the optical renderer draws.
3. **Optical.** The EVI-D30 image from the same pose (:class:`cinav.simulate.render.Scene`).
4. **Odometry.** The true increments corrupted by :class:`~cinav.simulate.tof_walk.
   ToFOdometryModel`, by default the ``thesis`` profile's, calibrated on table 3.1.

Poses as in the ToF walks: ``true_poses``/``odometry`` (n, 3) x mm, y mm, θ deg in the start
frame; ``world_poses`` (n, 3) x m, y m, θ rad on the plan. One :class:`numpy.random.
SeedSequence` from the seed, spawned into odometry, ToF frames and optical noise.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cinav._checks import check_int, check_real
from cinav.config import Config
from cinav.errors import ConfigError
from cinav.geometry import to_start_frame
from cinav.simulate.rooms import Rect, cast
from cinav.simulate.tof_walk import ToFOdometryModel
from cinav.tof.camera import SR3000, measure, pixel_rays
from cinav.tof.mount import Mount
from cinav.tof.reliability import filter_points

__all__ = [
    "FLOORS",
    "ROUTES",
    "NavTravel",
    "NavWalkConfig",
    "building_rects",
    "route_poses",
    "route_vertices",
    "simulate_nav_travel",
    "simulate_nav_walk",
]

FLOORS = (3,)
"""Floors with nav-walk routes (the third floor of the building, walks 01–03)."""

# route → (plan vertices in metres, closed, default laps); floor 3 (see building.floor3)
_ROUTES: dict[str, tuple[tuple[tuple[float, float], ...], bool, int]] = {
    # the laboratory, x ∈ [0, 8], y ∈ [0, 7]: round the free middle between the desks
    "loop": (((4.0, 2.0), (6.5, 2.0), (6.5, 3.9), (1.5, 3.9), (1.5, 2.0)), True, 2),
    # hall 1, x ∈ [−12, 7.5], y ∈ [−23, −15.5]: west loop, cross the middle, east loop
    "figure8": (
        (
            (-2.0, -19.5),
            (-5.0, -18.0),
            (-8.0, -18.0),
            (-8.0, -21.0),
            (-5.0, -21.0),
            (-2.0, -19.5),
            (1.0, -18.0),
            (4.0, -18.0),
            (4.0, -21.0),
            (1.0, -21.0),
        ),
        True,
        1,
    ),
    # lab → door at x = 5 → corridor 1 → turn on the spot → back to the lab
    "out-and-back": (((3.0, 3.0), (5.0, 3.0), (5.0, -9.0), (5.0, 3.0), (3.0, 3.0)), False, 1),
}
ROUTES = tuple(_ROUTES)
"""Route names of :func:`simulate_nav_travel`."""

_GLASS_KINDS = ("glass",)


@dataclass(frozen=True)
class NavWalkConfig(Config):
    """Everything that defines a nav walk besides floor, route and seed.

    Attributes
    ----------
    frame_spacing_m : float
        Travel between frames (m); the ToF walks' 0.1163 m by default.
    max_turn_deg : float
        Turn between frames that triggers the next one (degrees; the thesis capture's 17°).
    corner_radius_m : float
        Radius of the arcs that round the route's corners (m).
    laps : int
        Laps of a closed route; 0 takes the route's own (two for ``loop``, one for
        ``figure8``).
    odometry : ToFOdometryModel
        The odometry's error model (default: the ``thesis`` profile's, table 3.1).
    mount : Mount
        The SR-3000's mount.
    camera : SR3000
        The ToF sensor model.
    building_seed : int
        Seed of the building's textures (:func:`cinav.simulate.building.floor3`).
    backend : str
        Ray casters: ``"auto"``, ``"numba"`` or ``"numpy"``.
    """

    frame_spacing_m: float = 0.1163
    max_turn_deg: float = 17.0
    corner_radius_m: float = 0.6
    laps: int = 0
    odometry: ToFOdometryModel = field(
        default_factory=lambda: ToFOdometryModel(turn_sd=0.199, slip_sd=0.149)
    )
    mount: Mount = field(default_factory=Mount)
    camera: SR3000 = field(default_factory=SR3000)
    building_seed: int = 0
    backend: str = "auto"

    def __post_init__(self) -> None:
        for name, high in (("frame_spacing_m", 5.0), ("max_turn_deg", 180.0)):
            if check_real(name, getattr(self, name), high=high) == 0.0:
                raise ConfigError(f"{name}: expected > 0, got {getattr(self, name)!r}")
        check_real("corner_radius_m", self.corner_radius_m, high=5.0)
        check_int("laps", self.laps)
        check_int("building_seed", self.building_seed)
        for name, cls in (("odometry", ToFOdometryModel), ("mount", Mount), ("camera", SR3000)):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(f"{name}: expected a {cls.__name__}, got {getattr(self, name)!r}")
        if self.backend not in ("auto", "numba", "numpy"):
            raise ConfigError(f"backend: expected auto, numba or numpy, got {self.backend!r}")


def route_vertices(route: str) -> tuple[np.ndarray, bool, int]:
    """A route's plan vertices (k, 2) in metres, whether it is closed, and its laps."""
    if route not in _ROUTES:
        raise ConfigError(f"route must be one of {', '.join(ROUTES)}, got {route!r}")
    v, closed, laps = _ROUTES[route]
    return np.array(v, dtype=np.float64), closed, laps


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _dense_route(v: np.ndarray, closed: bool, laps: int, radius: float) -> np.ndarray:
    """Dense robot poses (m, 4) x, y, θ (unwrapped), travel+turn 'progress' along the route.

    Straight pieces every 1 cm, arcs every 1 cm, turns on the spot every 0.5°.
    """
    pts = np.vstack([v] * laps + [v[:1]]) if closed else v
    out: list[tuple[float, float, float]] = []
    heading = math.atan2(pts[1, 1] - pts[0, 1], pts[1, 0] - pts[0, 0])
    pos = pts[0].copy()

    def line(a: np.ndarray, b: np.ndarray) -> None:
        n = max(int(np.ceil(np.linalg.norm(b - a) / 0.01)), 1)
        for k in range(n):
            p = a + (b - a) * (k / n)
            out.append((p[0], p[1], heading))

    for i in range(1, len(pts)):
        a, b = pos, pts[i]
        nxt = pts[i + 1] if i + 1 < len(pts) else (pts[1] if closed else None)
        if nxt is None:
            line(a, b)
            pos = b
            continue
        d1 = (b - pts[i - 1]) / np.linalg.norm(b - pts[i - 1])
        d2 = (nxt - b) / np.linalg.norm(nxt - b)
        phi = _wrap(math.atan2(d2[1], d2[0]) - math.atan2(d1[1], d1[0]))
        if abs(phi) < 1e-9:
            line(a, b)
            pos = b
            continue
        if abs(phi) > math.radians(170):  # a reversal: turn on the spot
            line(a, b)
            n = int(np.ceil(abs(phi) / math.radians(0.5)))
            for k in range(n):
                out.append((b[0], b[1], heading + phi * k / n))
            heading += phi
            pos = b
            continue
        t = radius * math.tan(abs(phi) / 2)
        t = min(t, 0.5 * np.linalg.norm(b - a), 0.5 * np.linalg.norm(nxt - b))
        r = t / math.tan(abs(phi) / 2)
        start = b - d1 * t
        line(a, start)
        left = np.array([-d1[1], d1[0]]) * math.copysign(1.0, phi)
        centre = start + left * r
        n = max(int(np.ceil(r * abs(phi) / 0.01)), 1)
        a0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
        for k in range(n):
            ang = a0 + phi * k / n
            out.append((centre[0] + r * math.cos(ang), centre[1] + r * math.sin(ang),
                        heading + phi * k / n))  # fmt: skip
        heading += phi
        pos = b + d2 * t
    if not closed:
        out.append((pos[0], pos[1], heading))
    dense = np.array(out)
    return dense


def _capture(dense: np.ndarray, spacing: float, max_turn: float) -> np.ndarray:
    """Indices of the dense poses where frames are taken (travel or turn since the last)."""
    step = np.linalg.norm(np.diff(dense[:, :2], axis=0), axis=1)
    turn = np.abs(np.diff(dense[:, 2]))
    s = np.concatenate([[0.0], np.cumsum(step)])
    a = np.concatenate([[0.0], np.cumsum(turn)])
    idx = [0]
    for i in range(1, len(dense)):
        j = idx[-1]
        if s[i] - s[j] >= spacing - 1e-9 or a[i] - a[j] >= max_turn - 1e-12:
            idx.append(i)
    return np.array(idx)


def route_poses(route: str, config: NavWalkConfig | None = None) -> np.ndarray:
    """World robot poses (n, 3) x m, y m, θ rad (accumulated) of a route's frames."""
    cfg = config or NavWalkConfig()
    v, closed, laps = route_vertices(route)
    dense = _dense_route(v, closed, cfg.laps or laps, cfg.corner_radius_m)
    return dense[_capture(dense, cfg.frame_spacing_m, math.radians(cfg.max_turn_deg))]


def building_rects(building) -> list[Rect]:
    """The ToF caster's rectangles of a :class:`~cinav.simulate.building.Building`.

    Each vertical segment becomes a rectangle from its lower to its upper edge (a sloping
    stair top is taken at its higher end) with the mean of its texture as its reflectivity
    (clipped to 0.05–0.95: emissive lamp and glass texels are not reflectances); ``glass``
    segments are specular. A floor and a ceiling cover the plan's bounds.
    """
    rects: list[Rect] = []
    for s in building.segments:
        z0, z1 = min(s.z0), max(s.z1)
        if z1 <= z0:
            continue
        ax, ay = s.a
        u = (s.b[0] - ax, s.b[1] - ay, 0.0)
        if s.kind in _GLASS_KINDS:
            refl, spec = 0.05, True
        else:
            img = building.textures[s.texture].image
            refl, spec = float(np.clip(np.mean(img) * s.brightness, 0.05, 0.95)), False
        rects.append(Rect((ax, ay, z0), u, (0.0, 0.0, z1 - z0), refl, spec))
    x0, y0, x1, y1 = building.bounds
    h = building.ceiling_height_m
    rects.append(Rect((x0, y0, 0.0), (x1 - x0, 0, 0), (0, y1 - y0, 0), 0.35))
    rects.append(Rect((x0, y0, h), (x1 - x0, 0, 0), (0, y1 - y0, 0), 0.7))
    return rects


@functools.lru_cache(maxsize=2)
def _floor_table(floor: int, seed: int) -> np.ndarray:
    from cinav.simulate.building import floor3
    from cinav.simulate.rooms import Room

    return Room("floor 3", 0.0, 0.0, 0.0, building_rects(floor3(seed)), []).table()


@dataclass
class NavTravel:
    """A simulated nav walk in memory: what :func:`cinav.datasets.nav_walk.write_nav_walk`
    takes (ToF stacks, optical images, poses), plus the world poses and the clouds."""

    floor: int
    route: str
    seed: int
    amplitudes: np.ndarray  # (n, 144, 176) uint16
    distances: np.ndarray  # (n, 144, 176) uint16 mm
    x: np.ndarray  # (n, 144, 176) int16 mm, raw camera frame
    y: np.ndarray
    z: np.ndarray
    images: np.ndarray  # (n, 242, 628) uint8
    odometry: np.ndarray  # (n, 3) mm, mm, deg, start frame
    true_poses: np.ndarray  # (n, 3) mm, mm, deg, start frame
    world_poses: np.ndarray  # (n, 3) m, m, rad, floor plan
    clouds_camera: list[np.ndarray]
    clouds_robot: list[np.ndarray]  # (k_i, 3) mm, robot frame
    config: NavWalkConfig

    def __len__(self) -> int:
        return len(self.odometry)

    def cloud(self, i: int) -> np.ndarray:
        """Frame ``i``'s filtered cloud in the robot frame (mm)."""
        return self.clouds_robot[i]

    def image(self, i: int) -> np.ndarray:
        """Frame ``i``'s EVI-D30 image (242, 628) uint8."""
        return self.images[i]


def _check_run(floor: int, route: str, seed: int, max_frames: int | None) -> None:
    if floor not in FLOORS:
        raise ConfigError(f"floor must be one of {FLOORS}, got {floor!r}")
    route_vertices(route)
    check_int("seed", seed)
    if max_frames is not None:
        check_int("max_frames", max_frames, low=1)


def simulate_nav_travel(
    floor: int = 3,
    route: str = "loop",
    seed: int = 0,
    max_frames: int | None = None,
    config: NavWalkConfig | None = None,
) -> NavTravel:
    """Drive a route of ``floor`` and record ToF frame, optical image and odometry per frame.

    Notes
    -----
    C.4.2's joint acquisition; the ToF part is appendix E's, the optical part appendix D's,
    the odometry error model table 3.1's (:class:`~cinav.simulate.tof_walk.ToFOdometryModel`).
    """
    from cinav.simulate.building import floor3
    from cinav.simulate.render import Scene
    from cinav.simulate.tof_walk import _odometry as tof_odometry

    cfg = config or NavWalkConfig()
    _check_run(floor, route, seed, max_frames)
    world = route_poses(route, cfg)
    ss_odo, ss_tof, ss_img = np.random.SeedSequence(seed).spawn(3)
    odo_world = tof_odometry(world, np.random.default_rng(ss_odo), cfg.odometry)
    if max_frames is not None:
        world, odo_world = world[:max_frames], odo_world[:max_frames]
    n = len(world)
    cam = cfg.camera
    rays = pixel_rays(cam.width, cam.height, cam.fov_deg)
    table = _floor_table(floor, cfg.building_seed)
    scene = Scene(floor3(cfg.building_seed))
    shape = (n, cam.height, cam.width)
    amp, dist = np.empty(shape, np.uint16), np.empty(shape, np.uint16)
    xs, ys, zs = (np.empty(shape, np.int16) for _ in range(3))
    images = np.empty((n, scene.camera.height, scene.camera.width), np.uint8)
    img_seeds = np.random.default_rng(ss_img).integers(0, 2**62, n)
    cc, cr = [], []
    for i, child in enumerate(ss_tof.spawn(n)):
        R, t = cfg.mount.camera_pose(world[i])
        hit = cast(t, rays @ R.T, table, backend=cfg.backend)
        f = measure(
            hit.range, hit.cos, hit.reflectivity, np.random.default_rng(child),
            specular=hit.specular, camera=cam, rays=rays,
        )  # fmt: skip
        amp[i], dist[i], xs[i], ys[i], zs[i] = f.amplitude, f.distance, f.x, f.y, f.z
        c, r = filter_points(f.amplitude, f.distance, f.x, f.y, f.z, mount=cfg.mount)
        cc.append(c)
        cr.append(r)
        scene.render(world[i], noise_seed=int(img_seeds[i]), backend=cfg.backend, out=images[i])
    return NavTravel(
        floor, route, seed, amp, dist, xs, ys, zs, images, to_start_frame(odo_world),
        to_start_frame(world), world, cc, cr, cfg,
    )  # fmt: skip


def simulate_nav_walk(
    out_dir: str | Path,
    floor: int = 3,
    route: str = "loop",
    seed: int = 0,
    max_frames: int | None = None,
    overwrite: bool = False,
    config: NavWalkConfig | None = None,
) -> Path:
    """Simulate a nav walk and write it (:mod:`cinav.datasets.nav_walk`); return the folder.

    The arguments and the output folder are checked before anything is simulated.
    """
    from cinav.datasets.nav_walk import check_nav_walk_target, write_nav_walk

    cfg = config or NavWalkConfig()
    _check_run(floor, route, seed, max_frames)
    check_nav_walk_target(out_dir, overwrite=overwrite)
    t = simulate_nav_travel(floor, route, seed, max_frames, cfg)
    d = t.world_poses
    meta = {
        "generator": "cinav.simulate.nav_walk",
        "floor": floor,
        "route": route,
        "seed": seed,
        "max_frames": max_frames,
        "frames": len(t),
        "length_m": float(np.linalg.norm(np.diff(d[:, :2], axis=0), axis=1).sum()),
        "start_pose_in_plan": [float(v) for v in d[0]],
        "final_odometry_error_mm": float(np.linalg.norm(t.odometry[-1, :2] - t.true_poses[-1, :2])),
        "config": cfg.to_dict(),
    }
    return write_nav_walk(
        out_dir, amplitudes=t.amplitudes, distances=t.distances, x=t.x, y=t.y, z=t.z,
        images=t.images, odometry=t.odometry, true_poses=t.true_poses,
        clouds_camera=t.clouds_camera, clouds_robot=t.clouds_robot, meta=meta,
        overwrite=overwrite,
    )  # fmt: skip
