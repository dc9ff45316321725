"""The command line as a user meets it, for the bad-input tests: run a command, read its lines."""

from __future__ import annotations

from click.testing import CliRunner

from groupleader.cli.main import cli


def invoke(*args):
    """Run ``groupleader ARGS``; returns (result, its non-empty output lines)."""
    result = CliRunner().invoke(cli, [str(a) for a in args])
    lines = [line for line in result.output.strip().splitlines() if line]
    return result, lines


def one_line(result, lines, code, *needles):
    """The command failed with exit ``code`` in exactly one line holding every needle, no traceback."""
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert len(lines) == 1, result.output
    for needle in needles:
        assert str(needle) in lines[0], lines[0]
