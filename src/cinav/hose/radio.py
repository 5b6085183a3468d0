"""The robust radio protocol between the central agent and the SR1 robots (appendix C.4.3).

Thesis, appendix C.4.3 ("Command and communication protocols"), figure C.17 and Algorithm C.1:
all robots share one RF channel (ER-400TRS transceivers); every command packet is

=========  ==========  ===========  ===============  ==========================
``'Z'``    robot id    sequence id  command          parameters
1 char     ``'1'-'9'`` ``'X'|'Y'``  5 chars          fixed width per command
=========  ==========  ===========  ===============  ==========================

"merely repeating several times the desired command will be enough to cope with the problem of
lost commands. To avoid the repeated command to be executed more than once, commands were
labeled with an sequence ID", "'X' and 'Y' values alternate in consecutive commands", and "a
repetition of 3 was enough". The robots are served "in a round-robin schema" (4.2.1).

Framing (the thesis gives the fields, not the framing): "8 characters for a normal command, up to
16 for the largest one". ``'Z'`` + id + sequence + 5-character command is exactly 8 characters, so
a normal command carries no terminator; the parameters have a fixed width that the command
determines (:data:`COMMANDS`), the widest being the two wheel speeds of ``MOWHL`` (8 characters,
16 in all). No valid field contains ``'Z'``, so a ``'Z'`` inside a packet can only be the start
of the next one: the receiver then abandons the broken packet and starts over at that ``'Z'``
(step 1 of Algorithm C.1, "empty communication buffer until a 'Z' is received", without
throwing that ``'Z'`` away). An optional CRC-8 check field (two hex digits, ``check=True`` on
both sides) is this project's addition; without it a byte flipped on the air can turn a packet
into a valid one for another robot or with the other sequence id, which the thesis's format
cannot detect.

The same bytes travel over the simulated :class:`Channel` and over a real serial port
(:class:`SerialLink`, pyserial).
"""

from __future__ import annotations

import math
import numbers
import re
import time
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from cinav._checks import check_random_state
from cinav.errors import ConfigError, InputError

__all__ = [
    "COMMANDS",
    "DEFAULT_BYTE_TIME_S",
    "Channel",
    "CommandSpec",
    "Field",
    "Receiver",
    "SerialLink",
    "Transmitter",
    "crc8",
    "encode",
    "heading_from_param",
    "heading_param",
]

START = b"Z"
SEQUENCE_IDS = ("X", "Y")
COMMAND_LENGTH = 5
HEADER_LENGTH = 3 + COMMAND_LENGTH  # 'Z', robot id, sequence id, command: a normal packet
CHECK_LENGTH = 2
#: ER-400TRS default: 19 200 bit/s, 8N1 framing (10 bits a character).
DEFAULT_BYTE_TIME_S = 10.0 / 19200.0


@dataclass(frozen=True)
class Field:
    """One fixed-width integer parameter: ``width`` characters, a leading sign when ``signed``."""

    width: int
    low: int
    high: int
    signed: bool = False

    @property
    def pattern(self) -> str:
        return ("[+-]" + "[0-9]" * (self.width - 1)) if self.signed else "[0-9]" * self.width

    def format(self, value: int) -> str:
        if self.signed:
            return f"{'-' if value < 0 else '+'}{abs(value):0{self.width - 1}d}"
        return f"{value:0{self.width}d}"


