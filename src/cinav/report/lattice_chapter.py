"""``cinav reproduce`` chapter: lattice computing (thesis appendix A).

The appendix has no table of its own; its claims are demonstrated here on generated data
(and, where the data root holds it, on the real GardensPoint walk):

* A.1 — perfect recall of stored patterns, W robust to erosive and M to dilative noise;
* A.4 — EIHA's endmember count against α (thesis: α = 5 → 10–14, α = 6 → 7–9 endmembers
  from 230 PCA coefficients), on a linear mixture with known endmembers, ours beside the
  literal reading of algorithm A.1;
* A.2 — unmixing of that mixture by each method, constraint violations and errors;
* A.6 — endmembers from the LAAM matrix, 5–30 of them as in table 2.6;
* A.5 — on-line EIHA on a feature stream.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from cinav.datasets.shared import data_path
from cinav.lattice import (
    EIHA,
    METHODS,
    OnlineEIHA,
    is_lattice_independent,
    is_strongly_lattice_independent,
    laam_endmembers,
    lattice_memories,
    max_product,
    min_product,
    unmix,
)
from cinav.report.chapter import ChapterResult
from cinav.report.markdown import table

__all__ = ["run_lattice_chapter"]

THESIS_EIHA_COUNTS = {"5": "10–14", "6": "7–9"}


def _mixture(rng: np.random.Generator, n: int, d: int, m: int, noise: float):
    E = 10.0 * rng.normal(size=(m, d))
    A = rng.dirichlet(np.full(m, 0.3), size=n)
    return A @ E + noise * rng.normal(size=(n, d)), A, E


def _recall_section(rng: np.random.Generator, quick: bool) -> dict[str, Any]:
    n_dim, trials = 64, (20 if quick else 100)
    rows = []
    for k in (1, 5, 20):
        for p in (0.1, 0.3):
            hits = {"perfect_W": 0, "perfect_M": 0, "erosive_W": 0, "erosive_M": 0}
            hits |= {"dilative_W": 0, "dilative_M": 0}
            for _ in range(trials):
                X = rng.integers(0, 256, size=(k, n_dim)).astype(float)
                W, M = lattice_memories(X)
                x = X[rng.integers(k)]
                hits["perfect_W"] += np.array_equal(max_product(W, x), x)
                hits["perfect_M"] += np.array_equal(min_product(M, x), x)
                hit = rng.random(n_dim) < p
                amount = rng.integers(1, 64, size=n_dim) * hit
                for kind, noisy in (("erosive", x - amount), ("dilative", x + amount)):
                    hits[f"{kind}_W"] += np.array_equal(max_product(W, noisy), x)
                    hits[f"{kind}_M"] += np.array_equal(min_product(M, noisy), x)
            rows.append({"patterns": k, "noise_fraction": p} | {
                key: v / trials for key, v in hits.items()
            })  # fmt: skip
    return {
        "dimension": n_dim,
        "trials": trials,
        "rows": rows,
        "thesis": "W_XX ⊞ x = x = M_XX ⊟ x for every stored x; W robust to erosive, "
        "M to dilative noise (A.1)",
    }


def _eiha_section(rng: np.random.Generator, quick: bool) -> dict[str, Any]:
    n, d, m = (400 if quick else 1000), 230, 8
    seeds = 3 if quick else 5
    X, A, _ = _mixture(rng, n, d, m, noise=0.1)
    rows = []
    for alpha in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0):
        ours, literal, found, indep, secs = [], [], [], [], []
        for s in range(seeds):
            t0 = time.perf_counter()
            model = EIHA(alpha=alpha, random_state=s).fit(X)
            secs.append(time.perf_counter() - t0)
            ours.append(model.n_endmembers_)
            found.append(len(set(A[model.indices_].argmax(axis=1).tolist())))
            indep.append(is_lattice_independent(model.endmembers_))
            if s == 0:
                lit = EIHA(alpha=alpha, recall="memory", prune_dependent=False, random_state=s)
                literal.append(lit.fit(X).n_endmembers_)
        rows.append(
            {
                "alpha": alpha,
                "count_mean": float(np.mean(ours)),
                "count_min": int(min(ours)),
                "count_max": int(max(ours)),
                "true_endmembers_found_mean": float(np.mean(found)),
                "all_lattice_independent": bool(all(indep)),
                "literal_reading_count": int(literal[0]),
                "seconds_mean": float(np.mean(secs)),
                "thesis_count": THESIS_EIHA_COUNTS.get(f"{alpha:g}"),
            }
        )
    return {
        "data": f"linear mixture, {n} samples × {d} features, {m} true endmembers, "
        "Dirichlet(0.3) abundances, noise σ = 0.1",
        "seeds": seeds,
        "rows": rows,
        "thesis": "α = 5 → 10–14 and α = 6 → 7–9 endmembers from 230 PCA coefficients of "
        "real corridor walks (tables 2.1–2.5); not the same data",
    }


def _unmixing_section(rng: np.random.Generator, quick: bool) -> dict[str, Any]:
    n, d, m = (300 if quick else 1000), 230, 8
    X, A, E = _mixture(rng, n, d, m, noise=0.1)
    induced = EIHA(alpha=3.0, random_state=0).fit(X)
    rows = []
    for source, S in (("true endmembers", E), ("EIHA endmembers (α = 3)", induced.endmembers_)):
        if source.startswith("EIHA"):
            order = A[induced.indices_].argmax(axis=1)
            truth = A[:, order] if len(set(order.tolist())) == S.shape[0] else None
        else:
            truth = A
        for method in METHODS:
            t0 = time.perf_counter()
            Z = unmix(X, S, method)
            secs = time.perf_counter() - t0
            rows.append(
                {
                    "endmembers": source,
                    "n_endmembers": int(S.shape[0]),
                    "method": method,
                    "abundance_rmse": None
                    if truth is None
                    else float(np.sqrt(np.mean((Z - truth) ** 2))),
                    "min_abundance": float(Z.min()),
                    "max_sum_error": float(np.abs(Z.sum(axis=1) - 1).max()),
                    "relative_residual": float(
                        np.linalg.norm(Z @ S - X) / np.linalg.norm(X - X.mean(axis=0))
                    ),
                    "seconds": secs,
                }
            )
    return {
        "data": f"linear mixture, {n} × {d}, {m} endmembers, noise σ = 0.1",
        "rows": rows,
        "thesis": "unconstrained least squares (eq. A.5) used throughout; NNLS "
        "'prohibitive' in the thesis's setting",
    }


def _laam_section(rng: np.random.Generator, quick: bool) -> dict[str, Any]:
    n, d, m = (300 if quick else 1000), 230, 8
    X, _, _ = _mixture(rng, n, d, m, noise=0.1)
    rows = []
    for k in (5, 10, 15, 20, 25, 30):
        t0 = time.perf_counter()
        S = laam_endmembers(X, k)
        secs = time.perf_counter() - t0
        again = laam_endmembers(X, k)
        Z = unmix(X, S, "ls")
        rows.append(
            {
                "n_endmembers": k,
                "deterministic": bool(np.array_equal(S, again)),
                "strongly_lattice_independent": bool(is_strongly_lattice_independent(S)),
                "relative_residual": float(
                    np.linalg.norm(Z @ S - X) / np.linalg.norm(X - X.mean(axis=0))
                ),
                "seconds": secs,
            }
        )
    return {"data": f"linear mixture, {n} × {d}, {m} endmembers", "rows": rows}


def _online_section(rng: np.random.Generator, quick: bool) -> dict[str, Any]:
    n, d = (300 if quick else 1000), 100
    X = np.cumsum(rng.normal(scale=0.3, size=(n, d)), axis=0) + rng.normal(size=d)
    rows = []
    for alpha in (0.25, 0.5, 1.0, 2.0):
        whole = OnlineEIHA(alpha=alpha).fit(X)
        stream = OnlineEIHA(alpha=alpha)
        for chunk in np.array_split(X, 17):
            stream.partial_fit(chunk)
        rows.append(
            {
                "alpha": alpha,
                "count": int(whole.n_endmembers_),
                "streamed_equals_batch": bool(np.array_equal(whole.indices_, stream.indices_)),
            }
        )
    return {"data": f"random-walk feature stream, {n} × {d}", "rows": rows}


def _real_walk_section(quick: bool, data_dir: Path | None) -> dict[str, Any]:
    walk = data_path(data_dir, "places", "gardens_point_walking", "day_left")
    if walk is None or not any(walk.glob("*.jpg")):
        where = f"under {data_dir}" if data_dir is not None else "(no data folder given)"
        return {"skipped": f"GardensPoint day_left not found {where} (optional)"}
    from PIL import Image
    from sklearn.decomposition import PCA

    frames = np.stack(
        [
            np.asarray(
                Image.open(f).convert("L").resize((160, 90), Image.Resampling.BILINEAR),
                dtype=np.float64,
            )
            for f in sorted(walk.glob("*.jpg"))
        ]
    ).reshape(-1, 160 * 90)
    seeds = 3 if quick else 10
    dims = (20, 50) if quick else (20, 50, min(199, frames.shape[0] - 1))
    rows = []
    for n_comp in dims:
        P = PCA(n_comp, random_state=0).fit_transform(frames)
        for alpha in (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0):
            counts = [EIHA(alpha=alpha, random_state=s).fit(P).n_endmembers_ for s in range(seeds)]
            literal = EIHA(alpha=alpha, recall="memory", random_state=0).fit(P).n_endmembers_
            rows.append(
                {
                    "pca_components": n_comp,
                    "alpha": alpha,
                    "count_mean": float(np.mean(counts)),
                    "count_min": int(min(counts)),
                    "count_max": int(max(counts)),
                    "literal_reading_count": int(literal),
                    "in_thesis_range_5_30": bool(5 <= np.mean(counts) <= 30),
                }
            )
    return {
        "data": f"{frames.shape[0]} frames of {walk}, grayscale 160×90, PCA",
        "seeds": seeds,
        "rows": rows,
    }


def _summary(res: dict[str, Any]) -> str:
    out = ["## Lattice computing (thesis appendix A)", ""]
    r = res["recall"]
    out += [
        f"### A.1 Lattice memories: recall ({r['trials']} trials, {r['dimension']}-d integer "
        "patterns)",
        f"Thesis: {r['thesis']}.",
        "",
        table(
            r["rows"],
            [
                ("patterns", "stored"),
                ("noise_fraction", "noisy fraction"),
                ("perfect_W", "W exact"),
                ("perfect_M", "M exact"),
                ("erosive_W", "W erosive"),
                ("erosive_M", "M erosive"),
                ("dilative_W", "W dilative"),
                ("dilative_M", "M dilative"),
            ],
        ),
        "",
    ]
    e = res["eiha"]
    out += [
        f"### A.4 EIHA: endmember count against α ({e['data']}; {e['seeds']} seeds)",
        f"Thesis: {e['thesis']}.",
        "",
        table(
            e["rows"],
            [
                ("alpha", "α"),
                ("count_mean", "count (mean)"),
                ("count_min", "min"),
                ("count_max", "max"),
                ("thesis_count", "thesis count"),
                ("true_endmembers_found_mean", "true endmembers found"),
                ("all_lattice_independent", "lattice independent"),
                ("literal_reading_count", "literal A.1 reading"),
                ("seconds_mean", "seconds"),
            ],
        ),
        "",
    ]
    w = res["real_walk"]
    if "skipped" in w:
        out += ["### A.4 EIHA on a real walk", f"Skipped: {w['skipped']}.", ""]
    else:
        out += [
            f"### A.4 EIHA on a real walk ({w['data']}; {w['seeds']} seeds)",
            "",
            table(
                w["rows"],
                [
                    ("pca_components", "PCA"),
                    ("alpha", "α"),
                    ("count_mean", "count (mean)"),
                    ("count_min", "min"),
                    ("count_max", "max"),
                    ("in_thesis_range_5_30", "in 5–30"),
                    ("literal_reading_count", "literal A.1 reading"),
                ],
            ),
            "",
        ]
    u = res["unmixing"]
    out += [
        f"### A.2 Unmixing ({u['data']})",
        f"Thesis: {u['thesis']}.",
        "",
        table(
            u["rows"],
            [
                ("endmembers", "endmembers"),
                ("n_endmembers", "count"),
                ("method", "method"),
                ("abundance_rmse", "abundance RMSE"),
                ("min_abundance", "min abundance"),
                ("max_sum_error", "max |Σa − 1|"),
                ("relative_residual", "relative residual"),
                ("seconds", "seconds"),
            ],
        ),
        "",
    ]
    la = res["laam"]
    out += [
        f"### A.6 Endmembers from the LAAM matrix ({la['data']})",
        "Thesis table 2.6 used 5–30 endmembers from algorithm A.3.",
        "",
        table(
            la["rows"],
            [
                ("n_endmembers", "endmembers"),
                ("deterministic", "deterministic"),
                ("strongly_lattice_independent", "SLI"),
                ("relative_residual", "relative residual"),
                ("seconds", "seconds"),
            ],
        ),
        "",
    ]
    o = res["online"]
    out += [
        f"### A.5 On-line EIHA ({o['data']})",
        "",
        table(
            o["rows"],
            [
                ("alpha", "α"),
                ("count", "endmembers"),
                ("streamed_equals_batch", "streamed = batch"),
            ],
        ),
        "",
    ]
    return "\n".join(out)


def run_lattice_chapter(
    *, seed: int = 0, quick: bool = False, data_dir: Path | None = None
) -> ChapterResult:
    """Run the appendix-A demonstrations; see the module docstring.

    Parameters
    ----------
    seed : int
        Seeds every generated data set (each section draws from its own child stream).
    quick : bool
        Smaller data and fewer seeds (seconds instead of about a minute).
    data_dir : path-like, optional
        Root of the optional real data; the GardensPoint section runs when it holds
        ``places/gardens_point_walking/day_left`` and is skipped otherwise (or when None).
    """
    streams = np.random.default_rng(seed).spawn(5)
    results = {
        "recall": _recall_section(streams[0], quick),
        "eiha": _eiha_section(streams[1], quick),
        "real_walk": _real_walk_section(quick, data_dir),
        "unmixing": _unmixing_section(streams[2], quick),
        "laam": _laam_section(streams[3], quick),
        "online": _online_section(streams[4], quick),
    }
    return ChapterResult(
        name="lattice",
        title="Lattice computing (appendix A)",
        results=results,
        summary_md=_summary(results),
        config={"seed": seed, "quick": quick},
        data_note=(
            "generated patterns and linear mixtures with known endmembers (plus the GardensPoint "
            "walk when present), not the thesis's corridor-walk features"
        ),
    )
