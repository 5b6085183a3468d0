"""The CLI's bad-input contract (issue 15), one row per class of hostile input.

Every row builds its bad input in ``tmp_path``, runs ``cinav`` and checks: the exit code (1
for a bad input, 2 for a usage error), one stderr line ``cinav: error: …`` naming the file or
option, no traceback, and that nothing under ``tmp_path`` was written or changed (every file's
hash and every folder are compared before and after). Inputs are tiny (3-frame walks), and
rows that could hang run in a subprocess with a timeout.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import struct
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from cinav.cli import main

LONG = "a" * 300  # a name over 255 bytes


# --- tiny data, simulated once ---------------------------------------------------------------


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("data")
    cmds = {
        "walk2": ["simulate", "optical-walk", "--walk", "1", "--travels", "2", "--max-frames", "3"],
        "walk1": ["simulate", "optical-walk", "--walk", "1", "--travels", "1", "--max-frames", "3"],
        "tof": ["simulate", "tof-walk", "--room", "125", "--path", "cw", "--max-frames", "3"],
    }
    for name, argv in cmds.items():
        assert main([*argv, "--out", str(root / name)]) == 0, name
    return {name: root / name for name in cmds}


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst, symlinks=True)
    return dst


def _bmp_header(width: int, height: int) -> bytes:
    """An 8-bit BMP whose header claims ``width`` × ``height`` pixels (the pixels are absent)."""
    info = struct.pack("<IiiHHIIiiII", 40, width, height, 1, 8, 0, 0, 2835, 2835, 256, 0)
    return b"BM" + struct.pack("<IHHI", 54 + 1024, 0, 0, 54 + 1024) + info + b"\0" * 1024


def _tum(path: Path, rows: list[str]) -> Path:
    path.write_text("".join(r + "\n" for r in rows))
    return path


def _tum_rgbd(folder: Path, listing: bytes) -> Path:
    (folder / "depth").mkdir(parents=True)
    from PIL import Image

    Image.new("I;16", (4, 3)).save(folder / "depth" / "0.png")
    (folder / "depth.txt").write_bytes(listing)
    return folder


def _sevenscenes(folder: Path, intrinsics: str | None) -> Path:
    import numpy as np
    from PIL import Image

    (folder / "depth").mkdir(parents=True)
    for i in range(2):
        Image.fromarray(np.full((480, 640), 1000, np.uint16)).save(
            folder / "depth" / f"frame-{i:06d}.depth.png"
        )
        (folder / "depth" / f"frame-{i:06d}.pose.txt").write_text(
            "1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
        )
    if intrinsics is not None:
        (folder / "camera-intrinsics.txt").write_text(intrinsics)
    return folder


_SPEC = "experiment: eiha-count\ngrid:\n  alpha: [1]\n"

_BOMB = (
    "a: &a [1,1,1,1,1,1,1,1,1]\nb: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]\n"
    "c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]\nd: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]\n"
    "e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]\nf: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]\n"
    "g: [*f,*f,*f,*f,*f,*f,*f,*f,*f]\n"
)


def _write(path: Path, text: str | bytes) -> Path:
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


# --- the rows --------------------------------------------------------------------------------

Build = Callable[[Path, dict[str, Path]], list[str]]


@dataclass(frozen=True)
class Row:
    id: str
    build: Build
    names: str  # what the error line must name (a file, an option)
    code: int = 1
    subprocess: bool = False
    xfail: str | None = None
    root_skip: bool = False  # the bad input means nothing to root (permissions)


def _places_map(t, d) -> Path:
    """A saved map of travel 1 (built outside ``tmp_path``'s snapshot: under ``t / "w"``)."""
    w = _walk2(t, d)
    assert main(["places", "map", str(w / "01"), "--every", "1", "--out", str(w / "m.npz")]) == 0
    return w / "m.npz"


def _walk2(t, d, name="w"):
    return _copy(d["walk2"], t / name)


def _tof(t, d, name="t"):
    return _copy(d["tof"], t / name)


def _lham(w: Path) -> list[str]:
    return ["places", "evaluate", str(w), "--protocol", "lham"]


def _pair(a: Path, b: Path | None = None) -> list[str]:
    return ["places", "evaluate", "--reference", str(a), "--query", str(b or a)]


def _posiciones(t, d, edit: Callable[[Path], None]):
    w = _walk2(t, d)
    edit(w / "01" / "posiciones.txt")
    return _lham(w)


def _replace_by(kind: str) -> Callable[[Path], None]:
    def edit(p: Path) -> None:
        p.unlink()
        if kind == "dangling":
            p.symlink_to(p.parent / "nowhere.txt")
        elif kind == "folder":
            p.mkdir()
        elif kind == "fifo":
            os.mkfifo(p)
        elif kind == "loop":
            p.symlink_to(p.name)

    return edit


def _line2(text: str) -> Callable[[Path], None]:
    def edit(p: Path) -> None:
        lines = p.read_text().splitlines()
        lines[1] = text
        p.write_text("\n".join(lines) + "\n")

    return edit


def _bomb_image(t, d):
    w = _walk2(t, d)
    (w / "01" / "imagen_0002.bmp").write_bytes(_bmp_header(60000, 60000))
    return _lham(w)


def _bomb_image_folder(t, d):
    f = t / "imgs"
    f.mkdir()
    shutil.copy(d["walk2"] / "01" / "imagen_0001.bmp", f / "a.bmp")
    (f / "b.bmp").write_bytes(_bmp_header(60000, 60000))
    return _pair(f)


def _loop_image(t, d):
    w = _walk2(t, d)
    _replace_by("loop")(w / "01" / "imagen_0003.bmp")
    return _lham(w)


def _loop_image_folder(t, d):
    f = t / "imgs"
    f.mkdir()
    shutil.copy(d["walk2"] / "01" / "imagen_0001.bmp", f / "a.bmp")
    (f / "b.png").symlink_to("b.png")
    return _pair(f)


def _tof_dat(kind: str) -> Build:
    def build(t, d):
        w = _tof(t, d)
        if kind == "mode000":
            (w / "distancias.dat").chmod(0)
        else:
            _replace_by(kind)(w / "distancias.dat")
        return ["egomotion", "run", str(w), "--out", str(t / "o.tum")]

    return build


def _tof_poses(text: str, name: str = "posiciones.txt") -> Build:
    def build(t, d):
        w = _tof(t, d)
        _line2(text)(w / name)
        return ["egomotion", "run", str(w), "--out", str(t / "o.tum")]

    return build


def _seven(intrinsics: str | None, edit: Callable[[Path], None] | None = None) -> Build:
    def build(t, d):
        s = _sevenscenes(t / "seq", intrinsics)
        if edit is not None:
            edit(s / "camera-intrinsics.txt")
        return ["egomotion", "run", str(s), "--out", str(t / "o.tum")]

    return build


def _tum_listing(listing: bytes) -> Build:
    def build(t, d):
        s = _tum_rgbd(t / "seq", listing)
        return ["egomotion", "run", str(s), "--out", str(t / "o.tum")]

    return build


_A = ["1.0 0 0 0 0 0 0 1", "2.0 0.1 0 0 0 0 0 1", "3.0 0.2 0 0 0 0 0 1"]


def _evaluate(est_rows: list[str], *extra: str, ref_rows: list[str] = _A) -> Build:
    def build(t, d):
        ref = _tum(t / "ref.tum", ref_rows)
        est = _tum(t / "est.tum", est_rows)
        return ["egomotion", "evaluate", "--reference", str(ref), "--estimate", str(est), *extra]

    return build


def _sweep(spec: str | bytes, *extra: str, out: str = "S") -> Build:
    def build(t, d):
        s = _write(t / "s.yaml", spec)
        return ["sweep", str(s), "--out", str(t / out), *extra]

    return build


def _hose(*extra: str, config: str | bytes | None = None) -> Build:
    def build(t, d):
        argv = ["hose", "simulate", "-n", "1", "--time-limit", "0.2", "--out", str(t / "H")]
        if config is not None:
            argv += ["--config", str(_write(t / "c.yaml", config))]
        return [*argv, *extra]

    return build


def _places_config(config: str | bytes) -> Build:
    def build(t, d):
        w = _walk2(t, d)
        return [*_pair(w / "01"), "--config", str(_write(t / "c.yaml", config))]

    return build


def _places_json(where: Callable[[Path, Path], Path]) -> Build:
    def build(t, d):
        w = _walk2(t, d)
        return [*_pair(w / "01"), "--json", str(where(t, w))]

    return build


def _places_json_is_config(t, d):
    w = _walk2(t, d)
    cfg = _write(t / "r.config.yaml", "method: pixels\n")
    return [*_pair(w / "01"), "--config", str(cfg), "--json", str(t / "r.json")]


def _egomotion_json_is_input(t, d):
    ref = _tum(t / "ref.tum", _A)
    return [
        "egomotion",
        "evaluate",
        "--reference",
        str(ref),
        "--estimate",
        str(ref),
        "--json",
        str(ref),
    ]


def _hose_out(make: Callable[[Path], Path]) -> Build:
    def build(t, d):
        return ["hose", "simulate", "-n", "1", "--time-limit", "0.2", "--out", str(make(t))]

    return build


def _hose_config_in_out(t, d):
    out = t / "H"
    out.mkdir()
    cfg = _write(out / "config.yaml", "loss: 0.0\n")
    return ["hose", "simulate", "-n", "1", "--out", str(out), "--config", str(cfg), "--loss", "0.5"]


def _sweep_spec_in_out(t, d):
    out = t / "S"
    out.mkdir()
    s = _write(out / "spec.yaml", _SPEC)
    return ["sweep", str(s), "--out", str(out)]


def _reproduce_out(make: Callable[[Path], Path]) -> Build:
    def build(t, d):
        return ["reproduce", "--out", str(make(t)), "--only", "lattice", "--quick", "-j", "1"]

    return build


def _mkdirs(*parts: str) -> Callable[[Path], Path]:
    def make(t: Path) -> Path:
        (t.joinpath(*parts)).mkdir(parents=True)
        return t / parts[0]

    return make


def _file(name: str) -> Callable[[Path], Path]:
    def make(t: Path) -> Path:
        return _write(t / name, "x\n")

    return make


def _no_reference(t, d):
    w = _tof(t, d)
    (w / "poses_true.txt").unlink()
    return [
        "egomotion",
        "run",
        str(w),
        "--out",
        str(t / "o.tum"),
        "--reference-out",
        str(t / "r.tum"),
    ]


ROWS = [
    # output path unwritable / a folder / an input / a later output
    Row(
        "out-missing-folder-egomotion",
        lambda t, d: ["egomotion", "run", str(_tof(t, d)), "--out", str(t / "nosuch" / "o.tum")],
        "nosuch",
    ),
    Row(
        "out-is-input-egomotion",
        lambda t, d: [
            "egomotion",
            "run",
            str(_tof(t, d)),
            "--out",
            str(t / "t" / "posiciones.txt"),
        ],
        "posiciones.txt",
    ),
    Row("out-later-reference-out", _no_reference, "reference"),
    Row(
        "out-is-input-egomotion-evaluate",
        _egomotion_json_is_input,
        "--json",
    ),
    Row(
        "out-missing-folder-egomotion-evaluate",
        _evaluate(_A, "--json", "nosuch/x.json"),
        "--json",
    ),
    Row("out-is-input-places", _places_json(lambda t, w: w / "01" / "posiciones.txt"), "--json"),
    Row("out-is-folder-places", _places_json(lambda t, w: w), "--json"),
    Row("out-missing-folder-places", _places_json(lambda t, w: t / "nosuch" / "r.json"), "--json"),
    Row("out-config-sidecar-is-input-places", _places_json_is_config, "--json"),
    Row("out-is-file-hose", _hose_out(_file("f")), "--out"),
    Row("out-missing-parent-hose", _hose_out(lambda t: t / "nosuch" / "H"), "--out"),
    Row("out-file-is-folder-hose", _hose_out(_mkdirs("H", "summary.json")), "summary.json"),
    Row("out-config-is-input-hose", _hose_config_in_out, "--out"),
    Row("out-is-file-sweep", _sweep(_SPEC, out="s.yaml"), "--out"),
    Row("out-missing-parent-sweep", _sweep(_SPEC, out="nosuch/S"), "--out"),
    Row("out-spec-is-input-sweep", _sweep_spec_in_out, "--out"),
    Row("out-file-is-folder-reproduce", _reproduce_out(_mkdirs("R", "index.html")), "index.html"),
    Row("out-missing-parent-reproduce", _reproduce_out(lambda t: t / "nosuch" / "R"), "--out"),
    # image headers
    Row("image-bomb-travel", _bomb_image, "imagen_0002.bmp"),
    Row("image-bomb-folder", _bomb_image_folder, "b.bmp"),
    # odd files
    Row("symlink-loop-frame", _loop_image, "imagen_0003.bmp"),
    Row("symlink-loop-image-folder", _loop_image_folder, "b.png"),
    Row("dat-mode-000", _tof_dat("mode000"), "distancias.dat", root_skip=True),
    Row("dat-fifo", _tof_dat("fifo"), "distancias.dat"),
    Row("dat-folder", _tof_dat("folder"), "distancias.dat"),
    Row("long-name-places-reference", lambda t, d: _pair(t / LONG), LONG[:50]),
    Row("long-name-places-walk", lambda t, d: _lham(t / LONG), LONG[:50]),
    Row("long-name-places-json", _places_json(lambda t, w: t / (LONG + ".json")), "--json"),
    Row("long-name-hose-out", _hose_out(lambda t: t / LONG), "--out"),
    Row(
        "long-name-sweep-spec",
        lambda t, d: ["sweep", str(t / LONG), "--out", str(t / "S")],
        LONG[:50],
    ),
    Row("long-name-sweep-out", _sweep(_SPEC, out=LONG), "--out"),
    Row(
        "long-name-reproduce-data",
        lambda t, d: ["reproduce", "--out", str(t / "R"), "--data", str(t / LONG)],
        "--data",
    ),
    Row(
        "long-name-egomotion-evaluate",
        lambda t, d: [
            "egomotion",
            "evaluate",
            "--reference",
            str(t / LONG),
            "--estimate",
            str(t / "x.tum"),
        ],
        LONG[:50],
    ),
    Row(
        "long-name-tof-walk-out",
        lambda t, d: [
            "simulate",
            "tof-walk",
            "--room",
            "125",
            "--path",
            "cw",
            "--max-frames",
            "2",
            "--out",
            str(t / LONG),
        ],
        LONG[:50],
    ),
    Row(
        "long-name-optical-walk-out",
        lambda t, d: [
            "simulate",
            "optical-walk",
            "--walk",
            "1",
            "--travels",
            "1",
            "--max-frames",
            "2",
            "--out",
            str(t / LONG),
        ],
        LONG[:50],
    ),
    Row(
        "long-name-egomotion-dataset",
        lambda t, d: ["egomotion", "run", str(t / LONG), "--out", str(t / "o.tum")],
        LONG[:50],
    ),
    # non-UTF-8 bytes
    Row(
        "latin1-sweep-spec", _sweep(b"experiment: eiha-count\ngrid:\n  alpha: [1\xe9]\n"), "s.yaml"
    ),
    Row("latin1-tum-depth-txt", _tum_listing(b"0.0 depth/0.png\n# caf\xe9\n"), "depth.txt"),
    Row(
        "latin1-posiciones",
        lambda t, d: _posiciones(t, d, lambda p: p.write_bytes(p.read_bytes() + b"% caf\xe9\n")),
        "posiciones.txt",
    ),
    Row("latin1-hose-config", _hose(config=b"loss: 0.1 # caf\xe9\n"), "c.yaml"),
    Row("latin1-places-config", _places_config(b"method: pixels # caf\xe9\n"), "c.yaml"),
    # YAML tags on bad values
    Row("yaml-tag-sweep", _sweep("experiment: !!int room\n"), "s.yaml"),
    Row("yaml-tag-hose", _hose(config="loss: !!float nope\n"), "c.yaml"),
    Row("yaml-tag-places", _places_config("tolerance: !!int x\n"), "c.yaml"),
    # huge numbers
    Row("odometry-1e300", lambda t, d: _posiciones(t, d, _line2("2 1e300 0 0")), "posiciones.txt"),
    Row("odometry-1e12", lambda t, d: _posiciones(t, d, _line2("2 1e12 0 0")), "posiciones.txt"),
    Row("tof-odometry-1e12", _tof_poses("2 1e12 0 0"), "posiciones.txt"),
    Row(
        "sweep-huge-size",
        _sweep(_SPEC.replace("alpha: [1]", "n_samples: [1000000000000]")),
        "n_samples",
    ),
    Row("sweep-huge-int", _sweep(_SPEC.replace("alpha: [1]", "seed: [" + "9" * 40 + "]")), "seed"),
    Row("hose-huge-episodes", _hose("-n", "1000000000"), "episodes"),
    # out-of-range options
    Row(
        "seed-negative-optical",
        lambda t, d: [
            "simulate",
            "optical-walk",
            "--walk",
            "1",
            "--out",
            str(t / "W"),
            "--seed",
            "-1",
        ],
        "seed",
    ),
    Row(
        "seed-negative-tof",
        lambda t, d: [
            "simulate",
            "tof-walk",
            "--room",
            "125",
            "--path",
            "cw",
            "--out",
            str(t / "W"),
            "--seed",
            "-1",
        ],
        "seed",
    ),
    Row("seed-negative-hose", _hose("--seed", "-1"), "seed"),
    Row(
        "seed-negative-egomotion",
        lambda t, d: [
            "egomotion",
            "run",
            str(_tof(t, d)),
            "--out",
            str(t / "o.tum"),
            "--seed",
            "-1",
        ],
        "seed",
    ),
    Row(
        "seed-negative-reproduce",
        lambda t, d: ["reproduce", "--out", str(t / "R"), "--seed", "-1"],
        "seed",
        code=2,
    ),
    Row("sweep-workers-huge", _sweep(_SPEC, "--workers", "100000"), "--workers"),
    Row("sweep-wait-nan", _sweep(_SPEC, "--wait", "nan"), "--wait"),
    Row("sweep-wait-huge", _sweep(_SPEC, "--wait", "1e300"), "--wait"),
    Row(
        "places-tolerance-negative",
        lambda t, d: [*_pair(_walk2(t, d) / "01"), "--tolerance", "-5"],
        "tolerance",
    ),
    Row("hose-loss-above-1", _hose("--loss", "2"), "loss"),
    # intrinsics
    Row("intrinsics-fx-zero", _seven("0 0 320\n0 585 240\n0 0 1\n"), "camera-intrinsics.txt"),
    Row(
        "intrinsics-fx-negative", _seven("-585 0 320\n0 585 240\n0 0 1\n"), "camera-intrinsics.txt"
    ),
    Row("intrinsics-fx-tiny", _seven("1e-300 0 320\n0 585 240\n0 0 1\n"), "camera-intrinsics.txt"),
    # a required (or present optional) file that is a dangling link, a folder or a FIFO
    Row(
        "dangling-posiciones",
        lambda t, d: _posiciones(t, d, _replace_by("dangling")),
        "posiciones.txt",
    ),
    Row(
        "folder-posiciones", lambda t, d: _posiciones(t, d, _replace_by("folder")), "posiciones.txt"
    ),
    Row("fifo-posiciones", lambda t, d: _posiciones(t, d, _replace_by("fifo")), "posiciones.txt"),
    Row(
        "dangling-poses-true",
        lambda t, d: _lham(_replace_in(_walk2(t, d), "01/poses_true.txt", "dangling")),
        "poses_true.txt",
    ),
    Row(
        "dangling-tof-poses-true",
        lambda t, d: [
            "egomotion",
            "run",
            str(_replace_in(_tof(t, d), "poses_true.txt", "dangling")),
            "--out",
            str(t / "o.tum"),
        ],
        "poses_true.txt",
    ),
    Row(
        "dangling-intrinsics",
        _seven("585 0 320\n0 585 240\n0 0 1\n", _replace_by("dangling")),
        "camera-intrinsics.txt",
    ),
    Row(
        "fifo-intrinsics",
        _seven("585 0 320\n0 585 240\n0 0 1\n", _replace_by("fifo")),
        "camera-intrinsics.txt",
    ),
    # NaN / inf
    Row("nan-timestamp-tum", _tum_listing(b"nan depth/0.png\n"), "depth.txt"),
    Row("huge-pose-evaluate", _evaluate([_A[0], "2.0 1e300 0 0 0 0 0 1", _A[2]]), "est.tum"),
    Row("inf-pose-evaluate", _evaluate([_A[0], "2.0 inf 0 0 0 0 0 1", _A[2]]), "est.tum"),
    # degenerate runs
    Row("one-frame-evaluate", _evaluate(_A[:1], ref_rows=_A[:1]), "est.tum"),
    Row("max-difference-nan", _evaluate(_A, "--max-difference", "nan"), "max_difference"),
    Row(
        "one-frame-egomotion-run",
        lambda t, d: [
            "egomotion",
            "run",
            str(_tof(t, d)),
            "--out",
            str(t / "o.tum"),
            "--max-frames",
            "1",
        ],
        "max_frames",
    ),
    Row("lham-one-travel", lambda t, d: _lham(_copy(d["walk1"], t / "w")), "travel"),
    Row(
        "convex-one-travel",
        lambda t, d: [
            "places",
            "evaluate",
            str(_copy(d["walk1"], t / "w")),
            "--protocol",
            "convex",
        ],
        "travel",
    ),
    Row(
        "online-one-travel",
        lambda t, d: [
            "places",
            "evaluate",
            str(_copy(d["walk1"], t / "w")),
            "--protocol",
            "online",
        ],
        "travel",
    ),
    Row(
        "lham-query-travel-out-of-range",
        lambda t, d: [
            *_lham(_walk2(t, d)),
            "--config",
            str(_write(t / "c.json", '{"lham": {"query_travels": [7]}}')),
        ],
        "query_travels",
    ),
    # unbounded time (a subprocess: a regression would hang)
    Row(
        "hose-time-limit-1e300",
        _hose("--time-limit", "1e300", "--loss", "1"),
        "time_limit_s",
        subprocess=True,
    ),
    Row("hose-episodes-times-limit", _hose("-n", "100", "--time-limit", "3600"), "time_limit_s"),
    # unbounded memory
    Row("yaml-alias-bomb-sweep", _sweep(_BOMB), "s.yaml"),
    Row("yaml-alias-bomb-hose", _hose(config=_BOMB), "c.yaml"),
    Row(
        "sweep-grid-3000x3000",
        _sweep(
            "experiment: eiha-count\ngrid:\n  alpha: ["
            + ",".join(map(str, range(3000)))
            + "]\n  seed: ["
            + ",".join(map(str, range(3000)))
            + "]\n"
        ),
        "grid",
        subprocess=True,
    ),
    # scheduler address
    Row("scheduler-not-an-address", _sweep(_SPEC, "--scheduler", "not-an-address"), "--scheduler"),
    Row("scheduler-bad-port", _sweep(_SPEC, "--scheduler", "tcp://127.0.0.1:99999"), "--scheduler"),
    # saved maps and the live localiser (issue 17)
    Row(
        "places-map-out-is-an-input",
        lambda t, d: [
            "places",
            "map",
            str(_walk2(t, d) / "01"),
            "--out",
            str(t / "w" / "01" / "imagen_0001.bmp"),
        ],
        "imagen_0001.bmp",
    ),
    Row(
        "places-map-not-images",
        lambda t, d: ["places", "map", str(_tof(t, d)), "--out", str(t / "m.npz")],
        "t",
    ),
    Row(
        "places-localise-map-garbage",
        lambda t, d: [
            "places",
            "localise",
            "--map",
            str(_write(t / "m.npz", b"PK\x03\x04junk")),
            str(_walk2(t, d) / "02"),
        ],
        "m.npz",
    ),
    Row(
        "places-localise-map-is-a-folder",
        lambda t, d: ["places", "localise", "--map", str(t), str(_walk2(t, d) / "02")],
        "a folder; expected a cinav place map",
    ),
    Row(
        "places-localise-json-lines-is-a-folder",
        lambda t, d: [
            "places",
            "localise",
            "--map",
            str(_places_map(t, d)),
            str(t / "w" / "02"),
            "--json-lines",
            str(t / "w"),
        ],
        "--json-lines",
    ),
    # navigation (issue 18)
    Row(
        "navigate-a-tof-walk",
        lambda t, d: ["navigate", str(_tof(t, d)), "--out", str(t / "N")],
        "t",
    ),
    Row(
        "navigate-out-is-a-file",
        lambda t, d: ["navigate", str(_tof(t, d)), "--out", str(_write(t / "N", "x"))],
        "N",
    ),
    Row(
        "nav-walk-route",
        lambda t, d: ["simulate", "nav-walk", "--route", "spiral", "--out", str(t / "W")],
        "route",
    ),
    # the hose control station (issue 16)
    Row("station-no-source", lambda t, d: ["hose", "station"], "--sim"),
    Row(
        "station-camera-not-a-video",
        lambda t, d: [
            "hose",
            "station",
            "--camera",
            str(_write(t / "v.mp4", "not a video")),
            "--serial",
            "loop://",
        ],
        "v.mp4",
    ),
    Row("station-port", lambda t, d: ["hose", "station", "--sim", "--port", "70000"], "--port"),
    Row(
        "replay-not-json-lines",
        lambda t, d: ["hose", "replay", str(_write(t / "s.jsonl", '{"a": 1}\nnot json\n'))],
        "s.jsonl",
    ),
    Row(
        "replay-latin-1",
        lambda t, d: ["hose", "replay", str(_write(t / "s.jsonl", b"\xe9\xff\n"))],
        "s.jsonl",
    ),
    # usage errors
    Row("usage-missing-option", lambda t, d: ["hose", "simulate"], "--out", code=2),
    Row(
        "usage-not-an-int",
        lambda t, d: ["hose", "simulate", "--out", str(t / "H"), "-n", "ten"],
        "--episodes",
        code=2,
    ),
]


def _replace_in(folder: Path, rel: str, kind: str) -> Path:
    _replace_by(kind)(folder / rel)
    return folder


def _snapshot(root: Path) -> dict[str, str]:
    """Every entry under ``root``: a file's hash, a folder, a link's target, a FIFO."""
    out: dict[str, str] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = str(p.relative_to(root))
            if p.is_symlink():
                out[rel] = "link:" + os.readlink(p)
            elif p.is_dir():
                out[rel] = "dir"
            elif p.is_fifo():
                out[rel] = "fifo"
            else:
                try:
                    out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
                except PermissionError:
                    out[rel] = "unreadable"
    return out


def _run(row: Row, argv: list[str], capsys) -> tuple[int, str, str]:
    if not row.subprocess:
        code = main(argv)
        cap = capsys.readouterr()
        return code, cap.out, cap.err
    proc = subprocess.run(
        [sys.executable, "-m", "cinav", *argv], capture_output=True, text=True, timeout=60
    )
    return proc.returncode, proc.stdout, proc.stderr


def _params():
    for row in ROWS:
        marks = []
        if row.xfail:
            marks.append(pytest.mark.xfail(strict=True, reason=row.xfail))
        if row.root_skip and hasattr(os, "geteuid") and os.geteuid() == 0:
            marks.append(pytest.mark.skip(reason="root reads a file of mode 000"))
        yield pytest.param(row, id=row.id, marks=marks)


@pytest.mark.parametrize("row", list(_params()))
def test_bad_input(row: Row, data, tmp_path, capsys):
    argv = row.build(tmp_path, data)
    capsys.readouterr()
    before = _snapshot(tmp_path)
    code, out, err = _run(row, argv, capsys)
    after = _snapshot(tmp_path)
    assert "Traceback" not in out + err, err[-2000:]
    assert code == row.code, (code, err[-2000:])
    lines = [line for line in err.splitlines() if line.strip()]
    if row.code == 1:
        assert len(lines) == 1, err[-2000:]
        assert lines[0].startswith("cinav: error: "), lines[0]
        assert len(lines[0]) <= 1100
    assert row.names in err, (row.names[:60], err[-2000:])
    assert after == before, sorted(set(after.items()) ^ set(before.items()))[:10]


def test_rows_cover_every_command(data, tmp_path):
    """Every command that reads user input has rows; ids are unique."""
    assert len({r.id for r in ROWS}) == len(ROWS)
    seen = set()
    for i, row in enumerate(ROWS):
        argv = row.build(tmp_path / str(i), data) if (tmp_path / str(i)).mkdir() is None else []
        seen.add(" ".join(a for a in argv[:2] if not a.startswith(("-", "/"))))
    want = {
        "simulate optical-walk",
        "simulate tof-walk",
        "places evaluate",
        "egomotion run",
        "egomotion evaluate",
        "hose simulate",
        "sweep",
        "reproduce",
        "places map",
        "places localise",
        "navigate",
        "simulate nav-walk",
        "hose station",
        "hose replay",
    }
    assert want <= seen, want - seen


# --- results that must stay valid -----------------------------------------------------------


def _strict_json(path: Path):
    def refuse(name: str):
        raise ValueError(f"{path}: bare {name} in JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


def test_hose_summary_is_strict_json_when_no_episode_reaches_the_goal(tmp_path):
    out = tmp_path / "H"
    assert main(["hose", "simulate", "-n", "1", "--time-limit", "0.2", "--out", str(out)]) == 0
    summary = _strict_json(out / "summary.json")
    assert summary["goal_reached_rate"] == 0.0
    assert summary["time_to_goal_mean_s"] is None  # NaN (no episode reached it) as null
    _strict_json(out / "episodes.json")


def test_places_zero_queries_is_an_error():
    from cinav.errors import InputError
    from cinav.places.evaluate import evaluate_traversals

    with pytest.raises(InputError, match="nothing to evaluate"):
        evaluate_traversals([], [], method="pixels")