@dataclass(frozen=True)
class CommandSpec:
    """A command of the robots' library: its 5-character code and its parameter rule.

    Attributes
    ----------
    code : str
        Five characters, never ``'Z'`` (the packet start).
    meaning : str
        What the firmware does.
    fields : tuple of Field
        The parameters, concatenated without separators; an empty tuple for a normal command.
    """

    code: str
    meaning: str
    fields: tuple[Field, ...] = ()

    @property
    def width(self) -> int:
        """Number of parameter characters."""
        return sum(f.width for f in self.fields)

    @property
    def _regex(self) -> re.Pattern[str]:
        return re.compile("".join(f"({f.pattern})" for f in self.fields))

    def is_valid(self, params: str) -> bool:
        """Algorithm C.1 step 8(b): the parameters have the width, characters and ranges."""
        if len(params) != self.width:
            return False
        m = self._regex.fullmatch(params)
        if m is None:
            return False
        return all(f.low <= int(g) <= f.high for f, g in zip(self.fields, m.groups(), strict=True))

    def parse(self, params: str) -> tuple[int, ...]:
        """The integer values of valid ``params`` (InputError otherwise)."""
        if not self.is_valid(params):
            raise InputError(f"params: {params!r} is not valid for {self.code} ({self.rule})")
        m = self._regex.fullmatch(params)
        assert m is not None
        return tuple(int(g) for g in m.groups())

    def format(self, *values: int) -> str:
        """Parameter characters for integer ``values`` (checked against the ranges)."""
        if len(values) != len(self.fields):
            raise InputError(f"values: {self.code} takes {len(self.fields)} value(s), got {values}")
        text = "".join(f.format(int(v)) for f, v in zip(self.fields, values, strict=True))
        if not self.is_valid(text):
            raise InputError(f"values: {values} out of range for {self.code} ({self.rule})")
        return text

    @property
    def rule(self) -> str:
        if not self.fields:
            return "no parameters"
        parts = [
            f"{'signed ' if f.signed else ''}{f.width} chars in [{f.low}, {f.high}]"
            for f in self.fields
        ]
        return "; ".join(parts)


#: The command vocabulary the hose controller needs (the thesis's "library of common command
#: controls (advance, accelerate, brake, various turning functions, etc.)"; ``MORAE`` = advance
#: is the thesis's own example, the other codes are this project's).
COMMANDS: dict[str, CommandSpec] = {
    spec.code: spec
    for spec in (
        CommandSpec("MORAE", "advance at cruise speed"),
        CommandSpec("MORFA", "advance at fast speed (accelerate)"),
        CommandSpec("MORST", "stop (brake)"),
        CommandSpec(
            "MORHD",
            "keep the compass heading: degrees counter-clockwise from +x, 000-359",
            (Field(3, 0, 359),),
        ),
        CommandSpec(
            "MOWHL",
            "drive the left and right wheels at signed mm/s (overrides the speed level)",
            (Field(4, -200, 200, signed=True), Field(4, -200, 200, signed=True)),
        ),
    )
}


def _check_vocabulary(commands: dict[str, CommandSpec]) -> None:
    """The packet format's limits on a command vocabulary (Algorithm C.1).

    Raises
    ------
    ConfigError
        When a code is not ``COMMAND_LENGTH`` characters or holds the start byte ``Z``, or a
        packet would exceed the thesis's "up to 16" characters.
    """
    bad = [c for c in commands if len(c) != COMMAND_LENGTH or "Z" in c]
    if bad:
        raise ConfigError(
            f"commands: expected {COMMAND_LENGTH}-character codes without 'Z', got {bad}"
        )
    longest = max(HEADER_LENGTH + spec.width for spec in commands.values())
    if longest > 16:
        raise ConfigError(f"commands: packets of up to 16 characters, got {longest}")


_check_vocabulary(COMMANDS)

#: The speed-level commands of Algorithm 4.2 (``fast`` / ``cruise`` / ``stop``).
SPEED_COMMANDS = {"fast": "MORFA", "cruise": "MORAE", "stop": "MORST"}
HEADING_COMMAND = "MORHD"
WHEELS_COMMAND = "MOWHL"


def heading_param(theta: float) -> str:
    """``MORHD`` parameters for heading ``theta`` (radians, counter-clockwise from +x).

    Whole degrees in [0, 359] (the CMPS03 compass resolves 0.1°; one degree is 3.5 cm of drift
    over the 2 m run, far below the compass's magnetic disturbance).
    """
    if not math.isfinite(theta):
        raise InputError(f"theta: expected a finite heading in radians, got {theta!r}")
    return COMMANDS[HEADING_COMMAND].format(round(math.degrees(theta)) % 360)


