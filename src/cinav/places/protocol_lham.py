"""The thesis's protocol for the dual-LHAM view memory (section 2.3.2), and traversal matching.

Map from the first travel of a walk (fixed 60 cm odometry spacing, or unsupervised), then
localise every frame of the other travels; ground truth = the stored map position nearest
to the frame's position. Reports per travel the fractions correct / wrong / multiple / none
of the XOR rule (thesis: 85–90 % correct, 1–10 % wrong, ~10 % multiple) and views/s.

:func:`match_traversals` runs the same memory on frame-aligned real traversals (e.g.
GardensPoint walking), so that recall@1 within ±k frames can be computed.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cinav._checks import check_int, check_positive
from cinav.config import Config
from cinav.errors import ConfigError, InputError
from cinav.places._common import check_choice, check_int_tuple, renamed_method
from cinav.places.baselines import prepare_frames
from cinav.places.view_memory import (
    NONE,
    DualLHAMMemory,
    map_fixed_spacing,
    map_unsupervised,
    outcome_fractions,
    staircase,
    xor_outcomes,
)

__all__ = [
    "MATCH_MODES",
    "LHAMProtocolConfig",
    "LHAMProtocolResult",
    "LHAMTravelResult",
    "match_traversals",
    "run_lham_protocol",
]

#: decision rules of :func:`match_traversals` (its ``method``)
MATCH_MODES = ("xor", "best", "rank")


@dataclass(frozen=True)
class LHAMProtocolConfig(Config):
    """Parameters of :func:`run_lham_protocol`; defaults are the thesis's (section 2.3).

    Frozen and checked on construction (the memory parameters by
    :class:`~cinav.places.view_memory.DualLHAMMemory` itself); :meth:`to_dict` /
    :meth:`from_dict` round-trip it (:class:`cinav.config.Config`).

    Attributes
    ----------
    map_mode : {"fixed", "unsupervised"}
        ``"fixed"``: a view every ``spacing_mm`` of odometry (2.3.2); ``"unsupervised"``:
        a view whenever the memory stops recognising (:func:`map_unsupervised`).
    spacing_mm : float
        Odometry distance between stored views (600 mm, 60 cm in 2.3.2).
    map_travel : int
        Index (0-based) of the map travel.
    query_travels : tuple of int or None
        Indices of the localised travels (None: all others).
    tolerance : float
        Fraction of violating pixels the recall accepts (0: the strict recall of 2.3).
    luminosity_tolerance : float or None
        Luminosity gate, grey levels (None: off).
    blob_size : int
        Side of the blobs the binarisation removes (:class:`DualLHAMMemory`).
    downsample : int
        Downsampling factor of the views before binarisation.
    spot_margin : int
        Margin of the spot test (:class:`DualLHAMMemory`).
    max_frames : int or None
        Use only the first frames of each travel (None: all).
    """

    map_mode: str = "fixed"
    spacing_mm: float = 600.0
    map_travel: int = 0
    query_travels: tuple[int, ...] | None = None
    tolerance: float = 0.0
    luminosity_tolerance: float | None = 30.0
    blob_size: int = 3
    downsample: int = 2
    spot_margin: int = 0
    max_frames: int | None = None

    def __post_init__(self) -> None:
        name = "LHAMProtocolConfig"
        check_choice(f"{name}.map_mode", self.map_mode, ("fixed", "unsupervised"))
        check_positive(f"{name}.spacing_mm", self.spacing_mm, allow_zero=False)
        check_int(f"{name}.map_travel", self.map_travel)
        if self.query_travels is not None:
            queries = check_int_tuple(f"{name}.query_travels", self.query_travels, low=0)
            object.__setattr__(self, "query_travels", queries)
        if self.max_frames is not None:
            check_int(f"{name}.max_frames", self.max_frames, low=1)
        self.memory()  # the memory checks its own parameters

    def memory(self) -> DualLHAMMemory:
        """A fresh (empty) memory with this config's parameters."""
        return DualLHAMMemory(
            tolerance=self.tolerance,
            luminosity_tolerance=self.luminosity_tolerance,
            blob_size=self.blob_size,
            downsample=self.downsample,
            spot_margin=self.spot_margin,
        )

    def as_dict(self) -> dict:
        """Same as :meth:`to_dict` (the name the report and older callers use)."""
        return self.to_dict()


