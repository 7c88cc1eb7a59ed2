#!/usr/bin/python3
"""Overhead of the Python path: protocol 1 through `jamfam.jam` against the CLI `jamfam jam`,
CPU seconds per certified packing, one thread, the same seeds (issue 17; docs/python.md).

    PYTHONPATH=build/python /usr/bin/python3 bench/bench_python.py [--cli build/jamfam] [--repeats 5]

Each repeat runs both on the same seed block, alternating which goes first; the table gives
medians over repeats and the median of the per-repeat ratios. CLI CPU is the child's user +
system time (process start included: ~1 ms per run, spread over the block).
"""
import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

import jamfam


def cli_cpu(cli, n, gamma, seed, count):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([cli, "jam", "--n", str(n), "--gamma", str(gamma), "--seed", str(seed), "--count", str(count),
                    "--threads", "1", "-q"], check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def py_cpu(n, gamma, seed, count):
    t0 = time.process_time()
    r = jamfam.jam(n, gamma, range(seed, seed + count), threads=1)
    return time.process_time() - t0, len(r.packings)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", default=os.path.join(os.path.dirname(__file__), "../build/jamfam"))
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    print("N  seeds  cli_ms_per_packing  python_ms_per_packing  ratio_python_over_cli (medians over %d repeats)"
          % a.repeats)
    for n, count in ((6, 400), (32, 150)):
        c_ms, p_ms, ratios = [], [], []
        for rep in range(a.repeats):
            seed = 1000 * rep
            if rep % 2 == 0:
                c = cli_cpu(a.cli, n, 0.1, seed, count)
                p, ok = py_cpu(n, 0.1, seed, count)
            else:
                p, ok = py_cpu(n, 0.1, seed, count)
                c = cli_cpu(a.cli, n, 0.1, seed, count)
            c_ms.append(1e3 * c / count)
            p_ms.append(1e3 * p / count)
            ratios.append(p / c)
        print(f"{n:<3}{count:<7}{statistics.median(c_ms):<20.3f}{statistics.median(p_ms):<23.3f}"
              f"{statistics.median(ratios):.3f}   per repeat (cli/python ms): "
              + " ".join(f"{c:.2f}/{p:.2f}" for c, p in zip(c_ms, p_ms)))
        sys.stdout.flush()


if __name__ == "__main__":
    main()
