#!/usr/bin/python3
"""The proving ground: a matrix of simulated deliveries (sites x seeds x faults x missions),
one mission per job, fanned out by GNU parallel, then one report.

  tools/campaign.py run --out DIR [--sites bundled,SITE...] [--seeds 11-15] [--faults all]
                        [--missions 20] [--jobs 2] [--sshloginfile F] [--logs failed|all|none]
  tools/campaign.py report DIR [--docs docs/proving-ground.md]
  tools/campaign.py bench --baseline OLD_BINARY [--binary NEW] [--missions 20] [--seed 1]

Each job is `autopilot sim --campaign N --campaign-only K --fault F --result R.json`: one
delivery of the seeded campaign, judged by the truth against its fault's expected outcome
(`autopilot sim --faults` prints the table). GNU parallel runs the jobs on the local cores, or
on other machines with --sshloginfile (each needs the binary, the config and the sites at the
same paths, and DIR on a shared file system). Every mission writes its LCM log; with
--logs failed (the default) the logs of missions that ended as expected are deleted afterwards.
The report (DIR/report.json, .md, .png) counts per site and fault, lists every failure with the
command that replays it, and gives the matrix's figures of merit.

`bench` runs the same fault-free missions with a baseline binary (an older build) and this one,
mission by mission in turn on this machine, and prints missions per core-hour for each (the
processes' user + system time, start-up included), their ratio, and what each task of the pilot
costs per mission.
"""

import argparse
import json
import math
import os
import resource
import statistics
import tempfile
import shlex
import shutil
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_BIN = ROOT / "build" / "ci" / "src" / "app" / "autopilot"
DEFAULT_CONFIG = ROOT / "config" / "sim.toml"


def parse_seeds(text):
    seeds = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            seeds.extend(range(int(a), int(b) + 1))
        elif part:
            seeds.append(int(part))
    return seeds


def fault_names(binary):
    out = subprocess.run([str(binary), "sim", "--faults"], check=True, capture_output=True,
                         text=True).stdout
    names = []
    for line in out.splitlines():
        if line.startswith("| `"):
            names.append(line.split("`")[1])
    return names


def job_id(site, seed, fault, mission):
    return f"{site}-s{seed}-{fault}-m{mission}"


def site_label(site):
    return "bundled" if site == "bundled" else Path(site).resolve().name


def progress_line(joblog, total, jobs, started, results_dir):
    done = 0
    errors = 0
    if joblog.exists():
        for line in joblog.read_text().splitlines()[1:]:
            cols = line.split("\t")
            if len(cols) > 6:
                done += 1
                errors += cols[6] not in ("0", "1")
    not_expected = 0
    for r in results_dir.glob("*.json"):
        try:
            not_expected += sum(1 for l in r.read_text().splitlines()
                                if l and not json.loads(l)["as_expected"])
        except (ValueError, KeyError):
            pass
    elapsed_min = max((time.monotonic() - started) / 60.0, 1e-6)
    rate = done / elapsed_min
    eta = (total - done) / rate if rate > 0 else float("nan")
    running = min(jobs, total - done)
    return (f"campaign: {done}/{total} done, {running} running, {not_expected} not as expected, "
            f"{errors} errors, {rate:.1f} missions/min, ETA {eta:.1f} min")


