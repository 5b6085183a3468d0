"""Soak benchmark (issue 15): long runs must keep memory flat and leak no file or temp file.

1. ToF egomotion: one simulated walk (``cinav.simulate.tof_walk``) read back with
   ``read_tof_walk``, its frames cycled forth and back (so the motion stays continuous) through
   the front class ``Egomotion.register_frame`` (what ``cinav egomotion run`` loops over):
   10 000 frames (quick: 150). Then ``run_dataset`` (the ``cinav egomotion run`` driver, with
   its result files) repeated over the walk: 100 runs (quick: 4).
2. The live optical localiser (``cinav.places.Localiser``, the thesis's DCT landmarks with the
   voting filter): a 100-place map of one simulated travel, then another travel's frames cycled
   forth and back through ``Localiser.step``: 10 000 frames (quick: 300).
3. Hose transport: closed-loop episodes (``cinav.hose.run_episodes``) with a short time limit,
   in batches whose records are dropped: 1000 episodes (quick: 6).

The full run takes about 12 minutes on two cores (38 ms a frame, 0.3 s an episode);
``--quick`` about half a minute.

Every section samples the process's resident memory (psutil, else ``/proc/self/status``), its
open file descriptors (``/proc/self/fd``) and the files in a private temporary folder (the
process's ``tempfile.tempdir``, so other programs' temporary files do not count). Goal: RSS
growth ≤ 5 % from the end of warm-up (the first tenth of the work) to the end, the same number
of descriptors at the end as after warm-up, and no temporary file left.

The path of the front class grows by design (two 4×4 poses a frame, ~0.5 kB); the report
gives the RSS slope per 1000 frames beside the growth so a leak can be told from it.

    python benchmarks/soak.py [--quick] [--json PATH] [--seed N] [--only SECTION]

``--only egomotion|run_dataset|localiser|hose`` runs one section (at full size unless
``--quick``).
"""

from __future__ import annotations

import gc
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from _common import load_note, machine_info, make_parser, print_machine, print_table, write_json

RSS_GROWTH_LIMIT = 0.05


