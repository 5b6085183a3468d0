"""The pose graph of the metric-topological map, optimised with GTSAM (iSAM2 online, LM offline).

Nodes are the frames' poses ``(x, y, θ)``; edges the fused odometry + egomotion steps between
consecutive frames (:func:`~cinav.navigation.ekf.fuse_steps`) and the verified loop closures
(:mod:`cinav.navigation.loop_closure`) with a Huber kernel, so that a wrong closure that
slipped through costs linearly, not quadratically. :meth:`PoseGraph.update` is one iSAM2 step
(Kaess et al. 2012), :meth:`PoseGraph.optimize` a Levenberg–Marquardt run over the whole graph.

GTSAM is optional (``pip install 'cinav[navigation]'``) and imported here only.
"""

from __future__ import annotations

import numpy as np

from cinav.errors import ConfigError

__all__ = ["PoseGraph", "require_gtsam"]


def require_gtsam():
    """The gtsam module, or a ConfigError with the install hint."""
    try:
        import gtsam
    except ImportError:
        raise ConfigError(
            "SLAM needs GTSAM: pip install 'cinav[navigation]' (or pip install gtsam), "
            "or run without the pose graph (--no-slam)"
        ) from None
    return gtsam


class PoseGraph:
    """A planar pose graph: :meth:`add_node`, :meth:`add_step`, :meth:`add_loop`, :meth:`update`.

    Parameters
    ----------
    huber_k : float
        The Huber kernel's scale on loop edges (in σ).
    """

    def __init__(self, huber_k: float = 1.345) -> None:
        gtsam = require_gtsam()
        self._g = gtsam
        self.graph = gtsam.NonlinearFactorGraph()  # everything, for the offline LM
        self.initial = gtsam.Values()
        self._new_factors = gtsam.NonlinearFactorGraph()
        self._new_values = gtsam.Values()
        params = gtsam.ISAM2Params()
        params.setRelinearizeThreshold(0.01)
        self.isam = gtsam.ISAM2(params)
        self.huber_k = float(huber_k)
        self.n = 0
        self.edges: list[tuple[int, int, np.ndarray, np.ndarray, str]] = []

    def _noise(self, cov: np.ndarray):
        return self._g.noiseModel.Gaussian.Covariance(np.asarray(cov, dtype=np.float64))

    def add_node(self, guess: np.ndarray, prior_cov: np.ndarray | None = None) -> int:
        """Add a node with an initial guess; the first is anchored by a prior."""
        g = self._g
        k = self.n
        pose = g.Pose2(*map(float, guess))
        self._new_values.insert(k, pose)
        self.initial.insert(k, pose)
        if k == 0:
            cov = np.diag([1e-8, 1e-8, 1e-10]) if prior_cov is None else prior_cov
            f = g.PriorFactorPose2(0, pose, self._noise(cov))
            self._new_factors.add(f)
            self.graph.add(f)
        self.n += 1
        return k

    def add_step(self, i: int, j: int, z: np.ndarray, cov: np.ndarray) -> None:
        """An odometry/egomotion edge: pose ``j`` in the frame of ``i`` is ``z``."""
        self._add(i, j, z, cov, robust=False)
        self.edges.append((i, j, np.asarray(z, float), np.asarray(cov, float), "step"))

    def add_loop(self, i: int, j: int, z: np.ndarray, cov: np.ndarray) -> None:
        """A loop-closure edge with the Huber kernel."""
        self._add(i, j, z, cov, robust=True)
        self.edges.append((i, j, np.asarray(z, float), np.asarray(cov, float), "loop"))

    def _add(self, i: int, j: int, z, cov, robust: bool) -> None:
        g = self._g
        noise = self._noise(cov)
        if robust:
            noise = g.noiseModel.Robust.Create(
                g.noiseModel.mEstimator.Huber.Create(self.huber_k), noise
            )
        f = g.BetweenFactorPose2(int(i), int(j), g.Pose2(*map(float, z)), noise)
        self._new_factors.add(f)
        self.graph.add(f)

    def update(self) -> None:
        """One iSAM2 step with the factors and nodes added since the last."""
        self.isam.update(self._new_factors, self._new_values)
        self._new_factors = self._g.NonlinearFactorGraph()
        self._new_values = self._g.Values()

    def pose(self, k: int) -> np.ndarray:
        """iSAM2's current estimate of node ``k`` (x, y, θ)."""
        p = self.isam.calculateEstimatePose2(int(k))
        return np.array([p.x(), p.y(), p.theta()])

    def poses(self) -> np.ndarray:
        """iSAM2's current estimate of every node (n, 3)."""
        est = self.isam.calculateEstimate()
        return np.array([[est.atPose2(k).x(), est.atPose2(k).y(), est.atPose2(k).theta()]
                         for k in range(self.n)])  # fmt: skip

    def optimize(self) -> tuple[np.ndarray, np.ndarray]:
        """Levenberg–Marquardt over the whole graph from iSAM2's estimate: poses (n, 3) and
        marginal covariances (n, 3, 3)."""
        g = self._g
        start = self.isam.calculateEstimate() if self.n else self.initial
        result = g.LevenbergMarquardtOptimizer(
            self.graph, start, g.LevenbergMarquardtParams()
        ).optimize()
        marg = g.Marginals(self.graph, result)
        poses = np.array([[result.atPose2(k).x(), result.atPose2(k).y(), result.atPose2(k).theta()]
                          for k in range(self.n)])  # fmt: skip
        covs = np.array([marg.marginalCovariance(k) for k in range(self.n)])
        return poses, covs
