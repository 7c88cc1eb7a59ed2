#!/usr/bin/python3
"""Regenerate results/README.md from the tables the main job and the density study wrote.
Usage: scripts/write_results_readme.py (from the repository root)."""
import csv
import json

rows = list(csv.DictReader(open('results/enumerate/n6/completeness.csv')))
tab = "\n".join(f"| {float(r['gamma']):g} | {r['seeds']} | {r['distinct']} | {float(r['chao1']):.1f} | "
                f"{float(r['good_turing_coverage']):.4f} |" for r in rows)
gi = {N: list(csv.DictReader(open(f'results/enumerate/n{N}/gamma_independence.csv')))[0] for N in (6, 16, 32)}
mir = list(csv.DictReader(open('results/enumerate/n6/mirror.csv')))
unm = sum(int(r['only_here']) for r in mir)
maxd = max(float(r['max_abs_dphi']) for r in mir)
fs = {N: json.load(open(f'results/families/n{N}/summary.json')) for N in (6, 16, 32)}
_f6 = list(csv.DictReader(open("results/families/n6/families.csv")))
max_vertex_span = max([float(r["gamma_max"]) - float(r["gamma_min"]) for r in _f6 if r.get("origin_family_id", "0") != "0" and r.get("origin_side") != "mirror"] or [0.0])
pf = fs[6]['paper_family']  # present: the main job's catalogue holds the paper's family
cov = {N: list(csv.DictReader(open(f'results/families/n{N}/coverage.csv'))) for N in (16, 32)}


def covtab(N):
    return "\n".join(f"| {float(r['phi_lo']):.4f}-{float(r['phi_hi']):.4f} | "
                     f"{float(r['gamma_fraction_covered']):.3f} | {r['families']} |" for r in cov[N])


def ends(N):
    return ", ".join(f"{k} {v}" for k, v in fs[N]['end_types'].items())