def cmd_run(a):
    binary = Path(a.binary).resolve()
    out = Path(a.out).resolve()
    (out / "results").mkdir(parents=True, exist_ok=True)
    (out / "logs").mkdir(exist_ok=True)
    (out / "stdout").mkdir(exist_ok=True)
    all_faults = fault_names(binary)
    faults = all_faults if a.faults == "all" else a.faults.split(",")
    for f in faults:
        if f not in all_faults:
            sys.exit(f"campaign: unknown fault {f} (known: {', '.join(all_faults)})")
    sites = a.sites.split(",")
    seeds = parse_seeds(a.seeds)
    config = Path(a.config).resolve()
    rows = []
    # Mission index outermost: a matrix cut short has run every site, seed and fault alike.
    cells = [(site, seed, fault, k) for k in range(a.missions) for seed in seeds
             for site in sites for fault in faults]
    for site, seed, fault, k in cells:
        jid = job_id(site_label(site), seed, fault, k)
        result = out / "results" / f"{jid}.json"
        if has_result(result) and not a.again:
            continue  # done in an earlier run: resumable
        result.unlink(missing_ok=True)  # a mission cut off: run it again
        # One job: the mission alone; its result, its log and its output under DIR.
        words = [str(binary), "sim", "--config", str(config)]
        if site != "bundled":
            words += ["--site", str(Path(site).resolve())]
        words += ["--seed", str(seed), "--campaign", str(a.campaign),
                  "--campaign-only", str(k), "--fault", fault, "--speed", "0",
                  "--lcm-url", "", "--result", str(out / "results" / f"{jid}.json"),
                  "--log", str(out / "logs" / f"{jid}.lcm")]
        rows.append(" ".join(shlex.quote(w) for w in words) + " > " +
                    shlex.quote(str(out / "stdout" / f"{jid}.txt")) + " 2>&1")
    jobs_file = out / "jobs.txt"
    jobs_file.write_text("".join(r + "\n" for r in rows))
    cmd = ["parallel", "--will-cite", "--jobs", str(a.jobs), "--joblog", str(out / "joblog"),
           "--halt", "never"]
    if a.sshloginfile:
        cmd += ["--sshloginfile", a.sshloginfile]
    cmd += ["::::", str(jobs_file)]
    total = len(rows)
    # What made this folder, for the report: the command, the machine, the day.
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
                if l.startswith("model name")), "unknown CPU") if Path("/proc/cpuinfo").exists() \
        else "unknown CPU"
    (out / "matrix.json").write_text(json.dumps({
        "command": " ".join(shlex.quote(w) for w in ["tools/campaign.py"] + sys.argv[1:]),
        "machine": f"{cpu}, {os.cpu_count()} CPUs", "date": time.strftime("%Y-%m-%d"),
        "jobs": a.jobs}, indent=1) + "\n")
    print(f"campaign: {total} missions ({len(sites)} sites x {len(seeds)} seeds x "
          f"{len(faults)} faults x {a.missions} missions, less those already done), "
          f"{a.jobs} jobs at a time", flush=True)
    started = time.monotonic()
    if total:
        (out / "joblog").unlink(missing_ok=True)
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
        last = 0.0
        while proc.poll() is None:
            time.sleep(1.0)
            if time.monotonic() - last >= a.progress_s:
                last = time.monotonic()
                print(progress_line(out / "joblog", total, a.jobs, started, out / "results"),
                      flush=True)
        print(progress_line(out / "joblog", total, a.jobs, started, out / "results"), flush=True)
    results = load_results(out)
    if a.logs != "all":
        for r in results:
            log = r.get("log", "")
            if log and (a.logs == "none" or r["as_expected"]):
                for p in Path(log).parent.glob(Path(log).name + "*"):
                    p.unlink(missing_ok=True)
                r.pop("replay", None)
    write_report(out, results, a.docs)
    bad = sum(1 for r in results if not r["as_expected"])
    return 0 if bad == 0 else 1


def has_result(path):
    """A mission's result file holds its one complete JSON line (a job cut off leaves none)."""
    try:
        return any(json.loads(l).get("mission") is not None
                   for l in path.read_text().splitlines() if l.strip())
    except (OSError, ValueError):
        return False


def load_results(out):
    results = []
    for f in sorted((out / "results").glob("*.json")):
        if not has_result(f):
            print(f"campaign: {f.name}: no complete result (cut off?), left out", file=sys.stderr)
            continue
        for line in f.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                r["id"] = f.stem
                results.append(r)
    return results


def percentile(values, q):
    if not values:
        return None
    v = sorted(values)
    k = (len(v) - 1) * q
    lo = math.floor(k)
    hi = math.ceil(k)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def hist_percentile(hist, bin_m, q):
    n = sum(hist)
    if n == 0:
        return None
    seen = 0
    for i, c in enumerate(hist):
        seen += c
        if seen >= q * n:
            return (i + 1) * bin_m
    return len(hist) * bin_m


def fmt(x, digits=2):
    return "-" if x is None else f"{x:.{digits}f}"


def summarise(rows):
    errors = [r["goal_error_m"] for r in rows if r["outcome"] in ("arrived", "returned")
              and r["goal_error_m"] >= 0]
    causes = defaultdict(int)
    for r in rows:
        if not r["as_expected"]:
            causes[r["cause_class"]] += 1
    return {
        "missions": len(rows),
        "as_expected": sum(1 for r in rows if r["as_expected"]),
        "arrived": sum(1 for r in rows if r["outcome"] == "arrived"),
        "returned": sum(1 for r in rows if r["outcome"] == "returned"),
        "failed": sum(1 for r in rows if r["outcome"] == "failed"),
        "collisions": sum(r["collisions"] for r in rows),
        "goal_error_p50_m": percentile(errors, 0.5),
        "goal_error_p95_m": percentile(errors, 0.95),
        "goal_error_max_m": max(errors) if errors else None,
        "time_p50_s": percentile([r["time_s"] for r in rows], 0.5),
        "not_expected_by_cause": dict(causes),
    }


