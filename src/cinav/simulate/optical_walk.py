"""Simulated travels of the thesis's five optical walks (appendix D.1, D.3), with ground truth.

Each walk of D.3 was driven six times by hand (keyboard) at constant speed with the Pioneer 2,
one image every 5–6 cm stored with its odometry. :func:`simulate_travel` does that in the
simulated building (:mod:`cinav.simulate.building`):

1. **Path.** The walk's nominal polyline, its vertices moved a little (each travel corrects
   differently), corners rounded with a random radius, plus a smooth random lateral
   oscillation (a sum of sines of random wavelengths). The heading is the tangent of that
   path (a differential-drive robot moves along its heading), so the oscillation also
   wobbles the heading.
2. **Frames.** One every 5–6 cm of travelled path, the spacing drawn uniformly from the
   walk's range (:data:`WALKS`); the true poses are exact.
3. **Odometry.** The true motion between frames is turned into left and right wheel
   increments, which are corrupted the way a Pioneer's are (Borenstein's systematic errors:
   unequal wheel diameters → a slow drift on straight lines; an uncertain effective
   wheelbase → a heading error proportional to the angle turned; plus a common scale error,
   random per-increment noise and slip while turning) and integrated again. As in D.2.2 the
   largest errors come from the turns.
4. **Light.** Walks 01–03: constant artificial light (walk 01 with daylight through the
   windows), the same for all travels. Walks 04–05: natural light that changes between
   travels (sun direction, height and strength; overall level; exposure) with harsh sun
   patches and column shadows, and slowly within a travel (passing clouds).

Frames (:class:`TravelFrames`) are rendered lazily, on access. :func:`simulate_walk` writes
a walk in the thesis's format with :func:`cinav.datasets.optical_walk.write_travel`
(``01`` … ``06``, each with ``posiciones.txt`` = odometry and ``poses_true.txt`` = the
true poses) and a ``walk.json`` with the parameters.

Coordinate frames: ``true_poses`` and ``odometry`` are (n, 3) arrays of x mm, y mm and θ
degrees in the frame of the travel's own start pose (figure D.3: x forward, y to the left,
θ counter-clockwise, so a right turn decreases θ; θ accumulated, not wrapped); both are
(0, 0, 0) at frame 0. ``world_poses`` are the same poses in the building's plan (metres,
radians), which is what the renderer takes.

Notes
-----
D.3's numbers for walk 01 do not agree with each other: 35 m at one frame every 5–6 cm gives
580–700 frames, not 750–800. We keep the frame count and a spacing near 5 cm, so our walk 01
is about 39 m long; the other walks match both their length and their frame count.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np

from cinav._checks import check_int, check_positive
from cinav.config import Config
from cinav.errors import ConfigError, DatasetError, InputError
from cinav.geometry import to_start_frame as _to_start_frame
from cinav.simulate import _kernels as K
from cinav.simulate.building import NOMINAL_PATHS, Building, building_for_walk
from cinav.simulate.render import BACKENDS, Camera, Lighting, Scene

__all__ = [
    "WALKS",
    "OdometryModel",
    "OpticalWalkConfig",
    "SimulatedTravel",
    "TravelFrames",
    "TravelSummary",
    "WalkResult",
    "WalkSpec",
    "simulate_travel",
    "simulate_walk",
]

MAX_TRAVELS = 6


def _check_range(name: str, pair: object, *, integer: bool = False) -> tuple:
    """A ``(lo, hi)`` pair with ``0 < lo ≤ hi``, as a tuple."""
    if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
        raise ConfigError(f"{name}: expected a pair (lo, hi), got {pair!r}")
    values = cast("Iterable[object]", pair)  # sized, as checked; iterated as before
    lo: float
    hi: float
    if integer:
        lo, hi = (check_int(f"{name}[{i}]", v, low=1) for i, v in enumerate(values))
    else:
        lo, hi = (check_positive(f"{name}[{i}]", v) for i, v in enumerate(values))
    if not 0 < lo <= hi:
        raise ConfigError(f"{name} must be 0 < lo ≤ hi, got {tuple(values)}")
    return tuple(values)


@dataclass(frozen=True)
class WalkSpec(Config):
    """One walk of thesis appendix D.3 and how we simulate it (frozen, checked).

    Attributes
    ----------
    number : int
        The walk's number, 1–5 (01–05 of D.3).
    name : str
        D.3's name of the walk (the places it passes).
    floor : int
        Floor of the building (3: walks 01–03; 1: walks 04–05).
    thesis_length_m : float
        "Travelled distance: … approximately".
    thesis_turns : int
        Number of 90° turns.
    thesis_frames : (int, int)
        "Samples per travel".
    spacing_m : (float, float)
        Range of the distance between frames (uniform), chosen so that the frame count falls
        in ``thesis_frames``.
    natural_light : bool
        Light changes between travels (walks 04–05).
    lighting : str
        D.3's description of the light.
    """

    number: int
    name: str
    floor: int
    thesis_length_m: float
    thesis_turns: int
    thesis_frames: tuple[int, int]
    spacing_m: tuple[float, float]
    natural_light: bool
    lighting: str

    def __post_init__(self) -> None:
        check_int("WalkSpec.number", self.number, low=1)
        check_int("WalkSpec.floor", self.floor)
        check_positive("WalkSpec.thesis_length_m", self.thesis_length_m, allow_zero=False)
        check_int("WalkSpec.thesis_turns", self.thesis_turns)
        frames = _check_range("WalkSpec.thesis_frames", self.thesis_frames, integer=True)
        object.__setattr__(self, "thesis_frames", frames)
        object.__setattr__(self, "spacing_m", _check_range("WalkSpec.spacing_m", self.spacing_m))

    def as_dict(self) -> dict:
        """Same as :meth:`to_dict` (what ``walk.json`` records as ``thesis``)."""
        return self.to_dict()


WALKS: dict[int, WalkSpec] = {
    1: WalkSpec(1, "Lab-Corridor-Hall", 3, 35.0, 2, (750, 800), (0.048, 0.053), False,
                "constant, artificial and natural"),
    2: WalkSpec(2, "Lab-Corridor-Hall-Corridor-Hall", 3, 60.0, 4, (1000, 1050), (0.055, 0.061),
                False, "constant, artificial"),
    3: WalkSpec(3, "Hall-Corridor-Hall-Corridor-Lab", 3, 60.0, 4, (1000, 1050), (0.055, 0.061),
                False, "constant, artificial"),
    4: WalkSpec(4, "Hall 1", 1, 40.0, 4, (750, 850), (0.048, 0.053), True,
                "changing, natural (strong shadows, harsh changes between travels)"),
    5: WalkSpec(5, "Hall 2", 1, 40.0, 4, (650, 700), (0.056, 0.062), True,
                "changing, natural (strong shadows, harsh changes between travels)"),
}  # fmt: skip
"""The five walks of D.3 (01–05)."""


@dataclass(frozen=True)
class OdometryModel(Config):
    """Errors of the Pioneer 2's wheel odometry (per travel, systematic, per increment).

    Frozen and checked (every error ≥ 0, the wheelbase > 0).

    Attributes
    ----------
    wheelbase_m : float
        Distance between the drive wheels.
    wheelbase_error_sd : float
        Relative error of the effective wheelbase (per travel): the heading error
        ≈ this × the angle turned (0.04 → about 3.6° per right-angle turn).
    wheel_ratio_error_sd : float
        Relative difference of the wheel diameters (per travel): a heading drift of
        ratio / wheelbase radians per metre on straight lines.
    scale_error_sd : float
        Common relative error of the wheel diameters (per travel): distance scale.
    wheel_noise : float
        Relative standard deviation of each wheel increment (random).
    turn_slip : float
        Extra relative noise of the heading increment while turning (wheel slip).
    """

    wheelbase_m: float = 0.33
    wheelbase_error_sd: float = 0.04
    wheel_ratio_error_sd: float = 3e-4
    scale_error_sd: float = 0.01
    wheel_noise: float = 0.002
    turn_slip: float = 0.05

    def __post_init__(self) -> None:
        check_positive("OdometryModel.wheelbase_m", self.wheelbase_m, allow_zero=False)
        for name in (
            "wheelbase_error_sd",
            "wheel_ratio_error_sd",
            "scale_error_sd",
            "wheel_noise",
            "turn_slip",
        ):
            check_positive(f"OdometryModel.{name}", getattr(self, name))


@dataclass(frozen=True)
class OpticalWalkConfig(Config):
    """Parameters of the simulated travels; saved in ``walk.json`` so a run can be repeated.

    Frozen and checked; :meth:`to_dict` / :meth:`from_dict` round-trip it, nested
    :class:`~cinav.simulate.render.Camera` and :class:`OdometryModel` included.

    Attributes
    ----------
    camera : Camera
        The robot's camera (628 × 242 images, D.2.1).
    odometry : OdometryModel
        Errors of the wheel odometry.
    building_seed : int
        Seed of the building's textures (the same building for every walk seed).
    lateral_sd_m : float
        Standard deviation of the lateral oscillation around the nominal path.
    lateral_wavelength_m : (float, float)
        Range of the wavelengths of that oscillation.
    vertex_jitter_m : float
        Standard deviation of the displacement of the nominal path's vertices per travel.
    corner_radius_m : (float, float)
        Range of the radius of the rounded turns.
    noise_sigma : float
        Sensor noise, grey levels.
    blur : bool
        Slight blur of the lens and deinterlacing.
    """

    camera: Camera = field(default_factory=Camera)
    odometry: OdometryModel = field(default_factory=OdometryModel)
    building_seed: int = 0
    lateral_sd_m: float = 0.05
    lateral_wavelength_m: tuple[float, float] = (4.0, 15.0)
    vertex_jitter_m: float = 0.08
    corner_radius_m: tuple[float, float] = (0.3, 0.7)
    noise_sigma: float = 1.5
    blur: bool = True

    def __post_init__(self) -> None:
        name = "OpticalWalkConfig"
        for key, cls in (("camera", Camera), ("odometry", OdometryModel)):
            if not isinstance(getattr(self, key), cls):
                raise ConfigError(f"{name}.{key}: expected a {cls.__name__}")
        check_int(f"{name}.building_seed", self.building_seed)
        check_positive(f"{name}.lateral_sd_m", self.lateral_sd_m)
        check_positive(f"{name}.vertex_jitter_m", self.vertex_jitter_m)
        check_positive(f"{name}.noise_sigma", self.noise_sigma)
        for key in ("lateral_wavelength_m", "corner_radius_m"):
            object.__setattr__(self, key, _check_range(f"{name}.{key}", getattr(self, key)))
        if not isinstance(self.blur, bool):
            raise ConfigError(f"{name}.blur: expected true or false, got {self.blur!r}")

    def as_dict(self) -> dict:
        """Same as :meth:`to_dict` (what ``walk.json`` records as ``parameters``)."""
        return self.to_dict()


# --- paths ---------------------------------------------------------------------------------


def _rounded_path(vertices: np.ndarray, radii: np.ndarray, step: float = 0.01) -> np.ndarray:
    """Dense points (about ``step`` apart) of a polyline whose corners are circular arcs."""
    v = np.asarray(vertices, dtype=float)
    pts = [v[0]]
    start = v[0]
    for k in range(1, len(v) - 1):
        d_in = v[k] - v[k - 1]
        d_out = v[k + 1] - v[k]
        l_in, l_out = np.hypot(*d_in), np.hypot(*d_out)
        t_in, t_out = d_in / l_in, d_out / l_out
        phi = math.atan2(t_in[0] * t_out[1] - t_in[1] * t_out[0], t_in @ t_out)
        if abs(phi) < 1e-6:
            continue
        r = radii[k - 1]
        tan_len = min(r * math.tan(abs(phi) / 2), 0.45 * min(l_in, l_out))
        r = tan_len / math.tan(abs(phi) / 2)
        p_in = v[k] - t_in * tan_len
        p_out = v[k] + t_out * tan_len
        pts.append(_line(start, p_in, step))
        normal = np.array([-t_in[1], t_in[0]]) * math.copysign(1.0, phi)  # towards the centre
        centre = p_in + normal * r
        a0 = math.atan2(p_in[1] - centre[1], p_in[0] - centre[0])
        m = max(2, math.ceil(abs(phi) * r / step))
        ang = a0 + phi * np.arange(1, m + 1) / m
        pts.append(centre + r * np.column_stack([np.cos(ang), np.sin(ang)]))
        start = p_out
    pts.append(_line(start, v[-1], step))
    out = np.vstack([np.atleast_2d(p) for p in pts])
    keep = np.r_[True, np.hypot(*np.diff(out, axis=0).T) > 1e-9]
    return out[keep]


def _line(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    n = max(1, math.ceil(np.hypot(*(b - a)) / step))
    return a + (b - a) * (np.arange(1, n + 1) / n)[:, None]


def _arc_length(p: np.ndarray) -> np.ndarray:
    return np.r_[0.0, np.cumsum(np.hypot(*np.diff(p, axis=0).T))]


def _tangent_heading(p: np.ndarray) -> np.ndarray:
    d = np.gradient(p, axis=0)
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def _travel_path(walk: int, rng: np.random.Generator, cfg: OpticalWalkConfig) -> np.ndarray:
    """The dense true path (m, 2) of one travel in the building's plan."""
    v = NOMINAL_PATHS[walk].astype(float).copy()
    v += rng.normal(0.0, cfg.vertex_jitter_m, size=v.shape)
    radii = rng.uniform(*cfg.corner_radius_m, size=max(0, len(v) - 2))
    dense = _rounded_path(v, radii)
    s = _arc_length(dense)
    # lateral oscillation: a sum of sines of random wavelengths and phases
    k = 4
    lam = rng.uniform(*cfg.lateral_wavelength_m, size=k)
    amp = rng.uniform(0.5, 1.0, size=k)
    amp *= cfg.lateral_sd_m * math.sqrt(2.0 / float((amp**2).sum()))  # sd of the sum
    phase = rng.uniform(0, 2 * math.pi, size=k)
    offset = (amp[None, :] * np.sin(2 * math.pi * s[:, None] / lam[None, :] + phase)).sum(axis=1)
    h = _tangent_heading(dense)
    normal = np.column_stack([-np.sin(h), np.cos(h)])
    return dense + offset[:, None] * normal


