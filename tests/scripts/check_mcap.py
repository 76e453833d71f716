#!/usr/bin/env python3
"""A second, independent reader of rmc's MCAP recordings: Foxglove's Python `mcap` package
(and `mcap-ros2-support` to decode the CDR messages with the schema in the file).

    pip install mcap mcap-ros2-support
    python3 tests/scripts/check_mcap.py out/serve/cycles.mcap [--csv out/serve/cycles.csv]

Prints the schema, the channel, the message count and the first message decoded; with --csv,
checks that every decoded message equals the CSV line of the same index (the CSV record written
beside it, or `rmcd export`'s). A file cut short by a killed writer is read up to its last
finished chunk. Optional: CI needs nothing but Rust; the Rust tests read the files with the
`mcap` crate.
"""
import argparse
import math
import sys

from mcap.reader import NonSeekingReader
from mcap_ros2.decoder import DecoderFactory


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("mcap")
    ap.add_argument("--csv")
    a = ap.parse_args()
    rows = []
    with open(a.mcap, "rb") as f:
        # Streamed from the start (not from the summary at the end, which a killed writer never
        # wrote), as Foxglove and `mcap cat` read a file without a footer.
        reader = NonSeekingReader(f, decoder_factories=[DecoderFactory()])
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
                rows.append(decoded)
                if len(rows) == 1:
                    print(f"schema {schema.name} ({schema.encoding}), channel {channel.topic} ({channel.message_encoding})")
                    print(f"first message: {decoded}")
        except Exception as e:  # a torn last chunk: the writer was killed
            print(f"cut short after {len(rows)} messages: {type(e).__name__}: {e}")
    print(f"{len(rows)} messages")
    if a.csv:
        with open(a.csv) as f:
            header = f.readline().strip().split(",")
            lines = [l.strip().split(",") for l in f if l.endswith("\n")]
        n = sum(1 for c in header if c.startswith("q") and c[1:].isdigit())
        for i, (m, l) in enumerate(zip(rows, lines)):
            values = dict(zip(header, l))
            for field in ["seq", "stamp_ns", "state", "response_ns"]:
                if int(values[field]) != getattr(m, field):
                    print(f"message {i}: {field} {getattr(m, field)} != CSV {values[field]}")
                    return 1
            for vec in ["q", "qd", "q_des", "tau"]:
                for j in range(n):
                    x, y = getattr(m, vec)[j], float(values[f"{vec}{j + 1}"])
                    if not (x == y or (math.isnan(x) and math.isnan(y))):
                        print(f"message {i}: {vec}[{j}] {x} != CSV {y}")
                        return 1
        print(f"the first {min(len(rows), len(lines))} messages equal the CSV lines")
    return 0 if rows else 1


if __name__ == "__main__":
    sys.exit(main())
