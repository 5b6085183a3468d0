"""The hose control station (thesis C.4.3, figure C.18): API, page, rig, recording, replay."""

from __future__ import annotations

import base64
import json
import random
import re

import numpy as np
import pytest

pytest.importorskip("fastapi", reason="the station's web stack (pip install 'cinav[station]')")
pytest.importorskip("httpx", reason="FastAPI's TestClient needs httpx")

from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from cinav.cli import main
from cinav.hose.camera import OverheadCamera
from cinav.hose.loop import EpisodeConfig, HoseLoop, RigLoop
from cinav.hose.radio import SerialLink
from cinav.hose.station import CalibratedCamera, ReplayLoop, Station, calibrate_floor
from cinav.hose.station.app import create_app
from cinav.hose.station.sources import VideoFileSource

FAST = EpisodeConfig(settle_s=0.0)


def sim_station(tmp_path, seed=2, **kw) -> Station:
    return Station(HoseLoop(FAST, seed), mode="sim", out_dir=tmp_path, realtime=False, **kw)


def frames(ws, n):
    """The next ``n`` frame messages (replies in between are skipped)."""
    out = []
    while len(out) < n:
        m = json.loads(ws.receive_text())
        if m["type"] == "frame":
            out.append(m)
    return out


def reply(ws):
    while True:
        m = json.loads(ws.receive_text())
        if m["type"] in ("reply", "error"):
            return m


def test_page_is_served_whole_and_websocket_pushes_frames(tmp_path):
    st = sim_station(tmp_path)
    with TestClient(create_app(st, run_thread=False)) as client:
        page = client.get("/")
        assert page.status_code == 200 and "cinav hose station" in page.text
        assert re.search(r"(src|href)\s*=\s*[\"']?(https?:)?//", page.text) is None  # all local
        with client.websocket_connect("/ws") as ws:
            ws.send_text(json.dumps({"type": "control", "action": "start"}))
            assert reply(ws)["ok"]
            for _ in range(3):
                st.tick()
            got = frames(ws, 2)
        assert got[1]["frame"] > got[0]["frame"] and got[1]["image"] != got[0]["image"]
        jpeg = base64.b64decode(got[1]["image"])
        assert jpeg[:2] == b"\xff\xd8"  # a JPEG
        assert got[1]["mode"] == "sim" and len(got[1]["c"]) == 2 and len(got[1]["levels"]) == 3
        assert set(got[1]["radio"]) == {
            "sent",
            "packets",
            "repeated",
            "lost",
            "executed",
            "pending",
        }
        assert client.get("/api/frame.jpg").content[:2] == b"\xff\xd8"
    assert st._closed  # the app's shutdown closed the station


def test_parameter_change_applied_and_bad_value_keeps_the_old_one(tmp_path):
    st = sim_station(tmp_path)
    with TestClient(create_app(st, run_thread=False)) as client:
        ok = client.post("/api/command", json={"type": "params", "values": {"stretched_max": 0.2,
                         "radio_copies": 2, "leader_heading_deg": 10.0}}).json()  # fmt: skip
        assert ok["ok"] and ok["params"]["stretched_max"] == 0.2
        assert st.loop.controller.params.stretched_max == 0.2
        assert st.loop.firmware[1].params.stretched_max == 0.2
        assert st.loop.transmitter.repeats == 2
        for bad, words in [
            ({"stretched_max": 0.5}, "stretched_max < shrunk_min"),  # the loop's own check
            ({"stretched_max": 0.25, "shrunk_min": 0.2}, "must be below"),
            ({"stretched_max": "x"}, "valid number"),
            ({"radio_copies": 0}, "greater than or equal to 1"),
            ({"speed_fast": 0.01, "radio_copies": 5}, "stop <= cruise <= fast"),
            ({"nonsense": 1}, "Extra inputs"),
        ]:
            r = client.post("/api/command", json={"type": "params", "values": bad}).json()
            assert not r["ok"] and words in r["message"], (bad, r)
        c = st.loop.config
        assert c.control.stretched_max == 0.2 and c.control.speed_fast == 0.08
        assert c.radio_copies == 2 and st.loop.transmitter.repeats == 2  # nothing half-applied
        st.tick()
        assert st.latest.info["params"]["stretched_max"] == 0.2


