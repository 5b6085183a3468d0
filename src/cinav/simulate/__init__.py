"""Simulated data with exact ground truth: the optical walks of thesis appendix D.

- :mod:`cinav.simulate.building`: the floor plans (floor 3: lab, corridors, halls; floor 1:
  the hall of columns), their procedural textures and the nominal path of each walk;
- :mod:`cinav.simulate.render`: the camera (Sony EVI-D30, 628 × 242 deinterlaced) as a
  column ray caster, numba kernel with a numpy twin;
- :mod:`cinav.simulate.optical_walk`: travels (hand-driven paths, noisy odometry, changing
  light) and :func:`simulate_walk`, which writes a walk in the thesis's format through
  :mod:`cinav.datasets.optical_walk`.
"""

from cinav.simulate.building import (
    FLOOR_OF_WALK,
    NOMINAL_PATHS,
    Building,
    Segment,
    Texture,
    Zone,
    building_for_walk,
    floor1,
    floor3,
    path_length,
    turn_angles,
)
from cinav.simulate.optical_walk import (
    WALKS,
    OdometryModel,
    OpticalWalkConfig,
    SimulatedTravel,
    TravelFrames,
    TravelSummary,
    WalkResult,
    WalkSpec,
    simulate_travel,
    simulate_walk,
)
from cinav.simulate.render import BACKENDS, HAVE_NUMBA, Camera, Lighting, Scene, sun_intervals

__all__ = [
    "BACKENDS",
    "FLOOR_OF_WALK",
    "HAVE_NUMBA",
    "NOMINAL_PATHS",
    "WALKS",
    "Building",
    "Camera",
    "Lighting",
    "OdometryModel",
    "OpticalWalkConfig",
    "Scene",
    "Segment",
    "SimulatedTravel",
    "Texture",
    "TravelFrames",
    "TravelSummary",
    "WalkResult",
    "WalkSpec",
    "Zone",
    "building_for_walk",
    "floor1",
    "floor3",
    "path_length",
    "simulate_travel",
    "simulate_walk",
    "sun_intervals",
    "turn_angles",
]
