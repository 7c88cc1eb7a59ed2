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

import jamfam

PHI_TOL = 1e-12  # issue 19: "phi_J to 1e-12"


def run(n, gamma, seeds, kw):
    t0 = time.process_time()
    r = jamfam.jam(n, gamma, seeds, threads=1, **kw)
    cpu = time.process_time() - t0
    return {p.provenance["seed"]: (p.network_key, p.phi) for p in r.packings}, dict(r.failures), cpu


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
    same = total = 0
    differ = []
    t_base, t_var = [], []
    for gamma in gammas:
        for b, lo in enumerate(range(0, a.seeds, a.block)):
            seeds = range(lo, min(lo + a.block, a.seeds))
            order = [("base", {}), ("variant", variant)]
            if b % 2:
                order.reverse()
            out = {}
            for name, kw in order:
                out[name] = run(a.n, gamma, seeds, kw)
            t_base.append(out["base"][2] / len(seeds))
            t_var.append(out["variant"][2] / len(seeds))
            pa, fa, _ = out["base"]
            pb, fb, _ = out["variant"]
            for s in seeds:
                total += 1
                if s in pa and s in pb and pa[s][0] == pb[s][0] and abs(pa[s][1] - pb[s][1]) <= PHI_TOL:
                    same += 1
                elif s in fa and s in fb:
                    same += 1  # both fail: the same outcome
                else:
                    da = pa.get(s, ("failed: " + fa.get(s, "?"), float("nan")))
                    db = pb.get(s, ("failed: " + fb.get(s, "?"), float("nan")))
                    differ.append((gamma, s, da[1], db[1], da[0] == db[0]))
    mb, mv = statistics.median(t_base), statistics.median(t_var)
    pct = 100.0 * same / total
    print(f"N = {a.n}, gammas {gammas} x {a.seeds} seeds: same packing {same}/{total} ({pct:.2f}%); "
          f"CPU per seed (median over blocks of {a.block}) {1e3 * mb:.3f} ms -> {1e3 * mv:.3f} ms = {mb / mv:.2f}x; "
          f"variant {json.dumps(variant)}")
    for gamma, s, phi_a, phi_b, same_key in differ:
        print(f"  differs: gamma {gamma} seed {s}: phi_J {phi_a:.15f} -> {phi_b:.15f}"
              f"{' (same key)' if same_key else ''}")
    return 0 if pct >= a.need else 1


if __name__ == "__main__":
    sys.exit(main())
