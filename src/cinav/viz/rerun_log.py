"""rerun recordings of an egomotion run: each frame's cloud and the estimated trajectory.

Behind the ``viz`` extra (``pip install cinav[viz]``, rerun-sdk); imported only by
``cinav egomotion run --save-rrd FILE``. Open the file with ``rerun FILE``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from cinav.errors import ConfigError
from cinav.geometry import mm_to_m, relative_to_first

__all__ = ["EgomotionRecording"]


def _rerun():
    try:
        import rerun as rr
    except ImportError:
        raise ConfigError("--save-rrd needs rerun-sdk: pip install 'cinav[viz]'") from None
    return rr


class EgomotionRecording:
    """Record clouds as they stream past (:meth:`tee`) and the trajectories at the end.

    The recording is written to a temporary file beside ``path`` and renamed by
    :meth:`close`, so an interrupted run leaves no half-written ``.rrd``.
    """

    def __init__(
        self, path: str | os.PathLike[str], *, name: str = "cinav", max_points: int = 20000
    ):
        rr = _rerun()
        self.path = Path(path)
        self._tmp = self.path.with_name(f".{self.path.name}.tmp")
        self._rec = rr.RecordingStream(application_id=name)
        self._rec.save(str(self._tmp))
        self._rr = rr
        self._max = max_points
        self._rng = np.random.default_rng(0)

    def tee(self, clouds: Iterable[np.ndarray]) -> Iterator[np.ndarray]:
        """Yield the clouds unchanged, logging each (mm → m, subsampled) as ``frame/cloud``."""
        for i, c in enumerate(clouds):
            p = np.asarray(c, dtype=np.float64)
            if len(p) > self._max:
                p = p[self._rng.choice(len(p), self._max, replace=False)]
            self._rec.set_time("frame", sequence=i)
            self._rec.log("frame/cloud", self._rr.Points3D(mm_to_m(p), radii=0.01))
            yield c

    def trajectory(self, estimate: np.ndarray, reference: np.ndarray | None = None) -> None:
        """Log the estimated (and reference) positions as line strips (metres)."""
        rr = self._rr
        self._rec.log("world/estimate", rr.LineStrips3D([estimate[:, :3, 3]]), static=True)
        if reference is not None and np.isfinite(reference).all():
            ref = relative_to_first(reference)
            self._rec.log("world/reference", rr.LineStrips3D([ref[:, :3, 3]]), static=True)

    def close(self) -> Path:
        self._rec.flush()
        self._rec.disconnect()
        self._tmp.replace(self.path)
        return self.path
