"""The navigation run: one frame step plus a driver (sections 3.4, 2.3 and C.4.2 joined).

:class:`Navigator` takes one frame of a joint walk, ``step(cloud, image, odometry_pose)``:

1. :meth:`~Navigator._odometry_step`: the odometry's step and its covariance
   (:class:`~cinav.navigation.odometry.OdometryModel`, at the filter's current biases);
2. :meth:`~Navigator._egomotion_step`: the frame registered onto the previous one
   (:func:`~cinav.navigation.registration.register_pair`), a step with the Hessian's
   covariance;
3. the filter fuses them: :class:`~cinav.navigation.bias.BiasEKF` or
   :class:`~cinav.navigation.bias.BiasParticleFilter`, which estimate the odometry's per-walk
   biases too (``odo_bias``, the default), else :class:`~cinav.navigation.ekf.PlanarEKF` or
   :class:`~cinav.navigation.particle.PlanarParticleFilter` with the biases read as per-step
   noise;
4. :meth:`~Navigator._graph_step`: a node and the fused step's edge in the pose graph, a new
   place every ``place_spacing_m`` (its view, pose and ToF frame), and loop closures from
   the places (:mod:`cinav.navigation.loop_closure`), then one iSAM2 update.

:func:`run_navigation` loops over a walk (:class:`~cinav.datasets.nav_walk.NavWalk` or a
simulated :class:`~cinav.simulate.nav_walk.NavTravel`) and ends with Levenberg–Marquardt over
the whole graph. Poses are ``(x, y, θ)`` in metres and radians in the walk's start frame.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from cinav.errors import InputError
from cinav.navigation.bias import BiasEKF, BiasParticleFilter
from cinav.navigation.config import NavigationConfig
from cinav.navigation.ekf import (
    FilterEstimate,
    PlanarEKF,
    compose,
    fuse_steps,
    relative,
    wrap_angle,
)
from cinav.navigation.loop_closure import PlaceRecogniser, verify_loop
from cinav.navigation.odometry import OdometryModel
from cinav.navigation.particle import PlanarParticleFilter
from cinav.navigation.registration import (
    PairRegistration,
    PreparedCloud,
    prepare_cloud,
    register_pair,
)

__all__ = [
    "LoopClosure",
    "NavStep",
    "NavigationResult",
    "Navigator",
    "Place",
    "model_covariance",
    "run_navigation",
]


@dataclass
class Place:
    """A stored place: the frame, its view, its ToF voxels and its graph node."""

    index: int
    frame: int
    image: np.ndarray
    cloud: PreparedCloud


@dataclass(frozen=True)
class LoopClosure:
    """A loop candidate and its verdict: place frame → current frame."""

    place_frame: int
    frame: int
    score: float
    accepted: bool
    relative: np.ndarray
    inlier_fraction: float
    rms_mm: float
    observability: float
    reason: str


@dataclass(frozen=True)
class NavStep:
    """What :meth:`Navigator.step` gives for one frame (m, rad).

    ``seconds``: ``prepare`` (voxels, normals), ``register`` (the frame-to-frame
    registration), ``filter`` (the EKF or PF update), ``loops`` (place recognition and the
    loop candidates' verification) and ``graph`` (the pose graph's nodes, edges and iSAM2
    update).
    """

    index: int
    fused: FilterEstimate
    egomotion_step: np.ndarray
    egomotion_covariance: np.ndarray
    observability: float
    slam_pose: np.ndarray | None
    loops: tuple[LoopClosure, ...]
    seconds: dict[str, float]


def model_covariance(step: np.ndarray, config: NavigationConfig) -> np.ndarray:
    """The registration's model error for a step (x m, y m, θ rad): isotropic in the plane."""
    d, turn = float(np.hypot(step[0], step[1])), abs(float(step[2]))
    st = config.model_min_sd_mm * 1e-3 + config.model_step_fraction * d
    st += config.model_turn_m_per_rad * turn
    sr = np.radians(config.model_min_sd_deg) + config.model_turn_fraction * turn
    return np.diag([st**2, st**2, sr**2])