def heading_from_param(params: str) -> float:
    """Heading in radians in [0, 2π) from ``MORHD`` parameters."""
    (deg,) = COMMANDS[HEADING_COMMAND].parse(params)
    return math.radians(deg)


_CRC_TABLE = []
for _byte in range(256):
    _crc = _byte
    for _ in range(8):
        _crc = ((_crc << 1) ^ 0x07) & 0xFF if _crc & 0x80 else (_crc << 1) & 0xFF
    _CRC_TABLE.append(_crc)


def crc8(data: bytes) -> int:
    """CRC-8 (polynomial 0x07, initial 0): catches every single-byte error, every burst ≤ 8 bits."""
    crc = 0
    for b in data:
        crc = _CRC_TABLE[crc ^ b]
    return crc


def _check_robot_id(robot_id: object, name: str = "robot_id") -> int:
    if isinstance(robot_id, bool) or not isinstance(robot_id, numbers.Integral):
        raise InputError(f"{name}: expected an int in 1..9, got {robot_id!r}")
    if not 1 <= int(robot_id) <= 9:
        raise InputError(f"{name}: expected an int in 1..9 (one character '1'-'9'), got {robot_id}")
    return int(robot_id)


def encode(
    robot_id: int, sequence: str, command: str, params: str = "", *, check: bool = False
) -> bytes:
    """One packet of figure C.17.

    Parameters
    ----------
    robot_id : int
        1..9, sent as one character ``'1'-'9'``.
    sequence : {'X', 'Y'}
        The sequence id; consecutive commands to one robot alternate.
    command : str
        A code of :data:`COMMANDS`.
    params : str
        Exactly the characters the command's rule asks for (empty for a normal command).
    check : bool
        Append the CRC-8 of everything before it as two upper-case hex digits (this project's
        addition; the receiver must be built with ``check=True`` too).

    Returns
    -------
    bytes
        8 characters for a normal command, up to 16 for ``MOWHL`` (plus 2 with ``check``).

    Examples
    --------
    >>> encode(1, "X", "MORAE")
    b'Z1XMORAE'
    >>> encode(3, "Y", "MORHD", "090")
    b'Z3YMORHD090'
    """
    rid = _check_robot_id(robot_id)
    if sequence not in SEQUENCE_IDS:
        raise InputError(f"sequence: expected 'X' or 'Y', got {sequence!r}")
    spec = COMMANDS.get(command) if isinstance(command, str) else None
    if spec is None:
        raise InputError(f"command: expected one of {sorted(COMMANDS)}, got {command!r}")
    if not isinstance(params, str) or not spec.is_valid(params):
        raise InputError(f"params: {params!r} is not valid for {command} ({spec.rule})")
    packet = f"Z{rid}{sequence}{command}{params}".encode("ascii")
    if check:
        packet += f"{crc8(packet):02X}".encode("ascii")
    return packet


# receiver states (Algorithm C.1 steps)
_WAIT_START, _ROBOT, _SEQUENCE, _COMMAND, _PARAMS, _CHECK = range(6)
_Z = ord("Z")
_SEQ_BYTES = {ord("X"): "X", ord("Y"): "Y"}
_ROBOT_BYTES = frozenset(range(ord("1"), ord("9") + 1))

#: Counters of :attr:`Receiver.stats`.
RECEIVER_STATS = (
    "executed",
    "other_robot",
    "repeat",
    "bad_robot_id",
    "bad_sequence",
    "bad_command",
    "bad_params",
    "bad_check",
    "truncated",
)


