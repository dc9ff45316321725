"""Errors the CLI turns into one-line messages and exit codes (2: bad input/usage, 1: processing failure)."""

from __future__ import annotations


class GroupleaderError(Exception):
    """Base class: carries the exit status the CLI should use."""

    exit_code = 1


class InputError(GroupleaderError):
    """The user's input is wrong: a missing file, an unreadable format, a malformed row."""

    exit_code = 2

    def __init__(self, path: object, problem: str, *, line: int | None = None):
        self.path = str(path)
        self.problem = problem
        self.line = line
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {problem}")


class ProcessingError(GroupleaderError):
    """Something failed while processing input that looked valid (e.g. a video that stops decoding)."""

    exit_code = 1
