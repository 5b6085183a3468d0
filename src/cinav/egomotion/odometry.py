"""The egomotion front class: one frame in, one pose out (thesis Algorithm 3.1, per frame).

:class:`Egomotion` keeps the state of a run (the previous codebook, the keyframe, the path,
the wall-heading filter) and :meth:`Egomotion.register_frame` takes one frame through the
stages of Algorithm 3.1 and of cinav's additions, each a small method, as kiss-icp's
``KissICP.register_frame`` does:

1. :meth:`~Egomotion._codebook`: a Neural Gas codebook of the cloud (appendix B.2), or a
   SOM's with ``codebook_kind="som"`` (B.1);
2. :meth:`~Egomotion._prior_step`: the motion prior (null motion, constant velocity or the
   odometry step);
3. :meth:`~Egomotion._thesis_step`: the registration of the previous codebook onto the current
   one by the ES (section 3.2.3) or one of the thesis's peers (:func:`register_step`; cinav's
   ``es-dense`` scores the ES against the current frame's dense cloud), composed as
   ``P_t = P_{t−1} · T_t⁻¹`` (3.2.4);
4. :meth:`~Egomotion._refinement`: cinav's keyframe point-to-plane refinement
   (:mod:`cinav.egomotion.point_to_plane`);
5. :meth:`~Egomotion._wall_heading`: cinav's heading fused with the walls' orientation
   (:mod:`cinav.egomotion.manhattan`);
6. :meth:`~Egomotion._update_keyframe`: a new keyframe once the motion since the last exceeds
   ``keyframe_mm`` or ``keyframe_deg``.

The class works in the clouds' unit (mm) and takes arrays only; a live program and
:func:`cinav.egomotion.pipeline.run_egomotion` (a loop over the frames) call the same step.
"""

from __future__ import annotations

import functools
import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cinav.egomotion.config import REFINED_METHODS, THESIS_METHODS, EgomotionConfig
from cinav.errors import ConfigError, InputError
from cinav.geometry import (
    matrix_to_planar,
    planar_to_matrix4,
    project_planar,
    rotation_angle,
)
from cinav.tof.mount import Mount

if TYPE_CHECKING:
    from cinav.egomotion.manhattan import ManhattanHeading

__all__ = ["CodebookCache", "Egomotion", "PreparedFrame", "StepResult", "register_step"]

_DENSE_VOXEL_MM = 20.0  # es-dense's target cells
_MANHATTAN_K = 50  # neighbours of a normal for the wall heading (σ 0.4° vs 0.6° with 20)


@dataclass(frozen=True)
class StepResult:
    """What :meth:`Egomotion.register_frame` gives for one frame (translations in mm).

    Attributes
    ----------
    index : int
        The frame's index in the run (0 for the first).
    pose_mm : ndarray (4, 4)
        The frame's pose in the first frame's coordinates.
    step_mm : ndarray (4, 4)
        Its motion since the previous frame, ``P_{t−1}⁻¹ P_t`` (the identity for frame 0).
    degenerate : bool
        Too few points, a failed registration or an unobservable refinement: the step is
        the prior's.
    observability : float
        The refinement's degeneracy measure (1 for the first frame, NaN where the method
        does not measure it).
    n_points : int
        Points of the frame's cloud.
    new_keyframe : bool
        The frame became the refinement's keyframe.
    """

    index: int
    pose_mm: np.ndarray
    step_mm: np.ndarray
    degenerate: bool
    observability: float
    n_points: int
    new_keyframe: bool


@dataclass(frozen=True)
class PreparedFrame:
    """A frame through the stages that need only the frame itself (:meth:`Egomotion.prepare`):
    the filtered cloud (eq. 3.1) and its codebook (Algorithm 3.1 steps 2–3).

    Attributes
    ----------
    index : int
        The frame's index in the run.
    cloud : ndarray (n, 3), mm
    code : ndarray (k, 2 or 3) or None
        The codebook (None: too few points, or a method that registers no codebooks).
    codebook_seconds : float
        The codebook's fit time (the cached fit's, when taken from a :class:`CodebookCache`).
    reused : bool
        The codebook came from the cache.
    """

    index: int
    cloud: np.ndarray
    code: np.ndarray | None
    codebook_seconds: float
    reused: bool


