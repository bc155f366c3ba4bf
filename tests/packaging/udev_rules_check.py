#!/usr/bin/env python3
"""The udev rules (packaging/99-autopilot.rules) against the adapters' attributes, as `udevadm
test` would run them on the robot: every line must parse as udev rule syntax (known keys,
operators, quoted values); each adapter's tty must get its name under /dev/autopilot, group
dialout and mode 0660, and a device of another kind none. Then the commented serial-number example
is enabled: a GNSS module on a second CP2102 becomes autopilot/gnss and the lidar's CP2102 stays
autopilot/lidar. Matching follows udev(7): ==, != with shell globs (* ? [] and | alternatives),
=, +=, ENV{}, ATTRS{} over the device and its parents, GOTO / LABEL, $env{} substitution.

    udev_rules_check.py RULES"""
import fnmatch
import re
import sys

TOKEN = re.compile(r'\s*([A-Z_]+)(?:\{([^}]+)\})?\s*(==|!=|\+=|-=|:=|=)\s*"([^"]*)"\s*(,|$)')
MATCH_KEYS = {"ACTION", "SUBSYSTEM", "KERNEL", "ATTRS", "ENV", "SUBSYSTEMS", "DRIVERS"}
ASSIGN_KEYS = {"SYMLINK", "GROUP", "MODE", "ENV", "GOTO", "LABEL", "OWNER"}


def parse(text):
    rules = []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        tokens, pos = [], 0
        while pos < len(line):
            m = TOKEN.match(line, pos)
            if not m:
                raise SystemExit(f"line {n}: not udev syntax at: {line[pos:]!r}")
            key, attr, op, value, _ = m.groups()
            matching = op in ("==", "!=")
            if (matching and key not in MATCH_KEYS) or (not matching and key not in ASSIGN_KEYS):
                raise SystemExit(f"line {n}: {key} {op} is not a udev rule key")
            tokens.append((key, attr, op, value))
            pos = m.end()
        rules.append((n, tokens))
    return rules


def glob(value, pattern):
    return any(fnmatch.fnmatchcase(value, p) for p in pattern.split("|"))


def run(rules, device):
    """The device's SYMLINKs, GROUP and MODE after the rules, and the env they set."""
    env, out = dict(device.get("env", {})), {"SYMLINK": [], "GROUP": None, "MODE": None}
    skip_to = None
    for _n, tokens in rules:
        if skip_to:
            if any(k == "LABEL" and v == skip_to for k, _a, _o, v in tokens):
                skip_to = None
            continue
        ok = True
        for key, attr, op, value in tokens:
            if op not in ("==", "!="):
                continue
            if key == "ATTRS":
                have = [d.get(attr) for d in [device["attrs"]] + device.get("parents", [])]
                hit = any(h is not None and glob(h, value) for h in have)
            elif key == "ENV":
                hit = glob(env.get(attr, ""), value)
            else:
                hit = glob(device[key.lower()], value)
            if hit != (op == "=="):
                ok = False
                break
        if not ok:
            continue
        for key, attr, op, value in tokens:
            if op in ("==", "!="):
                continue
            value = re.sub(r"\$env\{([^}]+)\}", lambda m: env.get(m.group(1), ""), value)
            if key == "GOTO":
                skip_to = value
            elif key == "ENV":
                env[attr] = value
            elif key == "SYMLINK":
                out["SYMLINK"] = out["SYMLINK"] + [value] if op == "+=" else [value]
            elif key in ("GROUP", "MODE"):
                out[key] = value
    return out


def tty(vendor, product, serial="", kernel="ttyUSB0"):
    return {"action": "add", "subsystem": "tty", "kernel": kernel, "attrs": {},
            "parents": [{"idVendor": vendor, "idProduct": product, "serial": serial}]}


def check(rules, cases):
    failures = []
    for name, device, want in cases:
        got = run(rules, device)
        links = got["SYMLINK"]
        print(f"{name}: {links or 'no name'}" + (f", {got['GROUP']} {got['MODE']}" if links else ""))
        if links != want:
            failures.append(f"{name}: {links}, wanted {want}")
        if want and (got["GROUP"], got["MODE"]) != ("dialout", "0660"):
            failures.append(f"{name}: group {got['GROUP']} mode {got['MODE']}")
    return failures


def main():
    text = open(sys.argv[1]).read()
    rules = parse(text)
    cases = [
        ("YDLIDAR X4 (CP2102)", tty("10c4", "ea60", "0001"), ["autopilot/lidar"]),
        ("Arduino Mega 2560 (16U2)", tty("2341", "0042", "", "ttyACM0"), ["autopilot/mega"]),
        ("Arduino Mega 2560 R2", tty("2341", "0010", "", "ttyACM0"), ["autopilot/mega"]),
        ("Mega clone (CH340)", tty("1a86", "7523"), ["autopilot/mega"]),
        ("u-blox NEO-M8N (USB)", tty("1546", "01a8", "", "ttyACM1"), ["autopilot/gnss"]),
        ("an FTDI adapter", tty("0403", "6001"), []),
        ("removed lidar", dict(tty("10c4", "ea60"), action="remove"), []),
        ("the lidar's input node", dict(tty("10c4", "ea60"), subsystem="usb"), []),
    ]
    failures = check(rules, cases)
    # The serial-number example enabled: a GNSS module on a second CP2102.
    enabled = parse(text.replace('#ATTRS{idVendor}=="10c4", ATTRS{idProduct}=="ea60", '
                                 'ATTRS{serial}=="0001"',
                                 'ATTRS{idVendor}=="10c4", ATTRS{idProduct}=="ea60", '
                                 'ATTRS{serial}=="0001"'))
    if len(enabled) != len(rules) + 1:
        failures.append("the serial-number example line is not in the rules")
    failures += check(enabled, [
        ("NEO-M8N on a CP2102, serial 0001", tty("10c4", "ea60", "0001"), ["autopilot/gnss"]),
        ("YDLIDAR X4 on a CP2102, serial 0002", tty("10c4", "ea60", "0002"), ["autopilot/lidar"]),
    ])
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
