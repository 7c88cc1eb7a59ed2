#!/usr/bin/python3
"""Chart of protocol 1's CPU per certified packing against N, scalar pair loop (before) and AVX2
pair kernel (after), from the CSV that `bench_pair_kernel ... csv=PATH` writes (one run, both
kernels on every seed).

usage: scripts/plot_cpu_per_packing.py [csv] [out_prefix]   (defaults: results/bench/cpu_per_packing.*)
"""
import csv
import sys

from figures import plt, save as save_figure  # noqa: E402


def main() -> int:
    if len(sys.argv) > 3:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    src = sys.argv[1] if len(sys.argv) > 1 else "results/bench/cpu_per_packing.csv"
    out = sys.argv[2] if len(sys.argv) > 2 else "results/bench/cpu_per_packing"
    try:
        with open(src, newline="") as f:
            rows = list(csv.DictReader(f))
        n = [int(r["N"]) for r in rows]
        before = [float(r["median_cpu_ms_scalar"]) for r in rows]
        after = [float(r["median_cpu_ms_avx2"]) for r in rows]
        same = [f'{r["same_bits"]}/{r["seeds"]}' for r in rows]
        gamma = f"{float(rows[0]['gamma']):g}"
    except (OSError, KeyError, ValueError, IndexError) as e:
        print(f"plot_cpu_per_packing: cannot read {src!r}: {e}", file=sys.stderr)
        return 2
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.loglog(n, before, "o-", label="scalar pair loop (before)")
    ax.loglog(n, after, "s-", label="AVX2 pair kernel (after)")
    for x, y, s in zip(n, after, same):
        ax.annotate(s, (x, y), textcoords="offset points", xytext=(4, -12), fontsize=7)
    ax.set_xlabel("N (disks)")
    ax.set_ylabel("median CPU ms per certified packing")
    ax.set_title(f"protocol 1, gamma = {gamma}, one core (labels: seeds with identical bits)", fontsize=8)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    save_figure(fig, out)
    print(f"plot_cpu_per_packing: {out}.png/.svg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
