"""The progress bar: tqdm on a terminal; on a log file or a pipe, one plain line every few
seconds instead of a stream of carriage returns that a log would keep as one huge line."""

from __future__ import annotations

import sys
from typing import IO

from tqdm import tqdm

#: Seconds between two progress lines when the output is not a terminal.
LOG_INTERVAL = 5.0


class _Lines:
    """A stream that turns each tqdm refresh (``\\r`` + bar) into one line of its own."""

    def __init__(self, stream: IO[str]):
        self.stream = stream

    def write(self, text: str) -> None:
        text = text.replace("\r", "").rstrip()
        if text:
            self.stream.write(text + "\n")

    def flush(self) -> None:
        self.stream.flush()


def progress_bar(*, total: int | None, desc: str, disable: bool = False, file: IO[str] | None = None,
                 interval: float = LOG_INTERVAL) -> tqdm:
    """A tqdm bar on ``file`` (default stderr) counting frames: redrawn in place on a terminal
    (and cleared at the end), one line per ``interval`` seconds and a last line otherwise."""
    stream = sys.stderr if file is None else file
    isatty = getattr(stream, "isatty", None)
    if isatty is not None and isatty():
        return tqdm(total=total, unit="frame", desc=desc, disable=disable, leave=False, file=stream)
    return tqdm(total=total, unit="frame", desc=desc, disable=disable, leave=True, file=_Lines(stream),
                mininterval=interval, maxinterval=max(interval, 10.0),
                bar_format="{desc}: {n_fmt}/{total_fmt} frames [{elapsed}<{remaining}, {rate_fmt}]")
