"""The egomotion pipeline of Algorithm 3.1: frames → filtered clouds → registrations → path.

Per frame (thesis methods): reliability and floor filtering (:mod:`cinav.tof.reliability`,
eq. 3.1; done by :mod:`cinav.datasets.depth_sequence` for datasets), a Neural Gas codebook of
the cloud (appendix B.2), and the registration of the previous codebook onto the current one by
the Evolution Strategy (3.2.3) or one of the thesis's peers (Besl–McKay, Zinsser, Jost ICP;
Chow's GA). Composition (3.2.4): ``P_t = P_{t−1} · T_t⁻¹``, where ``T_t`` maps frame ``t−1``'s
points into frame ``t``.

cinav's methods (not in the thesis; the thesis-faithful ES keeps its own row everywhere):

* ``"p2pl"``: robust point-to-plane ICP (:mod:`cinav.egomotion.point_to_plane`) of the
  current frame's voxelised cloud against a *keyframe* (a new keyframe when the motion since
  the last exceeds ``keyframe_mm`` or ``keyframe_deg``: frame-to-keyframe registration does
  not add up a random walk of frame-to-frame errors while the robot is slow), started from a
  motion prior;
* ``"es-p2pl"``: the thesis's ES on the codebooks, started from the prior, gives the starting
  guess of the same refinement (the ES as a global, derivative-free search).
* ``"es-dense"``: the thesis's ES (null-motion start, median fitness, same σ and generation
  cap) with one change: each hypothesis's fitness is the median distance from the moved
  previous codebook to the current frame's *dense* filtered cloud, not to its codebook, so the
  target's quantisation (the codevector spacing) no longer floors the matching distances.
* ``manhattan=True`` (either of cinav's methods, planar motion): each frame's heading is
  fused with the walls' orientation modulo 90° (:mod:`cinav.egomotion.manhattan`), an
  absolute heading that does not drift in a rectangular room.

Motion prior (``prior``): ``"none"`` (the null motion, the thesis's ES initialisation),
``"constant-velocity"`` (the previous step), or ``"odometry"`` (the dataset's odometry step:
fusing with odometry is one of the project's additions to the thesis). ``"auto"`` picks
``"none"`` for the thesis's methods and, for cinav's, odometry when the data have it, else
constant velocity.

Degenerate frames: a frame whose cloud has fewer than ``min_points`` points, a refinement with
fewer than ``min_inlier_fraction`` of its points matched, or an *observability* (the smallest
over the largest eigenvalue of the translational block of the point-to-plane information
matrix; 0 when a single flat wall leaves a direction unconstrained) below
``min_observability`` is flagged; its step is the prior (the null motion for ``prior="none"``).
The run never returns NaN and goes on.

The per-frame step is :meth:`cinav.egomotion.odometry.Egomotion.register_frame`;
:func:`run_egomotion` is a loop over it (plus the offline smoothing of ``manhattan_smooth``),
and :func:`cinav.egomotion.run.run_dataset` the driver over a dataset folder that writes the
result files. :class:`EgomotionConfig`, :func:`default_config` and :func:`register_step` live in
:mod:`cinav.egomotion.config` and :mod:`cinav.egomotion.odometry` and are re-exported here.
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from cinav.egomotion.config import CINAV_METHODS as CINAV_METHODS
from cinav.egomotion.config import HANDHELD_DEFAULTS as HANDHELD_DEFAULTS
from cinav.egomotion.config import METHODS as METHODS
from cinav.egomotion.config import PRIORS as PRIORS
from cinav.egomotion.config import THESIS_METHODS as THESIS_METHODS
from cinav.egomotion.config import EgomotionConfig as EgomotionConfig
from cinav.egomotion.config import default_config as default_config
from cinav.egomotion.odometry import CodebookCache as CodebookCache
from cinav.egomotion.odometry import Egomotion as Egomotion
from cinav.egomotion.odometry import PreparedFrame as PreparedFrame
from cinav.egomotion.odometry import StepResult as StepResult
from cinav.egomotion.odometry import register_step as register_step
from cinav.errors import ConfigError
from cinav.geometry import matrices_m_to_mm, matrices_mm_to_m, planar_path
from cinav.tof.mount import Mount

__all__ = [
    "CINAV_METHODS",
    "HANDHELD_DEFAULTS",
    "METHODS",
    "PRIORS",
    "THESIS_METHODS",
    "CodebookCache",
    "Egomotion",
    "EgomotionConfig",
    "EgomotionResult",
    "PreparedFrame",
    "StepResult",
    "default_config",
    "register_step",
    "run_egomotion",
]


@dataclass
class EgomotionResult:
    """The estimated path.

    Attributes
    ----------
    matrices : ndarray (n, 4, 4)
        Pose of each frame in the first frame's coordinates (translation in metres).
    poses : ndarray (n, 3)
        Planar x mm, y mm, θ deg (accumulated) of the same poses (the thesis's table format).
    steps : ndarray (n − 1, 4, 4)
        Relative motion ``P_{t−1}⁻¹ P_t`` of each frame (metres).
    degenerate : ndarray (n,) of bool
    observability : ndarray (n,)
        The degeneracy measure of each registration (1 for the first frame; NaN where the
        method does not measure it).
    n_points : ndarray (n,)
    seconds : float
        Wall time of the whole run (reading the frames included).
    codebook_seconds : float
        Time spent fitting the codebooks (those reused from a
        :class:`~cinav.egomotion.odometry.CodebookCache` counted at their fit time).
    reused_codebook_seconds : float
        The share of ``codebook_seconds`` taken from the cache (not in ``seconds``).
    """

    matrices: np.ndarray
    poses: np.ndarray
    steps: np.ndarray
    degenerate: np.ndarray
    observability: np.ndarray
    n_points: np.ndarray
    seconds: float
    config: EgomotionConfig = field(default_factory=EgomotionConfig)
    prior: str = "none"
    dof: str = "planar"
    codebook_seconds: float = 0.0
    reused_codebook_seconds: float = 0.0

    @property
    def frames_per_second(self) -> float:
        return len(self.poses) / self.seconds if self.seconds > 0 else float("inf")

    def camera_matrices(self, mount: Mount | None = None) -> np.ndarray:
        """The camera's path (n, 4, 4), metres, in the same frame as :attr:`matrices`.

        For planar (robot-frame) runs: each robot pose composed with the mount's raw-camera →
        robot transform. The camera sits right of the rotation axis, so a right turn moves it
        back and left: the "loop artifacts" at right-turning corners of figure 3.8, which
        "correspond to the true motion of the camera". For 6-DoF runs the path is the camera's.
        """
        if self.dof != "planar":
            return self.matrices.copy()
        from cinav.tof.mount import MOUNT_ROTATION

        m = mount or Mount()
        C = np.eye(4)
        C[:3, :3] = MOUNT_ROTATION
        C[:3, 3] = m.offset_m
        return self.matrices @ C

    def as_dict(self) -> dict:
        return {
            "poses": self.poses.tolist(),
            "degenerate": self.degenerate.tolist(),
            "observability": [None if not np.isfinite(v) else float(v) for v in self.observability],
            "n_points": self.n_points.tolist(),
            "seconds": self.seconds,
            "frames_per_second": self.frames_per_second,
            "prior": self.prior,
            "dof": self.dof,
            "config": self.config.to_dict(),
        }


def run_egomotion(
    frames: Iterable,
    config: EgomotionConfig | None = None,
    *,
    mount: Mount | None = None,
    odometry: np.ndarray | None = None,
    planar: bool | None = None,
    progress=None,
    codebook_cache: CodebookCache | None = None,
    prepare_ahead: bool | None = None,
) -> EgomotionResult:
    """Estimate the path from depth frames (Algorithm 3.1, and cinav's methods).

    Parameters
    ----------
    frames : iterable, or a :class:`cinav.datasets.depth_sequence.DepthSequence`
        Per frame either the five (144, 176) arrays (amplitude, distance, x, y, z) of an
        appendix-E walk (filtered here with the thesis's rules and ``mount``), or an (n, 3)
        cloud in mm (robot frame, z up, for planar motion; camera frame for 6-DoF).
    config : EgomotionConfig
    mount : Mount, optional
        The camera mount for raw ToF frames (default: the simulator's).
    odometry : (n, 4, 4) ndarray, optional
        Odometry poses (translation in metres) for ``prior="odometry"``; taken from the
        sequence when it has them.
    planar : bool, optional
        Planar robot motion; default: the sequence's ``planar``, else True.
    progress : callable, optional
        Called with the frame index after each frame.
    codebook_cache : CodebookCache, optional
        Codebooks shared with other runs over the same frames (fitted once per frame).
    prepare_ahead : bool, optional
        Filter the next frame and fit its codebook in a second thread while the current one
        registers (:meth:`Egomotion.prepare`; the numba kernels release the GIL). The path
        is the same to the bit either way: each frame's codebook depends on the frame and
        its seed alone. Default: on where the process may use two or more CPUs and the
        method registers codebooks without the warm start (:attr:`Egomotion.prepares_ahead`).
    """
    cfg = config or EgomotionConfig()
    if odometry is None:
        odometry = getattr(frames, "odometry", None)
    if planar is None:
        planar = bool(getattr(frames, "planar", True))
    if isinstance(frames, Sequence) or hasattr(frames, "clouds"):
        frames = getattr(frames, "clouds", frames)
    ego = Egomotion(
        cfg,
        planar=planar,
        mount=mount,
        has_odometry=odometry is not None,
        codebook_cache=codebook_cache,
    )
    odo = None if odometry is None else matrices_m_to_mm(odometry)  # the clouds' unit
    if prepare_ahead is None:
        prepare_ahead = ego.prepares_ahead and ego.registers_codebooks and usable_cpus() >= 2
    elif prepare_ahead and not ego.prepares_ahead:
        raise ConfigError("prepare_ahead: the Neural Gas warm start needs the previous codebook")
    t0 = time.perf_counter()
    for i, (frame, prepared) in enumerate(_prepared(ego, frames, bool(prepare_ahead))):
        step = None
        # odo is None only without odometry, and then Egomotion refuses prior="odometry"
        if odo is not None and ego.prior == "odometry" and i > 0:
            step = np.linalg.inv(odo[i - 1]) @ odo[i]
        ego.register_frame(frame, step, prepared=prepared)
        if progress:
            progress(i)
    W, steps = ego.trajectory_mm()
    mats = np.asarray(W)
    return EgomotionResult(
        matrices=matrices_mm_to_m(mats),
        poses=planar_path(mats, degrees=True),  # θ accumulated, as odometry
        steps=matrices_mm_to_m(np.asarray(steps).reshape(-1, 4, 4)),
        degenerate=np.asarray(ego.degenerate, dtype=bool),
        observability=np.asarray(ego.observability, dtype=float),
        n_points=np.asarray(ego.n_points),
        seconds=time.perf_counter() - t0,
        config=cfg,
        prior=ego.prior,
        dof=ego.dof,
        codebook_seconds=ego.codebook_seconds,
        reused_codebook_seconds=ego.reused_codebook_seconds,
    )


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity where the platform tells it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _prepared(
    ego: Egomotion, frames: Iterable, ahead: bool
) -> Iterator[tuple[object, PreparedFrame | None]]:
    """``(frame, its preparation)`` in order; with ``ahead``, each next frame is prepared in
    one worker thread while the caller registers the current one (at most one frame ahead,
    so a lazy reader is never read far ahead)."""
    if not ahead:
        for frame in frames:
            yield frame, None
        return
    from concurrent.futures import Future, ThreadPoolExecutor

    it = iter(frames)
    with ThreadPoolExecutor(1, thread_name_prefix="cinav-prepare") as pool:
        pending: deque[tuple[object, Future[PreparedFrame]]] = deque()

        def submit(index: int) -> None:
            frame = next(it, _END)
            if frame is not _END:
                pending.append((frame, pool.submit(ego.prepare, frame, index)))

        submit(0)
        i = 0
        try:
            while pending:
                frame, fut = pending.popleft()
                submit(i + 1)  # the next frame is filtered and quantised meanwhile
                yield frame, fut.result()
                i += 1
        finally:
            for _, fut in pending:
                fut.cancel()


_END = object()
