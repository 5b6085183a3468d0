"""The radio protocol of appendix C.4.3 (figure C.17, Algorithm C.1)."""

from __future__ import annotations

import math
import os
import select
import sys
import time

import numpy as np
import pytest

from cinav.errors import ConfigError, InputError
from cinav.hose.radio import (
    COMMANDS,
    Channel,
    Receiver,
    SerialLink,
    Transmitter,
    crc8,
    encode,
    heading_from_param,
    heading_param,
)

VALID_PARAMS = {"MORAE": "", "MORFA": "", "MORST": "", "MORHD": "359", "MOWHL": "-200+015"}


# --- packets ---------------------------------------------------------------------------------


def test_encode_follows_figure_c17():
    assert encode(1, "X", "MORAE") == b"Z1XMORAE"
    assert encode(9, "Y", "MORHD", "007") == b"Z9YMORHD007"
    assert encode(2, "X", "MOWHL", "+050-050") == b"Z2XMOWHL+050-050"
    # "8 characters for a normal command, up to 16 for the largest one"
    lengths = {c: len(encode(1, "X", c, p)) for c, p in VALID_PARAMS.items()}
    assert min(lengths.values()) == 8 and max(lengths.values()) == 16
    assert set(VALID_PARAMS) == set(COMMANDS)


def test_check_field_is_crc8_in_hex():
    body = b"Z1XMORAE"
    assert encode(1, "X", "MORAE", check=True) == body + f"{crc8(body):02X}".encode()
    assert crc8(b"123456789") == 0xF4  # the CRC-8 (poly 0x07) check value


@pytest.mark.parametrize("check", [False, True])
@pytest.mark.parametrize("command", sorted(VALID_PARAMS))
def test_every_command_round_trips(command, check):
    packet = encode(4, "Y", command, VALID_PARAMS[command], check=check)
    assert Receiver(4, check=check).feed(packet) == [(command, VALID_PARAMS[command])]


@pytest.mark.parametrize(
    ("args", "word"),
    [
        ((0, "X", "MORAE"), "robot_id"),
        ((10, "X", "MORAE"), "robot_id"),
        ((True, "X", "MORAE"), "robot_id"),
        (("1", "X", "MORAE"), "robot_id"),
        ((1, "Z", "MORAE"), "sequence"),
        ((1, "X", "MORAX"), "command"),
        ((1, "X", "MORAE", "1"), "params"),
        ((1, "X", "MORHD", "360"), "params"),
        ((1, "X", "MORHD", "90"), "params"),
        ((1, "X", "MORHD", "+90"), "params"),
        ((1, "X", "MOWHL", "+201+000"), "params"),
        ((1, "X", "MOWHL", "050-050"), "params"),
    ],
)
def test_encode_refuses_malformed_input(args, word):
    with pytest.raises(InputError, match=word):
        encode(*args)


def test_heading_parameter_is_whole_degrees_ccw():
    assert heading_param(0.0) == "000"
    assert heading_param(math.pi / 2) == "090"
    assert heading_param(-math.radians(10)) == "350"
    assert heading_param(math.radians(359.6)) == "000"  # rounds, then wraps
    assert heading_from_param("270") == pytest.approx(3 * math.pi / 2)
    with pytest.raises(InputError):
        heading_param(float("nan"))


# --- the receiver, Algorithm C.1 -------------------------------------------------------------

GOOD = b"Z2YMORFA"  # a valid packet sent after each malformed one: the receiver must recover


