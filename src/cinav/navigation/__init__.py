"""Navigation: odometry + egomotion fusion and metric-topological SLAM (the thesis's 3.4, joined).

The thesis's chapter 2 gives topological places from the optical camera and chapter 3
egomotion from the ToF camera; its conclusions (3.4) ask for the egomotion to be fused with
odometry in a Kalman or particle filter. This part joins them:

- :mod:`~cinav.navigation.registration`: a frame-to-frame point-to-plane registration as a
  measurement, with the Hessian's covariance (a bare wall: a large variance, 3.3);
- :mod:`~cinav.navigation.ekf` and :mod:`~cinav.navigation.particle`: the planar EKF
  (stochastic cloning of the previous pose) and a particle filter with the same ``step``;
- :mod:`~cinav.navigation.consistency`: NEES and its χ² band;
- :mod:`~cinav.navigation.loop_closure`: appearance candidates, geometric verification;
- :mod:`~cinav.navigation.slam`: the GTSAM pose graph (iSAM2 online, LM offline);
- :mod:`~cinav.navigation.run`: :class:`Navigator` (one frame) and :func:`run_navigation`;
- :mod:`~cinav.navigation.mapping`: the metric-topological map in the place-map format.
"""

from cinav.navigation.config import FILTERS, NavigationConfig
from cinav.navigation.consistency import ConsistencyReport, chi2_band, consistency, nees
from cinav.navigation.ekf import FilterEstimate, PlanarEKF, compose, fuse_steps, relative
from cinav.navigation.loop_closure import LoopVerdict, PlaceRecogniser, verify_loop
from cinav.navigation.particle import PlanarParticleFilter
from cinav.navigation.registration import PairRegistration, prepare_cloud, register_pair
from cinav.navigation.run import NavigationResult, Navigator, run_navigation

__all__ = [
    "FILTERS",
    "ConsistencyReport",
    "FilterEstimate",
    "LoopVerdict",
    "NavigationConfig",
    "NavigationResult",
    "Navigator",
    "PairRegistration",
    "PlaceRecogniser",
    "PlanarEKF",
    "PlanarParticleFilter",
    "chi2_band",
    "compose",
    "consistency",
    "fuse_steps",
    "nees",
    "prepare_cloud",
    "register_pair",
    "relative",
    "run_navigation",
    "verify_loop",
]
