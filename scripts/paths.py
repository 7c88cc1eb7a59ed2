#!/usr/bin/python3
"""Statistics and maps of the shear paths of `jamfam paths` (issue 16 item 5).

Reads results/graph/paths/n<N>/paths.csv and summary.json (written by `jamfam paths`, see
scripts/paths.sh), the family points of the catalogue the paths were traced in
(results/catalogues/paths-n<N>.sqlite) and protocol 2 of results/theory/shear.csv, and
writes into results/graph/paths/: stats.csv (one row per N), rates.csv (per phi bin: the
rate per unit strain at which a path unjams, next to protocol 2's jamming rate), summary.json,
README.md, and the figures path_map_n<N>.png, survival.png, steps.png, rates.png.

A path is counted once (its branch 0; a fork's other branches repeat its start). Its strain is
gamma_to of its last step minus its seed's gamma; it is censored when it reached the span.
"""
import csv
import json
import math
import os
import sqlite3
import sys

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
OUT = os.path.join(ROOT, "results", "graph", "paths")
NS = [int(n) for n in os.environ.get("PATH_NS", "16 32").split()]
DEAD = ("unjams", "fold")  # the ends where a path stops before its span


def read_paths(n):
    rows = list(csv.DictReader(open(os.path.join(OUT, f"n{n}", "paths.csv"))))
    for r in rows:
        for k in ("path", "branch", "step", "family_id", "offset"):
            r[k] = int(r[k])
        for k in ("gamma_from", "phi_from", "gamma_to", "phi_to", "vertex_dgamma", "vertex_dphi"):
            r[k] = float(r[k])
    summary = json.load(open(os.path.join(OUT, f"n{n}", "summary.json")))
    return rows, summary


def branches(rows):
    out = {}
    for r in rows:
        out.setdefault((r["path"], r["branch"]), []).append(r)
    return out


def kaplan_meier(strain, event):
    """Survival S(s) of paths against strain (event: the path stopped; else censored)."""
    order = np.argsort(strain)
    s, e = np.asarray(strain)[order], np.asarray(event)[order]
    at_risk, surv, xs, ys = len(s), 1.0, [0.0], [1.0]
    for x, ev in zip(s, e):
        if ev:
            surv *= 1.0 - 1.0 / at_risk
            xs.append(x), ys.append(surv)
        at_risk -= 1
    return np.array(xs), np.array(ys)


def km_median(xs, ys):
    below = np.nonzero(ys <= 0.5)[0]
    return float(xs[below[0]]) if len(below) else float("nan")


