"""The control heuristic of the hose-transport system (Algorithm 4.2) and the robots' firmware.

Thesis 4.3.3: the central agent decides each follower's speed from the curvature ``c`` (eq. 4.2)
of the hose segment ahead of it — ``c ≤ 0.15``: the segment "has stretched too much", the rear
robot goes *fast*; ``c ≥ 0.30``: it "has shrink too much", the rear robot *stops*; in between it
goes at *cruise* speed — and sets every follower's heading to the leader's compass heading
("follow the leader"). The leader's heading is set by hand (4.2.1: "The leader robot's
orientation is controlled manually, its speed is controlled autonomously"), here by a
:class:`ScriptedHand`. The commands travel over the radio of :mod:`cinav.hose.radio`; each SR1
runs a :class:`RobotFirmware` that turns the executed commands into wheel set-points with its
compass.

Indices: robot 0 (zero-based, as in :class:`cinav.hose.state.HoseState`) is the leader and has
radio id 1; follower ``i`` (i = 1, 2) has radio id ``i + 1`` and looks at segment ``S_i``, whose
curvature is ``curvatures[i - 1]``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cinav._checks import check_int, check_real
from cinav.config import Config
from cinav.errors import ConfigError, InputError
from cinav.hose.radio import (
    COMMANDS,
    HEADING_COMMAND,
    SPEED_COMMANDS,
    WHEELS_COMMAND,
    Receiver,
    heading_from_param,
    heading_param,
)

__all__ = [
    "STATE_LABELS",
    "ControlParams",
    "Controller",
    "RobotFirmware",
    "ScriptedHand",
    "follower_speed",
    "wrap_angle",
]

SPEED_LEVELS = ("stop", "cruise", "fast")
#: Overlay label of each speed level (figure 4.5: "the robots are marked with their state
#: (advancing, stretching, shrinking)"): a stopped follower waits for the hose to stretch, a fast
#: one shrinks the stretched segment ahead of it.
STATE_LABELS = {"cruise": "advancing", "stop": "stretching", "fast": "shrinking"}
UNSEEN_RULES = ("hold", "stop", "cruise")


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class ControlParams(Config):
    """Parameters of Algorithm 4.2 and of the robots' firmware ("tunable online" in the thesis).

    Attributes
    ----------
    stretched_max : float
        ``c ≤ stretched_max`` → *fast* (thesis: 0.15).
    shrunk_min : float
        ``c ≥ shrunk_min`` → *stop* (thesis: 0.30).
    speed_stop, speed_cruise, speed_fast : float
        Forward speed (m/s) of each level. The thesis gives no numbers; an SR1's HS-422 servos
        turn a 7.2 cm wheel at up to ~0.15 m/s, so cruise 0.05 and fast 0.08 m/s (fast must
        exceed cruise for a stretched segment to shrink while the robot ahead cruises).
    leader_speed : {'cruise', 'fast', 'stop'}
        The leader's speed level. Algorithm 4.2 only loops over the followers (i = 2..n); the
        leader "starts towing the hose" (figure 4.5a) and keeps going: cruise.
    unseen : {'hold', 'stop', 'cruise'}
        What a follower does when its segment is not detected (NaN curvature): keep its last
        level (``'hold'``, up to ``unseen_hold_frames`` frames, then stop), stop, or cruise.
        Before its first detection a follower stops (figure 4.5a: the followers "wait for
        it to stretch enough"). The thesis does not say.
    unseen_hold_frames : int
        Frames a follower keeps its level with its segment unseen before it stops.
    heading_gain : float
        Firmware P gain (1/s) from heading error (rad) to yaw rate (rad/s).
    max_yaw_rate : float
        Bound of the firmware's yaw rate (rad/s).
    turn_when_stopped : bool
        Whether a stopped robot still turns in place towards its heading (default no: ``stop``
        brakes both wheels, and a robot turning under a slack hose may wind it).
    heading_deadband_deg : float
        A follower gets a new heading command only when the leader's compass heading moved by
        more than this from the last one sent (compass noise would otherwise fill the channel).
    refresh_frames : int
        Every robot's current speed and heading are sent again every this many frames
        (staggered over the robots), so a command lost on the air (all copies, and the next
        one that the sequence-id rule then discards) is repaired; 0: only changes are sent.
    frame_period_s : float
        Camera frame period (10 Hz), the controller's clock when ``Controller.step`` gets no
        time.
    fast_min_chord : float
        cinav's addition to step 3(a)i, not the thesis's (0 turns it off): a follower goes
        *fast* only when the floor distance ``d_r`` between it and the robot ahead (from the
        perceived robot positions through the camera's homography) is at least this fraction
        of the hose between them (``segment_length_m``); below it the segment cannot be
        stretched, whatever eq. 4.2 says, and the follower *cruises* (the rule's in-between
        case). Eq. 4.2 measures the hose's largest distance from the line through the robots,
        so it misses hose folded along that line (a hairpin next to a bearing, a fold that
        perception cuts off with the robot's box) and reads such a slack segment as
        stretched; the fast follower then drives into the slack and a loop forms. The thesis
        itself names the robots' distance as the hose's state measure where perspective allows
        ("Having a perfectly zenithal camera ... the state of the hose could be easily
        estimated by measuring the distance between the robots", 4.3.3); the floor positions
        undo the perspective. Over simulated 1 m segments a true ``c <= 0.15`` had
        ``d_r >= 0.93`` m, so 0.85 lets every stretched segment pass. Default 0 (off, the
        thesis's rule): with the robots pushing the cable (``PhysicsParams.robot_hose_contact``)
        such hairpins hardly form and 0.85 measured no gain (40 starts, seed 0: 35 vs 36
        reached the goal with no loop, with vs without).
    segment_length_m : float
        Hose length between two consecutive robots (the thesis's 2 m hose, the middle robot at
        its middle: 1 m).
    """

    stretched_max: float = 0.15
    shrunk_min: float = 0.30
    speed_stop: float = 0.0
    speed_cruise: float = 0.05
    speed_fast: float = 0.08
    leader_speed: str = "cruise"
    unseen: str = "hold"
    unseen_hold_frames: int = 10
    heading_gain: float = 1.5
    max_yaw_rate: float = 0.8
    turn_when_stopped: bool = False
    heading_deadband_deg: float = 3.0
    refresh_frames: int = 10
    frame_period_s: float = 0.1
    fast_min_chord: float = 0.0
    segment_length_m: float = 1.0

    def __post_init__(self) -> None:
        lo = check_real("stretched_max", self.stretched_max)
        hi = check_real("shrunk_min", self.shrunk_min)
        if not lo < hi:
            raise ConfigError(
                f"stretched_max, shrunk_min: expected stretched_max < shrunk_min, got {lo} and {hi}"
            )
        stop = check_real("speed_stop", self.speed_stop, high=0.5)
        cruise = check_real("speed_cruise", self.speed_cruise, high=0.5)
        fast = check_real("speed_fast", self.speed_fast, high=0.5)
        if not stop <= cruise <= fast:
            raise ConfigError(
                "speed_stop, speed_cruise, speed_fast: expected stop <= cruise <= fast (m/s), "
                f"got {stop}, {cruise}, {fast}"
            )
        if self.leader_speed not in SPEED_LEVELS:
            raise ConfigError(
                f"leader_speed: expected one of {SPEED_LEVELS}, got {self.leader_speed!r}"
            )
        if self.unseen not in UNSEEN_RULES:
            raise ConfigError(f"unseen: expected one of {UNSEEN_RULES}, got {self.unseen!r}")
        check_int("unseen_hold_frames", self.unseen_hold_frames)
        check_real("heading_gain", self.heading_gain)
        check_real("max_yaw_rate", self.max_yaw_rate, high=10.0)
        check_real("heading_deadband_deg", self.heading_deadband_deg, high=180.0)
        check_int("refresh_frames", self.refresh_frames)
        if check_real("frame_period_s", self.frame_period_s) == 0.0:
            raise ConfigError("frame_period_s: expected a period > 0 s, got 0")
        check_real("fast_min_chord", self.fast_min_chord, high=1.0)
        if check_real("segment_length_m", self.segment_length_m) == 0.0:
            raise ConfigError("segment_length_m: expected a length > 0 m, got 0")

    def speed(self, level: str) -> float:
        """Forward speed (m/s) of a speed level."""
        if level not in SPEED_LEVELS:
            raise InputError(f"level: expected one of {SPEED_LEVELS}, got {level!r}")
        return {"stop": self.speed_stop, "cruise": self.speed_cruise, "fast": self.speed_fast}[
            level
        ]


def follower_speed(c: float, params: ControlParams | None = None) -> str:
    """The speed level of a follower from the curvature ahead: Algorithm 4.2 step 3(a).

    ``c ≤ 0.15`` → ``'fast'`` (shrink the stretched segment), ``c ≥ 0.30`` → ``'stop'``
    (let the shrunk segment stretch), ``0.15 < c < 0.30`` → ``'cruise'`` (thresholds from
    ``params``).

    Parameters
    ----------
    c : float
        Curvature ``d_h / d_r`` of eq. 4.2, ≥ 0 (``inf``, robots on one spot, stops).

    Raises
    ------
    InputError
        If ``c`` is NaN (segment not seen: :class:`Controller` applies ``params.unseen``) or
        negative.

    Examples
    --------
    >>> [follower_speed(c) for c in (0.11, 0.15, 0.24, 0.30, 0.67)]
    ['fast', 'fast', 'cruise', 'stop', 'stop']
    """
    p = ControlParams() if params is None else params
    if isinstance(c, bool) or not isinstance(c, numbers.Real) or not c >= 0.0:
        raise InputError(f"c: expected a curvature >= 0 (not NaN), got {c!r}")
    if c <= p.stretched_max:
        return "fast"
    if c >= p.shrunk_min:
        return "stop"
    return "cruise"


class ScriptedHand:
    """The leader's heading "controlled manually": straight ahead, or turns at given times.

    Parameters
    ----------
    waypoints : sequence of (time_s, heading_rad)
        At each time the hand sets a new heading; times strictly increasing, ≥ 0.
    initial_heading : float
        Heading before the first waypoint (0: along +x, the transport direction).
    interpolate : bool
        Turn the knob smoothly: headings interpolated linearly (along the shorter arc) between
        waypoints, starting from ``initial_heading`` at t = 0; default steps.

    Examples
    --------
    >>> hand = ScriptedHand([(10.0, 0.2)])
    >>> hand.heading(5.0), hand.heading(10.0)
    (0.0, 0.2)
    """

    def __init__(
        self,
        waypoints: Sequence[tuple[float, float]] = (),
        initial_heading: float = 0.0,
        *,
        interpolate: bool = False,
    ):
        try:
            arr = np.asarray(waypoints, dtype=float).reshape(-1, 2) if len(waypoints) else None
        except (TypeError, ValueError):
            raise InputError(
                f"waypoints: expected a sequence of (time_s, heading_rad) pairs, got {waypoints!r}"
            ) from None
        if arr is not None and (
            not np.isfinite(arr).all()
            or arr[0, 0] < 0
            or (np.diff(arr[:, 0]) <= 0).any()
            or arr.shape[0] != len(waypoints)
        ):
            raise InputError(
                "waypoints: expected finite (time_s, heading_rad) pairs with times >= 0 and "
                f"strictly increasing, got {waypoints!r}"
            )
        self.initial_heading = check_real("initial_heading", initial_heading, low=-math.inf)
        self.waypoints = np.zeros((0, 2)) if arr is None else arr
        self.interpolate = bool(interpolate)

    def heading(self, t: float) -> float:
        """The heading (radians, counter-clockwise from +x) the hand sets at time ``t``."""
        if not math.isfinite(t):
            raise InputError(f"t: expected a finite time in seconds, got {t!r}")
        w = self.waypoints
        k = int(np.searchsorted(w[:, 0], t, side="right"))  # waypoints with time <= t
        if k == len(w) or not self.interpolate:
            return float(w[k - 1, 1]) if k else self.initial_heading
        t0, h0 = (float(w[k - 1, 0]), float(w[k - 1, 1])) if k else (0.0, self.initial_heading)
        t1, h1 = float(w[k, 0]), float(w[k, 1])
        if t <= t0:
            return h0
        return h0 + wrap_angle(h1 - h0) * (t - t0) / (t1 - t0)


class Controller:
    """The central agent's control heuristic, Algorithm 4.2: one :meth:`step` per camera frame.

    Parameters
    ----------
    params : ControlParams
    n_robots : int
        Robots on the hose (the leader and ``n_robots - 1`` followers; 2..9 for the radio).
    hand : ScriptedHand
        The leader's heading by hand (default straight ahead along +x).

    Attributes
    ----------
    levels : list of str
        Current speed level of each robot (``'stop'`` before the first step).
    states : list of str
        Overlay label of each robot: ``'advancing'``, ``'stretching'``, ``'shrinking'`` (see
        :data:`STATE_LABELS`), ``'unseen'`` for a follower whose segment was not detected.
    curvatures : ndarray, shape (n_robots - 1,)
        The curvatures of the last step (NaN where unseen).
    frame : int
        Steps done.

    Notes
    -----
    Only changes are sent: a robot gets a speed command when its level changes, a heading
    command when its target heading moved (leader: any change of the whole-degree parameter;
    followers: more than ``heading_deadband_deg``), and, every ``refresh_frames`` frames, both
    again, staggered so that one frame refreshes at most about one robot. The thesis's channel
    runs at 19 200 bit/s: a frame of 100 ms carries ~190 characters, i.e. about 7 packets of
    8-11 characters sent 3 times each; sending every command every frame would fill it.
    """

    def __init__(
        self,
        params: ControlParams | None = None,
        n_robots: int = 3,
        *,
        hand: ScriptedHand | None = None,
    ):
        self.params = ControlParams() if params is None else params
        if not isinstance(self.params, ControlParams):
            raise ConfigError(f"params: expected a ControlParams, got {params!r}")
        self.n_robots = check_int("n_robots", n_robots, low=2)
        if self.n_robots > 9:
            raise ConfigError(f"n_robots: expected at most 9 (radio ids '1'-'9'), got {n_robots}")
        self.hand = ScriptedHand() if hand is None else hand
        self.frame = 0
        self.levels: list[str] = ["stop"] * self.n_robots
        self.states: list[str] = [STATE_LABELS["stop"]] * self.n_robots
        self.curvatures = np.full(self.n_robots - 1, np.nan)
        self._unseen = [0] * self.n_robots
        self._seen = [False] * self.n_robots
        self._sent_level: list[str | None] = [None] * self.n_robots
        self._sent_heading: list[float | None] = [None] * self.n_robots

    @staticmethod
    def radio_id(robot: int) -> int:
        """Radio id (1-based) of zero-based robot ``robot``."""
        return robot + 1

    def _follower_level(self, i: int, c: float, chord: float) -> tuple[str, str]:
        p = self.params
        if not math.isnan(c):
            self._seen[i] = True
            self._unseen[i] = 0
            level = follower_speed(c, p)
            if level == "fast" and chord < p.fast_min_chord * p.segment_length_m:
                level = "cruise"  # slack folded along the robots' line (fast_min_chord)
            return level, STATE_LABELS[level]
        self._unseen[i] += 1
        if not self._seen[i] or p.unseen == "stop":
            level = "stop"
        elif p.unseen == "cruise":
            level = "cruise"
        else:
            level = self.levels[i] if self._unseen[i] <= p.unseen_hold_frames else "stop"
        return level, "unseen"

    def step(
        self,
        curvatures: np.ndarray,
        leader_heading: float,
        t: float | None = None,
        *,
        chords: np.ndarray | None = None,
    ) -> list[tuple[int, str, str]]:
        """One pass of Algorithm 4.2; return the commands to send this frame.

        Parameters
        ----------
        curvatures : array_like, shape (n_robots - 1,)
            ``curvatures[i - 1]`` is the curvature (eq. 4.2) of segment ``S_i`` ahead of
            follower ``i``; NaN where the segment was not detected.
        leader_heading : float
            The leader's compass reading (radians, counter-clockwise from +x): every follower's
            heading (steps 3(b)-(c)); NaN: no heading update this frame.
        t : float, optional
            Time (s) for the hand; default ``frame * frame_period_s``.
        chords : array_like, shape (n_robots - 1,), optional
            ``chords[i - 1]``: floor distance ``d_r`` (m) between follower ``i`` and the robot
            ahead, for ``params.fast_min_chord``; NaN or None: unknown, no check (the thesis's
            rule alone).

        Returns
        -------
        list of (radio_id, command, params)
            Speed commands first (they matter most), then heading commands.
        """
        p = self.params
        try:
            c = np.asarray(curvatures, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InputError(
                f"curvatures: expected an array of floats, got {curvatures!r}"
            ) from None
        if c.shape != (self.n_robots - 1,):
            raise InputError(
                f"curvatures: expected shape ({self.n_robots - 1},), one per follower, "
                f"got {np.shape(curvatures)}"
            )
        if (c < 0).any():
            raise InputError(f"curvatures: expected values >= 0 or NaN, got {c}")
        if isinstance(leader_heading, bool) or not isinstance(leader_heading, numbers.Real):
            raise InputError(f"leader_heading: expected radians, got {leader_heading!r}")
        if math.isinf(leader_heading):
            raise InputError(
                f"leader_heading: expected finite radians or NaN, got {leader_heading}"
            )
        if chords is None:
            d = np.full(self.n_robots - 1, np.nan)
        else:
            try:
                d = np.asarray(chords, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise InputError(f"chords: expected an array of floats, got {chords!r}") from None
            if d.shape != (self.n_robots - 1,) or (d < 0).any():
                raise InputError(
                    f"chords: expected shape ({self.n_robots - 1},) of distances >= 0 m or NaN, "
                    f"got {d}"
                )
        t_now = self.frame * p.frame_period_s if t is None else float(t)

        self.curvatures = c.copy()
        levels = [p.leader_speed]
        states = [STATE_LABELS[p.leader_speed]]
        for i in range(1, self.n_robots):
            level, state = self._follower_level(i, float(c[i - 1]), float(d[i - 1]))
            levels.append(level)
            states.append(state)
        targets: list[float | None] = [self.hand.heading(t_now)]
        follow = None if math.isnan(leader_heading) else float(leader_heading)
        targets += [follow] * (self.n_robots - 1)

        speed_cmds: list[tuple[int, str, str]] = []
        heading_cmds: list[tuple[int, str, str]] = []
        deadband = math.radians(p.heading_deadband_deg)
        for r in range(self.n_robots):
            refresh = p.refresh_frames > 0 and (
                (self.frame - r * p.refresh_frames // self.n_robots) % p.refresh_frames == 0
            )
            if levels[r] != self._sent_level[r] or refresh:
                speed_cmds.append((self.radio_id(r), SPEED_COMMANDS[levels[r]], ""))
                self._sent_level[r] = levels[r]
            target, last = targets[r], self._sent_heading[r]
            if target is None:
                continue
            if last is None or refresh:
                changed = True
            elif r == 0:
                changed = heading_param(target) != heading_param(last)
            else:
                changed = abs(wrap_angle(target - last)) > deadband
            if changed:
                heading_cmds.append((self.radio_id(r), HEADING_COMMAND, heading_param(target)))
                self._sent_heading[r] = target
        self.levels = levels
        self.states = states
        self.frame += 1
        return speed_cmds + heading_cmds


class RobotFirmware:
    """What runs on an SR1: the radio receiver (Algorithm C.1) driving the wheel set-points.

    Parameters
    ----------
    robot_id : int
        Radio id, 1..9.
    params : ControlParams
        Speed of each level, heading gain and yaw-rate bound.
    check : bool
        The radio's CRC-8 field (:class:`cinav.hose.radio.Receiver`).
    track_m : float
        Distance between the drive wheels, for ``MOWHL`` (SR1: about 0.12 m within its 14 cm
        width).

    Attributes
    ----------
    level : str
        Speed level of the last speed command (``'stop'`` at power-up).
    target_heading : float or None
        Heading of the last ``MORHD`` (None: keep going straight, no turning).
    wheels : tuple of float or None
        Wheel speeds (m/s) of the last ``MOWHL``, until the next speed command.
    executed : list of (command, params)
        Every command executed, in order.
    """

    def __init__(
        self,
        robot_id: int,
        params: ControlParams | None = None,
        *,
        check: bool = False,
        track_m: float = 0.12,
    ):
        self.params = ControlParams() if params is None else params
        self.receiver = Receiver(robot_id, check=check)
        self.robot_id = self.receiver.robot_id
        self.track_m = check_real("track_m", track_m, low=1e-3, high=10.0)
        self.level = "stop"
        self.target_heading: float | None = None
        self.wheels: tuple[float, float] | None = None
        self.executed: list[tuple[str, str]] = []

    def feed(self, data: bytes) -> None:
        """Bytes heard on the radio; execute the commands for this robot."""
        levels = {v: k for k, v in SPEED_COMMANDS.items()}
        for command, params in self.receiver.feed(data):
            self.executed.append((command, params))
            if command in levels:
                self.level = levels[command]
                self.wheels = None
            elif command == HEADING_COMMAND:
                self.target_heading = heading_from_param(params)
            elif command == WHEELS_COMMAND:
                left, right = COMMANDS[WHEELS_COMMAND].parse(params)
                self.wheels = (left / 1000.0, right / 1000.0)

    def setpoints(self, compass_heading: float) -> tuple[float, float]:
        """Forward speed (m/s) and yaw rate (rad/s) for the wheel servos.

        The speed is the level of the last speed command; the yaw rate a P controller towards
        the commanded heading, ``clip(heading_gain · wrap(target − compass), ±max_yaw_rate)``,
        zero without a heading command, and zero when stopped unless ``turn_when_stopped``.
        A NaN compass reading gives no turning.
        """
        p = self.params
        if self.wheels is not None:
            left, right = self.wheels
            return (left + right) / 2.0, (right - left) / self.track_m
        v = p.speed(self.level)
        if (
            self.target_heading is None
            or math.isnan(compass_heading)
            or (self.level == "stop" and not p.turn_when_stopped)
        ):
            return v, 0.0
        if math.isinf(compass_heading):
            raise InputError(f"compass_heading: expected finite radians, got {compass_heading}")
        err = wrap_angle(self.target_heading - float(compass_heading))
        w = max(-p.max_yaw_rate, min(p.max_yaw_rate, p.heading_gain * err))
        return v, w
