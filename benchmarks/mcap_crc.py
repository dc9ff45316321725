"""What checking MCAP chunk CRCs costs: reading every message of the shared PETS09 S3-MF1 log
with mcap's ``SeekingReader`` (no CRC check, what analyze did before) and with our reader
(``mcap_read._indexed_in_log_time_order``: every chunk's CRC checked, damaged chunks named).
Both must give the same messages in the same order; best of 5 runs.

    PYTHONPATH=. python benchmarks/mcap_crc.py [LOG.mcap]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from mcap.reader import SeekingReader

from groupleader.io.mcap_read import _indexed_in_log_time_order, image_topics

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT.parent / "shared" / "datasets" / "pets09-s3mf1-mcap" / "pets09_s3mf1_compressed.mcap"


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    topic = image_topics(path)[0].topic

    def plain() -> list[int]:
        with open(path, "rb") as f:
            return [m.log_time for _, _, m in SeekingReader(f).iter_messages(topics=[topic])]

    def checked() -> list[int]:
        return [m.log_time for _, _, m in _indexed_in_log_time_order(path, topic)]

    assert plain() == checked(), "the CRC-checked reader must give the same messages in the same order"
    for name, read in (("SeekingReader, no CRC check", plain), ("ours, every chunk CRC checked", checked)):
        times = []
        for _ in range(5):
            began = time.perf_counter()
            n = len(read())
            times.append(time.perf_counter() - began)
        print(f"{name}: {min(times) * 1000:.1f} ms for {n} messages ({path.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
