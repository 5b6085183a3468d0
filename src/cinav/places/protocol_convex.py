r"""The convex-coordinate landmark recognition protocol of thesis section 2.4 (tables 2.1–2.6).

Train on travel 1, test on travels 2–6 of a walk:

1. PCA of travel 1's frames (230 eigenvectors, capped by frames − 1); every later step works
   on the PCA coefficients of all travels' frames.
2. Landmark positions along travel 1 (:func:`cinav.places.landmarks.landmark_positions`);
   every frame of every travel is labelled with its nearest landmark position (ground truth).
3. Features: the PCA coefficients themselves (the first 197 / 150 / 100 / 50 / 30 / 10,
   tables 2.2, 2.3), or convex coordinates: endmembers of travel 1's PCA coefficients by EIHA
   (algorithm A.1, ten runs with different random states, tables 2.1, 2.4, 2.5) or from the
   LAAM matrix (algorithm A.3, 5–30 endmembers, table 2.6), then the unconstrained least
   squares unmixing of every frame (eq. A.5, the thesis's choice).
4. k-NN (k = 1 or 3) trained on travel 1's frames labelled by region; the success rate of a
   travel is the fraction of its frames whose predicted region is their ground-truth region.
   The Train column (travel 1) and the Av. column (mean over the six travels, the training
   one included) are as in the thesis.

Decisions
---------
**α.** Our EIHA's α scale differs from the thesis's (see :class:`cinav.lattice.EIHA`), and
the count it gives depends on the data. The thesis's α = 5 gave 10–14 endmembers and α = 6
gave 7–9 from 230 PCA coefficients; the config's ``alpha_low`` and ``alpha_high`` stand for
them and are chosen to give those counts. Measured on travel 1 of our simulated walk 01
(seed 0, 766 frames, 157 × 61, 230 components, five EIHA seeds): α = 5 / 5.5 / 5.7 / 6 /
6.2 give 19–20 / 12–13 / 10–12 / 7–10 / 4–8 endmembers, hence :data:`DEFAULT_ALPHAS` =
(5.5, 6.0); on walk 04 (changing daylight, 789 frames) the same counts need about
α = 6.7 and 7.2 (α = 6.5 / 7 give 12–16 / 8–10).

**Working resolution.** Frames are reduced to 157 × 61 pixels (a quarter of 628 × 242 per
side, :func:`cinav.places.baselines.prepare_frames`, area average) before the PCA: the PCA
of ~750 frames then takes about a second, and landmark recognition over metres-long regions
needs no fine detail.

**Random states.** EIHA run ``r`` (0-based) uses ``random_state = seed + r``; the PCA is
the exact (LAPACK) SVD, so the same seed gives the same tables.

**match_traversals.** For frame-aligned traversals (GardensPoint) the landmarks are blocks
of ``frames_per_landmark`` consecutive reference frames; the k-NN predicts a block, and the
recognised reference frame is the frame of that block nearest to the query in feature space
(``refine="nearest"``, default) or the block's centre frame (``refine="centre"``). The
former uses the block only as the coarse place decision of the thesis and then localises
within it, which is what recall@1 within ±2 frames asks for.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sklearn.decomposition import PCA

from cinav._checks import check_int, check_positive
from cinav.config import Config
from cinav.errors import InputError
from cinav.lattice import EIHA, laam_endmembers, unmix
from cinav.places._common import (
    POSITION_SOURCES,
    check_choice,
    check_int_tuple,
    check_size,
)
from cinav.places.baselines import prepare_frames
from cinav.places.landmarks import (
    LandmarkClassifier,
    landmark_positions,
    nearest_landmark,
    training_views,
)

__all__ = [
    "DEFAULT_ALPHAS",
    "MATCH_METHODS",
    "THESIS_TABLES",
    "ConvexProtocolConfig",
    "ConvexProtocolResult",
    "ProtocolTable",
    "TableRow",
    "convex_protocol",
    "match_traversals",
    "recall_within",
    "run_convex_protocol",
]

#: our (alpha_low, alpha_high) standing for the thesis's α = 5 and α = 6
DEFAULT_ALPHAS = (5.5, 6.0)

_T = ("Train", "Pass 1", "Pass 2", "Pass 3", "Pass 4", "Pass 5", "Av.")

#: The thesis's tables 2.1–2.6 (section 2.4.2): per row the six travels and Av.; for the
#: EIHA tables also the number of endmembers; table 2.2 gives only the averages.
THESIS_TABLES: dict[str, dict] = {
    "2.1": {
        "title": "convex coordinates, EIHA α = 5, 1-NN",
        "rows": {
            "1": [0.76, 0.62, 0.59, 0.55, 0.56, 0.49, 0.595, 14],
            "2": [0.78, 0.63, 0.62, 0.54, 0.56, 0.44, 0.595, 13],
            "3": [0.78, 0.62, 0.63, 0.57, 0.61, 0.49, 0.617, 12],
            "4": [0.75, 0.62, 0.60, 0.56, 0.60, 0.48, 0.602, 12],
            "5": [0.73, 0.61, 0.61, 0.55, 0.54, 0.50, 0.59, 14],
            "6": [0.75, 0.63, 0.59, 0.55, 0.59, 0.47, 0.597, 13],
            "7": [0.78, 0.65, 0.64, 0.53, 0.56, 0.48, 0.607, 12],
            "8": [0.75, 0.63, 0.59, 0.51, 0.51, 0.49, 0.58, 11],
            "9": [0.74, 0.63, 0.61, 0.54, 0.57, 0.46, 0.592, 10],
            "10": [0.73, 0.58, 0.58, 0.51, 0.53, 0.43, 0.56, 11],
            "Av.": [0.755, 0.622, 0.606, 0.541, 0.563, 0.473, 0.594, None],
        },
    },
    "2.2": {
        "title": "PCA, 1-NN (averages only)",
        "rows": {
            "PCA 197": [None] * 6 + [0.61, 197],
            "PCA 150": [None] * 6 + [0.59, 150],
            "PCA 100": [None] * 6 + [0.60, 100],
            "PCA 50": [None] * 6 + [0.61, 50],
            "PCA 30": [None] * 6 + [0.62, 30],
            "PCA 10": [None] * 6 + [0.61, 10],
        },
    },
    "2.3": {
        "title": "PCA, 3-NN",
        "rows": {
            "PCA 197": [0.95, 0.84, 0.76, 0.65, 0.79, 0.77, 0.793, 197],
            "PCA 150": [0.95, 0.84, 0.76, 0.65, 0.78, 0.76, 0.79, 150],
            "PCA 100": [0.95, 0.85, 0.76, 0.65, 0.79, 0.76, 0.793, 100],
            "PCA 50": [0.95, 0.85, 0.76, 0.65, 0.78, 0.78, 0.795, 50],
            "PCA 30": [0.96, 0.87, 0.77, 0.64, 0.78, 0.78, 0.8, 30],
            "PCA 10": [0.96, 0.86, 0.78, 0.66, 0.76, 0.73, 0.792, 10],
            "Av.": [0.953, 0.852, 0.765, 0.65, 0.78, 0.763, 0.794, None],
        },
    },
    "2.4": {
        "title": "convex coordinates, EIHA α = 6, 3-NN",
        "rows": {
            "1": [0.92, 0.78, 0.74, 0.66, 0.68, 0.62, 0.733, 8],
            "2": [0.95, 0.77, 0.73, 0.74, 0.72, 0.62, 0.755, 7],
            "3": [0.95, 0.83, 0.73, 0.67, 0.72, 0.64, 0.757, 8],
            "4": [0.94, 0.78, 0.71, 0.67, 0.69, 0.64, 0.738, 7],
            "5": [0.93, 0.76, 0.71, 0.65, 0.67, 0.62, 0.723, 7],
            "6": [0.93, 0.77, 0.72, 0.69, 0.68, 0.57, 0.727, 8],
            "7": [0.95, 0.78, 0.70, 0.61, 0.66, 0.62, 0.72, 8],
            "8": [0.95, 0.78, 0.69, 0.58, 0.69, 0.62, 0.718, 8],
            "9": [0.93, 0.80, 0.73, 0.70, 0.73, 0.63, 0.753, 8],
            "10": [0.94, 0.80, 0.73, 0.65, 0.69, 0.67, 0.747, 9],
            "Av.": [0.939, 0.785, 0.719, 0.662, 0.693, 0.625, 0.737, None],
        },
    },
    "2.5": {
        "title": "convex coordinates, EIHA α = 5, 3-NN",
        "rows": {
            "1": [0.94, 0.81, 0.76, 0.72, 0.73, 0.67, 0.772, 13],
            "2": [0.94, 0.85, 0.77, 0.69, 0.78, 0.71, 0.79, 14],
            "3": [0.94, 0.84, 0.75, 0.70, 0.75, 0.74, 0.787, 13],
            "4": [0.94, 0.83, 0.71, 0.63, 0.73, 0.67, 0.752, 14],
            "5": [0.94, 0.85, 0.79, 0.69, 0.78, 0.72, 0.795, 12],
            "6": [0.93, 0.80, 0.70, 0.67, 0.69, 0.70, 0.748, 12],
            "7": [0.94, 0.83, 0.71, 0.59, 0.70, 0.66, 0.738, 12],
            "8": [0.93, 0.82, 0.76, 0.69, 0.74, 0.66, 0.767, 12],
            "9": [0.94, 0.79, 0.73, 0.64, 0.70, 0.63, 0.738, 14],
            "10": [0.92, 0.79, 0.70, 0.63, 0.65, 0.60, 0.715, 12],
            "Av.": [0.936, 0.821, 0.738, 0.665, 0.725, 0.676, 0.76, None],
        },
    },
    "2.6": {
        "title": "convex coordinates, LAAM endmembers (algorithm A.3), 3-NN",
        "rows": {
            "5": [0.96, 0.79, 0.74, 0.64, 0.71, 0.61, 0.742, 5],
            "10": [0.96, 0.80, 0.76, 0.61, 0.80, 0.72, 0.775, 10],
            "15": [0.96, 0.80, 0.74, 0.66, 0.79, 0.69, 0.773, 15],
            "20": [0.96, 0.80, 0.76, 0.65, 0.81, 0.67, 0.775, 20],
            "25": [0.96, 0.78, 0.72, 0.62, 0.74, 0.68, 0.75, 25],
            "30": [0.96, 0.81, 0.73, 0.60, 0.75, 0.69, 0.757, 30],
            "Av.": [0.96, 0.797, 0.742, 0.63, 0.767, 0.677, 0.762, None],
        },
    },
}


@dataclass(frozen=True)
class ConvexProtocolConfig(Config):
    """Parameters of the section 2.4 protocol; defaults are the thesis's values.

    Frozen and checked on construction; :meth:`to_dict` / :meth:`from_dict` round-trip it
    (:class:`cinav.config.Config`).

    Attributes
    ----------
    n_components : int
        PCA eigenvectors of travel 1 (230; capped by frames − 1 and pixels).
    size : tuple of int
        Working resolution ``(width, height)`` of the frames (see the module docstring).
    n_landmarks : int
        Landmark positions along travel 1 (12, figure 2.11).
    views_per_landmark : int or None
        k-NN training set: None = all of travel 1's frames (:mod:`cinav.places.landmarks`).
    alpha_low : float
        Our EIHA α standing for the thesis's α = 5 (10–14 endmembers; tables 2.1, 2.5).
    alpha_high : float
        Our EIHA α standing for the thesis's α = 6 (7–9 endmembers; table 2.4).
    n_runs : int
        EIHA repetitions (10, algorithm A.1 with different first endmembers).
    seed : int
        EIHA run r uses ``random_state = seed + r``.
    pca_sets : tuple of int
        Eigenvector counts of tables 2.2 and 2.3.
    laam_sets : tuple of int
        Endmember counts of table 2.6 (algorithm A.3).
    frame_step : int
        Use every ``frame_step``-th frame of each travel (1 = all).
    position_source : {"best", "true", "odometry"}
        Which poses give the ground truth (``OpticalWalk.positions``; only used by
        :func:`run_convex_protocol` on a walk): ``"best"`` is the true poses of a simulated
        walk; the thesis had only odometry (``"odometry"``).
    """

    n_components: int = 230
    size: tuple[int, int] = (157, 61)
    n_landmarks: int = 12
    views_per_landmark: int | None = None
    alpha_low: float = DEFAULT_ALPHAS[0]
    alpha_high: float = DEFAULT_ALPHAS[1]
    n_runs: int = 10
    seed: int = 0
    pca_sets: tuple[int, ...] = (197, 150, 100, 50, 30, 10)
    laam_sets: tuple[int, ...] = (5, 10, 15, 20, 25, 30)
    frame_step: int = 1
    position_source: str = "best"

    def __post_init__(self) -> None:
        name = "ConvexProtocolConfig"
        for key in ("n_components", "n_landmarks", "n_runs", "frame_step"):
            check_int(f"{name}.{key}", getattr(self, key), low=1)
        if self.views_per_landmark is not None:
            check_int(f"{name}.views_per_landmark", self.views_per_landmark, low=1)
        for key in ("alpha_low", "alpha_high"):
            check_positive(f"{name}.{key}", getattr(self, key), allow_zero=False)
        check_int(f"{name}.seed", self.seed)
        object.__setattr__(self, "size", check_size(f"{name}.size", self.size))
        for key in ("pca_sets", "laam_sets"):
            object.__setattr__(self, key, check_int_tuple(f"{name}.{key}", getattr(self, key)))
        check_choice(f"{name}.position_source", self.position_source, POSITION_SOURCES)

    def as_dict(self) -> dict:
        """Same as :meth:`to_dict` (the name the report and older callers use)."""
        return self.to_dict()


@dataclass
class TableRow:
    """One row: a run (or feature set) with its success rate on each travel."""

    label: str
    rates: list[float]
    n_features: int

    @property
    def average(self) -> float:
        return float(np.mean(self.rates))

    def as_dict(self) -> dict:
        return {
            "label": self.label,
            "rates": list(self.rates),
            "average": self.average,
            "n_features": self.n_features,
        }


@dataclass
class ProtocolTable:
    """One of tables 2.1–2.6 as measured: rows plus the per-travel averages ("Av." row)."""

    name: str
    title: str
    features: str  # "convex-eiha", "convex-laam" or "pca"
    k: int
    alpha: float | None
    rows: list[TableRow]

    @property
    def column_averages(self) -> list[float]:
        return [float(v) for v in np.mean([r.rates for r in self.rows], axis=0)]

    @property
    def average(self) -> float:
        return float(np.mean([r.average for r in self.rows]))

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "title": self.title,
            "features": self.features,
            "k": self.k,
            "alpha": self.alpha,
            "rows": [r.as_dict() for r in self.rows],
            "column_averages": self.column_averages,
            "average": self.average,
        }


@dataclass
class ConvexProtocolResult:
    """The tables of a protocol run, with what is needed to repeat it."""

    config: ConvexProtocolConfig
    travels: list[str]
    n_frames: list[int]
    n_components: int
    n_landmarks: int
    n_train_views: int
    tables: dict[str, ProtocolTable]
    seconds: float = 0.0
    name: str = ""
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "config": self.config.as_dict(),
            "travels": list(self.travels),
            "n_frames": list(self.n_frames),
            "n_components": self.n_components,
            "n_landmarks": self.n_landmarks,
            "n_train_views": self.n_train_views,
            "tables": {k: t.as_dict() for k, t in self.tables.items()},
            "seconds": self.seconds,
            "notes": list(self.notes),
        }

    def to_markdown(self) -> str:
        """Each measured table, followed by the thesis's numbers for it."""
        head = [self.travels[0] + " (train)", *self.travels[1:]]
        out = [
            f"# Section 2.4 protocol{': ' + self.name if self.name else ''}",
            "",
            f"{len(self.travels)} travels ({', '.join(map(str, self.n_frames))} frames), "
            f"PCA {self.n_components}, {self.n_landmarks} landmarks, "
            f"{self.n_train_views} k-NN training views; α_low = {self.config.alpha_low} "
            f"(thesis α = 5), α_high = {self.config.alpha_high} (thesis α = 6).",
        ]
        for name, t in self.tables.items():
            out += ["", f"## Table {name}: {t.title}", ""]
            cols = ["Row", *head, "Av.", "#features"]
            out.append("| " + " | ".join(cols) + " |")
            out.append("|" + "---|" * len(cols))
            for r in t.rows:
                cells = [r.label, *(f"{v:.3f}" for v in r.rates), f"{r.average:.3f}"]
                out.append("| " + " | ".join([*cells, str(r.n_features)]) + " |")
            av = [*(f"{v:.3f}" for v in t.column_averages), f"**{t.average:.3f}**"]
            out.append("| " + " | ".join(["Av.", *av, ""]) + " |")
            thesis = THESIS_TABLES.get(name)
            if thesis:
                out += ["", f"Thesis table {name} ({thesis['title']}):", ""]
                tc = ["Row", *_T, "#features"]
                out.append("| " + " | ".join(tc) + " |")
                out.append("|" + "---|" * len(tc))
                for label, vals in thesis["rows"].items():
                    cells = ["" if v is None else f"{v:g}" for v in vals]
                    out.append("| " + " | ".join([label, *cells]) + " |")
        out += ["", "## Summary (Av. over travels and rows)", ""]
        out.append("| Table | ours | thesis |")
        out.append("|---|---|---|")
        for name, t in self.tables.items():
            th = THESIS_TABLES.get(name, {}).get("rows", {})
            tv = th["Av."][6] if "Av." in th else np.mean([v[6] for v in th.values()])
            out.append(f"| {name} {t.title} | {t.average:.3f} | {tv:.3f} |")
        if self.notes:
            out += ["", *self.notes]
        return "\n".join(out) + "\n"


