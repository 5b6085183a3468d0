"""The station's messages and on-line parameters, validated with pydantic (thesis C.4.3).

C.4.3: "Several parameters of the control heuristic could be changed on-line through the GUI."
Every message the page sends (over the WebSocket or ``POST /api/command``) is one of the models
below, told apart by its ``type``; :func:`parse_message` turns any JSON value into one of them
or a :class:`~cinav.errors.InputError` whose one-line message the page shows. A value that
passes here may still be refused by the loop's own checks (e.g. ``stretched_max`` not below
the current ``shrunk_min``, :class:`cinav.hose.control.ControlParams`); either way nothing of
the message is applied and the old values stay in force.
"""

from __future__ import annotations

import itertools
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator

from cinav.errors import InputError

__all__ = [
    "CONTROL_ACTIONS",
    "CalibrateMessage",
    "ControlMessage",
    "Message",
    "ParamsMessage",
    "ParamsUpdate",
    "RecordMessage",
    "RoiMessage",
    "ViewMessage",
    "parse_message",
]

#: The page's buttons (C.4.3's on-line control; ``estop`` holds the robots, ``release`` ends it).
CONTROL_ACTIONS = ("start", "pause", "step", "reset", "estop", "release")

_Strict = ConfigDict(extra="forbid", strict=False)


class ParamsUpdate(BaseModel):
    """On-line parameters; a field left out keeps its value.

    Attributes
    ----------
    stretched_max, shrunk_min : float
        Algorithm 4.2's curvature thresholds (thesis 0.15 and 0.30), in [0, 5].
    speed_cruise, speed_fast : float
        Forward speed (m/s) of the *cruise* and *fast* levels, in [0, 0.5].
    leader_speed : {'stop', 'cruise', 'fast'}
    leader_heading_deg : float
        Turn the hand's knob: the leader's heading (degrees from +x) from now on.
    hand_waypoints : list of (time_s, heading_deg)
        Replace the hand's waypoints (times from the start, increasing).
    radio_copies : int
        Copies of every command (Algorithm C.1 sends 3), 1..100.
    refresh_frames : int
        Every robot's level and heading are sent again every this many frames (0: only
        changes), 0..1000.
    unseen : {'hold', 'stop', 'cruise'}
        What a follower does while its segment is not seen.
    """

    model_config = _Strict

    stretched_max: Annotated[float, Field(ge=0.0, le=5.0, allow_inf_nan=False)] | None = None
    shrunk_min: Annotated[float, Field(ge=0.0, le=5.0, allow_inf_nan=False)] | None = None
    speed_cruise: Annotated[float, Field(ge=0.0, le=0.5, allow_inf_nan=False)] | None = None
    speed_fast: Annotated[float, Field(ge=0.0, le=0.5, allow_inf_nan=False)] | None = None
    leader_speed: Literal["stop", "cruise", "fast"] | None = None
    leader_heading_deg: Annotated[float, Field(ge=-360.0, le=360.0, allow_inf_nan=False)] | None = (
        None
    )
    hand_waypoints: (
        Annotated[
            list[
                tuple[
                    Annotated[float, Field(ge=0.0, le=3600.0, allow_inf_nan=False)],
                    Annotated[float, Field(ge=-360.0, le=360.0, allow_inf_nan=False)],
                ]
            ],
            Field(max_length=1000),
        ]
        | None
    ) = None
    radio_copies: Annotated[int, Field(ge=1, le=100)] | None = None
    refresh_frames: Annotated[int, Field(ge=0, le=1000)] | None = None
    unseen: Literal["hold", "stop", "cruise"] | None = None

    @model_validator(mode="after")
    def _thresholds_in_order(self) -> ParamsUpdate:
        lo, hi = self.stretched_max, self.shrunk_min
        if lo is not None and hi is not None and not lo < hi:
            raise ValueError(f"stretched_max ({lo}) must be below shrunk_min ({hi})")
        wps = self.hand_waypoints
        if wps is not None and any(b[0] <= a[0] for a, b in itertools.pairwise(wps)):
            raise ValueError("hand_waypoints: times must increase")
        return self

    def changes(self) -> dict[str, Any]:
        """The fields that were given."""
        return self.model_dump(exclude_none=True)


