"""Closed-loop episodes of the hose-transport task (thesis 4.2.1, Algorithms 4.1, 4.2 and C.1).

One episode is the thesis's experiment of figure 4.5 with the rig replaced by the simulator:
a random start within the restrictions of 4.2.1 (:func:`cinav.hose.task.random_start`), then,
every camera frame (10 Hz): the overhead camera renders the true state
(:func:`cinav.hose.camera.render`), Algorithm 4.1 finds the robots and the hose segments in the
image and eq. 4.2 gives their curvatures (:func:`cinav.hose.perception.perceive`, with the
previous frame's boxes), Algorithm 4.2 decides the speed levels and headings from the image
curvatures and the leader's compass (:class:`cinav.hose.control.Controller`), the commands go
through the radio of Algorithm C.1 (:class:`~cinav.hose.radio.Transmitter`, a lossy
:class:`~cinav.hose.radio.Channel`) to each robot's :class:`~cinav.hose.control.RobotFirmware`,
whose wheel set-points drive the physics (:class:`cinav.hose.physics.HoseSimulator`) between
frames.

Decisions where the thesis is silent:

* The controller gets the *image* curvatures: the thesis computes eq. 4.2 on the image
  ("``d_h`` ... distance in pixels", 4.3.3) and its thresholds 0.15 / 0.30 are image values.
  The floor curvatures are kept and reported beside them. It also gets the floor distances
  of the perceived robots (centroids through the homography of the plane at half their
  height) for cinav's optional check on *fast* (``ControlParams.fast_min_chord``, off by
  default: e.g. 0.85, no *fast* for a follower closer than 0.85 m to the robot ahead on the
  1 m of hose between them).
* Starts: each random start is left to come to rest with the robots braked before the
  episode (``settle_s``, :func:`cinav.hose.task.settle`): a real cable lies only in shapes
  its floor friction holds, and the stiff 1 cm cable drawn into a tight fold otherwise
  springs across itself within the first half second.
* Loops: the hose crossing itself at a frame (``loops``, any two non-adjacent segments) is
  split into folds at a bearing, crossings under a robot's body and crossings on the open
  floor (``loops_away_from_bearings``, ``loops_on_floor``, ``loop_frames``).
* The firmware runs at ``firmware_period_s`` (50 Hz): it reads the bytes that have arrived on
  the channel by then, its compass, and sets the wheel servos; the physics runs at ``dt``
  between two firmware ticks.
* Stopping (4.2.1: "The leader reaches a stated goal or goes out of the camera's field of
  view"): goal reached (leader x ≥ ``goal_x``), the leader's centre leaves the image, or the
  time limit.
* ``stops``: the number of times a follower's firmware went from moving to stopped (a stop
  *episode*, not a count of the stop packets it executed: the controller's periodic refresh
  re-sends the current level, so executed stop commands count refreshes too; both are
  reported, the executed count as ``stop_commands_executed``).
* Curvature error: |perceived − true| in the image, over the frames where both are defined;
  the truth is :func:`cinav.hose.perception.true_curvature` of the state the frame shows.
* Real-time factor: simulated time over the wall time of the loop (render, perceive,
  control + radio, physics); the evaluation's own work (true curvatures, metrics, recording)
  is timed apart and left out.
"""

from __future__ import annotations

import io
import math
import numbers
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from cinav._checks import check_random_state, check_real
from cinav.errors import ConfigError, InputError
from cinav.hose.camera import OverheadCamera, render, render_overlay
from cinav.hose.control import Controller, ControlParams, RobotFirmware, ScriptedHand
from cinav.hose.metrics import EpisodeMetrics
from cinav.hose.perception import PerceptionParams, perceive, true_curvature
from cinav.hose.physics import HoseSimulator, PhysicsParams
from cinav.hose.radio import SPEED_COMMANDS, Channel, Transmitter
from cinav.hose.task import goal_reached, random_start

__all__ = [
    "BACKENDS",
    "EpisodeConfig",
    "EpisodeResult",
    "episode_gif",
    "figure_4_5",
    "run_episode",
    "run_episodes",
]

BACKENDS = ("default", "mujoco")
STAGES = ("render", "perceive", "control_radio", "physics")
_MUJOCO_HINT = (
    "install the optional MuJoCo backend: pip install 'cinav[mujoco]' (MuJoCo >= 4.0; its "
    "renderer needs Debian's libosmesa6 or libegl1)"
)


