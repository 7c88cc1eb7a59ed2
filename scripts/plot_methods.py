#!/usr/bin/python3
"""Speed-accuracy chart of the onset finders from bench_methods' CSV.

usage: plot_methods.py METHODS.csv OUTDIR [TRACER.csv] [LAMMPS_PROTOCOL1.csv]
Writes OUTDIR/speed_accuracy.{png,svg} (x: median CPU time per packing, y: median
|phi_J - phi_J(exact)|, one curve per method as its tolerance varies, one panel per N) and
OUTDIR/speed_accuracy.csv (the medians and certified fractions behind it), OUTDIR/cost_vs_N.{png,svg}
(linalg.csv in OUTDIR and ../bench/pairs.csv, if present); with
bench_tracer's CSV also OUTDIR/tracer_accuracy.{png,svg,csv}: max error of phi(gamma) over a
family against CPU time, continuation step sizes against the paper's gamma grid.
"""
import csv
import math
import os
import statistics
import sys
from collections import defaultdict

from figures import plt, save as save_figure  # noqa: E402

FLOOR = 1e-17  # errors of exactly 0 (the same double) drawn here


def main():
    src, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    g = defaultdict(list)
    for r in csv.DictReader(open(src)):
        g[(r["method"], int(r["N"]), float(r["tol"]))].append(r)
    table = []
    for (m, n, tol), rs in sorted(g.items()):
        ok = [r for r in rs if r["certified"] == "1" and r["error"] != "nan"]
        t = statistics.median(float(r["cpu_s"]) for r in rs)
        e = statistics.median(max(float(r["error"]), FLOOR) for r in ok) if ok else math.nan
        emax = max(max(float(r["error"]), FLOOR) for r in ok) if ok else math.nan
        table.append((m, n, tol, t, e, emax, len(ok) / len(rs), len(rs)))
    with open(os.path.join(out, "speed_accuracy.csv"), "w") as f:
        f.write("method,N,tol,median_cpu_s,median_error,max_error,certified_fraction,runs\n")
        for row in table:
            f.write(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in row) + "\n")
    Ns = sorted({r[1] for r in table})
    fig, axes = plt.subplots(1, len(Ns), figsize=(3.4 * len(Ns), 3.4), squeeze=False, sharey=True)
    style = {"fire-bisection": ("o-", "C0", "FIRE + bisection (paper)"), "fire-newton": ("s-", "C2", "FIRE + Newton (default)"),
             "ipopt": ("^-", "C3", "Ipopt NLP")}
    for ax, n in zip(axes[0], Ns):
        for m, (fmt, col, lab) in style.items():
            pts = [r for r in table if r[0] == m and r[1] == n and r[4] == r[4]]
            if not pts:
                continue
            ax.plot([p[3] * 1e3 for p in pts], [p[4] for p in pts], fmt, color=col, ms=4, label=lab)
            for p in pts:
                ax.annotate(f"{p[2]:.0e}", (p[3] * 1e3, p[4]), fontsize=5, color=col)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU ms per packing (median)")
        ax.set_title(f"N = {n}", fontsize=9)
    # LAMMPS (bench_lammps_protocol1.sh): the paper's protocol through LAMMPS' FIRE; its error
    # is |phi_J(LAMMPS window) - phi_J(jamfam exact)| over the seeds that reached the same packing.
    if len(sys.argv) > 4 and sys.argv[4] != "-" and os.path.exists(sys.argv[4]):
        lm = defaultdict(list)
        for r in csv.DictReader(open(sys.argv[4])):
            try:
                lp, jp = float(r["phi_lammps"]), float(r["phi_jamfam"])
            except ValueError:
                continue
            lm[int(r["N"])].append((float(r["lammps_cpu_s"]), abs(lp - jp)))
        for ax, n in zip(axes[0], Ns):
            same = [p for p in lm.get(n, []) if p[1] < 1e-6]
            if same:
                ax.plot([statistics.median(p[0] for p in lm[n]) * 1e3], [statistics.median(max(p[1], FLOOR) for p in same)],
                        "kD", ms=6, label="LAMMPS FIRE, paper's protocol")
    axes[0][0].set_ylabel("median |phi_J - phi_J(exact)|")
    # A legend on the first panel, and on any panel holding the LAMMPS point.
    for k, ax in enumerate(axes[0]):
        if k == 0 or any(l.startswith("LAMMPS") for l in ax.get_legend_handles_labels()[1]):
            ax.legend(fontsize=6)
    fig.suptitle("Onset finders: cost against accuracy (labels: tolerance)", fontsize=10)
    save_figure(fig, os.path.join(out, "speed_accuracy"), dpi=130)