def stats_for(n, rows, summary):
    br = branches(rows)
    paths = {p: steps for (p, b), steps in br.items() if b == 0}
    span = summary["params"]["span"]
    strain, event, ends = [], [], {}
    dead_phi = []  # phi where a path stopped
    for steps in paths.values():
        last = steps[-1]
        strain.append(last["gamma_to"] - steps[0]["gamma_from"])
        event.append(last["end"] in DEAD)
        ends[last["end"]] = ends.get(last["end"], 0) + 1
        if last["end"] in DEAD:
            dead_phi.append(last["phi_to"])
    strain, event = np.array(strain), np.array(event)
    total = float(strain.sum())
    n_dead = int(event.sum())
    # Strain between contact changes: the whole families a path runs along between two vertices
    # (interior steps: not the seed's, which starts at the seed, nor the last).
    interior = [s for steps in paths.values() for s in steps[1:-1]]
    lengths = np.array([s["gamma_to"] - s["gamma_from"] for s in interior])
    allsteps = [s for steps in paths.values() for s in steps if s["gamma_to"] > s["gamma_from"]]
    slopes = np.array([(s["phi_to"] - s["phi_from"]) / (s["gamma_to"] - s["gamma_from"]) for s in allsteps])
    weights = np.array([s["gamma_to"] - s["gamma_from"] for s in allsteps])
    drift = np.array([(st[-1]["phi_to"] - st[0]["phi_from"]) / max(st[-1]["gamma_to"] - st[0]["gamma_from"], 1e-300)
                      for st in paths.values() if st[-1]["gamma_to"] - st[0]["gamma_from"] > 1e-3])
    xs, ys = kaplan_meier(strain, event)
    changes = sum(len(st) - 1 for st in paths.values())
    st = {
        "N": n,
        "paths": len(paths),
        "branches": len(br),
        "forked_paths": len({p for (p, b) in br if b > 0}),
        "span": span,
        "ends": ends,
        "reached_span": ends.get("span", 0),
        "unjams": ends.get("unjams", 0),
        "folds": ends.get("fold", 0),
        "total_strain": total,
        "mean_strain": float(strain.mean()),
        "km_median_strain": km_median(xs, ys),
        "stop_rate_per_strain": n_dead / total,
        "unjam_rate_per_strain": ends.get("unjams", 0) / total,
        "fold_rate_per_strain": ends.get("fold", 0) / total,
        "mean_survival_strain_exp": total / n_dead if n_dead else float("inf"),
        "contact_changes": changes,
        "contact_changes_per_strain": changes / total,
        "interior_families": len(lengths),
        "strain_between_changes_mean": float(lengths.mean()) if len(lengths) else float("nan"),
        "strain_between_changes_median": float(np.median(lengths)) if len(lengths) else float("nan"),
        "strain_between_changes_cv": float(lengths.std() / lengths.mean()) if len(lengths) > 1 else float("nan"),
        "slope_mean_strain_weighted": float(np.average(slopes, weights=weights)),
        "slope_abs_mean_strain_weighted": float(np.average(np.abs(slopes), weights=weights)),
        "slope_negative_strain_fraction": float(weights[slopes < 0].sum() / weights.sum()),
        "net_drift_mean": float(drift.mean()) if len(drift) else float("nan"),
        "net_drift_sd": float(drift.std()) if len(drift) > 1 else float("nan"),
        "phi_mean_at_stop": float(np.mean(dead_phi)) if dead_phi else float("nan"),
        "vertex_max_dgamma": summary["vertex_match"]["max_dgamma"],
        "vertex_max_dphi": summary["vertex_match"]["max_dphi"],
        "check": summary["check"]["passed"],
        "checked": summary["check"]["checked"],
        "check_max_dphi": summary["check"]["max_dphi"],
        "families_traced": summary["explore"]["families_from_vertices"],
        "families_on_paths": len({s["family_id"] for st in paths.values() for s in st}),
        "vertices": summary["vertex_match"]["vertices"],
        "vertices_within_1e-12": summary["vertex_match"]["within_1e-12"],
        "next_family_passes_through": summary["vertex_match"]["next_family_passes_through"],
        "explore_s": summary["explore"]["elapsed_s"],
    }
    return st, (xs, ys), paths, lengths


def exposure_rates(paths, bins):
    """Per phi bin: stops (unjams, folds) over the strain paths spent in the bin (each step's
    strain split over the bins its phi crosses, linearly between its ends)."""
    expo = np.zeros(len(bins) - 1)
    stops = np.zeros(len(bins) - 1)
    for steps in paths.values():
        for s in steps:
            dg = s["gamma_to"] - s["gamma_from"]
            if dg <= 0:
                continue
            ph = np.linspace(s["phi_from"], s["phi_to"], 9)
            h, _ = np.histogram(0.5 * (ph[1:] + ph[:-1]), bins)
            expo += h * dg / 8
        last = steps[-1]
        if last["end"] in DEAD:
            k = np.searchsorted(bins, last["phi_to"]) - 1
            if 0 <= k < len(stops):
                stops[k] += 1
    return expo, stops


