#!/usr/bin/python3
"""Are two catalogues' hit frequencies the same distribution? (issue 19: a changed protocol 1
must give statistically indistinguishable basin statistics.) At each gamma both catalogues hold,
the outcomes of the seeds (each distinct packing, by network key and phi_J to 1e-8, and
"failed") form a 2 x K table; outcomes with fewer than --pool seeds in the two together are
pooled into one class (so that every expected count is about --pool / 2 or more), and the
chi-square test of homogeneity is made per gamma and summed over the gammas (independent seeds:
the chi-squares and degrees of freedom add).

    /usr/bin/python3 bench/compare_hits.py A.sqlite B.sqlite [--pool 10] [--a-seeds 0:3000 --b-seeds 3000:6000]

(--a-seeds / --b-seeds take part of a catalogue's seeds: two halves of one catalogue are the
null case, indistinguishable by construction; seeds shared by A and B make the samples dependent.)

Prints per-gamma chi2 / dof / p, the total, and how many gammas have p < 0.01 (about 1% of them
by chance when the distributions are the same). Exit 1 if the total's p < --alpha (0.01).
"""
import argparse
import sqlite3
import sys
from collections import Counter, defaultdict

from scipy.stats import chi2 as chi2_dist


def outcomes(path, seeds):
    """{gamma: Counter(outcome -> seeds)} of a catalogue (read only), seeds in [lo, hi)."""
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        con.execute("SELECT count(*) FROM hits").fetchone()
    except sqlite3.Error as e:
        sys.exit(f"compare_hits: '{path}' is not a jamfam catalogue ({e})")
    out = defaultdict(Counter)
    q = ("SELECT h.gamma, p.network_key, p.phi, count(*) FROM hits h JOIN packings p "
         "ON p.packing_id = h.packing_id WHERE h.seed >= ? AND h.seed < ? GROUP BY h.gamma, h.packing_id")
    for g, key, phi, n in con.execute(q, seeds):
        out[round(g, 12)][(key, round(phi, 8))] += n
    for g, n in con.execute("SELECT gamma, count(*) FROM failures WHERE seed >= ? AND seed < ? GROUP BY gamma",
                            seeds):
        out[round(g, 12)]["failed"] += n
    con.close()
    return out


def homogeneity(a, b, pool):
    """chi2, dof of the 2 x K table of Counters a, b with rare outcomes pooled."""
    keys = set(a) | set(b)
    rows = [[], []]
    rare = [0, 0]
    for k in keys:
        if a[k] + b[k] < pool:
            rare[0] += a[k]
            rare[1] += b[k]
        else:
            rows[0].append(a[k])
            rows[1].append(b[k])
    if sum(rare):
        rows[0].append(rare[0])
        rows[1].append(rare[1])
    na, nb = sum(rows[0]), sum(rows[1])
    n = na + nb
    chi2 = 0.0
    for oa, ob in zip(rows[0], rows[1]):
        t = oa + ob
        for o, nr in ((oa, na), (ob, nb)):
            e = nr * t / n
            chi2 += (o - e) ** 2 / e
    return chi2, len(rows[0]) - 1


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--pool", type=int, default=10, help="outcomes with fewer seeds (both together) are pooled")
    ap.add_argument("--alpha", type=float, default=0.01)
    ap.add_argument("--a-seeds", default="0:9223372036854775807", help="seed range lo:hi of A")
    ap.add_argument("--b-seeds", default="0:9223372036854775807", help="seed range lo:hi of B")
    ap.add_argument("-q", "--quiet", action="store_true", help="the total only")
    a = ap.parse_args()
    if a.pool < 1:
        sys.exit("compare_hits: --pool must be >= 1")
    def seed_range(text, name):
        try:
            lo, hi = (int(v) for v in text.split(":"))
        except ValueError:
            sys.exit(f"compare_hits: {name} must be lo:hi, got '{text}'")
        if not 0 <= lo < hi:
            sys.exit(f"compare_hits: {name} must have 0 <= lo < hi, got '{text}'")
        return lo, hi

    A = outcomes(a.a, seed_range(a.a_seeds, "--a-seeds"))
    B = outcomes(a.b, seed_range(a.b_seeds, "--b-seeds"))
    gammas = sorted(set(A) & set(B))
    if not gammas:
        sys.exit(f"compare_hits: '{a.a}' and '{a.b}' have no gamma in common")
    tot, dof, low = 0.0, 0, 0
    for g in gammas:
        c, d = homogeneity(A[g], B[g], a.pool)
        p = chi2_dist.sf(c, d) if d > 0 else 1.0
        low += p < 0.01
        tot += c
        dof += d
        if not a.quiet:
            only_a = sum(1 for k in A[g] if k not in B[g])
            only_b = sum(1 for k in B[g] if k not in A[g])
            print(f"gamma {g:.4f}: seeds {sum(A[g].values())} / {sum(B[g].values())}, outcomes {len(A[g])} / "
                  f"{len(B[g])} ({only_a} / {only_b} in one only), chi2 {c:.1f} on {d} dof, p = {p:.3g}")
    p = chi2_dist.sf(tot, dof) if dof > 0 else 1.0
    print(f"{len(gammas)} gammas: chi2 {tot:.1f} on {dof} dof, p = {p:.3g}; {low} gammas with p < 0.01; "
          f"{'distinguishable' if p < a.alpha else 'indistinguishable'} at alpha = {a.alpha}")
    return 1 if p < a.alpha else 0


if __name__ == "__main__":
    sys.exit(main())
