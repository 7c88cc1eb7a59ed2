#!/usr/bin/python3
"""Are two catalogues' hit frequencies the same distribution? (issue 19: a changed protocol 1
must give statistically indistinguishable basin statistics.)

At each gamma both catalogues hold, the outcomes of the seeds (each distinct packing, by network
key and phi_J to 1e-8, and "failed") form a 2 x K table; outcomes with fewer than --pool seeds in
the two together are pooled into one class, and the chi-square statistic of homogeneity is
summed over the gammas. A seed's outcomes at different gammas are not independent (its random
start is the same at every gamma), so the sum is not referred to chi2(sum of dof): its p-value
is from a permutation test that deals whole seeds (all their gammas together) at random between
A and B, --perm times. The summed chi2's asymptotic p (right only if the gammas were
independent) and the per-gamma p-values are printed for information.

    /usr/bin/python3 bench/compare_hits.py A.sqlite B.sqlite [--pool 10] [--perm 999]
        [--a-seeds 0:3000 --b-seeds 3000:6000]

--a-seeds / --b-seeds take part of a catalogue's seeds: two halves of one catalogue are the
null case. The seeds of A and B must be disjoint (the same seed in both is a paired sample, not
two independent ones); the permutation test needs each seed run at every common gamma.
Exit 0 indistinguishable, 1 distinguishable at --alpha (0.01), 2 bad input.
"""
import argparse
import sqlite3
import sys
import urllib.parse
from collections import Counter, defaultdict

import numpy as np
from scipy.stats import chi2 as chi2_dist


def die(msg):
    print(f"compare_hits: {msg}", file=sys.stderr)
    sys.exit(2)


def outcomes(path, seeds):
    """{seed: {gamma: outcome}} of a catalogue (read only), seeds in [lo, hi)."""
    try:
        con = sqlite3.connect(f"file:{urllib.parse.quote(path)}?mode=ro", uri=True)
        q = ("SELECT h.gamma, h.seed, p.network_key, p.phi FROM hits h JOIN packings p "
             "ON p.packing_id = h.packing_id WHERE h.seed >= ? AND h.seed < ?")
        rows = con.execute(q, seeds).fetchall()
        fails = con.execute("SELECT gamma, seed FROM failures WHERE seed >= ? AND seed < ?", seeds).fetchall()
        con.close()
    except sqlite3.Error as e:
        die(f"'{path}' is not a jamfam catalogue ({e})")
    out = defaultdict(dict)
    for g, s, key, phi in rows:
        out[s][round(g, 12)] = (key, round(phi, 8))
    for g, s in fails:
        out[s][round(g, 12)] = "failed"
    return out