class Receiver:
    """The robot's side of the protocol: Algorithm C.1, one byte at a time.

    Given the robot with ID = # and expected command sequence ID = $:

    1. empty the communication buffer until a ``'Z'`` is received;
    2-3. read the robot id; if it is not #, go to 1;
    4-5. read the sequence id; if it is not $, go to 1;
    6-7. read the 5-character command; go to 1 if it is invalid;
    8. if the command has parameters, read them and go to 1 if they are invalid;
    9. execute the command;
    10. change the expected sequence id.

    Notes
    -----
    The thesis's text says "it checks if the sequence ID is the same than the last executed
    command. If it is the same, it discards the packet" and "discards all the packets it
    receives until a packet with different sequence ID is read". With two sequence ids this
    equals step 5 once a command has run; before the first one there is no "last executed"
    command, so either id is accepted (``expected=None``); pass ``expected='X'`` for the
    literal reading of step 5 with a fixed initial $.

    A robot that misses all copies of a command also discards the next one (it carries the
    id of the last executed command); the command after that runs. State-setting commands sent
    again periodically (:class:`cinav.hose.control.Controller`) bound the effect.

    Parameters
    ----------
    robot_id : int
        This robot's id, 1..9.
    check : bool
        Expect and verify the CRC-8 field of ``encode(..., check=True)``.
    expected : {'X', 'Y'} or None
        The expected sequence id before the first command.

    Attributes
    ----------
    stats : dict of str to int
        Packets executed and discarded by reason (:data:`RECEIVER_STATS`).
    last_sequence : str or None
        The sequence id of the last executed command.

    Examples
    --------
    >>> r = Receiver(2)
    >>> r.feed(b"Z2XMORAE" * 3 + b"Z1YMORST" + b"Z2YMORHD045")
    [('MORAE', ''), ('MORHD', '045')]
    """

    def __init__(self, robot_id: int, *, check: bool = False, expected: str | None = None):
        self.robot_id = _check_robot_id(robot_id)
        if expected is not None and expected not in SEQUENCE_IDS:
            raise ConfigError(f"expected: expected 'X', 'Y' or None, got {expected!r}")
        self.check = bool(check)
        self.last_sequence: str | None = (
            None if expected is None else ("Y" if expected == "X" else "X")
        )
        self.stats: dict[str, int] = dict.fromkeys(RECEIVER_STATS, 0)
        self._id_byte = ord(str(self.robot_id))
        self._state = _WAIT_START
        self._packet = bytearray()
        self._need = 0
        self._spec: CommandSpec | None = None

    @property
    def expected(self) -> str | None:
        """The sequence id $ that step 5 accepts (None: either, nothing executed yet)."""
        if self.last_sequence is None:
            return None
        return "Y" if self.last_sequence == "X" else "X"

    def _drop(self, reason: str) -> None:
        self.stats[reason] += 1
        self._state = _WAIT_START

    def feed(self, data: bytes) -> list[tuple[str, str]]:
        """Consume received bytes; return the commands executed, in order, as (code, params).

        A packet may be split over several calls.
        """
        executed: list[tuple[str, str]] = []
        packet = self._packet
        for b in bytes(data):
            if b == _Z:
                if self._state != _WAIT_START:
                    self.stats["truncated"] += 1
                self._state = _ROBOT
                packet.clear()
                packet.append(b)
                continue
            state = self._state
            if state == _WAIT_START:
                continue
            packet.append(b)
            if state == _ROBOT:
                if b not in _ROBOT_BYTES:
                    self._drop("bad_robot_id")
                elif b != self._id_byte:
                    self._drop("other_robot")
                else:
                    self._state = _SEQUENCE
            elif state == _SEQUENCE:
                seq = _SEQ_BYTES.get(b)
                if seq is None:
                    self._drop("bad_sequence")
                elif seq == self.last_sequence:
                    self._drop("repeat")
                else:
                    self._state = _COMMAND
                    self._need = COMMAND_LENGTH
            else:
                self._need -= 1
                if self._need:
                    continue
                if state == _COMMAND:
                    spec = COMMANDS.get(packet[3:HEADER_LENGTH].decode("latin-1"))
                    if spec is None:
                        self._drop("bad_command")
                        continue
                    self._spec = spec
                    if spec.width:
                        self._state, self._need = _PARAMS, spec.width
                        continue
                elif state == _PARAMS:
                    assert self._spec is not None
                    if not self._spec.is_valid(packet[HEADER_LENGTH:].decode("latin-1")):
                        self._drop("bad_params")
                        continue
                else:  # _CHECK
                    body, tail = bytes(packet[:-CHECK_LENGTH]), bytes(packet[-CHECK_LENGTH:])
                    if tail != f"{crc8(body):02X}".encode("ascii"):
                        self._drop("bad_check")
                        continue
                if self.check and state != _CHECK:
                    self._state, self._need = _CHECK, CHECK_LENGTH
                    continue
                self._execute(packet, executed)
        return executed

    def _execute(self, packet: bytearray, executed: list[tuple[str, str]]) -> None:
        assert self._spec is not None
        end = HEADER_LENGTH + self._spec.width
        executed.append((self._spec.code, packet[HEADER_LENGTH:end].decode("ascii")))
        self.last_sequence = chr(packet[2])
        self.stats["executed"] += 1
        self._state = _WAIT_START


