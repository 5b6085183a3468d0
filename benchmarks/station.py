"""Benchmark of the hose control station (issue 16, thesis C.4.3 and figure C.18).

1. Station loop rate on ``--sim`` (the simulator, its rendered camera, perception, control,
   radio and physics on the control thread), paced at the 10 Hz camera as ``cinav hose
   station`` runs it and unpaced (as fast as it steps), each with a page attached (a WebSocket
   client that takes every frame it is sent) and without one. Goal: ≥ 10 Hz paced with a page,
   and the same rate without one.
2. End-to-end latency from a camera frame to its command on a serial link: the rig's loop
   (:class:`cinav.hose.loop.RigLoop`) on recorded frames, the radio on ``loop://`` with the
   simulated SR1 firmware reading the bytes back; from the frame's arrival to the bytes of its
   first command read back at the robots' end and executed (median; goal ≤ 100 ms).
   ``loop://`` has no air time: at the ER-400TRS's 19 200 bit/s an 8-character packet adds 4 ms.
3. Page frame latency: from the control thread's step to the page holding the frame's decoded
   message (JSON and JPEG base64: the page's sender draws the overlays and encodes), paced at
   10 Hz (median; goal ≤ 200 ms).

The page is FastAPI's in-process WebSocket client (``TestClient``), not a browser: the server's
work per page (overlay, JPEG, send) is the same; a browser's decoding and drawing is not timed.

    python benchmarks/station.py [--quick] [--json PATH] [--seed N]
"""

from __future__ import annotations

import base64
import json
import statistics
import time
from typing import Any

import numpy as np

from _common import (
    goal,
    load_note,
    machine_info,
    make_parser,
    print_machine,
    print_table,
    write_json,
)
from cinav.hose.loop import EpisodeConfig, HoseLoop, RigLoop
from cinav.hose.radio import DEFAULT_BYTE_TIME_S, SerialLink
from cinav.hose.station import Station
from cinav.hose.station.app import create_app


class _StampedStation(Station):
    """A station that notes when each step was handed to the pages (for the page latency)."""

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, **kw)
        self.stamps: dict[int, float] = {}

    def tick(self) -> Any:
        step = super().tick()
        if step is not None:
            self.stamps[step.frame] = time.monotonic()
            if step.end_reason is not None:  # keep it running: a new start
                self.handle({"type": "control", "action": "reset"})
                self.handle({"type": "control", "action": "start"})
        return step


def _station_run(seed: int, seconds: float, *, paced: bool, page: bool) -> dict[str, Any]:
    """Steps per second of the control thread over ``seconds``; page latencies if a page."""
    from fastapi.testclient import TestClient

    st = _StampedStation(HoseLoop(EpisodeConfig(), seed), mode="sim", realtime=paced)
    latencies: list[float] = []
    received = 0
    with TestClient(create_app(st, run_thread=True)) as client:
        if page:
            ws_cm = client.websocket_connect("/ws")
            ws = ws_cm.__enter__()
        st.handle({"type": "control", "action": "start"})
        time.sleep(1.0)  # warm-up
        s0, t0 = st.steps, time.monotonic()
        while time.monotonic() - t0 < seconds:
            if page:
                m = json.loads(ws.receive_text())
                if m["type"] == "frame":
                    base64.b64decode(m["image"])
                    stamp = st.stamps.get(m["frame"])
                    if stamp is not None and stamp >= t0:
                        latencies.append(1000.0 * (time.monotonic() - stamp))
                        received += 1
            else:
                time.sleep(0.05)
        rate = (st.steps - s0) / (time.monotonic() - t0)
        st.handle({"type": "control", "action": "pause"})
        if page:
            ws_cm.__exit__(None, None, None)
    return {
        "paced": paced,
        "page": page,
        "rate_hz": rate,
        "frames_received": received,
        "page_latency_median_ms": statistics.median(latencies) if latencies else None,
        "page_latency_p95_ms": float(np.percentile(latencies, 95)) if latencies else None,
    }


class _Frames:
    """Recorded frames as the global camera, looped; notes when each frame was read."""

    def __init__(self, images: list[np.ndarray]) -> None:
        self.images = images
        self.k = 0
        self.t_read = 0.0

    def read(self, timeout_s: float) -> np.ndarray:
        img = self.images[self.k % len(self.images)]
        self.k += 1
        self.t_read = time.monotonic()
        return img

    def close(self) -> None:
        pass


