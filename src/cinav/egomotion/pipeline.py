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
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from cinav.egomotion.metrics import matrix_to_planar, planar_to_matrix4
from cinav.errors import ConfigError, InputError
from cinav.tof.mount import Mount

__all__ = [
    "CINAV_METHODS",
    "HANDHELD_DEFAULTS",
    "METHODS",
    "PRIORS",
    "THESIS_METHODS",
    "EgomotionConfig",
    "EgomotionResult",
    "default_config",
    "register_step",
    "run_egomotion",
]

_MANHATTAN_K = 50  # neighbours of a normal for the wall heading (σ 0.4° vs 0.6° with 20)

THESIS_METHODS = ("es", "es-mean", "besl", "zinsser", "jost", "chow")
CINAV_METHODS = ("p2pl", "es-p2pl")
METHODS = THESIS_METHODS + CINAV_METHODS
PRIORS = ("auto", "none", "constant-velocity", "odometry")
_DOFS = ("auto", "planar", "6dof")


@dataclass(frozen=True)
class EgomotionConfig:
    """Parameters of :func:`run_egomotion`; defaults are the thesis's where it gives them.

    Distances in mm (the thesis's unit). ``method``: registration (``METHODS``);
    ``codebook``: Neural Gas codevectors (100–400 in the thesis); ``ng_mode``: ``"batch"``
    (fast) or ``"online"`` (B.2's rule); ``ng_warm_start``: each frame's Neural Gas starts
    from the previous frame's codebook and anneals λ from 1 % of the codebook size (at least 1)
    to 0.01 over 3 epochs (the thesis does not say how it initialises; a warm start is 5×
    faster for the same quantisation error, ``benchmarks/es_speed.py``; with λ from 1 for any
    size, a 400-codevector codebook kept the previous frame's shape and the ES read 116 mm
    steps as 35 mm: first 40 frames of room 125 CW, mean step error 113 mm, 62 mm now, 73 mm
    with cold starts); ``es_backend``: the ES's nearest-neighbour search
    (``"auto"``, ``"numba"``, ``"numpy"`` kd-tree, ``"bruteforce"``: table 3.2's "without
    kd-tree"); ``es_max_generations``: with the thesis's fixed mutation σ the stopping rule
    of eqs. 3.5–3.6 rarely ends a run, so this limit does; the best fitness and the step
    errors are the same at 100, 150, 200 and 300 generations on the simulated room-125 walk
    (60 registrations, measured), so 100; ``dof``: ``"planar"`` (Δx, Δy, Δθ), ``"6dof"``, or
    ``"auto"`` (planar for robot-frame data); ``prior``: see the module docstring;
    ``voxel_mm``/``normals_k``: keyframe voxels and normals; ``manhattan``: fuse each frame's
    heading with the walls' orientation modulo 90° (:mod:`cinav.egomotion.manhattan`; planar
    motion in rectangular rooms only, not the thesis's), ``manhattan_sigma_deg`` the σ of one
    such measurement, ``manhattan_smooth`` smooths those headings backwards once the run is
    over (offline: :meth:`cinav.egomotion.manhattan.ManhattanHeading.smoothed`);
    ``source_voxel_mm``, ``source_points``: the registered frame's voxels
    and their random subsample;
    ``icp_iterations``, ``max_distance_mm``, ``min_distance_mm``, ``kernel_mm``: the
    refinement; ``fuse_odometry``: with ``prior="odometry"``, the refinement is a MAP
    estimate with the odometry step as a Gaussian prior of σ = ``odometry_sigma_mm`` + 1 % of
    the step and ``odometry_sigma_deg`` + ``odometry_turn_fraction`` of the turn (the simulated
    Pioneer's odometry errs mostly at turns, :class:`cinav.simulate.tof_walk.ToFOdometryModel`);
    ``seed``: seeds the codebooks, the ES and the subsampling.
    """

    method: str = "es"
    codebook: int = 100
    ng_mode: str = "batch"
    ng_epochs: int = 10
    ng_warm_start: bool = True
    es_backend: str = "auto"
    es_max_generations: int = 100
    dof: str = "auto"
    prior: str = "auto"
    min_points: int = 50
    voxel_mm: float = 40.0
    normals_k: int = 20
    source_voxel_mm: float = 40.0
    source_points: int = 1500
    keyframe_mm: float = 100.0
    keyframe_deg: float = 10.0
    manhattan: bool = False
    manhattan_sigma_deg: float = 0.5
    manhattan_smooth: bool = False
    icp_iterations: int = 15
    icp_tolerance_mm: float = 0.01
    max_distance_mm: float = 150.0
    min_distance_mm: float = 25.0
    kernel_mm: float = 10.0
    min_inlier_fraction: float = 0.25
    min_observability: float = 1e-3
    fuse_odometry: bool = True
    odometry_sigma_mm: float = 1.0
    odometry_sigma_deg: float = 0.1
    odometry_turn_fraction: float = 0.02
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.codebook < 2:
            raise ConfigError(f"codebook must be ≥ 2 codevectors, got {self.codebook}")
        if self.prior not in PRIORS:
            raise ConfigError(f"prior must be one of {', '.join(PRIORS)}, got {self.prior!r}")
        if self.dof not in _DOFS:
            raise ConfigError(f"dof must be one of {', '.join(_DOFS)}, got {self.dof!r}")
        for name in (
            "voxel_mm",
            "source_voxel_mm",
            "max_distance_mm",
            "min_distance_mm",
            "kernel_mm",
            "keyframe_mm",
            "keyframe_deg",
        ):
            if not getattr(self, name) > 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")
        if self.source_points < 10 or self.icp_iterations < 1 or self.normals_k < 3:
            raise ConfigError("source_points ≥ 10, icp_iterations ≥ 1 and normals_k ≥ 3 expected")


