#!/usr/bin/python3
"""The paper's parabola phi = A (gamma - gamma0)^2 + phi0 (Fig. 2a), tested on every family
(issue 16, item 6).

usage: scripts/parabola.py   (from the repository root; reads the closed catalogues of the main
                              job, results/catalogues/n6.sqlite, and of scripts/graph.sh,
                              graph-n<N>.sqlite; writes results/graph/parabola/)

For each family with at least MIN_POINTS points (the continuation's, every 0.001-0.01 in gamma):
least-squares fits of degree 2 and 3 in (gamma - its midpoint); the parabola's rms residual,
also relative to the family's phi range; the cubic coefficient with its standard error (from
the fit's covariance scaled by the residual variance) and its significance; the parabola's A,
gamma0, phi0 (the tracer's fit, families.A ...). Where it fails: residuals against position
along the family (ends against middle), rms against span, and against the end types (a
new-contact end is a vertex where a hyperstatic packing sits)."""
import json
import os
import sqlite3

import numpy as np
from scipy import stats

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MIN_POINTS = 8  # a cubic on fewer points has no residual degrees of freedom worth the name
OUT = "results/graph/parabola"
SOURCES = {6: "results/catalogues/n6.sqlite", 8: "results/catalogues/graph-n8.sqlite",
           10: "results/catalogues/graph-n10.sqlite", 12: "results/catalogues/graph-n12.sqlite",
           14: "results/catalogues/graph-n14.sqlite"}


def load(path):
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    fams = {r[0]: dict(gmin=r[1], gmax=r[2], low=r[3], high=r[4], A=r[5], gamma0=r[6], phi0=r[7], rms=r[8])
            for r in con.execute("SELECT family_id, gamma_min, gamma_max, end_low, end_high, A, gamma0, phi0, "
                                 "fit_rms FROM families WHERE end_low <> 'trace-error' AND fit_ok = 1")}
    pts = {}
    for fid, g, phi in con.execute("SELECT family_id, gamma, phi FROM family_points"):
        if fid in fams:
            pts.setdefault(fid, []).append((g, phi))
    con.close()
    return fams, pts


def fit_family(p):
    """Degree 2 and 3 fits in x = gamma - midpoint: (rms2, c3, sigma_c3, residuals2, x)."""
    p = np.array(sorted(p))
    g, phi = p[:, 0], p[:, 1]
    x = g - 0.5 * (g[0] + g[-1])
    c2 = np.polyfit(x, phi, 2)
    r2 = phi - np.polyval(c2, x)
    c3, cov = np.polyfit(x, phi, 3, cov="unscaled")
    r3 = phi - np.polyval(c3, x)
    dof = len(x) - 4
    s2 = float(np.sum(r3**2) / dof) if dof > 0 else np.nan
    sig = float(np.sqrt(cov[0, 0] * s2)) if dof > 0 else np.nan
    return float(np.sqrt(np.mean(r2**2))), float(c3[0]), sig, r2, g


