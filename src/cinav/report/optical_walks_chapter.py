"""``cinav reproduce`` chapter: the simulated optical walks (thesis appendix D), checked.

The thesis's recorded walks are not available; :mod:`cinav.simulate` renders the five walks
of D.3. This chapter runs the realism check (:mod:`cinav.places.realism`) on every walk —
travel 1 as the map, the others as queries, raw pixels + 1-NN, PCA + 3-NN and DCT + 1-NN —
beside the same baselines on the real GardensPoint traversals when the data root holds
them. The thesis's own recognition rates on its walks (table 2.7: DCT features and
on-line EIHA landmarks, a different method) are shown for scale.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cinav.datasets.shared import data_path
from cinav.places.baselines import BASELINES
from cinav.places.realism import WalkCheck, check_simulated_walk, gardens_point_reference
from cinav.report.chapter import ChapterResult
from cinav.report.markdown import table

__all__ = ["run_optical_walks_chapter"]

#: thesis table 2.7, walks (paths) 1–5, travels (W) 2–6: DCT + on-line EIHA landmarks
THESIS_TABLE_2_7 = {
    1: [0.75, 0.76, 0.60, 0.69, 0.64],
    2: [0.68, 0.74, 0.76, 0.59, 0.67],
    3: [0.66, 0.48, 0.76, 0.71, 0.65],
    4: [0.49, 0.39, 0.76, 0.41, 0.67],
    5: [0.72, 0.69, 0.77, 0.63, 0.57],
}
LIGHTING = {1: "constant", 2: "constant", 3: "constant", 4: "changing", 5: "changing"}


def _row(check: WalkCheck, walk: int | None) -> dict[str, Any]:
    row: dict[str, Any] = {"walk": check.name, "places": check.n_places}
    row["lighting"] = LIGHTING[walk] if walk else "day → day, day → night"
    for name, _, _ in BASELINES:
        rates = list(check.rates[name].values())
        row[f"{name} mean"] = float(np.mean(rates))
        row[f"{name} min"] = float(np.min(rates))
    row["max brightness change"] = max(check.brightness_change.values())
    if walk:
        t = THESIS_TABLE_2_7[walk]
        row["thesis 2.7"] = f"{np.mean(t):.2f} ({min(t):.2f}–{max(t):.2f})"
    return row


def run_optical_walks_chapter(
    *, seed: int = 0, quick: bool = False, data_dir: Path | None = None
) -> ChapterResult:
    """Simulate the five walks and run the baseline check; see the module docstring.

    ``quick``: walks 1 and 4 only, 3 travels, every 4th frame. ``data_dir``: root of the
    optional real data; the GardensPoint reference runs when it holds
    ``places/gardens_point_walking/day_left``.
    """
    walks = (1, 4) if quick else (1, 2, 3, 4, 5)
    travels, step = (3, 4) if quick else (6, 1)
    checks = {w: check_simulated_walk(w, seed=seed, travels=travels, step=step) for w in walks}
    results: dict[str, Any] = {f"walk_{w:02d}": c.as_dict() for w, c in checks.items()}
    rows = [_row(c, w) for w, c in checks.items()]
    gp = data_path(data_dir, "places", "gardens_point_walking")
    if gp is not None and (gp / "day_left").is_dir():
        ref = gardens_point_reference(gp)
        results["gardens_point"] = ref.as_dict()
        rows.append(_row(ref, None))
    else:
        where = f"under {data_dir}" if data_dir is not None else "(no data folder given)"
        results["gardens_point"] = {"skipped": f"GardensPoint not found {where}"}
    cols = [("walk", "data"), ("lighting", "lighting"), ("places", "places")]
    for name, _, _ in BASELINES:
        cols += [(f"{name} mean", f"{name} (mean)"), (f"{name} min", "min")]
    cols += [("max brightness change", "max Δ brightness"), ("thesis 2.7", "thesis table 2.7")]
    per_travel = []
    labelled = [(f"{w:02d}", c) for w, c in checks.items()]
    if "skipped" not in results["gardens_point"]:
        labelled.append(("GardensPoint", ref))
    for label, c in labelled:
        for q in c.brightness_change:
            r = {"walk": label, "travel": q, "brightness change": c.brightness_change[q]}
            r |= {name: c.rates[name][q] for name, _, _ in BASELINES}
            per_travel.append(r)
    frames_used = f"every {step}th frame" if step > 1 else "all frames"
    summary = "\n".join(
        [
            "## Simulated optical walks (thesis appendix D): realism check",
            "",
            f"Travel 1 is the map, travels 2–{travels} the queries ({frames_used}); places "
            "are landmarks every 2 m along the map travel, ground truth the nearest one by "
            "true pose. GardensPoint: day_left as map, places of 10 frames. Chance is "
            "about 1/places. Thesis table 2.7 (its own walks, DCT + on-line EIHA landmarks, a "
            "different method) is shown for scale.",
            "",
            table(rows, cols),
            "",
            "Per query (Δ brightness: absolute change of the mean grey level from the map; "
            "recognition falls as it grows):",
            "",
            table(
                per_travel,
                [("walk", "walk"), ("travel", "query"), ("brightness change", "Δ brightness")]
                + [(name, name) for name, _, _ in BASELINES],
            ),
            "",
        ]
    )
    return ChapterResult(
        name="optical-walks",
        title="Simulated optical walks (appendix D)",
        results=results,
        summary_md=summary,
        config={"seed": seed, "quick": quick, "walks": list(walks), "travels": travels,
                "step": step, "landmark_spacing_m": 2.0},
        data_note=(
            "cinav's renders of the five D.3 walks checked with simple baselines, not the "
            "thesis's recorded walks; table 2.7's rates come from another method"
        ),
    )  # fmt: skip