def _odometry_pose(row) -> np.ndarray:
    """A thesis pose row (x mm, y mm, θ deg) → (x m, y m, θ rad)."""
    r = np.asarray(row, dtype=np.float64).reshape(-1)
    if r.shape != (3,) or not np.isfinite(r).all():
        raise InputError(f"odometry pose: expected 3 finite numbers (mm, mm, deg), got {row!r}")
    return np.array([r[0] * 1e-3, r[1] * 1e-3, np.radians(r[2])])


class Navigator:
    """Frame-by-frame fusion and SLAM; state on the instance.

    Parameters
    ----------
    config : NavigationConfig, optional

    Attributes
    ----------
    odometry, egomotion, fused, slam_online : list of (3,) arrays
        Per frame: the odometry's pose, the registrations alone composed, the filter's pose and
        iSAM2's estimate.
    covariances : list of (3, 3) arrays
        The filter's covariance per frame.
    places : list of Place
    loops : list of LoopClosure
        Every verified candidate (accepted or not).
    """

    def __init__(self, config: NavigationConfig | None = None) -> None:
        cfg = config or NavigationConfig()
        self.config = cfg
        self.odometry_model = OdometryModel.from_config(cfg)
        self.filter: PlanarEKF | PlanarParticleFilter | BiasEKF | BiasParticleFilter
        if cfg.filter == "pf" and cfg.odo_bias:
            self.filter = BiasParticleFilter(
                self.odometry_model, cfg.particles, random_state=cfg.seed, gate=cfg.gate
            )
        elif cfg.filter == "pf":
            self.filter = PlanarParticleFilter(cfg.particles, random_state=cfg.seed)
        elif cfg.odo_bias:
            self.filter = BiasEKF(self.odometry_model, gate=cfg.gate)
        else:
            self.filter = PlanarEKF()
        self.graph = None
        if cfg.slam:
            from cinav.navigation.slam import PoseGraph

            self.graph = PoseGraph(cfg.loop_huber_k)
        self.recogniser = PlaceRecogniser(cfg.recogniser)
        self.odometry: list[np.ndarray] = []
        self.egomotion: list[np.ndarray] = []
        self.fused: list[np.ndarray] = []
        self.covariances: list[np.ndarray] = []
        self.slam_online: list[np.ndarray] = []
        self.observability: list[float] = []
        self.places: list[Place] = []
        self.loops: list[LoopClosure] = []
        self.registrations: list[PairRegistration] = []
        self._prev: PreparedCloud | None = None
        self._raw_odo: np.ndarray | None = None
        self._since_place = np.inf

    def step(
        self, cloud: np.ndarray | None, image: np.ndarray, odometry_pose,
        registration: PairRegistration | None = None,
    ) -> NavStep:  # fmt: skip
        """Take one frame: its robot-frame cloud (mm), its optical view, its odometry pose.

        ``registration``: this frame's step already registered (a second filter over the
        same walk, :func:`run_navigation`'s ``registrations``); only without a pose graph,
        and ``cloud`` is then not needed.
        """
        t0 = time.perf_counter()
        i = len(self.fused)
        odo = _odometry_pose(odometry_pose)
        if registration is not None and self.graph is not None:
            raise InputError("Navigator.step: a given registration needs slam=False")
        cur = None
        if registration is None:
            cur = prepare_cloud(np.asarray(cloud, dtype=np.float64), self.config)
        t1 = t_reg = time.perf_counter()
        if i == 0:
            est, reg = self._first(odo)
            t_reg = time.perf_counter()
        else:
            assert self._raw_odo is not None
            m = self.odometry_model.increment(self._raw_odo, odo)
            u, Q = self._odometry_step(m)
            self._last_uQ = (u, Q)
            if registration is not None:
                reg = registration
            else:
                assert cur is not None
                reg = self._egomotion_step(cur, u)
            t_reg = time.perf_counter()
            if isinstance(self.filter, (BiasEKF, BiasParticleFilter)):
                est = self.filter.step(m, reg.step, reg.covariance)
            else:
                est = self.filter.step(u, Q, reg.step, reg.covariance)
            self.egomotion.append(compose(self.egomotion[-1], reg.step))
            self._since_place += float(np.hypot(*reg.step[:2]))
        t2 = time.perf_counter()
        self._raw_odo, self._prev = odo, cur
        self.odometry.append(odo - self._start_odo)
        self.fused.append(est.pose)
        self.covariances.append(est.covariance)
        self.observability.append(reg.observability)
        self.registrations.append(reg)
        loops: tuple[LoopClosure, ...] = ()
        slam = None
        loop_s = 0.0
        if self.graph is not None:
            assert cur is not None
            loops, slam, loop_s = self._graph_step(i, cur, image, reg)
        t3 = time.perf_counter()
        secs = {"prepare": t1 - t0, "register": t_reg - t1, "filter": t2 - t_reg,
                "loops": loop_s, "graph": t3 - t2 - loop_s}  # fmt: skip
        return NavStep(i, est, reg.step, reg.covariance, reg.observability, slam, loops, secs)

    # --- stages --------------------------------------------------------------------------

    def _first(self, odo: np.ndarray) -> tuple[FilterEstimate, PairRegistration]:
        """Frame 0 is the origin of every path."""
        self._start_odo = odo.copy()
        self.egomotion.append(np.zeros(3))
        z = PairRegistration(np.zeros(3), np.zeros((3, 3)), 1.0, 0.0, 1.0, True)
        return self.filter.estimate, z

    def _odometry_step(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The step for the odometry's increment ``m`` and its covariance.

        At the filter's current biases, their uncertainty included (the pose graph's edge and
        the registration's first guess); without bias states, at the prior's mean with the
        per-walk terms read as per-step noise.
        """
        if isinstance(self.filter, (BiasEKF, BiasParticleFilter)):
            return self.filter.odometry_step(m)
        return self.odometry_model.white(m)

    def _egomotion_step(self, cur: PreparedCloud, u: np.ndarray) -> PairRegistration:
        """Register the frame onto the previous one from the odometry's step."""
        assert self._prev is not None
        r = register_pair(cur, self._prev, u, self.config)
        cov = (
            r.covariance + model_covariance(r.step, self.config)
        ) * self.config.registration_scale
        return replace(r, covariance=cov)

    def _graph_step(self, i: int, cur: PreparedCloud, image, reg: PairRegistration):
        """Node, step edge, place, loop closures, iSAM2 update; the loops, the pose and the
        seconds of place recognition and loop verification."""
        g = self.graph
        assert g is not None
        guess = np.zeros(3)
        if i == 0:
            g.add_node(guess)
        else:
            u, Q = self._last_uQ
            s, S = fuse_steps(u, Q, reg.step, reg.covariance)
            guess = compose(self.slam_online[-1], s)
            g.add_node(guess)
            g.add_step(i - 1, i, s, S)
        loops: tuple[LoopClosure, ...] = ()
        t0 = time.perf_counter()
        if i % self.config.loop_every == 0:
            loops = self._close_loops(i, cur, image, guess)
        if self._since_place >= self.config.place_spacing_m and cur.usable:
            self.recogniser.add(image)
            self.places.append(Place(len(self.places), i, np.asarray(image), cur))
            self._since_place = 0.0
        loop_s = time.perf_counter() - t0  # place recognition and verification
        g.update()
        pose = g.pose(i)
        pose[2] = guess[2] + wrap_angle(pose[2] - guess[2])  # θ accumulated, as the filter's
        self.slam_online.append(pose)
        return loops, pose, loop_s

    def _close_loops(
        self, i: int, cur: PreparedCloud, image, guess_i: np.ndarray
    ) -> tuple[LoopClosure, ...]:
        """Candidates from appearance, verified by registering the two ToF frames."""
        cfg, g = self.config, self.graph
        assert g is not None
        old = [p for p in self.places if p.frame <= i - cfg.loop_min_gap]
        if not old or not cur.usable:
            return ()
        found = []
        cands = self.recogniser.query(image, cfg.loop_candidates, before=old[-1].index + 1)
        for pid, score in cands:
            if score < cfg.loop_min_score:
                continue
            place = self.places[pid]
            guess = relative(self.slam_online[place.frame], guess_i)
            v = verify_loop(cur, place.cloud, [guess, np.zeros(3)], cfg)
            r = v.registration
            lc = LoopClosure(place.frame, i, score, v.accepted, r.step, r.inlier_fraction,
                             r.rms_mm, r.observability, v.reason)  # fmt: skip
            self.loops.append(lc)
            found.append(lc)
            if v.accepted:
                # the same registration as a step's: its covariance gets the same scale
                floor = model_covariance(np.zeros(3), cfg)
                g.add_loop(place.frame, i, r.step, (r.covariance + floor) * cfg.registration_scale)
        return tuple(found)


@dataclass
class NavigationResult:
    """The paths (n, 3) m, m, rad of one run, the covariances, the places and the closures."""

    odometry: np.ndarray
    egomotion: np.ndarray
    fused: np.ndarray
    fused_covariance: np.ndarray
    slam: np.ndarray | None
    slam_covariance: np.ndarray | None
    slam_online: np.ndarray | None
    place_frames: np.ndarray
    place_images: list[np.ndarray]
    edges: list[tuple[int, int, np.ndarray, np.ndarray, str]]
    loops: list[LoopClosure]
    observability: np.ndarray
    seconds: dict[str, float]
    config: NavigationConfig = field(default_factory=NavigationConfig)
    registrations: list[PairRegistration] = field(default_factory=list)


def run_navigation(
    walk, config: NavigationConfig | None = None, *, progress=None, registrations=None
) -> NavigationResult:
    """Run :class:`Navigator` over a joint walk and optimise the graph offline (LM).

    ``walk`` has ``len()``, ``odometry`` (n, 3) mm, mm, deg, ``cloud(i)`` (robot-frame mm)
    and ``image(i)``: a :class:`~cinav.datasets.nav_walk.NavWalk` or a
    :class:`~cinav.simulate.nav_walk.NavTravel`. ``registrations``: a previous run's
    (:attr:`NavigationResult.registrations`, same walk) to run another filter without
    registering again (``slam=False`` only; the first guesses were that run's).
    """
    cfg = config or NavigationConfig()
    nav = Navigator(cfg)
    n = len(walk)
    if n < 2:
        raise InputError(f"run_navigation: a walk of {n} frames; at least 2 are needed")
    secs = {"prepare": 0.0, "register": 0.0, "filter": 0.0, "loops": 0.0, "graph": 0.0}
    if registrations is not None and len(registrations) != n:
        raise InputError(f"run_navigation: {len(registrations)} registrations for {n} frames")
    for i in range(n):
        if registrations is not None:
            st = nav.step(None, walk.image(i), walk.odometry[i], registrations[i])
        else:
            st = nav.step(walk.cloud(i), walk.image(i), walk.odometry[i])
        for k, v in st.seconds.items():
            secs[k] += v
        if progress:
            progress(i)
    slam = slam_cov = online = None
    if nav.graph is not None:
        t = time.perf_counter()
        slam, cov_local = nav.graph.optimize()
        slam[:, 2] = np.unwrap(slam[:, 2])
        c, s = np.cos(slam[:, 2]), np.sin(slam[:, 2])
        Rw = np.zeros((n, 3, 3))
        Rw[:, 0, 0], Rw[:, 0, 1], Rw[:, 1, 0], Rw[:, 1, 1], Rw[:, 2, 2] = c, -s, s, c, 1.0
        slam_cov = Rw @ cov_local @ np.transpose(Rw, (0, 2, 1))  # GTSAM's are in the body frame
        online = np.array(nav.slam_online)
        secs["optimize"] = time.perf_counter() - t
    return NavigationResult(
        np.array(nav.odometry), np.array(nav.egomotion), np.array(nav.fused),
        np.array(nav.covariances), slam, slam_cov, online,
        np.array([p.frame for p in nav.places], dtype=np.int64),
        [p.image for p in nav.places], [] if nav.graph is None else nav.graph.edges,
        nav.loops, np.array(nav.observability), secs, cfg, nav.registrations,
    )  # fmt: skip
