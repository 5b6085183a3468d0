"""Where the optional real data lives: an explicit data root, passed down from the caller.

The real sequences (GardensPoint walking, 7-Scenes) are never copied into the repository.
Library code takes the root as an argument (``data_dir``) and never reads the environment;
only the command line and the benchmarks resolve the default, :func:`default_data_dir`
(``$CINAV_SHARED_DATA``, else ``../shared/data`` beside the working directory, as the
project's CI lays it out).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["data_path", "default_data_dir", "shared_data"]


def default_data_dir() -> Path | None:
    """The default data root: ``$CINAV_SHARED_DATA`` if set, else ``../shared/data``.

    ``../shared/data`` is taken relative to the working directory. Returns None when the
    folder does not exist (the real-data rows are then left out).
    """
    env = os.environ.get("CINAV_SHARED_DATA")
    root = Path(env) if env else Path.cwd().parent / "shared" / "data"
    return root if root.is_dir() else None


def data_path(data_dir: str | os.PathLike[str] | None, *parts: str) -> Path | None:
    """The path ``<data_dir>/<parts...>`` if ``data_dir`` is given and the path exists."""
    if data_dir is None:
        return None
    path = Path(data_dir).joinpath(*parts)
    return path if path.exists() else None


def shared_data(*parts: str) -> Path | None:
    """``data_path(default_data_dir(), *parts)``; for scripts only (library code passes a root)."""
    return data_path(default_data_dir(), *parts)
