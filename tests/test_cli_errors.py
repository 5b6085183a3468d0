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


def test_an_oserror_that_escapes_a_reader_is_one_line(monkeypatch, capsys):
    import cinav.cli as cli

    def broken(*args, **kwargs):
        raise PermissionError(13, "Permission denied", "/data/walk/x.dat")

    monkeypatch.setattr(cli, "app", broken)
    assert cli.main(["anything"]) == 1
    err = capsys.readouterr().err
    assert err == "cinav: error: /data/walk/x.dat: Permission denied\n"
