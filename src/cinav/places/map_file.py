"""Saved place maps: the map-building program of thesis appendix C.4.1, as a portable file.

The robot programs of C.4.1 build a map on one travel and localise against it later; a
:class:`PlaceMap` is that map held in memory, and :meth:`PlaceMap.save` /
:meth:`PlaceMap.load` put it in a file that any numpy (or any zip + ``.npy`` reader) can open.
The SLAM work reuses the same file: a place may carry a pose and its covariance, and the map
may carry edges between places with their relative poses.

File format ``cinav-place-map``, format version 1
-------------------------------------------------
An uncompressed or deflated zip of ``.npy`` members (what :func:`numpy.savez_compressed`
writes, suffix ``.npz``), read with ``allow_pickle=False``: no member is a Python object.

``meta`` uint8 (k,)
    UTF-8 JSON object::

        {"format": "cinav-place-map", "format_version": 1, "cinav_version": "0.1.0",
         "method": "lham", "params": {...}, "n_places": n, "source": "...",
         "pose_units": "x m, y m, theta rad", "notes": "..."}

    ``method`` is one of :data:`MAP_METHODS`; ``params`` are the method's parameters (the
    working frame size ``size = [width, height]`` and, per method, the memory or feature
    parameters); ``source`` says what the map was built from (free text).
``frame_index`` int64 (n,)
    The frame of the map travel each place was stored from.

Optional, for every method:

``pose`` float64 (n, 3)
    Pose of each place: x, y in metres, θ in radians, in the map's own frame.
``pose_covariance`` float64 (n, 3, 3)
    Covariance of each pose (needs ``pose``; symmetric).
``edges`` int64 (m, 2)
    Pairs (from, to) of place indices (the topological graph).
``edge_pose`` float64 (m, 3)
    Pose of ``to`` in the frame of ``from`` (x m, y m, θ rad) (needs ``edges``).
``edge_covariance`` float64 (m, 3, 3)
    Covariance of each ``edge_pose`` (needs ``edge_pose``).
``views`` uint8 (n, h, w)
    The stored views themselves (for figures and re-building; optional).

Per method (:data:`METHOD_ARRAYS`):

``lham``
    ``lham_x1``, ``lham_x2`` uint64 (n, words): the packed dark-spot (M) and bright-spot (W)
    images; ``lham_n1``, ``lham_n2`` int64 (n,): their numbers of ones; ``lham_luminosity``
    float64 (n,); ``lham_shape`` int64 (2,): the binary images' shape
    (:meth:`~cinav.places.view_memory.DualLHAMMemory.to_arrays`).
``hog``, ``dct``, ``pixels``, ``patchnorm``, ``dct-online``
    ``features`` float64 (n, d): the feature vector of each place (for ``dct-online`` the
    on-line EIHA landmarks of 2.5).
``pca``, ``convex``
    ``features`` float64 (n, d), ``labels`` int64 (n,) (the landmark block of each stored
    view), ``pca_mean`` float64 (p,), ``pca_components`` float64 (c, p) and, for
    ``convex``, ``endmembers`` float64 (e, c) (2.4).

Compatibility: a file of another ``format`` or of a ``format_version`` this cinav does not
read is refused with a :class:`~cinav.errors.DatasetError` naming the file and both
versions; the cinav version that wrote it is recorded (``cinav_version``) and reported, not
checked. :meth:`PlaceMap.load` with ``method=`` refuses a map of another method. Every
defect of a file (not a zip, truncated, a missing or ill-shaped member, an object array, a
member larger than :data:`MAX_MAP_BYTES` once inflated) is a ``DatasetError`` naming it.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cinav.errors import DatasetError, InputError

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "MAP_METHODS",
    "MAX_MAP_BYTES",
    "METHOD_ARRAYS",
    "PlaceMap",
]

FORMAT = "cinav-place-map"
FORMAT_VERSION = 1

#: methods a map can be built for (:func:`cinav.places.localiser.build_map`)
MAP_METHODS = ("lham", "hog", "dct", "pixels", "patchnorm", "dct-online", "pca", "convex")

#: the method's own members of the file (besides ``meta`` and ``frame_index``)
METHOD_ARRAYS: dict[str, tuple[str, ...]] = {
    "lham": ("lham_x1", "lham_x2", "lham_n1", "lham_n2", "lham_luminosity", "lham_shape"),
    **{m: ("features",) for m in ("hog", "dct", "pixels", "patchnorm", "dct-online")},
    "pca": ("features", "labels", "pca_mean", "pca_components"),
    "convex": ("features", "labels", "pca_mean", "pca_components", "endmembers"),
}

OPTIONAL_ARRAYS = ("pose", "pose_covariance", "edges", "edge_pose", "edge_covariance", "views")

#: the largest map file, and the largest total of its members once inflated (bytes)
MAX_MAP_BYTES = 2 * 1024**3

_DTYPES = {
    "frame_index": "i",
    "pose": "f",
    "pose_covariance": "f",
    "edges": "i",
    "edge_pose": "f",
    "edge_covariance": "f",
    "views": "u1",
    "lham_x1": "u8",
    "lham_x2": "u8",
    "lham_n1": "i",
    "lham_n2": "i",
    "lham_luminosity": "f",
    "lham_shape": "i",
    "features": "f",
    "labels": "i",
    "pca_mean": "f",
    "pca_components": "f",
    "endmembers": "f",
}


def _cinav_version() -> str:
    from cinav import __version__

    return str(__version__)


@dataclass
class PlaceMap:
    """A map of places for one method: what :meth:`save` writes and :meth:`load` reads.

    Attributes
    ----------
    method : str
        One of :data:`MAP_METHODS`.
    params : dict
        The method's parameters (JSON values); ``size`` is the working ``[width, height]``.
    frame_index : ndarray of int64, shape (n,)
        Map-travel frame of each place.
    arrays : dict of str → ndarray
        The method's members (:data:`METHOD_ARRAYS`).
    pose, pose_covariance, edges, edge_pose, edge_covariance, views : ndarray or None
        The optional members of the module docstring.
    source : str
        What the map was built from.
    cinav_version : str
        The cinav that built it (or wrote the file it was loaded from).
    format_version : int
    """

    method: str
    params: dict[str, Any]
    frame_index: np.ndarray
    arrays: dict[str, np.ndarray]
    pose: np.ndarray | None = None
    pose_covariance: np.ndarray | None = None
    edges: np.ndarray | None = None
    edge_pose: np.ndarray | None = None
    edge_covariance: np.ndarray | None = None
    views: np.ndarray | None = None
    source: str = ""
    cinav_version: str = field(default_factory=_cinav_version)
    format_version: int = FORMAT_VERSION

    def __post_init__(self) -> None:
        # the layout a loaded file has (C order, the format's dtypes), so that a map in
        # memory and the same map read back compute bit for bit alike
        self.frame_index = np.ascontiguousarray(self.frame_index, dtype=np.int64)
        self.arrays = {k: _normalised(k, v) for k, v in self.arrays.items()}
        for k in OPTIONAL_ARRAYS:
            v = getattr(self, k)
            if v is not None:
                setattr(self, k, _normalised(k, v))
        self.validate()

    @property
    def n_places(self) -> int:
        return int(self.frame_index.shape[0])

    def __len__(self) -> int:
        return self.n_places

    # -- checks ----------------------------------------------------------------------------

    def validate(self, where: str = "PlaceMap") -> None:
        """Check that every member has the dtype and shape of the format; else InputError."""
        if self.method not in MAP_METHODS:
            raise InputError(
                f"{where}: method {self.method!r} is not one of {', '.join(MAP_METHODS)}"
            )
        if not isinstance(self.params, dict):
            raise InputError(f"{where}: params must be a JSON object, got {self.params!r}")
        n = self.n_places
        if self.frame_index.ndim != 1:
            raise InputError(f"{where}: frame_index must be (n,), got {self.frame_index.shape}")
        missing = [k for k in METHOD_ARRAYS[self.method] if k not in self.arrays]
        extra = [k for k in self.arrays if k not in METHOD_ARRAYS[self.method]]
        if missing or extra:
            raise InputError(
                f"{where}: a {self.method} map holds {', '.join(METHOD_ARRAYS[self.method])}; "
                f"missing {missing or 'none'}, unexpected {extra or 'none'}"
            )
        members = dict(self.arrays) | {k: getattr(self, k) for k in OPTIONAL_ARRAYS}
        for name, arr in members.items():
            if arr is not None:
                _check_dtype(where, name, arr)
        a = self.arrays
        shapes: list[tuple[str, np.ndarray | None, tuple[int | None, ...]]] = [
            ("pose", self.pose, (n, 3)),
            ("pose_covariance", self.pose_covariance, (n, 3, 3)),
            ("edges", self.edges, (None, 2)),
            ("views", self.views, (n, None, None)),
        ]
        m = None if self.edges is None else self.edges.shape[0]
        shapes += [
            ("edge_pose", self.edge_pose, (m, 3)),
            ("edge_covariance", self.edge_covariance, (m, 3, 3)),
        ]
        if self.method == "lham":
            shapes += [
                ("lham_x1", a["lham_x1"], (n, None)),
                ("lham_x2", a["lham_x2"], (n, a["lham_x1"].shape[-1])),
                ("lham_n1", a["lham_n1"], (n,)),
                ("lham_n2", a["lham_n2"], (n,)),
                ("lham_luminosity", a["lham_luminosity"], (n,)),
                ("lham_shape", a["lham_shape"], (2,)),
            ]
        else:
            shapes.append(("features", a["features"], (n, None)))
        if self.method in ("pca", "convex"):
            p = a["pca_mean"].shape[0] if a["pca_mean"].ndim == 1 else -1
            c = a["pca_components"].shape[0] if a["pca_components"].ndim == 2 else -1
            d = c if self.method == "pca" else None
            shapes += [
                ("labels", a["labels"], (n,)),
                ("pca_mean", a["pca_mean"], (None,)),
                ("pca_components", a["pca_components"], (None, p)),
                ("features", a["features"], (n, d)),
            ]
            if self.method == "convex":
                e = a["endmembers"].shape[0] if a["endmembers"].ndim == 2 else -1
                shapes += [
                    ("endmembers", a["endmembers"], (None, c)),
                    ("features", a["features"], (n, e)),
                ]
        for name, arr, want in shapes:
            if arr is not None and not _shape_ok(arr.shape, want):
                raise InputError(
                    f"{where}: {name} has shape {arr.shape}, expected "
                    f"({', '.join('any' if w is None else str(w) for w in want)})"
                )
        for name, dep in (
            ("pose_covariance", "pose"),
            ("edge_pose", "edges"),
            ("edge_covariance", "edge_pose"),
        ):
            if getattr(self, name) is not None and getattr(self, dep) is None:
                raise InputError(f"{where}: {name} needs {dep}")
        for name, arr in members.items():
            if arr is not None and arr.dtype.kind == "f" and not np.isfinite(arr).all():
                raise InputError(f"{where}: {name} holds NaN or infinite values")
        if (
            self.edges is not None
            and self.edges.size
            and (self.edges.min() < 0 or self.edges.max() >= n)
        ):
            raise InputError(f"{where}: edges name places outside 0..{n - 1}")
        if self.method in ("pca", "convex") and n and a["labels"].min() < 0:
            raise InputError(f"{where}: labels must be ≥ 0")

    # -- files -----------------------------------------------------------------------------

    def meta(self) -> dict[str, Any]:
        """The JSON metadata written as the ``meta`` member."""
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "cinav_version": self.cinav_version,
            "method": self.method,
            "params": self.params,
            "n_places": self.n_places,
            "source": self.source,
            "pose_units": "x m, y m, theta rad",
        }

    def to_bytes(self) -> bytes:
        """The file's content (a zip of ``.npy`` members, see the module docstring)."""
        self.validate()
        try:
            meta = json.dumps(self.meta(), ensure_ascii=False, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise InputError(f"PlaceMap: params are not plain JSON ({exc})") from None
        members: dict[str, np.ndarray] = {
            "meta": np.frombuffer(meta.encode("utf-8"), dtype=np.uint8),
            "frame_index": self.frame_index,
        }
        members |= {k: np.ascontiguousarray(v) for k, v in self.arrays.items()}
        for k in OPTIONAL_ARRAYS:
            v = getattr(self, k)
            if v is not None:
                members[k] = np.ascontiguousarray(v)
        buf = io.BytesIO()
        np.savez_compressed(buf, **members)  # type: ignore[arg-type]
        return buf.getvalue()

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the map to ``path`` atomically (a ``.npz`` file); returns the path."""
        from cinav.io import atomic_write_bytes

        return atomic_write_bytes(path, self.to_bytes())

    @classmethod
    def from_bytes(cls, data: bytes, *, name: str = "map", method: str | None = None) -> PlaceMap:
        """Read a map from the bytes of a file (``name`` names it in errors)."""
        members = _read_members(data, name)
        meta = _read_meta(members, name)
        if method is not None and meta["method"] != method:
            raise DatasetError(
                f"{name}: a map for method {meta['method']!r}, not {method!r}; build one with "
                f"cinav places map --method {method}"
            )
        known = {"meta", "frame_index", *OPTIONAL_ARRAYS, *METHOD_ARRAYS[meta["method"]]}
        unknown = sorted(set(members) - known)
        if unknown:
            raise DatasetError(
                f"{name}: unexpected members {unknown} in a {meta['method']} map "
                f"(format version {FORMAT_VERSION})"
            )
        if "frame_index" not in members:
            raise DatasetError(f"{name}: no frame_index member; expected a cinav place map")
        try:
            out = cls(
                method=meta["method"],
                params=meta["params"],
                frame_index=_as_dtype(members["frame_index"], "frame_index", name),
                arrays={
                    k: _as_dtype(members[k], k, name)
                    for k in METHOD_ARRAYS[meta["method"]]
                    if k in members
                },
                **{k: _as_dtype(members[k], k, name) for k in OPTIONAL_ARRAYS if k in members},
                source=str(meta.get("source", "")),
                cinav_version=str(meta["cinav_version"]),
                format_version=int(meta["format_version"]),
            )
        except InputError as exc:
            raise DatasetError(f"{name}: {str(exc).removeprefix('PlaceMap: ')}") from None
        if out.n_places != meta["n_places"]:
            raise DatasetError(
                f"{name}: meta says {meta['n_places']} places, frame_index holds {out.n_places}"
            )
        return out

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, method: str | None = None) -> PlaceMap:
        """Read a map file; ``method``: refuse a map of another method.

        Raises
        ------
        DatasetError
            Naming the file: see the module docstring.
        """
        from cinav.io.files import read_bytes

        data = read_bytes(path, what="a cinav place map (.npz)", max_bytes=MAX_MAP_BYTES)
        return cls.from_bytes(data, name=str(path), method=method)


def _normalised(name: str, arr: object) -> np.ndarray:
    a = np.asarray(arr)
    want = _DTYPES.get(name)
    if want == "i" and a.dtype.kind in "iub" and a.dtype != np.uint64:
        a = a.astype(np.int64, copy=False)
    elif want == "f" and a.dtype.kind in "fiu":
        a = a.astype(np.float64, copy=False)
    return np.ascontiguousarray(a)


def _shape_ok(shape: tuple[int, ...], want: tuple[int | None, ...]) -> bool:
    if len(shape) != len(want):
        return False
    return all(w is None or s == w for s, w in zip(shape, want, strict=True))


def _check_dtype(where: str, name: str, arr: np.ndarray) -> None:
    want = _DTYPES[name]
    kind = arr.dtype.kind
    ok = {
        "i": kind in "iu" and arr.dtype != np.uint64,
        "f": kind == "f",
        "u1": arr.dtype == np.uint8,
        "u8": arr.dtype == np.uint64,
    }[want]
    if not ok:
        raise InputError(f"{where}: {name} has dtype {arr.dtype}, expected {want}")


def _as_dtype(arr: np.ndarray, name: str, where: str) -> np.ndarray:
    """A member converted to the format's dtype (int64 / float64), after the dtype check."""
    try:
        _check_dtype("PlaceMap", name, arr)
    except InputError as exc:
        raise DatasetError(f"{where}: {str(exc).removeprefix('PlaceMap: ')}") from None
    want = _DTYPES[name]
    if want == "i":
        return arr.astype(np.int64, copy=False)
    if want == "f":
        return arr.astype(np.float64, copy=False)
    return arr


def _read_members(data: bytes, name: str) -> dict[str, np.ndarray]:
    """Every ``.npy`` member of a map file, no pickles, inflated size bounded."""
    expected = "expected a cinav place map (.npz, written by cinav places map)"
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            infos = zf.infolist()
            total = sum(i.file_size for i in infos)
            if total > MAX_MAP_BYTES:
                raise DatasetError(
                    f"{name}: members of {total} bytes once inflated, more than the "
                    f"{MAX_MAP_BYTES} a place map may hold"
                )
            out: dict[str, np.ndarray] = {}
            for info in infos:
                if not info.filename.endswith(".npy") or "/" in info.filename:
                    raise DatasetError(
                        f"{name}: member {info.filename!r} is not an array; {expected}"
                    )
                with zf.open(info) as fh:
                    raw = fh.read(info.file_size + 1)
                if len(raw) != info.file_size:
                    raise DatasetError(f"{name}: member {info.filename!r} has the wrong size")
                arr = np.load(io.BytesIO(raw), allow_pickle=False)
                out[info.filename[:-4]] = arr
            return out
    except DatasetError:
        raise
    except zipfile.BadZipFile as exc:
        raise DatasetError(
            f"{name}: not a zip of arrays, or truncated ({exc}); {expected}"
        ) from None
    except (
        ValueError,
        OSError,
        EOFError,
        KeyError,
        NotImplementedError,
        RuntimeError,
        zlib.error,
    ) as exc:
        raise DatasetError(f"{name}: a damaged member ({exc}); {expected}") from None
    except zipfile.LargeZipFile as exc:  # pragma: no cover - zip64 is allowed by default
        raise DatasetError(f"{name}: {exc}; {expected}") from None


def _read_meta(members: dict[str, np.ndarray], name: str) -> dict[str, Any]:
    raw = members.get("meta")
    if raw is None or raw.dtype != np.uint8 or raw.ndim != 1:
        raise DatasetError(f"{name}: no meta member; expected a cinav place map")
    try:
        meta = json.loads(raw.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise DatasetError(f"{name}: meta is not UTF-8 JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        fmt = meta.get("format") if isinstance(meta, dict) else None
        raise DatasetError(f"{name}: format {fmt!r}, expected {FORMAT!r}")
    version = meta.get("format_version")
    if version != FORMAT_VERSION:
        raise DatasetError(
            f"{name}: {FORMAT} format version {version!r} (written by cinav "
            f"{meta.get('cinav_version', '?')}); this cinav ({_cinav_version()}) reads "
            f"version {FORMAT_VERSION}; rebuild the map with cinav places map"
        )
    for key, kind in (
        ("method", str),
        ("params", dict),
        ("n_places", int),
        ("cinav_version", str),
    ):
        if not isinstance(meta.get(key), kind) or isinstance(meta.get(key), bool):
            raise DatasetError(f"{name}: meta {key!r} missing or not a {kind.__name__}")
    if meta["method"] not in MAP_METHODS:
        raise DatasetError(
            f"{name}: method {meta['method']!r} is not one of {', '.join(MAP_METHODS)}"
        )
    return meta
