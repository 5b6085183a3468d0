"""Simulated ToF walks of thesis appendix E (rooms 125 and 126, walks CW, CCW and ZZ).

E.1: "CW: the room is traveled following closely the walls in clockwise direction. CCW: …
counter clockwise direction. ZZ: the room is traveled crosswise following an 'S' pattern."
Table 3.1 uses a 269-frame wall-following walk in the 88 m² room (125).

:func:`simulate_tof_travel`:

1. **Path.** A per-room polyline ~0.7–1.0 m from the walls (clear of the columns and the
   furniture piles of :mod:`cinav.simulate.rooms`), CCW the CW loop reversed, densified,
   with a small random lateral wobble, and corners rounded by a moving average (0.6 m);
   heading = tangent. Frames: in the ``thesis`` profile, where the operator would have
   pressed the key (:class:`CaptureModel`: after 0.1197 m of travel or 17° of turn,
   whichever first); in the ``dense`` profile, every ``frame_spacing_m`` (0.1163 m: the
   room-125 loop of ≈ 31.2 m gives 269 frames), whatever the turn.
2. **Camera.** Robot pose → camera pose through :class:`cinav.tof.mount.Mount` (lying on
   its side, right of the rotation axis), rays cast by :func:`cinav.simulate.rooms.cast`,
   measured by :func:`cinav.tof.camera.measure`.
3. **Odometry.** True increments (forward, turn) corrupted per walk by a scale error, a
   heading error proportional to the angle turned (the largest error: the turns), a heading
   drift per metre, and per-step noise with extra slip while turning; integrated again.
   The ``thesis`` profile's turn terms are calibrated on table 3.1's odometry row
   (:class:`ToFOdometryModel`).

Profiles (:data:`TOF_WALK_PROFILES`): ``thesis`` (chapter 3's walks) and ``dense`` (the
walks before the capture model; the default, so a seed gives the bytes it always gave).
4. **Clouds.** :func:`cinav.tof.reliability.filter_points` (R ≥ 6·10⁶, floor below 10 mm).

Poses (``true_poses``, ``odometry``): (n, 3) x mm, y mm, θ degrees in the frame of the
walk's start pose (x forward, y left, θ counter-clockwise, accumulated); ``world_poses``:
(n, 3) x m, y m, θ rad on the room plan. Randomness: one :class:`numpy.random.SeedSequence`
from the seed, spawned into path, odometry and one child per frame, so the same seed gives
the same bytes and ``max_frames`` gives a prefix of the full walk.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np

from cinav._checks import check_real
from cinav.config import Config
from cinav.errors import ConfigError
from cinav.geometry import to_start_frame as _to_start_frame
from cinav.simulate.rooms import Room, cast
from cinav.simulate.rooms import room as get_room
from cinav.tof.camera import SR3000, ToFFrame, measure, pixel_rays
from cinav.tof.mount import Mount
from cinav.tof.reliability import filter_points

__all__ = [
    "PATHS",
    "TOF_WALK_PROFILES",
    "CaptureModel",
    "ToFOdometryModel",
    "ToFTravel",
    "ToFWalkConfig",
    "nominal_path",
    "profile_config",
    "profile_name",
    "simulate_tof_travel",
    "simulate_tof_walk",
]

PATHS = ("cw", "ccw", "zz")

# clockwise wall-following loops (plan view, x east, y north), start mid south wall
_CW = {
    "125": [(4.0, 0.7), (0.7, 0.7), (0.7, 6.63), (4.7, 6.63), (4.7, 10.3), (7.0, 10.3),
            (7.0, 0.7)],
    "126": [(4.25, 0.7), (1.0, 0.7), (1.0, 13.3), (7.5, 13.3), (7.5, 11.0), (6.3, 11.0),
            (6.3, 6.5), (7.5, 6.5), (7.5, 0.7)],
    "empty": [(4.0, 0.7), (0.7, 0.7), (0.7, 10.3), (7.3, 10.3), (7.3, 0.7)],
}  # fmt: skip
_ZZ = {
    "125": [(0.7, 0.7), (7.0, 0.7), (7.0, 2.5), (0.7, 2.5), (0.7, 4.3), (7.0, 4.3),
            (7.0, 6.1), (0.7, 6.1)],
    "126": [(1.0, 0.7), (6.3, 0.7), (6.3, 3.2), (1.0, 3.2), (1.0, 5.7), (6.3, 5.7),
            (6.3, 8.2), (1.0, 8.2), (1.0, 10.7), (6.3, 10.7), (6.3, 13.3), (1.0, 13.3)],
    "empty": [(0.7, 0.7), (7.3, 0.7), (7.3, 3.9), (0.7, 3.9), (0.7, 7.1), (7.3, 7.1),
              (7.3, 10.3), (0.7, 10.3)],
}  # fmt: skip


@dataclass(frozen=True)
class ToFOdometryModel(Config):
    """Odometry errors of the Pioneer (standard deviations of per-walk and per-step terms).

    The defaults are the ``dense`` profile's (today's walks, an odometry ~5× better than the
    thesis's). The ``thesis`` profile (:data:`TOF_WALK_PROFILES`) keeps the straight-line
    terms and scales the two turn terms, ``turn_sd`` and ``slip_sd``, by one common factor
    (4.97: ``turn_sd`` 0.199, ``slip_sd`` 0.149), because D.2.2 puts the errors at the turns:
    "The greater errors relative to the nominal path of the robot are introduced at the
    turning points, while straight portions of the path are relatively well represented by
    the odometry readings." (3.3 agrees: "odometry obtains a better estimation on the pure
    lineal displacement sections of the path".) The factor is the one number fitted: the
    mean position error over the frames of room 125 CW under the thesis capture, averaged
    over seeds 0–99, equals table 3.1's odometry mean error, 2585 mm (its accumulated error,
    695602 mm, is that mean times 269 frames). With the factor rounded to the values above:
    mean error 2587 mm (seed-to-seed sd 1893), final error 4760 mm (sd 3795; not fitted,
    table 3.1: 5255). Only that row was looked at, and the same model serves every room and
    path; one walk's odometry can be several times better or worse than that mean (seed 0:
    7604 mm). Table 3.1's errors are against the measured nominal path; these are against
    the simulator's true path. Procedure and figures: benchmarks/NOTES.md, "ToF walk
    profiles"; ``python benchmarks/tof_sim.py --no-timing`` repeats them.

    Attributes
    ----------
    scale_sd : float
        Per walk: common wheel-diameter error (fraction of the distance).
    turn_sd : float
        Per walk: heading error proportional to the angle turned (wheelbase error).
    drift_sd_rad_per_m : float
        Per walk: heading drift of unequal wheels (rad per metre).
    step_sd_m : float
        Per step: translation noise, times √(step / m).
    slip_sd : float
        Per step: heading noise while turning, times |turn|.
    """

    scale_sd: float = 0.01
    turn_sd: float = 0.04
    drift_sd_rad_per_m: float = 0.004
    step_sd_m: float = 0.003
    slip_sd: float = 0.03

    def __post_init__(self) -> None:
        for f in ("scale_sd", "turn_sd", "drift_sd_rad_per_m", "step_sd_m", "slip_sd"):
            check_real(f, getattr(self, f), high=10.0)


@dataclass(frozen=True)
class CaptureModel(Config):
    """When the operator took a frame: after a given travel or a given turn, whichever first.

    C.4.2: "when the operator hits 'space' key, the program will acquire a frame from the 3D
    camera and ask the robot for odometry data of the position". The thesis gives no rate; it
    gives what the frames had to keep and how many there were:

    - ``max_turn_deg`` = 17°: the largest whole-degree turn between frames that keeps at
      least half of each frame's points in the previous frame's field of view, because
      (3.3) "If the overlapping areas of the consecutive frames cover less than 50% of the
      points in the set, the algorithm will be unable to achieve an optimal solution", and
      because the operator captured with "the field of view of the used camera [...]
      relatively narrow" (3.3; 47.5 x 39.6°, 3.1) in mind. Decision: the thesis gives no
      turn; half the horizontal field of view (23.75°) would keep 50 % for a rotation about
      the camera, but the camera sits right of the rotation axis ("mounted in a position to
      the right of the physical rotating axis of the robot", 3.3) and the walls are ~0.7 m
      away at the corners, so 23.75° left 17 frame pairs of room 125 CW (seed 0) under
      50 % (least 33 %); 18° left 4, 17° none on seeds 0–2 (least 51 %). Measured on the
      simulated frames (ray cast, every 7th pixel), never on the ES.
    - ``max_travel_m`` = 0.1197 m: the travel that gives "the sample path of 269 frames"
      (table 3.2) of the "wall-following tour around one big sized (88 m^2) empty room" (3.3)
      on :func:`nominal_path` ``("125", "cw")``, with the turn rule above adding the corner
      frames (mean of seeds 0–9: 268.9 frames; see benchmarks/NOTES.md, "ToF walk
      profiles").

    Attributes
    ----------
    max_travel_m : float
        Path travelled since the last frame that triggers the next one (m).
    max_turn_deg : float
        Heading change since the last frame that triggers the next one (degrees).
    """

    max_travel_m: float = 0.1197
    max_turn_deg: float = 17.0

    def __post_init__(self) -> None:
        for name, high in (("max_travel_m", 10.0), ("max_turn_deg", 180.0)):
            if check_real(name, getattr(self, name), high=high) == 0.0:
                raise ConfigError(f"{name}: expected > 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class ToFWalkConfig(Config):
    """Everything that defines a simulated ToF walk besides room, path and seed.

    Attributes
    ----------
    frame_spacing_m : float
        Travel between frames when ``capture`` is None (m; table 3.1's 269 frames over room
        125's walk: 0.1163).
    capture : CaptureModel or None
        None: a frame every ``frame_spacing_m`` of path, whatever the turn (the ``dense``
        profile); a :class:`CaptureModel`: a frame after its travel or its turn, whichever
        first (the ``thesis`` profile; ``frame_spacing_m`` is then unused).
    corner_window_m : float
        Length of path over which a corner is rounded (m).
    wobble_m : float
        Amplitude of the hand-driving wobble about the nominal path (m).
    odometry : ToFOdometryModel
        The odometry's error model.
    mount : Mount
        Where the camera sits on the robot.
    camera : SR3000
        The sensor model.
    backend : str
        Ray caster: ``"auto"`` (numba when installed), ``"numba"`` or ``"numpy"``.
    """

    frame_spacing_m: float = 0.1163
    capture: CaptureModel | None = None
    corner_window_m: float = 0.6
    wobble_m: float = 0.03
    odometry: ToFOdometryModel = field(default_factory=ToFOdometryModel)
    mount: Mount = field(default_factory=Mount)
    camera: SR3000 = field(default_factory=SR3000)
    backend: str = "auto"

    def __post_init__(self) -> None:
        if check_real("frame_spacing_m", self.frame_spacing_m, high=10.0) == 0.0:
            raise ConfigError(f"frame_spacing_m: expected > 0, got {self.frame_spacing_m!r}")
        check_real("corner_window_m", self.corner_window_m, high=10.0)
        check_real("wobble_m", self.wobble_m, high=1.0)
        if self.capture is not None and not isinstance(self.capture, CaptureModel):
            raise ConfigError(f"capture: expected a CaptureModel or None, got {self.capture!r}")
        for name, cls in (("odometry", ToFOdometryModel), ("mount", Mount), ("camera", SR3000)):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(f"{name}: expected a {cls.__name__}, got {getattr(self, name)!r}")
        if self.backend not in ("auto", "numba", "numpy"):
            raise ConfigError(f"backend: expected auto, numba or numpy, got {self.backend!r}")


TOF_WALK_PROFILES: dict[str, ToFWalkConfig] = {
    "thesis": ToFWalkConfig(
        capture=CaptureModel(),
        odometry=ToFOdometryModel(turn_sd=0.199, slip_sd=0.149),
    ),
    "dense": ToFWalkConfig(),
}
"""Named walk settings. ``thesis``: frames as the thesis's operator took them
(:class:`CaptureModel`) and odometry calibrated on table 3.1's odometry row
(:class:`ToFOdometryModel`); the walks of chapter 3. ``dense``: the walks before the
capture model, a frame every ``frame_spacing_m`` of path (turns of up to ~29° per frame at
the corners) and an odometry ~5× better than the thesis's; the default of
:func:`simulate_tof_travel` and of ``cinav simulate tof-walk``, byte-identical to the walks
written before the profiles existed."""


def profile_config(profile: str) -> ToFWalkConfig:
    """The :class:`ToFWalkConfig` of a named profile (a key of :data:`TOF_WALK_PROFILES`)."""
    if profile not in TOF_WALK_PROFILES:
        raise ConfigError(f"profile must be one of {', '.join(TOF_WALK_PROFILES)}, got {profile!r}")
    return TOF_WALK_PROFILES[profile]


def profile_name(config: ToFWalkConfig) -> str:
    """The name of the profile ``config`` equals (the backend aside), else ``"custom"``."""
    for name, cfg in TOF_WALK_PROFILES.items():
        if replace(config, backend=cfg.backend) == cfg:
            return name
    return "custom"


def _resolve(config: ToFWalkConfig | None, profile: str | None) -> ToFWalkConfig:
    if config is not None and profile is not None:
        raise ConfigError("give a config or a profile, not both")
    if config is not None:
        return config
    return profile_config("dense" if profile is None else profile)


def nominal_path(room_name: str, path: str) -> tuple[np.ndarray, bool]:
    """Polyline vertices (k, 2) metres and whether the path is a closed loop."""
    if path not in PATHS:
        raise ConfigError(f"path must be one of {PATHS}, got {path!r}")
    key = str(room_name)
    if key not in _CW:
        raise ConfigError(f"room must be one of {sorted(_CW)}, got {room_name!r}")
    if path == "zz":
        return np.array(_ZZ[key], dtype=float), False
    v = np.array(_CW[key], dtype=float)
    if path == "ccw":
        v = np.vstack([v[:1], v[:0:-1]])
    return v, True


def _densify(v: np.ndarray, closed: bool, step: float = 0.01) -> np.ndarray:
    pts = np.vstack([v, v[:1]]) if closed else v
    out = []
    for a, b in itertools.pairwise(pts):
        n = max(int(np.ceil(np.linalg.norm(b - a) / step)), 1)
        out.append(a + (b - a) * (np.arange(n)[:, None] / n))
    if not closed:
        out.append(pts[-1:])
    return np.vstack(out)


def _smooth(p: np.ndarray, k: int, closed: bool) -> np.ndarray:
    ker = np.ones(k) / k
    mode: Literal["wrap", "edge"] = "wrap" if closed else "edge"
    q = np.pad(p, ((k // 2, k - 1 - k // 2), (0, 0)), mode=mode)
    return np.stack([np.convolve(q[:, i], ker, mode="valid") for i in range(2)], axis=1)


def _dense_path(
    room_name: str, path: str, rng: np.random.Generator, cfg: ToFWalkConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The walked path every ~1 cm: arc length s (m), points (m, 2) m and heading θ (rad)."""
    v, closed = nominal_path(room_name, path)
    p = _densify(v, closed)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if cfg.wobble_m > 0:
        t = np.gradient(p, axis=0)
        nrm = np.stack([-t[:, 1], t[:, 0]], 1) / np.linalg.norm(t, axis=1, keepdims=True)
        total = s[-1] + (0.01 if closed else 0.0)
        ks = rng.integers(2, 6, size=3) if closed else rng.uniform(1.5, 5.0, size=3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        amp = cfg.wobble_m * rng.uniform(0.3, 1.0, 3) / np.sqrt(3)
        abc = zip(amp, ks, ph, strict=True)
        waves = [a * np.sin(2 * np.pi * k * s / total + f) for a, k, f in abc]
        off = np.sum(waves, axis=0)
        p = p + nrm * off[:, None]
    p = _smooth(p, max(int(cfg.corner_window_m / 0.01), 1), closed)
    if closed:
        p = np.vstack([p, p[:1]])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    d = np.gradient(p, axis=0)
    return s, p, np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def _capture_positions(s: np.ndarray, th: np.ndarray, cap: CaptureModel) -> np.ndarray:
    """Arc lengths of the frames: the first where travel or turn reaches its increment.

    The pose between two dense points is their linear interpolation, so each threshold is
    met exactly on the segment that crosses it.
    """
    travel, turn = cap.max_travel_m, np.radians(cap.max_turn_deg)
    out = [float(s[0])]
    s0, th0 = float(s[0]), float(th[0])
    for j in range(1, len(s)):
        ds_j, dth_j = s[j] - s0, th[j] - th0
        if ds_j < travel and abs(dth_j) < turn:
            continue
        a, b = s[j - 1], s[j]
        f = 1.0
        if ds_j >= travel:
            f = min(f, (s0 + travel - a) / (b - a))
        if abs(dth_j) >= turn:
            goal = th0 + np.copysign(turn, dth_j)
            if th[j] != th[j - 1]:
                f = min(f, (goal - th[j - 1]) / (th[j] - th[j - 1]))
        f = min(max(f, 0.0), 1.0)
        s0 = float(a + f * (b - a))
        th0 = float(th[j - 1] + f * (th[j] - th[j - 1]))
        out.append(s0)
    return np.array(out)


def _world_poses(
    room_name: str, path: str, rng: np.random.Generator, cfg: ToFWalkConfig
) -> np.ndarray:
    """World robot poses (n, 3) x m, y m, θ rad of the frames of one walk."""
    s, p, th = _dense_path(room_name, path, rng, cfg)
    if cfg.capture is None:
        n = int(np.floor(s[-1] / cfg.frame_spacing_m)) + 1
        sf = np.arange(n) * cfg.frame_spacing_m
    else:
        sf = _capture_positions(s, th, cfg.capture)
    xy = np.stack([np.interp(sf, s, p[:, 0]), np.interp(sf, s, p[:, 1])], axis=1)
    return np.column_stack([xy, np.interp(sf, s, th)])


def _odometry(world: np.ndarray, rng: np.random.Generator, m: ToFOdometryModel) -> np.ndarray:
    d = np.diff(world[:, :2], axis=0)
    th = world[:, 2]
    ds = np.cos(th[:-1]) * d[:, 0] + np.sin(th[:-1]) * d[:, 1]
    dth = np.diff(th)
    scale = 1 + m.scale_sd * rng.standard_normal()
    turn = 1 + m.turn_sd * rng.standard_normal()
    drift = m.drift_sd_rad_per_m * rng.standard_normal()
    k = len(ds)
    ds_o = ds * scale + m.step_sd_m * np.sqrt(np.abs(ds)) * rng.standard_normal(k)
    dth_o = dth * turn + drift * np.abs(ds) + m.slip_sd * np.abs(dth) * rng.standard_normal(k)
    out = np.zeros_like(world)
    out[0] = world[0]
    for i in range(k):
        mid = out[i, 2] + dth_o[i] / 2
        out[i + 1, 0] = out[i, 0] + ds_o[i] * np.cos(mid)
        out[i + 1, 1] = out[i, 1] + ds_o[i] * np.sin(mid)
        out[i + 1, 2] = out[i, 2] + dth_o[i]
    return out


@dataclass
class ToFTravel:
    """A simulated ToF walk: the arrays write_tof_walk takes, plus the world poses."""

    room: str
    path: str
    seed: int
    amplitudes: np.ndarray  # (n, 144, 176) uint16
    distances: np.ndarray  # (n, 144, 176) uint16 mm
    x: np.ndarray  # (n, 144, 176) int16 mm, raw camera frame
    y: np.ndarray
    z: np.ndarray
    odometry: np.ndarray  # (n, 3) mm, mm, deg, start frame
    true_poses: np.ndarray  # (n, 3) mm, mm, deg, start frame
    world_poses: np.ndarray  # (n, 3) m, m, rad, room plan
    clouds_camera: list[np.ndarray]  # (k_i, 3) mm, upright camera frame
    clouds_robot: list[np.ndarray]  # (k_i, 3) mm, robot frame
    profile: str = "dense"  # the TOF_WALK_PROFILES name of the config, or "custom"

    def __len__(self) -> int:
        return len(self.odometry)


def render_frame(
    rm: Room, table: np.ndarray, pose: np.ndarray, rng: np.random.Generator,
    cfg: ToFWalkConfig, rays: np.ndarray,
) -> ToFFrame:  # fmt: skip
    """One camera frame at world robot pose (x m, y m, θ rad)."""
    R, t = cfg.mount.camera_pose(pose)
    hit = cast(t, rays @ R.T, table, backend=cfg.backend)
    return measure(
        hit.range, hit.cos, hit.reflectivity, rng,
        specular=hit.specular, camera=cfg.camera, rays=rays, backend=cfg.backend,
    )  # fmt: skip


def simulate_tof_travel(
    room: str | int,
    path: str,
    seed: int = 0,
    max_frames: int | None = None,
    config: ToFWalkConfig | None = None,
    *,
    profile: str | None = None,
) -> ToFTravel:
    """Simulate one walk of appendix E in room ``"125"``, ``"126"`` or ``"empty"``.

    ``config`` or ``profile`` (a name of :data:`TOF_WALK_PROFILES`) sets the walk; with
    neither, the ``dense`` profile. Chapter 3's walks: ``profile="thesis"``.
    """
    cfg = _resolve(config, profile)
    name = str(room)
    if seed < 0:
        raise ConfigError(f"seed must be ≥ 0, got {seed}")
    if max_frames is not None and max_frames < 1:
        raise ConfigError(f"max_frames must be ≥ 1, got {max_frames}")
    rm = get_room(name)
    ss_path, ss_odo, ss_frames = np.random.SeedSequence(seed).spawn(3)
    world = _world_poses(name, path, np.random.default_rng(ss_path), cfg)
    odo_world = _odometry(world, np.random.default_rng(ss_odo), cfg.odometry)
    if max_frames is not None:
        world, odo_world = world[:max_frames], odo_world[:max_frames]
    n = len(world)
    cam = cfg.camera
    rays = pixel_rays(cam.width, cam.height, cam.fov_deg)
    table = rm.table()
    shape = (n, cam.height, cam.width)
    amp, dist = np.empty(shape, np.uint16), np.empty(shape, np.uint16)
    xs, ys, zs = (np.empty(shape, np.int16) for _ in range(3))
    cc, cr = [], []
    for i, child in enumerate(ss_frames.spawn(n)):
        f = render_frame(rm, table, world[i], np.random.default_rng(child), cfg, rays)
        amp[i], dist[i], xs[i], ys[i], zs[i] = f.amplitude, f.distance, f.x, f.y, f.z
        c, r = filter_points(f.amplitude, f.distance, f.x, f.y, f.z, mount=cfg.mount)
        cc.append(c)
        cr.append(r)
    return ToFTravel(
        name, path, seed, amp, dist, xs, ys, zs, _to_start_frame(odo_world),
        _to_start_frame(world), world, cc, cr, profile_name(cfg),
    )  # fmt: skip


def simulate_tof_walk(
    room: str | int,
    path: str,
    out_dir: str | Path,
    seed: int = 0,
    max_frames: int | None = None,
    overwrite: bool = False,
    config: ToFWalkConfig | None = None,
    *,
    profile: str | None = None,
) -> Path:
    """Simulate a walk and write it in the format of appendix E.2 plus ``walk.json``.

    ``config``/``profile`` as in :func:`simulate_tof_travel`; ``walk.json`` records both the
    profile's name and the full config.
    """
    from cinav.datasets.tof_walk import write_tof_walk
    from cinav.io import atomic_write_json

    cfg = _resolve(config, profile)
    t = simulate_tof_travel(room, path, seed, max_frames, cfg)
    folder = write_tof_walk(
        out_dir, amplitudes=t.amplitudes, distances=t.distances, x=t.x, y=t.y, z=t.z,
        odometry=t.odometry, true_poses=t.true_poses, clouds_camera=t.clouds_camera,
        clouds_robot=t.clouds_robot, overwrite=overwrite,
    )  # fmt: skip
    d = t.world_poses
    meta = {
        "generator": "cinav.simulate.tof_walk",
        "room": t.room,
        "path": t.path,
        "seed": seed,
        "max_frames": max_frames,
        "profile": t.profile,
        "frames": len(t),
        "length_m": float(np.linalg.norm(np.diff(d[:, :2], axis=0), axis=1).sum()),
        "final_odometry_error_mm": float(np.linalg.norm(t.odometry[-1, :2] - t.true_poses[-1, :2])),
        "config": cfg.to_dict(),
    }
    atomic_write_json(Path(folder) / "walk.json", meta)
    return Path(folder)
