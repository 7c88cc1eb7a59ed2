#!/usr/bin/python3
"""Exact densities of jammed states from closed family graphs (issue 16, items 1, 2 and 4).

usage: scripts/exact_density.py   (from the repository root; reads the catalogues that
                                   scripts/exact_counts.sh makes, writes results/graph/exact/)

A closure (`jamfam explore` until no untraced edge is left) stores each family as points every
0.001 in gamma (docs/families.md), so the packings at gamma g = k / 1000 are read, not
interpolated: the families through g (modulo 1: a family in its canonical frame, gamma_min in
[0, 1), passes g at g, g + 1, ...) with their stored phi and slope. F(phi, gamma) is their
number per phi bin. Hyperstatic packings lie on no traced family (hyperstatic curves are not
traced): they are counted apart, from the seeded packings at each seeded gamma.

The exact set of an N is the union of every closure of that N (the fine-grid one of
scripts/exact_counts.sh, the offset 0.02 grids of scripts/graph_completeness.sh and, at N = 6,
the main job's), matched family by family (network key, gamma_min modulo 1 and span within 1e-8); what
each closure misses of the union is reported: it bounds what the union itself misses."""
import json
import math
import os
import sqlite3

import numpy as np
from scipy import stats

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TOL_GAMMA_MIN = 1e-8  # family identity: one key and gamma_min modulo 1 (write_completeness.py)
# A packing at a grid gamma is matched to a family by phi: the family's points are exact where
# they sit on the grid and cubic Hermite in between, good to ~3e-9 at the largest continuation
# step (families/continuation.hpp); distinct packings at one gamma closer than this are rare.
TOL_PHI = 1e-7
GRID = 1000  # family points are stored every 1 / GRID in gamma
SEEDED_K = list(range(0, GRID, 20))  # the main job's gammas 0, 0.02, ..., 0.98
GENERIC_K = 123  # gamma = 0.123: on the point grid, off every seeded grid, no crystal value
PHI_BIN = 0.005  # phi bins of the F(phi, gamma) table and figures
OUT = "results/graph/exact"
EXACT = {}  # N -> Exact
BEFORE_SAT = {}  # N -> Exact without the closure of the seeding check
CAT = "results/catalogues"


def connect(path):
    return sqlite3.connect(f"file:{path}?mode=ro", uri=True)


class Registry:
    """One id per family across closures of one N: equal key, gamma_min modulo 1 and span
    within tol (traces of one network cut short at different ends are different families)."""

    def __init__(self):
        self.by_key, self.n = {}, 0

    def uid(self, key, gmin, gmax):
        g, span = gmin % 1.0, gmax - gmin
        for h, sp, u in self.by_key.get(key, []):
            if min(abs(g - h), 1 - abs(g - h)) < TOL_GAMMA_MIN and abs(span - sp) < TOL_GAMMA_MIN:
                return u
        self.n += 1
        self.by_key.setdefault(key, []).append((g, span, self.n))
        return self.n