def test_emergency_stop_holds_the_simulated_robots(tmp_path):
    st = sim_station(tmp_path)
    st.handle({"type": "control", "action": "start"})
    for _ in range(12):
        st.tick()
    assert st.handle({"type": "control", "action": "estop"})["ok"]
    st.tick()  # the hose comes to rest with the robots braked
    before = st.loop.state.robots.copy()
    step = st.tick()
    assert step.halted and step.commands == ()
    assert np.allclose(st.loop.state.robots, before, atol=1e-3)  # cruise: 5 mm a frame
    assert st.handle({"type": "control", "action": "release"})["ok"] and not st.loop.halted


def test_a_page_that_never_reads_does_not_slow_the_controller(tmp_path):
    """Count steps, not seconds: every tick steps, and the stalled queue stays bounded."""
    st = sim_station(tmp_path, queue_size=2)
    stalled = st.subscribe()
    reader = st.subscribe(size=3)
    st.handle({"type": "control", "action": "start"})
    n = 25
    for _ in range(n):
        assert st.tick() is not None
        reader.get_nowait()
    assert st.steps == n and st.loop.frame == n
    assert stalled.max_len == 2 and len(stalled) == 2
    assert stalled.dropped == stalled.put_count - 2 == n - 2
    assert reader.dropped == 0 and reader.max_len == 1


def _write_video(path, n):
    import cv2

    loop = HoseLoop(FAST, 4)
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, (640, 480))
    for _ in range(n):
        w.write(loop.step().image[..., ::-1])
    w.release()


def test_video_file_camera_and_loop_serial_end_to_end(tmp_path):
    video = tmp_path / "camera.mp4"
    _write_video(video, 12)
    link = SerialLink.open("loop://")
    loop = RigLoop(VideoFileSource(video), link, FAST, monitor=True)
    st = Station(loop, mode="rig", out_dir=tmp_path, realtime=False)
    with (
        TestClient(create_app(st, run_thread=False)) as client,
        client.websocket_connect("/ws") as ws,
    ):
        ws.send_text(json.dumps({"type": "control", "action": "start"}))
        assert reply(ws)["ok"]
        steps = [st.tick() for _ in range(8)]
        got = frames(ws, 2)
        assert got[-1]["mode"] == "rig" and got[-1]["radio"]["executed"] > 0
        assert all(s.fault is None for s in steps)
        assert sum(np.isfinite(s.curvature).all() for s in steps) >= 6  # perceived from video
        # every command reached its robot once: executed == sent, the others' packets skipped
        sent = loop.transmitter.sent_commands
        assert sum(fw.receiver.stats["executed"] for fw in loop.firmware) == sent > 0
        assert all(fw.receiver.stats["other_robot"] > 0 for fw in loop.firmware)
        assert all(fw.receiver.stats["repeat"] > 0 for fw in loop.firmware)  # copies 2 and 3
        assert loop.firmware[0].level == "cruise"
        ws.send_text(json.dumps({"type": "control", "action": "estop"}))
        assert reply(ws)["ok"]
        assert [fw.level for fw in loop.firmware] == ["stop"] * 3  # stop sent at once
        st.handle({"type": "control", "action": "release"})
        st.handle({"type": "control", "action": "start"})
        while (s := st.tick()) is not None and s.fault is None:
            pass
        assert s is not None and "no frame" in s.fault and s.halted  # the video ended
        assert [fw.level for fw in loop.firmware] == ["stop"] * 3
        assert not st.running and "no frame" in st.status


class _Gone:
    """A serial port that disappears after ``n`` writes."""

    def __init__(self, n):
        self.n = n
        self.in_waiting = 0

    def write(self, data):
        import serial

        self.n -= 1
        if self.n < 0:
            raise serial.SerialException("device reports readiness to read but returned no data")
        return len(data)

    def flush(self):
        pass

    def read(self, n=1):
        return b""

    def close(self):
        pass


class _Frames:
    def __init__(self, images):
        self.images = list(images)

    def read(self, timeout_s):
        return self.images.pop(0) if self.images else None

    def close(self):
        pass