@dataclass
class LHAMTravelResult:
    """One localised travel: XOR outcome fractions, staircase, ranking accuracy, speed."""

    name: str
    n_frames: int
    fractions: dict[str, float]
    rank1_correct: float  # least-violation top-1 == ground truth (no XOR)
    views_per_s: float
    staircase: np.ndarray = field(repr=False)
    truth: np.ndarray = field(repr=False)  # ground-truth position, 0-based

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "n_frames": self.n_frames,
            "fractions": dict(self.fractions),
            "rank1_correct": self.rank1_correct,
            "views_per_s": self.views_per_s,
            "staircase": self.staircase.tolist(),
            "truth": self.truth.tolist(),
        }


@dataclass
class LHAMProtocolResult:
    """The map (frame indices of the map travel) and one result per localised travel."""

    config: LHAMProtocolConfig
    map_travel: str
    map_indices: np.ndarray
    travels: list[LHAMTravelResult]

    def as_dict(self) -> dict:
        return {
            "config": self.config.as_dict(),
            "map_travel": self.map_travel,
            "map_indices": self.map_indices.tolist(),
            "travels": [t.as_dict() for t in self.travels],
        }


def _frames(travel, limit: int | None) -> list[np.ndarray]:
    n = len(travel) if limit is None else min(len(travel), int(limit))
    return [travel[j] for j in range(n)]


def run_lham_protocol(walk, config: LHAMProtocolConfig | None = None) -> LHAMProtocolResult:
    """Map from one travel of an optical walk and localise every frame of the others.

    Parameters
    ----------
    walk : cinav.datasets.optical_walk.OpticalWalk
        Needs ``walk[i]`` (frames, ``.odometry``) and ``walk.positions(i)`` (mm, a common
        frame) for the ground truth.
    config : LHAMProtocolConfig, optional

    Returns
    -------
    LHAMProtocolResult

    Notes
    -----
    Thesis section 2.3.2: the map is built on the first travel (views every 60 cm by
    odometry), travels 2–6 are localised. Ground truth of a frame = the map position nearest
    to its true position. Views/s counts binarisation and recall of every query frame.
    """
    cfg = config or LHAMProtocolConfig()
    n_trav = len(walk)
    if not 0 <= cfg.map_travel < n_trav:
        raise ConfigError(f"run_lham_protocol: map_travel {cfg.map_travel} of {n_trav} travels")
    queries = (
        [i for i in range(n_trav) if i != cfg.map_travel]
        if cfg.query_travels is None
        else list(cfg.query_travels)
    )
    bad = [q for q in queries if not 0 <= q < n_trav]
    if bad:
        raise ConfigError(
            f"run_lham_protocol: query_travels {bad} out of range for {n_trav} travels "
            f"(0 to {n_trav - 1})"
        )
    mem = cfg.memory()
    mtrav = walk[cfg.map_travel]
    mframes = _frames(mtrav, cfg.max_frames)
    if cfg.map_mode == "fixed":
        odo = np.asarray(mtrav.odometry)[: len(mframes)]
        idx = map_fixed_spacing(mem, mframes, odo, cfg.spacing_mm)
    else:
        idx = map_unsupervised(mem, mframes)
    map_pos = np.asarray(walk.positions(cfg.map_travel), dtype=np.float64)[idx, :2]
    results = []
    for q in queries:
        trav = walk[q]
        frames = _frames(trav, cfg.max_frames)
        pos = np.asarray(walk.positions(q), dtype=np.float64)[: len(frames), :2]
        truth = np.argmin(np.linalg.norm(pos[:, None] - map_pos[None], axis=2), axis=1)
        t0 = time.perf_counter()
        enc = [mem.encode(f) for f in frames]
        R = mem.recognise_many(enc)
        dt = time.perf_counter() - t0
        top = np.array([np.argmin(mem.violations(e)) for e in enc])
        results.append(
            LHAMTravelResult(
                name=str(getattr(trav, "name", q)),
                n_frames=len(frames),
                fractions=outcome_fractions(xor_outcomes(R, truth)),
                rank1_correct=float(np.mean(top == truth)),
                views_per_s=len(frames) / dt if dt > 0 else float("inf"),
                staircase=staircase(R),
                truth=truth,
            )
        )
    return LHAMProtocolResult(cfg, str(getattr(mtrav, "name", cfg.map_travel)), idx, results)


