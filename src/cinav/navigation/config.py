"""The navigation run's parameters: one frozen, checked config (section 3.4's future work).

:class:`NavigationConfig` holds the odometry's noise model, the registration that measures each
step, the filter, the places and the loop closures. Distances in mm where they act on clouds
(the clouds' unit, as :class:`~cinav.egomotion.config.EgomotionConfig`), in metres where they
act on poses; angles in degrees. Being a :class:`cinav.config.Config` it round-trips through
``to_dict``/``from_dict`` and is saved beside every result.
"""

from __future__ import annotations

from dataclasses import dataclass

from cinav._checks import check_int, check_positive, check_real
from cinav.config import Config
from cinav.errors import ConfigError

__all__ = ["FILTERS", "RECOGNISERS", "NavigationConfig"]

FILTERS = ("ekf", "pf")
"""The fusion filters: the planar EKF and the particle filter with the same interface."""
RECOGNISERS = ("pixels", "dct")
"""Appearance features of the loop-closure candidates (:mod:`cinav.places.baselines`)."""


@dataclass(frozen=True)
class NavigationConfig(Config):
    """Parameters of :func:`cinav.navigation.run.run_navigation`.

    Attributes
    ----------
    filter : str
        ``"ekf"`` or ``"pf"`` (:data:`FILTERS`).
    particles : int
        Particles of the particle filter.
    odo_bias : bool
        Keep the odometry's per-walk biases (scale, turn scale, drift) as filter states
        (:mod:`cinav.navigation.bias`); False reads them as per-step noise (a filter that is
        then inconsistent over a walk: its steps' errors are correlated).
    gate : float or None
        χ²₃ probability of the innovation gate of the bias filters
        (:mod:`cinav.navigation.bias`): a registration in a wrong minimum is an outlier;
        None (the default) uses every step: on the nav walks the gate made the ATE worse.
    odo_scale_sd, odo_turn_sd, odo_drift_sd_rad_per_m : float
        The odometry's per-walk terms (1 σ): the biases' prior. The defaults are the
        simulator's ``thesis`` profile (:class:`~cinav.simulate.tof_walk.ToFOdometryModel`,
        calibrated on table 3.1: 0.01, 0.199, 0.004), the documented model, not a fit to the
        filter's errors.
    odo_step_sd_m, odo_slip_sd, odo_lateral_sd : float
        Per-step terms: translation σ = step_sd·√(d / m), heading σ = slip_sd·|Δθ| (the same
        profile's 0.003 and 0.149), and a sideways σ of the chord model
        (:class:`~cinav.navigation.odometry.OdometryModel`).
    floor_mm : float
        The registration leaves out points below this height (robot frame, floor at 0).
        The thesis's floor filter keeps points above a 10 mm safe height (3.2.1), but the
        SR-3000's range noise at the floor's grazing angle lifts part of the floor above it:
        on a nav walk (loop, seed 0) the 10–20 mm band holds 1.9× the walls' point density,
        20–30 mm 1.03×, flat above, so 30 mm. Those returns come from the floor strip about
        1 m ahead, which looks the same wherever the robot is: where the walls are out of
        range they were a frame's only points (147 of figure8's 254 frames) and matched at
        any pose, closing false loops with 90 % inliers and 3 mm residuals.
    voxel_mm, normals_k, max_distance_mm, min_distance_mm, kernel_mm, icp_iterations : float/int
        The frame-to-frame point-to-plane registration (:mod:`cinav.navigation.registration`).
        Voxels well below the SR-3000's σ (table C.1): 40 mm voxels snapped the walls to the
        grid and shortened every 0.25 m step by 12 mm; 20 mm voxels do not.
    source_points, target_points : int
        Voxels registered as source, and kept (with normals) as target: an even stride
        through them.
    information_scale : float
        Divides the registration's Hessian: neighbouring residuals are not independent, and
        the walls are not the planes the normals say (calibrated on NEES, see the benchmark).
    model_step_fraction, model_turn_m_per_rad, model_turn_fraction : float
        The registration's model error added to the Hessian's covariance, isotropic in the
        plane: σ_t = ``model_min_sd_mm`` + fraction × step + m_per_rad × |Δθ|, σ_θ =
        ``model_min_sd_deg`` + fraction × |Δθ|. The Hessian alone sees only the sensor noise:
        on the simulated walks the steps through corners erred by 30–80 mm with a Hessian σ
        of 5–10 mm (NEES of the registrations in the thousands).
    model_min_sd_mm, model_min_sd_deg : float
        Floors of the model error (also of the loop edges).
    registration_scale : float
        Multiplies each registration's covariance (the Hessian's and the model error's; of
        the steps and of the loop edges) before the filter or the graph uses it: the one
        number fitted to the NEES, on held-out walks (seeds 10–12 of every route, the EKF
        without a graph, ``benchmarks/nav_calibrate.py``), so that their
        run-averaged NEES has the χ² mean of 3; the benchmark's seeds 0–2 measure it.
        Fitted: 4.18 (run-averaged NEES 8.15 at 1, 3.07 at 4; ``benchmarks/NOTES.md``,
        "navigation"), so 4.
    max_sigma_m : float
        The largest σ a direction may have (a degenerate direction gets it, not a rejection).
    slam : bool
        Build the pose graph (GTSAM); False gives the filters only.
    place_spacing_m : float
        Travel between stored places (the thesis's 60 cm views, 2.3).
    loop_min_gap : int
        Frames between a place and a query before the place may close a loop.
    loop_candidates : int
        Best appearance matches verified per query.
    loop_min_score : float
        Cosine similarity below which a place is no candidate.
    loop_every : int
        Query every ``loop_every``-th frame.
    loop_min_inliers, loop_max_rms_mm, loop_min_observability : float
        Geometric verification: inlier fraction, weighted residual and eigenvalue ratio the
        registration of the two ToF frames must reach.
    loop_huber_k : float
        Scale (in σ) of the Huber kernel on loop edges.
    recogniser : str
        ``"pixels"`` or ``"dct"`` (:data:`RECOGNISERS`).
    seed : int
    """

    filter: str = "ekf"
    particles: int = 400
    odo_bias: bool = True
    gate: float | None = None
    odo_scale_sd: float = 0.01
    odo_turn_sd: float = 0.199
    odo_drift_sd_rad_per_m: float = 0.004
    odo_step_sd_m: float = 0.003
    odo_slip_sd: float = 0.149
    odo_lateral_sd: float = 0.002
    floor_mm: float = 30.0
    voxel_mm: float = 20.0
    source_points: int = 1500
    target_points: int = 5000
    normals_k: int = 20
    max_distance_mm: float = 300.0
    min_distance_mm: float = 40.0
    kernel_mm: float = 15.0
    icp_iterations: int = 20
    information_scale: float = 10.0
    model_step_fraction: float = 0.05
    model_turn_m_per_rad: float = 0.3
    model_turn_fraction: float = 0.05
    model_min_sd_mm: float = 3.0
    model_min_sd_deg: float = 0.1
    registration_scale: float = 4.0
    max_sigma_m: float = 10.0
    slam: bool = True
    place_spacing_m: float = 0.6
    loop_min_gap: int = 40
    loop_candidates: int = 2
    loop_min_score: float = 0.8
    loop_every: int = 2
    loop_min_inliers: float = 0.7
    loop_max_rms_mm: float = 25.0
    loop_min_observability: float = 0.05
    loop_huber_k: float = 1.345
    recogniser: str = "pixels"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.filter not in FILTERS:
            raise ConfigError(f"filter must be one of {', '.join(FILTERS)}, got {self.filter!r}")
        if self.recogniser not in RECOGNISERS:
            raise ConfigError(
                f"recogniser must be one of {', '.join(RECOGNISERS)}, got {self.recogniser!r}"
            )
        ints = (
            ("particles", 10),
            ("normals_k", 3),
            ("icp_iterations", 1),
            ("source_points", 10),
            ("target_points", 20),
            ("loop_min_gap", 1),
            ("loop_candidates", 1),
            ("loop_every", 1),
            ("seed", 0),
        )
        for name, low in ints:
            check_int(name, getattr(self, name), low=low)
        for name in ("model_step_fraction", "model_turn_m_per_rad", "model_turn_fraction",
                     "floor_mm"):  # fmt: skip
            check_positive(name, getattr(self, name))
        for name in ("odo_scale_sd", "odo_lateral_sd", "odo_turn_sd", "odo_drift_sd_rad_per_m",
                     "odo_step_sd_m", "odo_slip_sd"):  # fmt: skip
            check_positive(name, getattr(self, name))
        positive = (
            "voxel_mm",
            "max_distance_mm",
            "min_distance_mm",
            "kernel_mm",
            "information_scale",
            "registration_scale",
            "max_sigma_m",
            "model_min_sd_mm",
            "model_min_sd_deg",
            "place_spacing_m",
            "loop_max_rms_mm",
            "loop_huber_k",
        )
        for name in positive:
            check_positive(name, getattr(self, name), allow_zero=False)
        if self.min_distance_mm > self.max_distance_mm:
            raise ConfigError(
                f"min_distance_mm ({self.min_distance_mm}) must be ≤ max_distance_mm "
                f"({self.max_distance_mm})"
            )
        for name in ("loop_min_score", "loop_min_inliers", "loop_min_observability"):
            check_real(name, getattr(self, name), low=0.0, high=1.0)
        if self.gate is not None:
            check_real("gate", self.gate, low=0.0, high=1.0)
            if not 0.0 < self.gate < 1.0:
                raise ConfigError(f"gate: expected 0 < gate < 1 or None, got {self.gate!r}")
        for name in ("slam", "odo_bias"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name}: expected true or false, got {getattr(self, name)!r}")