@dataclass(frozen=True)
class EpisodeConfig:
    """Parameters of a closed-loop episode.

    Attributes
    ----------
    dt : float
        Physics step (s).
    camera_hz : float
        Camera frame rate (the thesis's control loop runs once per frame); ``1 / camera_hz``
        must be a whole number of firmware periods, and those of physics steps.
    firmware_period_s : float
        Period of the robots' firmware loop (radio bytes in, compass, wheel set-points).
    goal_x : float
        The goal line (m, 4.2.1).
    time_limit_s : float
        The episode fails when the goal is not reached within this time.
    loss, corruption, latency_s : float
        The radio channel (:class:`cinav.hose.radio.Channel`); with ``corruption > 0`` the
        packets carry the CRC-8 field on both sides.
    control : ControlParams
        Algorithm 4.2's thresholds and speeds, the firmware's heading loop.
    hand_waypoints : tuple of (time_s, heading_rad)
        The leader's heading by hand (:class:`ScriptedHand`); empty: straight along +x.
    hand_interpolate : bool
        Turn the hand's knob smoothly between waypoints.
    renderer, physics : {'default', 'mujoco'}
        The renderer and the physics; ``'mujoco'`` needs the optional MuJoCo backend
        (``cinav.hose.mujoco_backend``).
    record_frames : bool
        Keep overlay frames (figure 4.5's overlays) for :func:`episode_gif` and
        :func:`figure_4_5`.
    record_every_s : float
        Interval between recorded frames.
    physics_params : PhysicsParams, optional
        The default physics' constants (``dt`` is taken from this config).
    perception_params : PerceptionParams, optional
    start_limits : tuple of (name, value)
        Overrides of :class:`cinav.hose.task.StartLimits`.
    settle_s : float
        Each random start is first left to come to rest in the default physics, robots braked,
        for up to this long, and redrawn unless it then still meets the restrictions
        (:func:`cinav.hose.task.settle`; a real cable lies only in shapes its floor friction
        holds); 0: the drawn shapes as they are.
    """

    dt: float = 0.005
    camera_hz: float = 10.0
    firmware_period_s: float = 0.02
    goal_x: float = 1.8
    time_limit_s: float = 180.0
    loss: float = 0.0
    corruption: float = 0.0
    latency_s: float = 0.0
    control: ControlParams = field(default_factory=ControlParams)
    hand_waypoints: tuple[tuple[float, float], ...] = ()
    hand_interpolate: bool = False
    renderer: str = "default"
    physics: str = "default"
    record_frames: bool = False
    record_every_s: float = 1.0
    physics_params: PhysicsParams | None = None
    perception_params: PerceptionParams | None = None
    start_limits: tuple[tuple[str, Any], ...] = ()
    settle_s: float = 2.0

    def __post_init__(self) -> None:
        dt = check_real("dt", self.dt, low=1e-4, high=0.05)
        hz = check_real("camera_hz", self.camera_hz, low=0.1, high=1000.0)
        fw = check_real("firmware_period_s", self.firmware_period_s, low=dt, high=10.0)
        if dt <= 0 or hz <= 0:
            raise ConfigError(f"dt, camera_hz: expected numbers > 0, got {self.dt}, {hz}")
        for name, ratio in (
            ("firmware_period_s / dt", fw / dt),
            ("1 / (camera_hz * firmware_period_s)", 1.0 / (hz * fw)),
        ):
            if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
                raise ConfigError(f"{name}: expected a whole number >= 1, got {ratio:.6g}")
        check_real("goal_x", self.goal_x, low=-math.inf)
        if check_real("time_limit_s", self.time_limit_s) <= 0:
            raise ConfigError(f"time_limit_s: expected a number > 0, got {self.time_limit_s!r}")
        check_real("loss", self.loss, high=1.0)
        check_real("corruption", self.corruption, high=1.0)
        check_real("latency_s", self.latency_s, high=10.0)
        check_real("settle_s", self.settle_s, high=60.0)
        if check_real("record_every_s", self.record_every_s) <= 0:
            raise ConfigError(f"record_every_s: expected a number > 0, got {self.record_every_s}")
        if not isinstance(self.control, ControlParams):
            raise ConfigError(f"control: expected a ControlParams, got {self.control!r}")
        for name in ("renderer", "physics"):
            if getattr(self, name) not in BACKENDS:
                raise ConfigError(
                    f"{name}: expected one of {BACKENDS}, got {getattr(self, name)!r}"
                )
        if self.physics_params is not None and not isinstance(self.physics_params, PhysicsParams):
            raise ConfigError(
                f"physics_params: expected a PhysicsParams, got {self.physics_params!r}"
            )
        if self.perception_params is not None and not isinstance(
            self.perception_params, PerceptionParams
        ):
            raise ConfigError(
                f"perception_params: expected a PerceptionParams, got {self.perception_params!r}"
            )
        try:
            ScriptedHand(list(self.hand_waypoints))
        except InputError as exc:
            raise ConfigError(f"hand_{exc}") from None
        if not isinstance(self.start_limits, tuple):
            raise ConfigError(
                f"start_limits: expected a tuple of (name, value) pairs, got {self.start_limits!r}"
            )

    @property
    def steps_per_tick(self) -> int:
        """Physics steps per firmware tick."""
        return round(self.firmware_period_s / self.dt)

    @property
    def ticks_per_frame(self) -> int:
        """Firmware ticks per camera frame."""
        return round(1.0 / (self.camera_hz * self.firmware_period_s))

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["control"] = asdict(self.control)
        d["physics_params"] = None if self.physics_params is None else asdict(self.physics_params)
        d["perception_params"] = (
            None if self.perception_params is None else asdict(self.perception_params)
        )
        return d