HANDHELD_DEFAULTS: dict[str, float | int] = {
    "voxel_mm": 35.0,
    "source_voxel_mm": 50.0,
    "source_points": 1000,
    "normals_k": 12,
    "max_distance_mm": 100.0,
    "min_distance_mm": 20.0,
    "icp_iterations": 10,
    "icp_tolerance_mm": 0.3,
}
"""Refinement settings for hand-held depth cameras (Kinect-like noise, free 6-DoF motion):
chosen on the 7-Scenes SR-3000-grid benchmark (``benchmarks/egomotion.py``); the dataclass
defaults are for the SR-3000 on a robot (σ 20–60 mm at 3–7 m, table C.1)."""


def default_config(planar: bool, **overrides) -> EgomotionConfig:
    """The configuration for robot (``planar``) or hand-held data, with ``overrides``."""
    base = {} if planar else dict(HANDHELD_DEFAULTS)
    return EgomotionConfig(**(base | overrides))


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
            "config": asdict(self.config),
        }


def _to_planar(M: np.ndarray) -> np.ndarray:
    """Project a 4×4 motion onto the floor plane (keep yaw and x, y)."""
    return planar_to_matrix4(matrix_to_planar(M))


def _with_headings(
    W: list[np.ndarray], steps: list[np.ndarray], headings: np.ndarray
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Planar poses re-chained with new headings for frames 1…n (frame 0 stays the origin).

    Each step keeps its translation in the frame it started from; the poses are composed
    again from the origin with the new headings.
    """
    out = [W[0]]
    for k, step in enumerate(steps):
        prev = out[-1]
        pose = np.eye(4)
        pose[:3, 3] = prev[:3, 3] + prev[:3, :3] @ step[:3, 3]
        c, s = np.cos(headings[k]), np.sin(headings[k])
        pose[:2, :2] = [[c, -s], [s, c]]
        out.append(pose)
    new_steps = [np.linalg.inv(a) @ b for a, b in itertools.pairwise(out)]
    return out, new_steps


def _angle(M: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(M[:3, :3]) - 1) / 2, -1.0, 1.0)))


def register_step(
    source: np.ndarray,
    target: np.ndarray,
    method: str,
    rng: np.random.Generator,
    *,
    planar: bool = True,
    initial: np.ndarray | None = None,
    es_backend: str = "auto",
    es_max_generations: int = 300,
) -> np.ndarray:
    """The 4×4 transform (point units) taking ``source`` points onto ``target`` points.

    ``method`` is one of :data:`THESIS_METHODS`; ``initial`` (4×4) seeds the ES population
    (the null motion when None) and the ICPs' first guess.
    """
    init = np.eye(4) if initial is None else np.asarray(initial, dtype=np.float64)
    if method in ("es", "es-mean"):
        from cinav.egomotion.evolution_strategy import es_register

        es = {
            "rng": rng,
            "fitness": "median" if method == "es" else "mean",
            "backend": es_backend,
            "max_generations": es_max_generations,
        }
        if planar:
            h0 = (init[0, 3], init[1, 3], float(np.arctan2(init[1, 0], init[0, 0])))
            res = es_register(source, target, initial=h0, **es)
            return planar_to_matrix4(res.transform[:3])
        from scipy.spatial.transform import Rotation

        from cinav.egomotion.evolution_strategy import transform_matrix

        h0 = np.concatenate([init[:3, 3], Rotation.from_matrix(init[:3, :3]).as_euler("xyz")])
        res = es_register(source, target, initial=h0, dof=6, **es)
        return transform_matrix(res.transform)
    from cinav.egomotion import genetic, icp

    d = source.shape[1]
    if method == "chow":
        res = genetic.chow_dynamic_ga(
            source, target, planar=planar, random_state=int(rng.integers(2**31))
        )
    else:
        fn = {"besl": icp.besl_mckay_icp, "zinsser": icp.zinsser_icp, "jost": icp.jost_icp}
        ini = init[np.ix_([0, 1, 3], [0, 1, 3])] if d == 2 else init
        res = fn[method](source, target, planar=planar, initial=ini)
    T = np.asarray(res.transform)
    if T.shape == (3, 3):
        return planar_to_matrix4(matrix_to_planar(T))
    return T


def _odometry_information(M: np.ndarray, cfg: EgomotionConfig, planar: bool) -> np.ndarray:
    """Λ = Σ⁻¹ of the odometry step's error: (Δx, Δy, Δθ) or (rotation vector, t)."""
    st = cfg.odometry_sigma_mm + 0.01 * float(np.linalg.norm(M[:3, 3]))
    sr = np.radians(cfg.odometry_sigma_deg) + cfg.odometry_turn_fraction * _angle(M)
    if planar:
        return np.diag([1 / st**2, 1 / st**2, 1 / sr**2])
    return np.diag([1 / sr**2] * 3 + [1 / st**2] * 3)


@dataclass
class _Keyframe:
    pose: np.ndarray  # (4, 4) mm
    points: np.ndarray
    normals: np.ndarray
    tree: object


def _as_cloud(frame, mount: Mount | None, index: int) -> np.ndarray:
    if isinstance(frame, tuple | list) and len(frame) == 5:
        from cinav.tof.reliability import filter_points

        return filter_points(*frame, mount=mount)[1]
    cloud = np.asarray(frame, dtype=np.float64)
    if cloud.ndim != 2 or cloud.shape[1] != 3:
        raise InputError(
            f"frame {index}: expected an (n, 3) cloud in mm or the five (144, 176) ToF arrays, "
            f"got shape {cloud.shape}"
        )
    return cloud


def run_egomotion(
    frames: Iterable,
    config: EgomotionConfig | None = None,
    *,
    mount: Mount | None = None,
    odometry: np.ndarray | None = None,
    planar: bool | None = None,
    progress=None,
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
    """
    from scipy.spatial import cKDTree

    from cinav.egomotion.neural_gas import NeuralGas
    from cinav.egomotion.point_to_plane import (
        PointToPlaneConfig,
        estimate_normals,
        point_to_plane_icp,
        voxel_downsample,
    )

    cfg = config or EgomotionConfig()
    if odometry is None:
        odometry = getattr(frames, "odometry", None)
    if planar is None:
        planar = bool(getattr(frames, "planar", True))
    if cfg.dof != "auto":
        planar = cfg.dof == "planar"
    if isinstance(frames, Sequence) or hasattr(frames, "clouds"):
        frames = getattr(frames, "clouds", frames)
    prior = cfg.prior
    if prior == "auto":
        if cfg.method in THESIS_METHODS:
            prior = "none"
        else:
            prior = "odometry" if odometry is not None else "constant-velocity"
    if prior == "odometry" and odometry is None:
        raise ConfigError("prior='odometry' needs odometry poses; these data have none")
    odo = None if odometry is None else np.asarray(odometry, dtype=np.float64).copy()
    if odo is not None:
        odo[:, :3, 3] *= 1000.0  # metres → mm, the clouds' unit
    refine = cfg.method in CINAV_METHODS
    p2pl_cfg = PointToPlaneConfig(
        max_distance=cfg.max_distance_mm,
        min_distance=cfg.min_distance_mm,
        schedule_iterations=max(cfg.icp_iterations // 2, 1),
        max_iterations=cfg.icp_iterations,
        kernel_scale=cfg.kernel_mm,
        tolerance=cfg.icp_tolerance_mm,
        correlation=1.0,
    )
    rng = np.random.default_rng(cfg.seed)
    t0 = time.perf_counter()
    W = [np.eye(4)]
    steps: list[np.ndarray] = []
    degenerate: list[bool] = []
    observ: list[float] = [1.0]
    counts: list[int] = []
    previous_code: np.ndarray | None = None
    key: _Keyframe | None = None
    last_step = np.eye(4)

    def prior_step(i: int) -> np.ndarray:
        if prior == "odometry":
            M = np.linalg.inv(odo[i - 1]) @ odo[i]
        elif prior == "constant-velocity":
            M = last_step
        else:
            M = np.eye(4)
        return _to_planar(M) if planar else M

    def make_keyframe(
        cloud: np.ndarray, pose: np.ndarray, v: np.ndarray | None = None
    ) -> _Keyframe | None:
        if v is None:
            v = voxel_downsample(cloud, cfg.voxel_mm)
        if len(v) < max(cfg.normals_k, 10):
            return None
        tree = cKDTree(v)
        n, _ = estimate_normals(v, cfg.normals_k, tree=tree)
        return _Keyframe(pose, v, n, tree)

    manhattan = None
    if cfg.manhattan:
        if not planar:
            raise ConfigError("manhattan: the wall heading needs planar motion (dof 'planar')")
        from cinav.egomotion.manhattan import ManhattanHeading

        manhattan = ManhattanHeading(measurement_sigma_deg=cfg.manhattan_sigma_deg)
    for i, frame in enumerate(frames):
        cloud = _as_cloud(frame, mount, i)
        voxels = None  # the frame's voxels, once computed (wall heading, new keyframe)
        counts.append(len(cloud))
        ok = len(cloud) >= max(cfg.min_points, cfg.codebook if not refine else 0)
        code = None
        if (
            ok
            and len(cloud) >= cfg.codebook
            and (cfg.method in THESIS_METHODS or cfg.method == "es-p2pl")
        ):
            pts = cloud[:, :2] if planar else cloud
            if cfg.ng_warm_start and previous_code is not None:
                ng = NeuralGas(
                    cfg.codebook,
                    mode=cfg.ng_mode,
                    n_epochs=3,
                    lam=(max(1.0, cfg.codebook / 100.0), 0.01),
                    init=previous_code,
                    random_state=cfg.seed + i,
                )
            else:
                ng = NeuralGas(
                    cfg.codebook,
                    mode=cfg.ng_mode,
                    n_epochs=cfg.ng_epochs,
                    random_state=cfg.seed + i,
                )
            code = ng.fit(pts).codebook_
        if i == 0:
            degenerate.append(not ok)
            previous_code = code
            if refine and ok:
                key = make_keyframe(cloud, np.eye(4))
            if progress:
                progress(i)
            continue
        M_prior = prior_step(i)
        bad = not ok
        flagged = False
        obs = float("nan")
        M = M_prior
        if ok and code is not None and previous_code is not None:
            # thesis registration: previous codebook onto the current one, T_t, M = T_t⁻¹
            T = register_step(
                previous_code,
                code,
                "es" if cfg.method == "es-p2pl" else cfg.method,
                rng,
                planar=planar,
                initial=np.linalg.inv(M_prior),
                es_backend=cfg.es_backend,
                es_max_generations=cfg.es_max_generations,
            )
            M = np.linalg.inv(T)
        elif cfg.method in THESIS_METHODS or cfg.method == "es-p2pl":
            bad = True
        if refine and ok:
            pred = W[-1] @ (M if not bad else M_prior)
            if key is None:
                key = make_keyframe(cloud, pred)
                bad = True
                M = M_prior
            else:
                src = voxel_downsample(cloud, cfg.source_voxel_mm)
                if len(src) > cfg.source_points:
                    src = src[rng.choice(len(src), cfg.source_points, replace=False)]
                key_inv = np.linalg.inv(key.pose)
                init = key_inv @ pred
                prior_kw = {}
                if prior == "odometry" and cfg.fuse_odometry:
                    expected = key_inv @ W[-1] @ M_prior
                    prior_kw = {
                        "prior": expected,
                        "prior_information": _odometry_information(M_prior, cfg, planar),
                    }
                res = point_to_plane_icp(
                    src,
                    key.points,
                    key.normals,
                    initial=init,
                    planar=planar,
                    config=p2pl_cfg,
                    tree=key.tree,
                    **prior_kw,
                )
                obs = res.observability
                # A degenerate registration is flagged; without a fused prior its step falls
                # back to the prior, with one the MAP step is defined in every direction.
                unobservable = not np.isfinite(obs) or obs < cfg.min_observability
                flagged = (
                    len(src) < cfg.min_points
                    or res.inlier_fraction < cfg.min_inlier_fraction
                    or unobservable
                )
                bad = flagged and not (prior_kw and len(src) >= cfg.min_points)
                pose = key.pose @ res.transform
                M = M_prior if bad else np.linalg.inv(W[-1]) @ pose
        if bad:
            M = M_prior
        bad = bad or flagged
        if planar:
            M = _to_planar(M)
        if manhattan is not None:
            pose = W[-1] @ M
            heading = float(np.arctan2(pose[1, 0], pose[0, 0]))
            voxels = voxel_downsample(cloud, cfg.voxel_mm) if ok else cloud[:0]
            normals = np.zeros((0, 3))
            if len(voxels) >= max(_MANHATTAN_K, 10):
                normals, _ = estimate_normals(voxels, _MANHATTAN_K)
            # heading noise of this step: a registration errs more on a turn, and a
            # degenerate frame took the prior's step (the odometry errs by % of a turn)
            turn = np.degrees(abs(_angle(M)))
            sigma = 0.15 + (0.1 if bad else 0.05) * turn
            fused = manhattan.update(heading, normals, step_sigma_deg=sigma)
            if fused != heading:
                c, s_ = np.cos(fused), np.sin(fused)
                pose[:2, :2] = [[c, -s_], [s_, c]]
                M = np.linalg.inv(W[-1]) @ pose
        W.append(W[-1] @ M)
        steps.append(M)
        degenerate.append(bad)
        observ.append(obs)
        last_step = M
        if refine and ok and key is not None:
            rel = np.linalg.inv(key.pose) @ W[-1]
            if np.linalg.norm(rel[:3, 3]) > cfg.keyframe_mm or _angle(rel) > np.radians(
                cfg.keyframe_deg
            ):
                key = make_keyframe(cloud, W[-1], voxels) or key
        previous_code = code if code is not None else previous_code
        if progress:
            progress(i)
    if manhattan is not None and cfg.manhattan_smooth and len(W) > 1:
        W, steps = _with_headings(W, steps, manhattan.smoothed())
    mats = np.asarray(W)
    theta = np.unwrap(np.arctan2(mats[:, 1, 0], mats[:, 0, 0]))  # θ accumulated, as odometry
    poses = np.column_stack([mats[:, 0, 3], mats[:, 1, 3], np.degrees(theta)])
    mats_m = mats.copy()
    mats_m[:, :3, 3] /= 1000.0
    st = np.asarray(steps).reshape(-1, 4, 4).copy()
    st[:, :3, 3] /= 1000.0
    return EgomotionResult(
        matrices=mats_m,
        poses=poses,
        steps=st,
        degenerate=np.asarray(degenerate, dtype=bool),
        observability=np.asarray(observ, dtype=float),
        n_points=np.asarray(counts),
        seconds=time.perf_counter() - t0,
        config=cfg,
        prior=prior,
        dof="planar" if planar else "6dof",
    )
