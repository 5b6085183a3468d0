"""The radio experiment of appendix C.4.3: shared channel vs one channel per robot."""

from __future__ import annotations

import math

import pytest

from cinav.errors import ConfigError, InputError
from cinav.hose.radio import Channel
from cinav.hose.radio_experiment import (
    AddressedPacket,
    ChannelHopper,
    RadioExperimentConfig,
    SimpleReceiver,
    SimpleTransmitter,
    episode_trial,
    run_radio_experiment,
    traffic_trial,
)

BYTE = Channel().byte_time_s


def test_simple_receiver_executes_every_copy_and_resyncs():
    r = SimpleReceiver(1)
    run = b"MORAE" + b"xMORST" + b"MORHD090"  # a stray byte before the second command
    out = r.feed(bytes((0xFF, 1, 0, len(run))) + run)
    assert out == [("MORAE", ""), ("MORST", ""), ("MORHD", "090")]
    assert r.stats["resync"] == 1 and r.stats["executed"] == 3
    # a packet split over two reads is completed by the second; other channels are not heard
    assert r.feed(bytes((0xFF, 1, 0, 3)) + b"MOR") == []
    assert r.feed(bytes((0xFF, 2, 0, 5)) + b"MORST" + bytes((0xFF, 1, 0, 2)) + b"AE") == [
        ("MORAE", "")
    ]
    with pytest.raises(InputError):
        r.feed(b"MORAE")


def test_hopper_pays_the_switch_delay_only_when_changing_channel():
    hop = ChannelHopper([1, 2], switch_delay_s=0.05, random_state=0)
    hop.transmit(AddressedPacket(b"MORAE", 1), 0.0)  # first tuning: 50 ms
    hop.transmit(AddressedPacket(b"MORST", 1), 0.0)  # same channel: right after
    hop.transmit(AddressedPacket(b"MORAE", 2), 0.0)  # another switch
    assert hop.busy_until == pytest.approx(0.05 + 10 * BYTE + 0.05 + 5 * BYTE)
    assert hop.stats["switches"] == 1 and hop.stats["packets"] == 3
    r1, r2 = SimpleReceiver(1), SimpleReceiver(2)
    data = hop.receive(1.0)
    assert r1.feed(data) == [("MORAE", ""), ("MORST", "")] and r2.feed(data) == [("MORAE", "")]
    with pytest.raises(InputError):
        hop.transmit(b"MORAE", 0.0)  # no address


def test_crosstalk_reaches_the_neighbours_only():
    hop = ChannelHopper([1, 2, 3], switch_delay_s=0.0, crosstalk=1.0, random_state=0)
    hop.transmit(AddressedPacket(b"MORST", 1), 0.0)
    data = hop.receive(1.0)
    heard = [SimpleReceiver(r).feed(data) for r in (1, 2, 3)]
    assert heard == [[("MORST", "")], [("MORST", "")], []]
    assert hop.stats["crosstalk"] == 1


def test_simple_transmitter_sends_copies_back_to_back():
    tx = SimpleTransmitter([1, 2], repeats=3)
    tx.send(1, "MORAE")
    assert tx.pending_packets == 3
    assert [(p, p.robot_id) for p in tx.next_packets()] == [(b"MORAE", 1)] * 3
    assert tx.sent_commands == 1 and tx.pending_packets == 0
    with pytest.raises(InputError):
        tx.send(4, "MORAE")
    with pytest.raises(InputError):
        tx.send(1, "MORHD", "999")


CLEAN = RadioExperimentConfig(corruption=0.0, crosstalk=0.0, frames=100)


def test_clean_shared_channel_delivers_every_command_once():
    r = traffic_trial("shared", 3, 0.0, CLEAN, seed=1)
    assert r["commands"] > 50 and r["delivered"] == r["commands"]
    assert r["duplicates"] == r["wrong_robot"] == r["garbled"] == 0
    assert r["packets"] == 3 * r["commands"] and r["lost"] == 0


def test_clean_per_robot_channel_executes_every_copy():
    r = traffic_trial("per_robot", 2, 0.0, CLEAN, seed=1)
    assert r["delivery_rate"] == 1.0 and r["duplicates"] == r["commands"]  # no sequence ids
    assert r["wrong_robot"] == 0 and r["switches"] > 0
    # the channel switches delay the commands beyond the shared channel's
    shared = traffic_trial("shared", 2, 0.0, CLEAN, seed=1)
    assert r["latency_median_ms"] > shared["latency_median_ms"]


def test_lost_command_also_costs_the_next_on_the_shared_channel():
    # one copy, half the packets lost: a robot that misses a command discards the next one
    # (Algorithm C.1 step 5), so the delivery is well below 1 - loss
    r = traffic_trial("shared", 1, 0.5, RadioExperimentConfig(corruption=0.0), seed=2)
    assert 0.2 < r["delivery_rate"] < 0.42
    assert r["duplicates"] == r["wrong_robot"] == 0


def test_crosstalk_makes_wrong_robot_executions_and_crc_prevents_them():
    cfg = RadioExperimentConfig(frames=200)
    per = traffic_trial("per_robot", 1, 0.1, cfg, seed=3)
    shared = traffic_trial("shared", 1, 0.1, cfg, seed=3)
    assert per["wrong_robot"] > 0 and per["crosstalk"] > 0
    assert shared["corrupted"] > 0
    assert shared["wrong_robot"] == shared["duplicates"] == shared["garbled"] == 0
    assert traffic_trial("per_robot", 1, 0.1, cfg, seed=3) == per  # seeded


def test_bad_arguments_are_config_errors():
    with pytest.raises(ConfigError):
        traffic_trial("mesh", 3, 0.0, CLEAN)
    with pytest.raises(ConfigError):
        traffic_trial("shared", 0, 0.0, CLEAN)
    with pytest.raises(ConfigError):
        traffic_trial("shared", 3, 1.5, CLEAN)
    with pytest.raises(ConfigError):
        RadioExperimentConfig(crosstalk=-0.1)
    with pytest.raises(ConfigError):
        run_radio_experiment(CLEAN, seed=-1)


def test_episode_over_per_robot_channels_drives_the_robots():
    cfg = RadioExperimentConfig(episode_time_limit_s=3.0)
    r = episode_trial("per_robot", 1, 0.0, cfg, seed=(0, 1000))
    assert r["end_reason"] == "time_limit" and r["success"] is False
    assert r["commands_sent"] > 3 and r["packets_lost"] == 0


def test_table_has_a_row_per_cell():
    out = run_radio_experiment(
        RadioExperimentConfig(frames=20, episodes=0), copies=(1, 3), losses=(0.0, 0.5),
        per_robot_copies=(1,),
    )  # fmt: skip
    cells = [(r["scheme"], r["copies"], r["loss"]) for r in out["rows"]]
    assert cells == [
        ("shared", 1, 0.0), ("shared", 1, 0.5), ("shared", 3, 0.0), ("shared", 3, 0.5),
        ("per_robot", 1, 0.0), ("per_robot", 1, 0.5),
    ]  # fmt: skip
    assert all(r["episodes"] == 0 and math.isnan(r["episode_success_rate"]) for r in out["rows"])
