"""Map building and live localisation: the two robot programs of thesis appendix C.4.1.

:func:`build_map` is the map-building program: the views of one travel (a view every
``spacing`` of odometry, every ``every``-th frame, or unsupervised for the LHAM) become a
:class:`~cinav.places.map_file.PlaceMap` for one method. :class:`Localiser` is the
localisation program: ``Localiser(place_map).step(frame)`` takes one camera frame and
returns a :class:`LocalisationStep` (the recognised place, the outcome, a score and the
time it took), optionally through the voting filter of 2.5 run causally. :func:`localise`
drives it over a sequence of frames; the CLI (``cinav places localise``), the report and the
SLAM work call the same step.

Outcomes: ``"one"`` (one place recognised), ``"multiple"`` and ``"none"`` (the XOR rule of
2.3 for the LHAM, code −2 and −1); the feature methods always answer one place.

Pure: frames in, results out; no files (:meth:`PlaceMap.save` / ``load`` are the files).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cinav._checks import check_int, check_positive
from cinav.errors import ConfigError, InputError
from cinav.places._common import check_choice, check_size
from cinav.places.filters import OnlineVoteFilter
from cinav.places.map_file import MAP_METHODS, PlaceMap
from cinav.places.view_memory import MULTIPLE, NONE, DualLHAMMemory

__all__ = [
    "LHAM_RULES",
    "LocalisationStep",
    "Localiser",
    "build_map",
    "localise",
]

#: decision rules of the LHAM localiser (as :func:`cinav.places.protocol_lham.match_traversals`)
LHAM_RULES = ("xor", "best", "rank")

#: working frame size of each method when none is given (None: the frames as they come)
DEFAULT_SIZE: dict[str, tuple[int, int] | None] = {
    "lham": None,
    "hog": (256, 144),
    "dct": (256, 144),
    "pixels": (256, 144),
    "patchnorm": (256, 144),
    "dct-online": (157, 61),
    "pca": (157, 61),
    "convex": (157, 61),
}

_LHAM_PARAMS = ("tolerance", "luminosity_tolerance", "blob_size", "downsample", "spot_margin")


def _gray(frame: object) -> np.ndarray:
    a = np.asarray(frame)
    if a.ndim == 3 and a.shape[2] in (3, 4):
        a = a[..., :3].mean(axis=2)
    if a.ndim != 2 or a.size == 0:
        raise InputError(f"expected a gray or RGB frame, got shape {a.shape}")
    return a


def _prepare(frame: object, size: tuple[int, int] | None) -> np.ndarray:
    """A gray frame at the working ``size`` (width, height); as given when it has it."""
    a = _gray(frame)
    if size is None or a.shape == (size[1], size[0]):
        return a
    from cinav.places.baselines import prepare_frames

    return prepare_frames([a], size)[0]


def _pose_si(poses: object, n: int) -> np.ndarray:
    """(n, 3) x, y, θ; (n, 2) gets θ = 0."""
    P = np.asarray(poses, dtype=np.float64)
    if P.ndim != 2 or P.shape[0] != n or P.shape[1] not in (2, 3):
        raise InputError(f"build_map: positions must be (n_frames, 2 or 3), got {P.shape}")
    if P.shape[1] == 2:
        P = np.column_stack([P, np.zeros(n)])
    return P


def build_map(
    frames: Sequence[object],
    method: str = "lham",
    *,
    odometry: object | None = None,
    spacing_m: float | None = None,
    every: int | None = None,
    unsupervised: bool = False,
    positions: object | None = None,
    size: tuple[int, int] | None = None,
    keep_views: bool = False,
    source: str = "",
    **options: Any,
) -> PlaceMap:
    """Build a place map for ``method`` from the frames of one travel.

    Parameters
    ----------
    frames : sequence of images
        The map travel's frames (gray or RGB), in time order.
    method : str
        One of :data:`~cinav.places.map_file.MAP_METHODS`.
    odometry : array_like (n, ≥2), optional
        x, y in **millimetres** (the thesis's ``posiciones.txt``); needed by ``spacing_m``.
    spacing_m : float, optional
        A view every ``spacing_m`` metres of odometry (the thesis's 0.6 m, 2.3.2).
    every : int, optional
        A view every ``every``-th frame (the default, 1, when neither is given).
    unsupervised : bool
        LHAM only: a new view whenever no stored view recognises the frame (2.3.1). The
        ``dct-online`` landmarks are always unsupervised (on-line EIHA, 2.5).
    positions : array_like (n, 2 or 3), optional
        Pose of every frame, x m, y m [, θ rad]; the stored places carry theirs.
    size : (width, height), optional
        Working frame size (:data:`DEFAULT_SIZE` per method); frames of another size are
        resized (area average) to it, at building and at localising.
    keep_views : bool
        Store the (working-size, 8-bit) views in the map too.
    source : str
        What the frames are (written into the map).
    **options
        LHAM: ``tolerance``, ``luminosity_tolerance``, ``blob_size``, ``downsample``,
        ``spot_margin`` (:class:`DualLHAMMemory`), ``rule`` (:data:`LHAM_RULES`);
        ``dct-online``: ``alpha``; ``pca`` / ``convex``: ``n_components``, ``alpha``,
        ``frames_per_landmark``, ``k``, ``random_state`` (as
        :func:`cinav.places.protocol_convex.match_traversals`).

    Returns
    -------
    PlaceMap
    """
    check_choice("build_map: method", method, MAP_METHODS)
    n = len(frames)
    if n == 0:
        raise InputError("build_map: no frames")
    size = DEFAULT_SIZE[method] if size is None else check_size("build_map: size", size)
    pos = None if positions is None else _pose_si(positions, n)
    if sum(x is not None and x is not False for x in (spacing_m, every, unsupervised or None)) > 1:
        raise ConfigError("build_map: give one of spacing_m, every and unsupervised")
    if unsupervised and method != "lham":
        raise ConfigError("build_map: unsupervised map building is the LHAM's (2.3.1)")
    if method == "dct-online" and (spacing_m is not None or every is not None):
        raise ConfigError("build_map: dct-online picks its own landmarks (no spacing, every)")
    if spacing_m is not None:
        check_positive("build_map: spacing_m", spacing_m, allow_zero=False)
        if odometry is None:
            raise ConfigError("build_map: spacing_m needs the travel's odometry")
        from cinav.places.view_memory import fixed_spacing_indices

        odo = np.asarray(odometry, dtype=np.float64)
        if odo.ndim != 2 or odo.shape[0] != n:
            raise InputError(f"build_map: odometry of shape {odo.shape} for {n} frames")
        idx = fixed_spacing_indices(odo, 1000.0 * float(spacing_m))
    else:
        idx = np.arange(0, n, check_int("build_map: every", every or 1, low=1))
    prepared = [_prepare(frames[int(i)], size) for i in (range(n) if unsupervised else idx)]
    if size is None:
        size = (int(prepared[0].shape[1]), int(prepared[0].shape[0]))
    params: dict[str, Any] = {"size": list(size)}
    if spacing_m is not None:
        params["spacing_m"] = float(spacing_m)
    elif unsupervised:
        params["map_mode"] = "unsupervised"
    elif method != "dct-online":
        params["every"] = int(every or 1)
    if method == "lham":
        arrays, idx = _lham_map(prepared, idx, unsupervised, options, params)
        prepared = [prepared[int(i)] for i in idx] if unsupervised else prepared
    elif method in ("pca", "convex"):
        arrays = _convex_map(prepared, method, options, params)
    else:
        arrays, keep = _feature_map(prepared, method, options, params)
        idx, prepared = idx[keep], [prepared[int(k)] for k in keep]
    views = None
    if keep_views:
        views = np.stack([np.clip(np.rint(p), 0, 255).astype(np.uint8) for p in prepared])
    return PlaceMap(
        method=method,
        params=params,
        frame_index=np.asarray(idx, dtype=np.int64),
        arrays=arrays,
        pose=None if pos is None else pos[np.asarray(idx, dtype=np.intp)],
        views=views,
        source=source,
    )


def _lham_map(prepared, idx, unsupervised, options, params):
    rule = options.pop("rule", "xor")
    check_choice("build_map: rule", rule, LHAM_RULES)
    unknown = sorted(set(options) - set(_LHAM_PARAMS))
    if unknown:
        raise ConfigError(f"build_map: unknown LHAM options {unknown}")
    mem = DualLHAMMemory(**options)
    if unsupervised:
        from cinav.places.view_memory import map_unsupervised

        idx = map_unsupervised(mem, prepared)
    else:
        mem.fit(prepared)
    params |= mem.get_params() | {"rule": rule}
    a = mem.to_arrays()
    return {f"lham_{k}": v for k, v in a.items()}, np.asarray(idx, dtype=np.int64)


def _feature_map(prepared, method, options, params):
    from cinav.places.features import get_feature

    F = np.asarray(get_feature("dct" if method == "dct-online" else method)(np.stack(prepared)))
    keep = np.arange(len(prepared))
    if method == "dct-online":
        from cinav.places.online import OnlineLandmarks

        alpha = options.pop("alpha", 0.5)
        model = OnlineLandmarks(alpha=alpha, feature="dct").fit_features(F)
        keep = model.landmark_indices_
        F = F[keep]
        params["alpha"] = float(alpha)
    if options:
        raise ConfigError(f"build_map: unknown {method} options {sorted(options)}")
    return {"features": np.asarray(F, dtype=np.float64)}, keep


def _convex_map(prepared, method, options, params):
    from sklearn.decomposition import PCA

    from cinav.lattice import EIHA, unmix

    opts = {"n_components": 50, "alpha": 3.0, "frames_per_landmark": 10, "k": 1}
    opts |= {"random_state": 0}
    unknown = sorted(set(options) - set(opts))
    if unknown:
        raise ConfigError(f"build_map: unknown {method} options {unknown}")
    opts |= options
    R = np.stack(prepared).reshape(len(prepared), -1)
    n_comp = int(min(int(opts["n_components"]), len(R) - 1, R.shape[1]))
    if n_comp < 1:
        raise InputError(f"build_map: a {method} map needs at least 2 views")
    pca = PCA(n_comp, svd_solver="full").fit(R)
    F = pca.transform(R)
    arrays = {"pca_mean": pca.mean_.astype(np.float64), "pca_components": pca.components_}
    if method == "convex":
        E = EIHA(alpha=float(opts["alpha"]), random_state=int(opts["random_state"])).fit(F)
        arrays["endmembers"] = np.asarray(E.endmembers_, dtype=np.float64)
        F = unmix(F, arrays["endmembers"], method="ls")
    fpl = check_int("build_map: frames_per_landmark", opts["frames_per_landmark"], low=1)
    arrays["features"] = np.asarray(F, dtype=np.float64)
    arrays["labels"] = np.arange(len(R), dtype=np.int64) // fpl
    params |= {k: v for k, v in opts.items()} | {"n_components": n_comp}
    return arrays


# --- the localiser ---------------------------------------------------------------------------


@dataclass(frozen=True)
class LocalisationStep:
    """What :meth:`Localiser.step` answers for one frame (JSON-ready via :meth:`as_dict`).

    Attributes
    ----------
    frame : int
        Frame counter (0 for the first frame given to the localiser).
    place : int
        Recognised place (index into the map), after the filter; −1 none, −2 multiple.
    raw_place : int
        The same before the filter.
    outcome : {"one", "multiple", "none"}
        Of ``raw_place``.
    score : float
        LHAM: the least violation among the places (0 = a perfect recall; ``inf`` when
        the luminosity gate passed none); feature methods: the feature distance to the
        recognised place.
    map_frame : int
        Frame of the map travel the place was stored from (−1 when none).
    seconds : float
        Time the step took (frame preparation, recall, filter).
    pose : tuple of float or None
        The place's pose (x m, y m, θ rad) when the map has poses.
    """

    frame: int
    place: int
    raw_place: int
    outcome: str
    score: float
    map_frame: int
    seconds: float
    pose: tuple[float, float, float] | None = None

    def as_dict(self) -> dict[str, Any]:
        return {
            "frame": self.frame,
            "place": self.place,
            "raw_place": self.raw_place,
            "outcome": self.outcome,
            "score": self.score if np.isfinite(self.score) else None,
            "map_frame": self.map_frame,
            "seconds": self.seconds,
            "pose": None if self.pose is None else list(self.pose),
        }


class Localiser:
    """Localise one frame at a time against a :class:`PlaceMap` (C.4.1's program).

    Parameters
    ----------
    place_map : PlaceMap
    filter : {None, "vote"}
        ``"vote"``: the voting filter of 2.5 run causally
        (:class:`~cinav.places.filters.OnlineVoteFilter`) on the frames that recognise one
        place; "none" and "multiple" answers pass through unfiltered (as
        :func:`cinav.places.evaluate.evaluate_traversals` does offline).
    window, max_jump
        Of the voting filter.
    rule : {None, "xor", "best", "rank"}
        LHAM decision rule; None: the one the map was built with.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> views = [rng.integers(0, 256, (40, 60)).astype(np.uint8) for _ in range(4)]
    >>> loc = Localiser(build_map(views, "lham", blob_size=1, downsample=1))
    >>> [loc.step(v).place for v in views]
    [0, 1, 2, 3]
    """

    def __init__(
        self,
        place_map: PlaceMap,
        *,
        filter: str | None = None,
        window: int = 3,
        max_jump: int | None = 2,
        rule: str | None = None,
    ) -> None:
        if not isinstance(place_map, PlaceMap):
            raise InputError(f"Localiser: expected a PlaceMap, got {type(place_map).__name__}")
        if place_map.n_places == 0:
            raise InputError("Localiser: the map has no places")
        check_choice("Localiser: filter", filter, (None, "vote"))
        self.map = place_map
        self.method = place_map.method
        self.filter = filter
        self.window, self.max_jump = window, max_jump
        p = place_map.params
        self.size = None if p.get("size") is None else check_size("map size", p["size"])
        self.rule = rule if rule is not None else p.get("rule", "xor")
        if self.method == "lham":
            check_choice("Localiser: rule", self.rule, LHAM_RULES)
            arrays = {k.removeprefix("lham_"): v for k, v in place_map.arrays.items()}
            self._memory = DualLHAMMemory.from_arrays(
                arrays, **{k: p[k] for k in _LHAM_PARAMS if k in p}
            )
        else:
            self._setup_features()
        self.reset()

    def _setup_features(self) -> None:
        from cinav.places.features import get_feature

        m, a = self.method, self.map.arrays
        self._feature = get_feature("dct" if m == "dct-online" else m if m in (
            "hog", "dct", "pixels", "patchnorm") else "pixels")  # fmt: skip
        F = a["features"]
        self._F, self._F2 = F, (F * F).sum(axis=1)
        if m in ("pca", "convex"):
            self._labels = a["labels"]
            self._k = check_int("map k", self.map.params.get("k", 1), low=1)

    def reset(self) -> None:
        """Forget the frame counter and the filter's history."""
        self._t = 0
        self._vote = (
            OnlineVoteFilter(window=self.window, max_jump=self.max_jump)
            if self.filter == "vote"
            else None
        )

    def _recognise(self, frame: np.ndarray) -> tuple[int, float]:
        if self.method == "lham":
            return self._recognise_lham(frame)
        if self.method in ("pca", "convex"):
            return self._recognise_convex(frame)
        f = np.asarray(self._feature(frame[None]), dtype=np.float64)[0]
        d2 = self._F2 - 2.0 * self._F @ f + f @ f
        k = int(np.argmin(d2))
        return k, float(np.sqrt(max(d2[k], 0.0)))

    def _recognise_lham(self, frame: np.ndarray) -> tuple[int, float]:
        mem = self._memory
        e = mem.encode(frame)
        v = mem.violations(e)
        score = float(v.min())
        if self.rule == "xor":
            return mem.localise(e), score
        if self.rule == "best":
            r = mem.recognise(e)
            if not r.any():
                return NONE, score
            v = np.where(r, v, np.inf)
        k = int(np.argmin(v))
        return (k if np.isfinite(v[k]) else NONE), float(v[k])

    def _recognise_convex(self, frame: np.ndarray) -> tuple[int, float]:
        from cinav.lattice import unmix
        from cinav.places.landmarks import LandmarkClassifier

        a = self.map.arrays
        f = (frame.reshape(1, -1) - a["pca_mean"]) @ a["pca_components"].T
        if self.method == "convex":
            f = unmix(f, a["endmembers"], method="ls")
        if not hasattr(self, "_knn"):
            self._knn = LandmarkClassifier(self._k).fit(self._F, self._labels)
        block = int(self._knn.predict(f)[0])
        d2 = ((self._F - f) ** 2).sum(axis=1)
        d2[self._labels != block] = np.inf
        k = int(np.argmin(d2))
        return k, float(np.sqrt(d2[k]))

    def step(self, frame: object) -> LocalisationStep:
        """Localise one frame (gray or RGB, any size: resized to the map's)."""
        t0 = time.perf_counter()
        img = _prepare(frame, self.size)
        raw, score = self._recognise(img)
        place = raw
        if self._vote is not None and raw >= 0:
            place = self._vote.step(raw)
        seconds = time.perf_counter() - t0
        outcome = "none" if raw == NONE else "multiple" if raw == MULTIPLE else "one"
        pose = None
        if place >= 0 and self.map.pose is not None:
            x, y, th = (float(v) for v in self.map.pose[place])
            pose = (x, y, th)
        out = LocalisationStep(
            frame=self._t,
            place=int(place),
            raw_place=int(raw),
            outcome=outcome,
            score=score,
            map_frame=int(self.map.frame_index[place]) if place >= 0 else -1,
            seconds=seconds,
            pose=pose,
        )
        self._t += 1
        return out


def localise(
    place_map: PlaceMap, frames: Iterable[object], **options: Any
) -> list[LocalisationStep]:
    """:meth:`Localiser.step` over every frame (``options``: of :class:`Localiser`)."""
    loc = Localiser(place_map, **options)
    return [loc.step(f) for f in frames]
