"""Write a whole dataset folder atomically: the target is either absent/old or complete.

The dataset writers (:func:`cinav.datasets.write_travel`) fill a hidden temporary folder beside
the target and rename it into place only once every file is written and fsynced, so a crash, an
exception from a frame generator or Ctrl-C never leaves a half-written dataset behind. The
temporary folder lives beside the target (not in ``/tmp``) because a rename is only atomic
within one file system.
"""

from __future__ import annotations

import builtins
import os
import secrets
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from cinav.errors import DatasetError
from cinav.io.atomic import _fsync_dir

__all__ = ["atomic_folder", "write_file_synced"]


@contextmanager
def atomic_folder(
    target: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    replaceable: Callable[[Path], bool] | None = None,
) -> Iterator[Path]:
    """Yield an empty temporary folder that becomes ``target`` when the block ends cleanly.

    Parameters
    ----------
    target : str or path-like
        The folder to create. Missing parent folders are created.
    overwrite : bool, default False
        Replace an existing ``target``. Without it an existing target is an error, checked
        before the block runs (so no work is wasted) and again before the rename.
    replaceable : callable, optional
        ``replaceable(target) -> bool`` says whether an existing, non-empty folder may be
        replaced (e.g. "it holds a ``posiciones.txt``"), so that ``overwrite=True`` with a
        mistyped path cannot delete an unrelated folder. An empty folder is always replaceable.
        Default: any folder is.

    Yields
    ------
    pathlib.Path
        The temporary folder ``<parent>/.<name>.<random>.tmp``; write every file into it.

    Raises
    ------
    DatasetError
        If ``target`` exists and ``overwrite`` is False, if it exists and is not a folder, if it
        is a non-empty folder that ``replaceable`` refuses, or if the parent folder cannot be
        created.

    Notes
    -----
    If the block raises (anything, KeyboardInterrupt included) the temporary folder is removed
    and the exception propagates; ``target`` is untouched. On success the temporary folder is
    fsynced and renamed to ``target``. When replacing, the old folder is first renamed aside to
    ``.<name>.<random>.old`` and deleted after the new one is in place; a crash between those
    two renames leaves the old travel complete under that hidden name, never a partial one.
    """
    target = Path(target)
    _check_target(target, overwrite, replaceable)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DatasetError(
            f"{target.parent}: cannot create the folder ({exc.strerror or exc})"
        ) from exc
    tmp = _make_sibling_dir(target, "tmp")
    try:
        yield tmp
        _fsync_dir(tmp)
        _check_target(target, overwrite, replaceable)
        if target.exists():
            old = _sibling_name(target, "old")
            os.rename(target, old)
            try:
                os.rename(tmp, target)
            except BaseException:
                os.rename(old, target)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _fsync_dir(target.parent)


def write_file_synced(path: Path, data: bytes) -> None:
    """Create ``path`` (it must not exist), write ``data``, flush and fsync it."""
    with builtins.open(path, "xb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def _check_target(target: Path, overwrite: bool, replaceable: Callable[[Path], bool] | None):
    try:
        _check_existing_target(target, overwrite, replaceable)
    except OSError as exc:  # a name too long, a symlink loop, no permission
        raise DatasetError(f"{target}: not a usable folder ({exc.strerror or exc})") from None


def _check_existing_target(
    target: Path, overwrite: bool, replaceable: Callable[[Path], bool] | None
) -> None:
    if not (target.exists() or target.is_symlink()):
        return
    if not overwrite:
        raise DatasetError(f"{target}: already exists; pass overwrite=True to replace it")
    if target.is_symlink() or not target.is_dir():
        raise DatasetError(f"{target}: exists and is not a folder; refusing to replace it")
    empty = next(target.iterdir(), None) is None
    if not empty and replaceable is not None and not replaceable(target):
        raise DatasetError(
            f"{target}: exists and does not look like a dataset of this format; "
            "refusing to replace it even with overwrite=True"
        )


def _sibling_name(target: Path, suffix: str) -> Path:
    return target.parent / f".{target.name}.{secrets.token_hex(4)}.{suffix}"


def _make_sibling_dir(target: Path, suffix: str) -> Path:
    for _ in range(100):
        candidate = _sibling_name(target, suffix)
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        except OSError as exc:
            raise DatasetError(
                f"{target.parent}: cannot create a temporary folder ({exc.strerror or exc})"
            ) from exc
        return candidate
    raise DatasetError(f"{target.parent}: could not create a temporary folder for {target.name}")