def write_report(out, results, docs):
    by = defaultdict(list)
    for r in results:
        by[(r["site"], r["fault"])].append(r)
    table = []
    for (site, fault), rows in sorted(by.items()):
        s = summarise(rows)
        s.update({"site": site, "fault": fault, "expected": rows[0]["expected"]})
        table.append(s)
    hist = []
    bin_m = 0.05
    for r in results:
        h = r.get("position_error_histogram", [])
        bin_m = r.get("position_error_bin_m", bin_m)
        if len(hist) < len(h):
            hist += [0] * (len(h) - len(hist))
        for i, c in enumerate(h):
            hist[i] += c
    cpu = [r["cpu_s"] for r in results if "cpu_s" in r]
    wall = [r["wall_s"] for r in results if "wall_s" in r]
    none = [r for r in results if r["fault"] == "none"]
    faulted = [r for r in results if r["fault"] != "none"]
    report = {
        "missions": len(results),
        "as_expected": sum(1 for r in results if r["as_expected"]),
        "collisions": sum(r["collisions"] for r in results),
        "fault_free_within_tolerance": sum(1 for r in none if r["as_expected"]),
        "fault_free_missions": len(none),
        "faulted_as_expected": sum(1 for r in faulted if r["as_expected"]),
        "faulted_missions": len(faulted),
        "position_error_p50_m": hist_percentile(hist, bin_m, 0.5),
        "position_error_p99_m": hist_percentile(hist, bin_m, 0.99),
        "position_error_max_m": max((r.get("position_error_max_m", 0) for r in results),
                                    default=None),
        "wrong_lock_episodes": sum(r.get("wrong_lock_episodes", 0) for r in results),
        "wrong_lock_flagged": sum(r.get("wrong_lock_flagged", 0) for r in results),
        "integrity_alarms": sum(r.get("integrity_alarms", 0) for r in results),
        "integrity_false_alarms": sum(r.get("integrity_false_alarms", 0) for r in results),
        "cpu_s_per_mission_p50": percentile(cpu, 0.5),
        "missions_per_core_hour": 3600.0 / (sum(cpu) / len(cpu)) if cpu else None,
        "wall_s_per_mission_p50": percentile(wall, 0.5),
        "table": table,
        "failures": [{k: r.get(k) for k in ("id", "site", "seed", "mission", "fault", "start",
                                             "goal", "cause", "cause_class", "rerun", "replay")}
                     for r in results if not r["as_expected"]],
    }
    matrix = out / "matrix.json"
    report["matrix"] = json.loads(matrix.read_text()) if matrix.exists() else {}
    (out / "report.json").write_text(json.dumps(report, indent=1) + "\n")
    md = markdown(report)
    (out / "report.md").write_text(md)
    if docs:
        Path(docs).write_text(md)
    picture(report, out / "report.png")
    print(f"campaign: report in {out}/report.md: {report['as_expected']}/{report['missions']} "
          f"as expected, {report['collisions']} collisions", flush=True)