class Closure:
    """The families of one explored catalogue (ids from a Registry), their points on the
    0.001 grid, and its seeded packings and hits."""

    def __init__(self, path, label, reg):
        self.path, self.label = path, label
        con = connect(path)
        self.fam, local = {}, {}
        for r in con.execute(
                "SELECT family_id, network_key, gamma_min, gamma_max, phi_min, phi_max, end_low, end_high, "
                "A, gamma0, phi0, fit_rms, origin_family_id FROM families WHERE end_low <> 'trace-error'"):
            u = reg.uid(r[1], r[2], r[3])
            local[r[0]] = u
            self.fam[u] = dict(key=r[1], gmin=r[2], gmax=r[3], span=r[3] - r[2], low=r[6], high=r[7],
                               A=r[8], gamma0=r[9], phi0=r[10], rms=r[11], seeded=r[12] is None)
        pts = {}
        for fid, g, phi, sl in con.execute("SELECT family_id, gamma, phi, dphi_dgamma FROM family_points"):
            if fid in local:
                pts.setdefault(local[fid], []).append((g, phi, sl))
        wkeys = {}
        for fid, w, key in con.execute("SELECT family_id, k, network_key FROM family_keys"):
            if fid in local:
                wkeys[(local[fid], w)] = key
        # grid index k -> {uid: [(phi, slope, key), ...]} at gamma = k / GRID modulo 1, with the
        # packing's network key there (the family's key in the window of that gamma)
        self.at = {}
        for u, p in pts.items():
            for k, phi, sl in on_grid(np.array(sorted(p))):
                key = wkeys.get((u, k // GRID), self.fam[u]["key"])
                self.at.setdefault(k % GRID, {}).setdefault(u, []).append((phi, sl, key))
        # seeded packings: k -> list of (packing_id, phi, hyperstatic, hits)
        hits = dict(con.execute("SELECT packing_id, COUNT(*) FROM hits GROUP BY packing_id"))
        self.packings, self.seeds = {}, {}
        for pid, g, phi, h in con.execute("SELECT packing_id, gamma, phi, hyperstatic FROM packings"):
            k = round(g * GRID)
            if abs(g * GRID - k) < 1e-6:
                self.packings.setdefault(k % GRID, []).append((pid, phi, bool(h), hits.get(pid, 0)))
        for g, n in con.execute("SELECT gamma, COUNT(*) FROM hits GROUP BY gamma"):
            self.seeds[round(g * GRID) % GRID] = n
        con.close()


class Exact:
    """The union of the closures of one N: crossings at each grid gamma."""

    def __init__(self, closures):
        self.parts = closures
        self.fam = {}
        self.at = {}
        for c in closures:
            for u, f in c.fam.items():
                self.fam.setdefault(u, f)
            for k, d in c.at.items():
                slot = self.at.setdefault(k, {})
                for u, lst in d.items():
                    slot.setdefault(u, lst)

        self.memo = {}
        self.overlaps = 0  # packings carried by two stored families (counted once)

    def crossings(self, k):
        """(uid, phi, slope) of every isostatic packing at gamma = k / GRID, each packing once:
        two families can carry one packing (same key and phi there) where a rattler sits in
        another hole of the same backbone, so that its cage closes elsewhere and the two curves
        end at different gammas; at each gamma they are one packing."""
        k %= GRID
        if k not in self.memo:
            rows = sorted((key, phi, s, u) for u, lst in self.at.get(k, {}).items() for phi, s, key in lst)
            out = []
            for key, phi, s, u in rows:
                if out and out[-1][3] == key and phi - out[-1][1] <= TOL_PHI:
                    self.overlaps += 1
                    continue
                out.append((u, phi, s, key))
            self.memo[k] = [(u, phi, s) for u, phi, s, _ in out]
        return self.memo[k]

    def phis(self, k):
        return np.sort(np.array([phi for _, phi, _ in self.crossings(k)]))


def on_grid(p):
    """(k, phi, slope) of a family at every grid gamma k / GRID in its range, from its points
    p = [(gamma, phi, dphi/dgamma)] sorted by gamma: the point itself where one sits on the grid,
    else cubic Hermite interpolation between the two around it."""
    p = p[np.concatenate([[True], np.diff(p[:, 0]) > 0])]  # a point stored twice (an end at a start)
    g, phi, sl = p[:, 0], p[:, 1], p[:, 2]
    if len(g) < 2:
        return zip([], [], [])
    ks = np.arange(math.ceil(g[0] * GRID - 1e-6), math.floor(g[-1] * GRID + 1e-6) + 1)
    x = ks / GRID
    i = np.clip(np.searchsorted(g, x) - 1, 0, len(g) - 2)
    h = g[i + 1] - g[i]
    t = np.clip((x - g[i]) / h, 0.0, 1.0)
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    y = h00 * phi[i] + h10 * h * sl[i] + h01 * phi[i + 1] + h11 * h * sl[i + 1]
    dy = ((6 * t**2 - 6 * t) * phi[i] + (3 * t**2 - 4 * t + 1) * h * sl[i] + (-6 * t**2 + 6 * t) * phi[i + 1]
          + (3 * t**2 - 2 * t) * h * sl[i + 1]) / h
    exact = np.abs(g[i] - x) < 1e-12
    y, dy = np.where(exact, phi[i], y), np.where(exact, sl[i], dy)
    exact = np.abs(g[i + 1] - x) < 1e-12
    y, dy = np.where(exact, phi[i + 1], y), np.where(exact, sl[i + 1], dy)
    return zip(ks.tolist(), y.tolist(), dy.tolist())


def match_sorted(a, b, tol=TOL_PHI):
    """Number of entries of a (sorted) with an entry of b (sorted) within tol."""
    if len(a) == 0 or len(b) == 0:
        return 0
    i = np.searchsorted(b, a)
    lo = np.abs(a - b[np.clip(i - 1, 0, len(b) - 1)])
    hi = np.abs(a - b[np.clip(i, 0, len(b) - 1)])
    return int(np.sum(np.minimum(lo, hi) <= tol))


def chao1(counts):
    counts = np.asarray(counts)
    f1, f2 = np.sum(counts == 1), np.sum(counts == 2)
    s = len(counts)
    return s + (f1 * (f1 - 1) / 2 if f2 == 0 else f1 * f1 / (2 * f2))


def good_turing(counts):
    counts = np.asarray(counts)
    return 1 - np.sum(counts == 1) / max(1, counts.sum())


def homogeneity(samples, rng, max_bins=9):
    """The chi-square homogeneity test of results/enumerate (catalogue_stats.cpp) on a list of
    phi arrays, one per gamma: phi bins of equal pooled count, as many as keep >= 5 expected per
    cell on average (at most max_bins); with the mean total-variation distance between each
    gamma's phi distribution and the pooled one, and that distance under the null (the same
    sizes drawn from the pooled distribution), median of 200 draws."""
    samples = [x for x in samples if len(x)]  # a gamma with no packing (an enumeration running)
    pooled = np.concatenate(samples)
    m = len(samples)
    nb = int(max(2, min(max_bins, len(pooled) // (5 * m))))
    edges = np.quantile(pooled, np.linspace(0, 1, nb + 1))
    edges[0], edges[-1] = -np.inf, np.inf
    table = np.array([np.histogram(s, edges)[0] for s in samples])
    table = table[:, table.sum(axis=0) > 0]
    chi2, p, dof, _ = stats.chi2_contingency(table, correction=False)
    q = table.sum(axis=0) / table.sum()
    sizes = table.sum(axis=1)

    def tv(t):
        rows = t / np.maximum(1, t.sum(axis=1, keepdims=True))
        return float(np.mean(0.5 * np.abs(rows - q).sum(axis=1)))

    null = [tv(np.array([rng.multinomial(n, q) for n in sizes])) for _ in range(200)]
    return dict(chi2=float(chi2), dof=int(dof), p=float(p), bins=int(table.shape[1]), tv=tv(table),
                tv_null=float(np.median(null)), gammas=m, packings=int(len(pooled)))


def seeded_phis(c, k):
    """phi of the distinct isostatic packings a closure's catalogue seeded at k."""
    return np.array([phi for _, phi, h, _ in c.packings.get(k, []) if not h])


def main():
    os.makedirs(OUT, exist_ok=True)
    rng = np.random.default_rng(16)
    summary = {"command": "scripts/exact_density.py", "N": {}}
    sources = {
        6: [("fine", f"{CAT}/truth-n6.sqlite"), ("main", f"{CAT}/n6.sqlite"),
            ("grid-a", f"{CAT}/complete-n6-a.sqlite"), ("grid-b", f"{CAT}/complete-n6-b.sqlite"),
            ("sat", f"{CAT}/sat-n6.sqlite")],
        8: [("fine", f"{CAT}/truth-n8.sqlite"), ("deep", f"{CAT}/deep-n8.sqlite"),
            ("grid-a", f"{CAT}/complete-n8-a.sqlite"),
            ("grid-b", f"{CAT}/complete-n8-b.sqlite")],
    }
    csv_counts = open(f"{OUT}/counts.csv", "w")
    csv_counts.write("N,gamma,isostatic,mirror_gamma_isostatic,mirror_unmatched,hyperstatic_seeded\n")
    csv_f = open(f"{OUT}/density.csv", "w")
    csv_f.write("N,gamma,phi_lo,phi_hi,packings\n")
    for n, srcs in sources.items():
        srcs = [(l, p) for l, p in srcs if os.path.exists(p)]
        reg = Registry()
        closures = [Closure(p, l, reg) for l, p in srcs]
        ex = Exact(closures)
        EXACT[n] = ex
        # the set before the seeding check's own closure joined it (section 6 tests it)
        BEFORE_SAT[n] = Exact([c for c in closures if c.label != "sat"])
        s = summary["N"][n] = {"closures": {}, "families": len(ex.fam)}
        for c in closures:
            miss = [ex.fam[u] for u in ex.fam if u not in c.fam]
            between = 0
            if c.seeds:
                ks = sorted(c.seeds)
                for f in miss:  # does the missed family cross a seeded gamma of c?
                    lo, hi = f["gmin"], f["gmax"]
                    crosses = any(math.floor(hi - k / GRID) >= math.ceil(lo - k / GRID) for k in ks)
                    between += 0 if crosses else 1
            s["closures"][c.label] = dict(
                families=len(c.fam), missed=len(miss), missed_between_seeded_gammas=between,
                seeded_gammas=len(c.seeds), seeds_per_gamma=int(np.median(list(c.seeds.values()))) if c.seeds else 0,
                missed_span_median=float(np.median([f["span"] for f in miss])) if miss else 0.0,
                missed_span_max=float(max([f["span"] for f in miss], default=0.0)))
        # mirror: gamma -> -gamma = 1 - gamma (mod 1) maps the exact set onto itself
        mirror_bad, counts = 0, []
        hyper = {}
        for c in closures:
            for k, lst in c.packings.items():
                hyper[k] = max(hyper.get(k, 0), sum(1 for _, _, h, _ in lst if h))
        for k in range(GRID):
            a, b = ex.phis(k), ex.phis(GRID - k)
            bad = len(a) - match_sorted(a, b)
            mirror_bad += bad
            counts.append(len(a))
            csv_counts.write(f"{n},{k / GRID:.3f},{len(a)},{len(b)},{bad},{hyper.get(k, '')}\n")
            hist, edges = np.histogram(a, np.arange(0.45, 0.95 + 1e-9, PHI_BIN))
            for h, lo, hi in zip(hist, edges[:-1], edges[1:]):
                if h:
                    csv_f.write(f"{n},{k / GRID:.3f},{lo:.3f},{hi:.3f},{h}\n")
        s["mirror_unmatched_packings"] = mirror_bad
        s["packings_on_two_families"] = ex.overlaps
        s["count_per_gamma"] = dict(min=int(min(counts)), median=float(np.median(counts)), max=int(max(counts)),
                                    at_0=counts[0], at_generic=counts[GENERIC_K])
        # every seeded isostatic packing is in the exact set (by phi at its gamma)
        not_in = 0
        for c in closures:
            for k in c.packings:
                a = np.sort(seeded_phis(c, k))
                not_in += len(a) - match_sorted(a, ex.phis(k))
        s["seeded_packings_not_in_exact_set"] = not_in
        # gamma independence on the exact counts vs the seeded ones, at the main job's gammas
        s["homogeneity"] = {
            "exact_50": homogeneity([ex.phis(k) for k in SEEDED_K], rng),
            "exact_26_half": homogeneity([ex.phis(k) for k in SEEDED_K if k <= GRID // 2], rng),
        }
        seeded_src = next((c for c in closures if c.label in ("main", "deep", "grid-a")), None)
        if seeded_src is not None:
            s["homogeneity"]["seeded_50_" + seeded_src.label] = homogeneity(
                [seeded_phis(seeded_src, k) for k in SEEDED_K], rng)
        # basins against the truth: at each seeded gamma of the seeding closures
        s["basins"] = basins(ex, closures, n)
        figure_density(ex, n, counts)
    csv_counts.close()
    csv_f.close()
    # seeded homogeneity for larger N (results/catalogues n16, n32 of scripts/density_study.sh)
    summary["seeded_homogeneity"] = {}
    for n in (16, 32):
        p = f"{CAT}/n{n}.sqlite"
        if os.path.exists(p):
            con = connect(p)
            gs = [g for (g,) in con.execute("SELECT DISTINCT gamma FROM packings ORDER BY gamma")]
            cols = [r[1] for r in con.execute("PRAGMA table_info(packings)")]
            iso = " AND hyperstatic = 0" if "hyperstatic" in cols else ""  # version 3: all isostatic
            samples = [np.array([phi for (phi,) in con.execute(
                "SELECT phi FROM packings WHERE gamma = ?" + iso, (g,))]) for g in gs]
            con.close()
            summary["seeded_homogeneity"][n] = homogeneity(samples, rng)
    counts_vs_n(summary)
    basin_weight(summary)
    saturation(summary)
    distance_vs_n(summary)
    with open(f"{OUT}/summary.json", "w") as f:
        json.dump(summary, f, indent=2, sort_keys=True)
    write_readme(summary)
    print(json.dumps(summary, indent=1)[:3000])


def basins(ex, closures, n):
    """For the closures that seeded the main job's gammas: per gamma the share of the exact set
    hit, and what the never-hit packings look like; Chao1 and Good-Turing against the truth."""
    out = {}
    for c in closures:
        ks = [k for k in SEEDED_K if k in c.seeds]
        if not ks:
            continue
        rows, never, hit = [], [], []
        for k in ks:
            truth = ex.crossings(k)
            seeded = sorted((phi, hits) for _, phi, h, hits in c.packings.get(k, []) if not h)
            sp = np.array([p for p, _ in seeded])
            for u, phi, slope in truth:
                j = int(np.searchsorted(sp, phi))
                hits = 0
                for jj in (j - 1, j):
                    if 0 <= jj < len(sp) and abs(sp[jj] - phi) <= TOL_PHI:
                        hits = seeded[jj][1]
                f = ex.fam[u]
                rec = (k / GRID, phi, slope, f["span"], hits)
                (hit if hits else never).append(rec)
            hc = [h for _, h in seeded]
            rows.append(dict(gamma=k / GRID, exact=len(truth), hit=len(seeded), seeds=c.seeds[k],
                             chao1=float(chao1(hc)), good_turing=float(good_turing(hc))))
        ex_n = np.array([r["exact"] for r in rows])
        hit_n = np.array([r["hit"] for r in rows])
        ch = np.array([r["chao1"] for r in rows])
        gt = np.array([r["good_turing"] for r in rows])
        never, hit = np.array(never), np.array(hit)
        with open(f"{OUT}/basins-n{n}-{c.label}.csv", "w") as f:
            f.write("gamma,exact,hit,seeds,chao1,good_turing\n")
            for r in rows:
                f.write(f"{r['gamma']:.3f},{r['exact']},{r['hit']},{r['seeds']},{r['chao1']:.2f},{r['good_turing']:.5f}\n")
        allp = np.concatenate([hit, never]) if len(never) else hit
        # hit frequency against phi, slope sign and family span (seeds per packing)
        freq = {}
        if len(hit):
            for name, sel in (("slope>0", allp[:, 2] > 0), ("slope<0", allp[:, 2] < 0)):
                freq[name] = dict(packings=int(sel.sum()), never_hit=int((allp[sel, 4] == 0).sum()),
                                  mean_hits=float(allp[sel, 4].mean()) if sel.any() else 0.0)
            spans = allp[:, 3]
            q = np.quantile(spans, [0, 0.25, 0.5, 0.75, 1])
            freq["by_span_quartile"] = [dict(span_lo=float(lo), span_hi=float(hi),
                                             never_hit=int(((spans >= lo) & (spans <= hi) & (allp[:, 4] == 0)).sum()),
                                             packings=int(((spans >= lo) & (spans <= hi)).sum()),
                                             mean_hits=float(allp[(spans >= lo) & (spans <= hi), 4].mean()))
                                        for lo, hi in zip(q[:-1], q[1:])]
            rho = stats.spearmanr(allp[:, 3], allp[:, 4])
            freq["spearman_hits_vs_span"] = dict(rho=float(rho.correlation), p=float(rho.pvalue))
            rho = stats.spearmanr(allp[:, 1], allp[:, 4])
            freq["spearman_hits_vs_phi"] = dict(rho=float(rho.correlation), p=float(rho.pvalue))
        out[c.label] = dict(
            gammas=len(rows), seeds_per_gamma=int(np.median([r["seeds"] for r in rows])),
            share_hit_median=float(np.median(hit_n / ex_n)), share_hit_min=float(np.min(hit_n / ex_n)),
            exact_total=int(ex_n.sum()), hit_total=int(hit_n.sum()),
            chao1_over_exact_median=float(np.median(ch / ex_n)),
            chao1_over_exact_range=[float(np.min(ch / ex_n)), float(np.max(ch / ex_n))],
            good_turing_median=float(np.median(gt)),
            exact_share_hit_vs_good_turing_median_diff=float(np.median(hit_n / ex_n - gt)),
            never_hit=dict(packings=int(len(never)),
                           span_median=float(np.median(never[:, 3])) if len(never) else 0.0,
                           span_median_hit=float(np.median(hit[:, 3])) if len(hit) else 0.0,
                           phi_median=float(np.median(never[:, 1])) if len(never) else 0.0,
                           phi_median_hit=float(np.median(hit[:, 1])) if len(hit) else 0.0,
                           slope_positive_share=float(np.mean(never[:, 2] > 0)) if len(never) else 0.0,
                           slope_positive_share_hit=float(np.mean(hit[:, 2] > 0)) if len(hit) else 0.0),
            frequency=freq)
    return out


def figure_density(ex, n, counts):
    """The paper's Fig. 2c from the exact set: packings per (phi, gamma) cell."""
    phi_edges = np.arange(0.45, 0.95 + 1e-9, PHI_BIN)
    img = np.array([np.histogram(ex.phis(k), phi_edges)[0] for k in range(0, GRID, 5)]).T
    rows = np.where(img.sum(axis=1) > 0)[0]
    lo, hi = rows.min(), rows.max() + 1
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 6.5), height_ratios=[3, 1], sharex=True)
    m = a.imshow(img[lo:hi], origin="lower", aspect="auto", cmap="magma",
                 extent=[0, 1, phi_edges[lo], phi_edges[hi]])
    fig.colorbar(m, ax=a, label=f"packings per cell (phi bin {PHI_BIN}, gamma bin 0.005)")
    a.set_ylabel("phi")
    a.set_title(f"N = {n}: every isostatic jammed packing (the closed graphs' union)")
    b.plot(np.arange(GRID) / GRID, counts, lw=0.8)
    b.set_xlabel("gamma")
    b.set_ylabel("packings")
    fig.tight_layout()
    fig.savefig(f"{OUT}/density_n{n}.png", dpi=130)
    plt.close(fig)


def counts_vs_n(summary):
    """Distinct packings seeded at gamma = 0 and 0.123 (catalogues counts-n<N>.sqlite), with
    Chao1 and Good-Turing coverage; exact where the union exists; the growth rate of ln count."""
    rows = []
    for n in (6, 8, 10, 12, 14):
        p = f"{CAT}/counts-n{n}.sqlite"
        if not os.path.exists(p):
            continue
        con = connect(p)
        for g in (0.0, GENERIC_K / GRID):
            hc = [h for (h,) in con.execute(
                "SELECT COUNT(*) FROM hits JOIN packings USING (packing_id) WHERE hits.gamma = ? "
                "AND hyperstatic = 0 GROUP BY packing_id", (g,))]
            nh = con.execute("SELECT COUNT(*) FROM packings WHERE gamma = ? AND hyperstatic = 1", (g,)).fetchone()[0]
            seeds = con.execute("SELECT COUNT(*) FROM hits WHERE gamma = ?", (g,)).fetchone()[0]
            ex = summary["N"].get(n, {}).get("count_per_gamma", {})
            exact = ex.get("at_0" if g == 0 else "at_generic")
            outside = None  # seeded packings the exact set lacks (it is then a lower bound)
            if n in EXACT:
                a = np.sort(np.array([x for (x,) in con.execute(
                    "SELECT phi FROM packings WHERE gamma = ? AND hyperstatic = 0", (g,))]))
                outside = int(len(a) - match_sorted(a, EXACT[n].phis(round(g * GRID))))
            rows.append(dict(N=n, gamma=g, seeds=seeds, distinct=len(hc), chao1=float(chao1(hc)),
                             good_turing=float(good_turing(hc)), hyperstatic=nh, exact=exact,
                             seeded_not_in_exact=outside))
        con.close()
    fits = {}
    for g in (0.0, GENERIC_K / GRID):
        r = [x for x in rows if x["gamma"] == g]
        if len(r) >= 3:
            ns = np.array([x["N"] for x in r])
            for what in ("distinct", "chao1"):
                y = np.log([x[what] for x in r])
                fit = stats.linregress(ns, y)
                fits[f"{g:g}/{what}"] = dict(rate=float(fit.slope), rate_err=float(fit.stderr))
    summary["counts_vs_N"] = dict(rows=rows, ln_count_fits=fits)
    with open(f"{OUT}/counts_vs_n.csv", "w") as f:
        f.write("N,gamma,seeds,distinct_isostatic,chao1,good_turing,hyperstatic_distinct,exact_isostatic\n")
        for x in rows:
            f.write(f"{x['N']},{x['gamma']:g},{x['seeds']},{x['distinct']},{x['chao1']:.1f},"
                    f"{x['good_turing']:.5f},{x['hyperstatic']},{'' if x['exact'] is None else x['exact']}\n")


def fmt(x, d=3):
    return "" if x is None else (f"{x:.{d}g}" if isinstance(x, float) else str(x))


def write_readme(S):
    L = ["# Exact densities of jammed states (issue 16)\n",
         "Generated by `scripts/exact_counts.sh` (its stages and their times below; the tables by",
         "`scripts/exact_density.py` from the catalogues the stages made). The **exact set** of an N is",
         "the union of every closure of that N (`jamfam explore`: closed under the vertices and the",
         "mirror): `fine` = protocol 1 on gamma = 0, 0.005, ..., 0.995 (2000 seeds each), `grid-a` /",
         "`grid-b` = 0, 0.02, ..., 0.98 / 0.01, 0.03, ..., 0.99 (2000 seeds, scripts/graph_completeness.sh),",
         "`deep` = N = 8 on the 0.02 grid with seeds 2000 ... 11999, `main` = the main job's (0.02 grid,",
         "6000 seeds, N = 6). Packings at a gamma are read off the",
         "families every 0.001 in gamma; a packing two overlapping families carry is counted once.",
         "Hyperstatic packings lie on no traced family (hyperstatic curves are not traced) and are",
         "listed apart: the seeded ones.\n",
         "## 1. The exact sets and how complete they are\n",
         "| N | closure | families | missed of the union | of those, on no seeded gamma of it | span of the missed: median (max) |",
         "| --- | --- | --- | --- | --- | --- |"]
    for n, d in S["N"].items():
        L.append(f"| {n} | **union** | **{d['families']}** | | | |")
        for lab, c in d["closures"].items():
            L.append(f"| {n} | {lab} ({c['seeded_gammas']} gammas x {c['seeds_per_gamma']} seeds) | {c['families']} | "
                     f"{c['missed']} | {c['missed_between_seeded_gammas']} | {fmt(c['missed_span_median'])} "
                     f"({fmt(c['missed_span_max'])}) |")
    L += ["", "| N | isostatic packings per gamma: min / median / max | at gamma = 0 | at 0.123 (no seed there) "
          "| mirror check: packings at g with no partner at -g | seeded packings not in the exact set "
          "| packings carried by two families (counted once) |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for n, d in S["N"].items():
        c = d["count_per_gamma"]
        L.append(f"| {n} | {c['min']} / {fmt(c['median'])} / {c['max']} | {c['at_0']} | {c['at_generic']} | "
                 f"{d['mirror_unmatched_packings']} (of {sum_counts(n)}) | {d['seeded_packings_not_in_exact_set']} | "
                 f"{d['packings_on_two_families']} |")
    L += ["", "Period: a family is a curve of gamma modulo 1 (its canonical frame), so the counts are",
          "1-periodic by construction; the mirror check compares each gamma k/1000 with 1 - k/1000.",
          "Tables: `counts.csv` (per gamma: isostatic count, the mirror gamma's count, unmatched, hyperstatic",
          "seeded there), `density.csv` (per gamma and phi bin of 0.005: F(phi, gamma)). Figures:",
          "`density_n6.png`, `density_n8.png` (the paper's Fig. 2c, exact).\n",
          "## 2. Is F(phi, gamma) independent of gamma?\n",
          "The chi-square homogeneity test of results/enumerate (phi bins of equal pooled count, >= 5",
          "expected per cell) on the exact counts at the main job's 50 gammas, on its half [0, 0.5]",
          "(the other half is the mirror), and on the seeded distinct packings; TV = mean total-variation",
          "distance of F(phi | gamma) from the pooled F(phi), against its value for samples of the same sizes",
          "drawn from the pooled F (null, median of 200).\n",
          "| N | set | gammas | packings | chi2 / dof | p | TV | TV null |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for n, d in S["N"].items():
        for lab, h in d["homogeneity"].items():
            L.append(f"| {n} | {lab} | {h['gammas']} | {h['packings']} | {h['chi2']:.0f} / {h['dof']} | {fmt(h['p'])} "
                     f"| {h['tv']:.3f} | {h['tv_null']:.3f} |")
    for n, h in S.get("seeded_homogeneity", {}).items():
        L.append(f"| {n} | seeded (results/catalogues/n{n}, density study) | {h['gammas']} | {h['packings']} | "
                 f"{h['chi2']:.0f} / {h['dof']} | {fmt(h['p'])} | {h['tv']:.3f} | {h['tv_null']:.3f} |")
    L += ["", "Against N: the Kolmogorov-Smirnov distance D between phi of the distinct isostatic packings",
          "at gamma = 0 and at a generic gamma, and the median D of two samples of those sizes from one",
          "distribution (0.8276 sqrt((n0 + n1) / (n0 n1))).\n",
          "| N | set | gammas | packings | D | p | D null |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in S.get("distance_vs_N", []):
        L.append(f"| {r['N']} | {r['source']} | {r['gammas']} | {r['n0']} + {r['n1']} | {r['D']:.3f} | {fmt(r['p'])} "
                 f"| {r['D_null_median']:.3f} |")
    L += ["", "## 3. Basins against the truth\n",
          "At each of the 50 gammas 0, 0.02, ..., 0.98: the share of the exact set protocol 1 hit, the",
          "estimators against the exact count, and what the never-hit packings look like (span = the length",
          "in gamma of the family through it).\n",
          "| N | seeding | share hit: median (min) | Chao1 / exact: median (range) | Good-Turing coverage (median) "
          "| never hit | their span / phi (median) | hit: span / phi (median) | share of slope > 0: never hit / hit "
          "| Spearman(hits, span) | Spearman(hits, phi) |", "| --- |" * 1 + " --- |" * 10]
    for n, d in S["N"].items():
        seen = set()
        for lab, b in d["basins"].items():
            sig = (b["exact_total"], b["hit_total"])
            if sig in seen:
                continue  # grid-a and fine share the seeds at these gammas
            seen.add(sig)
            nh, fq = b["never_hit"], b["frequency"]
            L.append(f"| {n} | {lab} ({b['seeds_per_gamma']} seeds) | {b['share_hit_median']:.3f} ({b['share_hit_min']:.3f}) | "
                     f"{b['chao1_over_exact_median']:.3f} ({b['chao1_over_exact_range'][0]:.2f}-{b['chao1_over_exact_range'][1]:.2f}) | "
                     f"{b['good_turing_median']:.4f} | {nh['packings']} of {b['exact_total']} | {nh['span_median']:.3f} / {nh['phi_median']:.3f} | "
                     f"{nh['span_median_hit']:.3f} / {nh['phi_median_hit']:.3f} | {nh['slope_positive_share']:.2f} / "
                     f"{nh['slope_positive_share_hit']:.2f} | {fq['spearman_hits_vs_span']['rho']:.2f} | "
                     f"{fq['spearman_hits_vs_phi']['rho']:.2f} |")
    L += ["", "Good-Turing coverage estimates the basin weight of the packings seen (the chance the next seed",
          "lands on a known one), not their share of the set: the two differ by the unseen packings' small",
          "basins. Per gamma: `basins-n<N>-<seeding>.csv`.\n"]
    if "counts_vs_N" in S:
        L += ["## 4. Counts against N\n",
              "Protocol 1 at gamma = 0 and 0.123, 20000 seeds each (`counts-n<N>.sqlite`); exact from section 1.\n",
              "| N | gamma | seeds | distinct isostatic | Chao1 | Good-Turing coverage | exact isostatic "
              "| seeded, not in the exact set | hyperstatic (seeded, distinct) |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for x in S["counts_vs_N"]["rows"]:
            L.append(f"| {x['N']} | {x['gamma']:g} | {x['seeds']} | {x['distinct']} | {x['chao1']:.0f} | {x['good_turing']:.4f} | "
                     f"{fmt(x['exact'])} | {fmt(x['seeded_not_in_exact'])} | {x['hyperstatic']} |")
        L += ["", "Fitted growth, ln(count) = c + r N:\n"]
        for k, v in S["counts_vs_N"]["ln_count_fits"].items():
            L.append(f"- gamma = {k.split('/')[0]}, {k.split('/')[1]}: r = {v['rate']:.3f} +- {v['rate_err']:.3f}")
        L.append("")
    if "basin_weight_n6" in S:
        b = S["basin_weight_n6"]
        L += ["## 5. P1 = F x S at N = 6\n",
              "With F exact, S(phi, gamma) = P1 / F is the mean basin weight of a packing (the share of seeds",
              "per packing). If S depends on phi alone, the hits in a (phi, gamma) cell are seeds x F(phi, gamma)",
              "x S(phi): a chi-square of the main job's hits (6000 seeds at each of 50 gammas) against that, per",
              f"phi bin of 0.02 (cells with < 5 expected pooled). Over all: chi2 / dof = {b['chi2']:.0f} / {b['dof']}, "
              f"p = {b['p']:.2g}.\n",
              "| phi | packings (all gammas) | hits | S(phi) (share of seeds per packing) | chi2 / dof | p |",
              "| --- | --- | --- | --- | --- | --- |"]
        for r in b["per_bin"]:
            L.append(f"| {r['phi_lo']:.2f}-{r['phi_hi']:.2f} | {r['packings']} | {r['hits']} | {r['S']:.3g} | "
                     f"{r['chi2']:.0f} / {r['dof']} | {r['p']:.2g} |")
        L += ["", "The cells furthest from S(phi) alone (z = (hits - expected) / sqrt(expected)):\n",
              "| z | gamma | phi bin | packings | hits | expected |", "| --- | --- | --- | --- | --- | --- |"]
        for w in b["worst_cells"]:
            L.append(f"| {w['z']:.1f} | {w['gamma']:.2f} | {w['phi_lo']:.2f} | {w['packings']} | {w['hits']} | {w['expected']:.0f} |")
        L += ["", "Per cell: `basin_weight_n6.csv`. The paper's F S l is the hazard h1 = -d ln M1 / d phi =",
              "P1 / (1 - C1) of protocol 1 at each gamma, so its gamma dependence is P1's: rejected at N = 6",
              f"(the main job's hits per phi bin of 0.02 across its 50 gammas: chi2 / dof = {b['p1_homogeneity']['chi2']:.0f} / "
              f"{b['p1_homogeneity']['dof']}, p = {b['p1_homogeneity']['p']:.2g}). Splitting S from l",
              "(the distance protocol 1 travels per unit phi) needs l at each gamma; results/theory measures l1",
              "in protocol 2's compression pass, at gamma = 0 and N >= 32 only, so that split is left open.\n"]
    if "seeding_check_n6" in S:
        L += ["## 6. The N = 6 exact count reproduced by seeding\n",
              "The exact set without this check's own seeds, against protocol 1 with 100000 seeds at gamma = 0",
              "and 0.1 (`sat-n6.sqlite`, then explored: it joins the final set, section 1).\n",
              "| gamma | seeds | exact set before | found by seeding | first seed that completed it | distinct after 100 / 1000 / 10000 / 100000 seeds "
              "| found by seeding, not in the set (phi, family span, ends) | final set |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for g, x in S["seeding_check_n6"].items():
            c = x["distinct_by_seeds"]
            nf = "; ".join(f"{m['phi']:.4f}, {m['span']:.4f}, {m['ends']}" for m in x["beyond_the_set"]) or "none"
            L.append(f"| {g} | {x['seeds']} | {x['exact']} | {x['found']} of them (+{x['seeded_not_exact']}) | "
                     f"{fmt(x['seeds_to_find_all'])} | {c.get(100, '')} / {c.get(1000, '')} / {c.get(10000, '')} / {c.get(100000, '')} "
                     f"| {nf} | {x['exact_with_its_closure']} |")
        L.append("")
    if os.path.exists(f"{OUT}/timing.txt"):
        L += ["## Stage times (2 cores)\n", "```"] + open(f"{OUT}/timing.txt").read().strip().splitlines() + ["```", ""]
    with open(f"{OUT}/README.md", "w") as f:
        f.write("\n".join(L))


def sum_counts(n):
    return sum(len(EXACT[n].crossings(k)) for k in range(GRID))


def basin_weight(summary):
    """P1 = F x S (issue 16, item 3). With F exact, the mean basin weight per packing in a phi bin
    at a gamma is S(phi, gamma) = P1(phi, gamma) / F(phi, gamma), P1 the share of protocol 1's
    seeds there. The paper's reading (S a function of phi alone) predicts hits(phi, gamma) =
    seeds(gamma) F(phi, gamma) S(phi), with S(phi) = sum_gamma hits / sum_gamma seeds F; a
    Pearson chi-square of the observed hits against that, per phi bin and over all, tests it (the
    hits are counts of seeds; cells with expectation < 5 are pooled into their phi bin's rest).
    N = 6, the main job's seeds (6000 at each of 50 gammas) on the exact set."""
    if 6 not in EXACT or not os.path.exists(f"{CAT}/n6.sqlite"):
        return
    ex = EXACT[6]
    con = connect(f"{CAT}/n6.sqlite")
    edges = np.arange(0.50, 0.90 + 1e-9, 0.02)
    nb = len(edges) - 1
    F = np.zeros((len(SEEDED_K), nb))
    H = np.zeros((len(SEEDED_K), nb))
    seeds = np.zeros(len(SEEDED_K))
    for i, k in enumerate(SEEDED_K):
        g = k / GRID
        F[i] = np.histogram(ex.phis(k), edges)[0]
        rows = con.execute("SELECT phi, COUNT(*) FROM hits JOIN packings USING (packing_id) WHERE hits.gamma = ? "
                           "AND hyperstatic = 0 GROUP BY packing_id", (g,)).fetchall()
        if rows:
            H[i] = np.histogram([r[0] for r in rows], edges, weights=[r[1] for r in rows])[0]
        seeds[i] = con.execute("SELECT COUNT(*) FROM hits WHERE gamma = ?", (g,)).fetchone()[0]
    con.close()
    S_phi = H.sum(axis=0) / np.maximum(1e-300, (seeds[:, None] * F).sum(axis=0))
    E = seeds[:, None] * F * S_phi[None, :]
    per_bin, chi_total, dof_total, worst = [], 0.0, 0, []
    for j in range(nb):
        if F[:, j].sum() == 0:
            continue
        o, e = H[:, j], E[:, j]
        big = e >= 5
        oo = list(o[big]) + ([o[~big].sum()] if (~big).any() else [])
        ee = list(e[big]) + ([e[~big].sum()] if (~big).any() else [])
        oo, ee = np.array(oo), np.array(ee)
        keep = ee > 0
        chi = float(np.sum((oo[keep] - ee[keep])**2 / ee[keep]))
        dof = int(keep.sum()) - 1
        if dof < 1:
            continue
        chi_total += chi
        dof_total += dof
        per_bin.append(dict(phi_lo=float(edges[j]), phi_hi=float(edges[j + 1]), packings=int(F[:, j].sum()),
                            hits=int(H[:, j].sum()), S=float(S_phi[j]), chi2=chi, dof=dof,
                            p=float(stats.chi2.sf(chi, dof))))
        for i in range(len(SEEDED_K)):
            if E[i, j] >= 5:
                worst.append(((H[i, j] - E[i, j]) / math.sqrt(E[i, j]), SEEDED_K[i] / GRID, float(edges[j]),
                              int(F[i, j]), int(H[i, j]), float(E[i, j])))
    worst.sort(key=lambda w: -abs(w[0]))
    # P1 itself across gamma (a contingency table of the hits per phi bin): F S l = h1 = P1 / (1 - C1)
    # is gamma independent only if P1 is.
    used = H.sum(axis=0) > 0
    c_p1, p_p1, dof_p1, _ = stats.chi2_contingency(H[:, used])
    summary["basin_weight_n6"] = dict(
        p1_homogeneity=dict(chi2=float(c_p1), dof=int(dof_p1), p=float(p_p1)),
        chi2=chi_total, dof=dof_total, p=float(stats.chi2.sf(chi_total, dof_total)), per_bin=per_bin,
        worst_cells=[dict(z=w[0], gamma=w[1], phi_lo=w[2], packings=w[3], hits=w[4], expected=w[5])
                     for w in worst[:8]])
    with open(f"{OUT}/basin_weight_n6.csv", "w") as f:
        f.write("gamma,phi_lo,phi_hi,exact_packings,hits,seeds,S_cell,S_phi,expected_hits\n")
        for i, k in enumerate(SEEDED_K):
            for j in range(nb):
                if F[i, j]:
                    f.write(f"{k / GRID:.2f},{edges[j]:.2f},{edges[j + 1]:.2f},{int(F[i, j])},{int(H[i, j])},"
                            f"{int(seeds[i])},{H[i, j] / seeds[i] / F[i, j]:.5g},{S_phi[j]:.5g},{E[i, j]:.2f}\n")


def saturation(summary):
    """The N = 6 seeding check: distinct isostatic packings found by the first s seeds at
    gamma = 0 and 0.1 (catalogue sat-n6.sqlite) against the exact count there."""
    p = f"{CAT}/sat-n6.sqlite"
    if not os.path.exists(p) or 6 not in EXACT:
        return
    con = connect(p)
    out = {}
    for g, k in ((0.0, 0), (0.1, 100)):
        rows = con.execute("SELECT phi, first_seed FROM packings WHERE gamma = ? AND hyperstatic = 0", (g,)).fetchall()
        seeds = con.execute("SELECT COUNT(*) FROM hits WHERE gamma = ?", (g,)).fetchone()[0]
        exact = BEFORE_SAT[6].phis(k)
        phis = np.sort(np.array([r[0] for r in rows]))
        first = np.array(sorted(r[1] for r in rows))
        curve = {int(x): int(np.sum(first < x)) for x in (100, 300, 1000, 3000, 6000, 10000, 30000, 100000) if x <= seeds}
        found = match_sorted(exact, phis)
        extra = len(phis) - match_sorted(phis, exact)
        need = int(first.max()) + 1 if found == len(exact) and len(first) else None
        # what seeding found that the set lacked: their families (in the final set, which holds
        # this check's own closure)
        spans = []
        for u, phi, _ in EXACT[6].crossings(k):
            if match_sorted(np.array([phi]), exact) == 0 and match_sorted(np.array([phi]), phis) == 1:
                f = EXACT[6].fam[u]
                spans.append(dict(phi=phi, span=f["span"], ends=f"{f['low']} / {f['high']}"))
        out[f"{g:g}"] = dict(seeds=seeds, exact=len(exact), found=found, seeded_not_exact=extra,
                             seeds_to_find_all=need, distinct_by_seeds=curve, beyond_the_set=spans,
                             exact_with_its_closure=len(EXACT[6].phis(k)))
    con.close()
    summary["seeding_check_n6"] = out


def distance_vs_n(summary):
    """How the gamma dependence of F shrinks with N: the two-sample Kolmogorov-Smirnov
    distance between phi of the distinct isostatic packings at gamma = 0 and at a generic gamma
    (0.123 here; 0.1 for the density-study catalogues of N = 16, 32), exact where known."""
    rows = []
    for n, ex in EXACT.items():
        a, b = ex.phis(0), ex.phis(GENERIC_K)
        t = stats.ks_2samp(a, b)
        rows.append(dict(N=n, source="exact", gammas="0 vs 0.123", n0=len(a), n1=len(b), D=float(t.statistic),
                         p=float(t.pvalue)))
    for n in (6, 8, 10, 12, 14):
        p = f"{CAT}/counts-n{n}.sqlite"
        if os.path.exists(p):
            con = connect(p)
            a, b = [np.array([x for (x,) in con.execute(
                "SELECT phi FROM packings WHERE gamma = ? AND hyperstatic = 0", (g,))]) for g in (0.0, GENERIC_K / GRID)]
            con.close()
            if len(a) == 0 or len(b) == 0:
                continue  # an enumeration still running
            t = stats.ks_2samp(a, b)
            rows.append(dict(N=n, source="seeded", gammas="0 vs 0.123", n0=len(a), n1=len(b), D=float(t.statistic),
                             p=float(t.pvalue)))
    for n in (16, 32):
        p = f"{CAT}/n{n}.sqlite"
        if os.path.exists(p):
            con = connect(p)
            a, b = [np.array([x for (x,) in con.execute("SELECT phi FROM packings WHERE gamma = ?", (g,))])
                    for g in (0.0, 0.1)]
            con.close()
            t = stats.ks_2samp(a, b)
            rows.append(dict(N=n, source="seeded", gammas="0 vs 0.1", n0=len(a), n1=len(b), D=float(t.statistic),
                             p=float(t.pvalue)))
    for r in rows:  # the distance a sample of these sizes shows with no gamma dependence (median)
        r["D_null_median"] = float(0.8276 * math.sqrt((r["n0"] + r["n1"]) / (r["n0"] * r["n1"])))
    summary["distance_vs_N"] = sorted(rows, key=lambda r: (r["N"], r["source"]))
    with open(f"{OUT}/distance_vs_n.csv", "w") as f:
        f.write("N,source,gammas,packings_0,packings_1,ks_D,ks_p,D_null_median\n")
        for r in summary["distance_vs_N"]:
            f.write(f"{r['N']},{r['source']},{r['gammas']},{r['n0']},{r['n1']},{r['D']:.4f},{r['p']:.3g},"
                    f"{r['D_null_median']:.4f}\n")


if __name__ == "__main__":
    main()
