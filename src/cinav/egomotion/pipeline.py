"""The egomotion pipeline of Algorithm 3.1: frames → filtered clouds → codebooks → steps → path.

Per frame: reliability and floor filtering (:mod:`cinav.tof.reliability`, eq. 3.1), a Neural
Gas codebook of the robot-frame cloud (appendix B.2), and the planar registration of the
previous codebook onto the current one by the Evolution Strategy (3.2.3) or one of the
thesis's peers (Besl–McKay, Zinsser, Jost ICP; Chow's GA). Composition (3.2.4):
``P_t = P_{t−1} · T_t⁻¹``, where ``T_t`` maps frame ``t−1``'s points into frame ``t``.

A frame whose filtered cloud is too small to register is flagged degenerate and its step is
the identity: the run never returns NaN and goes on.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

import numpy as np

from cinav.errors import ConfigError
from cinav.tof.mount import Mount
from cinav.tof.reliability import filter_points

__all__ = ["METHODS", "EgomotionConfig", "EgomotionResult", "register_step", "run_egomotion"]

METHODS = ("es", "es-mean", "besl", "zinsser", "jost", "chow")


@dataclass(frozen=True)
class EgomotionConfig:
    """Parameters of :func:`run_egomotion`; defaults are the thesis's where it gives them.

    ``method``: registration (``METHODS``); ``codebook``: Neural Gas codevectors (100–400 in
    the thesis); ``ng_mode``: ``"batch"`` (fast) or ``"online"`` (B.2's rule);
    ``min_points``: a frame with fewer filtered points is degenerate; ``seed``: seeds the
    codebooks and the ES.
    """

    method: str = "es"
    codebook: int = 100
    ng_mode: str = "batch"
    ng_epochs: int = 10
    min_points: int = 50
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.codebook < 2:
            raise ConfigError(f"codebook must be ≥ 2 codevectors, got {self.codebook}")


@dataclass
class EgomotionResult:
    """The estimated robot path: x mm, y mm, θ deg per frame (start pose = origin)."""

    poses: np.ndarray
    steps: np.ndarray  # (n−1, 3) Δx mm, Δy mm, Δθ deg of each registration T_t
    degenerate: np.ndarray  # (n,) bool
    n_points: np.ndarray  # (n,) filtered points per frame
    seconds: float
    config: EgomotionConfig = field(default_factory=EgomotionConfig)

    @property
    def frames_per_second(self) -> float:
        return len(self.poses) / self.seconds if self.seconds > 0 else float("inf")

    def as_dict(self) -> dict:
        return {
            "poses": self.poses.tolist(),
            "steps": self.steps.tolist(),
            "degenerate": self.degenerate.tolist(),
            "n_points": self.n_points.tolist(),
            "seconds": self.seconds,
            "frames_per_second": self.frames_per_second,
            "config": asdict(self.config),
        }


def _matrix(dx: float, dy: float, dth_rad: float) -> np.ndarray:
    c, s = np.cos(dth_rad), np.sin(dth_rad)
    return np.array([[c, -s, dx], [s, c, dy], [0.0, 0.0, 1.0]])


def register_step(
    source: np.ndarray, target: np.ndarray, method: str, rng: np.random.Generator
) -> tuple[float, float, float]:
    """Planar transform (Δx, Δy, Δθ rad) taking ``source`` points onto ``target`` points."""
    if method in ("es", "es-mean"):
        from cinav.egomotion.evolution_strategy import es_register

        fit = "median" if method == "es" else "mean"
        res = es_register(source, target, rng=rng, fitness=fit)
        return tuple(float(v) for v in res.transform)  # type: ignore[return-value]
    from cinav.egomotion import genetic, icp

    if method == "chow":
        res = genetic.chow_dynamic_ga(
            source, target, planar=True, random_state=int(rng.integers(2**31))
        )
    else:
        fn = {"besl": icp.besl_mckay_icp, "zinsser": icp.zinsser_icp, "jost": icp.jost_icp}
        res = fn[method](source, target, planar=True)
    T = np.asarray(res.transform)
    if T.shape == (4, 4):
        T = T[np.ix_([0, 1, 3], [0, 1, 3])]
    return float(T[0, 2]), float(T[1, 2]), float(np.arctan2(T[1, 0], T[0, 0]))


def run_egomotion(
    frames: Iterable[tuple[np.ndarray, ...]],
    config: EgomotionConfig | None = None,
    *,
    mount: Mount | None = None,
) -> EgomotionResult:
    """Estimate the robot's planar path from ToF frames (Algorithm 3.1).

    Parameters
    ----------
    frames : iterable of (amplitude, distance, x, y, z)
        Per frame the five (144, 176) arrays of the appendix-E walk (raw orientation).
    config : EgomotionConfig, optional
    mount : Mount, optional
        The camera mount (default: the simulator's).
    """
    from cinav.egomotion.neural_gas import NeuralGas

    cfg = config or EgomotionConfig()
    rng = np.random.default_rng(cfg.seed)
    t0 = time.perf_counter()
    pose = np.eye(3)
    poses, steps, degenerate, counts = [np.zeros(3)], [], [], []
    previous: np.ndarray | None = None
    for i, frame in enumerate(frames):
        _, robot = filter_points(*frame, mount=mount)
        counts.append(len(robot))
        ok = len(robot) >= max(cfg.min_points, cfg.codebook)
        code = None
        if ok:
            ng = NeuralGas(cfg.codebook, mode=cfg.ng_mode, n_epochs=cfg.ng_epochs,
                           random_state=cfg.seed + i)  # fmt: skip
            code = ng.fit(robot[:, :2]).codebook_
        degenerate.append(not ok)
        if i == 0:
            previous = code
            continue
        if code is None or previous is None:
            step = (0.0, 0.0, 0.0)
        else:
            step = register_step(previous, code, cfg.method, rng)
        steps.append([step[0], step[1], np.degrees(step[2])])
        pose = pose @ np.linalg.inv(_matrix(*step))
        poses.append([pose[0, 2], pose[1, 2], np.degrees(np.arctan2(pose[1, 0], pose[0, 0]))])
        previous = code if code is not None else previous
    P = np.asarray(poses)
    if len(P) > 1:  # θ accumulated, as the thesis's odometry
        P[:, 2] = np.degrees(np.unwrap(np.radians(P[:, 2])))
    return EgomotionResult(
        poses=P,
        steps=np.asarray(steps).reshape(-1, 3),
        degenerate=np.asarray(degenerate, dtype=bool),
        n_points=np.asarray(counts),
        seconds=time.perf_counter() - t0,
        config=cfg,
    )
