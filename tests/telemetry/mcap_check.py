#!/usr/bin/env python3
"""Reads an MCAP that `autopilot export mcap` wrote with the `mcap` package (PyPI), the reader
Foxglove's own tools use, and checks it against the LCM log it came from: the summary (schemas,
channels, statistics) and a chunk index are there, every message decodes (JSON against its
channel's encoding), and the message count of each topic equals the LCM log's event count.

    mcap_check.py LOG.lcm OUT.mcap

The LCM log is read here from its published event format (sync word 0xEDA1DA01, event number,
timestamp, channel and data lengths, channel, data), independently of the C++ code."""
import json
import struct
import sys
from collections import Counter

from mcap.reader import make_reader


def lcm_counts(path):
    counts = Counter()
    with open(path, "rb") as f:
        data = f.read()
    at = 0
    while at + 28 <= len(data):
        sync, _num, _t, clen, dlen = struct.unpack_from(">IqqII", data, at)
        if sync != 0xEDA1DA01:
            sys.exit(f"bad LCM sync word at byte {at}")
        channel = data[at + 28:at + 28 + clen].decode()
        counts[channel] += 1
        at += 28 + clen + dlen
    return counts


def main():
    log, out = sys.argv[1], sys.argv[2]
    expected = lcm_counts(log)
    failures = []
    with open(out, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            sys.exit("no summary / statistics in the MCAP")
        if not summary.chunk_indexes:
            failures.append("no chunk index in the summary")
        schemas = {s.id: s for s in summary.schemas.values()}
        topics = Counter()
        for schema, channel, message in reader.iter_messages():
            topics[channel.topic] += 1
            if channel.message_encoding == "json":
                if schema is None or schema.encoding != "jsonschema":
                    failures.append(f"{channel.topic}: JSON without a JSON Schema")
                    continue
                json.loads(schema.data)
                value = json.loads(message.data)
                props = json.loads(schema.data)["properties"]
                missing = set(props) - set(value)
                if missing:
                    failures.append(f"{channel.topic}: fields {sorted(missing)} missing")
        stats = summary.statistics
        if stats.message_count != sum(expected.values()):
            failures.append(f"statistics: {stats.message_count} messages, the log has "
                            f"{sum(expected.values())}")
    if topics != expected:
        failures.append(f"per-topic counts differ: mcap {dict(topics)} lcm {dict(expected)}")
    print(f"{out}: {sum(topics.values())} messages on {len(topics)} topics, "
          f"{len(summary.chunk_indexes)} chunks, {len(schemas)} schemas")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