@dataclass
class _Keyframe:
    pose: np.ndarray  # (4, 4) mm
    points: np.ndarray
    normals: np.ndarray
    tree: object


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
    es_sigma: tuple[float, float] | None = None,
    es_initial_sigma: tuple[float, float] | None = None,
    target_cloud: np.ndarray | None = None,
) -> np.ndarray:
    """The 4×4 transform (point units) taking ``source`` points onto ``target`` points.

    ``method`` is one of :data:`~cinav.egomotion.config.THESIS_METHODS`; ``initial`` (4×4)
    seeds the ES population (the null motion when None) and the ICPs' first guess.
    ``es_sigma`` is the ES's mutation σ (translation in point units, rotation in degrees;
    default :data:`~cinav.egomotion.evolution_strategy.DEFAULT_SIGMA`),
    ``es_initial_sigma`` the σ (same units) of the mutation that builds its initial
    population from ``initial`` (default: ``es_sigma``) and ``target_cloud``
    a denser cloud the ES's fitness is scored against instead of ``target`` (cinav's
    ``es-dense``).

    Notes
    -----
    Section 3.2.3 (the ES, eqs. 3.2–3.6) and its peers of table 3.1 (Besl–McKay, Zinsser and
    Jost ICP; Chow's dynamic GA).
    """
    init = np.eye(4) if initial is None else np.asarray(initial, dtype=np.float64)
    if method in ("es", "es-mean"):
        from cinav.egomotion.evolution_strategy import es_register

        def widths(pair: tuple[float, float] | None) -> tuple[float | None, float | None]:
            return (None, None) if pair is None else (pair[0], float(np.radians(pair[1])))

        st, sr = widths(es_sigma)
        it, ir = (st, sr) if es_initial_sigma is None else widths(es_initial_sigma)
        es = functools.partial(
            es_register,
            rng=rng,
            fitness="median" if method == "es" else "mean",
            backend=es_backend,
            max_generations=es_max_generations,
        )
        if planar:
            h0 = (init[0, 3], init[1, 3], float(np.arctan2(init[1, 0], init[0, 0])))
            sig3 = None if st is None else (st, st, sr)
            isig3 = None if it is None else (it, it, ir)
            tc = None if target_cloud is None else target_cloud[:, : source.shape[1]]
            found = es(source, target, initial=h0, sigma=sig3, initial_sigma=isig3,
                       target_cloud=tc)  # fmt: skip
            return planar_to_matrix4(found.transform[:3])
        from scipy.spatial.transform import Rotation

        from cinav.egomotion.evolution_strategy import transform_matrix

        h6 = np.concatenate([init[:3, 3], Rotation.from_matrix(init[:3, :3]).as_euler("xyz")])
        sig6 = None if st is None else (st, st, st, sr, sr, sr)
        isig6 = None if it is None else (it, it, it, ir, ir, ir)
        found = es(source, target, initial=h6, dof=6, sigma=sig6, initial_sigma=isig6,
                   target_cloud=target_cloud)  # fmt: skip
        return transform_matrix(found.transform)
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


def odometry_information(step: np.ndarray, cfg: EgomotionConfig, planar: bool) -> np.ndarray:
    """Λ = Σ⁻¹ of an odometry step's error: (Δx, Δy, Δθ), or (rotation vector, t) in 6-DoF.

    σ_t = ``odometry_sigma_mm`` + 1 % of the step, σ_r = ``odometry_sigma_deg`` +
    ``odometry_turn_fraction`` of the turn (cinav's odometry fusion, not the thesis's).
    """
    st = cfg.odometry_sigma_mm + 0.01 * float(np.linalg.norm(step[:3, 3]))
    sr = np.radians(cfg.odometry_sigma_deg) + cfg.odometry_turn_fraction * rotation_angle(step)
    if planar:
        return np.diag([1 / st**2, 1 / st**2, 1 / sr**2])
    return np.diag([1 / sr**2] * 3 + [1 / st**2] * 3)