def test_serial_port_that_disappears_gives_a_message_and_a_stopped_state(tmp_path):
    sim = HoseLoop(FAST, 4)
    images = [sim.step().image for _ in range(4)]
    loop = RigLoop(_Frames(images), SerialLink(_Gone(0)), FAST)
    st = Station(loop, mode="rig", out_dir=tmp_path, realtime=False)
    st.handle({"type": "control", "action": "start"})
    results = [st.tick() for _ in range(3)]
    faulty = [r for r in results if r is not None and r.fault]
    assert faulty and "serial port" in faulty[0].fault and faulty[0].halted
    assert not st.running and "serial port" in st.status
    r = st.handle({"type": "control", "action": "release"})
    assert not r["ok"] and "serial port" in r["message"]
    st.close()


def test_floor_calibration_from_4_corners(tmp_path):
    cam = OverheadCamera()
    floor = np.array([[-1.0, -0.5], [2.0, -0.5], [2.0, 0.5], [-1.0, 0.5]])
    got = calibrate_floor(cam.floor_to_image(floor), floor)
    for z in (0.0, 0.05, 0.1):
        assert np.allclose(got.plane_homography(z), cam.plane_homography(z), atol=1e-6)
    with pytest.raises(Exception, match="convex"):
        calibrate_floor(cam.floor_to_image(floor)[[0, 2, 1, 3]], floor)
    st = sim_station(tmp_path)
    st.handle({"type": "control", "action": "start"})
    st.tick()
    # a rectangle 1 m off its true place: the model moves, perception runs on it
    shifted = st.handle({"type": "calibrate", "image_points": cam.floor_to_image(floor).tolist(),
                         "floor_points": (floor + np.array([1.0, 0.0])).tolist()})  # fmt: skip
    assert shifted["ok"] and isinstance(st.loop.perception_camera, CalibratedCamera)
    step = st.tick()
    assert np.isfinite(step.chords).all()
    assert st.handle({"type": "calibrate", "reset": True})["ok"]
    assert st.loop.perception_camera is st.loop.camera
    true = st.tick()
    assert np.allclose(true.chords, step.chords, atol=0.05)  # chords are translation-free


def test_roi_limits_perception(tmp_path):
    st = sim_station(tmp_path)
    st.handle({"type": "control", "action": "start"})
    full = st.tick()
    assert full.perception.found.all()
    u = int(np.nanmax(full.perception.boxes[:, 2]))
    assert st.handle({"type": "roi", "roi": [u + 2, 0, 640, 480]})["ok"]  # right of the robots
    assert not st.tick().perception.found.any()
    bad = st.handle({"type": "roi", "roi": [10, 10, 5, 700]})
    assert not bad["ok"] and "roi" in bad["message"] and st.loop.roi == (u + 2, 0, 640, 480)


def test_record_then_replay(tmp_path):
    st = sim_station(tmp_path, seed=5)
    st.handle({"type": "control", "action": "start"})
    assert st.handle({"type": "record", "action": "start", "formats": ["mp4", "gif"]})["ok"]
    logged = [st.tick() for _ in range(3)]
    st.handle({"type": "params", "values": {"shrunk_min": 0.35}})
    logged += [st.tick() for _ in range(3)]
    r = st.handle({"type": "record", "action": "stop"})
    assert r["ok"]
    folder = next(tmp_path.glob("session-*"))
    assert {p.name for p in folder.iterdir()} == {"episode.mp4", "episode.gif", "session.jsonl"}
    rep = ReplayLoop(folder / "session.jsonl")
    assert rep.header["mode"] == "sim" and len(rep.frames) == 6
    assert [e["type"] for e in rep.events] == ["params"] and rep.events[0]["frame"] == logged[
        3
    ].frame
    back = [rep.step() for _ in range(6)]
    assert [b.levels for b in back] == [s.levels for s in logged]
    for b, s in zip(back, logged, strict=True):
        assert np.allclose(b.curvature, s.curvature, atol=1e-6, equal_nan=True)
        assert b.image.shape == (480, 640, 3)  # from the MP4
    assert rep.end_reason() == "end_of_log"
    # on the page: frames come, parameters are refused
    rst = Station(ReplayLoop(folder / "session.jsonl"), mode="replay", realtime=False)
    with (
        TestClient(create_app(rst, run_thread=False)) as client,
        client.websocket_connect("/ws") as ws,
    ):
        rst.tick()
        ws.send_text(json.dumps({"type": "control", "action": "start"}))
        assert reply(ws)["ok"]
        rst.tick()
        assert frames(ws, 1)[0]["mode"] == "replay"
        ws.send_text(json.dumps({"type": "params", "values": {"shrunk_min": 0.4}}))
        m = reply(ws)
        assert not m["ok"] and "replay" in m["message"]


