#!/usr/bin/python3
"""Figures of the traced families from the tables of `jamfam families`.

Usage: scripts/plot_families.py DIR [--title TEXT]
Writes PNG and SVG into DIR: family_map (phi versus gamma over [0, 1), positive and
negative slopes marked apart: the paper's Fig. 2a), tau_over_p (appendix B), protocol2
(the paper's Fig. 2b: fixed phi, increasing gamma, the first family met), fits (fitted
parabolas against the curves), packings (disks and contact network, forces as widths).
"""
import argparse
import csv
import json
import math
import os
import sys
from collections import defaultdict

from figures import plt, save as save_figure  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def save(fig, d, name):
    save_figure(fig, os.path.join(d, name), dpi=150)


def segments(pts, key):
    """Split a family's points into runs with gamma taken modulo 1 (a family may cross 1)."""
    runs, cur, last = [], [], None
    for p in pts:
        g = p["gamma"] % 1.0
        if last is not None and abs(g - last) > 0.5:
            runs.append(cur)
            cur = []
        cur.append((g, p[key], p))
        last = g
    if cur:
        runs.append(cur)
    return runs


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    d = a.dir
    for n in ("families.csv", "points.csv"):
        if not os.path.exists(os.path.join(d, n)):
            sys.exit(f"plot_families: {os.path.join(d, n)} missing (run `jamfam families` first)")
    t = (a.title + " ") if a.title else ""
    fams = {int(r["family_id"]): r for r in read(os.path.join(d, "families.csv"))}
    pts = defaultdict(list)
    for r in read(os.path.join(d, "points.csv")):
        pts[int(r["family_id"])].append({k: float(v) for k, v in r.items()})

    # Family map: solid where d phi/d gamma > 0, dashed red where < 0 (one LineCollection
    # each; rasterized in the SVG when there are many families, to keep files small).
    fig, ax = plt.subplots(figsize=(7, 5))
    many = len(pts) > 300
    seg_pos, seg_neg = [], []
    for fid, P in pts.items():
        for run in segments(P, "phi"):
            for i in range(len(run) - 1):
                seg = [(run[i][0], run[i][1]), (run[i + 1][0], run[i + 1][1])]
                (seg_pos if run[i][2]["dphi_dgamma"] + run[i + 1][2]["dphi_dgamma"] >= 0 else seg_neg).append(seg)
    lw = 0.3 if many else 0.8
    ax.add_collection(LineCollection(seg_pos, colors="k", linewidths=lw, rasterized=many))
    ax.add_collection(LineCollection(seg_neg, colors="C3", linewidths=lw, linestyles="--" if not many else "-",
                                     rasterized=many))
    ax.autoscale_view()
    ax.plot([], [], color="k", lw=0.8, label="$d\\phi/d\\gamma > 0$")
    ax.plot([], [], color="C3", lw=0.8, ls="-" if many else "--", label="$d\\phi/d\\gamma < 0$")
    ax.axvline(0.5, color="0.7", lw=0.5)
    ax.set_xlim(0, 1)
    ax.set_xlabel("shear strain $\\gamma$")
    ax.set_ylabel("jamming packing fraction $\\phi_J$")
    ax.set_title(t + f"geometrical families ({len(pts)}), traced by continuation")
    ax.legend(fontsize=8, loc="lower left")
    save(fig, d, "family_map")

    # Graph map: families seeded by catalogued packings and families reached from vertices by
    # `jamfam explore` in two colours, the vertices (new-contact ends where families meet) as
    # dots; for N = 6 a zoom on the paper's family with its parabola.
    vpath = os.path.join(d, "vertices.csv")
    if os.path.exists(vpath):
        verts = read(vpath)
        summ = json.load(open(os.path.join(d, "summary.json"))) if os.path.exists(os.path.join(d, "summary.json")) else {}
        paper = summ.get("paper_family")
        panels = 2 if paper else 1
        fig, axes = plt.subplots(1, panels, figsize=(7 * panels, 5), squeeze=False)
        for ip, ax in enumerate(axes[0]):
            segs = {"seeded": [], "vertex": []}
            for fid, P in pts.items():
                kind = "vertex" if int(fams[fid].get("origin_family_id") or 0) != 0 else "seeded"
                for run in segments(P, "phi"):
                    segs[kind].extend([[(run[i][0], run[i][1]), (run[i + 1][0], run[i + 1][1])] for i in range(len(run) - 1)])
            ax.add_collection(LineCollection(segs["seeded"], colors="k", linewidths=lw, rasterized=many))
            ax.add_collection(LineCollection(segs["vertex"], colors="C1", linewidths=3 * lw, rasterized=many))
            ax.scatter([float(v["gamma"]) for v in verts], [float(v["phi"]) for v in verts], s=3 if many else 6,
                       color="C0", zorder=3, rasterized=many)
            ax.autoscale_view()
            ax.set_xlim(0, 1)
            ax.set_xlabel("shear strain $\\gamma$")
            ax.set_ylabel("jamming packing fraction $\\phi_J$")
            ax.plot([], [], color="k", lw=0.8, label=f"seeded ({sum(1 for f in fams.values() if int(f.get('origin_family_id') or 0) == 0)})")
            ax.plot([], [], color="C1", lw=0.8, label=f"reached from vertices ({sum(1 for f in fams.values() if int(f.get('origin_family_id') or 0) != 0)})")
            ax.plot([], [], "o", color="C0", ms=3, label=f"vertices ({len(verts)})")
            if ip == 1:
                g = [0.2 + 0.3 * k / 100 for k in range(101)]
                ax.plot(g, [0.776 * (x - 0.35) ** 2 + 0.665 for x in g], color="C2", lw=2, alpha=0.6,
                        label="paper: $0.776(\\gamma-0.35)^2+0.665$")
                ax.set_xlim(0.2, 0.5)
                ax.set_ylim(paper["phi0"] - 0.01, paper["phi0"] + 0.04)
                ax.set_title(f"zoom: the paper's family (id {paper['family_id']}, A = {paper['A']:.3f})")
            else:
                gr = summ.get("graph", {})
                ax.set_title(t + f"family graph: {gr.get('components', '?')} components, "
                             f"{gr.get('unresolved_links', '?')} untraced edges")
            ax.legend(fontsize=7, loc="lower left")
        save(fig, d, "graph_map")

    # tau/P versus gamma.
    fig, ax = plt.subplots(figsize=(7, 4))
    segs = []
    for fid, P in pts.items():
        for run in segments(P, "tau_over_p"):
            segs.extend([[(run[i][0], run[i][1]), (run[i + 1][0], run[i + 1][1])] for i in range(len(run) - 1)])
    ax.add_collection(LineCollection(segs, colors="C0", linewidths=0.3 if many else 0.6, rasterized=many))
    ax.autoscale_view()
    ax.set_xlim(0, 1)
    ax.set_xlabel("shear strain $\\gamma$")
    ax.set_ylabel("stress anisotropy $\\tau / P$")
    ax.set_title(t + "stress anisotropy along the families")
    save(fig, d, "tau_over_p")

    # Protocol-2 panel.
    p2 = os.path.join(d, "protocol2.csv")
    if os.path.exists(p2):
        rows = read(p2)
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot([float(r["gamma_first"]) for r in rows], [float(r["phi"]) for r in rows], "o", ms=3)
        ax.set_xlabel("strain at which a family is first met, $\\gamma_j$")
        ax.set_ylabel("packing fraction $\\phi$ (held fixed)")
        ax.set_title(t + "protocol 2 from the map: first negative-slope family")
        save(fig, d, "protocol2")

    # Fits: the five longest families with their parabolas.
    longest = sorted(fams.values(), key=lambda r: float(r["gamma_max"]) - float(r["gamma_min"]), reverse=True)[:5]
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, r in enumerate(longest):
        fid = int(r["family_id"])
        P = pts[fid]
        ax.plot([p["gamma"] for p in P], [p["phi"] for p in P], ".", ms=3, color=f"C{i}")
        if r["A"]:
            A, g0, p0 = float(r["A"]), float(r["gamma0"]), float(r["phi0"])
            gs = [P[0]["gamma"] + (P[-1]["gamma"] - P[0]["gamma"]) * k / 100 for k in range(101)]
            ax.plot(gs, [A * (g - g0) ** 2 + p0 for g in gs], "-", lw=0.8, color=f"C{i}",
                    label=f"A={A:.3f}, $\\gamma_0$={g0:.3f}, $\\phi_0$={p0:.4f}")
    ax.set_xlabel("shear strain $\\gamma$")
    ax.set_ylabel("$\\phi_J$")
    ax.legend(fontsize=6)
    ax.set_title(t + "parabola fits $\\phi = A(\\gamma-\\gamma_0)^2 + \\phi_0$")
    save(fig, d, "fits")

    # Pictures of chosen packings.
    pics = os.path.join(d, "pictures.jsonl")
    if os.path.exists(pics):
        recs = [json.loads(l) for l in open(pics) if l.strip()]
        if recs:
            fig, axs = plt.subplots(1, len(recs), figsize=(3.2 * len(recs), 3.4), squeeze=False)
            for ax, rec in zip(axs[0], recs):
                L, g = rec["L"], rec["gamma"]
                X = rec["positions"]
                D = rec["diameters"]
                a1, a2 = (L, 0.0), (g * L, L)
                # 3D records are drawn projected on the x-y plane (a3 = (0, 0, L) drops out).
                X = [p[:2] for p in X]
                for n1 in (-1, 0, 1):
                    for n2 in (-1, 0, 1):
                        for (x, y), dia in zip(X, D):
                            cx, cy = x + n1 * a1[0] + n2 * a2[0], y + n2 * a2[1]
                            ax.add_patch(Circle((cx, cy), dia / 2, fc="0.85" if (n1 or n2) else "0.65", ec="0.3", lw=0.3))
                fmax = max([c["force"] for c in rec["contacts"]] + [1e-12])
                segs, widths = [], []
                for c in rec["contacts"]:
                    xi, yi = X[c["i"]]
                    xj, yj = X[c["j"]]
                    n1, n2 = c["image"][:2]
                    segs.append([(xi, yi), (xj + n1 * a1[0] + n2 * a2[0], yj + n2 * a2[1])])
                    widths.append(0.5 + 3.0 * c["force"] / fmax)
                ax.add_collection(LineCollection(segs, linewidths=widths, colors="C3"))
                ax.plot([0, a1[0], a1[0] + a2[0], a2[0], 0], [0, 0, a2[1], a2[1], 0], "k-", lw=0.8)
                ax.set_xlim(-0.3, L + abs(g) * L + 0.3)
                ax.set_ylim(-0.3, L + 0.3)
                ax.set_aspect("equal")
                ax.set_xticks([])
                ax.set_yticks([])
                ax.set_title(f"family {rec.get('family_id')}: $\\gamma$={g:.3f}, $\\phi_J$={rec['phi']:.4f}", fontsize=7)
            proj = ", projected on x-y" if recs[0].get("dim") == 3 else ""
            fig.suptitle(t + "packings (contact lines: width ~ force" + proj + ")", fontsize=9)
            save(fig, d, "packings")
    print(f"plot_families: figures written to {d}")


if __name__ == "__main__":
    main()