class Transmitter:
    """The central agent's side: command queues, alternating sequence ids, 3 copies, round robin.

    Parameters
    ----------
    robot_ids : sequence of int
        The robots on the shared channel (1..9 each, no repeats); the round robin visits them
        in this order.
    repeats : int
        Copies of every command ("a repetition of 3 was enough").
    check : bool
        Append the CRC-8 field (:func:`encode`).

    Notes
    -----
    Round robin is per copy: each turn gives every robot with a pending command one copy of
    it, so the three copies of one robot's command are interleaved with the other robots'
    (``A B C A B C A B C``), which spreads them in time against a burst of interference. A
    robot's next command goes on the air only after all copies of the previous one, so the
    receiver never sees the two sequence ids mixed. The sequence id is taken when a command's
    first copy is sent: ``X`` for a robot's first command, then alternating.

    Examples
    --------
    >>> tx = Transmitter([1, 2])
    >>> tx.send(1, "MORAE"); tx.send(2, "MORST"); tx.send(1, "MORST")
    >>> tx.next_packets(4)
    [b'Z1XMORAE', b'Z2XMORST', b'Z1XMORAE', b'Z2XMORST']
    >>> tx.next_packets()
    [b'Z1XMORAE', b'Z2XMORST', b'Z1YMORST', b'Z1YMORST', b'Z1YMORST']
    """

    def __init__(self, robot_ids: Sequence[int], repeats: int = 3, *, check: bool = False):
        ids = [_check_robot_id(r, "robot_ids") for r in robot_ids]
        if not ids or len(set(ids)) != len(ids):
            raise ConfigError(f"robot_ids: expected distinct ids in 1..9, got {list(robot_ids)}")
        count: object = repeats  # checked as object: mypy's int is no numbers.Integral
        if isinstance(count, bool) or not isinstance(count, numbers.Integral) or count < 1:
            raise ConfigError(f"repeats: expected an int >= 1, got {repeats!r}")
        self.robot_ids = tuple(ids)
        self.repeats = int(repeats)
        self.check = bool(check)
        self._queues: dict[int, deque[tuple[str, str]]] = {r: deque() for r in ids}
        self._current: dict[int, tuple[bytes, int] | None] = dict.fromkeys(ids)
        self._next_sequence = dict.fromkeys(ids, "X")
        self._cursor = 0
        self.sent_commands = 0

    def send(self, robot_id: int, command: str, params: str = "") -> None:
        """Queue ``command`` for ``robot_id`` (validated now; InputError if malformed)."""
        rid = _check_robot_id(robot_id)
        if rid not in self._queues:
            raise InputError(f"robot_id: {rid} is not one of this transmitter's {self.robot_ids}")
        encode(rid, "X", command, params)  # validates command and params
        self._queues[rid].append((command, params))

    @property
    def pending_packets(self) -> int:
        """Packets still to send (copies left of the commands in progress and queued)."""
        n = sum(len(q) for q in self._queues.values()) * self.repeats
        return n + sum(c[1] for c in self._current.values() if c is not None)

    def _head(self, rid: int) -> tuple[bytes, int] | None:
        cur = self._current[rid]
        if cur is None and self._queues[rid]:
            command, params = self._queues[rid].popleft()
            seq = self._next_sequence[rid]
            self._next_sequence[rid] = "Y" if seq == "X" else "X"
            cur = (encode(rid, seq, command, params, check=self.check), self.repeats)
            self._current[rid] = cur
            self.sent_commands += 1
        return cur

    def next_packets(self, max_packets: int | None = None) -> list[bytes]:
        """The next packets to put on the air, in round-robin order (all of them by default)."""
        if max_packets is not None and (
            isinstance(max_packets, bool)
            or not isinstance(max_packets, numbers.Integral)
            or max_packets < 0
        ):
            raise InputError(f"max_packets: expected None or an int >= 0, got {max_packets!r}")
        out: list[bytes] = []
        n = len(self.robot_ids)
        idle = 0
        while idle < n and (max_packets is None or len(out) < max_packets):
            rid = self.robot_ids[self._cursor]
            self._cursor = (self._cursor + 1) % n
            cur = self._head(rid)
            if cur is None:
                idle += 1
                continue
            idle = 0
            packet, left = cur
            out.append(packet)
            self._current[rid] = (packet, left - 1) if left > 1 else None
        return out


