#!/usr/bin/python3
"""Validates a capture of VDA 5050 MQTT traffic against the VDA 5050 2.1.0 JSON schemas.

  tests/fleet/vda5050_validate.py CAPTURE.jsonl [--schemas DIR]

CAPTURE.jsonl has one JSON object a line with at least "topic" and "payload" (the message text),
as `tools/fleet_dispatcher.py --capture` writes it. Each payload is checked against the schema
named by its topic's last level (`uagv/v2/Autopilot/0001/state` -> DIR/state.schema) with a
Draft 2020-12 validator, `format: date-time` included (RFC 3339). Beyond the schemas, a message
on `<interface>/<majorVersion>/<manufacturer>/<serialNumber>/<topic>` must carry that
manufacturer and serialNumber and a version of that major version ("v2" -> "2.x.y").

Prints the count of messages per topic (ok / failed) and every failure as
`line N: TOPIC: PATH: MESSAGE`. A zero-length payload (a retained message being cleared) is
counted as skipped. Exit 0 when every message is valid; 1 on any failure, on a capture without
messages or one that cannot be read; 2 on bad usage.

DIR defaults to tests/data/vda5050/2.1.0 of this repository.
"""

import argparse
import json
import re
import sys
from collections import Counter
from datetime import datetime
from pathlib import Path

from jsonschema import Draft202012Validator, FormatChecker

ROOT = Path(__file__).resolve().parent.parent.parent
DEFAULT_SCHEMAS = ROOT / "tests" / "data" / "vda5050" / "2.1.0"
TOPICS = ("order", "instantActions", "state", "visualization", "connection", "factsheet")
RFC3339 = re.compile(
    r"^(\d{4})-(\d{2})-(\d{2})[Tt](\d{2}):(\d{2}):(\d{2})(\.\d+)?([Zz]|[+-]\d{2}:\d{2})$")


def is_date_time(value):
    """RFC 3339 date-time (what JSON Schema's `date-time` format means); non-strings pass."""
    if not isinstance(value, str):
        return True
    m = RFC3339.match(value)
    if not m:
        return False
    year, month, day, hour, minute, second = (int(g) for g in m.groups()[:6])
    try:
        datetime(year, month, day, hour, minute, min(second, 59))  # 60: a leap second
    except ValueError:
        return False
    offset = m.group(8)
    if offset not in ("Z", "z") and (int(offset[1:3]) > 23 or int(offset[4:6]) > 59):
        return False
    return second <= 60


def load_validators(schema_dir):
    checker = FormatChecker()
    checker.checks("date-time")(is_date_time)
    validators = {}
    for topic in TOPICS:
        path = schema_dir / f"{topic}.schema"
        schema = json.loads(path.read_text(encoding="utf-8"))
        Draft202012Validator.check_schema(schema)
        validators[topic] = Draft202012Validator(schema, format_checker=checker)
    return validators


def json_path(error):
    path = "$"
    for part in error.absolute_path:
        path += f"[{part}]" if isinstance(part, int) else f".{part}"
    return path


def header_failures(levels, message):
    """Topic levels vs. the header: manufacturer, serialNumber, major version."""
    if len(levels) != 5:
        return [("$", f"topic has {len(levels)} levels, want "
                      "interface/majorVersion/manufacturer/serialNumber/topic")]
    _, major, manufacturer, serial, _ = levels
    failures = []
    if not isinstance(message, dict):
        return failures  # the schema reports the type
    if "manufacturer" in message and message["manufacturer"] != manufacturer:
        failures.append(("$.manufacturer",
                         f"{message['manufacturer']!r} differs from the topic's {manufacturer!r}"))
    if "serialNumber" in message and message["serialNumber"] != serial:
        failures.append(("$.serialNumber",
                         f"{message['serialNumber']!r} differs from the topic's {serial!r}"))
    version = message.get("version")
    if isinstance(version, str):
        if not re.fullmatch(r"\d+\.\d+\.\d+", version):
            failures.append(("$.version", f"{version!r} is not MAJOR.MINOR.PATCH"))
        elif "v" + version.split(".")[0] != major:
            failures.append(("$.version", f"{version!r} does not match the topic's {major!r}"))
    return failures


def main(argv=None):
    parser = argparse.ArgumentParser(
        description="Validate captured VDA 5050 messages against the 2.1.0 JSON schemas.")
    parser.add_argument("capture", type=Path, help="JSON lines: {topic, payload, ...}")
    parser.add_argument("--schemas", type=Path, default=DEFAULT_SCHEMAS,
                        help=f"folder with TOPIC.schema files (default: {DEFAULT_SCHEMAS})")
    args = parser.parse_args(argv)

    try:
        validators = load_validators(args.schemas)
    except (OSError, ValueError) as e:
        print(f"vda5050_validate: cannot load the schemas in {args.schemas}: {e}", file=sys.stderr)
        return 1
    try:
        lines = args.capture.read_text(encoding="utf-8").splitlines()
    except OSError as e:
        print(f"vda5050_validate: {e}", file=sys.stderr)
        return 1

    ok, failed, skipped = Counter(), Counter(), Counter()
    failures = []  # (line, topic, path, message)
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            topic, payload = record["topic"], record["payload"]
            if not isinstance(topic, str) or not isinstance(payload, str):
                raise TypeError("topic and payload must be strings")
        except (ValueError, KeyError, TypeError) as e:
            failed["(unreadable)"] += 1
            failures.append((number, "(unreadable)", "$", f"not a capture record: {e}"))
            continue
        levels = topic.split("/")
        name = levels[-1]
        if payload == "":
            skipped[name] += 1
            continue
        problems = []
        validator = validators.get(name)
        if validator is None:
            problems.append(("$", f"no VDA 5050 topic {name!r} (want one of {', '.join(TOPICS)})"))
        else:
            try:
                message = json.loads(payload)
            except ValueError as e:
                problems.append(("$", f"payload is not JSON: {e}"))
            else:
                for error in sorted(validator.iter_errors(message), key=lambda e: e.json_path):
                    problems.append((json_path(error), error.message))
                problems += header_failures(levels, message)
        if problems:
            failed[name] += 1
            failures += [(number, topic, path, text) for path, text in problems]
        else:
            ok[name] += 1

    total = sum(ok.values()) + sum(failed.values())
    for name in sorted(set(ok) | set(failed) | set(skipped)):
        extra = f", {skipped[name]} skipped (empty)" if skipped[name] else ""
        print(f"{name}: {ok[name]} ok, {failed[name]} failed{extra}")
    for number, topic, path, text in failures:
        print(f"line {number}: {topic}: {path}: {text}")
    if total == 0:
        print(f"vda5050_validate: no messages in {args.capture}")
        return 1
    bad = sum(failed.values())
    print(f"{total - bad} valid, {bad} invalid messages in {args.capture}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