def path_map(n, paths):
    db = os.path.join(ROOT, "results", "catalogues", f"paths-n{n}.sqlite")
    con = sqlite3.connect(db)
    pts = {}
    for fid, g, p in con.execute("SELECT family_id, gamma, phi FROM family_points ORDER BY family_id, k"):
        pts.setdefault(fid, ([], []))
        pts[fid][0].append(g), pts[fid][1].append(p)
    fig, (ax, az) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [3, 2]})
    lines, marks = [], {"unjams": [], "fold": []}
    for steps in paths.values():
        for s in steps:
            g, p = (np.array(v) for v in pts[s["family_id"]])
            g = g + s["offset"]
            m = (g >= s["gamma_from"] - 1e-12) & (g <= s["gamma_to"] + 1e-12)
            gg = np.concatenate([[s["gamma_from"]], g[m], [s["gamma_to"]]])
            pp = np.concatenate([[s["phi_from"]], p[m], [s["phi_to"]]])
            lines.append(np.column_stack([gg, pp]))
        last = steps[-1]
        if last["end"] in marks:
            marks[last["end"]].append((last["gamma_to"], last["phi_to"]))
    seeds = np.array([(st[0]["gamma_from"], st[0]["phi_from"]) for st in paths.values()])
    for a, lw in ((ax, 0.4), (az, 0.6)):
        a.add_collection(LineCollection(lines, lw=lw, color="C0", alpha=0.5))
        for end, style, color in (("unjams", "x", "C3"), ("fold", "^", "C2")):
            if marks[end]:
                xy = np.array(marks[end])
                a.plot(xy[:, 0], xy[:, 1], style, ms=2, color=color, alpha=0.5, ls="none")
        a.plot(seeds[:, 0], seeds[:, 1], ".", ms=1, color="k", ls="none")
        a.autoscale()
    # Zoom: the paths seeded at gamma = 0.2 (they end within a few hundredths of strain).
    az.set_xlim(0.198, 0.26)
    az.set_ylim(0.80, 0.84)
    az.set_title("zoom: paths seeded at gamma = 0.2")
    az.set_xlabel("gamma")
    ax.plot([], [], "x", color="C3", label="unjams (force-zero end)")
    ax.plot([], [], "^", color="C2", label="fold (no +gamma continuation)")
    ax.plot([], [], ".", color="k", label="seed")
    ax.set_xlabel("gamma (path frame: seed gamma + strain)")
    ax.set_ylabel("phi_J")
    ax.set_title(f"N = {n}: {len(paths)} shear paths across the plane (jamfam paths)")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, f"path_map_n{n}.png"), dpi=130)
    plt.close(fig)


def protocol2():
    path = os.path.join(ROOT, "results", "theory", "shear.csv")
    rows = [r for r in csv.DictReader(open(path))]
    out = {}
    for r in rows:
        out.setdefault(int(r["N"]), []).append((float(r["phi"]), float(r["rate"]), float(r["sigma_rate"]),
                                                float(r["gamma_j"]), int(r["events"])))
    return out


def save(fig, ax, xlabel, ylabel, name, legend_size=8):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=legend_size)
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, name), dpi=130)
    plt.close(fig)


