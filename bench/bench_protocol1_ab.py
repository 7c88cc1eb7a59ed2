#!/usr/bin/python3
"""Protocol 1 with changed params against today's defaults (issue 19): the same seeds at N and
the gammas, one thread; how many land on the same packing (same network key, phi_J within 1e-12,
issue 19's criterion), the seeds that differ, and CPU seconds per seed (the blocks alternate which
runs first; medians over blocks of the per-block totals).

    PYTHONPATH=build/python /usr/bin/python3 bench/bench_protocol1_ab.py --n 6 --seeds 1000 \\
        --variant '{"fire": {"energy_floor": 1e-18}}'

--variant is a JSON object of Protocol1Params fields, as jamfam.jam takes them (docs/python.md).
Exit 1 if fewer than --need (default 99.5) percent of the seeds land on the same packing.
"""
import argparse
import json
import statistics
import sys
import time

PHI_TOL = 1e-12  # issue 19: "phi_J to 1e-12"


def run(n, gamma, seeds, kw):
    import jamfam  # here: bench_protocol1_builds.py uses compare() without the Python package

    t0 = time.process_time()
    r = jamfam.jam(n, gamma, seeds, threads=1, **kw)
    cpu = time.process_time() - t0
    return {p.provenance["seed"]: (p.network_key, p.phi) for p in r.packings}, dict(r.failures), cpu


def compare(n, gammas, n_seeds, block, run_a, run_b):
    """Seeds 0 ... n_seeds-1 at each gamma through run_a and run_b (each: (gamma, seeds) ->
    ({seed: (key, phi)}, {seed: failure}, CPU s)), in blocks that alternate which runs first.
    Returns (same, total, differ, median CPU per seed of a, of b); differ lists
    (gamma, seed, (key, phi) of a, of b), ("failed: ...", nan) for a failure."""
    same = total = 0
    differ = []
    t_a, t_b = [], []
    for gamma in gammas:
        for b, lo in enumerate(range(0, n_seeds, block)):
            seeds = range(lo, min(lo + block, n_seeds))
            order = [("a", run_a), ("b", run_b)]
            if b % 2:
                order.reverse()
            out = {name: fn(gamma, seeds) for name, fn in order}
            t_a.append(out["a"][2] / len(seeds))
            t_b.append(out["b"][2] / len(seeds))
            pa, fa, _ = out["a"]
            pb, fb, _ = out["b"]
            for s in seeds:
                total += 1
                if s in pa and s in pb and pa[s][0] == pb[s][0] and abs(pa[s][1] - pb[s][1]) <= PHI_TOL:
                    same += 1
                elif s in fa and s in fb:
                    same += 1  # both fail: the same outcome
                else:
                    da = pa.get(s, ("failed: " + fa.get(s, "?"), float("nan")))
                    db = pb.get(s, ("failed: " + fb.get(s, "?"), float("nan")))
                    differ.append((gamma, s, da, db))
    return same, total, differ, statistics.median(t_a), statistics.median(t_b)


def report(n, gammas, n_seeds, block, result, suffix=""):
    """Print compare()'s result; the percentage of seeds on the same packing."""
    same, total, differ, ma, mb = result
    pct = 100.0 * same / total
    print(f"N = {n}, gammas {gammas} x {n_seeds} seeds: same packing {same}/{total} ({pct:.2f}%); "
          f"CPU per seed (median over blocks of {block}) {1e3 * ma:.3f} ms -> {1e3 * mb:.3f} ms = {ma / mb:.2f}x"
          f"{suffix}")
    for gamma, s, da, db in differ:
        print(f"  differs: gamma {gamma} seed {s}: phi_J {da[1]:.15f} -> {db[1]:.15f}"
              f"{' (same key)' if da[0] == db[0] else ''}")
    return pct


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, required=True)
    ap.add_argument("--seeds", type=int, default=1000, help="seeds 0 ... S-1 at each gamma")
    ap.add_argument("--gammas", default="0,0.1,0.25")
    ap.add_argument("--block", type=int, default=100, help="seeds per timed block")
    ap.add_argument("--variant", required=True, help="JSON object of Protocol1Params fields")
    ap.add_argument("--need", type=float, default=99.5)
    a = ap.parse_args()
    variant = json.loads(a.variant)
    gammas = [float(g) for g in a.gammas.split(",")]
    result = compare(a.n, gammas, a.seeds, a.block, lambda g, seeds: run(a.n, g, seeds, {}),
                     lambda g, seeds: run(a.n, g, seeds, variant))
    pct = report(a.n, gammas, a.seeds, a.block, result, f"; variant {json.dumps(variant)}")
    return 0 if pct >= a.need else 1


if __name__ == "__main__":
    sys.exit(main())
