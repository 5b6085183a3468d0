"""cinav: computational-intelligence tools for vision-based navigation of mobile robots.

A Python implementation of the systems of the 2009 UPV/EHU thesis "On Computational
Intelligence Tools for Vision Based Navigation of Mobile Robots": lattice computing
(:mod:`cinav.lattice`), and, as later parts land, topological visual localisation, egomotion
from a time-of-flight camera and vision-controlled linked multi-robot hose transport.
"""

from cinav.errors import CinavError, ConfigError, DatasetError, InputError

__version__ = "0.1.0"

__all__ = ["CinavError", "ConfigError", "DatasetError", "InputError", "__version__"]
