"""The closed loop of the hose transport, one camera frame at a time (4.2.1, Alg. 4.1, 4.2, C.1).

:class:`HoseLoop` is the system of figure 4.5 with the rig replaced by the simulator, as one
object with a per-frame :meth:`HoseLoop.step`: the overhead camera renders the true state
(:func:`cinav.hose.camera.render`), Algorithm 4.1 finds the robots and the hose segments in the
image and eq. 4.2 gives their curvatures (:func:`cinav.hose.perception.perceive`, with the
previous frame's boxes), Algorithm 4.2 decides the speed levels and headings from the image
curvatures and the leader's compass (:class:`cinav.hose.control.Controller`), the commands go
through the radio of Algorithm C.1 (:class:`~cinav.hose.radio.Transmitter`, a lossy
:class:`~cinav.hose.radio.Channel`) to each robot's :class:`~cinav.hose.control.RobotFirmware`,
whose wheel set-points drive the physics (:class:`cinav.hose.physics.HoseSimulator`) until the
next frame. The batch episodes (:func:`cinav.hose.episode.run_episode`) and the control
station (:mod:`cinav.hose.station`, thesis C.4.3, figure C.18) call the same step
(:meth:`FrameLoop.step`), which :class:`RigLoop` also runs on the real rig: a frame grabbed
from the global camera instead of rendered, the packets written to the radio's serial port
instead of the simulated channel, no physics. The station may change the control parameters,
the leader's heading, the radio's copies, the region of interest and the camera model between
steps, pause (not call it), single-step, reset to a new random start and stop the robots at
once (:meth:`FrameLoop.emergency_stop`).

Decisions where the thesis is silent:

* The controller gets the *image* curvatures: the thesis computes eq. 4.2 on the image
  ("``d_h`` ... distance in pixels", 4.3.3) and its thresholds 0.15 / 0.30 are image values.
  It also gets the floor distances of the perceived robots (centroids through the homography
  of the plane at half their height) for cinav's optional check on *fast*
  (``ControlParams.fast_min_chord``, off by default).
* Starts: each random start is left to come to rest with the robots braked before the
  episode (``settle_s``, :func:`cinav.hose.task.settle`): a real cable lies only in shapes
  its floor friction holds, and the stiff 1 cm cable drawn into a tight fold otherwise
  springs across itself within the first half second.
* The firmware runs at ``firmware_period_s`` (50 Hz): it reads the bytes that have arrived on
  the channel by then, its compass, and sets the wheel servos; the physics runs at ``dt``
  between two firmware ticks.
* Stopping (4.2.1: "The leader reaches a stated goal or goes out of the camera's field of
  view"): :meth:`HoseLoop.end_reason`; the time limit is the episode driver's.
* ``stops``: the number of times a follower's firmware went from moving to stopped, counted
  at every firmware tick.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

from cinav._checks import check_int, check_random_state, check_real
from cinav.config import Config
from cinav.errors import CinavError, ConfigError, InputError
from cinav.hose.camera import OverheadCamera, render, render_overlay
from cinav.hose.control import Controller, ControlParams, RobotFirmware, ScriptedHand
from cinav.hose.perception import Perception, PerceptionParams, perceive
from cinav.hose.physics import HoseSimulator, PhysicsParams
from cinav.hose.radio import SPEED_COMMANDS, Channel, Transmitter
from cinav.hose.state import HoseState
from cinav.hose.task import MAX_TIME_LIMIT_S, StartLimits, goal_reached, random_start

__all__ = [
    "BACKENDS",
    "STAGES",
    "EpisodeConfig",
    "FrameLoop",
    "HoseLoop",
    "LoopFault",
    "RigLoop",
    "StepResult",
]

BACKENDS = ("default", "mujoco")
#: The loop's four stages, timed apart in :attr:`StepResult.timings_ms`.
STAGES = ("render", "perceive", "control_radio", "physics")
_MUJOCO_HINT = (
    "install the optional MuJoCo backend: pip install 'cinav[mujoco]' (MuJoCo >= 4.0; its "
    "renderer needs Debian's libosmesa6 or libegl1)"
)


#: The most copies of every radio command (Algorithm C.1 sends 3).
MAX_RADIO_COPIES = 100


@dataclass(frozen=True)
class EpisodeConfig(Config):
    """Parameters of the closed loop and of an episode (thesis 4.2.1).

    Attributes
    ----------
    dt : float
        Physics step (s); ``firmware_period_s`` must be a whole number of them.
    camera_hz : float
        Camera frame rate (the thesis's control loop runs once per frame); ``1 / camera_hz``
        must be a whole number of firmware periods.
    firmware_period_s : float
        Period of the robots' firmware loop (radio bytes in, compass, wheel set-points).
    goal_x : float
        The goal line (m, 4.2.1): the leader's x reaching it ends the episode.
    time_limit_s : float
        An episode fails when the goal is not reached within this time (s); at most
        :data:`MAX_TIME_LIMIT_S` (an hour).
    loss : float
        Probability that the radio channel loses a packet (:class:`cinav.hose.radio.Channel`).
    corruption : float
        Probability that a packet arrives with one error; with ``corruption > 0`` the packets
        carry the CRC-8 field on both sides.
    latency_s : float
        Channel delay from a byte's air time to its arrival (s).
    control : ControlParams
        Algorithm 4.2's thresholds and speeds, the firmware's heading loop.
    hand_waypoints : tuple of (time_s, heading_rad)
        The leader's heading by hand (:class:`ScriptedHand`); empty: straight along +x.
    hand_interpolate : bool
        Turn the hand's knob smoothly between waypoints.
    renderer : {'default', 'mujoco'}
        The renderer; ``'mujoco'`` needs the optional MuJoCo backend.
    physics : {'default', 'mujoco'}
        The physics; ``'mujoco'`` needs the optional MuJoCo backend.
    record_frames : bool
        Keep overlay frames (figure 4.5's overlays) in the episode's result, for
        :func:`cinav.viz.hose.episode_gif` and :func:`cinav.viz.hose.figure_4_5`.
    record_every_s : float
        Interval between recorded frames (s).
    physics_params : PhysicsParams, optional
        The default physics' constants (``dt`` is taken from this config).
    perception_params : PerceptionParams, optional
        Algorithm 4.1's rules (default :class:`PerceptionParams`).
    start_limits : tuple of (name, value)
        Overrides of :class:`cinav.hose.task.StartLimits` (checked here; list values become
        tuples, so that a config read back from YAML compares equal).
    settle_s : float
        Each random start is first left to come to rest in the default physics, robots braked,
        for up to this long, and redrawn unless it then still meets the restrictions
        (:func:`cinav.hose.task.settle`); 0: the drawn shapes as they are.
    radio_copies : int
        Copies the transmitter sends of every command (Algorithm C.1: "a repetition of 3 was
        enough").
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
    radio_copies: int = 3

    def __post_init__(self) -> None:
        dt = check_real("dt", self.dt, low=1e-4, high=0.05)
        hz = check_real("camera_hz", self.camera_hz, low=0.1, high=1000.0)
        fw = check_real("firmware_period_s", self.firmware_period_s, low=dt, high=10.0)
        for name, ratio in (
            ("firmware_period_s / dt", fw / dt),
            ("1 / (camera_hz * firmware_period_s)", 1.0 / (hz * fw)),
        ):
            if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
                raise ConfigError(f"{name}: expected a whole number >= 1, got {ratio:.6g}")
        check_real("goal_x", self.goal_x, low=-math.inf)
        if check_real("time_limit_s", self.time_limit_s, high=MAX_TIME_LIMIT_S) <= 0:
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
        for name, cls in (
            ("physics_params", PhysicsParams),
            ("perception_params", PerceptionParams),
        ):
            value = getattr(self, name)
            if value is not None and not isinstance(value, cls):
                raise ConfigError(f"{name}: expected a {cls.__name__}, got {value!r}")
        for name in ("hand_interpolate", "record_frames"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name}: expected a bool, got {getattr(self, name)!r}")
        try:
            ScriptedHand(list(self.hand_waypoints))
        except InputError as exc:
            raise ConfigError(f"hand_{exc}") from None
        object.__setattr__(self, "hand_waypoints", _tuples(self.hand_waypoints))
        object.__setattr__(self, "start_limits", _start_limit_pairs(self.start_limits))
        if check_int("radio_copies", self.radio_copies, low=1) > MAX_RADIO_COPIES:
            raise ConfigError(
                f"radio_copies: expected at most {MAX_RADIO_COPIES}, got {self.radio_copies!r}"
            )

    @property
    def steps_per_tick(self) -> int:
        """Physics steps per firmware tick."""
        return round(self.firmware_period_s / self.dt)

    @property
    def ticks_per_frame(self) -> int:
        """Firmware ticks per camera frame."""
        return round(1.0 / (self.camera_hz * self.firmware_period_s))

    @property
    def resolved_physics(self) -> PhysicsParams:
        """The physics' constants with this config's ``dt``."""
        base = asdict(self.physics_params) if self.physics_params is not None else {}
        return PhysicsParams(**{**base, "dt": self.dt})


def _tuples(value: Any) -> Any:
    """Lists (as YAML gives them back) turned into tuples, recursively."""
    if isinstance(value, (list, tuple)):
        return tuple(_tuples(v) for v in value)
    return value


def _start_limit_pairs(value: Any) -> tuple[tuple[str, Any], ...]:
    if not isinstance(value, (tuple, list)) or not all(
        isinstance(p, (tuple, list)) and len(p) == 2 and isinstance(p[0], str) for p in value
    ):
        raise ConfigError(f"start_limits: expected a tuple of (name, value) pairs, got {value!r}")
    pairs = _tuples(value)
    names = {f.name for f in fields(StartLimits)}
    unknown = sorted(n for n, _ in pairs if n not in names)
    if unknown:
        raise ConfigError(
            f"start_limits: unknown limit(s) {', '.join(unknown)}; expected some of "
            f"{', '.join(sorted(names))}"
        )
    StartLimits(**dict(pairs))  # its checks
    return pairs


@dataclass(frozen=True)
class StepResult:
    """What one camera frame of :class:`HoseLoop` saw, decided and sent (what a GUI shows).

    Attributes
    ----------
    frame : int
        Index of this camera frame (0 for the first step after a start).
    t : float
        Time of the frame (s since the start).
    state : HoseState or None
        The true state the frame shows (before this step's physics); None on the real rig
        (:class:`RigLoop`).
    image : ndarray, shape (h, w, 3), uint8
        The rendered camera frame.
    perception : Perception
        Algorithm 4.1's robots and hose segments, and eq. 4.2's curvatures.
    chords : ndarray, shape (2,)
        Floor distances (m) of the perceived robot pairs (0-1, 1-2); NaN where unseen.
    levels : tuple of str
        Speed level Algorithm 4.2 commands to each robot (leader first).
    robot_states : tuple of str
        Overlay label of each robot (``'advancing'``, ``'stretching'``, ``'shrinking'``,
        ``'unseen'``).
    commands : tuple of (radio_id, command, params)
        The commands queued on the radio this frame (none while halted).
    firmware_levels : tuple of str
        Speed level each robot's firmware runs at the end of the step (what got through).
    radio : dict
        Channel statistics (``packets``, ``lost``, ``corrupted``, ``bytes``), commands sent
        (``commands_sent``) and packets waiting (``pending_packets``), totals since the start.
    halted : bool
        Whether the robots were held by :meth:`HoseLoop.emergency_stop` during the step.
    end_reason : str or None
        After the step: ``'goal'``, ``'out_of_view'`` or None (see :meth:`HoseLoop.end_reason`).
    timings_ms : dict
        Milliseconds of each of :data:`STAGES` in this step.
    fault : str or None
        Why the step could not run (a camera that stopped delivering frames, a serial port
        that went away); the robots were then stopped and the loop halted.
    """

    frame: int
    t: float
    state: HoseState | None
    image: np.ndarray = field(repr=False)
    perception: Perception = field(repr=False)
    chords: np.ndarray
    levels: tuple[str, ...]
    robot_states: tuple[str, ...]
    commands: tuple[tuple[int, str, str], ...]
    firmware_levels: tuple[str, ...]
    radio: dict[str, int]
    halted: bool
    end_reason: str | None
    timings_ms: dict[str, float]
    fault: str | None = None

    @property
    def curvature(self) -> np.ndarray:
        """Image curvatures ``c_1, c_2`` (eq. 4.2) the controller got; NaN where unseen."""
        return self.perception.curvature

    @property
    def curvature_floor(self) -> np.ndarray:
        """The same on the floor, through the camera's homography."""
        return self.perception.curvature_floor

    def overlay(self) -> np.ndarray:
        """The frame with figure 4.5's overlays (boxes, states, curvatures, hose in red)."""
        return render_overlay(self.image, self.perception, list(self.robot_states))


class LoopFault(CinavError):
    """A fault of the rig that stops one step: no camera frame, a serial port gone."""


#: Empty perception of a frame that never came (a fault).
def _no_perception() -> Perception:
    return Perception(
        boxes=np.full((3, 4), np.nan),
        centroids=np.full((3, 2), np.nan),
        segments=[None, None],
        curvature=np.full(2, np.nan),
        curvature_floor=np.full(2, np.nan),
    )


class FrameLoop:
    """The per-frame step that the simulator and the real rig share (figure 4.5, C.4.3).

    One :meth:`step` is: acquire a camera frame (render the true state, or grab it from the
    global camera), perceive it (Algorithm 4.1, eq. 4.2, inside the region of interest), run
    Algorithm 4.2, queue its commands on the transmitter of Algorithm C.1 and put the packets
    on the air, then let the robots act until the next frame (firmware and physics in the
    simulator; nothing to do on the rig, whose robots run by themselves). Subclasses fill in
    the acquisition, the air and the robots: :class:`HoseLoop` (simulator) and
    :class:`RigLoop` (camera and serial link).

    Attributes
    ----------
    config : EpisodeConfig
    perception_camera : OverheadCamera
        The camera model perception uses (image size, expected robot size, the homographies of
        the floor planes); a floor calibration (C.4.3's "configuration of the image acquisition
        device") replaces it.
    roi : tuple of int or None
        Region of interest ``(u0, v0, u1, v1)`` in pixels: perception looks only inside it (the
        rest of the frame is filled with its median colour); None: the whole frame.
    controller : Controller
    transmitter : Transmitter
    frame : int
    halted : bool
    """

    config: EpisodeConfig
    perception_camera: OverheadCamera
    controller: Controller
    transmitter: Transmitter
    firmware: list[RobotFirmware]
    frame: int
    halted: bool
    roi: tuple[int, int, int, int] | None
    _previous: Perception | None
    _last_image: np.ndarray | None
    _robot_z: float

    # -------------------------------------------------------------- the hooks
    def _true_state(self) -> HoseState | None:
        return None

    def _acquire(self, state: HoseState | None) -> np.ndarray:
        raise NotImplementedError

    def _leader_compass(self, t: float) -> float:
        raise NotImplementedError

    def _transmit(self, packets: list[bytes], t: float) -> None:
        raise NotImplementedError

    def _advance(self, t: float) -> tuple[float, float]:
        raise NotImplementedError

    def _firmware_levels(self) -> tuple[str, ...]:
        return tuple(fw.level for fw in self.firmware)

    def _on_fault(self) -> None:
        self.halted = True

    @property
    def t(self) -> float:
        raise NotImplementedError

    @property
    def radio_stats(self) -> dict[str, int]:
        raise NotImplementedError

    def end_reason(self, state: HoseState | None = None) -> str | None:
        return None

    # ------------------------------------------------------------- settings
    def set_control(self, **changes: Any) -> ControlParams:
        """Change Algorithm 4.2's parameters (``ControlParams`` fields) from the next step on.

        For instance ``set_control(stretched_max=0.12, shrunk_min=0.35, speed_fast=0.1)``; the
        controller and every robot's firmware get the new parameters. Returns them; a bad value
        raises :class:`~cinav.errors.ConfigError` and changes nothing.
        """
        try:
            params = replace(self.config.control, **changes)
        except TypeError as exc:
            raise ConfigError(f"set_control: {exc}") from None
        self.config = replace(self.config, control=params)
        self.controller.params = params
        for fw in self.firmware:
            fw.params = params
        return params

    def set_leader_heading(self, heading: float) -> None:
        """Turn the hand's knob: the leader's heading (rad, from +x) from the current time on.

        Recorded in ``config.hand_waypoints`` as a waypoint at the current time.
        """
        theta = check_real("heading", heading, low=-math.inf)
        t = self.t
        kept = tuple(w for w in self.config.hand_waypoints if w[0] < t)
        self.config = replace(self.config, hand_waypoints=(*kept, (t, theta)))
        self.controller.hand = ScriptedHand(
            list(self.config.hand_waypoints), interpolate=self.config.hand_interpolate
        )

    def set_hand_waypoints(self, waypoints: Any) -> None:
        """Replace the hand's waypoints ``((time_s, heading_rad), ...)`` (ConfigError if bad)."""
        cfg = replace(self.config, hand_waypoints=_tuples(list(waypoints)))
        self.config = cfg
        self.controller.hand = ScriptedHand(
            list(cfg.hand_waypoints), interpolate=cfg.hand_interpolate
        )

    def set_radio_copies(self, copies: int) -> None:
        """Copies sent of every command from now on (Algorithm C.1; the thesis used 3)."""
        copies = check_int("copies", copies, low=1)
        self.config = replace(self.config, radio_copies=copies)
        self.transmitter.repeats = self.config.radio_copies

    def set_roi(self, roi: Any) -> None:
        """Region of interest ``(u0, v0, u1, v1)`` (pixels) that perception searches; None: all.

        Raises
        ------
        InputError
            Unless ``0 <= u0 < u1 <= width`` and ``0 <= v0 < v1 <= height``.
        """
        if roi is None:
            self.roi = None
            return
        cam = self.perception_camera
        if cam is None:
            raise InputError("roi: no camera frame yet to set a region of interest on")
        try:
            u0, v0, u1, v1 = (int(v) for v in roi)
        except (TypeError, ValueError):
            raise InputError(f"roi: expected (u0, v0, u1, v1) pixels, got {roi!r}") from None
        if not (0 <= u0 < u1 <= cam.width and 0 <= v0 < v1 <= cam.height):
            raise InputError(
                f"roi: expected 0 <= u0 < u1 <= {cam.width} and 0 <= v0 < v1 <= {cam.height}, "
                f"got {(u0, v0, u1, v1)}"
            )
        self.roi = None if (u0, v0, u1, v1) == (0, 0, cam.width, cam.height) else (u0, v0, u1, v1)

    def set_perception_camera(self, camera: OverheadCamera) -> None:
        """Perceive with ``camera`` from the next step on (a floor calibration's result)."""
        if not isinstance(camera, OverheadCamera):
            raise InputError(f"camera: expected an OverheadCamera, got {type(camera).__name__}")
        self.perception_camera = camera
        self._previous = None  # boxes of the old model no longer hold

    def emergency_stop(self) -> None:
        """Hold every robot at once until :meth:`release`.

        While halted, :meth:`step` still acquires and perceives and sends no controller
        command; the simulated firmware brakes the wheels, the real robots get stop commands.
        """
        self.halted = True

    def release(self) -> None:
        """End an :meth:`emergency_stop`: the robots are driven again."""
        self.halted = False

    # ------------------------------------------------------------------- step
    def step(self) -> StepResult:
        """One camera frame: acquire, perceive, control and radio, robots until the next frame.

        Returns
        -------
        StepResult
            With ``fault`` set (and the loop halted) when the frame or the link failed.
        """
        clock = time.perf_counter
        state = self._true_state()
        t = self.t
        t0 = clock()
        try:
            image = self._acquire(state)
            t1 = clock()
            perc = self._perceive(image)
            t2 = clock()
            chords, commands = self._control_radio(perc, t)
            t3 = clock()
            control_s, physics_s = self._advance(t)
        except LoopFault as exc:
            return self._fault_result(t, state, str(exc))
        timings = {
            "render": 1000.0 * (t1 - t0),
            "perceive": 1000.0 * (t2 - t1),
            "control_radio": 1000.0 * (t3 - t2 + control_s),
            "physics": 1000.0 * physics_s,
        }
        self._last_image = image
        result = StepResult(
            frame=self.frame,
            t=t,
            state=state,
            image=image,
            perception=perc,
            chords=chords,
            levels=tuple(self.controller.levels),
            robot_states=tuple(self.controller.states),
            commands=tuple(commands),
            firmware_levels=self._firmware_levels(),
            radio=self.radio_stats,
            halted=self.halted,
            end_reason=self.end_reason(),
            timings_ms=timings,
        )
        self.frame += 1
        return result

    def _fault_result(self, t: float, state: HoseState | None, fault: str) -> StepResult:
        self._on_fault()
        cam = self.perception_camera
        image = getattr(self, "_last_image", None)
        if image is None:
            image = np.zeros((cam.height, cam.width, 3), np.uint8)
        result = StepResult(
            frame=self.frame,
            t=t,
            state=state,
            image=image,
            perception=_no_perception(),
            chords=np.full(2, np.nan),
            levels=("stop",) * 3,
            robot_states=("unseen",) * 3,
            commands=(),
            firmware_levels=self._firmware_levels(),
            radio=self.radio_stats,
            halted=True,
            end_reason=None,
            timings_ms=dict.fromkeys(STAGES, 0.0),
            fault=fault,
        )
        self.frame += 1
        return result

    def _perceive(self, image: np.ndarray) -> Perception:
        """Algorithm 4.1 and eq. 4.2, with the previous frame's boxes as the ROIs."""
        if self.roi is not None:
            image = _mask_outside(image, self.roi)
        try:
            perc = perceive(
                image, self._previous, self.perception_camera, self.config.perception_params
            )
        except InputError as exc:  # a frame of another size than the camera model's
            raise LoopFault(f"camera: {exc}") from None
        self._previous = perc
        return perc

    def _control_radio(
        self, perc: Perception, t: float
    ) -> tuple[np.ndarray, list[tuple[int, str, str]]]:
        """Algorithm 4.2 on the image curvatures and the leader's compass; queue and transmit."""
        chords = _floor_chords(perc.centroids, self.perception_camera, self._robot_z)
        if self.halted:
            return chords, []
        commands = self.controller.step(perc.curvature, self._leader_compass(t), t, chords=chords)
        for rid, command, params in commands:
            self.transmitter.send(rid, command, params)
        self._transmit(self.transmitter.next_packets(), t)
        return chords, commands


class HoseLoop(FrameLoop):
    """The hose-transport system, one camera frame per :meth:`step` (Algorithms 4.1, 4.2, C.1).

    Parameters
    ----------
    config : EpisodeConfig, optional
    seed : int, sequence of int or numpy.random.Generator
        Seeds the start, the compasses, the channel and the sensor noise (through
        ``numpy.random.default_rng``): the same seed gives the same loop.
    start : HoseState, optional
        Start here instead of at a random start (``seed`` still seeds the rest).

    Attributes
    ----------
    config : EpisodeConfig
        The current settings (updated by the ``set_*`` methods).
    camera : OverheadCamera
        The camera that renders the frames (perception uses ``perception_camera``, the same
        unless a floor calibration replaced it).
    simulator : HoseSimulator or MujocoHoseSimulator
    controller : Controller
    transmitter : Transmitter
    channel : Channel
    firmware : list of RobotFirmware
        One per robot, leader first.
    start : HoseState
        The state at ``t = 0``.
    frame : int
        Steps done since the start.
    stops : list of int
        Per follower, transitions of its firmware from moving to stopped.
    halted : bool
        Whether :meth:`emergency_stop` holds the robots.

    Notes
    -----
    A run is ``while loop.end_reason() is None: loop.step()``; pausing is not calling
    :meth:`step`, single-stepping is calling it once. Parameter changes take effect at the
    next step. :func:`cinav.hose.episode.run_episode` drives it and measures the episode.

    Examples
    --------
    >>> loop = HoseLoop(EpisodeConfig(settle_s=0.0), seed=3)
    >>> r = loop.step()
    >>> r.frame, r.t, r.levels[0], r.image.shape
    (0, 0.0, 'cruise', (480, 640, 3))
    >>> loop.set_control(shrunk_min=0.4).shrunk_min
    0.4
    """

    def __init__(
        self, config: EpisodeConfig | None = None, seed: Any = 0, *, start: HoseState | None = None
    ) -> None:
        cfg = EpisodeConfig() if config is None else config
        if not isinstance(cfg, EpisodeConfig):
            raise ConfigError(f"config: expected an EpisodeConfig, got {type(cfg).__name__}")
        self.config = cfg
        self._simulator_cls, self._render = _backends(cfg)
        self.camera = OverheadCamera()
        self.perception_camera = self.camera
        self.roi = None
        self._seeds = check_random_state(seed, "seed")
        self.reset(start=start)

    # ----------------------------------------------------------------- set-up
    def reset(self, seed: Any = None, *, start: HoseState | None = None) -> None:
        """Start again: a new random start (or ``start``), fresh controller, radio and robots.

        Parameters
        ----------
        seed : int, sequence of int or numpy.random.Generator, optional
            Seed of the new start and its randomness; default: the next draw of the loop's own
            seed sequence (the first reset, at construction, is the episode of ``seed``).
        start : HoseState, optional
            Start here instead of at a random start.
        """
        if seed is not None:
            self._seeds = check_random_state(seed, "seed")
        cfg = self.config
        s_start, s_sim, s_chan, s_render = (int(s) for s in self._seeds.integers(0, 2**63 - 1, 4))
        physics = cfg.resolved_physics
        if start is None:
            start = random_start(
                s_start, settle_s=cfg.settle_s, physics=physics, **dict(cfg.start_limits)
            )
        elif not isinstance(start, HoseState):
            raise InputError(f"start: expected a HoseState, got {type(start).__name__}")
        self.start = start
        self.simulator = self._simulator_cls(start, physics, random_state=s_sim)
        self._render_rng = np.random.default_rng(s_render)
        check = cfg.corruption > 0
        hand = ScriptedHand(list(cfg.hand_waypoints), interpolate=cfg.hand_interpolate)
        self.controller = Controller(cfg.control, 3, hand=hand)
        ids = [Controller.radio_id(r) for r in range(3)]
        self.transmitter = Transmitter(ids, cfg.radio_copies, check=check)
        self.channel = Channel(cfg.loss, cfg.corruption, cfg.latency_s, random_state=s_chan)
        self.firmware = [RobotFirmware(rid, cfg.control, check=check) for rid in ids]
        self._robot_z = (cfg.perception_params or PerceptionParams()).robot_height_m / 2.0
        self._previous = None
        self._last_image = None
        self.frame = 0
        self.stops = [0, 0]
        self._moving = [False, False]
        self.halted = False

    # ------------------------------------------------------------------ state
    @property
    def state(self) -> HoseState:
        """A copy of the true state now."""
        return self.simulator.state

    @property
    def t(self) -> float:
        """Simulated time (s), without the physics' float drift."""
        return round(float(self.simulator.state.t), 9)

    def end_reason(self, state: HoseState | None = None) -> str | None:
        """``'goal'`` (leader x ≥ ``goal_x``), ``'out_of_view'`` (the leader's centre left the
        image) or None, for the current state (or ``state``): 4.2.1's stopping condition."""
        st = self.state if state is None else state
        if goal_reached(st, self.config.goal_x):
            return "goal"
        uv = self.camera.floor_to_image(st.robots[:1, :2])[0]
        if not (0 <= uv[0] < self.camera.width and 0 <= uv[1] < self.camera.height):
            return "out_of_view"
        return None

    @property
    def radio_stats(self) -> dict[str, int]:
        """Channel statistics, commands sent, packets waiting and commands the robots executed,
        since the start."""
        return {
            **{k: int(v) for k, v in self.channel.stats.items()},
            "commands_sent": int(self.transmitter.sent_commands),
            "pending_packets": int(self.transmitter.pending_packets),
            "executed": sum(int(fw.receiver.stats["executed"]) for fw in self.firmware),
        }

    # ------------------------------------------------------------- the hooks
    def _true_state(self) -> HoseState:
        return self.state

    def _acquire(self, state: HoseState | None) -> np.ndarray:
        """Render the true state through the overhead camera."""
        return self._render(state, self.camera, rng=self._render_rng)

    def _leader_compass(self, t: float) -> float:
        return self.simulator.compass(0)

    def _transmit(self, packets: list[bytes], t: float) -> None:
        for packet in packets:
            self.channel.transmit(packet, t)

    def _advance(self, t: float) -> tuple[float, float]:
        """The firmware ticks of one frame: radio bytes in, wheel set-points, physics.

        Returns the seconds spent in the firmware and in the physics.
        """
        cfg = self.config
        clock = time.perf_counter
        firmware_s = physics_s = 0.0
        for tick in range(cfg.ticks_per_frame):
            t0 = clock()
            data = self.channel.receive(t + tick * cfg.firmware_period_s)
            if data:
                for fw in self.firmware:
                    fw.feed(data)
            if self.halted:
                setpoints = np.zeros((3, 2))
            else:
                setpoints = np.array(
                    [fw.setpoints(self.simulator.compass(r)) for r, fw in enumerate(self.firmware)]
                )
            for k in (1, 2):
                now = self.firmware[k].level != "stop"
                self.stops[k - 1] += int(self._moving[k - 1] and not now)
                self._moving[k - 1] = now
            t1 = clock()
            self.simulator.step(setpoints, cfg.steps_per_tick)
            firmware_s += t1 - t0
            physics_s += clock() - t1
        return firmware_s, physics_s


class RigLoop(FrameLoop):
    """The same per-frame step on the real rig: global camera in, SR1 commands out (C.4.3).

    Parameters
    ----------
    source : object
        The global camera: ``read(timeout_s) -> ndarray (h, w, 3) uint8 RGB or None`` (None:
        no frame within the timeout) and ``close()``;
        :mod:`cinav.hose.station.sources` opens OpenCV ``VideoCapture`` devices, streams and
        video files.
    link : SerialLink
        The radio adaptor on a serial port (or ``loop://``).
    config : EpisodeConfig, optional
        Algorithm 4.2's parameters, the radio copies, the hand's waypoints (the simulator's
        fields are unused); ``corruption > 0`` turns the CRC-8 field on.
    camera : OverheadCamera, optional
        The camera model for perception (a floor calibration's result); default the default
        camera model at the first frame's size.
    stall_s : float
        A camera that delivers no frame for this long is a fault: the robots get stop commands
        and the loop halts (the issue asks for 0.5 s).
    monitor : bool
        Read back what the link returns (``loop://`` echoes every byte) into simulated SR1
        firmware (:class:`~cinav.hose.control.RobotFirmware`), which then reports the levels
        the robots run and the commands executed.

    Notes
    -----
    Time is the wall clock since the start. The central agent does not hear the leader's
    compass on the rig (the robots send nothing back), so the followers are given the hand's
    heading for the leader (what the leader is told to keep) in place of its compass reading.
    While halted every frame sends a stop command to every robot (3 robots × 3 copies of 8
    characters, 72 of the ~190 the channel carries in a frame), so a stop lost on the air is
    repaired at the next frame.
    """

    def __init__(
        self,
        source: Any,
        link: Any,
        config: EpisodeConfig | None = None,
        *,
        camera: OverheadCamera | None = None,
        stall_s: float = 0.5,
        monitor: bool = False,
    ) -> None:
        cfg = EpisodeConfig() if config is None else config
        if not isinstance(cfg, EpisodeConfig):
            raise ConfigError(f"config: expected an EpisodeConfig, got {type(cfg).__name__}")
        for attr in ("read", "close"):
            if not hasattr(source, attr):
                raise InputError(f"source: expected a frame source, {source!r} has no {attr!r}")
        if not hasattr(link, "write"):
            raise InputError(f"link: expected a SerialLink, got {type(link).__name__}")
        self.config = cfg
        self.source = source
        self.link = link
        self.stall_s = check_real("stall_s", stall_s, low=0.01, high=10.0)
        self.monitor = bool(monitor)
        if camera is None and getattr(source, "frame_size", None) is not None:
            w, h = source.frame_size
            camera = OverheadCamera(width=int(w), height=int(h))
        self.perception_camera = camera  # type: ignore[assignment]  # else set at the first frame
        self.roi = None
        self.fault: str | None = None
        self.reset()

    def reset(self, seed: Any = None) -> None:
        """Fresh controller, transmitter and clock (the robots are where they are)."""
        cfg = self.config
        check = cfg.corruption > 0
        hand = ScriptedHand(list(cfg.hand_waypoints), interpolate=cfg.hand_interpolate)
        self.controller = Controller(cfg.control, 3, hand=hand)
        ids = [Controller.radio_id(r) for r in range(3)]
        if getattr(self, "transmitter", None) is None:
            self.transmitter = Transmitter(ids, cfg.radio_copies, check=check)
        self.firmware = [RobotFirmware(rid, cfg.control, check=check) for rid in ids]
        self._robot_z = (cfg.perception_params or PerceptionParams()).robot_height_m / 2.0
        self._previous = None
        self._last_image = None
        self._packets = 0
        self._bytes = 0
        self.frame = 0
        self.halted = False
        self.fault = None
        self._t0 = time.monotonic()

    @property
    def t(self) -> float:
        """Wall time (s) since the start."""
        return round(time.monotonic() - self._t0, 6)

    @property
    def radio_stats(self) -> dict[str, int]:
        """Packets and bytes written, commands sent, and (with ``monitor``) executed."""
        stats = {
            "packets": self._packets,
            "bytes": self._bytes,
            "commands_sent": int(self.transmitter.sent_commands),
            "pending_packets": int(self.transmitter.pending_packets),
        }
        if self.monitor:
            stats["executed"] = sum(int(fw.receiver.stats["executed"]) for fw in self.firmware)
        return stats

    def _acquire(self, state: HoseState | None) -> np.ndarray:
        try:
            image = self.source.read(self.stall_s)
        except (OSError, RuntimeError) as exc:
            raise LoopFault(f"camera: {exc}") from None
        if image is None:
            raise LoopFault(f"camera: no frame for {self.stall_s:g} s; robots stopped")
        if self.perception_camera is None:
            h, w = image.shape[:2]
            self.perception_camera = OverheadCamera(width=w, height=h)
        return image

    def _leader_compass(self, t: float) -> float:
        return self.controller.hand.heading(t)

    def _transmit(self, packets: list[bytes], t: float) -> None:
        if not packets:
            return
        if self.fault is not None and self.fault.startswith("serial"):
            raise LoopFault(self.fault)
        try:
            n = self.link.write(packets)
        except (OSError, ValueError) as exc:  # pyserial's SerialException is an OSError
            self.fault = f"serial port: {exc}; robots may not have got the stop command"
            raise LoopFault(self.fault) from None
        self._packets += len(packets)
        self._bytes += int(n)
        self._listen()

    def _listen(self) -> None:
        """With ``monitor``: what came back on the link, into the simulated firmware."""
        if not self.monitor:
            return
        try:
            data = self.link.read()
        except (OSError, ValueError) as exc:
            self.fault = f"serial port: {exc}"
            raise LoopFault(self.fault) from None
        if data:
            for fw in self.firmware:
                fw.feed(data)

    def _advance(self, t: float) -> tuple[float, float]:
        t0 = time.perf_counter()
        if self.halted:
            self._send_stop(t)
        self._listen()
        return time.perf_counter() - t0, 0.0

    def _firmware_levels(self) -> tuple[str, ...]:
        if self.monitor:
            return tuple(fw.level for fw in self.firmware)
        return tuple(self.controller.levels)

    def _send_stop(self, t: float) -> None:
        for rid in self.transmitter.robot_ids:
            self.transmitter.send(rid, SPEED_COMMANDS["stop"])
        self._transmit(self.transmitter.next_packets(), t)

    def _on_fault(self) -> None:
        self.halted = True
        if self.fault is None or not self.fault.startswith("serial"):
            try:
                self._send_stop(self.t)
            except LoopFault:
                pass

    def emergency_stop(self) -> None:
        """Halt: every robot gets a stop command now and at every frame until :meth:`release`.

        Raises nothing when the link has failed (the fault is then in the loop's ``fault``).
        """
        self.halted = True
        try:
            self._send_stop(self.t)
        except LoopFault:
            pass

    def release(self) -> None:
        """Drive the robots again; the controller starts afresh, so every level is sent."""
        if self.fault is not None and self.fault.startswith("serial"):
            raise LoopFault(f"{self.fault}: reopen the station")
        self.halted = False
        self.fault = None
        cfg = self.config
        hand = self.controller.hand
        self.controller = Controller(cfg.control, 3, hand=hand)

    def close(self) -> None:
        """Stop the robots, then close the camera and the link."""
        self.emergency_stop()
        for thing in (self.source, self.link):
            try:
                thing.close()
            except (OSError, RuntimeError):
                pass


def _mask_outside(image: np.ndarray, roi: tuple[int, int, int, int]) -> np.ndarray:
    """A copy of ``image`` whose pixels outside ``roi`` take the median colour inside it.

    The median colour of the region is floor-coloured: neither blue (robots) nor darker than
    its surroundings (hose), so nothing is found outside, and no edge is drawn at the border.
    """
    u0, v0, u1, v1 = roi
    inside = image[v0:v1, u0:u1]
    fill = np.median(inside.reshape(-1, 3), axis=0).astype(np.uint8)
    out = np.empty_like(image)
    out[:] = fill
    out[v0:v1, u0:u1] = inside
    return out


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


def _backends(config: EpisodeConfig) -> tuple[type, Callable[..., np.ndarray]]:
    sim_cls: type = HoseSimulator
    render_fn: Callable[..., np.ndarray] = render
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