@dataclass
class EpisodeResult:
    """What one episode measured (see the module docstring for the definitions).

    Attributes
    ----------
    seed : object
        The seed the episode ran with.
    goal_reached : bool
    end_reason : str
        ``'goal'``, ``'out_of_view'`` or ``'time_limit'``.
    time_to_goal_s : float or None
        Simulated time at which the leader reached the goal (None if not reached).
    sim_time_s, wall_time_s, realtime_factor : float
        Simulated time, wall time of the loop's four stages, and their ratio.
    frames : int
        Camera frames processed.
    detection_rate : float
        Fraction of frames with both hose segments found.
    curvature_error_mean, curvature_error_max : float
        |perceived − true| image curvature (eq. 4.2), both segments pooled; NaN if never
        both defined.
    curvature_floor_error_mean, curvature_floor_error_max : float
        The same on the floor (perceived through the homography vs the true hose nodes).
    fraction_in_band : list of float
        Per follower, fraction of frames with its true floor curvature in (0.15, 0.30).
    stops : list of int
        Per follower, transitions from moving to stopped.
    stop_commands_executed : list of int
        Per follower, stop commands its firmware executed (refreshes included).
    commands_sent, packets_lost : int
        Commands the controller queued; packets the channel lost.
    metrics : dict
        :meth:`cinav.hose.metrics.EpisodeMetrics.summary` (forces, strain, distance, loops).
    loops : bool
        Whether the hose crossed itself at any frame (the strict count: any two non-adjacent
        segments of the chain).
    loops_away_from_bearings : bool
        Whether it crossed itself at a frame where some crossing is not a kink at a bearing
        (both segments within ``_KINK_SEGMENTS`` segments of the same robot's node: the hose
        folding under a robot, which the free-rotating bearing allows, rather than a loop
        on the floor).
    loops_on_floor : bool
        Whether, at some frame, a crossing is neither such a bearing fold nor under a robot
        (the crossing point inside a robot's footprint: the hose passing under the body, which
        the physics without robot–hose contact allows): a loop lying on the open floor.
    loop_frames : dict
        Frames with a crossing (``'any'``), with only bearing folds (``'bearing_folds_only'``)
        and with a crossing on the open floor (``'on_floor'``).
    timings_ms : dict
        Mean milliseconds per frame of each stage (and ``evaluation``).
    start, end : dict
        Robots (x, y, θ) and hose nodes at the start and at the end.
    trace : dict
        Per frame: time, leader x, perceived and true curvatures, speed levels.
    frames_recorded : list of (t, ndarray)
        Overlay frames when ``record_frames``.
    """

    seed: Any
    goal_reached: bool
    end_reason: str
    time_to_goal_s: float | None
    sim_time_s: float
    wall_time_s: float
    realtime_factor: float
    frames: int
    detection_rate: float
    curvature_error_mean: float
    curvature_error_max: float
    curvature_floor_error_mean: float
    curvature_floor_error_max: float
    fraction_in_band: list[float]
    stops: list[int]
    stop_commands_executed: list[int]
    commands_sent: int
    packets_lost: int
    metrics: dict[str, Any]
    loops: bool
    loops_away_from_bearings: bool
    loops_on_floor: bool
    loop_frames: dict[str, int]
    timings_ms: dict[str, float]
    start: dict[str, Any]
    end: dict[str, Any]
    trace: dict[str, Any] = field(default_factory=dict, repr=False)
    frames_recorded: list[tuple[float, np.ndarray]] = field(default_factory=list, repr=False)

    def as_dict(self, *, trace: bool = False) -> dict[str, Any]:
        """JSON-ready numbers (NaN kept as float NaN); the per-frame trace only if asked."""
        d = {k: v for k, v in asdict(self).items() if k not in ("trace", "frames_recorded")}
        d["seed"] = _seed_repr(self.seed)
        if trace:
            d["trace"] = self.trace
        return d


