#!/usr/bin/env python3
"""Reads an MCAP that `autopilot export mcap` wrote with the `mcap` package (PyPI), the reader
Foxglove's own tools use, and checks it against the LCM log it came from: the summary (schemas,
channels, statistics) and a chunk index are there, every message decodes (JSON against its
channel's encoding), and the message count of each topic equals the LCM log's event count.

    mcap_check.py LOG.lcm OUT.mcap [FOXGLOVE_SCHEMA_DIR]

The topics in Foxglove's well-known schemas (/scan, /tf, ...) are extra to the log's; with
FOXGLOVE_SCHEMA_DIR (Foxglove's published JSON schemas, e.g. ../shared/specs/foxglove/jsonschema)
and the `jsonschema` package, each such message is validated against its official schema.

The LCM log is read here from its published event format (sync word 0xEDA1DA01, event number,
timestamp, channel and data lengths, channel, data), independently of the C++ code."""
import json
import os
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
    official = {}
    if len(sys.argv) > 3 and os.path.isdir(sys.argv[3]):
        import jsonschema
        for name in os.listdir(sys.argv[3]):
            if name.endswith(".json"):
                with open(os.path.join(sys.argv[3], name)) as f:
                    official["foxglove." + name[:-5]] = jsonschema.Draft202012Validator(json.load(f))
    expected = lcm_counts(log)
    failures = []
    validated = Counter()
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
                if schema.name in official:
                    errors = list(official[schema.name].iter_errors(value))
                    if errors:
                        failures.append(f"{channel.topic}: not a {schema.name}: {errors[0].message}")
                    validated[schema.name] += 1
        stats = summary.statistics
    lcm_topics = Counter({t: n for t, n in topics.items() if not t.startswith("/")})
    if lcm_topics != expected:
        failures.append(f"per-topic counts differ: mcap {dict(lcm_topics)} lcm {dict(expected)}")
    for needed in ("/gnss", "/estimate", "/tf", "/scan", "/costmap", "/robot", "/log"):
        if topics[needed] == 0:
            failures.append(f"no {needed} messages")
    stats_total = sum(topics.values())
    if stats.message_count != stats_total:
        failures.append(f"statistics: {stats.message_count} messages, read {stats_total}")
    print(f"{out}: {sum(topics.values())} messages on {len(topics)} topics, "
          f"{len(summary.chunk_indexes)} chunks, {len(schemas)} schemas; validated against "
          f"Foxglove's schemas: {dict(validated) if official else 'not available'}")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
