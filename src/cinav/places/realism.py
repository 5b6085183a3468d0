"""The realism check of simulated walks: the same simple baselines as on real traversals.

Travel 1 of a walk is the map, travels 2… are the queries. Places are landmarks every
``spacing_m`` metres along the map travel's true path; every frame's ground truth is the
nearest landmark by its true position (thesis section 2.4's ground truth, with exact poses).
The same baselines run on GardensPoint (:func:`gardens_point_reference`) give the yardstick:
a simulated walk should be neither trivial nor hopeless, and recognition should fall with
the lighting change between travels as it does from day to night.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cinav.places.baselines import (
    landmarks_along,
    nearest_landmark,
    prepare_frames,
    run_baselines,
)

__all__ = ["WalkCheck", "check_simulated_walk", "gardens_point_reference"]


@dataclass
class WalkCheck:
    """Baseline recognition rates on one walk (or a real set of traversals)."""

    name: str
    n_places: int
    rates: dict[str, dict[str, float]]  # baseline → query → rate
    brightness_change: dict[str, float] = field(default_factory=dict)  # query → |Δ mean|
    frames_per_travel: list[int] = field(default_factory=list)

    def mean_rate(self, baseline: str) -> float:
        return float(np.mean(list(self.rates[baseline].values())))

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "places": self.n_places,
            "rates": self.rates,
            "mean_rates": {b: self.mean_rate(b) for b in self.rates},
            "brightness_change_vs_map": self.brightness_change,
            "frames_per_travel": self.frames_per_travel,
        }


def check_simulated_walk(
    walk: int,
    *,
    seed: int = 0,
    travels: int = 6,
    step: int = 1,
    spacing_m: float = 2.0,
) -> WalkCheck:
    """Render a simulated walk and run the baselines (travel 1 = map, the rest = queries).

    Parameters
    ----------
    walk : int
        1..5 (thesis D.3).
    seed : int
    travels : int
        2..6.
    step : int
        Use every ``step``-th frame (1 = all; 5–6 cm apart).
    spacing_m : float
        Distance between landmarks along the map travel.
    """
    from cinav.simulate.optical_walk import simulate_travel

    sims = [simulate_travel(walk, t, seed) for t in range(1, travels + 1)]
    frames = [prepare_frames(s.frames[i] for i in range(0, len(s), step)) for s in sims]
    positions = [s.world_poses[::step, :2] for s in sims]
    marks = positions[0][landmarks_along(positions[0], spacing_m)]
    labels = [nearest_landmark(p, marks) for p in positions]
    names = [f"{t:02d}" for t in range(1, travels + 1)]
    queries = {names[t]: (frames[t], labels[t]) for t in range(1, travels)}
    result = run_baselines(frames[0], labels[0], queries)
    base = float(frames[0].mean())
    return WalkCheck(
        name=f"walk {walk:02d}",
        n_places=len(marks),
        rates=result.rates,
        brightness_change={
            n: abs(float(f.mean()) - base) for n, f in zip(names[1:], frames[1:], strict=True)
        },
        frames_per_travel=[len(f) for f in frames],
    )


def gardens_point_reference(
    root: Path,
    *,
    map_name: str = "day_left",
    queries: Sequence[str] = ("day_right", "night_right"),
    frames_per_place: int = 10,
) -> WalkCheck:
    """The baselines on GardensPoint: frame-aligned, places of ``frames_per_place`` frames."""
    from cinav.datasets.image_sequence import read_traversals

    trav = read_traversals(Path(root))
    frames = {n: prepare_frames(trav[n]) for n in (map_name, *queries)}
    labels = np.arange(trav.n_frames) // frames_per_place
    result = run_baselines(frames[map_name], labels, {q: (frames[q], labels) for q in queries})
    base = float(frames[map_name].mean())
    return WalkCheck(
        name=f"GardensPoint ({map_name} as map)",
        n_places=int(labels.max() + 1),
        rates=result.rates,
        brightness_change={q: abs(float(frames[q].mean()) - base) for q in queries},
        frames_per_travel=[trav.n_frames] * (1 + len(queries)),
    )