_KINK_SEGMENTS = 3


def _crossing_pairs(hose: np.ndarray) -> list[tuple[int, int]]:
    """Pairs (j, k), k >= j + 2, of hose segments whose closed segments intersect."""
    a, b = hose[:-1], hose[1:]
    pairs = []
    for j in range(len(a) - 2):
        k = np.arange(j + 2, len(a))
        ok = _segments_meet(a[j], b[j], a[k], b[k])
        pairs += [(j, int(kk)) for kk in k[ok]]
    return pairs


def _segments_meet(p1, p2, q1, q2) -> np.ndarray:
    def orient(a, b, c):
        return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (
            c[..., 0] - a[..., 0]
        )

    d1, d2 = orient(p1, p2, q1), orient(p1, p2, q2)
    d3, d4 = orient(q1, q2, p1), orient(q1, q2, p2)
    return (d1 * d2 <= 0) & (d3 * d4 <= 0)


def _crossing_kinds(state) -> tuple[bool, bool]:
    """Whether the hose crosses itself only in folds at bearings, and whether on the open floor.

    A crossing ``(j, k)`` is a *bearing fold* when both segments lie within ``_KINK_SEGMENTS``
    segments of the same robot's node, *under a robot* when the crossing point lies inside a
    robot's footprint, and *on the floor* otherwise. Returns ``(all folds, any on floor)``;
    ``(False, False)`` without a crossing.
    """
    hose = np.asarray(state.hose, dtype=float)
    pairs = _crossing_pairs(hose)
    if not pairs:
        return False, False
    geom = state.geometry
    nodes = geom.attach_nodes

    def near(seg: int, node: int) -> bool:
        return node - _KINK_SEGMENTS <= seg < node + _KINK_SEGMENTS

    folds = [any(near(j, n) and near(k, n) for n in nodes) for j, k in pairs]
    robots = np.asarray(state.robots, dtype=float)
    c, s = np.cos(robots[:, 2]), np.sin(robots[:, 2])
    on_floor = False
    for (j, k), fold in zip(pairs, folds, strict=True):
        if fold:
            continue
        p = _intersection(hose[j], hose[j + 1], hose[k], hose[k + 1])
        rel = p - robots[:, :2]
        fwd = rel[:, 0] * c + rel[:, 1] * s
        lat = rel[:, 1] * c - rel[:, 0] * s
        under = (np.abs(fwd) <= geom.robot_length_m / 2) & (np.abs(lat) <= geom.robot_width_m / 2)
        if not under.any():
            on_floor = True
            break
    return all(folds), on_floor


def _intersection(p1, p2, q1, q2) -> np.ndarray:
    """A point common to the closed segments p1-p2 and q1-q2 (known to meet)."""
    r, d = p2 - p1, q2 - q1
    den = r[0] * d[1] - r[1] * d[0]
    if abs(den) < 1e-15:  # collinear overlap: an end point of one inside the other
        return 0.5 * (p1 + p2) if np.allclose(p1, p2) else q1
    t = ((q1[0] - p1[0]) * d[1] - (q1[1] - p1[1]) * d[0]) / den
    return p1 + min(max(t, 0.0), 1.0) * r


def _floor_chords(centroids: np.ndarray, cam: OverheadCamera, z: float) -> np.ndarray:
    """Floor distances ``d_r`` (m) of the perceived robot pairs (0-1, 1-2); NaN if unseen.

    The centroids are mapped through the homography of the plane at half the robots' height
    (where perception takes them, :class:`~cinav.hose.perception.PerceptionParams`).
    """
    cents = np.asarray(centroids, dtype=float)
    ok = np.isfinite(cents).all(axis=1)
    xy = np.full((len(cents), 2), np.nan)
    if ok.any():
        xy[ok] = cam.image_to_floor(cents[ok], z=z)
    return np.hypot(*(xy[:-1] - xy[1:]).T)