def rss_bytes() -> int:
    """Resident set size of this process (psutil if installed, else /proc/self/status)."""
    try:
        import psutil

        return int(psutil.Process().memory_info().rss)
    except ImportError:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    raise RuntimeError("cannot read the resident set size")


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def temp_entries(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


class Sampler:
    """RSS and descriptor samples every ``every`` units of work, with the warm-up mark."""

    def __init__(self, name: str, total: int, every: int, warmup: int) -> None:
        self.name, self.total, self.every, self.warmup = name, total, every, warmup
        self.samples: list[tuple[int, int, int]] = []  # (done, rss, fds)
        self.t0 = time.perf_counter()

    def __call__(self, done: int) -> None:
        if done == self.warmup or done % self.every == 0 or done == self.total:
            gc.collect()
            self.samples.append((done, rss_bytes(), open_fds()))

    def report(self, unit: str, temp_before: set[str], temp_after: set[str]) -> dict[str, Any]:
        seconds = time.perf_counter() - self.t0
        warm = next(s for s in self.samples if s[0] >= self.warmup)
        end = self.samples[-1]
        after = np.array([s for s in self.samples if s[0] >= self.warmup], dtype=np.float64)
        slope = float(np.polyfit(after[:, 0], after[:, 1], 1)[0]) * 1000 if len(after) > 2 else 0.0
        growth = (end[1] - warm[1]) / warm[1]
        leaked = sorted(temp_after - temp_before)
        ok = growth <= RSS_GROWTH_LIMIT and end[2] <= warm[2] and not leaked
        return {
            "section": self.name,
            "unit": unit,
            "done": end[0],
            "warmup": self.warmup,
            "seconds": seconds,
            "rss_warm_bytes": warm[1],
            "rss_end_bytes": end[1],
            "rss_max_bytes": int(after[:, 1].max()),
            "rss_growth": growth,
            "rss_slope_bytes_per_1000": slope,
            "fds_start": self.samples[0][2],
            "fds_warm": warm[2],
            "fds_end": end[2],
            "temp_files_leaked": leaked,
            "status": "PASS" if ok else "MISS",
            "samples": self.samples,
        }


def _cycle(n_frames: int) -> Iterator[int]:
    """0, 1, …, n−1, n−2, …, 1, 0, 1, … : the walk forth and back, never a jump."""
    k, step = 0, 1
    while True:
        yield k
        if not 0 <= k + step < n_frames:
            step = -step
        k += step


def soak_egomotion(walk_dir: Path, frames: int, seed: int, tmp: Path) -> dict[str, Any]:
    from cinav.datasets.tof_walk import read_tof_walk
    from cinav.egomotion import Egomotion, EgomotionConfig

    walk = read_tof_walk(walk_dir)
    ego = Egomotion(EgomotionConfig(method="es", seed=seed))
    sampler = Sampler("egomotion frames", frames, max(1, frames // 20), max(1, frames // 10))
    before = temp_entries(tmp)
    index = _cycle(len(walk))
    degenerate = 0
    for done in range(1, frames + 1):
        f = walk[next(index)]
        step = ego.register_frame((f.amplitude, f.distance, f.x, f.y, f.z))
        degenerate += bool(step.degenerate)
        sampler(done)
    out = sampler.report("frames", before, temp_entries(tmp))
    out["degenerate_frames"] = degenerate
    out["ms_per_frame"] = 1000 * out["seconds"] / frames
    return out


def soak_run_dataset(walk_dir: Path, runs: int, tmp: Path) -> dict[str, Any]:
    from cinav.egomotion import run_dataset

    out_dir = tmp / "runs"
    out_dir.mkdir()
    sampler = Sampler("egomotion run_dataset", runs, 1, max(1, runs // 10))
    before = temp_entries(tmp)
    stray: list[str] = []
    for done in range(1, runs + 1):
        est, summary = out_dir / "estimate.txt", out_dir / "summary.json"
        run_dataset(walk_dir, {"method": "besl"}, est, summary_out=summary)
        names = sorted(p.name for p in out_dir.iterdir())
        stray += [n for n in names if n.startswith(".") or n.endswith(".tmp")]
        for p in out_dir.iterdir():
            p.unlink()
        sampler(done)
    out = sampler.report("runs", before, temp_entries(tmp))
    out["stray_files_beside_outputs"] = sorted(set(stray))
    if stray:
        out["status"] = "MISS"
    return out


def soak_hose(episodes: int, batch: int, seed: int, tmp: Path) -> dict[str, Any]:
    from cinav.hose.episode import EpisodeConfig, run_episodes

    config = EpisodeConfig(time_limit_s=3.0)
    sampler = Sampler("hose episodes", episodes, batch, batch)
    before = temp_entries(tmp)
    done, goal = 0, 0
    while done < episodes:
        n = min(batch, episodes - done)
        summary = run_episodes(config, n, seed + done)
        goal += sum(bool(r["goal_reached"]) for r in summary["records"])
        del summary
        done += n
        sampler(done)
    out = sampler.report("episodes", before, temp_entries(tmp))
    out["episodes_reaching_goal"] = goal
    return out


def _section_notes(sections: list[dict[str, Any]]) -> list[str]:
    notes = []
    for s in sections:
        if s["section"] == "egomotion frames":
            notes.append(f"egomotion: {s['ms_per_frame']:.1f} ms per frame, "
                         f"{s['degenerate_frames']} degenerate steps (the walk cycled forth and "
                         "back)")  # fmt: skip
        elif s["section"] == "live localiser frames":
            notes.append(f"localiser: {s['ms_per_frame']:.2f} ms per frame, "
                         f"{s['answered_fraction']:.2f} of the frames answered")  # fmt: skip
        elif s["section"] == "hose episodes":
            notes.append(
                f"hose: {s['episodes_reaching_goal']} of {s['done']} episodes reached the goal "
                "within their 3 s limit (a soak, not a success rate)"
            )
    return notes


def soak_localiser(frames: int, seed: int, tmp: Path) -> dict[str, Any]:
    from cinav.places.localiser import Localiser, build_map
    from cinav.simulate.optical_walk import simulate_travel

    ref = simulate_travel(1, travel=1, seed=seed, max_frames=200)
    qry = simulate_travel(1, travel=2, seed=seed, max_frames=120)
    place_map = build_map([ref.frames[i] for i in range(200)], "dct", every=2)
    queries = [qry.frames[i] for i in range(120)]
    loc = Localiser(place_map, filter="vote")
    sampler = Sampler("live localiser frames", frames, max(1, frames // 20), max(1, frames // 10))
    before = temp_entries(tmp)
    index = _cycle(len(queries))
    answered = 0
    for done in range(1, frames + 1):
        answered += loc.step(queries[next(index)]).place >= 0
        sampler(done)
    out = sampler.report("frames", before, temp_entries(tmp))
    out["answered_fraction"] = answered / frames
    out["ms_per_frame"] = 1000 * out["seconds"] / frames
    return out


SECTIONS = ("egomotion", "run_dataset", "localiser", "hose")


def run(quick: bool, seed: int, only: str | None = None) -> dict[str, Any]:
    from cinav.simulate.tof_walk import simulate_tof_walk

    info = machine_info()
    print_machine(info)
    load_start = info["load_average_at_start"]
    sizes = (
        {"frames": 150, "runs": 4, "views": 300, "episodes": 6, "batch": 2}
        if quick
        else {"frames": 10_000, "runs": 100, "views": 10_000, "episodes": 1000, "batch": 10}
    )
    # a private temporary folder: leaks are counted there, not among other programs' files
    tmp = Path(tempfile.mkdtemp(prefix="cinav-soak-"))
    tempfile.tempdir = str(tmp / "tmp")
    (tmp / "tmp").mkdir()
    sections: list[dict[str, Any]] = []
    try:
        walk_dir = simulate_tof_walk("125", "cw", tmp / "walk", seed, max_frames=12)
        steps: list[tuple[str, Callable[[], dict[str, Any]]]] = [
            ("egomotion", lambda: soak_egomotion(walk_dir, sizes["frames"], seed, tmp / "tmp")),
            ("run_dataset", lambda: soak_run_dataset(walk_dir, sizes["runs"], tmp / "tmp")),
            ("localiser", lambda: soak_localiser(sizes["views"], seed, tmp / "tmp")),
            ("hose", lambda: soak_hose(sizes["episodes"], sizes["batch"], seed, tmp / "tmp")),
        ]
        for name, step in steps:
            if only is None or name == only:
                sections.append(step())
    finally:
        tempfile.tempdir = None
        shutil.rmtree(tmp, ignore_errors=True)

    def mb(n: float) -> str:
        return f"{n / 1e6:.1f}"

    rows = [
        [
            s["section"],
            f"{s['done']} {s['unit']}",
            f"{s['seconds']:.1f}",
            mb(s["rss_warm_bytes"]),
            mb(s["rss_end_bytes"]),
            f"{100 * s['rss_growth']:+.2f} %",
            mb(s["rss_slope_bytes_per_1000"]),
            f"{s['fds_warm']} → {s['fds_end']}",
            str(len(s["temp_files_leaked"])),
            s["status"],
        ]
        for s in sections
    ]
    print_table(
        "Soak: RSS growth ≤ 5 % after warm-up, no descriptor or temporary-file leak",
        [
            "section",
            "work",
            "s",
            "RSS warm MB",
            "RSS end MB",
            "growth",
            "MB / 1000",
            "fds warm → end",
            "temp leaked",
            "status",
        ],
        rows,
        notes=[
            "warm-up: the first tenth of the work; 'MB / 1000': RSS slope after warm-up per "
            "1000 units of work",
            *_section_notes(sections),
            load_note(load_start),
        ],
    )
    for s in sections:
        del s["samples"][1:-1]  # keep the JSON short: first and last sample
    return {
        "benchmark": "soak",
        "quick": quick,
        "seed": seed,
        "sizes": sizes,
        "machine": info,
        "sections": sections,
        "goal": {
            "rss_growth_limit": RSS_GROWTH_LIMIT,
            "status": "PASS" if all(s["status"] == "PASS" for s in sections) else "MISS",
        },
    }


def main(argv: list[str] | None = None) -> int:
    parser = make_parser(__doc__.splitlines()[0])
    parser.add_argument("--only", choices=SECTIONS, help="run this section only")
    args = parser.parse_args(argv)
    payload = run(args.quick, args.seed, args.only)
    if args.json:
        write_json(args.json, payload)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