def main():
    all_stats, rate_rows = [], []
    p2 = protocol2()
    fig_s, ax_s = plt.subplots(figsize=(6, 4))
    fig_l, ax_l = plt.subplots(figsize=(6, 4))
    fig_r, ax_r = plt.subplots(figsize=(6, 4))
    bins = np.round(np.arange(0.70, 0.90001, 0.01), 4)
    for n in NS:
        rows, summary = read_paths(n)
        st, (xs, ys), paths, lengths = stats_for(n, rows, summary)
        all_stats.append(st)
        ax_s.step(xs, ys, where="post", label=f"N = {n} ({st['paths']} paths)")
        if len(lengths):
            ax_l.hist(lengths, bins=np.logspace(-5, 0, 41), histtype="step", density=True, label=f"N = {n}")
        expo, stops = exposure_rates(paths, bins)
        for k in range(len(expo)):
            if expo[k] > 0:
                rate_rows.append({"N": n, "phi_lo": bins[k], "phi_hi": bins[k + 1], "strain": expo[k],
                                  "stops": int(stops[k]), "stop_rate": stops[k] / expo[k],
                                  "sigma": math.sqrt(max(stops[k], 1)) / expo[k]})
        m = expo > 0.5
        mid = 0.5 * (bins[1:] + bins[:-1])
        ax_r.errorbar(mid[m], stops[m] / expo[m], yerr=np.sqrt(np.maximum(stops[m], 1)) / expo[m], fmt="o-",
                      ms=3, label=f"paths N = {n}: stops per unit strain (jammed -> unjammed)")
        path_map(n, paths)
    for n, pts in sorted(p2.items()):
        if n in NS:
            ph, rt, sg = (np.array([p[i] for p in pts]) for i in range(3))
            ax_r.errorbar(ph, rt, yerr=sg, fmt="s--", ms=3,
                          label=f"protocol 2 N = {n}: jamming rate per unit strain (unjammed -> jammed)")
    ax_s.set_yscale("log")
    save(fig_s, ax_s, "strain along the path", "fraction of paths still jammed (Kaplan-Meier)", "survival.png")
    ax_l.set_xscale("log")
    save(fig_l, ax_l, "strain between contact changes (a whole family between two vertices)", "density",
         "steps.png")
    ax_r.set_yscale("log")
    save(fig_r, ax_r, "phi", "events per unit strain", "rates.png", legend_size=6)
    keys = [k for k in all_stats[0] if k != "ends"]
    with open(os.path.join(OUT, "stats.csv"), "w") as f:
        w = csv.DictWriter(f, keys + ["ends"])
        w.writeheader()
        for s in all_stats:
            w.writerow({**{k: s[k] for k in keys}, "ends": json.dumps(s["ends"])})
    with open(os.path.join(OUT, "rates.csv"), "w") as f:
        w = csv.DictWriter(f, ["N", "phi_lo", "phi_hi", "strain", "stops", "stop_rate", "sigma"])
        w.writeheader()
        w.writerows(rate_rows)
    json.dump({"stats": all_stats}, open(os.path.join(OUT, "summary.json"), "w"), indent=2)
    write_readme(all_stats, rate_rows, p2)
    for s in all_stats:
        print(json.dumps(s))
    return 0


