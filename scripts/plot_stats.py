#!/usr/bin/python3
"""Draw the enumeration figures from the CSV tables written by `jamfam stats`.

Usage: scripts/plot_stats.py STATS_DIR [--title TEXT]
Writes PNG and SVG next to the CSVs: saturation, hit_frequencies, p_phi, density,
phi_gamma (the paper's Fig. 2a style: every distinct packing, slope sign from
d ln phi / d gamma = Sigma_xy / P), completeness.
"""
import argparse
import csv
import math
import os
import sys
from collections import defaultdict

from figures import plt, save as save_figure  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def save(fig, d, name):
    save_figure(fig, os.path.join(d, name), dpi=150)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    d = a.dir
    need = ["saturation.csv", "completeness.csv", "hits.csv", "phi_hist.csv", "points.csv"]
    for n in need:
        if not os.path.exists(os.path.join(d, n)):
            sys.exit(f"plot_stats: {os.path.join(d, n)} missing (run `jamfam stats` first)")
    title = a.title
    cmap = plt.get_cmap("viridis")

    comp = read(os.path.join(d, "completeness.csv"))
    gammas = sorted({float(r["gamma"]) for r in comp})
    gcol = {g: cmap(i / max(1, len(gammas) - 1)) for i, g in enumerate(gammas)}

    # Saturation curves.
    sat = defaultdict(list)
    for r in read(os.path.join(d, "saturation.csv")):
        sat[float(r["gamma"])].append((int(r["seeds_tried"]), int(r["distinct"])))
    fig, ax = plt.subplots(figsize=(6, 4))
    for g in gammas:
        xs, ys = zip(*sat[g]) if sat[g] else ([], [])
        ax.step(xs, ys, where="post", color=gcol[g], lw=1, rasterized=len(xs) > 2000, label=f"$\\gamma$ = {g:g}" if len(gammas) <= 8 else None)
    ax.set_xscale("log")
    ax.set_xlabel("seeds tried")
    ax.set_ylabel("distinct isostatic packings")
    ax.set_title(title + " saturation" if title else "saturation")
    if len(gammas) <= 8:
        ax.legend(fontsize=7)
    else:
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(min(gammas), max(gammas)))
        fig.colorbar(sm, ax=ax, label="$\\gamma$")
    save(fig, d, "saturation")

    # Completeness: distinct and Chao1 versus gamma.
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(gammas, [float(r["distinct"]) for r in comp], "o-", label="distinct found $S_{obs}$")
    ax.plot(gammas, [float(r["chao1"]) for r in comp], "s--", mfc="none", label="Chao1 estimate")
    ax.set_xlabel("shear strain $\\gamma$")
    ax.set_ylabel("number of packings")
    ax2 = ax.twinx()
    ax2.plot(gammas, [float(r["good_turing_coverage"]) for r in comp], "^:", color="C2", label="coverage $1 - f_1/n$")
    ax2.set_ylabel("Good-Turing coverage", color="C2")
    ax.legend(loc="lower left", fontsize=7)
    ax.set_title(title + " completeness" if title else "completeness")
    save(fig, d, "completeness")

    hits = read(os.path.join(d, "hits.csv"))
    # Basin statistics: rank-frequency of hits (how often each packing is reached).
    fig, ax = plt.subplots(figsize=(6, 4))
    byg = defaultdict(list)
    for r in hits:
        byg[float(r["gamma"])].append(int(r["hits"]))
    for g in gammas:
        h = sorted(byg[g], reverse=True)
        n = sum(h)
        if n:
            ax.plot(range(1, len(h) + 1), [x / n for x in h], ".-", color=gcol[g], lw=0.6, ms=3, rasterized=len(h) > 500)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("packing rank (most frequent first)")
    ax.set_ylabel("hit frequency (fraction of seeds)")
    ax.set_title(title + " basin statistics" if title else "basin statistics")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(min(gammas), max(gammas)))
    fig.colorbar(sm, ax=ax, label="$\\gamma$")
    save(fig, d, "hit_frequencies")

    # P(phi_J) per gamma (hit weighted) and the density of distinct packings (Fig. 2c).
    ph = read(os.path.join(d, "phi_hist.csv"))
    bins = sorted({(float(r["phi_lo"]), float(r["phi_hi"])) for r in ph})
    fig, ax = plt.subplots(figsize=(6, 4))
    for g in gammas:
        rows = sorted([r for r in ph if float(r["gamma"]) == g], key=lambda r: float(r["phi_lo"]))
        tot = sum(int(r["seeds"]) for r in rows)
        if not tot:
            continue
        w = float(rows[0]["phi_hi"]) - float(rows[0]["phi_lo"])
        xs = [0.5 * (float(r["phi_lo"]) + float(r["phi_hi"])) for r in rows]
        ax.plot(xs, [int(r["seeds"]) / (tot * w) for r in rows], color=gcol[g], lw=1)
    ax.set_xlabel("jamming packing fraction $\\phi_J$")
    ax.set_ylabel("$P_1(\\phi_J)$ (protocol 1)")
    ax.set_title(title + " distribution of $\\phi_J$" if title else "distribution of $\\phi_J$")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(min(gammas), max(gammas)))
    fig.colorbar(sm, ax=ax, label="$\\gamma$")
    save(fig, d, "p_phi")

    fig, ax = plt.subplots(figsize=(6, 4))
    grid = [[0] * len(gammas) for _ in bins]
    bidx = {b: i for i, b in enumerate(bins)}
    gidx = {g: i for i, g in enumerate(gammas)}
    for r in ph:
        grid[bidx[(float(r["phi_lo"]), float(r["phi_hi"]))]][gidx[float(r["gamma"])]] = int(r["distinct"])
    # Cell edges halfway between the (possibly unevenly spaced) gamma values.
    if len(gammas) > 1:
        mids = [0.5 * (a + b) for a, b in zip(gammas, gammas[1:])]
        gedges = [gammas[0] - (mids[0] - gammas[0])] + mids + [gammas[-1] + (gammas[-1] - mids[-1])]
    else:
        gedges = [gammas[0] - 0.01, gammas[0] + 0.01]
    pedges = [b[0] for b in bins] + [bins[-1][1]]
    im = ax.pcolormesh(gedges, pedges, grid, cmap="magma", shading="flat")
    fig.colorbar(im, ax=ax, label="distinct packings per bin")
    ax.set_xlabel("shear strain $\\gamma$")
    ax.set_ylabel("packing fraction $\\phi_J$")
    ax.set_title(title + " density of jammed packings" if title else "density of jammed packings")
    save(fig, d, "density")

    # phi_J versus gamma for every distinct packing, slope sign from Sigma_xy / P.
    pts = read(os.path.join(d, "points.csv"))
    fig, ax = plt.subplots(figsize=(6, 4.5))
    pos = [(float(r["gamma"]), float(r["phi"])) for r in pts if float(r["sxy_over_p"]) >= 0]
    neg = [(float(r["gamma"]), float(r["phi"])) for r in pts if float(r["sxy_over_p"]) < 0]
    if pos:
        ax.scatter(*zip(*pos), s=10, marker="o", color="k", rasterized=len(pts) > 2000, label="$d\\phi/d\\gamma > 0$ ($\\Sigma_{xy} > 0$)")
    if neg:
        ax.scatter(*zip(*neg), s=12, marker="v", facecolors="none", edgecolors="C3", rasterized=len(pts) > 2000,
                   label="$d\\phi/d\\gamma < 0$ ($\\Sigma_{xy} < 0$)")
    ax.set_xlabel("shear strain $\\gamma$")
    ax.set_ylabel("jamming packing fraction $\\phi_J$")
    ax.legend(fontsize=7)
    ax.set_title(title + " all distinct packings" if title else "all distinct packings")
    save(fig, d, "phi_gamma")
    print(f"plot_stats: figures written to {d}")


if __name__ == "__main__":
    main()