def match_traversals(
    reference_frames: Sequence[np.ndarray],
    query_frames: Sequence[np.ndarray],
    *,
    method: str = "xor",
    size: tuple[int, int] | None = (628, 242),
    tolerance: float = 0.0,
    step: int = 1,
    luminosity_tolerance: float | None = None,
    blob_size: int = 3,
    downsample: int = 2,
    spot_margin: int = 0,
    **deprecated: Any,
) -> np.ndarray:
    """The recognised reference frame of every query frame (frame-aligned traversals).

    One signature for the three matchers of chapter 2 (this one, section 2.3;
    :func:`cinav.places.protocol_convex.match_traversals`, 2.4;
    :func:`cinav.places.protocol_online.match_traversals`, 2.5):
    ``match_traversals(reference_frames, query_frames, *, method=..., size=..., **options)``.

    Parameters
    ----------
    reference_frames, query_frames : sequences of images (gray or RGB)
        Every ``step``-th reference frame is stored as a pair of dual LHAMs.
    method : {"xor", "best", "rank"}
        The decision rule. ``"xor"``: the thesis's rule (2.3), the one recognising
        reference, −1 when none and −2 when several answer; ``"best"``: among the
        recognising references the one of least violation (−1 when none); ``"rank"``: the
        reference of least violation whatever the tolerance (a ranking, the fallback for
        real data where strict recall says "none"). Was ``mode=`` (deprecated, still
        accepted with a DeprecationWarning).
    size : (width, height) or None
        Frames are converted to gray and resized (area average) to this size first; the
        thesis's 628×242 by default. None: frames as given.
    tolerance, luminosity_tolerance, blob_size, downsample, spot_margin
        See :class:`~cinav.places.view_memory.DualLHAMMemory`. The luminosity gate is off
        by default because day/night pairs differ in luminosity.
    step : int
        Store every ``step``-th reference frame.

    Returns
    -------
    ndarray of int64, shape (len(query_frames),)
        Indices into ``reference_frames`` (not into the stored subset), or −1 / −2.
    """
    method = renamed_method("match_traversals", method, "xor", "mode", deprecated)
    check_choice("match_traversals: method", method, MATCH_MODES)
    check_int("match_traversals: step", step, low=1)
    if len(reference_frames) == 0 or len(query_frames) == 0:
        raise InputError("match_traversals: no reference or no query frames")
    ref_ids = np.arange(0, len(reference_frames), int(step))
    ref: np.ndarray | list[np.ndarray]
    qry: np.ndarray | list[np.ndarray]
    if size is not None:
        ref = prepare_frames([reference_frames[int(i)] for i in ref_ids], size)
        qry = prepare_frames(list(query_frames), size)
    else:
        ref = [reference_frames[int(i)] for i in ref_ids]
        qry = list(query_frames)
    mem = DualLHAMMemory(
        tolerance=tolerance,
        luminosity_tolerance=luminosity_tolerance,
        blob_size=blob_size,
        downsample=downsample,
        spot_margin=spot_margin,
    ).fit(ref)
    out = np.empty(len(qry), dtype=np.int64)
    for i, f in enumerate(qry):
        e = mem.encode(f)
        if method == "xor":
            k = mem.localise(e)
            out[i] = ref_ids[k] if k >= 0 else k
            continue
        v = mem.violations(e)
        if method == "best":
            r = mem.recognise(e)
            if not r.any():
                out[i] = NONE
                continue
            v = np.where(r, v, np.inf)
        k = int(np.argmin(v))
        out[i] = ref_ids[k] if np.isfinite(v[k]) else NONE
    return out
