"""Tables 2.7/2.8 by recognition feature, and why the voting filter adds little here (issue 17).

On the simulated optical walks (seeded), the on-line EIHA picks the landmarks of travel 1 on the
thesis's 10×10 DCT features (2.5), and every frame of every travel is recognised as its
nearest landmark, in the DCT's space (the thesis) and in the space of the illumination-robust
features its conclusions ask for (HOG, patch normalisation; the same landmark frames:
:class:`cinav.places.protocol_online.OnlineProtocolConfig` ``recognition_feature``). Beside
each raw rate (table 2.7) the rate after the voting filter (table 2.8), and the layout of the
DCT's errors in time (:func:`cinav.places.filters.error_structure`): a vote over three frames
can only repair *isolated* errors, and the thesis's filter adds 3–8 points per travel.

    python benchmarks/voting_filter.py [--quick] [--json PATH] [--seed N]

``--quick``: walk 4 (changing light), two travels of 200 frames.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from _common import print_table, standard_main
from cinav.datasets.optical_walk import read_walk
from cinav.places.filters import error_structure
from cinav.places.protocol_online import (
    THESIS_TABLE_2_7,
    THESIS_TABLE_2_8,
    OnlineProtocolConfig,
    run_online_protocol,
)
from cinav.simulate.optical_walk import simulate_walk

#: recognition features run on the DCT's landmarks (None: the DCT itself, the thesis)
FEATURES: tuple[str | None, ...] = (None, "hog", "patchnorm")


def run(quick: bool, seed: int) -> dict[str, Any]:
    walks = (4,) if quick else (1, 2, 3, 4, 5)
    travels, max_frames = (2, 200) if quick else (6, None)
    t0 = time.perf_counter()
    rows, structure = [], []
    with tempfile.TemporaryDirectory(prefix="cinav-vote-") as tmp:
        for w in walks:
            folder = Path(tmp) / f"walk{w:02d}"
            simulate_walk(w, folder, travels=travels, seed=seed, max_frames=max_frames)
            walk = read_walk(folder)
            for feat in FEATURES:
                res = run_online_protocol(
                    walk, OnlineProtocolConfig(recognition_feature=feat), path=w
                )
                rows.append(
                    {
                        "walk": w,
                        "feature": feat or "dct",
                        "landmarks": res.n_landmarks,
                        "raw": res.raw_rates,
                        "vote": res.filtered_rates,
                        "mean_raw": float(np.mean(res.raw_rates)),
                        "mean_vote": float(np.mean(res.filtered_rates)),
                    }
                )
                if feat is None:
                    for t, (rec, gt) in enumerate(
                        zip(res.recognitions, res.ground_truth, strict=True)
                    ):
                        e = error_structure(rec, gt)
                        e |= {"walk": w, "travel": t + 1}
                        e["vote_gain"] = res.filtered_rates[t] - res.raw_rates[t]
                        structure.append(e)
            rows.append(
                {
                    "walk": w,
                    "feature": "thesis (DCT)",
                    "landmarks": None,
                    "raw": list(THESIS_TABLE_2_7.get(w, ())),
                    "vote": list(THESIS_TABLE_2_8.get(w, ())),
                    "mean_raw": float(np.mean(THESIS_TABLE_2_7[w])),
                    "mean_vote": float(np.mean(THESIS_TABLE_2_8[w])),
                }
            )
    print_table(
        "Tables 2.7 → 2.8 by recognition feature (same DCT/EIHA landmarks): rate per travel",
        ["walk", "feature", "landmarks", "raw (2.7)", "vote (2.8)", "mean raw", "mean vote"],
        [
            [
                r["walk"],
                r["feature"],
                "" if r["landmarks"] is None else r["landmarks"],
                " ".join(f"{v:.2f}" for v in r["raw"]),
                " ".join(f"{v:.2f}" for v in r["vote"]),
                f"{r['mean_raw']:.3f}",
                f"{r['mean_vote']:.3f}",
            ]
            for r in rows
        ],
    )
    print_table(
        "DCT errors in time (what a 3-vote can repair)",
        [
            "walk",
            "travel",
            "correct",
            "wrong",
            "mean run",
            "max run",
            "isolated",
            "off by one",
            "vote gain",
        ],
        [
            [
                e["walk"],
                e["travel"],
                f"{e['correct']:.3f}",
                e["wrong_frames"],
                f"{e['mean_wrong_run']:.1f}",
                e["max_wrong_run"],
                f"{e['isolated']:.3f}",
                f"{e['off_by_one']:.2f}",
                f"{e['vote_gain']:+.3f}",
            ]
            for e in structure
        ],
        notes=[
            "isolated: frames wrong whose two previous frames named their true landmark "
            "(the most a majority of three can repair); off by one: wrong frames recognised "
            "as a neighbouring landmark (never rejected by the ≤ 2 jump rule)"
        ],
    )
    seconds = time.perf_counter() - t0
    print(f"{seconds:.0f} s")
    return {
        "benchmark": "voting_filter",
        "seed": seed,
        "quick": quick,
        "walks": list(walks),
        "rows": rows,
        "error_structure": structure,
        "seconds": seconds,
    }


if __name__ == "__main__":
    sys.exit(standard_main(__doc__, run))
