"""Benchmark of the place-recognition methods of chapter 2.

1. Speed: views/s of dual-LHAM recognition (binarisation + recall of a query against a
   100-view map of 628×242 simulated images), strict and tolerant recall; goal ≥ 500 views/s.
2. The live localiser (C.4.1's program, :class:`cinav.places.localiser.Localiser`): frames/s
   of ``Localiser.step`` (resize + features or binarisation + recall + voting filter) on
   628×242 simulated frames against a 100-place map; goals ≥ 100 frames/s for the LHAM and
   ≥ 25 for HOG and DCT (:data:`LOCALISER_GOALS`).
3. If ``shared/data/places/gardens_point_walking`` exists: recall@1 within ±2 frames on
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

#: (label, map method, build_map options, goal frames/s) of the live-localiser section
LOCALISER_GOALS: tuple[tuple[str, str, dict, float], ...] = (
    ("LHAM strict", "lham", {"tolerance": 0.0}, 100.0),
    ("LHAM tolerant 0.5", "lham", {"tolerance": 0.5}, 100.0),
    ("HOG", "hog", {}, 25.0),
    ("DCT", "dct", {}, 25.0),
    ("patch-normalised", "patchnorm", {}, 25.0),
    ("DCT, on-line EIHA landmarks", "dct-online", {}, 25.0),
)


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


def localiser(seed: int, quick: bool) -> list[dict]:
    """Frames/s of :meth:`Localiser.step` with the voting filter, 100-place maps."""
    from cinav.places.localiser import Localiser, build_map
    from cinav.simulate.optical_walk import simulate_travel

    n_map, n_query = 100, 60 if quick else 300
    ref = simulate_travel(1, travel=1, seed=seed, max_frames=2 * n_map)
    qry = simulate_travel(1, travel=2, seed=seed, max_frames=n_query)
    map_frames = [ref.frames[i] for i in range(2 * n_map)]
    queries = [qry.frames[i] for i in range(n_query)]
    rows = []
    for label, method, options, goal in LOCALISER_GOALS:
        every = None if method == "dct-online" else 2
        t = time.perf_counter()
        place_map = build_map(map_frames, method, every=every, **options)
        build_s = time.perf_counter() - t
        loc = Localiser(place_map, filter="vote")
        loc.step(queries[0])  # warm-up (compiled kernels, feature set-up)
        loc.reset()
        t = time.perf_counter()
        steps = [loc.step(q) for q in queries]
        fps = len(queries) / (time.perf_counter() - t)
        rows.append(
            {
                "method": label,
                "map_method": method,
                "places": place_map.n_places,
                "build_s": build_s,
                "frames_per_s": fps,
                "answered": float(np.mean([s.place >= 0 for s in steps])),
                "goal": goal,
                "status": "PASS" if fps >= goal else "MISS",
            }
        )
    print_table(
        "live localiser (Localiser.step, vote filter), 628×242 frames",
        ["method", "places", "build s", "frames/s", "answered", "goal", "status"],
        [
            [
                r["method"],
                r["places"],
                f"{r['build_s']:.1f}",
                f"{r['frames_per_s']:.0f}",
                f"{r['answered']:.2f}",
                f"≥ {r['goal']:.0f}",
                r["status"],
            ]
            for r in rows
        ],
        notes=["dct-online picks its own landmarks from the 200 map frames (2.5)"],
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
        "localiser": localiser(args.seed, args.quick),
        "gardens_point": gardens_point(),
    }
    note = load_note(load)
    print(note)
    payload["load"] = note
    if args.json:
        write_json(args.json, payload)


if __name__ == "__main__":
    main()
