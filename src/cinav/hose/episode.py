"""Closed-loop episodes of the hose-transport task and their measures (thesis 4.2.1, fig. 4.5).

One episode is the thesis's experiment of figure 4.5 with the rig replaced by the simulator:
a random start within the restrictions of 4.2.1 (:func:`cinav.hose.task.random_start`), then
one :meth:`cinav.hose.loop.HoseLoop.step` per camera frame (10 Hz; Algorithms 4.1, 4.2 and
C.1) until the goal, the leader out of view, or the time limit. :func:`run_episode` drives the
loop and measures it on the true state; :func:`run_episodes` runs a batch from random starts.

Measures (decisions where the thesis is silent):

* The controller gets the image curvatures (:mod:`cinav.hose.loop`); the floor curvatures are
  kept and reported beside them.
* Loops: the hose crossing itself at a frame (``loops``: two non-adjacent segments with a
  point in common, :func:`cinav.hose.metrics.self_crossing_pairs`) is split into folds at a
  bearing, crossings under a robot's body and crossings on the open floor
  (:func:`cinav.hose.metrics.classify_crossings`; ``loops_away_from_bearings``,
  ``loops_on_floor``, ``loop_frames``).
* ``stops``: the number of times a follower's firmware went from moving to stopped (a stop
  *episode*, not a count of the stop packets it executed: the controller's periodic refresh
  re-sends the current level, so executed stop commands count refreshes too; both are
  reported, the executed count as ``stop_commands_executed``).
* Curvature error: |perceived − true| in the image, over the frames where both are defined;
  the truth is :func:`cinav.hose.perception.true_curvature` of the state the frame shows.
* Real-time factor: simulated time over the wall time of the loop's four stages (render,
  perceive, control + radio, physics); the evaluation's own work (true curvatures, metrics,
  recording) is timed apart and left out.

The library leaves process-wide settings alone (OpenCV's thread count included): a benchmark
that wants perception on one core sets ``cv2.setNumThreads(1)`` itself.
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from cinav._checks import check_int
from cinav.errors import ConfigError
from cinav.hose.camera import OverheadCamera
from cinav.hose.loop import BACKENDS, STAGES, EpisodeConfig, HoseLoop, StepResult
from cinav.hose.metrics import EpisodeMetrics
from cinav.hose.perception import true_curvature
from cinav.hose.radio import SPEED_COMMANDS

__all__ = [
    "BACKENDS",
    "MAX_EPISODES",
    "MAX_SIMULATED_S",
    "EpisodeConfig",
    "EpisodeResult",
    "check_episode_budget",
    "run_episode",
    "run_episodes",
]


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
        (both segments within :data:`~cinav.hose.metrics.KINK_SEGMENTS` segments of the same
        robot's node: the hose folding under a robot, which the free-rotating bearing allows,
        rather than a loop on the floor).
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
        Overlay frames when ``record_frames`` (:func:`cinav.viz.hose.episode_gif`,
        :func:`cinav.viz.hose.figure_4_5`).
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


def _seed_repr(seed: Any) -> Any:
    if isinstance(seed, (list, tuple)):
        return [int(s) for s in seed]
    if isinstance(seed, numbers.Integral):
        return int(seed)
    return repr(seed)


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
    ``HoseLoop(config, seed)`` stepped until :meth:`~cinav.hose.loop.HoseLoop.end_reason` or
    the time limit; see the module docstring for the measures.
    """
    loop = HoseLoop(config, seed)
    return _drive(loop, seed)


def _drive(loop: HoseLoop, seed: Any) -> EpisodeResult:
    """Step ``loop`` to the end of its episode, measuring every frame's true state."""
    cfg = loop.config
    clock = time.perf_counter
    metrics = EpisodeMetrics()
    ev = _Evaluation(loop.camera, cfg)
    max_frames = math.ceil(cfg.time_limit_s * cfg.camera_hz - 1e-9)
    stage = dict.fromkeys((*STAGES, "evaluation"), 0.0)  # seconds
    end_reason, time_to_goal = "time_limit", None
    for frame in range(max_frames + 1):
        state = loop.state
        t0 = clock()
        metrics.update(state)
        stage["evaluation"] += clock() - t0
        reason = loop.end_reason(state)
        if reason is not None:
            end_reason = reason
            time_to_goal = round(float(state.t), 9) if reason == "goal" else None
            break
        if frame == max_frames:
            break
        step = loop.step()
        for name in STAGES:
            stage[name] += step.timings_ms[name] / 1000.0
        t0 = clock()
        ev.add(step)
        stage["evaluation"] += clock() - t0
    return _result(loop, seed, metrics, ev, stage, end_reason, time_to_goal)