def _flatten(name: str, X: object) -> np.ndarray:
    A = np.asarray(X, dtype=np.float64)
    if A.ndim < 2 or len(A) == 0:
        raise InputError(f"{name}: expected frames (n, h, w) or features (n, d), got {A.shape}")
    return A.reshape(len(A), -1)


def _rates(train_f, train_y, feats, labels, k) -> list[float]:
    clf = LandmarkClassifier(k).fit(train_f, train_y)
    return [float(np.mean(clf.predict(f) == y)) for f, y in zip(feats, labels, strict=True)]


def convex_protocol(
    travels: Sequence[np.ndarray],
    positions: Sequence[np.ndarray],
    config: ConvexProtocolConfig | None = None,
    *,
    names: Sequence[str] | None = None,
) -> ConvexProtocolResult:
    """Run the section 2.4 protocol on prepared frames (the core; arrays in, tables out).

    Parameters
    ----------
    travels : sequence of ndarray, each (n_t, h, w) or (n_t, d)
        Travel 1 (training) first; frames already at the working resolution
        (``config.frame_step`` and ``config.size`` are not applied here).
    positions : sequence of ndarray, each (n_t, 2)
        Positions of each travel's frames in one common frame (ground truth).
    config : ConvexProtocolConfig, optional
    names : sequence of str, optional
        Travel names for the tables (default ``"1"``, ``"2"``, …).

    Returns
    -------
    ConvexProtocolResult
        Tables ``"2.1"`` … ``"2.6"``.
    """
    cfg = config or ConvexProtocolConfig()
    t0 = time.perf_counter()
    if len(travels) < 1 or len(travels) != len(positions):
        raise InputError(
            f"convex_protocol: {len(travels)} travels but {len(positions)} position arrays"
        )
    X = [_flatten(f"convex_protocol: travel {i + 1}", t) for i, t in enumerate(travels)]
    P = [np.asarray(p, dtype=np.float64)[:, :2] for p in positions]
    for i, (x, p) in enumerate(zip(X, P, strict=True)):
        if len(x) != len(p):
            raise InputError(
                f"convex_protocol: travel {i + 1} has {len(x)} frames but {len(p)} positions"
            )
        if x.shape[1] != X[0].shape[1]:
            raise InputError(
                f"convex_protocol: travel {i + 1} frames have {x.shape[1]} values, "
                f"travel 1's have {X[0].shape[1]}"
            )
    names = [str(i + 1) for i in range(len(X))] if names is None else [str(n) for n in names]
    n_comp = int(min(cfg.n_components, len(X[0]) - 1, X[0].shape[1]))
    if n_comp < 1:
        raise InputError("convex_protocol: travel 1 needs at least 2 frames")
    pca = PCA(n_comp, svd_solver="full").fit(X[0])
    Z = [pca.transform(x) for x in X]
    L = landmark_positions(P[0], cfg.n_landmarks)
    labels = [nearest_landmark(p, L) for p in P]
    train = training_views(P[0], L, cfg.views_per_landmark)
    y0 = labels[0][train]

    def rates(feats: list[np.ndarray], k: int) -> list[float]:
        return _rates(feats[0][train], y0, feats, labels, k)

    tables: dict[str, ProtocolTable] = {}
    notes: list[str] = []

    eiha = {}
    for alpha in sorted({cfg.alpha_low, cfg.alpha_high}):
        runs = []
        for r in range(cfg.n_runs):
            E = EIHA(alpha=alpha, random_state=cfg.seed + r).fit(Z[0]).endmembers_
            runs.append((len(E), [unmix(z, E, method="ls") for z in Z]))
        eiha[alpha] = runs

    def convex_table(name, alpha, k, title):
        rows = [TableRow(str(r + 1), rates(C, k), m) for r, (m, C) in enumerate(eiha[alpha])]
        tables[name] = ProtocolTable(name, title, "convex-eiha", k, alpha, rows)

    convex_table("2.1", cfg.alpha_low, 1, f"convex coordinates, EIHA α = {cfg.alpha_low}, 1-NN")
    pca_sets = [int(min(m, n_comp)) for m in cfg.pca_sets]
    if any(m < w for m, w in zip(pca_sets, cfg.pca_sets, strict=True)):
        notes.append(f"PCA sets capped at the {n_comp} eigenvectors available.")
    for name, k in (("2.2", 1), ("2.3", 3)):
        rows = [
            TableRow(f"PCA {w}", rates([z[:, :m] for z in Z], k), m)
            for w, m in zip(cfg.pca_sets, pca_sets, strict=True)
        ]
        tables[name] = ProtocolTable(name, f"PCA, {k}-NN", "pca", k, None, rows)
    convex_table("2.4", cfg.alpha_high, 3, f"convex coordinates, EIHA α = {cfg.alpha_high}, 3-NN")
    convex_table("2.5", cfg.alpha_low, 3, f"convex coordinates, EIHA α = {cfg.alpha_low}, 3-NN")
    rows = []
    for n in cfg.laam_sets:
        m = int(min(n, n_comp))
        E = laam_endmembers(Z[0], m)
        rows.append(TableRow(str(n), rates([unmix(z, E, method="ls") for z in Z], 3), m))
    tables["2.6"] = ProtocolTable(
        "2.6", "convex coordinates, LAAM endmembers (A.3), 3-NN", "convex-laam", 3, None, rows
    )
    return ConvexProtocolResult(
        config=cfg,
        travels=names,
        n_frames=[len(x) for x in X],
        n_components=n_comp,
        n_landmarks=cfg.n_landmarks,
        n_train_views=len(train),
        tables=dict(sorted(tables.items())),
        seconds=time.perf_counter() - t0,
        notes=notes,
    )


