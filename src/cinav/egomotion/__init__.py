"""Egomotion from a 3D time-of-flight camera (thesis chapter 3, appendix B).

Modules, one per stage of Algorithm 3.1 and of cinav's additions:

- ``config``: :class:`EgomotionConfig`, the run's parameters (frozen, checked, round-trip).
- ``neural_gas``: Neural Gas vector quantisation of a cloud into a codebook (appendix B.2).
- ``som``: the self-organising map, the thesis's other quantiser (appendix B.1).
- ``evolution_strategy``: planar / 6-DoF registration of codebooks by a (μ/ρ + λ)-ES
  (section 3.2.3, appendix B.3); ``_es_kernels`` holds its numba kernels.
- ``icp``: the thesis's ICP peers (Besl–McKay, Zinsser, Jost), table 3.1.
- ``genetic``: Chow's dynamic genetic algorithm, the thesis's GA peer.
- ``point_to_plane``: cinav's robust point-to-plane ICP with voxels and normals.
- ``manhattan``: cinav's absolute heading from the walls' orientation modulo 90°.
- ``odometry``: the front class, :class:`Egomotion` ``.register_frame(frame) -> StepResult``.
- ``pipeline``: :func:`run_egomotion`, frames → :class:`EgomotionResult` (a loop over the
  front class).
- ``run``: :func:`run_dataset`, the driver over a dataset folder that writes every result file.
- ``metrics``: ATE, RPE and the thesis's table 3.1 errors (section 3.4).
- ``evaluate``: table 3.1 on a simulated walk, every method beside odometry.
"""

from cinav.egomotion.config import (
    CINAV_METHODS,
    HANDHELD_DEFAULTS,
    METHODS,
    PRIORS,
    THESIS_METHODS,
    EgomotionConfig,
    default_config,
)
from cinav.egomotion.evaluate import METHOD_ROWS, evaluate_planar_walk
from cinav.egomotion.metrics import (
    absolute_trajectory_error,
    relative_pose_error,
    trajectory_errors,
)
from cinav.egomotion.odometry import Egomotion, StepResult, register_step
from cinav.egomotion.pipeline import EgomotionResult, run_egomotion
from cinav.egomotion.run import EgomotionRun, RunConfig, run_dataset

__all__ = [
    "CINAV_METHODS",
    "HANDHELD_DEFAULTS",
    "METHODS",
    "METHOD_ROWS",
    "PRIORS",
    "THESIS_METHODS",
    "Egomotion",
    "EgomotionConfig",
    "EgomotionResult",
    "EgomotionRun",
    "RunConfig",
    "StepResult",
    "absolute_trajectory_error",
    "default_config",
    "evaluate_planar_walk",
    "register_step",
    "relative_pose_error",
    "run_dataset",
    "run_egomotion",
    "trajectory_errors",
]