class _Evaluation:
    """Per-frame measures of a loop's steps: curvature errors, detection, trace, frames."""

    def __init__(self, camera: OverheadCamera, cfg: EpisodeConfig) -> None:
        self.camera = camera
        self.record = cfg.record_frames
        self.record_every = max(1, round(cfg.record_every_s * cfg.camera_hz))
        self.frames = 0
        self.detected = 0
        self.err_img: list[float] = []
        self.err_floor: list[float] = []
        self.trace: dict[str, list] = {
            "t": [], "leader_x": [], "curvature": [], "curvature_true": [],
            "curvature_floor": [], "levels": [], "chords": [],
        }  # fmt: skip
        self.recorded: list[tuple[float, np.ndarray]] = []

    def add(self, step: StepResult) -> None:
        state = step.state
        assert state is not None, "episodes run on the simulator, whose steps hold the state"
        c, c_floor = step.curvature, step.curvature_floor
        c_true, c_floor_true = true_curvature(state, self.camera)
        found = np.isfinite(c)
        self.detected += bool(found.all())
        ok = found & np.isfinite(c_true)
        self.err_img.extend(np.abs(c[ok] - c_true[ok]).tolist())
        okf = np.isfinite(c_floor) & np.isfinite(c_floor_true)
        self.err_floor.extend(np.abs(c_floor[okf] - c_floor_true[okf]).tolist())
        tr = self.trace
        tr["t"].append(step.t)
        tr["leader_x"].append(float(state.robots[0, 0]))
        tr["curvature"].append(c.tolist())
        tr["curvature_true"].append(c_true.tolist())
        tr["curvature_floor"].append(c_floor.tolist())
        tr["levels"].append(list(step.levels))
        tr["chords"].append(step.chords.tolist())
        if self.record and step.frame % self.record_every == 0:
            self.recorded.append((step.t, step.overlay()))
        self.frames += 1


def _mean_max(values: list[float]) -> tuple[float, float]:
    if not values:
        return math.nan, math.nan
    return float(np.mean(values)), float(np.max(values))


def _result(
    loop: HoseLoop,
    seed: Any,
    metrics: EpisodeMetrics,
    ev: _Evaluation,
    stage: dict[str, float],
    end_reason: str,
    time_to_goal: float | None,
) -> EpisodeResult:
    """The episode's :class:`EpisodeResult` from the loop and the measures."""
    state = loop.state
    frames = ev.frames
    wall = sum(stage[s] for s in STAGES)
    sim_time = round(float(state.t), 9)
    summary = metrics.summary()
    stop_cmd = SPEED_COMMANDS["stop"]
    err_mean, err_max = _mean_max(ev.err_img)
    floor_mean, floor_max = _mean_max(ev.err_floor)
    any_, folds = metrics.states_with_crossings, metrics.states_with_only_bearing_folds
    on_floor = metrics.states_with_floor_crossings
    return EpisodeResult(
        seed=seed,
        goal_reached=end_reason == "goal",
        end_reason=end_reason,
        time_to_goal_s=time_to_goal,
        sim_time_s=sim_time,
        wall_time_s=wall,
        realtime_factor=sim_time / wall if wall > 0 else math.nan,
        frames=frames,
        detection_rate=ev.detected / frames if frames else math.nan,
        curvature_error_mean=err_mean,
        curvature_error_max=err_max,
        curvature_floor_error_mean=floor_mean,
        curvature_floor_error_max=floor_max,
        fraction_in_band=[float(v) for v in summary["fraction_in_band"]],
        stops=list(loop.stops),
        stop_commands_executed=[
            sum(1 for c, _ in loop.firmware[k].executed if c == stop_cmd) for k in (1, 2)
        ],
        commands_sent=int(loop.transmitter.sent_commands),
        packets_lost=int(loop.channel.stats["lost"]),
        metrics=summary,
        loops=bool(summary["max_self_crossings"] > 0),
        loops_away_from_bearings=any_ > folds,
        loops_on_floor=on_floor > 0,
        loop_frames={"any": any_, "bearing_folds_only": folds, "on_floor": on_floor},
        timings_ms={k: 1000.0 * v / max(frames, 1) for k, v in stage.items()},
        start={"robots": loop.start.robots.tolist(), "hose": loop.start.hose.tolist()},
        end={"robots": state.robots.tolist(), "hose": state.hose.tolist()},
        trace=ev.trace,
        frames_recorded=ev.recorded,
    )


def _nanmean(values: Sequence[float | None]) -> float:
    arr = np.asarray([v for v in values if v is not None], dtype=float)
    arr = arr[np.isfinite(arr)]
    return float(arr.mean()) if arr.size else math.nan


#: The most episodes of one run.
MAX_EPISODES = 10_000

#: The most simulated time one run may ask for (episodes × ``time_limit_s``): 100,000 s,
#: e.g. 555 episodes of the thesis's 180 s; about a day of simulated time, hours of wall time.
MAX_SIMULATED_S = 100_000.0


def check_episode_budget(n: int, time_limit_s: float) -> None:
    """Refuse a run of ``n`` episodes that could exceed :data:`MAX_EPISODES` episodes or
    :data:`MAX_SIMULATED_S` simulated seconds (each episode may run to its time limit).

    Raises
    ------
    ConfigError
        Naming the episode count and the time limit.
    """
    n = check_int("n (episodes)", n, low=1)
    if n > MAX_EPISODES:
        raise ConfigError(f"episodes: expected at most {MAX_EPISODES}, got {n}")
    if n * float(time_limit_s) > MAX_SIMULATED_S:
        raise ConfigError(
            f"episodes × time_limit_s = {n} × {time_limit_s:g} s exceeds the "
            f"{MAX_SIMULATED_S:g} simulated seconds one run may take; run fewer or shorter "
            "episodes"
        )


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
    check_int("n (episodes)", n, low=1)
    check_int("seed", seed)
    cfg = EpisodeConfig() if config is None else config
    check_episode_budget(n, cfg.time_limit_s)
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
        "config": cfg.to_dict(),
        "records": [r.as_dict() for r in results],
    }
    if keep:
        out["results"] = results
    if record:
        out["recorded"] = {k: results[k] for k in record if 0 <= k < len(results)}
    return out