def run_convex_protocol(
    walk: Any,  # duck-typed: an OpticalWalk's travels and positions, else (frames, positions)
    config: ConvexProtocolConfig | None = None,
) -> ConvexProtocolResult:
    """The section 2.4 protocol on a walk: frames are subsampled, downsampled, then run.

    Parameters
    ----------
    walk : OpticalWalk or sequence of (frames, positions)
        An :class:`~cinav.datasets.optical_walk.OpticalWalk` (travel 1 trains; positions
        from ``walk.positions(i, config.position_source)``), or in-memory travels: pairs
        of frames (n, h, w) at any resolution and positions (n, 2).
    config : ConvexProtocolConfig, optional

    Returns
    -------
    ConvexProtocolResult
    """
    cfg = config or ConvexProtocolConfig()
    step = cfg.frame_step
    frames, positions = [], []
    if hasattr(walk, "travels") and hasattr(walk, "positions"):
        names = list(walk.names)
        for i, travel in enumerate(walk.travels):
            frames.append(prepare_frames(travel[::step], size=cfg.size))
            positions.append(walk.positions(i, cfg.position_source)[::step])
        title = str(getattr(walk, "name", ""))
    else:
        names = None
        for i, pair in enumerate(walk):
            try:
                f, p = pair
            except (TypeError, ValueError):
                raise InputError(
                    f"run_convex_protocol: travel {i + 1} must be a (frames, positions) pair"
                ) from None
            frames.append(prepare_frames(np.asarray(f)[::step], size=cfg.size))
            positions.append(np.asarray(p, dtype=np.float64)[::step])
        title = ""
    result = convex_protocol(frames, positions, cfg, names=names)
    result.name = title
    if step > 1:
        result.notes.append(f"Every {step}th frame of each travel used.")
    return result