def write_readme(stats, rate_rows, p2):
    timing = open(os.path.join(OUT, "timing.txt")).read().strip() if os.path.exists(
        os.path.join(OUT, "timing.txt")) else "(no timing.txt)"
    out = []
    w = out.append
    w("# Shear paths across the plane: N = " + ", ".join(str(s["N"]) for s in stats) + "\n")
    w("Generated by `scripts/paths.py` from `scripts/paths.sh`: protocol 1 at gamma = 0, 0.1, ..., 0.5")
    w("(2000 seeds each, the seeds of the density study), then `jamfam paths --span 1`: from every seeded")
    w("family the packing is sheared in +gamma along its family, at each vertex onto the family that goes")
    w("on in +gamma, until a span of 1 or a dead end (docs/graph.md, \"Shear paths\"). A path is counted")
    w("once (its first branch). Protocol 2 is results/theory/shear.csv (N = 32).\n")
    cols = [("paths (forked)", lambda s: f"{s['paths']} ({s['forked_paths']})"),
            ("families on the paths", lambda s: s["families_on_paths"]),
            ("ends: unjams / fold / other / reached the span",
             lambda s: f"{s['unjams']} / {s['folds']} / {s['paths'] - s['unjams'] - s['folds'] - s['reached_span']}"
                       f" / {s['reached_span']}"),
            ("strain a path survives: mean (exponential) / Kaplan-Meier median",
             lambda s: f"{s['mean_survival_strain_exp']:.4f} / {s['km_median_strain']:.4f}"),
            ("stops per unit strain (unjams + folds)",
             lambda s: f"{s['stop_rate_per_strain']:.1f} ({s['unjam_rate_per_strain']:.1f} + {s['fold_rate_per_strain']:.1f})"),
            ("contact changes per unit strain", lambda s: f"{s['contact_changes_per_strain']:.1f}"),
            ("strain between contact changes: mean / median / CV (whole families between vertices)",
             lambda s: f"{s['strain_between_changes_mean']:.4f} / {s['strain_between_changes_median']:.4f} / "
                       f"{s['strain_between_changes_cv']:.2f} (n = {s['interior_families']})"),
            ("d phi_J / d gamma along paths: mean / mean abs (strain weighted); strain on negative slope",
             lambda s: f"{s['slope_mean_strain_weighted']:.4f} / {s['slope_abs_mean_strain_weighted']:.4f}; "
                       f"{s['slope_negative_strain_fraction']:.2f}"),
            ("net phi_J change per unit strain of a path: mean +- sd (paths longer than 1e-3)",
             lambda s: f"{s['net_drift_mean']:.4f} +- {s['net_drift_sd']:.4f}"),
            ("mean phi_J where a path stops", lambda s: f"{s['phi_mean_at_stop']:.4f}"),
            ("check: families re-derived certified on their curve", lambda s: f"{s['check']} of {s['checked']}"),
            ("vertices where consecutive families meet to 1e-12 in gamma and phi; largest gap (gamma / phi)",
             lambda s: f"{s['vertices_within_1e-12']} of {s['vertices']}; {s['vertex_max_dgamma']:.2g} / "
                       f"{s['vertex_max_dphi']:.2g}"),
            ("steps whose next family passes through the vertex (family -> next)",
             lambda s: ", ".join(f"{a} -> {b}" for a, b in s["next_family_passes_through"]) or "none")]
    w("| | " + " | ".join(f"N = {s['N']}" for s in stats) + " |")
    w("| --- " * (len(stats) + 1) + "|")
    for name, f in cols:
        w(f"| {name} | " + " | ".join(str(f(s)) for s in stats) + " |")
    w("\nRates per unit strain against phi (`rates.csv`, `rates.png`): paths stop at")
    for s in stats:
        rr = [r for r in rate_rows if r["N"] == s["N"] and r["strain"] > 1.0]
        if rr:
            w(f"- N = {s['N']}: {min(r['stop_rate'] for r in rr):.0f} to {max(r['stop_rate'] for r in rr):.0f} per unit "
              f"strain over phi {rr[0]['phi_lo']:.2f}-{rr[-1]['phi_hi']:.2f} (bins with more than 1 unit of strain)")
    for n, pts in sorted(p2.items()):
        if n in [s["N"] for s in stats]:
            w(f"- protocol 2, N = {n} (an unjammed packing sheared at fixed phi until it jams): "
              + ", ".join(f"{ph:.3f}: {rt:.2g}" for ph, rt, _, _, _ in pts) + " per unit strain")
    w("\nFigures: `path_map_n16.png`, `path_map_n32.png` (every path in the (gamma, phi_J) plane, seeds black,")
    w("unjamming ends red, folds green, with a zoom on the paths seeded at gamma = 0.2), `survival.png`")
    w("(Kaplan-Meier), `steps.png` (strain between contact changes), `rates.png`.")
    w("Tables: `stats.csv`, `rates.csv`, `summary.json`, and `n<N>/paths.csv` (every step: path, branch,")
    w("step, family, offset, gamma and phi at both ends, how it ends) with `n<N>/summary.json` (the params,")
    w("the checks).\n")
    w("Timing (2 cores, `scripts/paths.sh`):\n")
    w("```\n" + timing + "\n```")
    open(os.path.join(OUT, "README.md"), "w").write("\n".join(out) + "\n")


if __name__ == "__main__":
    sys.exit(main())