def _seed_repr(seed: Any) -> Any:
    if isinstance(seed, (list, tuple)):
        return [int(s) for s in seed]
    if isinstance(seed, numbers.Integral):
        return int(seed)
    return repr(seed)


def _backends(config: EpisodeConfig):
    sim_cls, render_fn = HoseSimulator, render
    if config.physics == "mujoco" or config.renderer == "mujoco":
        try:
            from cinav.hose.mujoco_backend import MujocoHoseSimulator, render_mujoco
        except ImportError as exc:
            which = "physics" if config.physics == "mujoco" else "renderer"
            raise ConfigError(
                f"{which}: 'mujoco' is not available ({exc}); {_MUJOCO_HINT}"
            ) from None
        if config.physics == "mujoco":
            sim_cls = MujocoHoseSimulator
        if config.renderer == "mujoco":
            render_fn = render_mujoco
    return sim_cls, render_fn


def run_episode(config: EpisodeConfig | None = None, seed: Any = 0) -> EpisodeResult:
    """Run one closed-loop episode of the hose transport (thesis 4.2.1, figure 4.5).

    Parameters
    ----------
    config : EpisodeConfig, optional
    seed : int, sequence of int or numpy.random.Generator
        Seeds the start, the compasses, the channel and the sensor noise (through
        ``numpy.random.default_rng``): the same seed gives the same episode.

    Returns
    -------
    EpisodeResult

    Raises
    ------
    ConfigError
        For a bad config or seed, or a MuJoCo backend asked for and not installed.

    Notes
    -----
    See the module docstring for the loop and the definitions of the metrics. OpenCV runs
    single-threaded during the episode (its threads cost more than they give on 640×480 frames,
    and they would fight parallel episodes); the previous setting is restored.
    """
    import cv2

    cfg = EpisodeConfig() if config is None else config
    if not isinstance(cfg, EpisodeConfig):
        raise ConfigError(f"config: expected an EpisodeConfig, got {type(cfg).__name__}")
    sim_cls, render_fn = _backends(cfg)
    gen = check_random_state(seed, "seed")
    s_start, s_sim, s_chan, s_render = (int(s) for s in gen.integers(0, 2**63 - 1, 4))
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        return _loop(cfg, seed, sim_cls, render_fn, s_start, s_sim, s_chan, s_render)
    finally:
        cv2.setNumThreads(threads)


