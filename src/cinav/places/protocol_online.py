"""Protocols of thesis section 2.5 (tables 2.7–2.8) and frame-aligned place matching.

:func:`run_online_protocol` is the thesis's experiment on one walk: landmarks picked by the
on-line EIHA on the DCT features of travel 1; every frame of every travel recognised as its
nearest landmark; ground truth the landmark whose *view position* (position of the landmark
frame in travel 1) is nearest to the frame's position; success rates per travel, raw (table
2.7) and after the voting filter (table 2.8).

:func:`match_traversals` is the same recognition step on frame-aligned real traversals
(GardensPoint walking), where every reference frame is a node: the illumination-robust
features and the sequence filter of the "beyond the thesis" item are measured there with
:func:`recall_at_1`.

This module takes arrays and dataset objects already opened; it reads no files itself
(``walk[i][j]`` of an opened :class:`~cinav.datasets.optical_walk.OpticalWalk` reads one
frame lazily).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cinav._checks import check_int, check_positive
from cinav.config import Config
from cinav.errors import InputError
from cinav.places._common import POSITION_SOURCES, check_choice, check_size, renamed_method
from cinav.places.baselines import nearest_landmark, prepare_frames
from cinav.places.features import FEATURES, get_feature
from cinav.places.filters import sequence_filter, vote_filter
from cinav.places.online import OnlineLandmarks, assign_landmarks

__all__ = [
    "BEST_MATCHING",
    "THESIS_TABLE_2_7",
    "THESIS_TABLE_2_8",
    "OnlineProtocolConfig",
    "OnlineProtocolResult",
    "match_traversals",
    "recall_at_1",
    "run_online_protocol",
]

#: Table 2.7: success rate of the nearest landmark (DCT 10×10), path → travels W1–W6
THESIS_TABLE_2_7: dict[int, tuple[float, ...]] = {
    1: (0.83, 0.75, 0.76, 0.60, 0.69, 0.64),
    2: (0.84, 0.68, 0.74, 0.76, 0.59, 0.67),
    3: (0.80, 0.66, 0.48, 0.76, 0.71, 0.65),
    4: (0.80, 0.49, 0.39, 0.76, 0.41, 0.67),
    5: (0.81, 0.72, 0.69, 0.77, 0.63, 0.57),
}
#: Table 2.8: the same after the voting filter
THESIS_TABLE_2_8: dict[int, tuple[float, ...]] = {
    1: (0.86, 0.80, 0.81, 0.70, 0.77, 0.78),
    2: (0.87, 0.75, 0.82, 0.83, 0.70, 0.75),
    3: (0.83, 0.71, 0.51, 0.79, 0.78, 0.74),
    4: (0.82, 0.51, 0.39, 0.80, 0.41, 0.77),
    5: (0.85, 0.77, 0.75, 0.81, 0.73, 0.60),
}

#: The best (feature, filter) measured on GardensPoint (see :func:`match_traversals`)
BEST_MATCHING: dict[str, object] = {"method": "hog", "filter": "sequence"}


@dataclass(frozen=True)
class OnlineProtocolConfig(Config):
    """Parameters of :func:`run_online_protocol` (defaults: the thesis's choices, 2.5).

    Frozen and checked on construction; :meth:`to_dict` / :meth:`from_dict` round-trip it
    (:class:`cinav.config.Config`).

    Attributes
    ----------
    alpha : float
        Noise gain of the on-line EIHA (algorithm A.2). The thesis prints no α; ours is the
        scale of :class:`~cinav.lattice.endmembers.OnlineEIHA`. On raw DCT features the DC
        term dominates the rms, so α is small: on simulated walk 1 (150 frames, seed 0)
        α = 0.25 / 0.35 / 0.5 / 1.0 give 24 / 17 / 10 / 2 landmarks.
    noise : {"rms", "max"}
        The on-line EIHA's noise scale of a feature vector.
    feature : str
        A :data:`cinav.places.features.FEATURES` name ("dct": the thesis's 10×10 DCT).
    recognition_feature : str or None
        None: frames are recognised in ``feature``'s space, as in 2.5. Else the landmarks are
        still the frames the on-line EIHA picks on ``feature`` (the same map), and every
        frame is recognised as the nearest of those landmark frames in this feature's space
        (Euclidean). The thesis's future work (2.6: illumination-robust features) asks for
        HOG and patch normalisation beside DCT; the on-line EIHA itself is not
        a selector for them (its noise gain α, made for DCT, keeps one landmark or every
        frame of a travel: on simulated walk 4, HOG α = 0.25–1 → 1 landmark, patch
        normalisation α = 0.25–1 → 789), so the map is the DCT's and only the recognition
        feature changes.
    size : tuple of int
        Frames are area-averaged to this ``(width, height)`` before the features (a quarter
        of 628×242).
    window : int
        Window of the voting filter (:func:`~cinav.places.filters.vote_filter`).
    max_jump : int or None
        Largest landmark jump the voting filter accepts (None: any).
    position_source : {"best", "true", "odometry"}
        As in :meth:`~cinav.datasets.optical_walk.OpticalWalk.positions` ("odometry" is the
        thesis's).
    """

    alpha: float = 0.5
    noise: str = "rms"
    feature: str = "dct"
    recognition_feature: str | None = None
    size: tuple[int, int] = (157, 61)
    window: int = 3
    max_jump: int | None = 2
    position_source: str = "best"

    def __post_init__(self) -> None:
        name = "OnlineProtocolConfig"
        check_positive(f"{name}.alpha", self.alpha, allow_zero=False)
        check_choice(f"{name}.noise", self.noise, ("rms", "max"))
        check_choice(f"{name}.feature", self.feature, tuple(FEATURES))
        if self.recognition_feature is not None:
            check_choice(f"{name}.recognition_feature", self.recognition_feature, tuple(FEATURES))
        object.__setattr__(self, "size", check_size(f"{name}.size", self.size))
        check_int(f"{name}.window", self.window, low=1)
        if self.max_jump is not None:
            check_int(f"{name}.max_jump", self.max_jump)
        check_choice(f"{name}.position_source", self.position_source, POSITION_SOURCES)

    def as_dict(self) -> dict:
        """Same as :meth:`to_dict` (the name the report and older callers use)."""
        return self.to_dict()


@dataclass
class OnlineProtocolResult:
    """Per-travel landmark recognition rates of :func:`run_online_protocol`."""

    walk: str
    path: int | None
    travels: list[str]
    landmark_frames: np.ndarray  # (m,) frames of travel 1
    landmark_positions: np.ndarray  # (m, 2) mm
    recognitions: list[np.ndarray]  # per travel, raw nearest landmark
    filtered: list[np.ndarray]  # per travel, after the voting filter
    ground_truth: list[np.ndarray]  # per travel
    raw_rates: list[float]
    filtered_rates: list[float]
    config: OnlineProtocolConfig = field(default_factory=OnlineProtocolConfig)

    @property
    def n_landmarks(self) -> int:
        return len(self.landmark_frames)

    def thesis_rows(self) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
        """Table 2.7 and 2.8 rows of the same path, if known."""
        if self.path in THESIS_TABLE_2_7:
            return THESIS_TABLE_2_7[self.path], THESIS_TABLE_2_8[self.path]
        return None

    def as_dict(self) -> dict:
        rows = self.thesis_rows()
        return {
            "walk": self.walk,
            "path": self.path,
            "travels": list(self.travels),
            "n_landmarks": self.n_landmarks,
            "landmark_frames": [int(i) for i in self.landmark_frames],
            "raw_rates": [float(r) for r in self.raw_rates],
            "filtered_rates": [float(r) for r in self.filtered_rates],
            "thesis_table_2_7": list(rows[0]) if rows else None,
            "thesis_table_2_8": list(rows[1]) if rows else None,
            "config": self.config.as_dict(),
        }

    def to_markdown(self) -> str:
        head = "| | " + " | ".join(f"W{i + 1}" for i in range(len(self.travels))) + " |"
        sep = "|---" * (len(self.travels) + 1) + "|"

        def row(name: str, values) -> str:
            return f"| {name} | " + " | ".join(f"{v:.2f}" for v in values) + " |"

        lines = [
            f"Walk {self.walk}: {self.n_landmarks} landmarks from travel {self.travels[0]} "
            f"(on-line EIHA α = {self.config.alpha}, {self.config.feature})",
            "",
            head,
            sep,
            row("raw (table 2.7 shape)", self.raw_rates),
            row("voting filter (table 2.8 shape)", self.filtered_rates),
        ]
        rows = self.thesis_rows()
        if rows:
            k = len(self.travels)
            lines.append(row(f"thesis 2.7, path {self.path}", rows[0][:k]))
            lines.append(row(f"thesis 2.8, path {self.path}", rows[1][:k]))
        return "\n".join(lines) + "\n"


def _walk_path_number(walk) -> int | None:
    meta = getattr(walk, "folder", None)
    if meta is None:
        return None
    path = meta / "walk.json"
    if not path.is_file():
        return None
    import json

    try:
        n = json.loads(path.read_text(encoding="utf-8")).get("walk")
    except (ValueError, OSError, AttributeError):
        return None
    return int(n) if isinstance(n, int) else None


def run_online_protocol(
    walk, config: OnlineProtocolConfig | None = None, *, path: int | None = None
) -> OnlineProtocolResult:
    """The experiment of section 2.5 on one walk (tables 2.7 and 2.8).

    Parameters
    ----------
    walk : OpticalWalk
        An opened walk (:func:`cinav.datasets.optical_walk.read_walk`); travel 0 is the map.
    config : OnlineProtocolConfig, optional
    path : int, optional
        Which thesis path (1–5) to compare with; default: the ``walk`` of ``walk.json``.

    Returns
    -------
    OnlineProtocolResult
    """
    cfg = config or OnlineProtocolConfig()
    if len(walk) < 1:
        raise InputError("run_online_protocol: the walk has no travels")
    model = OnlineLandmarks(cfg.alpha, noise=cfg.noise, feature=cfg.feature)
    model.fit_features(model.transform(prepare_frames(walk[0], size=cfg.size)))
    fx = (
        model.transform if cfg.recognition_feature is None else get_feature(cfg.recognition_feature)
    )

    def transform(frames: np.ndarray) -> np.ndarray:
        return np.asarray(fx(frames), dtype=np.float64)

    feats = [transform(prepare_frames(travel, size=cfg.size)) for travel in walk]
    landmarks = (
        model.landmarks_ if cfg.recognition_feature is None else feats[0][model.landmark_indices_]
    )
    map_pos = walk.positions(0, source=cfg.position_source)
    lm_pos = map_pos[model.landmark_indices_]
    recognitions, filtered, truth, raw_rates, filt_rates = [], [], [], [], []
    for t, F in enumerate(feats):
        rec = assign_landmarks(F, landmarks)
        filt = vote_filter(rec, window=cfg.window, max_jump=cfg.max_jump)
        gt = nearest_landmark(walk.positions(t, source=cfg.position_source), lm_pos)
        recognitions.append(rec)
        filtered.append(filt)
        truth.append(gt)
        raw_rates.append(float(np.mean(rec == gt)))
        filt_rates.append(float(np.mean(filt == gt)))
    return OnlineProtocolResult(
        walk=str(getattr(walk, "name", "")),
        path=path if path is not None else _walk_path_number(walk),
        travels=list(getattr(walk, "names", [str(i + 1) for i in range(len(walk))])),
        landmark_frames=model.landmark_indices_.copy(),
        landmark_positions=lm_pos,
        recognitions=recognitions,
        filtered=filtered,
        ground_truth=truth,
        raw_rates=raw_rates,
        filtered_rates=filt_rates,
        config=cfg,
    )


_FILTERS = (None, "vote", "sequence")


def match_traversals(
    reference_frames: Iterable[np.ndarray] | np.ndarray,
    query_frames: Iterable[np.ndarray] | np.ndarray,
    *,
    method: str | Callable = "dct",
    size: tuple[int, int] | None = (256, 144),
    filter: str | None = None,
    ds: int = 20,
    enhance: int | None = 30,
    velocities: Iterable[float] = (0.8, 0.9, 1.0, 1.1, 1.25),
    window: int = 3,
    max_jump: int | None = 2,
    **deprecated: Any,
) -> np.ndarray:
    """Recognised reference frame of every query frame (frame-aligned traversals).

    One signature for the three matchers of chapter 2 (this one, section 2.5 and the
    illumination-robust features; :func:`cinav.places.protocol_lham.match_traversals`, 2.3;
    :func:`cinav.places.protocol_convex.match_traversals`, 2.4):
    ``match_traversals(reference_frames, query_frames, *, method=..., size=..., **options)``.

    Parameters
    ----------
    reference_frames, query_frames : sequences of (h, w) frames, or arrays (n, h, w)
        Raw grey frames (any sizes: both are area-averaged to ``size``).
    method : str or callable, default "dct"
        The feature: a :data:`cinav.places.features.FEATURES` name or ``frames → (n, d)``.
        Was ``feature=`` (deprecated, still accepted with a DeprecationWarning).
    size : (width, height) or None, default (256, 144)
        Common frame size (GardensPoint's 16:9); None: frames are used as given (they must
        then share one shape).
    filter : {None, "vote", "sequence"}
        None: nearest reference (Euclidean, feature space). "vote": the thesis's voting
        filter on that stream (2.5), every reference frame a node. "sequence": SeqSLAM-style
        sequence matching on the Euclidean difference matrix.
    ds, enhance, velocities
        The sequence filter (:func:`cinav.places.filters.sequence_filter`). Chosen once
        for both GardensPoint pairs (``ds = 20``, contrast window 30); see the module's
        measurements in the report of this work.
    window, max_jump
        The voting filter (:func:`cinav.places.filters.vote_filter`).

    Returns
    -------
    ndarray of int, shape (n_query,)
    """
    method = renamed_method("match_traversals", method, "dct", "feature", deprecated)
    check_choice("match_traversals: filter", filter, _FILTERS)
    fx = get_feature(method)

    def prep(frames) -> np.ndarray:
        if size is None:
            return np.asarray(frames, dtype=np.float64)
        return prepare_frames(frames, size=size)

    R = np.asarray(fx(prep(reference_frames)), dtype=np.float64)
    Q = np.asarray(fx(prep(query_frames)), dtype=np.float64)
    if R.shape[1] != Q.shape[1]:
        raise InputError(f"match_traversals: {R.shape[1]} reference, {Q.shape[1]} query features")
    d2 = (Q * Q).sum(1)[:, None] - 2.0 * Q @ R.T + (R * R).sum(1)[None, :]
    D = np.sqrt(np.maximum(d2, 0.0))
    if filter == "sequence":
        return sequence_filter(D, ds=ds, velocities=velocities, enhance=enhance)
    nearest = np.argmin(D, axis=1)
    if filter == "vote":
        return vote_filter(nearest, window=window, max_jump=max_jump)
    return nearest


def recall_at_1(pred: object, tolerance: int = 2) -> float:
    """Fraction of queries i whose recognised reference lies within ``tolerance`` of i.

    Frame-aligned ground truth: query frame i shows the place of reference frame i.

    Examples
    --------
    >>> recall_at_1([0, 1, 5, 3], tolerance=1)
    0.75
    """
    p = np.asarray(pred)
    if p.ndim != 1 or p.size == 0:
        raise InputError(f"recall_at_1: expected a non-empty 1-D array, got shape {p.shape}")
    return float(np.mean(np.abs(p - np.arange(p.size)) <= tolerance))