def _sample_frames(
    dense: np.ndarray,
    spacing: tuple[float, float],
    rng: np.random.Generator,
    max_frames: int | None,
    length_m: float | None,
) -> np.ndarray:
    """World poses (n, 3) (m, m, rad) one frame every ``spacing`` metres of path."""
    s = _arc_length(dense)
    total = s[-1] if length_m is None else min(s[-1], float(length_m))
    n_max = int(total / spacing[0]) + 2
    gaps = rng.uniform(spacing[0], spacing[1], size=n_max)
    at = np.r_[0.0, np.cumsum(gaps)]
    at = at[at <= total + 1e-12]
    if max_frames is not None:
        at = at[:max_frames]
    h = _tangent_heading(dense)
    x = np.interp(at, s, dense[:, 0])
    y = np.interp(at, s, dense[:, 1])
    th = np.interp(at, s, h)
    return np.column_stack([x, y, th])


def _odometry(world: np.ndarray, rng: np.random.Generator, model: OdometryModel) -> np.ndarray:
    """Integrate corrupted wheel increments of the true motion (start frame, mm, mm, deg).

    Notes
    -----
    Per step the true chord length ``ds`` and heading change ``dθ`` give the wheel
    increments ``d_l,r = ds ∓ dθ·B/2``. Each wheel's increment is scaled by its (per-travel)
    diameter error and gets random noise; the heading increment is ``(d_r − d_l) / B'`` with
    the effective wheelbase ``B' = B·(1 + e_b)`` and extra slip noise proportional to ``|dθ|``;
    poses are integrated at the mid-step heading.
    """
    B = model.wheelbase_m
    e_b = rng.normal(0.0, model.wheelbase_error_sd)
    e_d = rng.normal(0.0, model.wheel_ratio_error_sd)
    e_s = rng.normal(0.0, model.scale_error_sd)
    step = np.diff(world[:, :2], axis=0)
    ds = np.hypot(step[:, 0], step[:, 1])
    dth = np.diff(world[:, 2])
    dl = ds - dth * B / 2
    dr = ds + dth * B / 2
    # one row of draws per step, so that a shortened travel is a prefix of the full one
    z = rng.standard_normal((len(ds), 3))
    dl = dl * (1 + e_s + e_d / 2) + model.wheel_noise * np.abs(dl) * z[:, 0]
    dr = dr * (1 + e_s - e_d / 2) + model.wheel_noise * np.abs(dr) * z[:, 1]
    ods = (dl + dr) / 2
    odth = (dr - dl) / (B * (1 + e_b))
    odth = odth + model.turn_slip * np.abs(dth) * z[:, 2]
    th = np.r_[0.0, np.cumsum(odth)]
    mid = th[:-1] + odth / 2
    x = np.r_[0.0, np.cumsum(ods * np.cos(mid))]
    y = np.r_[0.0, np.cumsum(ods * np.sin(mid))]
    return np.column_stack([1000.0 * x, 1000.0 * y, np.degrees(th)])


