"""Tests of scripts/exact_density.py (issue 32: every number of results/graph/exact comes from
it, and nothing tested it). Each function is checked against an independent computation on
inputs whose answer is known: a parabola read on the grid (cubic Hermite is exact for it), a
brute-force nearest match, the chi-square formula written out, family identity modulo the
period, one packing carried by two families counted once. Run by CTest (exact_density_py)."""
import importlib.util
import math
import os
import sqlite3

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location("exact_density", os.path.join(HERE, "..", "scripts", "exact_density.py"))
ed = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ed)

A, G0, PHI0 = 0.78, 0.35, 0.665  # the paper's N = 6 family (Bertrand et al., Fig. 2)


def parabola(g):
    return PHI0 - A * (g - G0) ** 2, -2 * A * (g - G0)


def test_on_grid_reads_a_parabola_exactly_at_every_grid_gamma_in_range():
    # points every 0.0037 (off the 0.001 grid) from 0.2104 to 0.4881, slopes exact
    g = np.arange(0.2104, 0.4881, 0.0037)
    phi, sl = parabola(g)
    out = list(ed.on_grid(np.column_stack([g, phi, sl])))
    ks = [k for k, _, _ in out]
    assert g[0] == pytest.approx(0.2104) and g[-1] == pytest.approx(0.4879)
    assert ks == list(range(211, 487 + 1))  # every grid gamma in [0.2104, 0.4879]
    for k, y, dy in out:
        want, dwant = parabola(k / 1000)
        assert y == pytest.approx(want, abs=1e-14) and dy == pytest.approx(dwant, abs=1e-12)


def test_on_grid_takes_a_point_on_the_grid_as_it_is():
    g = np.array([0.1, 0.1015, 0.103])
    phi = np.array([0.80, 0.81, 0.79])  # not a smooth curve: interpolation would not give 0.81
    out = dict((k, y) for k, y, _ in ed.on_grid(np.column_stack([g, phi, np.zeros(3)])))
    assert out[100] == 0.80 and out[103] == 0.79 and set(out) == {100, 101, 102, 103}