def _loop(cfg, seed, sim_cls, render_fn, s_start, s_sim, s_chan, s_render) -> EpisodeResult:
    pparams = PhysicsParams(
        **{**(asdict(cfg.physics_params) if cfg.physics_params else {}), "dt": cfg.dt}
    )
    start = random_start(s_start, settle_s=cfg.settle_s, physics=pparams, **dict(cfg.start_limits))
    sim = sim_cls(start, pparams, random_state=s_sim)
    cam = OverheadCamera()
    render_rng = np.random.default_rng(s_render)
    check = cfg.corruption > 0
    hand = ScriptedHand(list(cfg.hand_waypoints), interpolate=cfg.hand_interpolate)
    controller = Controller(cfg.control, 3, hand=hand)
    tx = Transmitter([Controller.radio_id(r) for r in range(3)], check=check)
    channel = Channel(cfg.loss, cfg.corruption, cfg.latency_s, random_state=s_chan)
    firmware = [RobotFirmware(Controller.radio_id(r), cfg.control, check=check) for r in range(3)]
    metrics = EpisodeMetrics()
    robot_z = (cfg.perception_params or PerceptionParams()).robot_height_m / 2.0

    max_frames = math.ceil(cfg.time_limit_s * cfg.camera_hz - 1e-9)
    record_every = max(1, round(cfg.record_every_s * cfg.camera_hz))
    stage = dict.fromkeys((*STAGES, "evaluation"), 0.0)
    err_img: list[float] = []
    err_floor: list[float] = []
    detected = 0
    stops = [0, 0]
    moving = [False, False]
    trace: dict[str, list] = {
        "t": [], "leader_x": [], "curvature": [], "curvature_true": [], "curvature_floor": [],
        "levels": [], "chords": [],
    }  # fmt: skip
    recorded: list[tuple[float, np.ndarray]] = []
    loop_frames = kink_frames = floor_frames = 0
    previous = None
    end_reason = "time_limit"
    time_to_goal = None
    frames = 0
    state = sim.state
    clock = time.perf_counter
    for frame in range(max_frames + 1):
        state = sim.state
        t = round(float(state.t), 9)  # the physics adds dt: drop the float drift
        t0 = clock()
        before = metrics.states_with_crossings
        metrics.update(state)
        if metrics.states_with_crossings > before:
            folds_only, floor_crossing = _crossing_kinds(state)
            loop_frames += 1
            kink_frames += folds_only
            floor_frames += floor_crossing
        stage["evaluation"] += clock() - t0
        if goal_reached(state, cfg.goal_x):
            end_reason, time_to_goal = "goal", t
            break
        uv = cam.floor_to_image(state.robots[:1, :2])[0]
        if not (0 <= uv[0] < cam.width and 0 <= uv[1] < cam.height):
            end_reason = "out_of_view"
            break
        if frame == max_frames:
            break
        frames += 1

        t0 = clock()
        image = render_fn(state, cam, rng=render_rng)
        t1 = clock()
        perc = perceive(image, previous, cam, cfg.perception_params)
        previous = perc
        t2 = clock()
        c_true, c_floor_true = true_curvature(state, cam)
        t3 = clock()
        stage["render"] += t1 - t0
        stage["perceive"] += t2 - t1
        stage["evaluation"] += t3 - t2

        t0 = clock()
        chords = _floor_chords(perc.centroids, cam, robot_z)
        for rid, command, params in controller.step(
            perc.curvature, sim.compass(0), t, chords=chords
        ):
            tx.send(rid, command, params)
        for packet in tx.next_packets():
            channel.transmit(packet, t)
        stage["control_radio"] += clock() - t0

        t0 = clock()
        found = np.isfinite(perc.curvature)
        detected += bool(found.all())
        ok = found & np.isfinite(c_true)
        err_img.extend(np.abs(perc.curvature[ok] - c_true[ok]).tolist())
        okf = np.isfinite(perc.curvature_floor) & np.isfinite(c_floor_true)
        err_floor.extend(np.abs(perc.curvature_floor[okf] - c_floor_true[okf]).tolist())
        trace["t"].append(t)
        trace["leader_x"].append(float(state.robots[0, 0]))
        trace["curvature"].append(perc.curvature.tolist())
        trace["curvature_true"].append(c_true.tolist())
        trace["curvature_floor"].append(perc.curvature_floor.tolist())
        trace["levels"].append(list(controller.levels))
        trace["chords"].append(chords.tolist())
        if cfg.record_frames and frame % record_every == 0:
            recorded.append((t, render_overlay(image, perc, list(controller.states))))
        stage["evaluation"] += clock() - t0

        for tick in range(cfg.ticks_per_frame):
            t_tick = t + tick * cfg.firmware_period_s
            t0 = clock()
            data = channel.receive(t_tick)
            if data:
                for fw in firmware:
                    fw.feed(data)
            setpoints = np.array([fw.setpoints(sim.compass(r)) for r, fw in enumerate(firmware)])
            for k in (1, 2):
                now = firmware[k].level != "stop"
                stops[k - 1] += int(moving[k - 1] and not now)
                moving[k - 1] = now
            t1 = clock()
            sim.step(setpoints, cfg.steps_per_tick)
            stage["control_radio"] += t1 - t0
            stage["physics"] += clock() - t1

    wall = sum(stage[s] for s in STAGES)
    sim_time = round(float(state.t), 9)
    summary = metrics.summary()
    stop_cmd = SPEED_COMMANDS["stop"]
    return EpisodeResult(
        seed=seed,
        goal_reached=end_reason == "goal",
        end_reason=end_reason,
        time_to_goal_s=time_to_goal,
        sim_time_s=sim_time,
        wall_time_s=wall,
        realtime_factor=sim_time / wall if wall > 0 else math.nan,
        frames=frames,
        detection_rate=detected / frames if frames else math.nan,
        curvature_error_mean=float(np.mean(err_img)) if err_img else math.nan,
        curvature_error_max=float(np.max(err_img)) if err_img else math.nan,
        curvature_floor_error_mean=float(np.mean(err_floor)) if err_floor else math.nan,
        curvature_floor_error_max=float(np.max(err_floor)) if err_floor else math.nan,
        fraction_in_band=[float(v) for v in summary["fraction_in_band"]],
        stops=stops,
        stop_commands_executed=[
            sum(1 for c, _ in firmware[k].executed if c == stop_cmd) for k in (1, 2)
        ],
        commands_sent=int(tx.sent_commands),
        packets_lost=int(channel.stats["lost"]),
        metrics=summary,
        loops=bool(summary["max_self_crossings"] > 0),
        loops_away_from_bearings=loop_frames > kink_frames,
        loops_on_floor=floor_frames > 0,
        loop_frames={
            "any": loop_frames,
            "bearing_folds_only": kink_frames,
            "on_floor": floor_frames,
        },
        timings_ms={k: 1000.0 * v / max(frames, 1) for k, v in stage.items()},
        start={"robots": start.robots.tolist(), "hose": start.hose.tolist()},
        end={"robots": state.robots.tolist(), "hose": state.hose.tolist()},
        trace=trace,
        frames_recorded=recorded,
    )


