"""Endmember count against α on a real walk: EIHA on PCA features, OnlineEIHA on DCT features.

Data: the 200 frames of GardensPoint Walking ``day_left`` (``shared/data/places``). Each frame
is converted to grayscale, resized to 160×90 (bilinear) and flattened; PCA (scikit-learn,
``random_state=seed``) gives 20, 50 and 199 coefficients per frame; EIHA runs over a grid of α
with several random first endmembers, for ``recall="interval"`` (cinav's default) and
``recall="memory"`` (the literal reading of algorithm A.1, the peer). OnlineEIHA (algorithm
A.2) runs on the 10×10 lowest-frequency DCT coefficients of the 320×180 grayscale frame, in
frame order, for both noise scales.

The thesis (section 2.4) reports α = 5 → 10–14 endmembers and α = 6 → 7–9 on 230 PCA
coefficients of ~1000 frames, and a useful range of about 5–30 endmembers.

Run ``python benchmarks/eiha_real_walk.py [--quick] [--json PATH] [--seed N] [--data DIR]``.
Without the data it prints why and exits 0 (JSON ``{"skipped": reason}``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from scipy.fft import dctn
from sklearn.decomposition import PCA

from _common import (
    REPO,
    fmt_time,
    load_note,
    machine_info,
    make_parser,
    print_machine,
    print_table,
    write_json,
)
from cinav.lattice import EIHA, OnlineEIHA

DEFAULT_DATA = REPO.parent / "shared" / "data" / "places" / "gardens_point_walking" / "day_left"
PCA_SIZE = (160, 90)  # (width, height) for Pillow
DCT_SIZE = (320, 180)
DCT_BLOCK = 10
N_COMPONENTS = (20, 50, 199)
ALPHAS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0)
ONLINE_ALPHAS = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0)
RECALLS = ("interval", "memory")
THESIS_RANGE = (5, 30)
THESIS_REFERENCE = (
    "thesis (230 PCA coefficients of ~1000 frames): α = 5 → 10–14 endmembers, "
    "α = 6 → 7–9; useful range about 5–30"
)


def load_frames(folder: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """PCA inputs (n, 160·90) and 10×10 DCT features (n, 100) of every JPEG in ``folder``."""
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".jpg", ".jpeg"))
    pixels, dct = [], []
    for f in files:
        try:
            with Image.open(f) as im:
                gray = im.convert("L")
        except OSError as exc:
            raise SystemExit(f"eiha_real_walk: cannot read {f} as an image ({exc})") from None
        small = gray.resize(PCA_SIZE, Image.Resampling.BILINEAR)
        pixels.append(np.asarray(small, dtype=np.float64).ravel())
        big = np.asarray(gray.resize(DCT_SIZE, Image.Resampling.BILINEAR), dtype=np.float64)
        dct.append(dctn(big, norm="ortho")[:DCT_BLOCK, :DCT_BLOCK].ravel())
    return np.stack(pixels), np.stack(dct), [f.name for f in files]


def in_range(mean: float) -> bool:
    return THESIS_RANGE[0] <= mean <= THESIS_RANGE[1]


def eiha_sweep(Z: np.ndarray, seeds: list[int]) -> list[dict[str, Any]]:
    """Endmember counts (and fit times) of EIHA over α × seeds, for both recalls."""
    out = []
    for alpha in ALPHAS:
        for recall in RECALLS:
            counts, times = [], []
            for s in seeds:
                est = EIHA(alpha=alpha, recall=recall, random_state=s)
                t0 = time.perf_counter()
                est.fit(Z)
                times.append(time.perf_counter() - t0)
                counts.append(int(est.n_endmembers_))
            mean = float(np.mean(counts))
            out.append(
                {
                    "alpha": alpha,
                    "recall": recall,
                    "counts": counts,
                    "mean": mean,
                    "min": min(counts),
                    "max": max(counts),
                    "in_thesis_range": in_range(mean),
                    "median_fit_s": float(np.median(times)),
                }
            )
    return out


def print_sweep(nc: int, n_frames: int, explained: float, rows: list[dict], n_seeds: int) -> None:
    by = {(r["alpha"], r["recall"]): r for r in rows}
    table = []
    for alpha in ALPHAS:
        line = [f"{alpha:g}"]
        for recall in RECALLS:
            r = by[(alpha, recall)]
            line += [
                f"{r['mean']:.1f}",
                f"{r['min']}–{r['max']}",
                "✓" if r["in_thesis_range"] else "",
                fmt_time(r["median_fit_s"]),
            ]
        table.append(line)
    ok = {
        recall: [f"{a:g}" for a in ALPHAS if by[(a, recall)]["in_thesis_range"]]
        for recall in RECALLS
    }
    print_table(
        f"EIHA on {nc} PCA coefficients of {n_frames} frames "
        f"({100 * explained:.1f} % of the variance), {n_seeds} seeds per α",
        ["α", "interval mean", "min–max", "5–30", "fit", "memory mean", "min–max", "5–30", "fit"],
        table,
        align="lrrlrrrlr",
        notes=[
            "α with a mean count in the thesis's range 5–30: "
            + "; ".join(f"{rc}: {', '.join(v) if v else 'none'}" for rc, v in ok.items()),
            "interval = cinav's per-signature recall (default); memory = literal A.1 (peer)",
        ],
    )


def online_sweep(D: np.ndarray) -> list[dict[str, Any]]:
    out = []
    for noise in ("rms", "max"):
        for alpha in ONLINE_ALPHAS:
            for recall in RECALLS:
                est = OnlineEIHA(alpha=alpha, noise=noise, recall=recall)
                t0 = time.perf_counter()
                est.fit(D)
                dt = time.perf_counter() - t0
                out.append(
                    {
                        "noise": noise,
                        "alpha": alpha,
                        "recall": recall,
                        "n_endmembers": int(est.n_endmembers_),
                        "indices": est.indices_.tolist(),
                        "fit_s": dt,
                    }
                )
    return out


def print_online(rows: list[dict], n_frames: int) -> None:
    by = {(r["noise"], r["alpha"], r["recall"]): r for r in rows}
    table = []
    for alpha in ONLINE_ALPHAS:
        line = [f"{alpha:g}"]
        for noise in ("rms", "max"):
            for recall in RECALLS:
                line.append(str(by[(noise, alpha, recall)]["n_endmembers"]))
        table.append(line)
    total = sum(r["fit_s"] for r in rows)
    print_table(
        f"OnlineEIHA on the {DCT_BLOCK}×{DCT_BLOCK} lowest-frequency DCT coefficients "
        f"({n_frames} frames in order)",
        ["α", "rms interval", "rms memory", "max interval", "max memory"],
        table,
        notes=[
            "counts of endmembers (landmarks); deterministic (no random state)",
            f"{len(rows)} fits in {fmt_time(total)}",
        ],
    )


def run(folder: Path, quick: bool, seed: int) -> dict[str, Any]:
    t_start = time.perf_counter()
    info = machine_info()
    print_machine(info)
    n_seeds = 3 if quick else 10
    seeds = [seed + i for i in range(n_seeds)]
    print(f"mode: {'quick' if quick else 'full'}, seed {seed} (EIHA random_state {seeds})")
    print(f"data: {folder}")

    t0 = time.perf_counter()
    X, D, names = load_frames(folder)
    t_load = time.perf_counter() - t0
    n = X.shape[0]
    print(f"loaded {n} frames in {fmt_time(t_load)}: PCA input {X.shape}, DCT features {D.shape}")
    if n != 200:
        print(f"note: expected 200 frames, found {n}")

    sweeps = []
    t_pca = t_eiha = 0.0
    for nc_wanted in N_COMPONENTS:
        nc = min(nc_wanted, n - 1, X.shape[1])
        t0 = time.perf_counter()
        pca = PCA(n_components=nc, random_state=seed)
        Z = pca.fit_transform(X)
        t_pca += time.perf_counter() - t0
        explained = float(pca.explained_variance_ratio_.sum())
        t0 = time.perf_counter()
        rows = eiha_sweep(Z, seeds)
        t_eiha += time.perf_counter() - t0
        print_sweep(nc, n, explained, rows, n_seeds)
        sweeps.append(
            {"n_components": nc, "explained_variance": explained, "n_frames": n, "rows": rows}
        )
    print(f"\n  {THESIS_REFERENCE}")

    t0 = time.perf_counter()
    online = online_sweep(D)
    t_online = time.perf_counter() - t0
    print_online(online, n)

    elapsed = time.perf_counter() - t_start
    load = load_note(info["load_average_at_start"])
    print(
        f"\ntimes: load {fmt_time(t_load)}, PCA {fmt_time(t_pca)}, EIHA sweeps "
        f"{fmt_time(t_eiha)}, online {fmt_time(t_online)}; total {elapsed:.1f} s"
    )
    print(load)
    return {
        "benchmark": "eiha_real_walk",
        "quick": quick,
        "seed": seed,
        "seeds": seeds,
        "machine": info,
        "data": {"folder": str(folder), "n_frames": n, "first": names[0], "last": names[-1]},
        "preprocessing": {
            "pca_input": f"grayscale, {PCA_SIZE[0]}×{PCA_SIZE[1]} bilinear, flattened",
            "dct": f"dctn(norm='ortho') of {DCT_SIZE[0]}×{DCT_SIZE[1]} grayscale, "
            f"top-left {DCT_BLOCK}×{DCT_BLOCK}",
        },
        "thesis_reference": {
            "alpha_5": [10, 14],
            "alpha_6": [7, 9],
            "range": list(THESIS_RANGE),
            "setting": "230 PCA coefficients of ~1000 frames",
        },
        "eiha": sweeps,
        "online_eiha": online,
        "times_s": {
            "load": t_load,
            "pca": t_pca,
            "eiha": t_eiha,
            "online": t_online,
            "total": elapsed,
        },
        "load_note": load,
    }


def main(argv: list[str] | None = None) -> int:
    parser = make_parser(__doc__.splitlines()[0])
    parser.add_argument(
        "--data",
        type=Path,
        default=DEFAULT_DATA,
        metavar="DIR",
        help="folder of the day_left JPEGs (default: <repo>/../shared/data/places/"
        "gardens_point_walking/day_left)",
    )
    args = parser.parse_args(argv)
    folder = args.data.resolve()
    reason = None
    if not folder.is_dir():
        reason = f"data folder not found: {folder}"
    elif not any(p.suffix.lower() in (".jpg", ".jpeg") for p in folder.iterdir()):
        reason = f"no JPEG files in {folder}"
    if reason is not None:
        print(f"eiha_real_walk: skipped, {reason} (pass --data DIR to point at the frames)")
        if args.json:
            write_json(args.json, {"skipped": reason})
        return 0
    payload = run(folder, args.quick, args.seed)
    if args.json:
        write_json(args.json, payload)
    return 0


if __name__ == "__main__":
    sys.exit(main())
