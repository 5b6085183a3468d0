"""The on-robot dual-LHAM experiments of thesis section 2.3.2, in the simulated laboratory.

"Each experiment consists in the definition of a path through our laboratory, which must be
covered by the robot several times, at a speed of 250 mm/sec. In the first walk, the robot
generates a map … In the next walks, the robot tries to perform the self-localization based
on the map generated in the first walk without any stop in its movement." Two paths:

- ``"straight"``: "a straight path 3 meters long, travelled in both directions" — 3 m east
  along the laboratory, a turn on the spot, 3 m back (figure 2.4); "A 10 positions map".
- ``"x"``: "an X on the laboratory's floor. The cross is made of two arms of 3.6 meters long
  and two horizontal lines of 3 meters long" (figures 2.7, 2.8); "The map is formed by 22
  positions" (13.2 m at 60 cm).

Map views are stored "with a constant separation of 60 cm, as measured by odometry"; five
test runs follow. :func:`run_robot_experiment` does that in the laboratory of
:func:`cinav.simulate.building.floor3` and scores every frame with the XOR rule.

Decisions (the thesis leaves these open)
----------------------------------------
* **Frames.** One every 1/3 s ("The frame rate was of about 3 fps"): a frame every 83 mm at
  250 mm/s; turns on the spot at 60°/s (the 180° turn of the straight path takes ~9 frames,
  the thesis's "wide zone without localization … (images 40 to 50)").
* **Motion.** The robot follows the path by odometry, so the odometry reads the nominal
  path and the true path departs from it: a start pose error (σ 2 cm, 1°, the robot placed
  by hand), a distance scale error (σ 1 %) and turn error (σ 2 % of the angle) per run, and
  a heading random walk (σ 0.5°/√m) while driving.
* **Ground truth** of a frame: the map position of least ``‖Δxy‖ + 0.5 m/rad · |Δθ|`` (true
  poses). The straight path passes every point twice, facing opposite ways, and the X
  crosses itself: position alone cannot tell which stored view a frame should recall.
* **Recalls.** ``strict``: the lattice recall itself (tolerance 0); ``tolerant``: a
  fraction ``tolerance`` of violating pixels accepted (:class:`DualLHAMMemory`). The
  simulated camera's noise alone makes a view violate its own re-rendering by ~2 % of its
  pixels, so the strict recall mostly answers "none".
* **Counting.** The thesis's "correct 85 %–90 %, wrong 1 %–5 %, multiple … around 10 %" add
  up to ~100 % without the "none" frames: :attr:`RunResult.thesis_fractions` are correct,
  wrong and multiple over the frames that recognised something; ``none`` is reported
  separately, over all frames.
* **Frame rate.** Frames per second of :meth:`Localiser.step` (binarisation and recall,
  no rendering), beside the thesis's ≈ 3 fps (2.6 fps on the X) on the robot's 400 MHz CPU.
* **Unsupervised map** (2.3.1, 2.6): the map run's frames through
  :func:`~cinav.places.view_memory.map_unsupervised` (a new view whenever no stored one
  recognises the frame), with the recall it is localised with.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cinav._checks import check_int, check_positive
from cinav.config import Config
from cinav.places._common import check_choice
from cinav.places.localiser import Localiser, build_map
from cinav.places.view_memory import (
    NONE,
    outcome_fractions,
)

__all__ = [
    "LAB_PATHS",
    "RobotExperimentConfig",
    "RobotExperimentResult",
    "RobotRun",
    "RunResult",
    "ground_truth",
    "map_indices",
    "run_robot_experiment",
    "simulate_robot_run",
]

#: the two laboratory paths of 2.3.2 in the plan of :func:`~cinav.simulate.building.floor3`
#: (metres); the robot starts at the first point facing the second
LAB_PATHS: dict[str, np.ndarray] = {
    "straight": np.array([(1.5, 2.5), (4.5, 2.5), (1.5, 2.5)]),
    "x": np.array([(1.5, 1.8), (4.5, 3.8), (1.5, 3.8), (4.5, 1.8), (1.5, 1.8)]),
}

#: the thesis's map sizes and frame rates (2.3.2)
THESIS: dict[str, Any] = {
    "straight": {"positions": 10, "fps": 3.0},
    "x": {"positions": 22, "fps": 2.6},
    "fractions": "correct 85–90 %, wrong 1–5 % (worst 10 %), multiple ~10 % (worst 24 %); "
    "X path: correct ~90 %, wrong 1–3 %, multiple ~10 %",
}

RECALLS = ("strict", "tolerant")
MAP_KINDS = ("fixed", "unsupervised")
TRUTH_M_PER_RAD = 0.5


@dataclass(frozen=True)
class RobotExperimentConfig(Config):
    """Parameters of :func:`run_robot_experiment`; defaults are the thesis's (module docstring).

    Attributes
    ----------
    path : {"straight", "x"}
    runs : int
        Test runs after the map run (5).
    speed_mm_s, turn_deg_s, fps : float
        Driving speed (250 mm/s), turning speed on the spot, frames per second (3).
    spacing_m : float
        Odometry distance between map views (0.6 m).
    tolerance : float
        The tolerant recall's fraction of violating pixels.
    luminosity_tolerance : float or None
        The luminosity gate (grey levels).
    start_sigma_m, start_heading_sigma_deg, scale_sigma, turn_sigma, drift_deg_per_sqrt_m
        The motion errors of the module docstring.
    building_seed : int
    """

    path: str = "straight"
    runs: int = 5
    speed_mm_s: float = 250.0
    turn_deg_s: float = 60.0
    fps: float = 3.0
    spacing_m: float = 0.6
    tolerance: float = 0.4
    luminosity_tolerance: float | None = 30.0
    spot_margin: int = 0
    start_sigma_m: float = 0.02
    start_heading_sigma_deg: float = 1.0
    scale_sigma: float = 0.01
    turn_sigma: float = 0.02
    drift_deg_per_sqrt_m: float = 0.5
    building_seed: int = 0

    def __post_init__(self) -> None:
        n = "RobotExperimentConfig"
        check_choice(f"{n}.path", self.path, tuple(LAB_PATHS))
        check_int(f"{n}.runs", self.runs, low=1)
        for k in ("speed_mm_s", "turn_deg_s", "fps", "spacing_m"):
            check_positive(f"{n}.{k}", getattr(self, k), allow_zero=False)
        for k in ("start_sigma_m", "start_heading_sigma_deg", "scale_sigma", "turn_sigma",
                  "drift_deg_per_sqrt_m"):  # fmt: skip
            check_positive(f"{n}.{k}", getattr(self, k))
        check_int(f"{n}.building_seed", self.building_seed)
        if not 0.0 <= float(self.tolerance) < 1.0:
            from cinav.errors import ConfigError

            raise ConfigError(f"{n}.tolerance must be in [0, 1), got {self.tolerance!r}")


@dataclass
class RobotRun:
    """One run along a lab path: true poses and odometry (x m, y m, θ rad) every frame."""

    path: str
    run: int
    true_poses: np.ndarray
    odometry: np.ndarray
    building_seed: int = 0

    def __len__(self) -> int:
        return len(self.true_poses)

    def frame(self, i: int) -> np.ndarray:
        """The camera view of frame ``i`` (rendered on each call)."""
        seed = (self.run * 100_003 + i) & 0x7FFFFFFF
        return _lab_scene(self.building_seed).render(self.true_poses[i], noise_seed=seed)

    def frames(self) -> list[np.ndarray]:
        return [self.frame(i) for i in range(len(self))]


@functools.lru_cache(maxsize=2)
def _lab_scene(building_seed: int):
    from cinav.simulate.building import floor3
    from cinav.simulate.render import Scene

    return Scene(floor3(building_seed))


def _wrap(a: np.ndarray | float) -> Any:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def simulate_robot_run(
    path: str, run: int, seed: int = 0, config: RobotExperimentConfig | None = None
) -> RobotRun:
    """The poses of one run (run 0: the map run) along a lab path; module docstring."""
    cfg = config or RobotExperimentConfig(path=path)
    check_choice("simulate_robot_run: path", path, tuple(LAB_PATHS))
    P = LAB_PATHS[path]
    rng = np.random.default_rng([int(seed), list(LAB_PATHS).index(path), int(run)])
    heads = np.arctan2(np.diff(P[:, 1]), np.diff(P[:, 0]))
    lengths = np.hypot(*np.diff(P, axis=0).T)
    odo = np.array([P[0, 0], P[0, 1], heads[0]])
    true = odo + rng.normal(0, 1, 3) * [cfg.start_sigma_m, cfg.start_sigma_m,
                                       math.radians(cfg.start_heading_sigma_deg)]  # fmt: skip
    scale = 1.0 + rng.normal(0, cfg.scale_sigma)
    turn_gain = 1.0 + rng.normal(0, cfg.turn_sigma)
    v, w = cfg.speed_mm_s / 1000.0, math.radians(cfg.turn_deg_s)
    sub = 8  # sub-steps per frame interval
    dt = 1.0 / cfg.fps / sub
    drift = math.radians(cfg.drift_deg_per_sqrt_m)
    rec_true, rec_odo = [true.copy()], [odo.copy()]
    for k in range(len(lengths)):
        turn = float(_wrap(heads[k] - odo[2])) if k > 0 else 0.0
        for _ in range(math.ceil(abs(turn) / (w * dt))):
            step = math.copysign(min(w * dt, abs(turn)), turn)
            turn -= step
            odo[2] += step
            true[2] += step * turn_gain
            rec_true.append(true.copy())
            rec_odo.append(odo.copy())
        left = float(lengths[k])
        while left > 1e-9:
            ds = min(v * dt, left)
            left -= ds
            odo[:2] += ds * np.array([math.cos(odo[2]), math.sin(odo[2])])
            true[2] += drift * math.sqrt(ds) * rng.normal()
            true[:2] += ds * scale * np.array([math.cos(true[2]), math.sin(true[2])])
            rec_true.append(true.copy())
            rec_odo.append(odo.copy())
    true_poses, odometry = np.array(rec_true)[::sub], np.array(rec_odo)[::sub]
    return RobotRun(path, int(run), true_poses, odometry, cfg.building_seed)


def _map_run_frames(run: RobotRun, spacing_m: float) -> int:
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(run.odometry[:, :2], axis=0).T))])
    return int(np.searchsorted(s, s[-1] - 0.5 * spacing_m))


def map_indices(run: RobotRun, spacing_m: float = 0.6) -> np.ndarray:
    """Frames of a map run stored by the fixed-spacing map (a view every ``spacing_m``).

    The thesis's 10 (6 m) and 22 (13.2 m) positions are the marks before the path's end:
    the map run stops half a spacing before it.
    """
    from cinav.places.view_memory import fixed_spacing_indices

    n = _map_run_frames(run, spacing_m)
    return fixed_spacing_indices(run.odometry[:n, :2] * 1000.0, 1000.0 * spacing_m)


def ground_truth(poses: np.ndarray, map_poses: np.ndarray) -> np.ndarray:
    """The map position of least ``‖Δxy‖ + 0.5 m/rad · |Δθ|`` for every pose (0-based)."""
    P, M = np.asarray(poses, dtype=np.float64), np.asarray(map_poses, dtype=np.float64)
    d = np.linalg.norm(P[:, None, :2] - M[None, :, :2], axis=2)
    d += TRUTH_M_PER_RAD * np.abs(_wrap(P[:, None, 2] - M[None, :, 2]))
    return np.argmin(d, axis=1)


@dataclass
class RunResult:
    """One test run localised against one map with one recall."""

    run: int
    n_frames: int
    fractions: dict[str, float]  # over all frames: correct, wrong, multiple, none
    thesis_fractions: dict[str, float]  # correct, wrong, multiple over the answered frames
    fps: float
    staircase: np.ndarray = field(repr=False)  # −1 none, 0 multiple, k ≥ 1 position k
    truth: np.ndarray = field(repr=False)  # 1-based true position

    def as_dict(self) -> dict[str, Any]:
        return {
            "run": self.run,
            "n_frames": self.n_frames,
            "fractions": self.fractions,
            "thesis_fractions": self.thesis_fractions,
            "fps": self.fps,
            "staircase": self.staircase.tolist(),
            "truth": self.truth.tolist(),
        }


def _score(codes: np.ndarray, truth: np.ndarray) -> tuple[dict, dict, np.ndarray]:
    out = np.where(codes == NONE, 3, np.where(codes < 0, 2, np.where(codes == truth, 0, 1)))
    fr = outcome_fractions(out)
    answered = max(1, int(np.sum(out != 3)))
    names = ("correct", "wrong", "multiple")
    thesis = {k: float(np.sum(out == c)) / answered for c, k in enumerate(names)}
    stair = np.where(codes == NONE, -1, np.where(codes < 0, 0, codes + 1))
    return fr, thesis, stair


@dataclass
class RobotExperimentResult:
    """Per map kind and recall: the map size and the five runs (JSON via :meth:`as_dict`)."""

    config: RobotExperimentConfig
    map_sizes: dict[str, dict[str, int]]  # kind → recall → views
    runs: dict[str, dict[str, list[RunResult]]]  # kind → recall → runs
    map_poses: dict[str, dict[str, np.ndarray]] = field(repr=False)
    paths: list[np.ndarray] = field(repr=False)  # true poses of every run (map run first)

    def summary(self, kind: str, recall: str) -> dict[str, float]:
        """Mean over the runs of the thesis fractions, the none rate and fps; worst cases."""
        rs = self.runs[kind][recall]
        out = {k: float(np.mean([r.thesis_fractions[k] for r in rs])) for k in
               ("correct", "wrong", "multiple")}  # fmt: skip
        out["none"] = float(np.mean([r.fractions["none"] for r in rs]))
        out["worst_wrong"] = float(max(r.thesis_fractions["wrong"] for r in rs))
        out["worst_multiple"] = float(max(r.thesis_fractions["multiple"] for r in rs))
        out["correct_of_all"] = float(np.mean([r.fractions["correct"] for r in rs]))
        out["fps"] = float(np.mean([r.fps for r in rs]))
        out["views"] = float(self.map_sizes[kind][recall])
        return out

    def as_dict(self) -> dict[str, Any]:
        return {
            "config": self.config.to_dict(),
            "thesis": THESIS[self.config.path] | {"fractions": THESIS["fractions"]},
            "map_sizes": self.map_sizes,
            "summary": {k: {r: self.summary(k, r) for r in self.runs[k]} for k in self.runs},
            "runs": {
                k: {r: [x.as_dict() for x in v] for r, v in d.items()} for k, d in self.runs.items()
            },
        }


def run_robot_experiment(
    config: RobotExperimentConfig | None = None, *, seed: int = 0
) -> RobotExperimentResult:
    """Map on run 0, localise runs 1…``runs`` with the strict and the tolerant recall.

    Both a fixed-spacing map (a view every ``spacing_m`` of odometry) and an unsupervised
    one (2.3.1) are built from the map run, for each recall; see the module docstring.
    """
    cfg = config or RobotExperimentConfig()
    tol = {"strict": 0.0, "tolerant": float(cfg.tolerance)}
    map_run = simulate_robot_run(cfg.path, 0, seed, cfg)
    # the thesis's 10 (6 m) and 22 (13.2 m) positions are the marks before the path's end:
    # the map run ends half a spacing before it (its last frames would store the end mark)
    n_map = _map_run_frames(map_run, cfg.spacing_m)
    frames = [map_run.frame(i) for i in range(n_map)]
    odo_mm = map_run.odometry[:n_map, :2] * 1000.0
    maps: dict[str, dict[str, Any]] = {}
    sizes: dict[str, dict[str, int]] = {}
    map_poses: dict[str, dict[str, Any]] = {}
    for kind in MAP_KINDS:
        maps[kind], sizes[kind], map_poses[kind] = {}, {}, {}
        for recall, t in tol.items():
            how: dict[str, Any] = (
                {"odometry": odo_mm, "spacing_m": cfg.spacing_m}
                if kind == "fixed"
                else {"unsupervised": True}
            )
            m = build_map(frames, "lham", positions=map_run.true_poses[:n_map], tolerance=t,
                          luminosity_tolerance=cfg.luminosity_tolerance,
                          spot_margin=cfg.spot_margin, **how)  # fmt: skip
            maps[kind][recall], sizes[kind][recall] = m, m.n_places
            map_poses[kind][recall] = m.pose
    del frames
    runs: dict[str, dict[str, list[RunResult]]] = {k: {r: [] for r in tol} for k in MAP_KINDS}
    paths = [map_run.true_poses]
    for i in range(1, int(cfg.runs) + 1):
        run = simulate_robot_run(cfg.path, i, seed, cfg)
        paths.append(run.true_poses)
        frames = run.frames()
        for kind in MAP_KINDS:
            for recall in tol:
                m = maps[kind][recall]
                assert m.pose is not None
                truth = ground_truth(run.true_poses, m.pose)
                loc = Localiser(m)
                steps = [loc.step(f) for f in frames]
                codes = np.array([s.place for s in steps])
                fr, thesis, stair = _score(codes, truth)
                secs = sum(s.seconds for s in steps)
                runs[kind][recall].append(
                    RunResult(
                        i,
                        len(frames),
                        fr,
                        thesis,
                        len(steps) / secs if secs else float("inf"),
                        stair,
                        truth + 1,
                    )
                )
    return RobotExperimentResult(cfg, sizes, runs, map_poses, paths)