# --- light -----------------------------------------------------------------------------------


def _travel_lighting(
    spec: WalkSpec, rng: np.random.Generator, cfg: OpticalWalkConfig, n: int
) -> tuple[Lighting, np.ndarray, np.ndarray]:
    """The travel's lighting and its per-frame sun and exposure factors (n,)."""
    if not spec.natural_light:
        window = 1.0 if spec.number == 1 else 0.7
        lit = Lighting(window_level=window, noise_sigma=cfg.noise_sigma, blur=cfg.blur)
        return lit, np.ones(n), np.ones(n)
    overcast = rng.random() < 0.2
    lighting = Lighting(
        ambient=float(rng.uniform(0.55, 0.95)),
        exposure=float(rng.uniform(0.8, 1.25)),
        sun_intensity=float(rng.uniform(0.0, 0.3) if overcast else rng.uniform(1.5, 3.0)),
        sun_azimuth_deg=float(rng.uniform(190.0, 330.0)),
        sun_elevation_deg=float(rng.uniform(12.0, 40.0)),
        window_level=float(rng.uniform(0.8, 1.6)),
        noise_sigma=cfg.noise_sigma,
        blur=cfg.blur,
    )
    i = np.arange(n)
    clouds = np.ones(n)
    for _ in range(3):  # slow changes over 100–400 frames, occasionally a darker spell
        period = rng.uniform(100, 400)
        clouds += rng.uniform(0.05, 0.2) * np.sin(2 * math.pi * i / period + rng.uniform(0, 6.3))
    sun_scale = np.clip(clouds, 0.2, 1.4)
    exposure_scale = 1.0 + 0.03 * np.sin(
        2 * math.pi * i / rng.uniform(150, 500) + rng.uniform(0, 6.3)
    )
    return lighting, sun_scale, exposure_scale


