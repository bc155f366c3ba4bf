#!/usr/bin/env python3
"""Regenerates the benchmark tables of docs/performance.md from the benchmarks themselves.

Each benchmark below runs once; its figure lines ("<what> ... p50 X ... p99 Y ... max Z <unit>")
become the rows of its table and its other lines the notes under it. The tables live between
`<!-- bench:NAME -->` and `<!-- /bench:NAME -->` in docs/performance.md; the text around them
(the figures of tests and campaigns, each with its own command) is left as it is. Every table
names the machine, the date and the command, so a figure can be measured again.

    tools/performance.py                       # every benchmark, build/default
    tools/performance.py --build build/ci --only parse,route
    tools/performance.py --print               # to stdout, docs/performance.md untouched
"""

import argparse
import datetime
import os
import platform
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# name -> (title, arguments after the binary, timeout in seconds). The binary is
# <build>/bench/<name>_bench.
BENCHES = {
    "wakeup": ("Wake-up lateness of a 100 Hz task, alone and beside two spinning tasks",
               ["10"], 300),
    "parse": ("Parsers: 8 MB inputs in 4 KiB chunks", ["9"], 300),
    "estimation": ("Estimation cost per step", ["200"], 900),
    "route": ("Routes: map load, graph, snap, A* against Dijkstra", ["2000"], 900),
    "costmap": ("Costmap and local planning (thread CPU time per call)", ["300"], 900),
    "enet": ("ENet inference (p50 / p99 / max ms per frame)",
             ["15", os.path.join(ROOT, "models", "enet_road.pt"), "2"], 1800),
}

FIGURE = re.compile(r"\b(p50|p99|max|mean|min)\s+([-+]?\d+(?:\.\d+)?)(x?)")


def machine():
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{model}, {os.cpu_count()} CPUs, load average {load:.1f} at the start"


def parse_row(line):
    """(what, unit, {figure: value}) of a figure line, or None for any other line."""
    figures = FIGURE.findall(line)
    first = FIGURE.search(line)
    if len(figures) < 2 or first is None:
        return None
    what = re.sub(r"\s+n=\s*\d+\s*$", "", line[:first.start()].strip())
    what = re.sub(r"\s{2,}", " ", what)
    # The unit: the first word left once the figures are taken out ("us", "ms (CPU)", "MB/s").
    # A unit just before the figures ("lateness us p50 ...") comes first; other counters after
    # them ("missed 0") are not units.
    words = what.split()
    if len(words) > 1 and words[-1] in ("us", "ms", "s"):
        return " ".join(words[:-1]), words[-1], {k: v + x for k, v, x in figures}
    tail = re.sub(r"\b[a-z_]+\s+\d+(?:\.\d+)?\b", " ", FIGURE.sub(" ", line[first.start():]))
    rest = [w.strip(",") for w in tail.split()]
    rest = [w for w in rest if w and not w.startswith("(")]
    unit = rest[0] if rest else ""
    return what, unit, {k: v + x for k, v, x in figures}


def table(output):
    """The output in order: each run of figure lines as a Markdown table, other lines as text."""
    out, rows = [], []

    def flush():
        if not rows:
            return
        columns = [c for c in ("p50", "p99", "max", "mean", "min")
                   if any(c in r[2] for r in rows)]
        out.append("")
        out.append("| what | unit | " + " | ".join(columns) + " |")
        out.append("|---|---|" + "---|" * len(columns))
        for what, unit, values in rows:
            cells = [values.get(c, "") for c in columns]
            out.append(f"| {what.replace('|', '/')} | {unit} | " + " | ".join(cells) + " |")
        out.append("")
        rows.clear()

    for raw in output.splitlines():
        line = raw.strip()
        if not line:
            continue
        row = parse_row(line)
        if row is not None:
            rows.append(row)
        else:
            flush()
            out.append(f"- {line}")
    flush()
    return "\n".join(out).strip("\n")


def run(build, name):
    title, args, timeout = BENCHES[name]
    binary = os.path.join(build, "bench", f"{name}_bench")
    if not os.path.exists(binary):
        sys.exit(f"performance.py: {binary} is missing: build the benchmarks "
                 f"(cmake --build --preset default)")
    shown = " ".join([os.path.relpath(binary, ROOT)] + [os.path.relpath(a, ROOT)
                                                        if a.startswith(ROOT) else a
                                                        for a in args])
    print(f"performance.py: {shown}", file=sys.stderr)
    done = subprocess.run([binary] + args, cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout)
    if done.returncode != 0:
        sys.exit(f"performance.py: {shown} failed ({done.returncode}):\n{done.stderr}")
    today = datetime.date.today().isoformat()
    return (f"<!-- bench:{name} -->\n{title}. `{shown}`, {today}, {machine()}.\n\n"
            f"{table(done.stdout)}\n\n<!-- /bench:{name} -->")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build", default=os.path.join(ROOT, "build", "default"),
                   help="the build folder with bench/ (default: build/default)")
    p.add_argument("--only", default=",".join(BENCHES),
                   help="benchmarks to run, comma-separated: " + ",".join(BENCHES))
    p.add_argument("--doc", default=os.path.join(ROOT, "docs", "performance.md"))
    p.add_argument("--print", action="store_true", help="print the tables, leave the doc")
    a = p.parse_args()
    names = [n for n in a.only.split(",") if n]
    unknown = [n for n in names if n not in BENCHES]
    if unknown:
        sys.exit(f"performance.py: unknown benchmark {', '.join(unknown)} "
                 f"(known: {', '.join(BENCHES)})")
    blocks = {n: run(os.path.abspath(a.build), n) for n in names}
    if a.print:
        print("\n\n".join(blocks.values()))
        return
    with open(a.doc) as f:
        doc = f.read()
    for name, block in blocks.items():
        pattern = re.compile(rf"<!-- bench:{name} -->.*?<!-- /bench:{name} -->", re.S)
        if not pattern.search(doc):
            sys.exit(f"performance.py: {a.doc} has no <!-- bench:{name} --> block")
        doc = pattern.sub(lambda _: block, doc)
    with open(a.doc, "w") as f:
        f.write(doc)
    print(f"performance.py: {len(blocks)} tables written to {a.doc}", file=sys.stderr)


if __name__ == "__main__":
    main()
