"""The egomotion run's parameters (thesis chapter 3, Algorithm 3.1): one frozen, checked config.

:class:`EgomotionConfig` holds every parameter of :class:`cinav.egomotion.odometry.Egomotion`
and :func:`cinav.egomotion.pipeline.run_egomotion`; its defaults are the thesis's where it gives
them (robot-mounted SR-3000, distances in mm). :data:`HANDHELD_DEFAULTS` and
:func:`default_config` give the settings for hand-held depth cameras. Being a
:class:`cinav.config.Config`, it round-trips through ``to_dict``/``from_dict`` and YAML/JSON
files (``cinav egomotion run --config FILE``). Why each default has its value is measured in
``benchmarks/NOTES.md`` (section "egomotion").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cinav._checks import check_int, check_positive, check_real
from cinav.config import Config
from cinav.errors import ConfigError

__all__ = [
    "CINAV_METHODS",
    "CODEBOOK_KINDS",
    "DOFS",
    "HANDHELD_DEFAULTS",
    "METHODS",
    "PRIORS",
    "REFINED_METHODS",
    "THESIS_METHODS",
    "EgomotionConfig",
    "default_config",
]

THESIS_METHODS = ("es", "es-mean", "besl", "zinsser", "jost", "chow")
"""The thesis's registrations of consecutive Neural Gas codebooks (table 3.1)."""
CINAV_METHODS = ("p2pl", "es-p2pl", "es-dense")
"""cinav's methods (not the thesis's): the keyframe point-to-plane refinement, alone or started
from the ES, and ``es-dense``, the thesis's ES whose fitness is scored against the next frame's
dense filtered cloud instead of its codebook."""
REFINED_METHODS = ("p2pl", "es-p2pl")
"""cinav's methods that end in the keyframe point-to-plane refinement."""
CODEBOOK_KINDS = ("ng", "som")
"""The per-frame codebook: Neural Gas (appendix B.2, the thesis's pipeline) or a SOM (B.1)."""
METHODS = THESIS_METHODS + CINAV_METHODS
PRIORS = ("auto", "none", "constant-velocity", "odometry")
DOFS = ("auto", "planar", "6dof")

_BOOLS = ("ng_warm_start", "manhattan", "manhattan_smooth", "fuse_odometry")