class Table:
    """The outcomes of every seed of A and B as class codes per gamma, with the pooling fixed
    (an outcome's total over A and B does not change when seeds are dealt anew)."""

    def __init__(self, A, B, gammas, pool):
        self.seeds = list(A) + list(B)
        self.na = len(A)
        self.codes = np.full((len(self.seeds), len(gammas)), -1, dtype=np.int64)
        self.k = []
        for c, g in enumerate(gammas):
            col = [(A if i < self.na else B)[s].get(g) for i, s in enumerate(self.seeds)]
            total = Counter(o for o in col if o is not None)
            big = sorted((o for o, n in total.items() if n >= pool), key=str)
            code = {o: i for i, o in enumerate(big)}
            rare = len(big)
            has_rare = any(n < pool for n in total.values())
            for i, o in enumerate(col):
                if o is not None:
                    self.codes[i, c] = code.get(o, rare)
            self.k.append(len(big) + (1 if has_rare else 0))

    def chi2(self, in_a):
        """Per-gamma chi2 and dof with the seeds where in_a is true dealt to A."""
        out = []
        for c, k in enumerate(self.k):
            col = self.codes[:, c]
            ok = col >= 0
            ca = np.bincount(col[ok & in_a], minlength=k).astype(float)
            cb = np.bincount(col[ok & ~in_a], minlength=k).astype(float)
            na, nb = ca.sum(), cb.sum()
            if na == 0 or nb == 0 or k < 2:
                out.append((0.0, 0))
                continue
            t = ca + cb
            ea, eb = na * t / (na + nb), nb * t / (na + nb)
            out.append((float(((ca - ea) ** 2 / ea).sum() + ((cb - eb) ** 2 / eb).sum()), k - 1))
        return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--pool", type=int, default=10, help="outcomes with fewer seeds (both together) are pooled")
    ap.add_argument("--perm", type=int, default=999, help="permutations of whole seeds for the p-value")
    ap.add_argument("--alpha", type=float, default=0.01)
    ap.add_argument("--a-seeds", default="0:9223372036854775807", help="seed range lo:hi of A")
    ap.add_argument("--b-seeds", default="0:9223372036854775807", help="seed range lo:hi of B")
    ap.add_argument("-q", "--quiet", action="store_true", help="the total only")
    a = ap.parse_args()
    if a.pool < 1:
        die("--pool must be >= 1")
    if a.perm < 99:
        die("--perm must be >= 99")
    if not 0 < a.alpha < 1:
        die("--alpha must be in (0, 1)")

    def seed_range(text, name):
        try:
            lo, hi = (int(v) for v in text.split(":"))
        except ValueError:
            die(f"{name} must be lo:hi, got '{text}'")
        if not 0 <= lo < hi <= 2**63 - 1:
            die(f"{name} must have 0 <= lo < hi < 2^63, got '{text}'")
        return lo, hi

    A = outcomes(a.a, seed_range(a.a_seeds, "--a-seeds"))
    B = outcomes(a.b, seed_range(a.b_seeds, "--b-seeds"))
    if set(A) & set(B):
        die(f"A and B share {len(set(A) & set(B))} seeds: give disjoint --a-seeds / --b-seeds")
    ga = {g for o in A.values() for g in o}
    gb = {g for o in B.values() for g in o}
    gammas = sorted(ga & gb)
    if not gammas:
        die(f"'{a.a}' and '{a.b}' have no gamma in common")
    if ga ^ gb:
        print(f"gammas in one catalogue only, left out: {sorted(ga ^ gb)}")
    tab = Table(A, B, gammas, a.pool)
    in_a = np.arange(len(tab.seeds)) < tab.na
    per = tab.chi2(in_a)
    tot = sum(c for c, _ in per)
    dof = sum(d for _, d in per)
    low = 0
    for g, (c, d) in zip(gammas, per):
        p = chi2_dist.sf(c, d) if d > 0 else 1.0
        low += p < 0.01
        if not a.quiet:
            ca = Counter(A[s].get(g) for s in A)
            cb = Counter(B[s].get(g) for s in B)
            ca.pop(None, None), cb.pop(None, None)
            print(f"gamma {g:.4f}: seeds {sum(ca.values())} / {sum(cb.values())}, outcomes {len(ca)} / {len(cb)} "
                  f"({sum(1 for k in ca if k not in cb)} / {sum(1 for k in cb if k not in ca)} in one only), "
                  f"chi2 {c:.1f} on {d} dof, p = {p:.3g}")
    rng = np.random.default_rng(0)  # fixed: the same p for the same catalogues
    ge = 0
    for _ in range(a.perm):
        ge += sum(c for c, _ in tab.chi2(rng.permutation(in_a))) >= tot
    p_perm = (1 + ge) / (1 + a.perm)
    p_ind = chi2_dist.sf(tot, dof) if dof > 0 else 1.0
    verdict = "distinguishable" if p_perm < a.alpha else "indistinguishable"
    print(f"{len(gammas)} gammas, {tab.na} / {len(tab.seeds) - tab.na} seeds: chi2 {tot:.1f} on {dof} dof; "
          f"permutation p = {p_perm:.3g} ({a.perm} deals of whole seeds; chi2({dof}) would say {p_ind:.3g}); "
          f"{low} gammas with p < 0.01; {verdict} at alpha = {a.alpha}")
    return 1 if p_perm < a.alpha else 0


if __name__ == "__main__":
    sys.exit(main())