def test_replay_of_a_bad_log_is_one_line(tmp_path, capsys):
    log = tmp_path / "session.jsonl"
    log.write_text('{"type": "header", "version": 1}\n{"type": "frame", "frame": 0}\n')
    assert main(["hose", "replay", str(log)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "line 2" in err[0] and "frame record without" in err[0]


def test_station_cli_refuses_bad_arguments(tmp_path, capsys):
    assert main(["hose", "station"]) == 1
    assert "--sim" in capsys.readouterr().err
    args = ["hose", "station", "--camera", str(tmp_path / "no.mp4"), "--serial", "loop://"]
    assert main([*args, "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no.mp4" in err[0]


def test_token_is_checked_on_http_and_websocket(tmp_path):
    st = sim_station(tmp_path)
    with TestClient(create_app(st, token="s3cret", run_thread=False)) as client:
        assert client.get("/").status_code == 401
        assert client.get("/api/state?token=nope").status_code == 401
        assert client.get("/?token=s3cret").status_code == 200
        hdr = {"Authorization": "Bearer s3cret"}
        assert client.post("/api/command", json={"type": "view", "specular_free": True},
                           headers=hdr).json()["ok"]  # fmt: skip
        with pytest.raises(WebSocketDisconnect) as exc, client.websocket_connect("/ws") as ws:
            ws.receive_text()
        assert exc.value.code == 1008
        with client.websocket_connect("/ws?token=s3cret") as ws:
            st.tick()
            assert frames(ws, 1)[0]["type"] == "frame"


def _garbage(rng: random.Random):
    atoms = [None, True, 0, -1, 1e308, float("nan"), "x", "", [], {}, "start", 3.5, [1, 2, 3, 4]]
    kind = rng.randrange(6)
    if kind == 0:
        return rng.choice(atoms)
    if kind == 1:
        return {"type": rng.choice(["control", "params", "roi", "calibrate", "view", "record", 7])}
    if kind == 2:
        return {"type": "control", "action": rng.choice([*atoms, "estop", "reset", "pause"])}
    if kind == 3:
        keys = ["stretched_max", "shrunk_min", "radio_copies", "hand_waypoints", "unseen", "zz"]
        return {"type": "params", "values": {rng.choice(keys): rng.choice(atoms)}}
    if kind == 4:
        return {"type": "roi", "roi": [rng.randint(-5, 700) for _ in range(rng.randint(0, 5))]}
    return {"type": "calibrate", "image_points": [[rng.random() * 640] * 2] * rng.randint(0, 5)}


def test_fuzzed_messages_get_errors_never_a_crash(tmp_path):
    rng = random.Random(0)
    st = sim_station(tmp_path)
    before = st.loop.config
    for _ in range(3000):
        r = st.handle(_garbage(rng))
        assert r["type"] in ("reply", "error") and isinstance(r["message"], str)
    with (
        TestClient(create_app(st, run_thread=False)) as client,
        client.websocket_connect("/ws") as ws,
    ):
        for raw in ["{", "null", "[]", '{"type": "params", "values": 3}', "\x00" * 10, "9" * 400]:
            ws.send_text(raw)
            assert reply(ws)["type"] == "error"
        for _ in range(200):
            ws.send_text(json.dumps(_garbage(rng), allow_nan=True))
            assert reply(ws)["type"] in ("reply", "error")
        st.handle({"type": "control", "action": "release"})
        st.handle({"type": "control", "action": "step"})
        assert st.tick() is not None  # still steps
    assert before.perception_params == st.loop.config.perception_params
