"""Lattice computing: thesis appendix A.

Algebra over (R, max, min, +): the max and min products (eq. A.2, A.3), lattice associative
memories (eq. A.1), lattice independence and dominance (A.3), endmember induction (EIHA,
algorithm A.1; on-line EIHA, A.2; from the LAAM matrix, A.3) and unmixing into convex
coordinates under the linear mixing model (A.2, eq. A.4–A.5).
"""

from cinav.lattice.algebra import lattice_memories, max_product, min_product
from cinav.lattice.endmembers import EIHA, OnlineEIHA, laam_endmembers
from cinav.lattice.independence import (
    is_lattice_independent,
    is_max_dominant,
    is_min_dominant,
    is_strongly_lattice_independent,
    lattice_dependent_mask,
)
from cinav.lattice.unmixing import METHODS, ConvexCoordinates, unmix

__all__ = [
    "EIHA",
    "METHODS",
    "ConvexCoordinates",
    "OnlineEIHA",
    "is_lattice_independent",
    "is_max_dominant",
    "is_min_dominant",
    "is_strongly_lattice_independent",
    "laam_endmembers",
    "lattice_dependent_mask",
    "lattice_memories",
    "max_product",
    "min_product",
    "unmix",
]
