"""Scheduling helpers of the pipeline's speed options (ours, not in the paper).

``prefetch`` decodes frames on a thread of its own into a bounded queue: OpenCV releases the GIL
while decoding, so decode overlaps detection on a second core, and at most ``ahead`` frames are
held, whatever the video's length. Frames come out in source order, and a source error is raised
in the consumer at the position it happened, so partial results stay exactly those of a
single-threaded run.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")

_END = object()


def prefetch(items: Iterable[T], *, ahead: int) -> Iterator[T]:
    """``items`` iterated on a background thread, at most ``ahead`` (>= 1) of them waiting.

    Closing the returned generator (or an exception in the consumer) stops the thread at its next
    item; the source's own exception is re-raised here, after the items before it.
    """
    q: queue.Queue = queue.Queue(maxsize=max(1, ahead))
    stop = threading.Event()

    def put(entry) -> bool:
        while not stop.is_set():
            try:
                q.put(entry, timeout=0.05)
                return True
            except queue.Full:
                continue
        return False

    source = iter(items)

    def produce() -> None:
        try:
            for item in source:
                if not put((item, None)):
                    return
        except BaseException as exc:  # handed to the consumer, which re-raises it in order
            put((_END, exc))
            return
        finally:
            close = getattr(source, "close", None)
            if close is not None:  # releases the decoder in this thread, not at garbage collection
                close()
        put((_END, None))

    thread = threading.Thread(target=produce, name="groupleader-decode", daemon=True)
    thread.start()
    try:
        while True:
            item, error = q.get()
            if item is _END:
                if error is not None:
                    raise error
                return
            yield item
    finally:
        stop.set()
        thread.join(timeout=5.0)