@pytest.mark.parametrize(
    ("bad", "reason"),
    [
        (b"Y2XMORAE", None),  # bad start: no 'Z', never even begins a packet
        (b"z2XMORAE", None),
        (b"Z0XMORAE", "bad_robot_id"),
        (b"Z:XMORAE", "bad_robot_id"),
        (b"Z2xMORAE", "bad_sequence"),
        (b"Z2AMORAE", "bad_sequence"),
        (b"Z2XMORAA", "bad_command"),
        (b"Z2Xmorae", "bad_command"),
        (b"Z2XMORHD360", "bad_params"),
        (b"Z2XMORHD-10", "bad_params"),
        (b"Z2XMORHD9 9", "bad_params"),
        (b"Z2XMOWHL+050-201", "bad_params"),
        (b"Z2XMOWHL+050*050", "bad_params"),
        (b"Z2XMOR", "truncated"),  # cut off by the next packet's 'Z'
        (b"Z2XMORHD04", "truncated"),
        (b"Z2", "truncated"),
    ],
)
def test_malformed_packets_never_execute(bad, reason):
    rx = Receiver(2)
    assert rx.feed(bad) == []
    assert rx.last_sequence is None  # nothing executed, the expected id is unchanged
    assert rx.feed(GOOD) == [("MORFA", "")]
    if reason is not None:
        assert rx.stats[reason] == 1
    assert rx.stats["executed"] == 1


def test_a_malformed_x_does_not_block_the_next_x():
    rx = Receiver(2)
    assert rx.feed(b"Z2XMORHD999" + b"Z2XMORHD099") == [("MORHD", "099")]


def test_repeats_of_one_sequence_id_execute_once():
    rx = Receiver(3)
    assert rx.feed(encode(3, "X", "MORAE") * 3) == [("MORAE", "")]
    assert rx.stats["repeat"] == 2
    # the same id again is a repeat even with another command ("discards all the packets it
    # receives until a packet with different sequence ID is read")
    assert rx.feed(encode(3, "X", "MORST")) == []
    assert rx.feed(encode(3, "Y", "MORST") * 3 + encode(3, "X", "MORFA") * 3) == [
        ("MORST", ""),
        ("MORFA", ""),
    ]
    assert rx.expected == "Y"


def test_literal_initial_expected_id():
    rx = Receiver(1, expected="X")
    assert rx.feed(encode(1, "Y", "MORAE")) == []
    assert rx.feed(encode(1, "X", "MORAE")) == [("MORAE", "")]
    with pytest.raises(ConfigError):
        Receiver(1, expected="Q")


def test_other_robots_packets_are_ignored():
    rx = Receiver(2)
    stream = b"".join(encode(r, s, "MORHD", "123") for r in (1, 3, 9) for s in "XY")
    assert rx.feed(stream) == []
    assert rx.stats["other_robot"] == 6
    assert rx.last_sequence is None


def test_packets_split_over_many_reads():
    stream = encode(5, "X", "MOWHL", "+100-100") * 3 + b"\x00\xffnoise" + encode(5, "Y", "MORST")
    whole = Receiver(5).feed(stream)
    rx = Receiver(5)
    byte_by_byte = [cmd for i in range(len(stream)) for cmd in rx.feed(stream[i : i + 1])]
    assert whole == byte_by_byte == [("MOWHL", "+100-100"), ("MORST", "")]


def test_check_field_catches_a_robot_id_flip():
    """A flipped id byte turns robot 2's packet into a valid one for robot 3: the thesis's format
    cannot tell, the CRC-8 field can."""
    packet = bytearray(encode(2, "X", "MORFA"))
    packet[1] = ord("3")
    assert Receiver(3).feed(bytes(packet)) == [("MORFA", "")]
    checked = bytearray(encode(2, "X", "MORFA", check=True))
    checked[1] = ord("3")
    rx = Receiver(3, check=True)
    assert rx.feed(bytes(checked)) == []
    assert rx.stats["bad_check"] == 1
    # every single-byte substitution of a checked packet is caught
    good = encode(3, "X", "MORHD", "123", check=True)
    for j in range(1, len(good)):
        for value in range(256):
            if value in (good[j], ord("Z")):
                continue
            bad = good[:j] + bytes([value]) + good[j + 1 :]
            assert Receiver(3, check=True).feed(bad) == [], (j, value)


# --- transmitter -----------------------------------------------------------------------------