# --- travels ---------------------------------------------------------------------------------


class TravelFrames:
    """The frames of a simulated travel, rendered on access.

    ``len(frames)``, ``frames[i]`` (negative indices too) → a (242, 628) uint8 image,
    iteration in order. Each frame's noise is seeded by the travel and the frame index, so
    ``frames[i]`` is the same image whenever and in whatever order it is asked for.
    """

    def __init__(
        self,
        building_factory: Callable[[], Building],
        camera: Camera,
        lighting: Lighting,
        world_poses: np.ndarray,
        noise_key: int,
        sun_scale: np.ndarray,
        exposure_scale: np.ndarray,
        backend: str = "auto",
    ) -> None:
        self._factory = building_factory
        self.camera = camera
        self.lighting = lighting
        self.world_poses = world_poses
        self._key = int(noise_key)
        self.sun_scale = sun_scale
        self.exposure_scale = exposure_scale
        self.backend = backend
        self._scene: Scene | None = None

    @property
    def scene(self) -> Scene:
        """The compiled scene (built on first use)."""
        if self._scene is None:
            self._scene = Scene(self._factory(), self.camera, self.lighting)
        return self._scene

    def __len__(self) -> int:
        return len(self.world_poses)

    def noise_seed(self, i: int) -> int:
        """Seed of the sensor noise of frame ``i``."""
        return int(K.splitmix64(np.array([self._key + i], dtype=np.uint64))[0] >> np.uint64(1))

    def __getitem__(self, index: int) -> np.ndarray:
        n = len(self)
        i = int(index)
        if not -n <= i < n:
            raise IndexError(f"frame {index} out of range for a travel of {n} frames")
        i %= n
        return self.scene.render(
            self.world_poses[i],
            noise_seed=self.noise_seed(i),
            sun_scale=float(self.sun_scale[i]),
            exposure_scale=float(self.exposure_scale[i]),
            backend=self.backend,
        )

    def __iter__(self) -> Iterator[np.ndarray]:
        for i in range(len(self)):
            yield self[i]