_REFINES = ("nearest", "centre")

#: the ``method`` values of :func:`match_traversals`
MATCH_METHODS = ("convex", "pca")


def match_traversals(
    reference_frames: Iterable[np.ndarray],
    query_frames: Iterable[np.ndarray],
    *,
    method: str = "convex",
    size: tuple[int, int] = (157, 61),
    n_components: int = 50,
    alpha: float = 3.0,
    frames_per_landmark: int = 10,
    k: int = 1,
    refine: str = "nearest",
    random_state: int = 0,
) -> np.ndarray:
    """Recognised reference frame of each query frame, for frame-aligned traversals.

    One signature for the three matchers of chapter 2 (this one, section 2.4;
    :func:`cinav.places.protocol_lham.match_traversals`, 2.3;
    :func:`cinav.places.protocol_online.match_traversals`, 2.5):
    ``match_traversals(reference_frames, query_frames, *, method=..., size=..., **options)``.

    Parameters
    ----------
    reference_frames, query_frames : sequence of 2-D (or RGB) frames
        Downsampled to ``size`` by :func:`~cinav.places.baselines.prepare_frames`.
    method : {"convex", "pca"}
        Features: PCA coefficients of the reference (``n_components``, capped by frames − 1),
        or their convex coordinates on EIHA(``alpha``) endmembers (algorithm A.1,
        unconstrained LS unmixing, eq. A.5).
    size : (width, height)
        Working resolution.
    n_components : int
        PCA eigenvectors of the reference.
    alpha : float
        EIHA's noise gain (``method="convex"``).
    frames_per_landmark : int
        Landmarks are blocks of this many consecutive reference frames.
    k : int
        k of the k-NN over the reference frames labelled by block.
    refine : {"nearest", "centre"}
        Index returned within the predicted block: the reference frame nearest to the query
        in feature space, or the block's centre frame.
    random_state : int
        EIHA's first endmember.

    Returns
    -------
    ndarray of intp, shape (n_query,)
        Indices into ``reference_frames``.
    """
    check_choice("match_traversals: method", method, MATCH_METHODS)
    check_choice("match_traversals: refine", refine, _REFINES)
    check_int("match_traversals: frames_per_landmark", frames_per_landmark, low=1)
    R = prepare_frames(reference_frames, size=size).reshape(-1, size[0] * size[1])
    Q = prepare_frames(query_frames, size=size).reshape(-1, size[0] * size[1])
    n_comp = int(min(n_components, len(R) - 1, R.shape[1]))
    if n_comp < 1:
        raise InputError("match_traversals: the reference needs at least 2 frames")
    pca = PCA(n_comp, svd_solver="full").fit(R)
    Fr, Fq = pca.transform(R), pca.transform(Q)
    if method == "convex":
        E = EIHA(alpha=alpha, random_state=random_state).fit(Fr).endmembers_
        Fr, Fq = unmix(Fr, E, method="ls"), unmix(Fq, E, method="ls")
    fpl = int(frames_per_landmark)
    blocks = np.arange(len(R)) // fpl
    pred = LandmarkClassifier(k).fit(Fr, blocks).predict(Fq)
    if refine == "centre":
        return np.minimum(pred * fpl + fpl // 2, len(R) - 1).astype(np.intp)
    d2 = ((Fq[:, None, :] - Fr[None, :, :]) ** 2).sum(axis=2)
    d2[blocks[None, :] != pred[:, None]] = np.inf
    return np.argmin(d2, axis=1).astype(np.intp)


def recall_within(predicted: object, truth: object | None = None, tolerance: int = 2) -> float:
    """Fraction of queries whose predicted index is within ``tolerance`` of the true one.

    ``truth`` defaults to ``0 … n − 1`` (frame-aligned traversals).
    """
    p = np.asarray(predicted)
    t = np.arange(len(p)) if truth is None else np.asarray(truth)
    if p.shape != t.shape:
        raise InputError(f"recall_within: {p.shape} predictions but {t.shape} truths")
    return float(np.mean(np.abs(p - t) <= tolerance)) if len(p) else 0.0