def main():
    os.makedirs(OUT, exist_ok=True)
    summary = {"command": "scripts/parabola.py", "min_points": MIN_POINTS, "N": {}}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    lines = []
    for n, path in SOURCES.items():
        if not os.path.exists(path):
            continue
        fams, pts = load(path)
        rows, resid_t = [], []
        for fid, f in fams.items():
            p = pts.get(fid, [])
            if len(p) < MIN_POINTS:
                continue
            rms2, c3, s3, r2, g = fit_family(p)
            span = f["gmax"] - f["gmin"]
            prange = float(np.ptp([q[1] for q in p]))
            t = (g - g[0]) / (g[-1] - g[0])  # position along the family, 0 and 1 the ends
            resid_t.append((t, r2))
            rows.append(dict(id=fid, span=span, rms2=rms2, rel=rms2 / prange if prange > 0 else np.nan, c3=c3,
                             s3=s3, A=f["A"], gamma0=f["gamma0"], phi0=f["phi0"], low=f["low"], high=f["high"],
                             npts=len(p)))
            if n == 6:
                axes[0].plot(g - f["gamma0"], r2, lw=0.3, alpha=0.5, color="k")
        if not rows:
            continue
        arr = lambda k: np.array([r[k] for r in rows], dtype=float)  # noqa: E731
        span, rms2, rel, c3, s3, A, phi0 = (arr(k) for k in ("span", "rms2", "rel", "c3", "s3", "A", "phi0"))
        z = np.abs(c3) / s3
        # the cubic's size against the parabola's at the family's ends: |c3| (span/2)^3 / (A (span/2)^2)
        ratio = np.abs(c3) * span / (2 * np.abs(A))
        g0 = arr("gamma0")
        gmin, gmax = np.array([fams[r["id"]]["gmin"] for r in rows]), np.array([fams[r["id"]]["gmax"] for r in rows])
        inside = (g0 >= gmin) & (g0 <= gmax)  # the family holds its parabola's minimum
        vertex_end = np.array([r["low"] == "new-contact" or r["high"] == "new-contact" for r in rows])
        # residual against position along the family: rms in ten bins of t
        tb = np.linspace(0, 1, 11)
        rt = np.concatenate([r for _, r in resid_t])
        tt = np.concatenate([t for t, _ in resid_t])
        by_t = [float(np.sqrt(np.mean(rt[(tt >= a) & (tt <= b)]**2))) for a, b in zip(tb[:-1], tb[1:])]
        rho_span = stats.spearmanr(span, rms2)
        rho_A = stats.spearmanr(phi0, A)
        s = summary["N"][n] = dict(
            families=len(rows),
            rms=dict(median=float(np.median(rms2)), p90=float(np.quantile(rms2, 0.9)), max=float(rms2.max())),
            rms_over_phi_range=dict(median=float(np.nanmedian(rel)), p90=float(np.nanquantile(rel, 0.9))),
            cubic=dict(significant_share=float(np.mean(z > 3)), median_abs=float(np.median(np.abs(c3))),
                       over_quadratic_at_ends_median=float(np.median(ratio)),
                       over_quadratic_at_ends_p90=float(np.quantile(ratio, 0.9)),
                       median_abs_over_error=float(np.nanmedian(z))),
            A=dict(median=float(np.median(A)), q10=float(np.quantile(A, 0.1)), q90=float(np.quantile(A, 0.9)),
                   negative_share=float(np.mean(A < 0))),
            gamma0_inside_share=float(np.mean(inside)),
            spearman_A_vs_phi0=dict(rho=float(rho_A.correlation), p=float(rho_A.pvalue)),
            spearman_rms_vs_span=dict(rho=float(rho_span.correlation), p=float(rho_span.pvalue)),
            rms_with_a_vertex_end=float(np.median(rms2[vertex_end])) if vertex_end.any() else None,
            rms_force_zero_both=float(np.median(rms2[~vertex_end])) if (~vertex_end).any() else None,
            residual_rms_by_position=by_t)
        lines.append((n, s))
        with open(f"{OUT}/fits_n{n}.csv", "w") as fh:
            fh.write("family_id,n_points,span,rms_parabola,rms_over_phi_range,cubic,cubic_error,A,gamma0,phi0,end_low,end_high\n")
            for r in rows:
                fh.write(f"{r['id']},{r['npts']},{r['span']:.6g},{r['rms2']:.4g},{r['rel']:.4g},{r['c3']:.4g},{r['s3']:.3g},"
                         f"{r['A']:.6g},{r['gamma0']:.6g},{r['phi0']:.6g},{r['low']},{r['high']}\n")
        axes[1].plot(0.5 * (tb[:-1] + tb[1:]), by_t, marker="o", label=f"N = {n}")
    axes[0].set_xlabel("gamma - gamma0")
    axes[0].set_ylabel("phi - parabola")
    axes[0].set_title("N = 6: residual of each family's parabola")
    axes[1].set_yscale("log")
    axes[1].set_xlabel("position along the family (0, 1: the ends)")
    axes[1].set_ylabel("rms residual of the parabola")
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(f"{OUT}/residuals.png", dpi=130)
    plt.close(fig)
    with open(f"{OUT}/summary.json", "w") as fh:
        json.dump(summary, fh, indent=2, sort_keys=True)
    L = ["# The parabola on every family (issue 16, item 6)\n",
         "Generated by `scripts/parabola.py` from the closed catalogues (N = 6: the main job; N = 8-14:",
         f"`scripts/graph.sh`). Families with >= {MIN_POINTS} points; degree-2 and degree-3 least-squares fits in",
         "gamma - the family's midpoint; the cubic term's error from the fit's covariance scaled by the residual",
         "variance. Per family: `fits_n<N>.csv`. Figure: `residuals.png`.\n",
         "| N | families | parabola rms: median (90%, max) | rms / phi range: median (90%) | cubic term > 3 errors "
         "| cubic / quadratic term at the ends: median (90%) | A: median (10-90%) | A < 0 | gamma0 inside the family | Spearman(A, phi0) | Spearman(rms, span) | rms, a vertex end / force zero at both |",
         "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for n, s in lines:
        L.append(f"| {n} | {s['families']} | {s['rms']['median']:.2g} ({s['rms']['p90']:.2g}, {s['rms']['max']:.2g}) | "
                 f"{s['rms_over_phi_range']['median']:.3f} ({s['rms_over_phi_range']['p90']:.3f}) | "
                 f"{100 * s['cubic']['significant_share']:.0f}% | {s['cubic']['over_quadratic_at_ends_median']:.3f} "
                 f"({s['cubic']['over_quadratic_at_ends_p90']:.3f}) | {s['A']['median']:.2f} ({s['A']['q10']:.2f} to {s['A']['q90']:.2f}) | "
                 f"{100 * s['A']['negative_share']:.0f}% | {100 * s['gamma0_inside_share']:.0f}% | {s['spearman_A_vs_phi0']['rho']:.2f} | "
                 f"{s['spearman_rms_vs_span']['rho']:.2f} | {s['rms_with_a_vertex_end']:.2g} / {s['rms_force_zero_both']:.2g} |")
    L += ["", "Residual rms against position along the family (ten bins from one end to the other):\n",
          "| N | " + " | ".join(f"{0.05 + 0.1 * k:.2f}" for k in range(10)) + " |", "| --- |" + " --- |" * 10]
    for n, s in lines:
        L.append(f"| {n} | " + " | ".join(f"{v:.1e}" for v in s["residual_rms_by_position"]) + " |")
    L += ["", "The points are exact to round-off, so any smooth departure from a parabola is significant (the",
          "column 'cubic term > 3 errors'); its size is the next column. The paper's N = 6 family: results/families/n6",
          "(summary.json, paper_family: A = 0.786 against the paper's 0.776)."]
    open(f"{OUT}/README.md", "w").write("\n".join(L) + "\n")
    print(open(f"{OUT}/README.md").read())


if __name__ == "__main__":
    main()
