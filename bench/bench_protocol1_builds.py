#!/usr/bin/python3
"""Protocol 1 of two builds of jamfam on the same seeds (issue 19): a code change that should be
bit-exact (or nearly) against the code it replaces. Runs `A jam` and `B jam` alternately in
blocks of seeds, one thread each, and prints how many seeds land on the same packing (same
network key, phi_J within 1e-12, issue 19's criterion), the seeds that differ, and CPU seconds per
seed (medians over blocks of the children's user+system time; the blocks alternate which build
runs first).

    /usr/bin/python3 bench/bench_protocol1_builds.py --a /tmp/base/build/jamfam --b build/jamfam \\
        --n 32 --seeds 1000 --gammas 0,0.1,0.25

Exit 1 if fewer than --need (default 99.5) percent of the seeds land on the same packing.
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile

from bench_protocol1_ab import compare, report  # the same criterion and report as the params A/B


def cpu_children():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(binary, n, gamma, lo, count, extra):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "p.jsonl")
        t0 = cpu_children()
        # exit 3: some seeds were not certified (they are compared as failures)
        p = subprocess.run([binary, "jam", "--n", str(n), "--gamma", repr(gamma), "--seed", str(lo), "--count",
                            str(count), "--threads", "1", "-q", "-o", out] + extra, capture_output=True, text=True)
        cpu = cpu_children() - t0
        if p.returncode not in (0, 3):
            sys.exit(f"{binary} jam failed (exit {p.returncode}): {p.stderr.strip()}")
        got = {}
        with open(out) as f:
            for line in f:
                r = json.loads(line)
                got[r["provenance"]["seed"]] = (r["network_key"], r["phi"])
    # a seed without a record failed (jam writes certified packings only)
    return got, {s: "not certified" for s in range(lo, lo + count) if s not in got}, cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", required=True, help="the reference jamfam binary")
    ap.add_argument("--b", required=True, help="the changed jamfam binary")
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--seeds", type=int, default=1000, help="seeds 0 ... S-1 at each gamma")
    ap.add_argument("--gammas", default="0,0.1,0.25")
    ap.add_argument("--block", type=int, default=100, help="seeds per timed block")
    ap.add_argument("--need", type=float, default=99.5)
    ap.add_argument("--extra", default="", help="extra jam arguments for both builds")
    a = ap.parse_args()
    gammas = [float(g) for g in a.gammas.split(",")]
    extra = a.extra.split()
    result = compare(a.n, gammas, a.seeds, a.block,
                     lambda g, seeds: run(a.a, a.n, g, seeds.start, len(seeds), extra),
                     lambda g, seeds: run(a.b, a.n, g, seeds.start, len(seeds), extra))
    return 0 if report(a.n, gammas, a.seeds, a.block, result) >= a.need else 1


if __name__ == "__main__":
    sys.exit(main())