class Channel:
    """One shared radio channel: serial air time, latency, packet loss and corruption.

    Every robot hears the same byte stream (:meth:`receive`), as on the thesis's single RF
    channel; loss and corruption are drawn per packet, so they hit every listener alike.

    Parameters
    ----------
    loss : float
        Probability that a packet is lost entirely.
    corruption : float
        Probability that a packet that is not lost arrives with one error: a byte replaced by a
        different random byte, a byte dropped, or a random byte inserted (``corruption_kinds``).
    latency_s : float
        Delay from the end of a byte's air time to its arrival.
    byte_time_s : float
        Air time of one character (default 19 200 bit/s with 8N1 framing, the ER-400TRS's
        default rate).
    random_state : None, int or numpy.random.Generator
        Seed of the loss and corruption draws.
    corruption_kinds : sequence of {'flip', 'drop', 'insert'}

    Notes
    -----
    Packets go on the air one after another (a packet sent while the channel is busy waits),
    and a lost packet still takes its air time. Bytes never overtake each other.
    """

    KINDS = ("flip", "drop", "insert")

    def __init__(
        self,
        loss: float = 0.0,
        corruption: float = 0.0,
        latency_s: float = 0.0,
        *,
        byte_time_s: float = DEFAULT_BYTE_TIME_S,
        random_state: Any = None,
        corruption_kinds: Sequence[str] = KINDS,
    ):
        for name, p in (("loss", loss), ("corruption", corruption)):
            if isinstance(p, bool) or not isinstance(p, numbers.Real) or not 0.0 <= p <= 1.0:
                raise ConfigError(f"{name}: expected a probability in [0, 1], got {p!r}")
        for name, v in (("latency_s", latency_s), ("byte_time_s", byte_time_s)):
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not 0.0 <= v < math.inf:
                raise ConfigError(f"{name}: expected a finite number >= 0, got {v!r}")
        kinds = tuple(corruption_kinds)
        if not kinds or any(k not in self.KINDS for k in kinds):
            raise ConfigError(f"corruption_kinds: expected some of {self.KINDS}, got {kinds}")
        self.loss = float(loss)
        self.corruption = float(corruption)
        self.latency_s = float(latency_s)
        self.byte_time_s = float(byte_time_s)
        self.corruption_kinds = kinds
        self._rng = check_random_state(random_state)
        self._air: deque[list[Any]] = deque()  # [arrival of byte 0, bytes, bytes delivered]
        self.busy_until = 0.0
        self.stats = {"packets": 0, "lost": 0, "corrupted": 0, "bytes": 0}

    def airtime(self, n_bytes: int) -> float:
        """Seconds of air time for ``n_bytes`` characters."""
        return n_bytes * self.byte_time_s

    def _corrupt(self, data: bytes) -> bytes:
        rng = self._rng
        kind = self.corruption_kinds[int(rng.integers(len(self.corruption_kinds)))]
        buf = bytearray(data)
        if kind == "flip":
            j = int(rng.integers(len(buf)))
            buf[j] = (buf[j] + int(rng.integers(1, 256))) % 256
        elif kind == "drop":
            del buf[int(rng.integers(len(buf)))]
        else:
            buf.insert(int(rng.integers(len(buf) + 1)), int(rng.integers(256)))
        return bytes(buf)

    def transmit(self, packet: bytes, t: float) -> None:
        """Put ``packet`` on the air at time ``t`` (or when the channel is free)."""
        if not isinstance(packet, (bytes, bytearray)) or not packet:
            raise InputError(f"packet: expected non-empty bytes, got {packet!r}")
        if not math.isfinite(t):
            raise InputError(f"t: expected a finite time in seconds, got {t!r}")
        start = max(float(t), self.busy_until)
        self.busy_until = start + self.airtime(len(packet))
        self.stats["packets"] += 1
        lost = self._rng.random() < self.loss
        corrupt = self._rng.random() < self.corruption
        if lost:
            self.stats["lost"] += 1
            return
        data = bytes(packet)
        if corrupt:
            self.stats["corrupted"] += 1
            data = self._corrupt(data)
        if data:
            self._air.append([start + self.byte_time_s + self.latency_s, data, 0])

    def receive(self, t: float) -> bytes:
        """The bytes that have arrived by time ``t`` and were not returned before."""
        out = bytearray()
        bt = self.byte_time_s
        while self._air:
            first, data, done = self._air[0]
            if t < first:
                break
            if t >= first + (len(data) - 1) * bt:
                n = len(data)
            else:
                n = min(len(data), int((t - first) / bt + 1e-9) + 1)
            out += data[done:n]
            if n < len(data):
                self._air[0][2] = n
                break
            self._air.popleft()
        self.stats["bytes"] += len(out)
        return bytes(out)