def markdown(rep):
    pct = lambda a, b: f"{a}/{b} ({100.0 * a / b:.1f} %)" if b else "-"
    lines = [
        "# Proving ground report",
        "",
        "Written by `tools/campaign.py` (docs/proving-ground.md). Each mission is judged by the",
        "simulator's truth against its fault's expected outcome (`autopilot sim --faults`): an",
        "arrival counts within 1 m of the goal.",
        "",
        f"- made by: `{rep['matrix'].get('command', '?')}`, {rep['matrix'].get('date', '?')}, "
        f"{rep['matrix'].get('machine', '?')}, {rep['matrix'].get('jobs', '?')} jobs at a time",
        f"- missions: {rep['missions']}; as expected: {pct(rep['as_expected'], rep['missions'])};"
        f" collisions: {rep['collisions']}",
        f"- fault-free, arrived within 1 m: "
        f"{pct(rep['fault_free_within_tolerance'], rep['fault_free_missions'])}",
        f"- with a fault, its expected outcome: "
        f"{pct(rep['faulted_as_expected'], rep['faulted_missions'])}",
        f"- true position error while driving: p50 {fmt(rep['position_error_p50_m'])} m, p99 "
        f"{fmt(rep['position_error_p99_m'])} m, max {fmt(rep['position_error_max_m'])} m",
        f"- estimate more than 2 m off for more than 5 s: {rep['wrong_lock_episodes']} episodes,"
        f" {rep['wrong_lock_flagged']} of them flagged by the integrity check; its alarms:"
        f" {rep['integrity_alarms']}, {rep['integrity_false_alarms']} of them with the estimate"
        f" within 2 m of the truth",
        f"- cost: {fmt(rep['cpu_s_per_mission_p50'], 1)} CPU s per mission (p50), "
        f"{fmt(rep['missions_per_core_hour'], 0)} missions per core-hour",
        "",
        "| site | fault | expected | missions | as expected | arrived | returned | failed |"
        " collisions | goal error p50 / p95 / max (m) | time p50 (s) | not as expected |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for t in rep["table"]:
        causes = ", ".join(f"{k} {v}" for k, v in sorted(t["not_expected_by_cause"].items()))
        lines.append(
            f"| {t['site']} | `{t['fault']}` | {t['expected']} | {t['missions']} | "
            f"{t['as_expected']} | {t['arrived']} | {t['returned']} | {t['failed']} | "
            f"{t['collisions']} | {fmt(t['goal_error_p50_m'])} / {fmt(t['goal_error_p95_m'])} / "
            f"{fmt(t['goal_error_max_m'])} | {fmt(t['time_p50_s'], 0)} | {causes or '-'} |")
    lines += ["", "## Not as expected", ""]
    if not rep["failures"]:
        lines.append("None.")
    for f in rep["failures"]:
        replay = f"; its log: `{f['replay']}`" if f.get("replay") else ""
        lines.append(f"- `{f['id']}` ({f['start']} -> {f['goal']}): {f['cause']}. Rerun: "
                     f"`{f['rerun']}`{replay}")
    return "\n".join(lines) + "\n"


def picture(rep, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("campaign: no matplotlib (python3-matplotlib): no report.png", file=sys.stderr)
        return
    labels = [f"{t['site']}\n{t['fault']}" for t in rep["table"]]
    ok = [t["as_expected"] for t in rep["table"]]
    bad = [t["missions"] - t["as_expected"] for t in rep["table"]]
    fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(labels)), 4.5))
    x = range(len(labels))
    ax.bar(x, ok, color="#3a7", label="as expected")
    ax.bar(x, bad, bottom=ok, color="#c33", label="not as expected")
    ax.set_xticks(list(x))
    ax.set_xticklabels(labels, rotation=70, ha="right", fontsize=7)
    ax.set_ylabel("missions")
    ax.set_title(f"{rep['as_expected']}/{rep['missions']} as expected, "
                 f"{rep['collisions']} collisions")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def cmd_report(a):
    out = Path(a.dir).resolve()
    write_report(out, load_results(out), a.docs)
    return 0


