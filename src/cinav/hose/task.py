"""The hose-transport task: random starting configurations and the goal (thesis 4.2.1).

Thesis 4.2.1, starting conditions: "Robots and hose could be in any configuration which keeps the
following restrictions: Leader robot has to be more advanced than the second robot, and this has
to be more advanced than the last robot. The hose can be folded, but not so much as to block its
nearest robot when it starts moving. Robots should be able to start moving without obstacles";
stopping condition: "The leader reaches a stated goal or goes out of the camera's field of view".

Our reading (decisions):

* "More advanced" = larger x (the transport direction) by at least ``min_advance_m``.
* The task area agreed for the whole system: the leader starts at x in [0, 0.3], y in
  [-0.3, 0.3], the rear robot at x >= -1.0, and every hose node lies inside the floor the camera
  sees (x in [-1.2, 2.1], y in [-0.6, 0.6]); the goal is the leader's x >= 1.8. A straight 2 m hose
  does not fit in 1.3 m, so every start is folded.
* "Not so much as to block its nearest robot": no hose node lies in a robot's footprint or in the
  strip it sweeps over its first ``block_ahead_m`` of forward motion (the few nodes within
  ``exempt_arc_m`` of the robot's own bearing pass under it and are exempt); the robots' footprints
  do not overlap; the hose does not cross itself; and each segment's floor curvature (eq. 4.2) is
  at most ``max_curvature`` (the thesis's own start, figure 4.5a, has ``c_2 = 0.67``).
* No obstacles.
* A cable at rest: a real cable lies on the floor only in shapes whose bends its floor friction
  holds. The drawn shapes ignore the bending, and a stiff cable (``PhysicsParams``:
  ``EI = 1e-2 N m^2``) drawn into a tight fold springs open at once, sometimes across itself,
  before the robots do anything. With ``settle_s > 0`` each drawn start is first left to come
  to rest in the physics with the robots braked (:func:`settle`) and the restrictions are
  checked again on the shape it came to rest in (:class:`cinav.hose.episode.EpisodeConfig`
  does so by default).

The hose shape of each half is ``angle(s) = psi + a * g(s)`` along the arc length ``s``, where
``g`` is a random mix of a linear term (an arc) and three sine modes (S shapes and folds): built
from the turning angles, the segment lengths are exact by construction; ``a`` is solved so that the
half's chord equals the distance between its two robots and ``psi`` turns it onto them.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import cast

import numpy as np
from scipy.optimize import brentq

from cinav._checks import check_int, check_random_state, check_real
from cinav.config import Config
from cinav.errors import ConfigError
from cinav.hose.metrics import floor_curvature, hose_self_crossings
from cinav.hose.state import HoseGeometry, HoseState

__all__ = [
    "MAX_TIME_LIMIT_S",
    "StartLimits",
    "TaskParams",
    "goal_reached",
    "random_start",
    "settle",
]


#: The longest episode (simulated seconds) a task may ask for: an hour, twenty times the
#: thesis's 180 s. An episode that cannot reach its goal runs to this limit.
MAX_TIME_LIMIT_S = 3600.0


@dataclass(frozen=True)
class TaskParams(Config):
    """The task's goal and time limit.

    Attributes
    ----------
    goal_x : float
        The goal line (m): the episode succeeds when the leader's x reaches it.
    time_limit_s : float
        The episode fails when the goal is not reached within this time (s). At the robots'
        cruise speeds (0.03-0.12 m/s) the 1.5-1.8 m to the goal take 15-60 s plus waits.
    """

    goal_x: float = 1.8
    time_limit_s: float = 180.0

    def __post_init__(self) -> None:
        for name in ("goal_x", "time_limit_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ConfigError(f"{name}: expected a real number, got {value!r}")
            # cast: typeshed's numbers.Real has no float operations (a no-op at run time)
            if not np.isfinite(cast(float, value)):
                raise ConfigError(f"{name}: expected a finite number, got {value!r}")
        if not 0 < self.time_limit_s <= MAX_TIME_LIMIT_S:
            raise ConfigError(
                f"time_limit_s: expected a number > 0 and at most {MAX_TIME_LIMIT_S:g} s, "
                f"got {self.time_limit_s!r}"
            )


@dataclass(frozen=True)
class StartLimits(Config):
    """Restrictions on a random start (metres, radians); see the module docstring (4.2.1).

    Attributes
    ----------
    leader_x : (float, float)
        Range of the leader's starting x.
    leader_y : (float, float)
        Range of the leader's starting y.
    rear_x_min : float
        The rear robot starts at x >= this.
    floor_x : (float, float)
        Every hose node lies within this x range (the floor the camera sees).
    floor_y : (float, float)
        Every hose node lies within this y range.
    min_advance_m : float
        "More advanced": each robot's x exceeds the next one's by at least this.
    chord_range_m : (float, float)
        Range of the distance between two consecutive robots, as a fraction of the hose
        between them.
    max_curvature : float
        Largest floor curvature (eq. 4.2) of either segment at the start.
    heading_spread : float
        Robots' headings are drawn within ±this of +x (rad).
    block_ahead_m : float
        No hose node in the strip a robot sweeps over its first this much of forward motion.
    robot_margin_m : float
        Margin around a robot's footprint for those tests.
    exempt_arc_m : float
        Hose within this arc length of a robot's own bearing is exempt (it passes under it).
    max_tries : int
        Draws before :func:`random_start` gives up.
    """

    leader_x: tuple[float, float] = (0.0, 0.3)
    leader_y: tuple[float, float] = (-0.3, 0.3)
    rear_x_min: float = -1.0
    floor_x: tuple[float, float] = (-1.2, 2.1)
    floor_y: tuple[float, float] = (-0.6, 0.6)
    min_advance_m: float = 0.1
    chord_range_m: tuple[float, float] = (0.35, 0.85)
    max_curvature: float = 0.7
    heading_spread: float = np.deg2rad(20.0)
    block_ahead_m: float = 0.1
    robot_margin_m: float = 0.01
    exempt_arc_m: float = 0.12
    max_tries: int = 2000

    def __post_init__(self) -> None:
        for name in ("leader_x", "leader_y", "floor_x", "floor_y", "chord_range_m"):
            value = getattr(self, name)
            if not isinstance(value, (tuple, list)) or len(value) != 2:
                raise ConfigError(f"{name}: expected a (low, high) pair, got {value!r}")
            lo = check_real(f"{name}[0]", value[0], low=-np.inf)
            hi = check_real(f"{name}[1]", value[1], low=-np.inf)
            if lo > hi:
                raise ConfigError(f"{name}: expected low <= high, got {value!r}")
            object.__setattr__(self, name, tuple(value))
        check_real("rear_x_min", self.rear_x_min, low=-np.inf)
        for name in ("min_advance_m", "max_curvature", "heading_spread", "block_ahead_m",
                     "robot_margin_m", "exempt_arc_m"):  # fmt: skip
            check_real(name, getattr(self, name))
        check_int("max_tries", self.max_tries, low=1)


def goal_reached(state: HoseState, goal_x: float = 1.8) -> bool:
    """Whether the leader (robot 0) has reached the goal line ``x >= goal_x`` (thesis 4.2.1)."""
    return bool(state.robots[0, 0] >= goal_x)


def _half_shape(
    rng: np.random.Generator, n_seg: int, seg: float, chord: float
) -> np.ndarray | None:
    """Turning angles (relative, chord along +x) of ``n_seg`` segments with the given chord."""
    s = (np.arange(n_seg) + 0.5) / n_seg
    coef = rng.normal(0.0, 1.0, 4)
    g = coef[0] * (s - 0.5) + sum(coef[m] * np.sin(m * np.pi * s) for m in (1, 2, 3))
    g = g - g.mean()

    def chord_of(a: float) -> float:
        return float(np.hypot(np.cos(a * g).sum(), np.sin(a * g).sum()) * seg)

    # the chord falls from the full length as the shape's amplitude grows: find the first a
    grid = np.linspace(0.0, 6.0, 241)
    ag = np.outer(grid, g)
    ch = np.hypot(np.cos(ag).sum(axis=1), np.sin(ag).sum(axis=1)) * seg
    below = np.nonzero(ch <= chord)[0]
    if below.size == 0:
        return None
    j = below[0]
    a = brentq(lambda t: chord_of(t) - chord, grid[j - 1], grid[j], xtol=1e-14)
    ang = a * g
    # turn the half so its chord points along +x
    vx, vy = np.cos(ang).sum(), np.sin(ang).sum()
    return ang - np.arctan2(vy, vx)


def _check(state: HoseState, lim: StartLimits) -> bool:
    geom = state.geometry
    hose, robots = state.hose, state.robots
    if not (lim.floor_x[0] <= hose[:, 0].min() and hose[:, 0].max() <= lim.floor_x[1]):
        return False
    if not (lim.floor_y[0] <= hose[:, 1].min() and hose[:, 1].max() <= lim.floor_y[1]):
        return False
    if robots[2, 0] < lim.rear_x_min:
        return False
    if not (robots[0, 0] - robots[1, 0] >= lim.min_advance_m):
        return False
    if not (robots[1, 0] - robots[2, 0] >= lim.min_advance_m):
        return False
    radius = 0.5 * np.hypot(geom.robot_length_m, geom.robot_width_m) + lim.robot_margin_m
    for i in range(3):
        for j in range(i + 1, 3):
            if np.hypot(*(robots[i, :2] - robots[j, :2])) < 2.0 * radius:
                return False
    if np.any(floor_curvature(state) > lim.max_curvature):
        return False
    if hose_self_crossings(hose) > 0:
        return False
    seg = geom.segment_length_m
    arc = np.arange(geom.n_nodes) * seg
    half_l = 0.5 * geom.robot_length_m + lim.robot_margin_m
    half_w = 0.5 * geom.robot_width_m + lim.robot_margin_m
    for i, node in enumerate(geom.attach_nodes):
        own = np.abs(arc - arc[node]) <= lim.exempt_arc_m
        c, s = np.cos(robots[i, 2]), np.sin(robots[i, 2])
        rel = hose[~own] - robots[i, :2]
        fwd = rel[:, 0] * c + rel[:, 1] * s
        lat = -rel[:, 0] * s + rel[:, 1] * c
        inside = (fwd >= -half_l) & (fwd <= half_l + lim.block_ahead_m) & (np.abs(lat) <= half_w)
        if inside.any():
            return False
    return True


def settle(
    state: HoseState,
    params=None,
    *,
    max_s: float = 2.0,
    rest_speed: float = 2e-3,
) -> HoseState | None:
    """The start ``state`` left to come to rest, the robots braked (zero setpoints).

    Parameters
    ----------
    state : HoseState
    params : PhysicsParams, optional
        The default physics' constants (:class:`cinav.hose.physics.HoseSimulator`).
    max_s : float
        Longest settling time (s), in steps of 0.1 s.
    rest_speed : float
        At rest when no hose node is faster than this (m/s).

    Returns
    -------
    HoseState or None
        At ``t = 0`` and at rest, the robots where they came to rest (the cable may drag a
        braked robot); None when the hose was still moving after ``max_s``.
    """
    from cinav.hose.physics import HoseSimulator  # physics imports nothing of the task

    sim = HoseSimulator(state, params, random_state=0)
    chunk = max(1, round(0.1 / sim.params.dt))
    for _ in range(max(1, round(max_s / (chunk * sim.params.dt)))):
        st = sim.step(np.zeros((3, 2)), chunk)
        if np.hypot(*sim.hose_velocity.T).max() < rest_speed:
            return HoseState(
                t=0.0, robots=st.robots.copy(), hose=st.hose.copy(), geometry=st.geometry
            )
    return None


def random_start(
    rng=None,
    geometry: HoseGeometry | None = None,
    *,
    settle_s: float = 0.0,
    physics=None,
    **limits,
) -> HoseState:
    """A random starting configuration within the thesis's restrictions (4.2.1).

    Parameters
    ----------
    rng : None, int or numpy.random.Generator
        Source of randomness; the same seed gives the same start.
    geometry : HoseGeometry, optional
        The rig's sizes (default: the thesis's 2 m hose, 41 nodes).
    settle_s : float
        When > 0, each drawn start is left to come to rest first (:func:`settle`, at most
        this long) and must meet the restrictions at rest; 0: the drawn shape as it is.
    physics : PhysicsParams, optional
        The physics that settles it.
    **limits
        Overrides of :class:`StartLimits` fields (e.g. ``max_curvature=0.5``).

    Returns
    -------
    HoseState
        At ``t = 0``, at rest, with exact segment lengths and the robots on their nodes.

    Raises
    ------
    ConfigError
        For an unknown limit, or when no start satisfies the limits in ``max_tries`` draws.

    Notes
    -----
    See the module docstring for how the restrictions are read.
    """
    gen = check_random_state(rng)
    geom = HoseGeometry() if geometry is None else geometry
    if not isinstance(geom, HoseGeometry):
        raise ConfigError(f"geometry: expected a HoseGeometry, got {type(geom).__name__}")
    known = set(StartLimits.__dataclass_fields__)
    unknown = sorted(set(limits) - known)
    if unknown:
        raise ConfigError(
            f"limits: unknown restriction(s) {unknown}; expected some of {sorted(known)}"
        )
    lim = StartLimits(**limits)
    if (
        isinstance(settle_s, bool)
        or not isinstance(settle_s, numbers.Real)
        or not (0.0 <= settle_s <= 60.0)
    ):
        raise ConfigError(f"settle_s: expected seconds in [0, 60], got {settle_s!r}")
    if isinstance(lim.max_tries, bool) or not isinstance(lim.max_tries, numbers.Integral):
        raise ConfigError(f"max_tries: expected an int, got {lim.max_tries!r}")
    a0, a1, a2 = geom.attach_nodes
    seg = geom.segment_length_m
    for _ in range(int(lim.max_tries)):
        p0 = np.array([gen.uniform(*lim.leader_x), gen.uniform(*lim.leader_y)])
        # the robots first (cheap restrictions), then the hose between them
        chords, ends = [], [p0]
        for n_seg in (a1 - a0, a2 - a1):
            chord = gen.uniform(*lim.chord_range_m) * n_seg * seg
            direction = np.pi + gen.uniform(-0.7, 0.7)  # the hose leaves roughly towards -x
            chords.append((n_seg, chord, direction))
            ends.append(ends[-1] + chord * np.array([np.cos(direction), np.sin(direction)]))
        if ends[2][0] < lim.rear_x_min or min(ends[0][0] - ends[1][0], ends[1][0] - ends[2][0]) < (
            lim.min_advance_m
        ):
            continue
        nodes = [p0]
        start = p0
        for n_seg, chord, direction in chords:
            rel = _half_shape(gen, n_seg, seg, chord)
            if rel is None:
                break
            ang = rel + direction
            pts = start + np.cumsum(seg * np.column_stack([np.cos(ang), np.sin(ang)]), axis=0)
            nodes.extend(pts)
            start = pts[-1]
        if len(nodes) != geom.n_nodes:
            continue
        hose = np.array(nodes)
        heading = gen.uniform(-lim.heading_spread, lim.heading_spread, 3)
        robots = np.column_stack([hose[[a0, a1, a2]], heading])
        state = HoseState(t=0.0, robots=robots, hose=hose, geometry=geom)
        if not _check(state, lim):
            continue
        if settle_s > 0:
            state = settle(state, physics, max_s=settle_s)
            if state is None or not _check(state, lim):
                continue
        return state
    raise ConfigError(
        f"limits: no starting configuration met the restrictions in {lim.max_tries} draws"
    )