#: The :class:`cinav.hose.control.ControlParams` fields among :class:`ParamsUpdate`'s.
CONTROL_FIELDS = (
    "stretched_max",
    "shrunk_min",
    "speed_cruise",
    "speed_fast",
    "leader_speed",
    "refresh_frames",
    "unseen",
)


class ControlMessage(BaseModel):
    """A button: ``start``, ``pause``, ``step`` (one frame), ``reset``, ``estop``, ``release``."""

    model_config = _Strict
    type: Literal["control"]
    action: Literal["start", "pause", "step", "reset", "estop", "release"]


class ParamsMessage(BaseModel):
    """New on-line parameters (:class:`ParamsUpdate`)."""

    model_config = _Strict
    type: Literal["params"]
    values: ParamsUpdate


_Pixel = Annotated[float, Field(ge=-1e5, le=1e5, allow_inf_nan=False)]
_Metre = Annotated[float, Field(ge=-1e3, le=1e3, allow_inf_nan=False)]


class RoiMessage(BaseModel):
    """The region of interest ``[u0, v0, u1, v1]`` in pixels, or null for the whole frame."""

    model_config = _Strict
    type: Literal["roi"]
    roi: tuple[int, int, int, int] | None


class CalibrateMessage(BaseModel):
    """Floor calibration: the 4 clicked corners and the same corners on the floor.

    ``floor_points`` default to the task area's corners (x ∈ [-1, 2], y ∈ [-0.5, 0.5] m);
    ``reset: true`` goes back to the default camera model.
    """

    model_config = _Strict
    type: Literal["calibrate"]
    image_points: list[tuple[_Pixel, _Pixel]] | None = Field(None, min_length=4, max_length=4)
    floor_points: list[tuple[_Metre, _Metre]] = Field(
        default=[(-1.0, -0.5), (2.0, -0.5), (2.0, 0.5), (-1.0, 0.5)], min_length=4, max_length=4
    )
    focal_px: Annotated[float, Field(gt=10.0, le=1e5, allow_inf_nan=False)] | None = None
    reset: bool = False

    @model_validator(mode="after")
    def _points_or_reset(self) -> CalibrateMessage:
        if not self.reset and self.image_points is None:
            raise ValueError("image_points: click the 4 corners (or send reset: true)")
        return self


class ViewMessage(BaseModel):
    """What the page's camera view shows: the frame or its specular-free image (figure 4.3)."""

    model_config = _Strict
    type: Literal["view"]
    specular_free: bool


class RecordMessage(BaseModel):
    """Start or stop recording: the episode as MP4 and/or GIF, and the JSON-lines log."""

    model_config = _Strict
    type: Literal["record"]
    action: Literal["start", "stop"]
    formats: list[Literal["mp4", "gif"]] = Field(default=["mp4"], max_length=2)


Message = Annotated[
    ControlMessage | ParamsMessage | RoiMessage | CalibrateMessage | ViewMessage | RecordMessage,
    Field(discriminator="type"),
]
_ADAPTER: TypeAdapter[Any] = TypeAdapter(Message)
_TYPES = ("control", "params", "roi", "calibrate", "view", "record")


def _describe(exc: ValidationError) -> str:
    parts = []
    for err in exc.errors()[:3]:
        path = list(err.get("loc", ()))
        if path and path[0] in _TYPES:  # the union's tag
            path = path[1:]
        loc = ".".join(str(p) for p in path)
        msg = str(err.get("msg", "invalid")).removeprefix("Value error, ")
        parts.append(f"{loc}: {msg}" if loc else msg)
    return "; ".join(parts)


def parse_message(data: Any) -> BaseModel:
    """Validate a page message (any JSON value) into one of the message models.

    Raises
    ------
    InputError
        One line saying what was wrong: not an object, an unknown ``type``, a field out of
        range or of the wrong kind.

    Examples
    --------
    >>> parse_message({"type": "control", "action": "pause"}).action
    'pause'
    >>> parse_message({"type": "params", "values": {"radio_copies": 0}})
    Traceback (most recent call last):
    ...
    cinav.errors.InputError: values.radio_copies: Input should be greater than or equal to 1
    """
    if not isinstance(data, dict):
        raise InputError(f"message: expected a JSON object, got {type(data).__name__}")
    if data.get("type") not in _TYPES:
        raise InputError(f"message: expected a 'type' among {', '.join(_TYPES)}")
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as exc:
        raise InputError(_describe(exc)) from None
