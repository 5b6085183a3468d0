"""The Swissranger SR-3000 time-of-flight camera (thesis chapter 3, appendix C.2.4), pure.

- :mod:`cinav.tof.camera`: pixel rays (176 × 144, 47.5° × 39.6°) and :func:`measure`, the
  sensor model (phase wrap at c/(2·f_m), amplitude, noise of table C.1, mixed pixels,
  specular outliers, quantisation to the stored types);
- :mod:`cinav.tof.reliability`: the reliability filter R_i = I_i·D_i (eq. 3.1) and the
  floor filter;
- :mod:`cinav.tof.mount`: the camera lying on its side on the Pioneer (camera ↔ robot frames).
"""

from cinav.tof.camera import (
    AMBIGUITY_RANGE_M,
    FOV_DEG,
    HEIGHT,
    SR3000,
    WIDTH,
    ToFFrame,
    distance_sigma_mm,
    measure,
    pixel_rays,
)
from cinav.tof.mount import MOUNT_ROTATION, Mount
from cinav.tof.reliability import (
    RELIABILITY_THRESHOLD,
    SAFE_HEIGHT_MM,
    filter_points,
    floor_mask,
    reliability,
    reliability_mask,
)

__all__ = [
    "AMBIGUITY_RANGE_M",
    "FOV_DEG",
    "HEIGHT",
    "MOUNT_ROTATION",
    "RELIABILITY_THRESHOLD",
    "SAFE_HEIGHT_MM",
    "SR3000",
    "WIDTH",
    "Mount",
    "ToFFrame",
    "distance_sigma_mm",
    "filter_points",
    "floor_mask",
    "measure",
    "pixel_rays",
    "reliability",
    "reliability_mask",
]
