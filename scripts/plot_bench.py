#!/usr/bin/python3
"""Chart of the continuation step cost versus N from results/bench/families_step_cost.csv
(written by build/bench/bench_families). Usage: scripts/plot_bench.py [csv] [out_prefix]"""
import csv
import sys

from figures import plt, save as save_figure  # noqa: E402

src = sys.argv[1] if len(sys.argv) > 1 else "results/bench/families_step_cost.csv"
out = sys.argv[2] if len(sys.argv) > 2 else "results/bench/families_step_cost"
rows = list(csv.DictReader(open(src)))
N = [int(r["N"]) for r in rows]
fig, ax = plt.subplots(figsize=(5, 3.5))
ax.loglog(N, [float(r["median_us_per_plain_step"]) for r in rows], "o-", label="one continuation step (median)")
ax.loglog(N, [1e3 * float(r["median_ms_per_family"]) for r in rows], "s--", label="one family, both ends (median)")
ax.axhline(50, color="0.6", lw=0.8, ls=":", label="target 50 us at N = 32")
ax.set_xlabel("number of disks N")
ax.set_ylabel("wall time per step or family (us)")
ax.set_title("family tracer cost (KLU, one core)")
ax.legend(fontsize=7)
save_figure(fig, out)
print(f"plot_bench: {out}.png/.svg")
