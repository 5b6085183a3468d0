"""``cinav reproduce`` chapter: topological visual localisation (thesis chapter 2).

On simulated walks (written in the thesis's format to a temporary folder and read back):
the dual-LHAM protocol of 2.3, tables 2.1–2.6 of 2.4 (convex coordinates, PCA, LAAM
endmembers) and tables 2.7–2.8 of 2.5 (on-line EIHA landmarks, voting filter), each beside
the thesis's numbers; the on-robot experiments of 2.3.2 in the simulated laboratory (two
paths, five runs, strict and tolerant recall, fixed-spacing and unsupervised maps) and the
recognition area of a stored view (C.4.1). With GardensPoint under the data root
(``data_dir``): recall@1 within ±2 frames of every method, with and without filters,
for day_left→day_right and day_right→night_right.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from cinav.datasets.shared import data_path
from cinav.report.chapter import ChapterResult
from cinav.report.markdown import table

__all__ = ["run_places_chapter"]

THESIS_LHAM = "85–90 % correct, 1–10 % wrong, ~10 % multiple (2.3.2)"

#: (method, filter) pairs evaluated on GardensPoint; quick mode keeps the first five
GP_RUNS: tuple[tuple[str, str | None], ...] = (
    ("hog", "sequence"),
    ("dct", None),
    ("pca", None),
    ("convex", None),
    ("lham-rank", None),
    ("lham", None),
    ("dct-online", None),
    ("pixels", None),
    ("patchnorm", None),
    ("hog", None),
    ("dct", "sequence"),
    ("patchnorm", "sequence"),
    ("hog", "vote"),
    ("pca", "vote"),
)


def _demote(markdown: str, levels: int = 3) -> str:
    """Push a protocol's own headings below the chapter's (``#`` → ``####``)."""
    return "\n".join(
        "#" * levels + line if line.startswith("#") else line for line in markdown.splitlines()
    )


def _lham_rows(res) -> list[dict[str, Any]]:
    rows = []
    for t in res.as_dict()["travels"]:
        row = {"travel": t["name"]}
        row |= t.get("fractions", {})
        row["rank1_correct"] = t.get("rank1_correct")
        row["views_per_s"] = t.get("views_per_s")
        rows.append(row)
    return rows


def _staircases(walk_no: int, tolerant, online) -> dict[str, bytes]:
    """Figures 2.6/2.9 (dual LHAM, tolerant recall) and 2.20 (on-line landmarks)."""
    from cinav.viz import png_bytes, staircase_figure

    lham_panels = [
        (f"walk {walk_no:02d} travel {t.name}: dual LHAM (−1 none, 0 multiple)", t.staircase,
         None)
        for t in tolerant.travels
    ]  # fmt: skip
    online_panels = [
        (f"walk {walk_no:02d} travel {name}: nearest landmark (filtered)", rec, truth)
        for name, rec, truth in zip(
            online.travels, online.filtered, online.ground_truth, strict=True
        )
    ]
    return {
        f"staircase_lham_walk{walk_no:02d}.png": png_bytes(
            staircase_figure(lham_panels, ylabel="recognised map position")
        ),
        f"staircase_landmarks_walk{walk_no:02d}.png": png_bytes(
            staircase_figure(online_panels, ylabel="landmark")
        ),
    }


def _landmark_figures(
    walk, walk_no: int, cfg, seed: int
) -> tuple[dict[str, Any], dict[str, bytes]]:
    """Figures 2.11–2.13 of a walk: the landmark positions of the section 2.4 protocol on
    the plan, travel 1's view at each, and the views EIHA chose in the protocol's run 1."""
    import numpy as np

    from cinav.places.baselines import prepare_frames
    from cinav.places.landmarks import eiha_views, landmark_positions, nearest_landmark
    from cinav.simulate.building import building_for_walk
    from cinav.viz import png_bytes
    from cinav.viz.places import landmark_plan_figure, views_figure

    t0 = time.perf_counter()
    step = cfg.frame_step
    travel = walk.travels[0]
    paths_m = [walk.positions(i, cfg.position_source)[::step] / 1000.0 for i in range(len(walk))]
    L, lm_idx = landmark_positions(paths_m[0], cfg.n_landmarks, return_indices=True)
    em_idx = eiha_views(
        prepare_frames(travel[::step], size=cfg.size),
        n_components=cfg.n_components,
        alpha=cfg.alpha_low,
        random_state=cfg.seed,
    )
    em_near = nearest_landmark(paths_m[0][em_idx], L) + 1
    lm_frames, em_frames = (np.asarray(i, dtype=np.intp) * step for i in (lm_idx, em_idx))
    numbers = travel.numbers
    tag = f"walk{walk_no:02d}"
    figures = {
        f"figure_2_11_landmarks_{tag}.png": png_bytes(
            landmark_plan_figure(
                paths_m,
                L,
                segments=building_for_walk(walk_no, seed).segments,
                title=f"walk {walk_no:02d}: {len(L)} landmark positions along travel 1, "
                f"{len(paths_m)} travels (figure 2.11)",
            )
        ),
        f"figure_2_12_landmark_views_{tag}.png": png_bytes(
            views_figure(
                [travel[int(i)] for i in lm_frames],
                [f"{k + 1}: image {numbers[i]}" for k, i in enumerate(lm_frames)],
                title=f"walk {walk_no:02d}: the landmark views, travel 1 (figure 2.12)",
            )
        ),
        f"figure_2_13_eiha_views_{tag}.png": png_bytes(
            views_figure(
                [travel[int(i)] for i in em_frames],
                [f"image {numbers[i]} (near {n})" for i, n in zip(em_frames, em_near, strict=True)],
                title=f"walk {walk_no:02d}: the {len(em_frames)} EIHA endmember views "
                f"(α = {cfg.alpha_low:g}, run 1 of table 2.1; figure 2.13)",
            )
        ),
    }
    results = {
        "landmark_positions_m": np.round(L, 3).tolist(),
        "landmark_frames": lm_frames.tolist(),
        "eiha_alpha": cfg.alpha_low,
        "eiha_frames": em_frames.tolist(),
        "eiha_nearest_landmark": em_near.tolist(),
        "seconds": time.perf_counter() - t0,
    }
    return results, figures


def _landmark_markdown(walk_no: int, lm: dict[str, Any]) -> str:
    tag = f"walk{walk_no:02d}"
    n, m = len(lm["landmark_frames"]), len(lm["eiha_frames"])
    return (
        f"Figures 2.11–2.13: the {n} landmark positions along travel 1 (evenly spaced by arc "
        "length, `cinav.places.landmarks.landmark_positions`; the thesis picked 12 by "
        "hand: laboratory, doors, printers, router closet, couch, crossing, hall), travel 1's "
        f"view at each, and the {m} views EIHA α = {lm['eiha_alpha']:g} chose from travel 1's "
        "PCA coefficients in run 1 of table 2.1 (thesis: 10–14 per run), each labelled with "
        "its nearest landmark ("
        + ", ".join(map(str, lm["eiha_nearest_landmark"]))
        + f"; {len(set(lm['eiha_nearest_landmark']))} of the {n} regions).\n\n"
        f"![landmark positions](figure_2_11_landmarks_{tag}.png) "
        f"![landmark views](figure_2_12_landmark_views_{tag}.png) "
        f"![EIHA endmember views](figure_2_13_eiha_views_{tag}.png)"
    )


def _walk_sections(walk_no: int, folder: Path, quick: bool, seed: int) -> dict[str, Any]:
    from cinav.datasets.optical_walk import read_walk
    from cinav.places.protocol_convex import ConvexProtocolConfig, run_convex_protocol
    from cinav.places.protocol_lham import LHAMProtocolConfig, run_lham_protocol
    from cinav.places.protocol_online import run_online_protocol
    from cinav.simulate.optical_walk import simulate_walk

    travels, max_frames = (3, 150) if quick else (6, None)
    simulate_walk(walk_no, folder, travels=travels, seed=seed, max_frames=max_frames)
    walk = read_walk(folder)
    out: dict[str, Any] = {}
    t0 = time.perf_counter()
    strict = run_lham_protocol(walk, LHAMProtocolConfig())
    tolerant = run_lham_protocol(walk, LHAMProtocolConfig(tolerance=0.5))
    out["lham"] = {
        "strict": _lham_rows(strict),
        "tolerance_0.5": _lham_rows(tolerant),
        "seconds": time.perf_counter() - t0,
    }
    t0 = time.perf_counter()
    cfg = ConvexProtocolConfig(n_runs=3 if quick else 10, seed=seed)
    convex = run_convex_protocol(walk, cfg)
    out["convex"] = convex.as_dict() | {"seconds": time.perf_counter() - t0}
    out["convex_markdown"] = _demote(convex.to_markdown())
    out["landmarks"], landmark_figures = _landmark_figures(walk, walk_no, cfg, seed)
    t0 = time.perf_counter()
    online = run_online_protocol(walk, path=walk_no)
    out["online"] = online.as_dict() | {"seconds": time.perf_counter() - t0}
    out["online"]["by_feature"] = _online_by_feature(walk, walk_no, online)
    out["online_markdown"] = (
        _demote(online.to_markdown()) + "\n\n" + _by_feature_markdown(out["online"]["by_feature"])
    )
    out["figures"] = (
        landmark_figures
        | _staircases(walk_no, tolerant, online)
        | _walk_figures(walk, walk_no, online, seed)
    )
    return out


#: Recognition features run beside the DCT on its landmarks (the thesis's future work, 2.6)
ROBUST_FEATURES = ("hog", "patchnorm")


def _online_by_feature(walk: Any, walk_no: int, dct: Any) -> dict[str, Any]:
    """Tables 2.7/2.8 with each of :data:`ROBUST_FEATURES` recognising on the DCT's landmarks,
    and the layout in time of the DCT's errors (what the vote can repair)."""
    from cinav.places.filters import error_structure
    from cinav.places.protocol_online import OnlineProtocolConfig, run_online_protocol

    out: dict[str, Any] = {}
    for feat in ROBUST_FEATURES:
        r = run_online_protocol(walk, OnlineProtocolConfig(recognition_feature=feat), path=walk_no)
        out[feat] = {"raw_rates": r.raw_rates, "filtered_rates": r.filtered_rates}
    out["dct_error_structure"] = [
        error_structure(rec, gt) for rec, gt in zip(dct.recognitions, dct.ground_truth, strict=True)
    ]
    return out


def _by_feature_markdown(by_feature: dict[str, Any]) -> str:
    errs = by_feature["dct_error_structure"]
    parts = [
        f"{feat}: {np.mean(d['raw_rates']):.3f} → {np.mean(d['filtered_rates']):.3f}"
        for feat, d in by_feature.items()
        if feat in ROBUST_FEATURES
    ]
    return (
        "Illumination-robust recognition on the same landmarks (mean over travels, raw → "
        "voting filter): " + "; ".join(parts) + ". The DCT's wrong recognitions come in runs "
        f"of {np.mean([e['mean_wrong_run'] for e in errs]):.0f} frames on average; "
        f"{100 * np.mean([e['isolated'] for e in errs]):.1f} % of the frames are isolated "
        "errors, the most a vote of three can repair "
        "(`benchmarks/voting_filter.py`, benchmarks/NOTES.md)."
    )


def _walk_figures(walk: Any, walk_no: int, online: Any, seed: int) -> dict[str, bytes]:
    """Figures 2.14–2.19 (one pair per walk: travel 1 on the plan with the unsupervised
    landmarks of 2.5, and those landmarks' views) and D.4–D.8 (each travel's odometry over
    its true path)."""
    from cinav.simulate.building import building_for_walk
    from cinav.viz import png_bytes
    from cinav.viz.places import landmark_plan_figure, travels_figure, views_figure

    segments = building_for_walk(walk_no, seed).segments
    tag = f"walk{walk_no:02d}"
    travel = walk.travels[0]
    frames = np.asarray(online.landmark_frames, dtype=np.intp)
    has_true = all(t.true_poses is not None for t in walk.travels)
    truth = [
        walk.positions(i, "true" if has_true else "odometry") / 1000.0 for i in range(len(walk))
    ]
    odo = [walk.positions(i, "odometry") / 1000.0 for i in range(len(walk))]
    return {
        f"figure_2_14_online_landmarks_{tag}.png": png_bytes(
            landmark_plan_figure(
                truth[:1],
                np.asarray(online.landmark_positions, dtype=np.float64) / 1000.0,
                segments=segments,
                title=f"walk {walk_no:02d}: travel 1, {len(frames)} unsupervised landmarks\n"
                "(on-line EIHA on DCT, 2.5; figures 2.14–2.19)",
            )
        ),
        f"figure_2_14_online_views_{tag}.png": png_bytes(
            views_figure(
                [travel[int(i)] for i in frames],
                [f"{k + 1}: image {travel.numbers[int(i)]}" for k, i in enumerate(frames)],
                title=f"walk {walk_no:02d}: the unsupervised landmark views (figures 2.14–2.19)",
            )
        ),
        f"figure_D_travels_{tag}.png": png_bytes(
            travels_figure(
                truth,
                odo,
                segments=segments,
                title=f"walk {walk_no:02d}: odometry (dashed) over the true path, each travel "
                "(figures D.4–D.8)",
            )
        ),
    }


def _walk_figures_markdown(walk_no: int) -> str:
    tag = f"walk{walk_no:02d}"
    return (
        f"Figures 2.14–2.19: ![travel 1 and its unsupervised landmarks]"
        f"(figure_2_14_online_landmarks_{tag}.png) ![the landmark views]"
        f"(figure_2_14_online_views_{tag}.png) — figures D.4–D.8: ![the travels, odometry over "
        f"the true path](figure_D_travels_{tag}.png)"
    )


def _online_only(walk_no: int, folder: Path, seed: int) -> tuple[dict[str, Any], dict[str, bytes]]:
    """Tables 2.7/2.8 for a walk (the thesis has one row per path, 1–5), and its figures
    2.14–2.19 and D.4–D.8."""
    from cinav.datasets.optical_walk import read_walk
    from cinav.places.protocol_online import run_online_protocol
    from cinav.simulate.optical_walk import simulate_walk

    simulate_walk(walk_no, folder, travels=6, seed=seed)
    walk = read_walk(folder)
    res = run_online_protocol(walk, path=walk_no)
    out = res.as_dict() | {"by_feature": _online_by_feature(walk, walk_no, res)}
    return out, _walk_figures(walk, walk_no, res, seed)


def _gardens_point(quick: bool, data_dir: Path | None) -> dict[str, Any]:
    root = data_path(data_dir, "places", "gardens_point_walking")
    if root is None or not (root / "day_left").is_dir():
        where = f"under {data_dir}" if data_dir is not None else "(no data folder given)"
        return {"skipped": f"GardensPoint not found {where} (optional)"}
    from cinav.datasets.image_sequence import read_traversals
    from cinav.places.evaluate import evaluate_traversals

    trav = read_traversals(root)
    frames = {n: trav[n].to_array() for n in ("day_left", "day_right", "night_right")}
    pairs = (("day_left", "day_right"), ("day_right", "night_right"))
    rows = []
    for method, flt in GP_RUNS[:5] if quick else GP_RUNS:
        row: dict[str, Any] = {"method": method, "filter": flt or "—"}
        for ref, qry in pairs:
            r = evaluate_traversals(frames[ref], frames[qry], method=method, filter=flt)
            row[f"{ref}→{qry}"] = r.recall_at_1
            row[f"{ref}→{qry} ms"] = r.ms_per_query
        rows.append(row)
    return {"root": str(root), "tolerance": 2, "rows": rows}


def _robot_sections(quick: bool, seed: int) -> tuple[dict[str, Any], list[str], dict[str, bytes]]:
    """2.3.2 on the robot (simulated lab) and C.4.1's recognition area; figures 2.4/2.7,
    2.6/2.9 and C.12."""
    from cinav.places.recognition_area import area_poses, recognition_area
    from cinav.places.robot_runs import THESIS, RobotExperimentConfig, run_robot_experiment
    from cinav.viz import png_bytes
    from cinav.viz.places import (
        lab_paths_figure,
        recognition_area_figure,
        robot_staircase_figure,
    )

    paths = ("straight",) if quick else ("straight", "x")
    runs = 1 if quick else 5
    results: dict[str, Any] = {}
    figures: dict[str, bytes] = {}
    rows = []
    experiments = {}
    t0 = time.perf_counter()
    for path in paths:
        res = run_robot_experiment(RobotExperimentConfig(path=path, runs=runs), seed=seed)
        experiments[path] = res
        results[path] = res.as_dict()
        figures[f"robot_staircase_{path}.png"] = png_bytes(
            robot_staircase_figure(res, title=f"{path}:")
        )
        for kind in res.runs:
            for recall in res.runs[kind]:
                sm = res.summary(kind, recall)
                rows.append({"path": path, "map": kind, "recall": recall} | sm)
        rows.append({"path": path, "map": "thesis", "recall": "(robot)",
                     "views": THESIS[path]["positions"], "fps": THESIS[path]["fps"]})  # fmt: skip
    if not quick:
        figures["robot_paths.png"] = png_bytes(lab_paths_figure(experiments))
    results["seconds"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if quick:
        area = recognition_area(area_poses()[:1], step_m=0.1, heading_offsets_deg=(0.0,))
    else:
        area = recognition_area(
            area_poses(), step_m=0.02, heading_offsets_deg=(0.0, 5.0), grid_poses=1
        )
    results["recognition_area"] = area.as_dict() | {"seconds": time.perf_counter() - t0}
    if not quick:
        figures["recognition_area.png"] = png_bytes(recognition_area_figure(area))
    area_rows = [{"method": k} | v for k, v in area.summary().items()]
    for r in area_rows:
        for key in ("along", "across"):
            q = r[f"{key}_q25_q75_m"]
            lo, hi = r[f"{key}_range_m"]
            med = 100 * r[f"{key}_median_m"]
            r[key] = f"{med:.0f} cm [{100 * q[0]:.0f}–{100 * q[1]:.0f}; "
            r[key] += f"{100 * lo:.0f}–{100 * hi:.0f}]"
    cfg = RobotExperimentConfig()
    md = [
        "### 2.3.2 on the robot: the laboratory paths (simulated)",
        "",
        f"Map run then {runs} test run(s) at {cfg.speed_mm_s:.0f} mm/s, {cfg.fps:g} frames/s, "
        f"a map view every {cfg.spacing_m:g} m of odometry (fixed) or whenever no view "
        f"recognises the frame (unsupervised, 2.3.1). Strict: tolerance 0; tolerant: "
        f"{cfg.tolerance:g} of the pixels may violate. **Counting as the thesis does**: "
        "correct, wrong and multiple are fractions of the frames that recognised something "
        "(they add up to 1); *none* is the fraction of all frames, reported apart. fps: "
        "Localiser.step on this machine (binarise + recall, no rendering); the thesis: ≈ 3 fps "
        "(2.6 on the X) on the robot's 400 MHz CPU, capture included. Thesis: "
        f"{THESIS['fractions']}.",
        "",
        table(
            rows,
            [
                ("path", "path"),
                ("map", "map"),
                ("recall", "recall"),
                ("views", "views"),
                ("correct", "correct"),
                ("wrong", "wrong"),
                ("multiple", "multiple"),
                ("none", "none (of all)"),
                ("worst_wrong", "worst wrong"),
                ("worst_multiple", "worst multiple"),
                ("fps", "fps"),
            ],
        ),
        "",
        "Figures 2.4/2.7 and 2.6/2.9: "
        + ("" if quick else "![paths](robot_paths.png) ")
        + " ".join(f"![{p}](robot_staircase_{p}.png)" for p in paths),
        "",
        "### C.4.1: the recognition area of one stored view (simulated, figure C.12)",
        "",
        f"{len({a.pose for a in area.areas})} stored poses along walk 02's route (lab, "
        f"corridors, halls); queries every {100 * float(area.offsets_m[1] - area.offsets_m[0]):.0f}"
        " cm forward, backward, left and right up to 50 cm; radius = the farthest recognised "
        "point (the thesis's rule), median [quartiles; range] over the poses. Thesis: "
        '"more robust against displacements along the optical axis than lateral '
        'translations … an elliptical form … radii … between 10 and 70 cm". HOG: recognised '
        "when nearer than the median distance to the views 60 cm away.",
        "",
        table(
            area_rows,
            [
                ("method", "recall @ heading offset"),
                ("poses", "poses"),
                ("along", "along the axis"),
                ("across", "across the axis"),
                ("along_gt_across", "share along > across"),
            ],
        ),
        "",
        "" if quick else "![recognition area](recognition_area.png)",
        "",
    ]
    return results, md, figures


def run_places_chapter(
    *, seed: int = 0, quick: bool = False, data_dir: Path | None = None
) -> ChapterResult:
    """Run the chapter-2 experiments; see the module docstring.

    ``quick``: walk 1 only, 3 travels of 150 frames, 3 EIHA runs, five GardensPoint methods.
    Full: walks 1 and 4 (constant and changing light), six full travels, 10 EIHA runs.
    ``data_dir``: root of the optional real data; the GardensPoint rows run when it holds
    ``places/gardens_point_walking/day_left``.
    """
    walks = (1,) if quick else (1, 4)
    results: dict[str, Any] = {}
    figures: dict[str, bytes] = {}
    md = ["## Topological visual localisation (thesis chapter 2)", ""]
    with tempfile.TemporaryDirectory(prefix="cinav-places-") as tmp:
        for w in walks:
            sec = _walk_sections(w, Path(tmp) / f"walk{w:02d}", quick, seed)
            figures |= sec.pop("figures")
            results[f"walk_{w:02d}"] = {k: v for k, v in sec.items() if not k.endswith("_markdown")}
            lham_rows = [{"recall": "strict", **r} for r in sec["lham"]["strict"]] + [
                {"recall": "tolerance 0.5", **r} for r in sec["lham"]["tolerance_0.5"]
            ]
            md += [
                f"### Simulated walk {w:02d}",
                "",
                f"**2.3 dual-LHAM view memory** (map: a view every 60 cm of travel 1). "
                f"Thesis: {THESIS_LHAM}.",
                "",
                table(
                    lham_rows,
                    [
                        ("recall", "recall"),
                        ("travel", "travel"),
                        ("correct", "correct"),
                        ("wrong", "wrong"),
                        ("multiple", "multiple"),
                        ("none", "none"),
                        ("rank1_correct", "least-violation top-1"),
                        ("views_per_s", "views/s"),
                    ],
                ),
                "",
                "**2.4 convex coordinates** (tables 2.1–2.6)",
                "",
                sec["convex_markdown"],
                "",
                _landmark_markdown(w, sec["landmarks"]),
                "",
                "**2.5 unsupervised landmarks** (tables 2.7–2.8)",
                "",
                sec["online_markdown"],
                "",
                f"Staircases: ![dual LHAM](staircase_lham_walk{w:02d}.png) "
                f"![landmarks](staircase_landmarks_walk{w:02d}.png)",
                "",
                _walk_figures_markdown(w),
                "",
            ]
        if not quick:
            rows = []
            for w in (1, 2, 3, 4, 5):
                if f"walk_{w:02d}" in results:
                    d = results[f"walk_{w:02d}"]["online"]
                else:
                    d, walk_figures = _online_only(w, Path(tmp) / f"online{w:02d}", seed)
                    figures |= walk_figures
                    md += [
                        f"### Simulated walk {w:02d}: figures",
                        "",
                        _walk_figures_markdown(w),
                        "",
                    ]
                results.setdefault("tables_2_7_2_8", {})[f"walk_{w:02d}"] = d
                for kind, key, thesis in (
                    ("2.7 raw", "raw_rates", "thesis_table_2_7"),
                    ("2.8 voting filter", "filtered_rates", "thesis_table_2_8"),
                ):
                    for feat in ("dct", *ROBUST_FEATURES):
                        rates = d[key] if feat == "dct" else d["by_feature"][feat][key]
                        row = {
                            "walk": f"{w:02d}",
                            "table": kind,
                            "feature": feat,
                            "landmarks": d["n_landmarks"],
                        }
                        row |= {f"W{i + 1}": v for i, v in enumerate(rates)}
                        row["thesis"] = (
                            " / ".join(f"{v:.2f}" for v in d[thesis] or []) if feat == "dct" else ""
                        )
                        rows.append(row)
            md += [
                "### Tables 2.7 and 2.8 on the five simulated walks",
                "",
                "Landmarks: the on-line EIHA on travel 1's 10×10 DCT (2.5). Recognition: the "
                "nearest landmark in the DCT's space (the thesis), and, on the same landmark "
                "frames, in the space of HOG and of patch-normalised pixels (the "
                "illumination-robust features its conclusions ask for; walks 4–5 have "
                "changing natural light).",
                "",
                table(
                    rows,
                    [
                        ("walk", "walk"),
                        ("table", "table"),
                        ("feature", "recognition feature"),
                        ("landmarks", "landmarks"),
                    ]
                    + [(f"W{i}", f"W{i}") for i in range(1, 7)]
                    + [("thesis", "thesis W1–W6")],
                ),
                "",
            ]
    robot, robot_md, robot_figures = _robot_sections(quick, seed)
    results["robot"] = robot
    figures |= robot_figures
    md += robot_md
    gp = _gardens_point(quick, data_dir)
    results["gardens_point"] = gp
    if "skipped" in gp:
        md += ["### GardensPoint", f"Skipped: {gp['skipped']}.", ""]
    else:
        cols = [("method", "method"), ("filter", "filter")]
        for pair in ("day_left→day_right", "day_right→night_right"):
            cols += [(pair, f"{pair} recall@1"), (f"{pair} ms", "ms/query")]
        best = {
            pair: max(r[pair] for r in gp["rows"])
            for pair in ("day_left→day_right", "day_right→night_right")
        }
        md += [
            "### GardensPoint: recall@1 within ±2 frames (reference → query)",
            "",
            "Issue goal: ≥ 0.60 on both pairs with the best method. Best here: "
            + ", ".join(f"{p} {v:.3f}" for p, v in best.items())
            + ". The sequence filter's parameters were chosen once for both pairs, after "
            "looking at them (not a held-out result).",
            "",
            table(gp["rows"], cols),
            "",
        ]
        results["gardens_point"]["best"] = best
    return ChapterResult(
        name="places",
        title="Topological visual localisation (chapter 2)",
        results=results,
        summary_md="\n".join(md),
        config={"seed": seed, "quick": quick, "walks": list(walks)},
        figures=figures,
        data_note=(
            "simulated walks in the thesis's format (plus GardensPoint when present), not the "
            "thesis's recorded corridor walks"
        ),
    )