def test_transmitter_round_robin_with_three_copies():
    tx = Transmitter([1, 2, 3])
    tx.send(1, "MORAE")
    tx.send(1, "MORHD", "010")
    tx.send(3, "MORST")
    assert tx.pending_packets == 9
    out = tx.next_packets()
    assert out == [
        b"Z1XMORAE", b"Z3XMORST",
        b"Z1XMORAE", b"Z3XMORST",
        b"Z1XMORAE", b"Z3XMORST",
        b"Z1YMORHD010", b"Z1YMORHD010", b"Z1YMORHD010",
    ]  # fmt: skip
    assert tx.pending_packets == 0 and tx.next_packets() == []
    tx.send(1, "MORST")
    assert tx.next_packets(1) == [b"Z1XMORST"]  # the id keeps alternating
    assert tx.pending_packets == 2


def test_transmitter_limits_and_refusals():
    tx = Transmitter([2, 5], repeats=2)
    for k in range(4):
        tx.send(5, "MORHD", f"{k:03d}")
    first = tx.next_packets(3)
    rest = tx.next_packets()
    assert len(first) == 3 and len(rest) == 5
    assert [p[2:3] for p in first + rest] == [b"X", b"X", b"Y", b"Y", b"X", b"X", b"Y", b"Y"]
    with pytest.raises(InputError, match="robot_id"):
        tx.send(3, "MORAE")
    with pytest.raises(InputError, match="params"):
        tx.send(2, "MORHD", "400")
    with pytest.raises(ConfigError, match="robot_ids"):
        Transmitter([1, 1])
    with pytest.raises(ConfigError, match="repeats"):
        Transmitter([1], repeats=0)


# --- channel ---------------------------------------------------------------------------------


def test_channel_timing_and_serialisation():
    ch = Channel(latency_s=0.01, byte_time_s=0.001)
    ch.transmit(b"Z1XMORAE", 0.0)
    ch.transmit(b"Z2XMORAE", 0.0)  # waits for the first one
    assert ch.busy_until == pytest.approx(0.016)
    assert ch.receive(0.0105) == b""
    assert ch.receive(0.0115) == b"Z"  # byte j arrives at (j + 1) * byte time + latency
    assert ch.receive(0.0125) == b"1"
    assert ch.receive(0.0195) == b"XMORAEZ"
    assert ch.receive(0.0195) == b""
    assert ch.receive(1.0) == b"2XMORAE"
    ch.transmit(b"Z3XMORST", 0.5)  # a free channel starts at once
    assert ch.receive(0.5185) == b"Z3XMORST"


def test_channel_loss_is_seeded_and_at_its_rate():
    def lost(seed):
        ch = Channel(loss=0.3, random_state=seed)
        for _ in range(10_000):
            ch.transmit(b"Z1XMORAE", 0.0)
        return ch.stats["lost"], ch.receive(math.inf)

    n, data = lost(7)
    assert lost(7) == (n, data)
    assert abs(n - 3000) < 4 * math.sqrt(10_000 * 0.3 * 0.7)
    assert len(data) == 8 * (10_000 - n)


@pytest.mark.parametrize(("kind", "delta"), [("flip", 0), ("drop", -1), ("insert", 1)])
def test_channel_corruption_kinds(kind, delta):
    ch = Channel(corruption=1.0, corruption_kinds=[kind], random_state=3)
    packet = b"Z1XMORHD123"
    for _ in range(50):
        ch.transmit(packet, 0.0)
        got = ch.receive(math.inf)
        assert len(got) == len(packet) + delta and got != packet


def test_channel_refuses_bad_settings():
    with pytest.raises(ConfigError, match="loss"):
        Channel(loss=1.5)
    with pytest.raises(ConfigError, match="corruption_kinds"):
        Channel(corruption_kinds=["swap"])
    with pytest.raises(ConfigError, match="latency_s"):
        Channel(latency_s=-1.0)


# --- the property: 10,000 commands under 30 % loss ------------------------------------


