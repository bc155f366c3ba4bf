#!/usr/bin/env python3
"""The baseline route_bench compares map load + graph build against: osmnx's graph_from_xml.

Usage: osmnx_baseline.py FILE.osm  ->  prints "<seconds> <peak RSS MB>" for one load in a fresh
child process (so the import of osmnx is not counted in the time, and each run starts cold).
"""
import multiprocessing as mp
import resource
import sys
import time


def _load(path, out):
    import osmnx as ox  # imported before the clock starts

    t0 = time.perf_counter()
    ox.graph_from_xml(path, simplify=True, retain_all=True)
    out.put(time.perf_counter() - t0)


def main():
    path = sys.argv[1]
    ctx = mp.get_context("fork")
    q = ctx.Queue()
    p = ctx.Process(target=_load, args=(path, q))
    p.start()
    seconds = q.get()
    p.join()
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(f"{seconds:.4f} {peak_kb / 1024.0:.1f}")
    return p.exitcode


if __name__ == "__main__":
    sys.exit(main())