def tracer(src, out):
    g = defaultdict(list)
    for r in csv.DictReader(open(src)):
        g[(r["method"], int(r["N"]), float(r["step"]))].append(r)
    table = []
    for (m, n, step), rs in sorted(g.items()):
        table.append((m, n, step, statistics.median(float(r["cpu_s"]) for r in rs),
                      statistics.median(max(float(r["max_error"]), FLOOR) for r in rs),
                      statistics.median(float(r["end_error"]) for r in rs), len(rs)))
    with open(os.path.join(out, "tracer_accuracy.csv"), "w") as f:
        f.write("method,N,step,median_cpu_s,median_max_error,median_end_error,families\n")
        for row in table:
            f.write(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in row) + "\n")
    Ns = sorted({r[1] for r in table})
    fig, axes = plt.subplots(1, len(Ns), figsize=(3.6 * len(Ns), 3.4), squeeze=False, sharey=True)
    for ax, n in zip(axes[0], Ns):
        for m, fmt, col, lab in [("continuation", "s-", "C2", "continuation (max step)"),
                                 ("grid", "o-", "C0", "protocol 1 on a gamma grid (step)")]:
            pts = [r for r in table if r[0] == m and r[1] == n]
            ax.plot([p[3] * 1e3 for p in pts], [p[4] for p in pts], fmt, color=col, ms=4, label=lab)
            for p in pts:
                ax.annotate(f"{p[2]:g}", (p[3] * 1e3, p[4]), fontsize=6, color=col)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU ms per family (median)")
        ax.set_title(f"N = {n}", fontsize=9)
    axes[0][0].set_ylabel("median max |phi(gamma) - exact|")
    axes[0][0].legend(fontsize=6)
    fig.suptitle("Family tracer: cost against accuracy", fontsize=10)
    save_figure(fig, os.path.join(out, "tracer_accuracy"), dpi=130)


def scaling(out):
    """Cost against N: linear solvers (linalg.csv) and neighbour searches (../bench/pairs.csv)."""
    la = os.path.join(out, "linalg.csv")
    pa = os.path.join(out, "..", "bench", "pairs.csv")
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.6))
    if os.path.exists(la):
        g = defaultdict(list)
        for r in csv.DictReader(open(la)):
            g[r["method"]].append((int(r["N"]), float(r["median_us"])))
        for m, pts in sorted(g.items()):
            pts.sort()
            a1.plot([p[0] for p in pts], [p[1] for p in pts], "o-", ms=3, label=m)
        a1.set_xscale("log")
        a1.set_yscale("log")
        a1.set_xlabel("N")
        a1.set_ylabel("median us (factorise + solve)")
        a1.set_title("contact Jacobian solves", fontsize=9)
        a1.legend(fontsize=6)
    if os.path.exists(pa):
        rows = list(csv.DictReader(open(pa)))
        ns = [int(r["N"]) for r in rows]
        for col, lab in [("all_pairs_ms", "all images"), ("cell_list_ms", "cell list"), ("cgal_ms", "CGAL power triangulation")]:
            if col in rows[0]:
                a2.plot(ns, [float(r[col]) for r in rows], "o-", ms=3, label=lab)
        a2.set_xscale("log")
        a2.set_yscale("log")
        a2.set_xlabel("N")
        a2.set_ylabel("ms per search")
        a2.set_title("neighbour search (phi 0.84, gamma 0.3)", fontsize=9)
        a2.legend(fontsize=6)
    save_figure(fig, os.path.join(out, "cost_vs_N"), dpi=130)


if __name__ == "__main__":
    main()
    scaling(sys.argv[2])
    if len(sys.argv) > 3 and sys.argv[3] != "-":
        tracer(sys.argv[3], sys.argv[2])