def _nanmean(values: list[float]) -> float:
    arr = np.asarray([v for v in values if v is not None], dtype=float)
    arr = arr[np.isfinite(arr)]
    return float(arr.mean()) if arr.size else math.nan


def run_episodes(
    config: EpisodeConfig | None = None,
    n: int = 20,
    seed: int = 0,
    *,
    progress: Any = None,
    keep: bool = False,
    record: Sequence[int] = (),
) -> dict[str, Any]:
    """Run ``n`` episodes from random starts; episode ``k`` runs with seed ``(seed, k)``.

    Parameters
    ----------
    config : EpisodeConfig, optional
    n : int
        Number of episodes (≥ 1).
    seed : int
        Base seed (≥ 0): ``run_episode(config, (seed, k))`` repeats episode ``k`` alone.
    progress : callable, optional
        Called as ``progress(k, result)`` after each episode.
    keep : bool
        Also return the :class:`EpisodeResult` objects under ``'results'`` (for figures).
    record : sequence of int
        Episodes run with ``record_frames=True`` (recording changes nothing else); their
        results are returned under ``'recorded'`` (index → :class:`EpisodeResult`).

    Returns
    -------
    dict
        ``episodes``, ``goal_reached_rate``, ``loops`` (episodes whose hose crossed itself),
        ``goal_without_loop_rate``, ``loops_away_from_bearings`` and ``loops_on_floor``
        (episodes with such crossings, :class:`EpisodeResult`), ``goal_without_floor_loop_rate``,
        ``curvature_error_mean`` (mean of the episodes' means),
        ``curvature_error_max``, ``detection_rate``, ``realtime_factor`` (total simulated time
        over total loop wall time), ``time_to_goal_mean_s``, ``stops_mean``, mean per-stage
        timings, ``config`` and the per-episode records under ``records``.
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1:
        raise ConfigError(f"n: expected an int >= 1, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ConfigError(f"seed: expected an int >= 0, got {seed!r}")
    cfg = EpisodeConfig() if config is None else config
    rec_cfg = replace(cfg, record_frames=True)
    results = []
    for k in range(int(n)):
        res = run_episode(rec_cfg if k in record else cfg, (int(seed), k))
        results.append(res)
        if progress is not None:
            progress(k, res)
    sim = sum(r.sim_time_s for r in results)
    wall = sum(r.wall_time_s for r in results)
    frames = max(sum(r.frames for r in results), 1)
    timings = {
        key: sum(r.timings_ms[key] * r.frames for r in results) / frames
        for key in results[0].timings_ms
    }
    out: dict[str, Any] = {
        "episodes": len(results),
        "seed": int(seed),
        "goal_reached_rate": sum(r.goal_reached for r in results) / len(results),
        "loops": sum(r.loops for r in results),
        "goal_without_loop_rate": sum(r.goal_reached and not r.loops for r in results)
        / len(results),
        "loops_away_from_bearings": sum(r.loops_away_from_bearings for r in results),
        "loops_on_floor": sum(r.loops_on_floor for r in results),
        "goal_without_floor_loop_rate": sum(
            r.goal_reached and not r.loops_on_floor for r in results
        )
        / len(results),
        "curvature_error_mean": _nanmean([r.curvature_error_mean for r in results]),
        "curvature_error_max": float(np.nanmax([r.curvature_error_max for r in results]))
        if any(np.isfinite(r.curvature_error_max) for r in results)
        else math.nan,
        "curvature_floor_error_mean": _nanmean([r.curvature_floor_error_mean for r in results]),
        "detection_rate": _nanmean([r.detection_rate for r in results]),
        "realtime_factor": sim / wall if wall > 0 else math.nan,
        "time_to_goal_mean_s": _nanmean([r.time_to_goal_s for r in results]),
        "stops_mean": _nanmean([sum(r.stops) for r in results]),
        "fraction_in_band_mean": [
            _nanmean([r.fraction_in_band[i] for r in results]) for i in range(2)
        ],
        "peak_attachment_force_max_n": max(
            max(r.metrics["peak_attachment_force_n"]) for r in results
        ),
        "max_hose_strain": max(r.metrics["max_hose_strain"] for r in results),
        "min_robot_distance_m": min(r.metrics["min_robot_distance_m"] for r in results),
        "end_reasons": {
            reason: sum(r.end_reason == reason for r in results)
            for reason in ("goal", "out_of_view", "time_limit")
        },
        "timings_ms": timings,
        "config": cfg.as_dict(),
        "records": [r.as_dict() for r in results],
    }
    if keep:
        out["results"] = results
    if record:
        out["recorded"] = {k: results[k] for k in record if 0 <= k < len(results)}
    return out


def _pick(frames: list[tuple[float, np.ndarray]], k: int) -> list[tuple[float, np.ndarray]]:
    if len(frames) <= k:
        return list(frames)
    idx = np.round(np.linspace(0, len(frames) - 1, k)).astype(int)
    return [frames[i] for i in idx]


def episode_gif(result: EpisodeResult, *, scale: float = 0.5, fps: float | None = None) -> bytes:
    """An animated GIF of an episode's recorded overlay frames (Pillow), downsampled.

    Parameters
    ----------
    result : EpisodeResult
        Of an episode run with ``record_frames=True``.
    scale : float
        Size factor of the frames (0.5: 320 × 240).
    fps : float, optional
        Frames per second of the GIF; default real time times 4.

    Raises
    ------
    ConfigError
        When the episode recorded no frames.
    """
    from PIL import Image

    frames = result.frames_recorded
    if not frames:
        raise ConfigError("result: no recorded frames; run the episode with record_frames=True")
    scale = check_real("scale", scale, low=0.05, high=1.0)
    h, w = frames[0][1].shape[:2]
    size = (max(1, int(w * scale)), max(1, int(h * scale)))
    images = [Image.fromarray(img).resize(size, Image.Resampling.BILINEAR) for _, img in frames]
    if fps is None:
        dt = frames[1][0] - frames[0][0] if len(frames) > 1 else 1.0
        fps = 4.0 / max(dt, 1e-3)
    duration = round(1000.0 / check_real("fps", fps, low=0.1, high=100.0))
    buf = io.BytesIO()
    images[0].save(
        buf, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0
    )
    return buf.getvalue()


def figure_4_5(
    result: EpisodeResult, *, n_frames: int = 6, times: Sequence[float] | None = None
) -> bytes:
    """A strip of overlay frames of an episode, like the thesis's figure 4.5 (PNG).

    Figure 4.5 shows six frames of one realisation, the robots marked with their state and the
    hose segments in red. Here: the recorded frames nearest to ``times`` (s), or ``n_frames``
    frames spread evenly over the recorded ones.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cinav.viz import png_bytes

    frames = result.frames_recorded
    if not frames:
        raise ConfigError("result: no recorded frames; run the episode with record_frames=True")
    if times is None:
        frames = _pick(frames, n_frames)
    else:
        stamps = np.array([t for t, _ in frames])
        frames = [frames[int(np.argmin(np.abs(stamps - float(t))))] for t in times]
    # crop to the task area's floor (4.2.1) seen by the default camera, with margins for the
    # robots' height and the labels above them
    h, w = frames[0][1].shape[:2]
    cam = OverheadCamera()
    if (h, w) == (cam.height, cam.width):
        corners = cam.floor_to_image(np.array([[-1.2, -0.6], [2.1, -0.6], [2.1, 0.6], [-1.2, 0.6]]))
        u0, v0 = np.maximum(corners.min(axis=0) - np.array([30, 70]), 0).astype(int)
        u1, v1 = np.minimum(corners.max(axis=0) + np.array([30, 15]), [w, h]).astype(int)
    else:
        u0, v0, u1, v1 = 0, 0, w, h
    ncols = 2 if len(frames) > 1 else 1
    nrows = math.ceil(len(frames) / ncols)
    aspect = (v1 - v0) / (u1 - u0)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(6.0 * ncols, 6.0 * aspect * nrows + 0.35 * nrows), squeeze=False
    )
    for j, ax in enumerate(axes.ravel()):
        ax.axis("off")
        if j < len(frames):
            t, img = frames[j]
            ax.imshow(img[v0:v1, u0:u1])
            ax.set_title(f"({chr(ord('a') + j)}) t = {t:.1f} s", fontsize=9)
    fig.tight_layout()
    return png_bytes(fig, dpi=100)
