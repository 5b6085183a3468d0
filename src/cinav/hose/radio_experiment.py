"""The radio experiment of appendix C.4.3: repeated commands on one shared channel vs one channel
per robot.

Thesis, appendix C.4.3 ("Command and communication protocols"):

    "Initially, each robot used a different RF channel, with a simple command format. Early
    tests saw that this communication method was plagued with problems, as many command
    controls were lost and overlapping communication channels caused the robots to receive
    commands not sent to them. Also, the USB RF transceptor of the controller PC had to change
    constantly the channel to communicate with each and all the different robots, introducing
    delays that caused also synchronization problems. It was, thus, necessary to build a
    communications protocol robust enough, with all the robots using the same communication
    channel. [...] it was estimated that merely repeating several times the desired command
    will be enough to cope with the problem of lost commands. To avoid the repeated command to
    be executed more than once, commands were labeled with an sequence ID." and "experimental
    tests saw that a repetition of 3 was enough to avoid most problems from lost commands."

The thesis gives no numbers. This module measures both schemes:

* ``'shared'``: the protocol of :mod:`cinav.hose.radio` (figure C.17, Algorithm C.1: ``'Z'``,
  robot id, alternating sequence id, command; round robin; ``copies`` of every command) on one
  lossy, corrupting :class:`~cinav.hose.radio.Channel`, with the CRC-8 field on (this project's
  addition, :func:`~cinav.hose.radio.encode`) since corruption is on.
* ``'per_robot'``: the scheme the thesis abandoned, as it describes it: one
  :class:`~cinav.hose.radio.Channel` per robot, the "simple command format" (the 5-character
  command and its parameters, no start byte, robot id or sequence id: :class:`SimpleReceiver`),
  one transceiver at the PC that must "change constantly the channel" (:class:`ChannelHopper`:
  a switching delay before each packet for another robot than the last one) and "overlapping
  communication channels" (cross-talk: a packet on a robot's channel is also heard, with
  probability ``crosstalk``, on each neighbouring channel, whose robot executes it).

Two measures:

* :func:`traffic_trial` (open loop, fast): a seeded stream of commands, each tagged so that its
  execution can be traced (a ``MORHD`` heading whose value encodes the robot and the command's
  index), gives the **command delivery rate** (commands executed by their robot), the
  **duplicates executed** (a command executed more than once by its robot), the **wrong-robot
  executions** (a robot executing a command sent to another robot), **garbled executions** (a
  command that was never sent: corruption that passed the checks) and the delivery latency.
* :func:`episode_trial` (closed loop): hose-transport episodes (:class:`~cinav.hose.loop.
  HoseLoop`, Algorithms 4.1, 4.2, C.1) over each scheme, giving the **episode success rate**
  (the leader at the goal with no loop of the hose on the open floor, :mod:`cinav.hose.episode`).
  To keep a table of 16 cells affordable the episodes perceive the true state (the curvatures
  of :func:`~cinav.hose.perception.true_curvature`, what a perfect Algorithm 4.1 measures)
  instead of rendering and perceiving each frame: the radio is the variable here, perception is
  measured by the hose chapter's own episodes.

:func:`run_radio_experiment` runs the table: ``copies`` (1, 2, 3, 5) × packet loss (0, 10, 30,
50 %) with corruption on, for the shared channel, and the per-robot-channel scheme beside it.

Decisions where the thesis is silent (each a parameter): corruption 5 % of the packets (one
byte flipped, dropped or inserted, :class:`~cinav.hose.radio.Channel`); channel switching
delay 50 ms (the ER-400TRS is re-tuned through its serial configuration commands; the thesis
gives no figure); cross-talk 5 % per neighbouring channel; command traffic of the open-loop
trial: each robot gets a new command in a frame (10 Hz) with probability 0.4, about the
controller's own rate (:class:`~cinav.hose.control.Controller` sends changes and periodic
refreshes).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from cinav._checks import check_int, check_random_state, check_real
from cinav.errors import ConfigError, InputError
from cinav.hose.loop import EpisodeConfig, HoseLoop
from cinav.hose.perception import Perception, true_curvature
from cinav.hose.radio import (
    COMMAND_LENGTH,
    COMMANDS,
    HEADING_COMMAND,
    RECEIVER_STATS,
    Channel,
    Receiver,
    Transmitter,
    encode,
)
from cinav.hose.state import HoseState

__all__ = [
    "COPIES",
    "LOSSES",
    "SCHEMES",
    "AddressedPacket",
    "ChannelHopper",
    "RadioExperimentConfig",
    "SimpleReceiver",
    "SimpleTransmitter",
    "episode_trial",
    "run_radio_experiment",
    "traffic_trial",
]

SCHEMES = ("shared", "per_robot")
#: The table's rows and columns (issue: copies × packet loss, corruption on).
COPIES = (1, 2, 3, 5)
LOSSES = (0.0, 0.1, 0.3, 0.5)
ROBOT_IDS = (1, 2, 3)
_TAGS = 120  # command indices a MORHD tag tells apart per robot (3 × 120 = 360 degrees)


@dataclass(frozen=True)
class RadioExperimentConfig:
    """Settings of the C.4.3 radio experiment (see the module docstring for the choices).

    Attributes
    ----------
    corruption : float
        Probability that a packet that is not lost arrives with one byte error.
    switch_delay_s : float
        Per-robot channels: the PC transceiver's delay to change channel (s).
    crosstalk : float
        Per-robot channels: probability that a packet is also heard on each neighbouring
        robot's channel.
    frames : int
        Open-loop trial: frames (10 Hz) of command traffic.
    command_rate : float
        Open-loop trial: probability that a robot gets a new command in a frame.
    camera_hz : float
        Frame rate of the open-loop traffic (the controller runs once per camera frame).
    firmware_period_s : float
        Open-loop trial: period at which the robots read their radio (the firmware loop).
    episodes : int
        Closed-loop episodes per cell (0: none).
    episode_time_limit_s : float
        Time limit of each closed-loop episode (s).
    """

    corruption: float = 0.05
    switch_delay_s: float = 0.05
    crosstalk: float = 0.05
    frames: int = 600
    command_rate: float = 0.4
    camera_hz: float = 10.0
    firmware_period_s: float = 0.02
    episodes: int = 1
    episode_time_limit_s: float = 90.0

    def __post_init__(self) -> None:
        check_real("corruption", self.corruption, high=1.0)
        check_real("switch_delay_s", self.switch_delay_s, high=10.0)
        check_real("crosstalk", self.crosstalk, high=1.0)
        check_int("frames", self.frames, low=1)
        check_real("command_rate", self.command_rate, high=1.0)
        if check_real("camera_hz", self.camera_hz, high=1000.0) <= 0:
            raise ConfigError(f"camera_hz: expected a number > 0, got {self.camera_hz!r}")
        if check_real("firmware_period_s", self.firmware_period_s, high=10.0) <= 0:
            raise ConfigError(
                f"firmware_period_s: expected a number > 0, got {self.firmware_period_s!r}"
            )
        check_int("episodes", self.episodes)
        if check_real("episode_time_limit_s", self.episode_time_limit_s, high=3600.0) <= 0:
            raise ConfigError(
                f"episode_time_limit_s: expected a number > 0, got {self.episode_time_limit_s!r}"
            )


# ------------------------------------------------------------- the per-robot-channel scheme
class AddressedPacket(bytes):
    """Packet bytes with the robot whose channel they go out on (the simple format has no id).

    >>> p = AddressedPacket(b"MORAE", 2)
    >>> p, p.robot_id
    (b'MORAE', 2)
    """

    robot_id: int

    def __new__(cls, data: bytes, robot_id: int) -> AddressedPacket:
        obj = super().__new__(cls, data)
        obj.robot_id = int(robot_id)
        return obj


class SimpleTransmitter:
    """The PC's side of the early scheme: the simple command format, one channel per robot.

    A packet is the 5-character command and its parameters (no ``'Z'``, robot id or sequence
    id: the channel addresses the robot). ``copies`` of every command are sent back to back on
    the robot's channel; the robots are served in turn, all of a robot's pending commands at
    each visit (one channel change per visit, :class:`ChannelHopper`).

    Parameters
    ----------
    robot_ids : sequence of int
    repeats : int
        Copies of every command (the thesis's early scheme sent one; without a sequence id
        every copy heard is executed).

    Examples
    --------
    >>> tx = SimpleTransmitter([1, 2], repeats=2)
    >>> tx.send(2, "MORHD", "090"); tx.send(1, "MORAE")
    >>> [(p, p.robot_id) for p in tx.next_packets()]
    [(b'MORAE', 1), (b'MORAE', 1), (b'MORHD090', 2), (b'MORHD090', 2)]
    """

    def __init__(self, robot_ids: Sequence[int], repeats: int = 1) -> None:
        Transmitter(robot_ids, repeats)  # the same checks of the ids and the copies
        self.robot_ids = tuple(int(r) for r in robot_ids)
        self.repeats = int(repeats)
        self._queues: dict[int, deque[tuple[str, str]]] = {r: deque() for r in self.robot_ids}
        self.sent_commands = 0

    def send(self, robot_id: int, command: str, params: str = "") -> None:
        """Queue ``command`` for ``robot_id`` (validated now; InputError if malformed)."""
        if robot_id not in self._queues:
            raise InputError(f"robot_id: {robot_id!r} is not one of {self.robot_ids}")
        encode(int(robot_id), "X", command, params)  # validates command and params
        self._queues[robot_id].append((command, params))

    @property
    def pending_packets(self) -> int:
        return sum(len(q) for q in self._queues.values()) * self.repeats

    def next_packets(self) -> list[bytes]:
        """Every pending packet, robot by robot, each command ``repeats`` times."""
        out: list[bytes] = []
        for rid in self.robot_ids:
            q = self._queues[rid]
            while q:
                command, params = q.popleft()
                self.sent_commands += 1
                data = (command + params).encode("ascii")
                out += [AddressedPacket(data, rid) for _ in range(self.repeats)]
        return out


_MUX = 0xFF  # marks a channel's bytes in ChannelHopper.receive's stream (never a command byte)


class ChannelHopper:
    """One radio channel per robot and one PC transceiver that hops between them (C.4.3).

    Parameters
    ----------
    robot_ids : sequence of int
        One channel per robot, neighbours in this order (cross-talk reaches the neighbours).
    loss, corruption, latency_s : float
        Of each channel (:class:`~cinav.hose.radio.Channel`).
    switch_delay_s : float
        The transceiver's delay to change channel: a packet for another robot than the last
        one goes on the air this much later ("the USB RF transceptor of the controller PC had
        to change constantly the channel [...] introducing delays").
    crosstalk : float
        Probability that a packet is also heard on each neighbouring channel ("overlapping
        communication channels caused the robots to receive commands not sent to them"); the
        copy is lost or corrupted on its own draw.
    random_state : None, int or numpy.random.Generator

    Attributes
    ----------
    channels : dict of int to Channel
    stats : dict
        ``packets`` sent, ``switches`` of channel, ``crosstalk`` copies heard elsewhere.

    Notes
    -----
    :meth:`receive` returns every channel's new bytes in one stream, each run of bytes behind a
    four-byte mark (``0xFF``, the channel's robot id, the run's length in two bytes); a
    robot's :class:`SimpleReceiver` keeps only its own channel's runs, as a receiver tuned to
    its channel hears only that one.
    """

    def __init__(
        self,
        robot_ids: Sequence[int],
        loss: float = 0.0,
        corruption: float = 0.0,
        latency_s: float = 0.0,
        *,
        switch_delay_s: float = 0.05,
        crosstalk: float = 0.0,
        random_state: Any = None,
    ) -> None:
        Transmitter(robot_ids)  # id checks
        self.robot_ids = tuple(int(r) for r in robot_ids)
        self.switch_delay_s = check_real("switch_delay_s", switch_delay_s, high=10.0)
        self.crosstalk = check_real("crosstalk", crosstalk, high=1.0)
        self._rng = check_random_state(random_state)
        seeds = self._rng.integers(0, 2**63 - 1, len(self.robot_ids))
        self.channels = {
            rid: Channel(loss, corruption, latency_s, random_state=int(s))
            for rid, s in zip(self.robot_ids, seeds, strict=True)
        }
        self.busy_until = 0.0
        self.current: int | None = None
        self._counts = {"packets": 0, "switches": 0, "crosstalk": 0}

    @property
    def stats(self) -> dict[str, int]:
        """``packets`` sent, ``lost`` and ``corrupted`` (cross-talk copies included),
        ``bytes`` received, ``switches`` of channel and ``crosstalk`` copies."""
        totals = {
            k: sum(int(c.stats[k]) for c in self.channels.values())
            for k in ("lost", "corrupted", "bytes")
        }
        return {"packets": self._counts["packets"], **totals, **self._counts}

    def transmit(self, packet: bytes, t: float) -> None:
        """Put an :class:`AddressedPacket` on its robot's channel at ``t`` (or when free)."""
        rid = getattr(packet, "robot_id", None)
        if rid not in self.channels:
            raise InputError(f"packet: expected an AddressedPacket for one of {self.robot_ids}")
        start = max(float(t), self.busy_until)
        if rid != self.current:
            start += self.switch_delay_s
            self._counts["switches"] += int(self.current is not None)
            self.current = rid
        channel = self.channels[rid]
        channel.transmit(bytes(packet), start)
        self.busy_until = channel.busy_until
        self._counts["packets"] += 1
        k = self.robot_ids.index(rid)
        for j in (k - 1, k + 1):
            if 0 <= j < len(self.robot_ids) and self._rng.random() < self.crosstalk:
                self.channels[self.robot_ids[j]].transmit(bytes(packet), start)
                self._counts["crosstalk"] += 1

    def receive(self, t: float) -> bytes:
        """Every channel's bytes arrived by ``t``, each run behind its channel's mark."""
        out = bytearray()
        for rid, channel in self.channels.items():
            data = channel.receive(t)
            if data:
                out += bytes((_MUX, rid, len(data) >> 8, len(data) & 0xFF)) + data
        return bytes(out)


class SimpleReceiver(Receiver):
    """A robot's side of the early scheme: every valid command heard on its channel runs.

    The simple command format has no start byte, robot id or sequence id: the receiver reads a
    5-character command and the parameters its rule asks for (:data:`~cinav.hose.radio.
    COMMANDS`); on a byte that cannot begin a valid packet it drops one byte and tries again
    (``stats['resync']``). Every copy of a repeated command is executed, and so is a command of
    another robot heard through cross-talk.

    Parameters
    ----------
    robot_id : int
        The robot, i.e. the channel it listens to (:class:`ChannelHopper`'s marks).

    Examples
    --------
    >>> r = SimpleReceiver(2)
    >>> r.feed(bytes((0xFF, 2, 0, 10)) + b"MORAEMORAE" + bytes((0xFF, 1, 0, 5)) + b"MORST")
    [('MORAE', ''), ('MORAE', '')]
    """

    def __init__(self, robot_id: int) -> None:
        super().__init__(robot_id)
        self.stats = {**dict.fromkeys(RECEIVER_STATS, 0), "resync": 0}
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[tuple[str, str]]:
        """Consume a :meth:`ChannelHopper.receive` stream; return the commands executed."""
        data = bytes(data)
        mine = bytearray()
        k = 0
        while k + 4 <= len(data):  # split the stream at the channel marks
            if data[k] != _MUX:
                raise InputError("data: expected ChannelHopper.receive's marked stream")
            end = k + 4 + (data[k + 2] << 8 | data[k + 3])
            if data[k + 1] == self.robot_id:
                mine += data[k + 4 : end]
            k = end
        buf = self._buf
        buf += mine
        executed: list[tuple[str, str]] = []
        while len(buf) >= COMMAND_LENGTH:
            spec = COMMANDS.get(buf[:COMMAND_LENGTH].decode("latin-1"))
            if spec is None:
                del buf[0]
                self.stats["resync"] += 1
                continue
            if len(buf) < COMMAND_LENGTH + spec.width:
                break
            params = buf[COMMAND_LENGTH : COMMAND_LENGTH + spec.width].decode("latin-1")
            if not spec.is_valid(params):
                del buf[0]
                self.stats["bad_params"] += 1
                continue
            executed.append((spec.code, params))
            self.stats["executed"] += 1
            del buf[: COMMAND_LENGTH + spec.width]
        return executed


# ------------------------------------------------------------------- the open-loop trial
def _tag(robot_id: int, index: int) -> str:
    """``MORHD`` parameters naming a command: degrees ``3 · (index mod 120) + robot_id − 1``."""
    return COMMANDS[HEADING_COMMAND].format(3 * (index % _TAGS) + robot_id - 1)


def _untag(params: str) -> tuple[int, int]:
    (deg,) = COMMANDS[HEADING_COMMAND].parse(params)
    return deg % 3 + 1, deg // 3


def _radio(
    scheme: str, copies: int, loss: float, cfg: RadioExperimentConfig, rng: np.random.Generator
) -> tuple[Any, Any, dict[int, Receiver]]:
    """Transmitter, air and receivers of ``scheme`` (CRC on the shared channel when corrupting)."""
    seed = int(rng.integers(0, 2**63 - 1))
    if scheme == "shared":
        check = cfg.corruption > 0
        tx: Any = Transmitter(ROBOT_IDS, copies, check=check)
        air: Any = Channel(loss, cfg.corruption, random_state=seed)
        rx: dict[int, Receiver] = {r: Receiver(r, check=check) for r in ROBOT_IDS}
    elif scheme == "per_robot":
        tx = SimpleTransmitter(ROBOT_IDS, copies)
        air = ChannelHopper(
            ROBOT_IDS,
            loss,
            cfg.corruption,
            switch_delay_s=cfg.switch_delay_s,
            crosstalk=cfg.crosstalk,
            random_state=seed,
        )
        rx = {r: SimpleReceiver(r) for r in ROBOT_IDS}
    else:
        raise ConfigError(f"scheme: expected one of {SCHEMES}, got {scheme!r}")
    return tx, air, rx


def traffic_trial(
    scheme: str,
    copies: int,
    loss: float,
    config: RadioExperimentConfig | None = None,
    seed: Any = 0,
) -> dict[str, Any]:
    """One cell of the table, open loop: tagged commands through ``scheme``'s radio.

    Parameters
    ----------
    scheme : {'shared', 'per_robot'}
    copies : int
        Copies of every command (≥ 1).
    loss : float
        Probability that a packet is lost.
    config : RadioExperimentConfig, optional
    seed : int, sequence of int or numpy.random.Generator
        Seeds the traffic and the channels.

    Returns
    -------
    dict
        ``commands`` sent; ``delivered`` (executed at least once by their robot) and
        ``delivery_rate``; ``duplicates`` (executions of a command beyond the first by its
        robot); ``wrong_robot`` (executions of a command sent to another robot); ``garbled``
        (executions of a command never sent); ``latency_median_ms`` and ``latency_p95_ms``
        (from the frame a command was sent to its first execution); ``packets``, ``lost``,
        ``corrupted``; ``switches`` and ``crosstalk`` for ``'per_robot'``.

    Notes
    -----
    Each frame (``camera_hz``) each robot gets a new command with probability
    ``command_rate``; the robots read their radio every ``firmware_period_s``; after the last
    frame the air is drained (until 5 s after it is idle). A command is the heading command
    ``MORHD`` whose degrees encode the robot and the command's index (mod 120), so every
    execution is traced to the command it was.

    Examples
    --------
    >>> cfg = RadioExperimentConfig(frames=50)
    >>> r = traffic_trial("shared", 3, 0.0, cfg, seed=1)
    >>> r["delivery_rate"], r["duplicates"], r["wrong_robot"]
    (1.0, 0, 0)
    """
    cfg = RadioExperimentConfig() if config is None else config
    if not isinstance(cfg, RadioExperimentConfig):
        raise ConfigError(f"config: expected a RadioExperimentConfig, got {type(cfg).__name__}")
    copies = check_int("copies", copies, low=1)
    loss = check_real("loss", loss, high=1.0)
    rng = check_random_state(seed, "seed")
    tx, air, rx = _radio(scheme, copies, loss, cfg, rng)
    frame_s = 1.0 / cfg.camera_hz
    tick_s = cfg.firmware_period_s
    sent_at: dict[tuple[int, int], float] = {}  # (robot, index) -> time sent
    count = dict.fromkeys(ROBOT_IDS, 0)
    first_exec: dict[tuple[int, int], float] = {}
    duplicates = wrong = garbled = 0
    recent: dict[int, deque[int]] = {r: deque(maxlen=_TAGS // 2) for r in ROBOT_IDS}

    def listen(t: float) -> None:
        nonlocal duplicates, wrong, garbled
        data = air.receive(t)
        if not data:
            return
        for rid, receiver in rx.items():
            for _command, params in receiver.feed(data):
                owner, index = _untag(params)
                # the index mod 120 names one of the owner's last 60 commands at most
                match = [k for k in recent[owner] if k % _TAGS == index]
                if not match:
                    garbled += 1
                elif owner != rid:
                    wrong += 1
                elif (rid, match[-1]) in first_exec:
                    duplicates += 1
                else:
                    first_exec[(rid, match[-1])] = t

    t = 0.0
    ticks = max(1, round(frame_s / tick_s))
    for frame in range(cfg.frames):
        t = frame * frame_s
        for rid in ROBOT_IDS:
            if rng.random() < cfg.command_rate:
                k = count[rid]
                count[rid] += 1
                tx.send(rid, HEADING_COMMAND, _tag(rid, k))
                sent_at[(rid, k)] = t
                recent[rid].append(k)
        for packet in tx.next_packets():
            air.transmit(packet, t)
        for tick in range(ticks):
            listen(t + tick * tick_s)
    t = cfg.frames * frame_s
    end = max(t, air.busy_until) + 5.0
    while t <= end:
        listen(t)
        t += tick_s
    commands = len(sent_at)
    delivered = len(first_exec)
    lat = np.array([first_exec[k] - sent_at[k] for k in first_exec]) * 1000.0
    stats = air.stats
    packets, lost, corrupted = (int(stats[k]) for k in ("packets", "lost", "corrupted"))
    extra = {k: int(stats[k]) for k in ("switches", "crosstalk") if k in stats}
    return {
        "scheme": scheme,
        "copies": copies,
        "loss": loss,
        "commands": commands,
        "delivered": delivered,
        "delivery_rate": delivered / commands if commands else math.nan,
        "duplicates": duplicates,
        "wrong_robot": wrong,
        "garbled": garbled,
        "latency_median_ms": float(np.median(lat)) if lat.size else math.nan,
        "latency_p95_ms": float(np.percentile(lat, 95)) if lat.size else math.nan,
        "packets": packets,
        "lost": lost,
        "corrupted": corrupted,
        **extra,
    }


# ----------------------------------------------------------------- the closed-loop trial
class _TruePerceptionLoop(HoseLoop):
    """:class:`HoseLoop` whose perception is the true state's (a perfect Algorithm 4.1).

    No frame is rendered: the curvatures are :func:`~cinav.hose.perception.true_curvature`'s,
    the robot positions the projections of their centres. ``scheme='per_robot'`` replaces the
    radio by the early scheme (:class:`SimpleTransmitter`, :class:`ChannelHopper`,
    :class:`SimpleReceiver` in every robot's firmware).
    """

    def __init__(
        self,
        config: EpisodeConfig,
        seed: Any,
        *,
        scheme: str = "shared",
        radio: RadioExperimentConfig | None = None,
    ) -> None:
        if scheme not in SCHEMES:
            raise ConfigError(f"scheme: expected one of {SCHEMES}, got {scheme!r}")
        self.scheme = scheme
        self.radio_config = RadioExperimentConfig() if radio is None else radio
        self._state_now: HoseState | None = None
        super().__init__(config, seed)
        cam = self.camera
        self._blank = np.zeros((cam.height, cam.width, 3), np.uint8)

    def reset(self, seed: Any = None, *, start: HoseState | None = None) -> None:
        super().reset(seed, start=start)
        if self.scheme == "per_robot":
            cfg, rc = self.config, self.radio_config
            ids = [fw.robot_id for fw in self.firmware]
            self.transmitter = SimpleTransmitter(ids, cfg.radio_copies)  # type: ignore[assignment]
            self.channel = ChannelHopper(  # type: ignore[assignment]
                ids,
                cfg.loss,
                cfg.corruption,
                cfg.latency_s,
                switch_delay_s=rc.switch_delay_s,
                crosstalk=rc.crosstalk,
                random_state=int(self._seeds.integers(0, 2**63 - 1)),
            )
            for fw in self.firmware:
                fw.receiver = SimpleReceiver(fw.robot_id)

    def _acquire(self, state: HoseState | None) -> np.ndarray:
        self._state_now = state
        return self._blank

    def _perceive(self, image: np.ndarray) -> Perception:
        state = self._state_now
        assert state is not None
        c_img, c_floor = true_curvature(state, self.camera)
        g = state.geometry
        robots = np.asarray(state.robots, dtype=float)
        centres = np.column_stack([robots[:, :2], np.full(len(robots), g.robot_height_m / 2)])
        uv = self.camera.project(centres)
        boxes = np.column_stack([uv - 10.0, uv + 10.0])
        return Perception(
            boxes=boxes,
            centroids=uv,
            segments=[None, None],
            curvature=c_img,
            curvature_floor=c_floor,
        )


def episode_trial(
    scheme: str,
    copies: int,
    loss: float,
    config: RadioExperimentConfig | None = None,
    seed: Any = 0,
    *,
    episode: EpisodeConfig | None = None,
) -> dict[str, Any]:
    """One closed-loop hose-transport episode over ``scheme``'s radio (true-state perception).

    Parameters
    ----------
    scheme : {'shared', 'per_robot'}
    copies : int
    loss : float
    config : RadioExperimentConfig, optional
        ``corruption``, ``switch_delay_s``, ``crosstalk`` and ``episode_time_limit_s``.
    seed : int, sequence of int or numpy.random.Generator
        The episode's seed (:class:`~cinav.hose.loop.HoseLoop`): the same seed gives the same
        start in every cell, so the cells differ by the radio only.
    episode : EpisodeConfig, optional
        The rest of the episode's settings (default :class:`EpisodeConfig`).

    Returns
    -------
    dict
        ``success`` (goal reached with no loop on the open floor), ``end_reason``,
        ``time_to_goal_s``, ``loops_on_floor``, ``stops``, ``commands_sent``,
        ``packets_lost`` and ``wall_s``.
    """
    from cinav.hose.episode import _drive

    cfg = RadioExperimentConfig() if config is None else config
    base = EpisodeConfig() if episode is None else episode
    ep = replace(
        base,
        loss=check_real("loss", loss, high=1.0),
        corruption=cfg.corruption,
        radio_copies=check_int("copies", copies, low=1),
        time_limit_s=cfg.episode_time_limit_s,
        record_frames=False,
    )
    t0 = time.perf_counter()
    loop = _TruePerceptionLoop(ep, seed, scheme=scheme, radio=cfg)
    res = _drive(loop, seed)
    return {
        "scheme": scheme,
        "copies": int(copies),
        "loss": float(loss),
        "success": bool(res.goal_reached and not res.loops_on_floor),
        "end_reason": res.end_reason,
        "time_to_goal_s": res.time_to_goal_s,
        "loops_on_floor": bool(res.loops_on_floor),
        "stops": int(sum(res.stops)),
        "commands_sent": res.commands_sent,
        "packets_lost": int(loop.radio_stats["lost"]),
        "wall_s": time.perf_counter() - t0,
    }


def run_radio_experiment(
    config: RadioExperimentConfig | None = None,
    *,
    seed: int = 0,
    copies: Sequence[int] = COPIES,
    losses: Sequence[float] = LOSSES,
    per_robot_copies: Sequence[int] = (1, 3),
    episode_cells: Sequence[tuple[str, int, float]] | None = None,
    progress: Any = None,
) -> dict[str, Any]:
    """The C.4.3 radio table: copies × packet loss, shared channel and per-robot channels.

    Parameters
    ----------
    config : RadioExperimentConfig, optional
        ``episodes`` closed-loop episodes per cell that runs them (0: none).
    seed : int
        Cell ``i`` (in the order of ``rows``) runs its traffic with seed ``(seed, i)``;
        episode ``k`` of every cell starts from seed ``(seed, 1000 + k)``: the same start in
        each cell, so that the cells differ by the radio only.
    copies, losses : sequence
        The table's rows and columns (default 1, 2, 3, 5 × 0, 10, 30, 50 %).
    per_robot_copies : sequence of int
        The copies of the per-robot-channel rows (the thesis's early scheme sent 1).
    episode_cells : sequence of (scheme, copies, loss), optional
        The cells that run closed-loop episodes (default: all; an episode costs seconds).
    progress : callable, optional
        Called with a line of text after each cell.

    Returns
    -------
    dict
        ``config``, ``rows`` (one per cell: :func:`traffic_trial`'s measures plus
        ``episodes``, ``episode_success_rate`` (NaN where none ran) and ``episode_results``)
        and ``seconds``.
    """
    cfg = RadioExperimentConfig() if config is None else config
    if not isinstance(cfg, RadioExperimentConfig):
        raise ConfigError(f"config: expected a RadioExperimentConfig, got {type(cfg).__name__}")
    check_int("seed", seed)
    cells = [("shared", int(c), float(p)) for c in copies for p in losses]
    cells += [("per_robot", int(c), float(p)) for c in per_robot_copies for p in losses]
    with_episodes = (
        None if episode_cells is None else {(str(s), int(c), float(p)) for s, c, p in episode_cells}
    )
    t0 = time.perf_counter()
    rows = []
    for i, (scheme, c, p) in enumerate(cells):
        row = traffic_trial(scheme, c, p, cfg, seed=(seed, i))
        n = cfg.episodes if with_episodes is None or (scheme, c, p) in with_episodes else 0
        eps = [episode_trial(scheme, c, p, cfg, seed=(seed, 1000 + k)) for k in range(n)]
        row["episodes"] = len(eps)
        row["episode_success_rate"] = sum(e["success"] for e in eps) / len(eps) if eps else math.nan
        row["episode_results"] = eps
        rows.append(row)
        if progress is not None:
            progress(f"{scheme} copies={c} loss={p:.0%}: delivery {row['delivery_rate']:.3f}")
    return {
        "config": {**asdict(cfg), "seed": seed},
        "rows": rows,
        "seconds": time.perf_counter() - t0,
    }
