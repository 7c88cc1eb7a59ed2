#!/usr/bin/python3
"""Figures of the paper's theory from the tables `jamfam theory` writes (PNG and SVG).

usage: plot_theory.py DIR [--title T]   (DIR holds shear.csv, km.csv, c1.csv, c2.csv, ...)
Panels follow the paper: Fig. 1a/b (C2, C1), Fig. 3a/b (M2/M1 decay, rates, l1 and l2),
Fig. 4a/b (mean strain to jam, P1 and its prediction) and the width / peak against N.
"""
import csv
import json
import math
import os
import sys
from collections import defaultdict

from figures import plt, save as save_figure  # noqa: E402


def rows(d, name):
    path = os.path.join(d, name)
    if not os.path.exists(path):
        return []
    with open(path) as f:
        out = []
        for r in csv.DictReader(f):
            out.append({k: (float(v) if v not in ("", "nan") else math.nan) for k, v in r.items()})
        return out


def save(fig, d, name):
    save_figure(fig, os.path.join(d, name), dpi=130)


MARK = {32: "o", 64: "D", 128: "^", 256: "v", 512: "s"}
STYLE = {32: "-", 64: "-.", 128: "--", 256: (0, (1, 1)), 512: ":"}


def main():
    d = sys.argv[1]
    shear = rows(d, "shear.csv")
    km = rows(d, "km.csv")
    c1 = rows(d, "c1.csv")
    c2 = rows(d, "c2.csv")
    hist = rows(d, "p1_hist.csv")
    pred = rows(d, "p1_prediction.csv")
    p1s = rows(d, "p1_summary.csv")
    summary = json.load(open(os.path.join(d, "summary.json")))
    sph = " spheres" if summary.get("dim") == 3 else ""  # label 3D figures as such
    Ns = sorted({int(r["N"]) for r in shear} | {int(r["N"]) for r in p1s})
    by_n = defaultdict(list)
    for r in shear:
        by_n[int(r["N"])].append(r)
    kmc = defaultdict(list)
    for r in km:
        kmc[(int(r["N"]), r["phi"])].append(r)
    cmap = plt.get_cmap("viridis")

    # Fig. 1a: C2(phi, gamma) against phi at several strains (N = 32), C1(phi, 0) for reference.
    if 32 in by_n:
        fig, ax = plt.subplots(figsize=(5, 4))
        for k, gam in enumerate([0.0, 0.01, 0.05, 0.1, 0.3, 1.0]):
            xs, ys = [], []
            for r in by_n[32]:
                s = 1.0
                for q in kmc[(32, r["phi"])]:
                    if q["gamma"] <= gam:
                        s = q["m2_over_m1"]
                xs.append(r["phi"])
                ys.append(1 - r["m1"] * s)
            ax.plot(xs, ys, "o-", ms=3, color=cmap(k / 5), label=f"$\\gamma$ = {gam:g}")
        h = [r for r in hist if int(r["N"]) == 32]
        if h:
            cum, xs, ys = 0.0, [], []
            for r in h:
                cum += r["count"]
                xs.append(r["phi"] + 0.5 * summary["params"]["hist_bin"])
                ys.append(cum)
            ax.plot(xs, [y / cum for y in ys], "k--", lw=1, label="$\\mathcal{C}_1(\\phi, 0)$, protocol 1")
        ax.set_xlabel("$\\phi$")
        ax.set_ylabel("$\\mathcal{C}_2(\\phi, \\gamma)$")
        ax.set_title(f"Fig. 1a: protocol 2, N = 32{sph}")
        ax.legend(fontsize=7)
        save(fig, d, "fig1a_c2")

        # Fig. 1b: C1(phi, gamma) (protocol 1 at strain gamma) and C2(phi, gamma) at fixed phi.
        fig, ax = plt.subplots(figsize=(5, 4))
        for k, phi in enumerate([0.815, 0.824, 0.832]):
            col = cmap(k / 2)
            pts = sorted((r["gamma"], r["c1"], r["sigma"]) for r in c1 if int(r["N"]) == 32 and abs(r["phi"] - phi) < 1e-9)
            if pts:
                ax.errorbar([p[0] for p in pts], [p[1] for p in pts], [p[2] for p in pts], fmt="o", color=col,
                            label=f"$\\mathcal{{C}}_1$, $\\phi$ = {phi}")
            line = sorted((r["gamma"], r["c2"]) for r in c2 if int(r["N"]) == 32 and abs(r["phi"] - phi) < 1e-9)
            if line:
                ax.plot([p[0] for p in line], [p[1] for p in line], "-", color=col, label=f"$\\mathcal{{C}}_2$, $\\phi$ = {phi}")
        ax.set_xlim(0, 0.55)
        ax.set_xlabel("$\\gamma$")
        ax.set_ylabel("fraction jammed")
        ax.set_title(f"Fig. 1b: N = 32{sph}")
        ax.legend(fontsize=7)
        save(fig, d, "fig1b_c1_c2")

    # Fig. 3a: ln(M2/M1) against k2 gamma (N = 32): exponential decay = the dashed line.
    if 32 in by_n:
        fig, ax = plt.subplots(figsize=(5, 4))
        pts = [r for r in by_n[32] if r["usable"] == 1]
        for k, r in enumerate(pts):
            c = kmc[(32, r["phi"])]
            xs = [q["gamma"] * r["rate"] for q in c if q["m2_over_m1"] > 0 and q["at_risk"] >= 10]
            ys = [math.log(q["m2_over_m1"]) for q in c if q["m2_over_m1"] > 0 and q["at_risk"] >= 10]
            ax.step(xs, ys, where="post", color=cmap(k / max(1, len(pts) - 1)), lw=1, label=f"$\\phi$ = {r['phi']:.3f}")
        ax.plot([0, 4], [0, -4], "k--", lw=1, label="slope -1")
        ax.set_xlabel("$\\mathcal{F} S_2 \\ell_2 \\, \\gamma$ (fitted rate $\\times \\gamma$)")
        ax.set_ylabel("$\\ln(M_2/M_1)$")
        ax.set_title(f"Fig. 3a: N = 32{sph}")
        ax.legend(fontsize=6, ncol=2)
        save(fig, d, "fig3a_m2_decay")

    # Fig. 3b: -d ln M1/d phi (protocol 1) against the protocol-2 rates under both assumptions.
    nn = [n for n in Ns if by_n[n]]
    if nn:
        fig, axes = plt.subplots(1, len(nn), figsize=(3.3 * len(nn), 3.4), squeeze=False)
        for ax, n in zip(axes[0], nn):
            fb = summary["per_N"].get(str(n), {}).get("fig3b")
            pts = [r for r in by_n[n] if r["usable"] == 1]
            ax.errorbar([r["phi"] for r in pts], [r["h1"] for r in pts], [r["sigma_h1"] for r in pts], fmt="ko", ms=3,
                        label="$-d\\ln M_1/d\\phi$ (protocol 1)")
            if fb:
                a = fb["S2_propto_S1"]["constant"]
                b = fb["S2_propto_S1_l1"]["constant"]
                ax.plot([r["phi"] for r in pts], [b * r["rate"] / r["l2"] for r in pts], "b-", label="$S_2 \\propto S_1 \\ell_1$")
                ax.plot([r["phi"] for r in pts], [a * r["rate"] for r in pts], "r--", label="$S_2 \\propto S_1$")
            ax.set_yscale("log")
            ax.set_xlabel("$\\phi$")
            ax.set_title(f"N = {n}{sph}", fontsize=9)
        axes[0][0].set_ylabel("$\\mathcal{F} S_1 \\ell_1$")
        axes[0][0].legend(fontsize=6)
        fig.suptitle("Fig. 3b: rates from protocols 1 and 2", fontsize=10)
        save(fig, d, "fig3b_rates")

        fig, ax = plt.subplots(figsize=(5, 4))
        for n in nn:
            pts = [r for r in by_n[n] if r["l2"] == r["l2"] and r["sheared"] >= 20]
            al = summary["per_N"].get(str(n), {}).get("alpha") or {"mean": math.nan}
            ax.plot([r["phi"] for r in pts], [r["l1"] for r in pts], marker=MARK.get(n, "o"), ls="-", ms=3, label=f"$\\ell_1$, N = {n}")
            ax.plot([r["phi"] for r in pts], [al["mean"] * r["l2"] for r in pts], marker=MARK.get(n, "o"), ls="--", ms=3,
                    mfc="none", label=f"$\\alpha \\ell_2$, $\\alpha$ = {al['mean']:.2f}")
        ax.set_xlabel("$\\phi$")
        ax.set_ylabel("distance per unit $\\phi$ or $\\gamma$ (units of L)")
        ax.set_title("Fig. 3b inset: $\\ell_1$ and $\\alpha \\ell_2$")
        ax.legend(fontsize=6, ncol=2)
        save(fig, d, "fig3b_inset_l1_l2")

        # Fig. 4a: mean strain to jam against the protocol-1 prediction C / (h1 l1).
        fig, ax = plt.subplots(figsize=(5, 4))
        for n in nn:
            pts = [r for r in by_n[n] if r["usable"] == 1]
            ax.errorbar([r["phi"] for r in pts], [r["gamma_j"] for r in pts], [r["sigma_gamma_j"] for r in pts],
                        fmt=MARK.get(n, "o"), ms=4, mfc="none", label=f"protocol 2, N = {n}")
            ax.plot([r["phi"] for r in pts], [r["gamma_j_pred"] for r in pts], ls=STYLE.get(n, "-"), color="k", lw=1)
        ax.set_yscale("log")
        ax.set_xlabel("$\\phi$")
        ax.set_ylabel("$\\overline{\\gamma}_j$")
        f4 = summary["fig4a"]
        ax.set_title("Fig. 4a: lines $C_N/(\\mathcal{F}S_1\\ell_1^2)$ from protocol 1, one $C_N$ per N", fontsize=9)
        ax.legend(fontsize=7)
        save(fig, d, "fig4a_gamma_j")

    # Fig. 4b: P1(phi) of protocol 1 (lines) and predicted from protocol 2 (symbols).
    fig, ax = plt.subplots(figsize=(5, 4))
    for n in Ns:
        h = [r for r in hist if int(r["N"]) == n]
        if h:
            ax.plot([r["phi"] for r in h], [r["density"] for r in h], ls=STYLE.get(n, "-"), color="k", lw=1,
                    label=f"protocol 1, N = {n}")
        q = [r for r in pred if int(r["N"]) == n]
        if q:
            ax.plot([r["phi"] for r in q], [r["p1_pred"] for r in q], MARK.get(n, "o"), mfc="none", label=f"from protocol 2, N = {n}")
    ax.set_xlabel("$\\phi$")
    ax.set_ylabel("$\\mathcal{P}_1(\\phi)$")
    ax.set_title(f"Fig. 4b{(':' + sph) if sph else ''}")
    ax.legend(fontsize=6)
    save(fig, d, "fig4b_p1")

    # Appendix C: mean strain to jam under pure and simple shear.
    pure = rows(d, "pure_shear.csv")
    if pure:
        fig, ax = plt.subplots(figsize=(5, 4))
        for n in sorted({int(r["N"]) for r in pure}):
            q = [r for r in pure if int(r["N"]) == n and r["events"] >= 5]
            ax.errorbar([r["phi"] for r in q], [r["simple_gamma_j"] for r in q], [r["simple_sigma_gamma_j"] for r in q],
                        fmt=MARK.get(n, "o"), mfc="none", color="C0", label=f"simple shear, N = {n}")
            ax.errorbar([r["phi"] for r in q], [r["gamma_j"] for r in q], [r["sigma_gamma_j"] for r in q],
                        fmt=MARK.get(n, "o"), color="C3", label=f"pure shear, N = {n}")
            ax.plot([r["phi"] for r in q], [r["naive_mean"] for r in q], ls=STYLE.get(n, "-"), color="C3", lw=1,
                    label=f"pure, censored left out (paper), N = {n}")
        ax.set_yscale("log")
        ax.set_xlabel("$\\phi$")
        ax.set_ylabel("$\\overline{\\gamma}_j$")
        ax.set_title("Appendix C: pure against simple shear")
        ax.legend(fontsize=6)
        save(fig, d, "figC_pure_vs_simple")

    # Width and peak of P1 against N.
    g0 = [r for r in p1s if r["gamma"] == 0 and r["runs"] >= 10]
    if len(g0) >= 2:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(8, 3.4))
        ns = [r["N"] for r in g0]
        a1.errorbar(ns, [r["sd"] for r in g0], [r["sigma_sd"] for r in g0], fmt="ko")
        lam = summary["p1"]["lambda"]
        if lam:
            # Through the geometric mean of the points with the fitted slope.
            lx = sum(math.log(n) for n in ns) / len(ns)
            ly = sum(math.log(r["sd"]) for r in g0) / len(g0)
            a1.plot(ns, [math.exp(ly - lam * (math.log(n) - lx)) for n in ns], "b-",
                    label=f"$N^{{-\\lambda}}$, $\\lambda$ = {lam:.2f} $\\pm$ {summary['p1']['sigma_lambda']:.2f}")
            a1.legend(fontsize=8)
        a1.set_xscale("log")
        a1.set_yscale("log")
        a1.set_xlabel("N")
        a1.set_ylabel("width of $\\mathcal{P}_1$ (sd of $\\phi_J$)")
        a2.errorbar([n ** -lam if lam else n for n in ns], [r["mean"] for r in g0], [r["sigma_mean"] for r in g0], fmt="ko")
        pinf = summary["p1"]["phi_peak_infinite_N"]
        if pinf:
            a2.axhline(pinf, color="b", lw=1, label=f"$\\phi_\\infty$ = {pinf:.4f}")
            a2.axhline(0.84, color="r", ls="--", lw=1, label="paper: 0.84")
            a2.legend(fontsize=8)
        a2.set_xlabel("$N^{-\\lambda}$")
        a2.set_ylabel("mean $\\phi_J$")
        save(fig, d, "fig_p1_width_peak")


if __name__ == "__main__":
    main()
