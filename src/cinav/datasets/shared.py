"""Where the optional real data lives: ``$CINAV_SHARED_DATA`` or ``../shared/data``.

The real sequences (GardensPoint walking, 7-Scenes) are never copied into the repository;
a checkout finds them beside itself, as the project's CI lays them out.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["shared_data"]


def shared_data(*parts: str) -> Path | None:
    """The path ``<shared data>/<parts...>`` if it exists, else None.

    Looked up in ``$CINAV_SHARED_DATA`` when set; otherwise in ``../shared/data`` relative
    to the working directory and to the repository holding this package.
    """
    env = os.environ.get("CINAV_SHARED_DATA")
    if env:
        roots = [Path(env)]
    else:
        repo = Path(__file__).resolve().parents[3]
        roots = [Path.cwd().parent / "shared" / "data", repo.parent / "shared" / "data"]
    for root in roots:
        path = root.joinpath(*parts)
        if path.exists():
            return path
    return None