def as_cloud(frame, mount: Mount | None, index: int) -> np.ndarray:
    """A frame as an (n, 3) cloud in mm: the cloud itself, or the five ToF arrays filtered.

    The five (144, 176) arrays (amplitude, distance, x, y, z) of an appendix-E walk go through
    the thesis's reliability and floor filters (eq. 3.1, :func:`cinav.tof.reliability.
    filter_points`) and the camera ``mount``.
    """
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


def with_headings(
    poses: list[np.ndarray], steps: list[np.ndarray], headings: np.ndarray
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Planar poses re-chained with new headings for frames 1…n (frame 0 stays the origin).

    Each step keeps its translation in the frame it started from; the poses are composed
    again from the origin with the new headings.
    """
    out = [poses[0]]
    for k, step in enumerate(steps):
        prev = out[-1]
        pose = np.eye(4)
        pose[:3, 3] = prev[:3, 3] + prev[:3, :3] @ step[:3, 3]
        c, s = np.cos(headings[k]), np.sin(headings[k])
        pose[:2, :2] = [[c, -s], [s, c]]
        out.append(pose)
    new_steps = [np.linalg.inv(a) @ b for a, b in itertools.pairwise(out)]
    return out, new_steps


def _grid_shape(k: int) -> tuple[int, int]:
    """The most nearly square (rows, cols) with rows · cols = k (rows ≤ cols)."""
    rows = max(r for r in range(1, int(np.sqrt(k)) + 1) if k % r == 0)
    return rows, k // rows


def _som_codebook(points: np.ndarray, k: int, seed: int) -> np.ndarray:
    """A SOM codebook of ``k`` nodes (appendix B.1) of ``points``.

    The SOM is trained online, one sample at a time; like the batch Neural Gas it sees a
    random subsample of at most 20 samples per node.
    """
    from cinav.egomotion.som import SOM

    rng = np.random.default_rng(seed)
    if len(points) > 20 * k:
        points = points[rng.choice(len(points), 20 * k, replace=False)]
    return SOM(_grid_shape(k), random_state=rng).fit(points).codebook_


class CodebookCache:
    """The frames' codebooks, shared by several runs over the same frames.

    Table 3.1 runs the thesis's ES and its four peers on the *same* Neural Gas codebooks
    (3.3: "all of them applied to the same codebooks"); fitting them once per frame, not once
    per method, is what makes the chapter's many rows affordable. A codebook is keyed by the
    frame index and every setting it depends on (kind, size, Neural Gas mode and epochs,
    seed, planar or 3-D, warm start, the frame-size threshold), so runs with other settings
    fit their own. Each entry keeps the seconds its fit took, so a run that reuses it still
    reports the time it would have taken alone (:attr:`Egomotion.codebook_seconds`).

    One cache serves one sequence of frames: a frame whose size or sum differs from the one
    stored under its index raises :class:`~cinav.errors.ConfigError`.
    """

    def __init__(self) -> None:
        self._store: dict[tuple, tuple[np.ndarray | None, float, tuple[int, float]]] = {}
        self.hits = 0
        self.misses = 0

    def __len__(self) -> int:
        return len(self._store)

    def get(
        self, key: tuple, cloud: np.ndarray, fit: Callable[[], np.ndarray | None]
    ) -> tuple[np.ndarray | None, float, bool]:
        """``(codebook, fit seconds, reused)`` for ``key``, fitting it with ``fit()`` once."""
        stamp = (len(cloud), float(np.sum(cloud)))
        found = self._store.get(key)
        if found is not None:
            if found[2] != stamp:
                raise ConfigError(
                    f"codebook cache: frame {key[0]} differs from the frame cached under its "
                    "index (one cache serves one sequence of frames)"
                )
            self.hits += 1
            return found[0], found[1], True
        t0 = time.perf_counter()
        code = fit()
        sec = time.perf_counter() - t0
        self._store[key] = (code, sec, stamp)
        self.misses += 1
        return code, sec, False


class Egomotion:
    """Frame-by-frame egomotion (Algorithm 3.1 and cinav's methods), state on the instance.

    Parameters
    ----------
    config : EgomotionConfig, optional
    planar : bool
        Planar robot motion (robot-frame clouds, z up); ``config.dof`` other than ``"auto"``
        decides instead.
    mount : Mount, optional
        The camera mount for raw ToF frames (default: the simulator's).
    has_odometry : bool
        Whether each frame will come with an odometry step (``prior="auto"`` then picks the
        odometry prior for cinav's methods).
    codebook_cache : CodebookCache, optional
        Codebooks shared with other runs over the same frames (table 3.1's rows).

    Attributes
    ----------
    config : EgomotionConfig
    planar : bool
    prior : str
        The motion prior in use (``"auto"`` resolved).
    poses_mm, steps_mm : list of ndarray (4, 4)
        The path so far (frame 0 is the identity) and its steps.
    degenerate, observability, n_points : list
        Per frame, as :class:`StepResult`.
    codebook_seconds : float
        Time spent fitting this run's codebooks, counting those taken from the cache at the
        time their fit took; ``reused_codebook_seconds`` is the cached share.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> room = rng.uniform(-2000, 2000, (400, 3))
    >>> ego = Egomotion(EgomotionConfig(method="besl", codebook=20))
    >>> [ego.register_frame(room).degenerate for _ in range(2)]
    [False, False]
    """

    def __init__(
        self,
        config: EgomotionConfig | None = None,
        *,
        planar: bool = True,
        mount: Mount | None = None,
        has_odometry: bool = False,
        codebook_cache: CodebookCache | None = None,
    ) -> None:
        from cinav.egomotion.point_to_plane import PointToPlaneConfig

        cfg = config or EgomotionConfig()
        if cfg.dof != "auto":
            planar = cfg.dof == "planar"
        prior = cfg.prior
        if prior == "auto":
            if cfg.method in THESIS_METHODS or cfg.method == "es-dense":
                prior = "none"
            else:
                prior = "odometry" if has_odometry else "constant-velocity"
        if prior == "odometry" and not has_odometry:
            raise ConfigError("prior='odometry' needs odometry poses; these data have none")
        self.config, self.planar, self.prior, self.mount = cfg, bool(planar), prior, mount
        self._refine = cfg.method in REFINED_METHODS
        self._codebooks = cfg.method in THESIS_METHODS or cfg.method in ("es-p2pl", "es-dense")
        self._p2pl = PointToPlaneConfig(
            max_distance=cfg.max_distance_mm,
            min_distance=cfg.min_distance_mm,
            schedule_iterations=max(cfg.icp_iterations // 2, 1),
            max_iterations=cfg.icp_iterations,
            kernel_scale=cfg.kernel_mm,
            tolerance=cfg.icp_tolerance_mm,
            correlation=1.0,
        )
        self._rng = np.random.default_rng(cfg.seed)
        self.poses_mm: list[np.ndarray] = [np.eye(4)]
        self.steps_mm: list[np.ndarray] = []
        self.degenerate: list[bool] = []
        self.observability: list[float] = [1.0]
        self.n_points: list[int] = []
        self._previous_code: np.ndarray | None = None
        self._cache = codebook_cache
        self.codebook_seconds = 0.0
        self.reused_codebook_seconds = 0.0
        self._key: _Keyframe | None = None
        self._last_step = np.eye(4)
        self._manhattan: ManhattanHeading | None = None
        if cfg.manhattan:
            if not self.planar:
                raise ConfigError("manhattan: the wall heading needs planar motion (dof 'planar')")
            from cinav.egomotion.manhattan import ManhattanHeading

            self._manhattan = ManhattanHeading(measurement_sigma_deg=cfg.manhattan_sigma_deg)

    @property
    def dof(self) -> str:
        """``"planar"`` or ``"6dof"``."""
        return "planar" if self.planar else "6dof"

    @property
    def registers_codebooks(self) -> bool:
        """The method registers Neural Gas / SOM codebooks (the thesis's and ``es-*``)."""
        return self._codebooks

    @property
    def prepares_ahead(self) -> bool:
        """Whether :meth:`prepare` may run for later frames before this one is registered.

        True unless the Neural Gas warm start is on: the warm start fits a frame's codebook
        from the previous frame's, so it must wait for it.
        """
        return not (self.config.ng_warm_start and self.config.codebook_kind != "som")

    def prepare(self, frame, index: int) -> PreparedFrame:
        """The stages of frame ``index`` that need only the frame: filter and codebook.

        Changes no state of the run (except the shared :class:`CodebookCache`), so it may
        run in another thread, ahead of :meth:`register_frame` (see :attr:`prepares_ahead`;
        with the warm start only for the next frame to register).

        Parameters
        ----------
        frame : (n, 3) ndarray, mm, or the five (144, 176) ToF arrays
        index : int
            The frame's index in the run (its Neural Gas seed is ``config.seed + index``).
        """
        if not self.prepares_ahead and index != len(self.n_points):
            raise ConfigError(
                f"prepare: frame {index} cannot be prepared before frame {len(self.n_points)} "
                "is registered (the Neural Gas warm start starts from the previous codebook)"
            )
        cloud = as_cloud(frame, self.mount, index)
        cfg = self.config
        ok = len(cloud) >= max(cfg.min_points, cfg.codebook if not self._refine else 0)
        code, sec, reused = self._codebook(cloud, ok, index)
        return PreparedFrame(index, cloud, code, sec, reused)

    def register_frame(
        self,
        frame,
        odometry_step: np.ndarray | None = None,
        *,
        prepared: PreparedFrame | None = None,
    ) -> StepResult:
        """Take one frame through the stages; return its pose.

        Parameters
        ----------
        frame : (n, 3) ndarray, mm, or the five (144, 176) ToF arrays
            Robot frame (z up) for planar motion, camera frame for 6-DoF.
        odometry_step : (4, 4) ndarray, optional
            The odometry's motion since the previous frame, translation in mm (the clouds'
            unit); needed from frame 1 on with ``prior="odometry"``.
        prepared : PreparedFrame, optional
            This frame's :meth:`prepare`, done earlier (e.g. in another thread); done here
            when not given.
        """
        i = len(self.n_points)
        if prepared is None:
            prepared = self.prepare(frame, i)
        elif prepared.index != i:
            raise ConfigError(
                f"register_frame: frame {i} was given frame {prepared.index}'s preparation"
            )
        cloud, code = prepared.cloud, prepared.code
        self.codebook_seconds += prepared.codebook_seconds
        if prepared.reused:
            self.reused_codebook_seconds += prepared.codebook_seconds
        self.n_points.append(len(cloud))
        cfg = self.config
        ok = len(cloud) >= max(cfg.min_points, cfg.codebook if not self._refine else 0)
        if i == 0:
            return self._first_frame(cloud, ok, code)
        M_prior = self._prior_step(odometry_step, i)
        M, bad = self._thesis_step(ok, code, M_prior, cloud)
        flagged, obs, new_key = False, float("nan"), False
        if self._refine and ok:
            M, bad, flagged, obs, new_key = self._refinement(cloud, M, bad, M_prior)
        if bad:
            M = M_prior
        bad = bad or flagged
        if self.planar:
            M = project_planar(M)
        voxels = None  # the frame's voxels, once computed (wall heading, new keyframe)
        if self._manhattan is not None:
            M, voxels = self._wall_heading(self._manhattan, cloud, ok, M, bad)
        self.poses_mm.append(self.poses_mm[-1] @ M)
        self.steps_mm.append(M)
        self.degenerate.append(bad)
        self.observability.append(obs)
        self._last_step = M
        if self._refine and ok and self._key is not None:
            new_key = self._update_keyframe(self._key, cloud, voxels) or new_key
        self._previous_code = code if code is not None else self._previous_code
        return StepResult(i, self.poses_mm[-1].copy(), M.copy(), bad, obs, len(cloud), new_key)

    def trajectory_mm(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The path and its steps (mm); with ``manhattan_smooth``, the headings smoothed.

        Smoothing runs the wall-heading filter backwards over the whole run (offline, as
        table 3.1 is computed); the causal path is :attr:`poses_mm`.
        """
        if self._manhattan is not None and self.config.manhattan_smooth and len(self.poses_mm) > 1:
            return with_headings(self.poses_mm, self.steps_mm, self._manhattan.smoothed())
        return self.poses_mm, self.steps_mm

    # --- stages ---------------------------------------------------------------------------

    def _first_frame(self, cloud: np.ndarray, ok: bool, code: np.ndarray | None) -> StepResult:
        """Frame 0 is the origin; it becomes the first keyframe of a refinement."""
        self.degenerate.append(not ok)
        self._previous_code = code
        new_key = False
        if self._refine and ok:
            self._key = self._make_keyframe(cloud, np.eye(4))
            new_key = self._key is not None
        return StepResult(0, np.eye(4), np.eye(4), not ok, 1.0, len(cloud), new_key)

    def _codebook(
        self, cloud: np.ndarray, ok: bool, i: int
    ) -> tuple[np.ndarray | None, float, bool]:
        """The frame's codebook, for the methods that register them: Neural Gas (appendix
        B.2) or, with ``codebook_kind="som"``, a SOM (B.1); with its fit seconds and whether
        it came from the cache.

        A warm start begins from the previous frame's codebook and anneals λ over 3 epochs
        from half the codebook size, the cold start's first λ (appendix B.2's schedule), so
        the codevectors re-rank over the whole cloud: a λ starting at 1 % of the codebook
        only refined the previous codevectors in place, and along featureless walls the two
        codebooks then coincided and the ES read the null motion. The planar methods quantise
        the floor-plane projection (x, y).
        """
        cfg = self.config
        if not (ok and len(cloud) >= cfg.codebook and self._codebooks):
            return None, 0.0, False
        if self._cache is None:
            t0 = time.perf_counter()
            fitted = self._fit_codebook(cloud, i)
            return fitted, time.perf_counter() - t0, False
        warm = cfg.ng_warm_start and cfg.codebook_kind != "som"
        key = (i, cfg.codebook_kind, cfg.codebook, cfg.ng_mode, cfg.ng_epochs, cfg.seed,
               self.planar, warm, cfg.min_points, self._refine)  # fmt: skip
        return self._cache.get(key, cloud, lambda: self._fit_codebook(cloud, i))

    def _fit_codebook(self, cloud: np.ndarray, i: int) -> np.ndarray:
        from cinav.egomotion.neural_gas import NeuralGas

        cfg = self.config
        pts = cloud[:, :2] if self.planar else cloud
        if cfg.codebook_kind == "som":
            return _som_codebook(pts, cfg.codebook, cfg.seed + i)
        if cfg.ng_warm_start and self._previous_code is not None:
            ng = NeuralGas(
                cfg.codebook,
                mode=cfg.ng_mode,
                n_epochs=3,
                lam=(cfg.codebook / 2.0, 0.01),
                init=self._previous_code,
                random_state=cfg.seed + i,
            )
        else:
            ng = NeuralGas(
                cfg.codebook, mode=cfg.ng_mode, n_epochs=cfg.ng_epochs, random_state=cfg.seed + i
            )
        return ng.fit(pts).codebook_

    def _prior_step(self, odometry_step: np.ndarray | None, i: int) -> np.ndarray:
        """The motion prior: the odometry step, the previous step, or the null motion."""
        if self.prior == "odometry":
            if odometry_step is None:
                raise ConfigError(f"prior='odometry': frame {i} came without an odometry step")
            M = np.asarray(odometry_step, dtype=np.float64)
        elif self.prior == "constant-velocity":
            M = self._last_step
        else:
            M = np.eye(4)
        return project_planar(M) if self.planar else M

    def _thesis_step(
        self, ok: bool, code: np.ndarray | None, M_prior: np.ndarray, cloud: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        """Register the previous codebook onto the current one: ``T_t``, and ``M = T_t⁻¹``.

        ``es-dense`` scores the ES's fitness against the current frame's dense ``cloud``
        instead of its codebook. Returns the step and whether the frame is degenerate (no
        codebook to register).
        """
        cfg = self.config
        if ok and code is not None and self._previous_code is not None:
            T = register_step(
                self._previous_code,
                code,
                "es" if cfg.method in ("es-p2pl", "es-dense") else cfg.method,
                self._rng,
                planar=self.planar,
                initial=np.linalg.inv(M_prior),
                es_backend=cfg.es_backend,
                es_max_generations=cfg.es_max_generations,
                es_sigma=(cfg.es_sigma_mm, cfg.es_sigma_deg),
                es_initial_sigma=(cfg.es_initial_sigma_mm, cfg.es_initial_sigma_deg),
                target_cloud=self._dense_target(cloud) if cfg.method == "es-dense" else None,
            )
            return np.linalg.inv(T), not ok
        return M_prior, (not ok) or self._codebooks

    def _dense_target(self, cloud: np.ndarray) -> np.ndarray:
        """``es-dense``'s target: the cloud (its floor projection when planar) averaged in
        :data:`_DENSE_VOXEL_MM` cells. Projected on the floor a wall is a line thousands of
        points thick; the cells keep its shape to a few mm, below the SR-3000's σ of 20–60 mm
        (table C.1), and keep the ES's nearest-neighbour grid small."""
        from cinav.egomotion.point_to_plane import voxel_downsample

        return voxel_downsample(cloud[:, :2] if self.planar else cloud, _DENSE_VOXEL_MM)

    def _refinement(
        self, cloud: np.ndarray, M: np.ndarray, bad: bool, M_prior: np.ndarray
    ) -> tuple[np.ndarray, bool, bool, float, bool]:
        """cinav's point-to-plane refinement of the step against the keyframe.

        Returns ``(step, bad, flagged, observability, new_keyframe)``: without a keyframe the
        frame becomes one and takes the prior's step.
        """
        pred = self.poses_mm[-1] @ (M if not bad else M_prior)
        if self._key is None:
            self._key = self._make_keyframe(cloud, pred)
            return M_prior, True, False, float("nan"), self._key is not None
        return (*self._register_to_keyframe(self._key, cloud, pred, M_prior), False)

    def _register_to_keyframe(
        self, key: _Keyframe, cloud: np.ndarray, pred: np.ndarray, M_prior: np.ndarray
    ) -> tuple[np.ndarray, bool, bool, float]:
        """Point-to-plane ICP of the frame's voxels onto the keyframe, from ``pred``.

        With the odometry prior and ``fuse_odometry`` the refinement is a MAP estimate. A
        degenerate registration is flagged; without a fused prior its step falls back to the
        prior, with one the MAP step is defined in every direction.
        """
        from cinav.egomotion.point_to_plane import point_to_plane_icp, voxel_downsample

        cfg, last = self.config, self.poses_mm[-1]
        src = voxel_downsample(cloud, cfg.source_voxel_mm)
        if len(src) > cfg.source_points:
            src = src[self._rng.choice(len(src), cfg.source_points, replace=False)]
        key_inv = np.linalg.inv(key.pose)
        prior_kw = {}
        if self.prior == "odometry" and cfg.fuse_odometry:
            prior_kw = {
                "prior": key_inv @ last @ M_prior,
                "prior_information": odometry_information(M_prior, cfg, self.planar),
            }
        res = point_to_plane_icp(
            src,
            key.points,
            key.normals,
            initial=key_inv @ pred,
            planar=self.planar,
            config=self._p2pl,
            tree=key.tree,
            **prior_kw,
        )
        obs = res.observability
        unobservable = not np.isfinite(obs) or obs < cfg.min_observability
        too_few = len(src) < cfg.min_points
        flagged = too_few or res.inlier_fraction < cfg.min_inlier_fraction or unobservable
        bad = flagged and not (prior_kw and not too_few)
        M = M_prior if bad else np.linalg.inv(last) @ (key.pose @ res.transform)
        return M, bad, flagged, obs

    def _wall_heading(
        self, manhattan: ManhattanHeading, cloud: np.ndarray, ok: bool, M: np.ndarray, bad: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fuse the step's heading with the walls' orientation modulo 90° (cinav's).

        Returns the corrected step and the frame's voxels (reused by a new keyframe).
        """
        from cinav.egomotion.point_to_plane import estimate_normals, voxel_downsample

        last = self.poses_mm[-1]
        pose = last @ M
        heading = float(np.arctan2(pose[1, 0], pose[0, 0]))
        voxels = voxel_downsample(cloud, self.config.voxel_mm) if ok else cloud[:0]
        normals = np.zeros((0, 3))
        if len(voxels) >= max(_MANHATTAN_K, 10):
            normals, _ = estimate_normals(voxels, _MANHATTAN_K)
        # heading noise of this step: a registration errs more on a turn, and a
        # degenerate frame took the prior's step (the odometry errs by % of a turn)
        turn = np.degrees(abs(rotation_angle(M)))
        sigma = 0.15 + (0.1 if bad else 0.05) * turn
        fused = manhattan.update(heading, normals, step_sigma_deg=sigma)
        if fused != heading:
            c, s_ = np.cos(fused), np.sin(fused)
            pose[:2, :2] = [[c, -s_], [s_, c]]
            M = np.linalg.inv(last) @ pose
        return M, voxels

    def _update_keyframe(
        self, key: _Keyframe, cloud: np.ndarray, voxels: np.ndarray | None
    ) -> bool:
        """A new keyframe once the motion since ``key`` exceeds the keyframe thresholds."""
        cfg = self.config
        rel = np.linalg.inv(key.pose) @ self.poses_mm[-1]
        if np.linalg.norm(rel[:3, 3]) > cfg.keyframe_mm or rotation_angle(rel) > np.radians(
            cfg.keyframe_deg
        ):
            new = self._make_keyframe(cloud, self.poses_mm[-1], voxels)
            if new is not None:
                self._key = new
                return True
        return False

    def _make_keyframe(
        self, cloud: np.ndarray, pose: np.ndarray, voxels: np.ndarray | None = None
    ) -> _Keyframe | None:
        """The keyframe's voxels, normals and kd-tree; None for a too-sparse cloud."""
        from scipy.spatial import cKDTree

        from cinav.egomotion.point_to_plane import estimate_normals, voxel_downsample

        cfg = self.config
        v = voxel_downsample(cloud, cfg.voxel_mm) if voxels is None else voxels
        if len(v) < max(cfg.normals_k, 10):
            return None
        tree = cKDTree(v)
        n, _ = estimate_normals(v, cfg.normals_k, tree=tree)
        return _Keyframe(pose, v, n, tree)
