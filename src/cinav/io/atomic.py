"""Atomic file writes: a result file is either the old one or the complete new one.

Every writer serialises first (in memory), then writes a temporary file in the target's own
folder, flushes and fsyncs it, and renames it over the target with :func:`os.replace`, which
is atomic on POSIX and Windows when both paths are on the same file system; that is why the
temporary file lives beside the target rather than in ``/tmp``.
"""

from __future__ import annotations

import json
import math
import os
import secrets
from pathlib import Path
from typing import Any

import numpy as np

from cinav.errors import DatasetError

__all__ = [
    "WriteError",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "to_jsonable",
]


class WriteError(DatasetError, OSError):
    """An output file could not be written (its folder is missing or read-only, it is a
    folder, the disk is full): a :class:`~cinav.errors.CinavError` naming the file, and an
    :class:`OSError` for callers that catch those."""


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The target file. Its folder must exist; an existing file is replaced.
    data : bytes
        The complete new content.

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Notes
    -----
    The data go to a temporary file ``.<name>.<random>.tmp`` in the same folder, which is
    fsynced and then renamed over ``path``. If anything fails before the rename, the
    temporary file is removed and ``path`` is left as it was.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> atomic_write_bytes(d / "a.bin", b"\\x00\\x01").read_bytes()
    b'\\x00\\x01'
    """
    target = Path(path)
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise TypeError(f"atomic_write_bytes: data must be bytes, got {type(data).__name__}")
    try:
        fd, tmp_name = _open_temporary(target)
    except OSError as exc:  # a missing or read-only folder, a name too long
        raise WriteError(f"{target}: cannot write ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp_name, target)
    except BaseException as exc:
        # Also on KeyboardInterrupt: never leave the temporary file behind.
        try:
            os.unlink(tmp_name)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError):  # the target is a folder, the disk is full
            raise WriteError(f"{target}: cannot write ({exc.strerror or exc})") from None
        raise
    _fsync_dir(target.parent)
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str, *, encoding: str = "utf-8") -> Path:
    """Write the string ``text`` to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The target file. Its folder must exist; an existing file is replaced.
    text : str
        The complete new content.
    encoding : str, default "utf-8"

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> atomic_write_text(d / "a.md", "# hi\\n").read_text()
    '# hi\\n'
    """
    if not isinstance(text, str):
        raise TypeError(f"atomic_write_text: text must be str, got {type(text).__name__}")
    return atomic_write_bytes(path, text.encode(encoding))


def atomic_write_json(
    path: str | os.PathLike[str], obj: Any, *, indent: int = 2, sort_keys: bool = True
) -> Path:
    """Serialise ``obj`` as JSON and write it to ``path`` atomically.

    Parameters
    ----------
    path : str or path-like
        The target file. Its folder must exist; an existing file is replaced.
    obj : object
        Anything :func:`json.dumps` takes, plus numpy scalars and arrays, sets and
        :class:`pathlib.Path` objects.
    indent : int, default 2
    sort_keys : bool, default True

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    TypeError
        If ``obj`` holds something that cannot be serialised. Nothing is written then: the
        whole document is serialised before the file is opened.

    Notes
    -----
    The file is strict JSON (RFC 8259): a non-finite float (NaN, ±inf: "no value", e.g. the
    mean time to goal of a run where no episode reached it) is written as ``null``, since the
    bare ``NaN``/``Infinity`` that :mod:`json` writes by default are refused by most readers.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> p = atomic_write_json(d / "r.json", {"x": np.float32(0.5), "v": np.arange(2)})
    >>> print(p.read_text(), end="")
    {
      "v": [
        0,
        1
      ],
      "x": 0.5
    }
    """
    text = json.dumps(
        _finite_or_null(obj), indent=indent, sort_keys=sort_keys, default=_json_default,
        allow_nan=False,
    )  # fmt: skip
    return atomic_write_text(path, text + "\n")


def _finite_or_null(obj: Any) -> Any:
    """``obj`` with every non-finite float (Python, numpy scalar or array item) as None."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_null(v) for v in obj]
    if isinstance(obj, np.floating):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.ndarray) and obj.dtype.kind in "fc":
        return _finite_or_null(obj.tolist())
    if isinstance(obj, np.ndarray) and obj.dtype == object:
        return [_finite_or_null(v) for v in obj.tolist()]
    return obj


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars and arrays (recursively) to plain Python for JSON.

    Parameters
    ----------
    obj : object
        A value possibly holding numpy types inside dicts, lists or tuples.

    Returns
    -------
    object
        The same structure with numpy values replaced by ``int``, ``float``, ``bool``,
        ``str`` or (nested) lists; tuples and sets become lists, paths become strings.
        Anything else is returned unchanged.

    Examples
    --------
    >>> import numpy as np
    >>> to_jsonable({"a": np.int64(3), "b": (np.float64(1.5), np.array([True]))})
    {'a': 3, 'b': [1.5, [True]]}
    """
    if isinstance(obj, dict):
        return {_json_key(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, (set, frozenset)):
        return [to_jsonable(v) for v in sorted(obj, key=repr)]
    try:
        return _json_default(obj)
    except TypeError:
        return obj


def _json_key(key: Any) -> Any:
    if isinstance(key, np.generic):
        return key.item()
    return key


def _json_default(obj: Any) -> Any:
    """The ``default=`` hook of :func:`json.dumps`: numpy and a few stdlib types."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        value = obj.item()
        # np.float16/32 → float; complex and datetime have no JSON form.
        if isinstance(value, (bool, int, float, str)) or value is None:
            return value
        raise TypeError(
            f"numpy value {obj!r} of type {type(obj).__name__} is not JSON serialisable"
        )
    if isinstance(obj, (set, frozenset)):
        return sorted(obj, key=repr)
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"object of type {type(obj).__name__} is not JSON serialisable")


def _open_temporary(target: Path) -> tuple[int, str]:
    """Create ``.<name>.<random>.tmp`` beside ``target``, exclusively.

    Unlike :func:`tempfile.mkstemp` (mode 0600) the file is created with mode 0666 filtered
    by the umask, so the renamed result has the permissions of any normally written file.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        name = str(target.parent / f".{target.name}.{secrets.token_hex(4)}.tmp")
        try:
            return os.open(name, flags, 0o666), name
        except FileExistsError:
            continue
    raise FileExistsError(f"could not create a temporary file beside {target}")


def _fsync_dir(folder: Path) -> None:
    """Persist the rename itself (POSIX); silently skipped where folders cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