@dataclass
class SimulatedTravel:
    """One simulated travel: exact poses, odometry, lighting and lazy frames.

    Attributes
    ----------
    walk, travel, seed : int
    true_poses : ndarray, shape (n, 3)
        x mm, y mm, θ degrees of the true poses in the travel's start frame.
    odometry : ndarray, shape (n, 3)
        What the robot's odometry read, same frame and units.
    world_poses : ndarray, shape (n, 3)
        The true poses in the building's plan: x m, y m, θ radians.
    frames : TravelFrames
        Lazy frames (rendering happens on access).
    lighting : Lighting
    length_m : float
        Length of the path driven (sum of the steps between frames).
    """

    walk: int
    travel: int
    seed: int
    true_poses: np.ndarray
    odometry: np.ndarray
    world_poses: np.ndarray
    frames: TravelFrames
    lighting: Lighting

    def __len__(self) -> int:
        return len(self.true_poses)

    @property
    def length_m(self) -> float:
        return float(np.hypot(*np.diff(self.world_poses[:, :2], axis=0).T).sum())

    @property
    def final_odometry_error_mm(self) -> float:
        """Distance between the last odometry position and the last true position."""
        return float(np.hypot(*(self.odometry[-1, :2] - self.true_poses[-1, :2])))


def _check_run(seed: int, max_frames: int | None, length_m: float | None) -> None:
    """The checks of :func:`simulate_travel`'s run arguments (also done up front by
    :func:`simulate_walk`, so that a bad one leaves no folder behind)."""
    if int(seed) < 0:
        raise ConfigError(f"seed must be ≥ 0, got {seed}")
    if max_frames is not None and int(max_frames) < 1:
        raise ConfigError(f"max_frames must be ≥ 1, got {max_frames}")
    if length_m is not None and not float(length_m) > 0:
        raise ConfigError(f"length_m must be positive, got {length_m}")