def test_match_sorted_against_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(50):
        a = np.sort(rng.uniform(0.8, 0.81, rng.integers(0, 30)))
        near = a[: len(a) // 2] + rng.uniform(-2e-7, 2e-7, len(a) // 2)  # within TOL_PHI = 1e-7 or not
        b = np.sort(np.concatenate([near, rng.uniform(0.8, 0.81, 5)]))
        brute = sum(1 for x in a if len(b) and np.min(np.abs(b - x)) <= ed.TOL_PHI)
        assert ed.match_sorted(a, b) == brute


def test_chao1_and_good_turing_by_their_formulas():
    counts = [1, 1, 1, 2, 2, 5, 9]  # f1 = 3, f2 = 2, S = 7, n = 21
    assert ed.chao1(counts) == pytest.approx(7 + 3 * 3 / (2 * 2))
    assert ed.chao1([1, 1, 3]) == pytest.approx(3 + 2 * 1 / 2)  # f2 = 0: the bias-corrected form
    assert ed.good_turing(counts) == pytest.approx(1 - 3 / 21)


def test_homogeneity_chi_square_and_tv_against_the_formulas():
    rng = np.random.default_rng(7)
    same = [rng.normal(0.8, 0.01, 400) for _ in range(4)]
    h = ed.homogeneity(same, np.random.default_rng(1))
    # the same table, binned as the function bins, and chi-square written out
    pooled = np.concatenate(same)
    edges = np.quantile(pooled, np.linspace(0, 1, h["bins"] + 1))
    edges[0], edges[-1] = -np.inf, np.inf
    t = np.array([np.histogram(s, edges)[0] for s in same], dtype=float)
    e = t.sum(axis=1, keepdims=True) * t.sum(axis=0, keepdims=True) / t.sum()
    assert h["chi2"] == pytest.approx(float(((t - e) ** 2 / e).sum()), rel=1e-12)
    assert h["dof"] == (t.shape[0] - 1) * (t.shape[1] - 1) and h["packings"] == 1600
    assert h["p"] > 1e-3 and h["tv"] < 3 * h["tv_null"]  # one distribution: distance at its null
    apart = ed.homogeneity([rng.normal(0.8, 0.01, 400), rng.normal(0.81, 0.01, 400)], np.random.default_rng(1))
    assert apart["p"] < 1e-6 and apart["tv"] > 3 * apart["tv_null"]


def test_registry_identity_modulo_the_period():
    reg = ed.Registry()
    u = reg.uid("k", 0.25, 0.40)
    assert reg.uid("k", 1.25, 1.40) == u  # the same curve one period on
    assert reg.uid("k", 0.25 + 1e-10, 0.40 + 1e-10) == u  # an end located to 1e-12
    assert reg.uid("k", 0.25 + 1e-6, 0.40) != u  # another trace of the network, cut short
    assert reg.uid("other", 0.25, 0.40) != u
    assert reg.uid("k", 1e-10, 0.1) == reg.uid("k", 1 - 1e-10, 1.1 - 2e-10)  # across gamma_min = 0


def make_closure(path, families):
    """A catalogue with the tables Closure reads: families [(key, [(gamma, phi, slope)])]."""
    con = sqlite3.connect(path)
    con.executescript(
        "CREATE TABLE families(family_id INTEGER PRIMARY KEY, network_key TEXT, gamma_min REAL, gamma_max REAL,"
        " phi_min REAL, phi_max REAL, end_low TEXT, end_high TEXT, A REAL, gamma0 REAL, phi0 REAL, fit_rms REAL,"
        " origin_family_id INTEGER);"
        "CREATE TABLE family_points(family_id INTEGER, k INTEGER, gamma REAL, phi REAL, dphi_dgamma REAL);"
        "CREATE TABLE family_keys(family_id INTEGER, k INTEGER, network_key TEXT);"
        "CREATE TABLE packings(packing_id INTEGER PRIMARY KEY, gamma REAL, phi REAL, hyperstatic INTEGER);"
        "CREATE TABLE hits(gamma REAL, seed INTEGER, packing_id INTEGER);")
    for i, (key, pts) in enumerate(families, start=1):
        g = [p[0] for p in pts]
        con.execute("INSERT INTO families VALUES (?,?,?,?,0,1,'force-zero','force-zero',0,0,0,0,NULL)",
                    (i, key, min(g), max(g)))
        con.execute("INSERT INTO family_keys VALUES (?, 0, ?)", (i, key))
        for k, p in enumerate(pts):
            con.execute("INSERT INTO family_points VALUES (?,?,?,?,?)", (i, k, *p))
    con.commit()
    con.close()


def test_exact_counts_one_packing_carried_by_two_families_once(tmp_path):
    g = np.arange(0.100, 0.1301, 0.002)
    curve = [(x, *parabola(x)) for x in g]
    shorter = [p for p in curve if p[0] <= 0.1201]  # one network, its rattler caged elsewhere
    other = [(x, PHI0 - 0.01, 0.0) for x in g]
    make_closure(tmp_path / "c.sqlite", [("k1", curve), ("k1", shorter), ("k2", other)])
    ex = ed.Exact([ed.Closure(str(tmp_path / "c.sqlite"), "c", ed.Registry())])
    at110 = ex.crossings(110)
    assert len(at110) == 2 and ex.overlaps == 1  # k1 once, k2 once
    assert sorted(phi for _, phi, _ in at110) == pytest.approx(sorted([PHI0 - 0.01, parabola(0.110)[0]]), abs=1e-14)
    assert len(ex.crossings(125)) == 2 and len(ex.crossings(131)) == 0  # past every family's end
    assert len(ex.crossings(1110)) == 2  # gamma modulo 1
