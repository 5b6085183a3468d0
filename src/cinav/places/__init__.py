"""Topological visual localisation and mapping: thesis chapter 2.

Modules (pure: arrays and opened datasets in, arrays and result objects out; no files):

- :mod:`.view_memory` — dual-LHAM view memories (2.3): binarisation, per-view (M, W) pairs,
  luminosity gating, the XOR rule, fixed-spacing and unsupervised maps, staircases;
  :mod:`.protocol_lham` runs the 2.3 protocol on a walk.
- :mod:`.landmarks` — landmark positions along a path, nearest-landmark ground truth, the
  k-NN landmark classifier; :mod:`.protocol_convex` — tables 2.1–2.6 (PCA, EIHA convex
  coordinates, LAAM endmembers).
- :mod:`.online` — on-line EIHA landmark selection on DCT features (2.5);
  :mod:`.filters` — the voting filter and a SeqSLAM-style sequence filter;
  :mod:`.protocol_online` — tables 2.7–2.8.
- :mod:`.features` — DCT, pixels and the illumination-robust patch-normalised and HOG
  features; :mod:`.baselines` and :mod:`.realism` — the simple baselines and the realism
  check of simulated walks.
- :mod:`.map_file` — :class:`PlaceMap`, the versioned saved-map file (C.4.1's maps);
  :mod:`.localiser` — :func:`build_map` and the per-frame :class:`Localiser` (C.4.1's
  map-building and localisation programs, ``cinav places map`` / ``localise``).
- :mod:`.evaluate` — one entry point, :func:`evaluate_traversals` (and
  :func:`run_evaluation` / :func:`run_protocol` with an :class:`EvaluationConfig`), for
  every method on frame-aligned traversals and every protocol on a walk (what
  ``cinav places evaluate`` calls).

Each protocol module has a ``match_traversals`` for frame-aligned traversals, all with one
signature, ``match_traversals(reference_frames, query_frames, *, method=..., size=...,
**options)``: ``method`` is the decision rule of the LHAM matcher (``"xor"``, ``"best"``,
``"rank"``), the features of the convex one (``"convex"``, ``"pca"``) and the feature of
the online one (a :data:`FEATURES` name). They are reached through their modules, or by
method name through :data:`METHODS`. The protocol configs (:class:`LHAMProtocolConfig`,
:class:`ConvexProtocolConfig`, :class:`OnlineProtocolConfig`) are frozen, checked
:class:`cinav.config.Config` dataclasses.

Examples
--------
>>> import numpy as np
>>> from cinav.places import evaluate_traversals
>>> rng = np.random.default_rng(0)
>>> ref = [rng.uniform(0, 255, (24, 32)) for _ in range(12)]
>>> qry = [np.clip(f + rng.normal(0, 5, f.shape), 0, 255) for f in ref]
>>> evaluate_traversals(ref, qry, method="dct", tolerance=0).recall_at_1
1.0
"""

from cinav.places.baselines import prepare_frames
from cinav.places.evaluate import (
    FEATURE_METHODS,
    METHODS,
    PROTOCOLS,
    EvaluationConfig,
    EvaluationResult,
    evaluate_traversals,
    run_evaluation,
    run_protocol,
)
from cinav.places.features import FEATURES, get_feature
from cinav.places.filters import sequence_filter, vote_filter
from cinav.places.landmarks import LandmarkClassifier, landmark_positions, nearest_landmark
from cinav.places.localiser import LocalisationStep, Localiser, build_map
from cinav.places.map_file import PlaceMap
from cinav.places.online import OnlineLandmarks
from cinav.places.protocol_convex import (
    ConvexProtocolConfig,
    ConvexProtocolResult,
    recall_within,
    run_convex_protocol,
)
from cinav.places.protocol_lham import LHAMProtocolConfig, LHAMProtocolResult, run_lham_protocol
from cinav.places.protocol_online import (
    OnlineProtocolConfig,
    OnlineProtocolResult,
    recall_at_1,
    run_online_protocol,
)
from cinav.places.view_memory import DualLHAMMemory

__all__ = [
    "FEATURES",
    "FEATURE_METHODS",
    "METHODS",
    "PROTOCOLS",
    "ConvexProtocolConfig",
    "ConvexProtocolResult",
    "DualLHAMMemory",
    "EvaluationConfig",
    "EvaluationResult",
    "LHAMProtocolConfig",
    "LHAMProtocolResult",
    "LandmarkClassifier",
    "LocalisationStep",
    "Localiser",
    "OnlineLandmarks",
    "OnlineProtocolConfig",
    "OnlineProtocolResult",
    "PlaceMap",
    "build_map",
    "evaluate_traversals",
    "get_feature",
    "landmark_positions",
    "nearest_landmark",
    "prepare_frames",
    "recall_at_1",
    "recall_within",
    "run_convex_protocol",
    "run_evaluation",
    "run_lham_protocol",
    "run_online_protocol",
    "run_protocol",
    "sequence_filter",
    "vote_filter",
]