def _check_walk(walk: int) -> WalkSpec:
    if isinstance(walk, bool) or not isinstance(walk, (int, np.integer)) or walk not in WALKS:
        raise ConfigError(f"walk must be 1..5 (thesis appendix D.3), got {walk!r}")
    return WALKS[int(walk)]


def simulate_travel(
    walk: int,
    travel: int = 1,
    seed: int = 0,
    *,
    config: OpticalWalkConfig | None = None,
    max_frames: int | None = None,
    length_m: float | None = None,
    backend: str = "auto",
) -> SimulatedTravel:
    """Simulate one travel of an optical walk: poses and odometry now, frames on access.

    Parameters
    ----------
    walk : int
        1–5 (thesis appendix D.3).
    travel : int, default 1
        1–6; each travel has its own path, odometry errors and (walks 04–05) light.
    seed : int, default 0
        Seed of the travels (the building has its own, ``config.building_seed``).
    config : OpticalWalkConfig, optional
    max_frames : int, optional
        Keep only the first frames (for quick tests).
    length_m : float, optional
        Stop after this many metres of path.
    backend : {"auto", "numba", "numpy"}
        Renderer used for the frames.

    Returns
    -------
    SimulatedTravel

    Examples
    --------
    >>> t = simulate_travel(2, travel=3, seed=7, max_frames=20)
    >>> len(t), t.odometry[0].tolist(), t.frames[19].shape
    (20, [0.0, 0.0, 0.0], (242, 628))
    """
    spec = _check_walk(walk)
    if isinstance(travel, bool) or not 1 <= int(travel) <= MAX_TRAVELS:
        raise ConfigError(f"travel must be 1..{MAX_TRAVELS}, got {travel!r}")
    _check_run(seed, max_frames, length_m)
    if backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {BACKENDS}, got {backend!r}")
    cfg = config or OpticalWalkConfig()
    ss = np.random.SeedSequence([int(seed), spec.number, int(travel)])
    path_ss, frame_ss, odo_ss, light_ss, noise_ss = ss.spawn(5)
    dense = _travel_path(spec.number, np.random.default_rng(path_ss), cfg)
    world = _sample_frames(
        dense, spec.spacing_m, np.random.default_rng(frame_ss), max_frames, length_m
    )
    if len(world) < 1:  # pragma: no cover - at least the start frame exists
        raise InputError("the travel has no frames")
    odometry = _odometry(world, np.random.default_rng(odo_ss), cfg.odometry)
    lighting, sun_scale, exposure_scale = _travel_lighting(
        spec, np.random.default_rng(light_ss), cfg, len(world)
    )
    key = int(noise_ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(24))
    building_seed = cfg.building_seed
    frames = TravelFrames(
        lambda: building_for_walk(spec.number, building_seed),
        cfg.camera,
        lighting,
        world,
        key,
        sun_scale,
        exposure_scale,
        backend,
    )
    return SimulatedTravel(
        walk=spec.number,
        travel=int(travel),
        seed=int(seed),
        true_poses=_to_start_frame(world),
        odometry=odometry,
        world_poses=world,
        frames=frames,
        lighting=lighting,
    )


