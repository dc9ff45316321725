"""The progress bar writes lines, not carriage returns, when its output is not a terminal."""

import io

from groupleader.core.progress import progress_bar


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_log_gets_one_line_per_interval_and_no_carriage_returns():
    log = io.StringIO()
    bar = progress_bar(total=1000, desc="clip", file=log)  # 5 s apart: a fast loop prints twice
    for _ in range(1000):
        bar.update(1)
    bar.close()
    text = log.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert 1 <= len(lines) <= 2 and lines[-1].startswith("clip: 1000/1000 frames [")


def test_every_refresh_is_a_line_of_its_own_when_the_interval_allows():
    log = io.StringIO()
    bar = progress_bar(total=3, desc="clip", file=log, interval=0)
    for _ in range(3):
        bar.update(1)
    bar.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue()
    assert [line.split(" frames")[0] for line in lines[:4]] == ["clip: 0/3", "clip: 1/3", "clip: 2/3", "clip: 3/3"]


def test_a_terminal_keeps_the_redrawn_bar():
    tty = Terminal()
    bar = progress_bar(total=3, desc="clip", file=tty)
    bar.update(3)
    bar.close()
    assert "\r" in tty.getvalue()


def test_quiet_writes_nothing():
    log = io.StringIO()
    bar = progress_bar(total=3, desc="clip", file=log, disable=True)
    bar.update(3)
    bar.close()
    assert log.getvalue() == ""