class SerialLink:
    """Packets over a real serial port (pyserial), e.g. the USB RF adaptor of the thesis.

    Parameters
    ----------
    port : serial.SerialBase
        An open pyserial port (``serial.Serial``, ``serial.serial_for_url('loop://')``, …); any
        object with ``write``, ``read`` and ``in_waiting`` works.

    Examples
    --------
    >>> link = SerialLink.open("loop://")
    >>> link.write([encode(1, "X", "MORAE")] * 3)
    24
    >>> Receiver(1).feed(link.read(24, timeout_s=1.0))
    [('MORAE', '')]
    >>> link.close()
    """

    def __init__(self, port: Any):
        for attr in ("write", "read", "in_waiting"):
            if not hasattr(port, attr):
                raise InputError(f"port: expected a pyserial port, {port!r} has no {attr!r}")
        self.port = port

    @classmethod
    def open(cls, url: str, *, baudrate: int = 19200, **kwargs: Any) -> SerialLink:
        """Open ``url`` with ``serial.serial_for_url`` (a device path, ``loop://``, …)."""
        try:
            import serial
        except ImportError as exc:  # pragma: no cover - pyserial is a dependency
            raise ConfigError("SerialLink needs pyserial: pip install pyserial") from exc
        kwargs.setdefault("timeout", 0)
        return cls(serial.serial_for_url(url, baudrate=baudrate, **kwargs))

    def write(self, packets: bytes | Iterable[bytes]) -> int:
        """Write one packet or several, in order; return the number of bytes written."""
        data = bytes(packets) if isinstance(packets, (bytes, bytearray)) else b"".join(packets)
        n = self.port.write(data)
        self.port.flush()
        return len(data) if n is None else int(n)

    def read(self, n_bytes: int | None = None, *, timeout_s: float = 0.0) -> bytes:
        """Bytes available now; with ``n_bytes``, wait up to ``timeout_s`` until that many came."""
        out = bytearray()
        deadline = time.monotonic() + timeout_s
        while True:
            waiting = self.port.in_waiting
            if waiting:
                want = waiting if n_bytes is None else min(waiting, n_bytes - len(out))
                out += self.port.read(want)
            done = len(out) >= n_bytes if n_bytes is not None else bool(out) or not timeout_s
            if done or time.monotonic() >= deadline:
                return bytes(out)
            time.sleep(0.001)

    def close(self) -> None:
        self.port.close()

    def __enter__(self) -> SerialLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