class _TimedLink(SerialLink):
    """``loop://`` noting when bytes are read back at the robots' end."""

    t_back: float | None = None

    def read(self, n_bytes: int | None = None, *, timeout_s: float = 0.0) -> bytes:
        data = super().read(n_bytes, timeout_s=timeout_s)
        if data and self.t_back is None:
            self.t_back = time.monotonic()
        return data


def serial_latency(seed: int, n_frames: int) -> dict[str, Any]:
    """Frame → command latency of the rig's loop on ``loop://`` (see the module docstring)."""
    sim = HoseLoop(EpisodeConfig(), seed)
    images = [sim.step().image for _ in range(60)]
    import serial

    link = _TimedLink(serial.serial_for_url("loop://", baudrate=19200, timeout=0))
    source = _Frames(images)
    loop = RigLoop(source, link, EpisodeConfig(), monitor=True)
    lat: list[float] = []
    for _ in range(n_frames):
        link.t_back = None
        executed = sum(fw.receiver.stats["executed"] for fw in loop.firmware)
        step = loop.step()
        if step.fault is not None:
            raise RuntimeError(step.fault)
        done = sum(fw.receiver.stats["executed"] for fw in loop.firmware)
        if step.commands and link.t_back is not None and done > executed:
            lat.append(1000.0 * (link.t_back - source.t_read))
    loop.close()
    air = 1000.0 * 8 * DEFAULT_BYTE_TIME_S
    return {
        "frames": n_frames,
        "frames_with_commands": len(lat),
        "latency_median_ms": statistics.median(lat) if lat else float("nan"),
        "latency_p95_ms": float(np.percentile(lat, 95)) if lat else float("nan"),
        "air_time_8_chars_ms": air,
    }


def run(quick: bool, seed: int) -> dict[str, Any]:
    seconds = 5.0 if quick else 15.0
    runs = [
        _station_run(seed, seconds, paced=paced, page=page)
        for paced in (True, False)
        for page in (True, False)
    ]
    print_table(
        f"Station loop on --sim (seed {seed}), {seconds:.0f} s each",
        ["pacing", "page", "loop Hz", "page frames/s", "page latency median ms", "p95 ms"],
        [
            [
                "10 Hz camera" if r["paced"] else "unpaced",
                "attached" if r["page"] else "none",
                f"{r['rate_hz']:.1f}",
                f"{r['frames_received'] / seconds:.1f}" if r["page"] else "—",
                f"{r['page_latency_median_ms']:.0f}" if r["page"] else "—",
                f"{r['page_latency_p95_ms']:.0f}" if r["page"] else "—",
            ]
            for r in runs
        ],
    )
    ser = serial_latency(seed, 60 if quick else 200)
    print_table(
        "Frame → command on loop:// (RigLoop, recorded frames, simulated SR1 firmware)",
        ["frames with commands", "median ms", "p95 ms", "+ air time of 8 chars"],
        [
            [
                ser["frames_with_commands"],
                f"{ser['latency_median_ms']:.1f}",
                f"{ser['latency_p95_ms']:.1f}",
                f"{ser['air_time_8_chars_ms']:.1f} ms",
            ]
        ],
    )
    paced_page, paced_none = runs[0], runs[1]
    goals = [
        goal("loop Hz, 10 Hz camera, page attached", paced_page["rate_hz"], 9.5, "Hz",
             at_least=True),
        goal("loop Hz with page / without (paced)", paced_page["rate_hz"] / paced_none["rate_hz"],
             0.95, "×", at_least=True),
        goal("frame → command median (loop://)", ser["latency_median_ms"], 100.0, "ms"),
        goal("page frame latency median", paced_page["page_latency_median_ms"], 200.0, "ms"),
    ]  # fmt: skip
    print_table(
        "Goals (issue 16)",
        ["goal", "measured", "limit", "status"],
        [
            [
                g["goal"],
                f"{g['measured']:.2f} {g['unit']}",
                f"{'≥' if g['at_least'] else '≤'} {g['limit']:g} {g['unit']}",
                g["status"],
            ]
            for g in goals
        ],
        notes=["the 10 Hz goal is checked at ≥ 9.5 Hz: the pacing itself gives 10.0 at best"],
    )
    return {"station": runs, "serial": ser, "goals": goals}


def main(argv: list[str] | None = None) -> int:
    args = make_parser(__doc__.splitlines()[0]).parse_args(argv)
    info = machine_info()
    print_machine(info)
    payload = run(args.quick, args.seed)
    payload["machine"] = info
    payload["load"] = load_note(info.get("load_average_at_start"))
    print(payload["load"])
    if args.json:
        write_json(args.json, payload)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
