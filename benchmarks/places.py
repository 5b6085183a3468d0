"""Benchmark of the place-recognition methods of chapter 2.

1. Speed: views/s of dual-LHAM recognition (binarisation + recall of a query against a
   100-view map of 628×242 simulated images), strict and tolerant recall; goal ≥ 500 views/s.
2. If ``shared/data/places/gardens_point_walking`` exists: recall@1 within ±2 frames on
   day_left→day_right and day_right→night_right for every entry of :data:`METHODS`.

Add a method by appending ``(name, fn)`` to :data:`METHODS`, where
``fn(reference_frames, query_frames) -> ndarray`` of matched reference indices (< 0: none).

    python benchmarks/places.py [--quick] [--json PATH] [--seed N]
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable, Sequence

import numpy as np

from _common import load_note, machine_info, make_parser, print_machine, print_table, write_json
from cinav.datasets.shared import shared_data
from cinav.places.evaluate import METHODS as PLACE_METHODS
from cinav.places.protocol_lham import match_traversals
from cinav.places.view_memory import DualLHAMMemory

MatchFn = Callable[[Sequence[np.ndarray], Sequence[np.ndarray]], np.ndarray]

#: (name, matcher) rows of the GardensPoint table; other engineers append theirs
METHODS: list[tuple[str, MatchFn]] = [
    ("dual LHAM strict (xor)", functools.partial(match_traversals, method="xor", tolerance=0.0)),
    ("dual LHAM tol 0.5 (xor)", functools.partial(match_traversals, method="xor", tolerance=0.5)),
    ("dual LHAM least violation", functools.partial(match_traversals, method="rank")),
    ("convex coordinates (PCA-50, EIHA α=3) 1-NN", PLACE_METHODS["convex"]),
    ("PCA-50 1-NN (2.4 baseline)", PLACE_METHODS["pca"]),
    ("DCT 10×10, on-line EIHA landmarks (2.5)", PLACE_METHODS["dct-online"]),
    ("DCT 10×10 nearest frame", PLACE_METHODS["dct"]),
    ("raw pixels nearest frame (peer)", PLACE_METHODS["pixels"]),
    ("patch-normalised nearest frame", PLACE_METHODS["patchnorm"]),
    ("HOG nearest frame", PLACE_METHODS["hog"]),
    ("DCT + sequence filter", functools.partial(PLACE_METHODS["dct"], filter="sequence")),
    ("HOG + sequence filter (best)", functools.partial(PLACE_METHODS["hog"], filter="sequence")),
]

PAIRS = (("day_left", "day_right"), ("day_right", "night_right"))
GOAL_VIEWS_PER_S = 500.0


def recall_at_1(pred: np.ndarray, window: int = 2) -> float:
    """Fraction of query frames i matched to a reference frame j with |i − j| ≤ window."""
    pred = np.asarray(pred)
    i = np.arange(len(pred))
    return float(np.mean((pred >= 0) & (np.abs(pred - i) <= window)))


def speed(seed: int, quick: bool) -> list[dict]:
    from cinav.simulate.optical_walk import simulate_travel

    n_map, n_query = 100, 50 if quick else 200
    t0 = time.perf_counter()
    ref = simulate_travel(1, travel=1, seed=seed, max_frames=2 * n_map)
    qry = simulate_travel(1, travel=2, seed=seed, max_frames=n_query)
    map_frames = [ref.frames[i] for i in range(0, 2 * n_map, 2)]
    queries = [qry.frames[i] for i in range(n_query)]
    dt = time.perf_counter() - t0
    print(f"simulated {len(map_frames)} map + {len(queries)} query frames in {dt:.1f} s")
    rows = []
    for name, kw in (("strict", {"tolerance": 0.0}), ("tolerant 0.5", {"tolerance": 0.5})):
        for gate in (30.0, None):
            mem = DualLHAMMemory(luminosity_tolerance=gate, **kw).fit(map_frames)
            mem.recognise(queries[0])  # warm-up
            times = []
            for _ in range(1 if quick else 3):
                t = time.perf_counter()
                hits = sum(int(mem.recognise(q).sum()) for q in queries)
                times.append(time.perf_counter() - t)
            enc = [mem.encode(q) for q in queries]
            t = time.perf_counter()
            for e in enc:
                mem.recognise(e)
            recall_only = len(enc) / (time.perf_counter() - t)
            vps = len(queries) / min(times)
            rows.append(
                {
                    "recall": name,
                    "luminosity_gate": gate,
                    "map_views": len(mem),
                    "views_per_s": vps,
                    "recall_only_views_per_s": recall_only,
                    "mean_hits": hits / len(queries),
                    "goal": GOAL_VIEWS_PER_S,
                    "status": "PASS" if vps >= GOAL_VIEWS_PER_S else "MISS",
                }
            )
    print_table(
        "dual-LHAM recognition, 100-view map, 628×242 views (binarise + recall)",
        ["recall", "gate", "views/s", "recall only", "hits/view", "goal ≥ 500"],
        [
            [
                r["recall"],
                r["luminosity_gate"],
                f"{r['views_per_s']:.0f}",
                f"{r['recall_only_views_per_s']:.0f}",
                f"{r['mean_hits']:.2f}",
                r["status"],
            ]
            for r in rows
        ],
    )
    return rows


def gardens_point() -> list[dict] | None:
    folder = shared_data("places", "gardens_point_walking")
    if folder is None or not os.path.isdir(folder):
        print("\nGardensPoint walking not found; skipped")
        return None
    from cinav.datasets.image_sequence import read_traversals

    trav = read_traversals(folder)
    frames = {name: [trav[name][i] for i in range(trav.n_frames)] for name, _ in PAIRS}
    frames.update({q: [trav[q][i] for i in range(trav.n_frames)] for _, q in PAIRS})
    rows = []
    for name, fn in METHODS:
        for ref, qry in PAIRS:
            t = time.perf_counter()
            pred = np.asarray(fn(frames[ref], frames[qry]))
            dt = time.perf_counter() - t
            rows.append(
                {
                    "method": name,
                    "pair": f"{ref}→{qry}",
                    "recall_at_1_pm2": recall_at_1(pred),
                    "answered": float(np.mean(pred >= 0)),
                    "seconds": dt,
                }
            )
    print_table(
        f"GardensPoint walking ({trav.n_frames} frames per traversal): recall@1 within ±2 frames",
        ["method", "pair", "recall@1", "answered", "s"],
        [
            [
                r["method"],
                r["pair"],
                f"{r['recall_at_1_pm2']:.3f}",
                f"{r['answered']:.2f}",
                f"{r['seconds']:.1f}",
            ]
            for r in rows
        ],
        notes=["'answered': fraction of queries given a reference (xor: exactly one pair)"],
    )
    return rows


def main() -> None:
    args = make_parser(__doc__.splitlines()[0]).parse_args()
    load = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    info = machine_info()
    print_machine(info)
    payload = {
        "benchmark": "places",
        "seed": args.seed,
        "quick": args.quick,
        "machine": info,
        "speed": speed(args.seed, args.quick),
        "gardens_point": gardens_point(),
    }
    note = load_note(load)
    print(note)
    payload["load"] = note
    if args.json:
        write_json(args.json, payload)


if __name__ == "__main__":
    main()