def _run_commands(n, *, loss, corruption=0.0, check=False, seed=0, latency_s=0.02):
    """n unique MOWHL commands to random robots over a shared lossy channel, sent in bursts."""
    ids = [1, 2, 3]
    rng = np.random.default_rng(seed)
    tx = Transmitter(ids, check=check)
    ch = Channel(loss, corruption, latency_s, random_state=seed + 1)
    rx = {r: Receiver(r, check=check) for r in ids}
    sent: dict[int, list[str]] = {r: [] for r in ids}
    got: dict[int, list[str]] = {r: [] for r in ids}
    t = 0.0
    for k in range(n):
        robot = int(rng.choice(ids))
        params = COMMANDS["MOWHL"].format(k // 100, k % 100)  # unique over all robots
        tx.send(robot, "MOWHL", params)
        sent[robot].append(params)
        if k % 4 == 3 or k == n - 1:
            for packet in tx.next_packets():
                ch.transmit(packet, t)
            t = ch.busy_until + 0.005
            data = ch.receive(t)
            for r in ids:
                got[r] += [p for _, p in rx[r].feed(data)]
    data = ch.receive(math.inf)
    for r in ids:
        got[r] += [p for _, p in rx[r].feed(data)]
    return sent, got


def _violations(sent, got):
    """(executed twice or out of order, executed by the wrong robot, lost)."""
    twice = wrong = lost = 0
    for r in sent:
        index = {p: i for i, p in enumerate(sent[r])}
        last = -1
        for p in got[r]:
            if p not in index:
                wrong += 1
                continue
            twice += index[p] <= last
            last = max(last, index[p])
        lost += len(set(sent[r]) - set(got[r]))
    return twice, wrong, lost


def test_ten_thousand_commands_under_30_percent_loss():
    sent, got = _run_commands(10_000, loss=0.3)
    twice, wrong, lost = _violations(sent, got)
    assert twice == 0 and wrong == 0
    # A command is lost when all 3 copies are (q = 0.3^3); the next one then carries the id of
    # the last executed command and is discarded too: a Markov chain gives 2q / (1 + q) = 5.26 %.
    q = 0.3**3
    assert abs(lost - 10_000 * 2 * q / (1 + q)) < 120
    # the same property over a corrupting channel, with the CRC-8 field
    sent, got = _run_commands(10_000, loss=0.3, corruption=0.1, check=True, seed=5)
    twice, wrong, lost = _violations(sent, got)
    assert twice == 0 and wrong == 0 and lost < 1500


# --- real serial links -------------------------------------------------------------------------


def test_over_pyserial_loop():
    tx = Transmitter([1, 2, 3])
    for k, r in enumerate([1, 2, 3, 1, 2, 1]):
        tx.send(r, "MORHD", f"{10 * k:03d}")
    packets = tx.next_packets()
    with SerialLink.open("loop://") as link:
        n = link.write(packets)
        data = link.read(n, timeout_s=2.0)
    assert data == b"".join(packets)
    assert Receiver(1).feed(data) == [("MORHD", "000"), ("MORHD", "030"), ("MORHD", "050")]
    assert Receiver(2).feed(data) == [("MORHD", "010"), ("MORHD", "040")]
    assert Receiver(3).feed(data) == [("MORHD", "020")]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="needs a Linux pty pair")
def test_over_a_pty_pair():
    serial = pytest.importorskip("serial")
    master, slave = os.openpty()
    try:
        link = SerialLink(serial.Serial(os.ttyname(slave), baudrate=19200, timeout=0))
        # central agent -> robot: the link writes, the robot end (master) reads
        packets = [encode(2, "X", "MOWHL", "+080-080", check=True)] * 3
        n = link.write(packets)
        data = b""
        deadline = time.monotonic() + 2.0
        while len(data) < n and time.monotonic() < deadline:
            if select.select([master], [], [], 0.05)[0]:
                data += os.read(master, 1024)
        assert Receiver(2, check=True).feed(data) == [("MOWHL", "+080-080")]
        # robot end -> link, with every byte value on the way (the port is raw)
        noise = bytes(range(256))
        os.write(master, noise + encode(7, "Y", "MORST") * 3)
        got = link.read(256 + 24, timeout_s=2.0)
        assert got[:256] == noise
        assert Receiver(7).feed(got) == [("MORST", "")]
        link.close()
    finally:
        os.close(master)
        os.close(slave)


def test_serial_link_refuses_non_ports():
    with pytest.raises(InputError, match="port"):
        SerialLink(object())