text = f"""# results/

Everything here is written by a documented command and this file by
`scripts/write_results_readme.py`. Large files (the SQLite catalogues in `results/catalogues/`,
the per-point family tables `points.csv`, the N = 16 / 32 family tables) are not committed:
re-run the command to regenerate them.

## core/ — `scripts/main.sh` (last step)

`n6_gamma0.1.jsonl`, `n32_gamma0.1.jsonl`: 20 certified protocol-1 packings each (seeds
0-19, gamma = 0.1, format `docs/packing-format.md`), re-certified by `jamfam check`;
`*.log`: the per-packing summaries.

## enumerate/n6/ — `scripts/main.sh` (~3-4 min on 2 cores with the families)

N = 6 enumerated at gamma = 0, 0.02, ..., 0.98 (26 values in [0, 0.5], the others their
mirror partners 1 - gamma), 6000 seeds each (300 000 protocol-1 runs, all certified).

| file | what it shows |
| --- | --- |
| `completeness.csv`, `completeness.png` | distinct packings found, the Chao1 estimate of the total and the Good-Turing coverage 1 - f1/n, per gamma |
| `saturation.csv`, `saturation.png` | distinct packings versus seeds tried (staircase: every step and the end) |
| `hits.csv`, `hit_frequencies.png` | every distinct packing with its hit count (basin statistics), rank-frequency plot |
| `phi_hist.csv`, `p_phi.png` | P1(phi_J) per gamma (hit weighted) |
| `phi_hist.csv`, `density.png` | distinct packings per (phi, gamma) cell (the paper's Fig. 2c) |
| `points.csv`, `phi_gamma.png` | phi_J of every distinct packing versus gamma, circles for positive slope, triangles for negative (slope sign from Sigma_xy/P = d ln phi/d gamma) |
| `gamma_independence.csv` | chi-square homogeneity of the distinct-packing density over phi bins across gamma (sparse bins pooled to >= 5 expected per cell on average), and KS of each gamma against the rest |
| `mirror.csv`, `mirror_unmatched.csv` | each packing at gamma mirrored (x -> -x) to 1 - gamma and looked up there by key and phi |
| `summary.json`, `stats.log` | the numbers printed by `jamfam stats` |

Distinct N = 6 packings per gamma (6000 seeds each):

| gamma | seeds | distinct | Chao1 | coverage |
| --- | --- | --- | --- | --- |
{tab}

Mirror check over the 50 gamma pairs: max abs(dphi_J) = {maxd:.1e} for every matched pair;
{unm} packings (all reached by few of the 6000 seeds) have no mirror partner found at
1 - gamma: the rarest basins are not saturated at 6000 seeds.

## families/n6/ — `scripts/main.sh`

Every N = 6 family through the catalogued packings, traced by continuation:
{fs[6]['families']} families (ends: {ends(6)}; {fs[6]['families_with_a_failure_end']} with a failure end).
`family_map.png` is the paper's Fig. 2a (solid: d phi/d gamma > 0, dashed: < 0),
`tau_over_p.png` its appendix-B figure, `protocol2.png` the Fig. 2b construction from the map,
`fits.png` the parabolas of the five longest families, `packings.png` four packings with their
contact networks (line width ~ force); `families.csv` (the issue's columns, then the fit
errors), `links.csv` (networks that continue from new-contact ends), `coverage.csv`,
`mirror.csv`, `protocol2.csv`, `summary.json`.

Families are curves of gamma modulo 1 (docs/families.md, "Identity"): a family crossing an
integer gamma is one family, stored in the frame where its gamma_min lies in [0, 1).
Mirror symmetry (x -> -x, gamma -> -gamma): {fs[6]['mirror']['matched']} of {fs[6]['mirror']['families']} families have their mirror
partner among the traced families ({fs[6]['mirror']['symmetric']} are their own mirror image;
{fs[6]['mirror']['families_modulo_mirror']} families modulo the mirror; {fs[6]['origin'].get('from_mirror', 0)} were traced by explore's
mirror pass, as images of families whose image seeding never hit); the others have their image stored, but
the pairing (an involution) gave it to another trace of that network, cut short at a rattler-cage end elsewhere
(docs/graph.md, the mirror pass).

The family graph (`jamfam explore`, docs/graph.md): of the
{fs[6]['families']} families, {fs[6]['origin']['seeded']} were seeded by catalogued packings and
{fs[6]['origin']['from_vertices']} reached from vertices (they lie between the 50 seeded gamma values:
the longest spans {max_vertex_span:.4f} in gamma, the grid step is 0.02). Closed under its
new-contact and rattler-cage vertices: {fs[6]['graph']['unresolved_links']} untraced edges; {fs[6]['graph']['vertices']} vertices
(degree distribution {fs[6]['graph']['degree_distribution']}), {fs[6]['graph']['components']} connected components, the largest
with {fs[6]['graph']['largest_component']} families (most families end at a force zero on both sides: isolated
edges); {fs[6]['graph'].get('rattler_cage_vertices', 0)} rattler-cage ends are vertices (made exact and expanded),
{fs[6]['graph']['rattler_cage_ends_not_followed']} could not be made exact. Whether a closure is complete: results/graph/completeness.md; the exact sets of N = 6, 8 and what they say about F(phi, gamma): results/graph/exact/README.md (`scripts/exact_counts.sh`). The landscape walk's closures at one gamma from one packing (N = 6, 8), against 10^5 protocol-1 seeds: results/walk/README.md (`scripts/walk_results.sh`). `graph_map.png`: seeded
families black, vertex-found ones orange, vertices blue, and a zoom on the paper's family with
its parabola; tables `vertices.csv`, `edges.csv`, `components.csv`.

The paper's N = 6 family, phi = 0.776 (gamma - 0.35)^2 + 0.665: the closest traced family
(rms distance between the curves {pf['rms_distance_to_paper_curve']:.1e}) is family {pf['family_id']}, on gamma in
[{pf['gamma_min']:.4f}, {pf['gamma_max']:.4f}], fitted by

| | A | gamma0 | phi0 |
| --- | --- | --- | --- |
| paper | 0.776 | 0.35 | 0.665 |
| jamfam | {pf['A']:.4f} +- {pf['sigma_A']:.4f} | {pf['gamma0']:.5f} +- {pf['sigma_gamma0']:.5f} | {pf['phi0']:.6f} +- {pf['sigma_phi0']:.6f} |

The errors measure the misfit of an exact curve by a parabola, not statistical noise.
A parabola is a good but not exact description: the worst residual of that fit is
{pf['fit_max_residual']:.1e} in phi; the worst over all fitted N = 6 families is {fs[6]['worst_fit_residual']:.1e}.

## enumerate/n16/, enumerate/n32/, families/n16/, families/n32/ — `scripts/density_study.sh` (~8 min on 2 cores)

N = 16 and 32 at gamma = 0, 0.1, ..., 0.5, 2000 seeds each: far from saturated (almost every
seed gives a new packing), which is what the paper's density argument is about.

Is the density of jammed packings over phi independent of gamma (the paper: yes for N >= 32)?
Chi-square homogeneity test on the distinct packings per phi bin:

| N | chi2 | dof | p |
| --- | --- | --- | --- |
| 6 (50 gamma values) | {float(gi[6]['statistic']):.1f} | {gi[6]['dof']} | {float(gi[6]['p_value']):.2g} |
| 16 | {float(gi[16]['statistic']):.1f} | {gi[16]['dof']} | {float(gi[16]['p_value']):.2g} |
| 32 | {float(gi[32]['statistic']):.1f} | {gi[32]['dof']} | {float(gi[32]['p_value']):.2g} |

N = 6 and 16 reject gamma independence; N = 32 is consistent with it, as the paper states.
(The gamma rows are not independent samples: nearby gamma share families.)

Families: N = 16 {fs[16]['families']} families ({ends(16)}; {fs[16]['families_with_a_failure_end']} with a failure end),
N = 32 {fs[32]['families']} ({ends(32)}; {fs[32]['families_with_a_failure_end']} with a failure end): at these sizes almost every
family is seen from one seed only, and families are short (the paper: "smaller and more
numerous"). Coverage of the gamma range [0, 1) by the traced families, per phi bin:

N = 16:

| phi | fraction of gamma covered | families |
| --- | --- | --- |
{covtab(16)}

N = 32:

| phi | fraction of gamma covered | families |
| --- | --- | --- |
{covtab(32)}

## bench/

- `core.csv` — `build/bench/bench_jam 200 results/bench/core.csv`; `core3d.csv` — `build/bench/bench_jam 100
  results/bench/core3d.csv 3` (spheres, N = 16, 32, 64);
- `enumerate.txt` — `bench/bench_enumerate.sh build`;
- `catalogue.txt` — `build/bench/bench_catalogue 20000`;
- `pairs.txt`, `pairs.csv` — `build/bench/bench_pairs results/bench/pairs.csv`;
- `families.txt`, `families_step_cost.csv`, `families_step_cost.png` — `build/bench/bench_families
  results/bench/families_step_cost.csv` then `scripts/plot_bench.py`.
- `pair_kernel.txt`, `cpu_per_packing.csv`, `cpu_per_packing.png` — protocol 1 with the scalar pair
  loop and the AVX2 pair kernel side by side, bit for bit: `build/bench/bench_pair_kernel 200 0.1 6 8
  12 16 24 32 48 64 csv=results/bench/cpu_per_packing.csv` then `scripts/plot_cpu_per_packing.py`;
  `protocol1_sensitivity.txt` — what moves protocol 1's packings (issue 19).
"""
open('results/README.md', 'w').write(text)
print("results/README.md written")