def run_timed(words):
    """Runs a command to its end; returns the CPU seconds (user + system) it and its children used."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(words, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def cmd_bench(a):
    config = Path(a.config).resolve()
    builds = [("baseline", a.baseline), ("this build", a.binary)]
    # Mission by mission, the two builds in turn (the first of the pair alternating): a machine
    # that slows down or speeds up during the bench weighs on both alike.
    runs = [(label, binary, 0.0, []) for label, binary in builds]
    with tempfile.TemporaryDirectory(prefix="campaign-bench-") as tmp:
        for k in range(a.missions):
            order = (0, 1) if k % 2 == 0 else (1, 0)
            for b in order:
                label, binary, cpu_s, rows = runs[b]
                result = Path(tmp) / f"{b}-{k}.json"
                words = [str(Path(binary).resolve()), "sim", "--config", str(config), "--seed",
                         str(a.seed), "--campaign", str(a.missions), "--campaign-only", str(k),
                         "--speed", "0", "--lcm-url", "", "--result", str(result)]
                cpu_s += run_timed(words)
                got = [json.loads(l) for l in result.read_text().splitlines() if l.strip()] \
                    if result.exists() else []
                if len(got) != 1:
                    sys.exit(f"bench: {label} wrote no result for mission {k}: "
                             f"{' '.join(shlex.quote(w) for w in words)}")
                rows.append(got[0])
                runs[b] = (label, binary, cpu_s, rows)
            print(f"bench: mission {k}: baseline {runs[0][3][-1]['cpu_s']:.2f} CPU s, "
                  f"this build {runs[1][3][-1]['cpu_s']:.2f}", flush=True)
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
                if l.startswith("model name")), "unknown CPU")
    print(f"\n{a.missions} fault-free missions, seed {a.seed}, bundled campus, --speed 0, one "
          f"process each (start-up included); {cpu}, {os.cpu_count()} CPUs\n")
    print("| build | core-s (all missions) | missions per core-hour | CPU s per mission p50 / max "
          "| arrived within 1 m |")
    print("|---|---|---|---|---|")
    for label, binary, cpu_s, rows in runs:
        per = [r["cpu_s"] for r in rows]
        within = sum(1 for r in rows if r["outcome"] == "arrived" and r["goal_error_m"] <= 1.0)
        print(f"| {label} (`{binary}`) | {cpu_s:.1f} | {3600.0 * a.missions / cpu_s:.0f} "
              f"| {statistics.median(per):.2f} / {max(per):.2f} | {within}/{len(rows)} |")
    base, new = runs[0][2], runs[1][2]
    print(f"\nratio: {base / new:.2f}x the missions per core-hour of the baseline")
    same = sum(1 for x, y in zip(runs[0][3], runs[1][3])
               if x["goal_error_m"] == y["goal_error_m"] and x["time_s"] == y["time_s"])
    print(f"missions ending exactly as the baseline's (goal error and time to the bit): "
          f"{same}/{a.missions}")
    tasks = defaultdict(list)
    for r in runs[1][3]:
        for name, t in r.get("task_cpu_s", {}).items():
            tasks[name].append(t)
    if tasks:
        print("\nper task, this build (CPU s per mission; the rest of a mission's cpu_s is start-up"
              " and the libraries' own worker threads)\n")
        print("| task | p50 | max | share |")
        print("|---|---|---|---|")
        total = sum(sum(v) for v in tasks.values())
        for name, v in sorted(tasks.items(), key=lambda kv: -sum(kv[1])):
            print(f"| {name} | {statistics.median(v):.3f} | {max(v):.3f} "
                  f"| {100.0 * sum(v) / total:.1f} % |")
        missions_cpu = sum(r["cpu_s"] for r in runs[1][3])
        print(f"| (outside the tasks) | | | {100.0 * (missions_cpu - total) / missions_cpu:.1f} % "
              f"of cpu_s |")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a matrix, then write its report")
    r.add_argument("--out", required=True, help="folder of results, logs and the report")
    r.add_argument("--sites", default="bundled",
                   help="comma-separated: bundled (the config's site) or site folders")
    r.add_argument("--seeds", default="11", help="e.g. 11-15,20")
    r.add_argument("--faults", default="all", help="all, or comma-separated fault names")
    r.add_argument("--missions", type=int, default=20, help="missions per site, seed and fault")
    r.add_argument("--campaign", type=int, default=20,
                   help="missions planned per campaign (the first --missions of them run)")
    r.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    r.add_argument("--sshloginfile", help="GNU parallel's --sshloginfile: run on these machines")
    r.add_argument("--logs", choices=("failed", "all", "none"), default="failed",
                   help="which missions' LCM logs to keep")
    r.add_argument("--again", action="store_true", help="rerun missions that have a result")
    r.add_argument("--progress-s", type=float, default=30.0, help="seconds between progress lines")
    r.add_argument("--binary", default=str(DEFAULT_BIN))
    r.add_argument("--config", default=str(DEFAULT_CONFIG))
    r.add_argument("--docs", help="also write the Markdown report here")
    q = sub.add_parser("report", help="(re)write the report of a matrix folder")
    q.add_argument("dir")
    q.add_argument("--docs")
    b = sub.add_parser("bench", help="missions per core-hour: a baseline build against this one")
    b.add_argument("--baseline", required=True, help="the older autopilot binary")
    b.add_argument("--binary", default=str(DEFAULT_BIN))
    b.add_argument("--config", default=str(DEFAULT_CONFIG))
    b.add_argument("--missions", type=int, default=20)
    b.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    if a.cmd == "bench":
        return cmd_bench(a)
    if a.cmd == "run":
        if a.missions > a.campaign:
            sys.exit("campaign: --missions must not exceed --campaign")
        if shutil.which("parallel") is None:
            sys.exit("campaign: GNU parallel is not installed (apt install parallel)")
        return cmd_run(a)
    return cmd_report(a)


if __name__ == "__main__":
    sys.exit(main())