@dataclass(frozen=True)
class EgomotionConfig(Config):
    """Parameters of an egomotion run; defaults are the thesis's where it gives them.

    Distances in mm (the thesis's unit), angles in degrees.

    Attributes
    ----------
    method : str
        Registration, one of :data:`METHODS` (section 3.2.3 and table 3.1; ``p2pl``,
        ``es-p2pl`` and ``es-dense`` are cinav's).
    codebook : int
        Codevectors per frame (100–400 in the thesis, appendix B.2).
    codebook_kind : str
        ``"ng"``: Neural Gas (appendix B.2, the thesis's pipeline); ``"som"``: a
        Self-Organising Map (appendix B.1) on the most nearly square grid of ``codebook``
        nodes (a prime ``codebook`` gives a 1 × k chain).
    ng_mode : str
        ``"batch"`` (fast) or ``"online"`` (appendix B.2's rule) Neural Gas.
    ng_epochs : int
        Neural Gas epochs of a cold start.
    ng_warm_start : bool
        Start each frame's Neural Gas from the previous frame's codebook, annealing λ from
        half the codebook size to 0.01 over 3 epochs (cinav's speed-up, off by default:
        Algorithm 3.1 step 3 fits each frame's network to its own cloud). Before issue 14 λ
        started at 1 % of the codebook: the codebook kept the previous frame's codevectors
        along featureless walls and the ES read the null motion (``benchmarks/NOTES.md``,
        "ES causes").
    es_backend : str
        The ES's nearest-neighbour search: ``"auto"``, ``"numba"``, ``"numpy"`` (kd-tree) or
        ``"bruteforce"`` (table 3.2's "without kd-tree").
    es_max_generations : int
        Generation limit of the ES (the stopping rule of eqs. 3.5–3.6 rarely ends a run with
        the thesis's fixed mutation σ).
    es_sigma_mm : float
        The ES's fixed mutation σ of Δx and Δy (the thesis prints no value).
    es_sigma_deg : float
        … and of Δθ.
    es_initial_sigma_mm : float
        σ of the random mutation that builds the ES's initial population from the null
        hypothesis (section 3.2.3: "An initial population H_0 of 30 individuals is randomly
        built by random mutation from one initial hypothesis assumed to be the null
        hypothesis"), for Δx and Δy (Δz too for 6-DoF). The thesis gives no width. Default:
        half the largest motion between two frames of the thesis's walks (0.12 m of travel,
        :class:`cinav.simulate.tof_walk.CaptureModel`), so that the motion lies within 2σ
        of the null hypothesis; with the mutation's 10 mm the initial population spanned
        ±30 mm and the search stopped short of most 17° turns (``benchmarks/NOTES.md``, "ES
        at the corners"). The hand-held defaults keep the mutation σ.
    es_initial_sigma_deg : float
        … and of the angles: half the capture model's 17° turn, 8.5°.
    dof : str
        ``"planar"`` (Δx, Δy, Δθ), ``"6dof"``, or ``"auto"`` (planar for robot-frame data).
    prior : str
        Motion prior, one of :data:`PRIORS` (see :mod:`cinav.egomotion.pipeline`).
    min_points : int
        A frame with fewer points is degenerate.
    voxel_mm : float
        Voxel size of a keyframe (and of the wall-heading normals).
    normals_k : int
        Neighbours of a keyframe normal.
    source_voxel_mm : float
        Voxel size of the registered frame's cloud.
    source_points : int
        Random subsample of the registered frame's voxels.
    keyframe_mm : float
        A new keyframe once the motion since the last exceeds this translation …
    keyframe_deg : float
        … or this rotation.
    manhattan : bool
        Fuse each frame's heading with the walls' orientation modulo 90°
        (:mod:`cinav.egomotion.manhattan`; planar motion in rectangular rooms, not the
        thesis's).
    manhattan_sigma_deg : float
        σ of one wall-heading measurement.
    manhattan_smooth : bool
        Smooth the wall headings backwards once the run is over (offline:
        :meth:`cinav.egomotion.manhattan.ManhattanHeading.smoothed`).
    icp_iterations : int
        Iterations of the point-to-plane refinement.
    icp_tolerance_mm : float
        The refinement stops when an update moves less than this.
    max_distance_mm : float
        Correspondence gate of the refinement's first iteration …
    min_distance_mm : float
        … shrinking to this one.
    kernel_mm : float
        Scale of the refinement's robust (Geman–McClure) kernel.
    min_inlier_fraction : float
        A refinement matching fewer of its points is degenerate.
    min_observability : float
        A refinement less observable than this (smallest over largest eigenvalue of the
        translational information) is degenerate.
    fuse_odometry : bool
        With ``prior="odometry"``, make the refinement a MAP estimate with the odometry step
        as a Gaussian prior.
    odometry_sigma_mm : float
        σ of that prior's translation, plus 1 % of the step.
    odometry_sigma_deg : float
        σ of that prior's rotation, plus ``odometry_turn_fraction`` of the turn …
    odometry_turn_fraction : float
        … (the simulated Pioneer's odometry errs mostly at turns,
        :class:`cinav.simulate.tof_walk.ToFOdometryModel`).
    seed : int
        Seeds the codebooks, the ES and the subsampling.
    """

    method: str = "es"
    codebook: int = 100
    codebook_kind: str = "ng"
    ng_mode: str = "batch"
    ng_epochs: int = 10
    ng_warm_start: bool = False
    es_backend: str = "auto"
    es_max_generations: int = 100
    es_sigma_mm: float = 10.0
    es_sigma_deg: float = 0.5
    es_initial_sigma_mm: float = 60.0
    es_initial_sigma_deg: float = 8.5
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
        from cinav.egomotion.evolution_strategy import BACKENDS

        if self.method not in METHODS:
            raise ConfigError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        check_int("codebook", self.codebook, low=0)
        if self.codebook < 2:
            raise ConfigError(f"codebook must be ≥ 2 codevectors, got {self.codebook}")
        if self.codebook_kind not in CODEBOOK_KINDS:
            raise ConfigError(
                f"codebook_kind must be one of {', '.join(CODEBOOK_KINDS)}, "
                f"got {self.codebook_kind!r}"
            )
        if self.prior not in PRIORS:
            raise ConfigError(f"prior must be one of {', '.join(PRIORS)}, got {self.prior!r}")
        if self.dof not in DOFS:
            raise ConfigError(f"dof must be one of {', '.join(DOFS)}, got {self.dof!r}")
        if self.ng_mode not in ("batch", "online"):
            raise ConfigError(f"ng_mode must be batch or online, got {self.ng_mode!r}")
        if self.es_backend not in BACKENDS:
            raise ConfigError(
                f"es_backend must be one of {', '.join(BACKENDS)}, got {self.es_backend!r}"
            )
        for name, low in (
            ("ng_epochs", 1),
            ("es_max_generations", 1),
            ("min_points", 0),
            ("normals_k", 3),
            ("source_points", 10),
            ("icp_iterations", 1),
            ("seed", 0),
        ):
            check_int(name, getattr(self, name), low=low)
        for name in (*_BOOLS,):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name}: expected true or false, got {getattr(self, name)!r}")
        for name in (
            "voxel_mm",
            "source_voxel_mm",
            "max_distance_mm",
            "min_distance_mm",
            "kernel_mm",
            "keyframe_mm",
            "keyframe_deg",
            "manhattan_sigma_deg",
            "icp_tolerance_mm",
            "es_sigma_mm",
            "es_sigma_deg",
            "es_initial_sigma_mm",
            "es_initial_sigma_deg",
        ):
            check_positive(name, getattr(self, name), allow_zero=False)
        if self.min_distance_mm > self.max_distance_mm:
            raise ConfigError(
                f"min_distance_mm ({self.min_distance_mm}) must be ≤ max_distance_mm "
                f"({self.max_distance_mm})"
            )
        check_real("min_inlier_fraction", self.min_inlier_fraction, low=0.0, high=1.0)
        for name in (
            "min_observability",
            "odometry_sigma_mm",
            "odometry_sigma_deg",
            "odometry_turn_fraction",
        ):
            check_positive(name, getattr(self, name))


HANDHELD_DEFAULTS: dict[str, float | int] = {
    "voxel_mm": 35.0,
    "source_voxel_mm": 50.0,
    "source_points": 1000,
    "normals_k": 12,
    "max_distance_mm": 100.0,
    "min_distance_mm": 20.0,
    "icp_iterations": 10,
    "icp_tolerance_mm": 0.3,
    "es_initial_sigma_mm": 10.0,
    "es_initial_sigma_deg": 0.5,
}
"""Refinement settings for hand-held depth cameras (Kinect-like noise, free 6-DoF motion):
chosen on the 7-Scenes SR-3000-grid benchmark (``benchmarks/egomotion.py``); the dataclass
defaults are for the SR-3000 on a robot (σ 20–60 mm at 3–7 m, table C.1)."""


def default_config(planar: bool, **overrides) -> EgomotionConfig:
    """The configuration for robot (``planar``) or hand-held data, with ``overrides``."""
    base: dict[str, Any] = {} if planar else dict(HANDHELD_DEFAULTS)
    return EgomotionConfig(**(base | overrides))