# --- walks -----------------------------------------------------------------------------------


@dataclass
class TravelSummary:
    """What :func:`simulate_walk` wrote for one travel."""

    travel: int
    folder: Path
    frames: int
    length_m: float
    final_odometry_error_mm: float
    seconds: float


@dataclass
class WalkResult:
    """The outcome of :func:`simulate_walk`."""

    walk: int
    name: str
    seed: int
    out_dir: Path
    travels: list[TravelSummary]
    metadata_path: Path

    @property
    def total_frames(self) -> int:
        return sum(t.frames for t in self.travels)


def simulate_walk(
    walk: int,
    out_dir: str | os.PathLike[str],
    travels: int = MAX_TRAVELS,
    seed: int = 0,
    *,
    config: OpticalWalkConfig | None = None,
    max_frames: int | None = None,
    length_m: float | None = None,
    overwrite: bool = False,
    backend: str = "auto",
    progress: Callable[[TravelSummary], None] | None = None,
) -> WalkResult:
    """Simulate a walk and write it in the thesis's format (appendix D.2–D.3).

    Parameters
    ----------
    walk : int
        1–5.
    out_dir : path-like
        The walk folder; travels go to ``out_dir/01`` … and ``out_dir/walk.json`` describes
        the run (walk, seed, parameters, cinav version, per-travel frame counts).
    travels : int, default 6
        1–6, as the thesis's six travels per walk.
    seed : int, default 0
    config : OpticalWalkConfig, optional
    max_frames, length_m : optional
        Shorten every travel (see :func:`simulate_travel`).
    overwrite : bool, default False
        Replace existing travel folders (see :func:`cinav.datasets.optical_walk.write_travel`).
    backend : {"auto", "numba", "numpy"}
    progress : callable, optional
        Called with each travel's :class:`TravelSummary` once it is written.

    Returns
    -------
    WalkResult

    Raises
    ------
    ConfigError
        If ``walk``, ``travels``, ``seed``, ``max_frames``, ``length_m`` or ``backend`` is
        out of range (checked before anything is written).
    DatasetError
        If a travel folder exists and ``overwrite`` is False, or ``out_dir`` cannot be
        created.

    Notes
    -----
    Each travel folder is written atomically by ``write_travel``; ``walk.json`` is written
    (atomically) after the last travel, so its presence means the walk is complete. The same
    arguments give the same bytes.
    """
    from cinav import __version__
    from cinav.datasets.optical_walk import write_travel
    from cinav.io import atomic_write_json

    spec = _check_walk(walk)
    if isinstance(travels, bool) or not 1 <= int(travels) <= MAX_TRAVELS:
        raise ConfigError(f"travels must be 1..{MAX_TRAVELS}, got {travels!r}")
    _check_run(seed, max_frames, length_m)
    if backend not in BACKENDS:
        raise ConfigError(f"backend must be one of {BACKENDS}, got {backend!r}")
    cfg = config or OpticalWalkConfig()
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DatasetError(f"{out}: cannot create the walk folder ({exc.strerror or exc})") from exc
    summaries: list[TravelSummary] = []
    lights = []
    starts: list[list[float]] = []
    for t in range(1, int(travels) + 1):
        t0 = time.perf_counter()
        sim = simulate_travel(
            spec.number, t, seed, config=cfg, max_frames=max_frames, length_m=length_m,
            backend=backend,
        )  # fmt: skip
        folder = write_travel(
            out / f"{t:02d}",
            sim.frames,
            sim.odometry,
            true_poses=sim.true_poses,
            overwrite=overwrite,
        )
        summary = TravelSummary(
            travel=t,
            folder=folder,
            frames=len(sim),
            length_m=sim.length_m,
            final_odometry_error_mm=sim.final_odometry_error_mm,
            seconds=time.perf_counter() - t0,
        )
        summaries.append(summary)
        lights.append(sim.lighting.as_dict())
        x0, y0, t0 = sim.world_poses[0]
        starts.append([round(1000.0 * x0, 3), round(1000.0 * y0, 3), round(math.degrees(t0), 4)])
        if progress is not None:
            progress(summary)
    meta = {
        "format": "cinav simulated optical walk (thesis appendix D)",
        "cinav": __version__,
        "walk": spec.number,
        "name": spec.name,
        "seed": int(seed),
        "thesis": spec.as_dict(),
        "parameters": {
            **cfg.as_dict(),
            "max_frames": max_frames,
            "length_m": length_m,
            "travels": int(travels),
        },
        "frames": {
            "odometry_file": "posiciones.txt",
            "true_poses_file": "poses_true.txt",
            "pose_frame": "the travel's start pose: x forward, y left, θ counter-clockwise "
            "(degrees, accumulated); x, y in mm",
            "start_pose_in_plan": "each travel's start pose in the building plan (x mm, y mm, "
            "θ deg), shared by all travels of a floor: compose it with poses_true.txt to "
            "compare positions across travels",
        },
        "travels": [
            {
                "travel": s.travel,
                "folder": s.folder.name,
                "frames": s.frames,
                "length_m": round(s.length_m, 4),
                "final_odometry_error_mm": round(s.final_odometry_error_mm, 3),
                "lighting": light,
                "start_pose_in_plan": start,
            }
            for s, light, start in zip(summaries, lights, starts, strict=True)
        ],
    }
    meta_path = atomic_write_json(out / "walk.json", meta)
    return WalkResult(spec.number, spec.name, int(seed), out, summaries, meta_path)
