"""The CLI's error contract: one bounded line, exit 1, nothing written."""

from __future__ import annotations

from cinav.cli import MAX_MESSAGE_CHARS, _one_line
from cinav.errors import ConfigError


def test_error_line_is_one_bounded_line():
    exc = ConfigError("value: expected a number, got " + repr(list(range(100_000))) + "\nnext")
    line = _one_line(exc)
    assert "\n" not in line and len(line) == MAX_MESSAGE_CHARS and line.endswith("…")
    assert _one_line(ConfigError("short\n  message")) == "short message"
    assert _one_line(ConfigError("")) == "ConfigError"
