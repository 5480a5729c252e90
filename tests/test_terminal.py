"""What a user reads in the terminal (issue 24): help shows flags as flags, lines fit the width."""

from __future__ import annotations

import re

import pytest

COMMANDS = ("run", "validate", "schema", "sweep", "report", "reproduce", "identify", "export")


@pytest.mark.parametrize("command", COMMANDS)
def test_help_shows_flags_as_flags(command, cli, monkeypatch):
    monkeypatch.setenv("COLUMNS", "100")
    res = cli(command, "--help")
    assert res.rc == 0, res.err
    text = res.out
    assert "<bool>" not in text, text
    options = text.split("Options:", 1)[1]
    assert "list[" not in options, options  # repeatable options name their value (KEY=VALUE, FILE)
    assert "--help" in text
    for line in text.splitlines():
        assert len(line) <= 100, line
    # a bare flag is listed without a value placeholder
    flags = {"run": "--force", "sweep": "--dry-run", "validate": "--strict", "reproduce": "--quick",
             "schema": "--markdown"}
    if command in flags:
        line = next(ln for ln in text.splitlines() if flags[command] in ln.split())
        assert not re.search(re.escape(flags[command]) + r"\s+<", line), line
