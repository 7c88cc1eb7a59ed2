"""Tests of the Python package against the CLI (byte-identical records), finite differences
(gradient, Hessian, contact matrix) and its error paths. Run by CTest (test `python`) with
PYTHONPATH=build/python and JAMFAM_CLI=build/jamfam."""
import csv
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import jamfam

CLI = os.environ.get("JAMFAM_CLI", os.path.join(os.path.dirname(__file__), "../../build/jamfam"))

# Finite-difference steps and tolerances, stated once. Central differences of a C^1 piecewise
# quadratic energy (harmonic overlaps) have error O(h^2 V''') = 0 inside one contact set, so what
# remains is round-off ~ 1e-16 / h; h = 1e-6 L keeps every pair on one side of contact for the
# compressed packings used (overlaps ~ 1e-3).
FD_STEP = 1e-6
FD_TOL = 1e-6  # relative to the largest entry compared


def cli(*args, check=True):
    r = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"{args}: exit {r.returncode}: {r.stderr}")
    return r


def cli_lines(*args):
    return [l for l in cli(*args).stdout.splitlines() if l]


@pytest.fixture(scope="module")
def n6():
    """Six certified N = 6 packings at gamma = 0.1 (seeds 0..5, one thread)."""
    return jamfam.jam(6, 0.1, range(6), threads=1)


# ---- records: byte-identical to the CLI ------------------------------------------------------


def test_jam_records_equal_cli_bytes(n6):
    assert len(n6.packings) + len(n6.failures) == 6 and len(n6.packings) >= 5
    lines = cli_lines("jam", "--n", 6, "--gamma", 0.1, "--seed", 0, "--count", 6, "--threads", 1, "-q")
    assert [p.to_record() for p in n6.packings] == lines


@pytest.mark.parametrize("args,kw", [
    (("--n", 8, "--gamma", 0.25, "--dim", 3), dict(n=8, gamma=0.25, dim=3)),
    (("--n", 6, "--gamma", -0.3, "--finish", "bisection", "--trace"),
     dict(n=6, gamma=-0.3, finish="bisection", trajectory=True)),
    (("--n", 6, "--gamma", 0.05, "--phi0", 0.3, "--dphi", 0.002), dict(n=6, gamma=0.05, phi0=0.3, dphi0=0.002)),
])
def test_jam_variants_equal_cli_bytes(args, kw):
    lines = cli_lines("jam", *args, "--seed", 10, "--count", 3, "-q")
    r = jamfam.jam(seeds=range(10, 13), **kw)
    assert [p.to_record() for p in r.packings] == lines and len(lines) > 0


def test_threads_do_not_change_results():
    one = jamfam.jam(8, 0.2, range(20, 32), threads=1)
    two = jamfam.jam(8, 0.2, range(20, 32), threads=2)
    assert [p.to_record() for p in one.packings] == [p.to_record() for p in two.packings]
    assert one.failures == two.failures


def test_shear_equals_cli_bytes():
    lines = cli_lines("shear", "--n", 6, "--phi", 0.76, "--seed", 0, "--count", 4)
    r = jamfam.shear(6, 0.76, range(4), threads=2)
    assert [p.to_record() for p in r.packings] == lines and len(lines) > 0
    # seeds 0-3 at phi 0.76: jammed by shear, by compression, censored (the CLI's counts)
    assert sorted(w.split(":")[0] for _, w in r.failures) == ["jammed-by-compression", "not-jammed-by-gamma-max"]
    assert all("gamma_j" in p.extra["protocol2"] for p in r.packings)


def test_relax_equals_cli_bytes(tmp_path, n6):
    src = tmp_path / "in.jsonl"
    src.write_text("".join(p.to_record() + "\n" for p in n6.packings[:3]))
    lines = cli_lines("relax", src)
    assert [jamfam.relax(p).to_record() for p in n6.packings[:3]] == lines


def test_record_round_trip(n6):
    p = n6.packings[0]
    assert jamfam.Packing.from_record(p.to_record()) == p
    assert jamfam.Packing.from_record(p.to_dict()) == p
    assert json.loads(p.to_record())["network_key"] == p.network_key


# ---- shapes and dtypes ----------------------------------------------------------------------


def test_shapes_and_dtypes(n6):
    p = n6.packings[0]
    assert p.positions.shape == (6, 2) and p.positions.dtype == np.float64
    assert p.diameters.shape == (6,) and np.isclose(p.diameters[3] / p.diameters[0], 1.4)
    assert p.contacts.dtype.names == ("i", "j", "image", "force") and p.contacts["image"].shape[1] == 2
    assert p.rattlers.dtype == np.int64
    assert len(p.contacts) == p.certificate["n_contacts"] and np.all(p.contacts["force"] > 0)
    with pytest.raises(ValueError):
        p.positions[0, 0] = 0.5  # a packing is a value
    q = jamfam.jam(8, 0.1, 1, dim=3).packings[0]
    assert q.positions.shape == (8, 3) and q.contacts["image"].shape[1] == 3


def test_from_arrays_wraps_into_the_cell(n6):
    p = n6.packings[0]
    shifted = p.positions + np.array([1.0 + p.gamma, 1.0])  # one lattice vector a1 + a2
    q = jamfam.Packing.from_arrays(shifted, p.diameters, p.gamma)
    assert np.allclose(q.positions, p.positions, atol=1e-14) and math.isclose(q.phi, p.phi, rel_tol=1e-14)


# ---- check ----------------------------------------------------------------------------------


def test_check_certifies_and_catches_tampering(n6):
    p = n6.packings[1]
    r = jamfam.check(p)
    assert r["ok"] and r["certified"] and r["network_key"] == p.network_key
    d = p.to_dict()
    d["phi"] += 1e-6
    bad = jamfam.check(d)
    assert not bad["ok"] and any("phi" in s for s in bad["problems"])


# ---- matrices: finite differences -----------------------------------------------------------


def compressed(p, factor=1.002):
    """p with every diameter scaled by `factor` (overlaps ~ 1e-3, nonzero forces)."""
    return jamfam.Packing.from_arrays(p.positions, p.diameters * factor, p.gamma, p.L)


@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_and_hessian_against_finite_differences(dim):
    p = jamfam.jam(8, 0.15, 4, dim=dim).packings[0]
    q = compressed(p)
    x0, d = q.positions, q.diameters
    g = jamfam.gradient(q)
    assert np.max(np.abs(g)) > 1e-4  # a gradient to differentiate (not a relaxed state)
    H = jamfam.hessian(q, sparse="arrays")
    import scipy.sparse as sp
    Hd = sp.csr_matrix((H.data, H.indices, H.indptr), shape=H.shape).toarray()
    assert H.shape == (dim * 8, dim * 8) and np.allclose(Hd, Hd.T, atol=1e-12)
    fd_g = np.zeros_like(x0)
    fd_h = np.zeros((dim * 8, dim * 8))
    for i in range(8):
        for k in range(dim):
            xp, xm = x0.copy(), x0.copy()
            xp[i, k] += FD_STEP
            xm[i, k] -= FD_STEP
            a = jamfam.Packing.from_arrays(xp, d, q.gamma)
            b = jamfam.Packing.from_arrays(xm, d, q.gamma)
            fd_g[i, k] = (jamfam.energy(a) - jamfam.energy(b)) / (2 * FD_STEP)
            fd_h[:, dim * i + k] = ((jamfam.gradient(a) - jamfam.gradient(b)) / (2 * FD_STEP)).ravel()
    assert np.max(np.abs(fd_g - g)) < FD_TOL * np.max(np.abs(g))
    assert np.max(np.abs(fd_h - Hd)) < FD_TOL * np.max(np.abs(Hd))


def test_contact_matrix_against_finite_differences(n6):
    p = n6.packings[2]
    S = jamfam.contact_matrix(p, sparse="arrays")
    import scipy.sparse as sp
    Sd = sp.csr_matrix((S.data, S.indices, S.indptr), shape=S.shape).toarray()
    c = p.contacts
    assert Sd.shape == (len(c), 2 * p.n)
    # force balance of the P = 1 self-stress, and the rank D N' - D
    assert np.max(np.abs(Sd.T @ c["force"])) < 1e-12
    nb = p.n - len(p.rattlers)
    assert np.linalg.matrix_rank(Sd) == 2 * nb - 2
    a1, a2 = np.array([p.L, 0.0]), np.array([p.gamma * p.L, p.L])

    def lengths(x):
        r = x[c["j"]] - x[c["i"]] + c["image"][:, :1] * a1 + c["image"][:, 1:] * a2
        return np.linalg.norm(r, axis=1)

    x0 = p.positions.copy()
    for col in range(2 * p.n):
        xp, xm = x0.copy(), x0.copy()
        xp.ravel()[col] += FD_STEP
        xm.ravel()[col] -= FD_STEP
        fd = (lengths(xp) - lengths(xm)) / (2 * FD_STEP)
        assert np.max(np.abs(fd - Sd[:, col])) < FD_TOL


def test_scipy_or_arrays(n6):
    import scipy.sparse as sp
    assert isinstance(jamfam.hessian(compressed(n6.packings[0])), sp.csr_matrix)
    assert isinstance(jamfam.contact_matrix(n6.packings[0], sparse="arrays"), jamfam.CSR)


# ---- trace and the catalogue against the CLI -------------------------------------------------


@pytest.fixture(scope="module")
def traced(tmp_path_factory):
    d = tmp_path_factory.mktemp("cat")
    cat = d / "c.sqlite"
    cli("enumerate", "--n", 6, "--gamma", "0.1", "--seeds", "0:12", "-c", cat, "-q")
    cli("trace", cat, "-q")
    cli("families", cat, "--out", d / "fam", "--no-plot")
    return cat, d / "fam"


def test_catalogue_tables(traced):
    cat, _ = traced
    exported = cli_lines("export", cat)
    with jamfam.Catalogue(cat) as c:
        pk = c.packings()
        assert c.n == 6 and c.dim == 2 and len(pk) == len(exported) > 0
        assert list(pk["number"]) == list(range(1, len(pk) + 1))
        assert pk["hits"].sum() + len(c.failures()) == 12
        assert [c.packing(i).to_record() for i in pk["packing_id"]] == exported
        assert len(c.hits(0.1)) == pk["hits"].sum() and len(c.packings(gamma=0.2)) == 0
        assert c.runs()[0]["info"]["N"] == 6
        fams = c.families()
        assert len(fams) > 0 and len(c.links()) >= 0


def test_trace_equals_cli_points(traced):
    cat, fam = traced
    with open(fam / "points.csv") as f:
        rows = list(csv.DictReader(f))
    compared_links = 0
    with jamfam.Catalogue(cat) as c:
        for f in c.families():
            family = jamfam.trace(c.packing(f["start_packing_id"]))
            stored = c.points(f["family_id"])
            assert np.array_equal(family.gamma, stored["gamma"]) and np.array_equal(family.phi, stored["phi"])
            # every column of the curve, not only gamma and phi (a swapped pair of columns in
            # the binding or the reader must fail here)
            for col in ("dphi_dgamma", "sxy_over_p", "tau_over_p", "min_force", "min_gap"):
                assert np.array_equal(getattr(family, col), stored[col]), col
            assert not np.array_equal(family.sxy_over_p, family.tau_over_p)  # the check can tell them apart
            links = c.links(f["family_id"])
            mine_links = sorted((l["side"], l["gamma"], l["network_key"], l["direction"], l["is_self"])
                                for l in family.links)
            assert mine_links == sorted((str(r["side"]), float(r["gamma"]), str(r["network_key"]),
                                         int(r["direction"]), bool(r["is_self"])) for r in links)
            compared_links += len(links)
            mine = [r for r in rows if int(r["family_id"]) == f["family_id"]]
            assert len(mine) == len(family)
            assert np.allclose([float(r["phi"]) for r in mine], family.phi, rtol=0, atol=1e-15)
            assert family.ends[0].type == f["end_low"] and family.ends[1].type == f["end_high"]
            assert family.network_key == f["network_key"]
    assert compared_links > 0  # some family of the fixture has links to compare


def test_family_end_packings_lie_in_their_cell(n6):
    """The canonical frame shifts a family's gammas by an integer; its end packings must then be
    wrapped into the cell of the shifted gamma (affine coordinates in [0, 1))."""
    shifted = 0
    for p in n6.packings:
        f = jamfam.trace(p)
        lo, hi = f.ends
        if not lo.gamma - 1e-9 <= p.gamma <= hi.gamma + 1e-9:
            shifted += 1  # traced at 0.1, stored in another window
        for e in f.ends:
            x = e.packing.positions
            sx = (x[:, 0] - e.packing.gamma * x[:, 1]) / e.packing.L
            assert np.all((sx >= 0) & (sx < 1)), (e.type, e.gamma, sx.min(), sx.max())
    assert shifted > 0  # the case the test is about occurred


# ---- errors ---------------------------------------------------------------------------------


@pytest.mark.parametrize("call,word", [
    (lambda: jamfam.jam(7, 0.1, 0), "N"),
    (lambda: jamfam.jam(6, float("nan"), 0), "gamma"),
    (lambda: jamfam.jam(6, 2e3, 0), "gamma"),
    (lambda: jamfam.jam(6, 0.1, -1), "seeds"),
    (lambda: jamfam.jam(6, 0.1, [1.5]), "seeds"),
    (lambda: jamfam.jam(6, 0.1, 0, finish="newton"), "newton"),
    (lambda: jamfam.jam(6, 0.1, 0, dim=4), "dim"),
    (lambda: jamfam.jam(6, 0.1, 0, threads=0), "threads"),
    (lambda: jamfam.jam(6, 0.1, 0, phi_0=0.3), "phi_0"),
    (lambda: jamfam.jam(6, 0.1, 0, phi0=0.9), "phi0"),
    (lambda: jamfam.jam(6, 0.1, 0, fire={"f_tol": -1.0}), "f_tol"),
    (lambda: jamfam.jam(6, 0.1, 0, phi0=float("inf")), "phi0"),
    (lambda: jamfam.shear(6, 0.2, 0), "phi"),
    (lambda: jamfam.trace(jamfam.Packing.from_arrays([[0.1, 0.1], [0.6, 0.6]], [0.1, 0.14], 0.0)), "certified"),
    (lambda: jamfam.trace(jamfam.jam(6, 0.1, 0).packings[0], max_step=0.0), "max_step"),
    (lambda: jamfam.trace(jamfam.jam(128, 0.1, 0).packings[0]), "hyperstatic"),  # seed 0: 2 self-stresses
    (lambda: jamfam.Packing.from_record('{"a": 1, "a": 2}'), "twice"),
    (lambda: jamfam.Packing.from_record('{"x": 1e400}'), "range"),
    (lambda: jamfam.Packing.from_record("{not json"), "record"),
    (lambda: jamfam.check('{"format": "jamfam.packing/1", "dim": 2}'), "missing field"),
    (lambda: jamfam.Packing.from_arrays(np.zeros((3, 4)), np.ones(3), 0.0), "shape"),
    (lambda: jamfam.hessian(jamfam.Packing.from_arrays([[0.1, 0.1]], [-0.1], 0.0)), "diameters"),
    (lambda: jamfam.contact_matrix(jamfam.jam(6, 0.1, 0).packings[0], sparse="dense"), "sparse"),
    (lambda: jamfam.defaults("fire"), "fire"),
    # issue 32: refused by name, never clamped, truncated or raised as another error type
    (lambda: jamfam.Packing.from_arrays([[0.1, 0.1], [0.6, 0.6]], [0.1, 0.14], 0.0, L=0), "L"),
    (lambda: jamfam.Packing.from_arrays([[0.1, 0.1], [0.6, 0.6]], [0.1, 0.14], 0.0, L=-1), "L"),
    (lambda: jamfam.Packing.from_arrays([[0.1, 0.1], [0.6, 0.6]], [-0.1, 0.14], 0.0), "diameters"),
    (lambda: jamfam.Packing.from_arrays([[0.1 + 1j, 0.1], [0.6, 0.6]], [0.1, 0.14], 0.0), "positions"),
    (lambda: jamfam.jam(2**70, 0.1, 0), "n"),
])
def test_bad_input_raises_value_error_naming_it(call, word):
    with pytest.raises(ValueError, match=word):
        call()


def test_damaged_catalogue_is_os_error(traced, tmp_path):
    cat, _ = traced
    bad = tmp_path / "damaged.sqlite"
    data = bytearray(cat.read_bytes())
    page = 4096
    rng = np.random.default_rng(0)
    for k in range(2, len(data) // page - 1):  # every page but the first (header, meta) and the last
        data[k * page:(k + 1) * page] = rng.integers(0, 256, page, dtype=np.uint8).tobytes()
    bad.write_bytes(bytes(data))
    with pytest.raises(OSError, match="malformed"):
        with jamfam.Catalogue(bad) as c:
            c.packings()
            c.families()


def test_stats_ks_against_scipy(tmp_path):
    """The KS test of stats (phi_J at one gamma against all others) against scipy on the same
    samples: D exactly, and the p-value from scipy's Kolmogorov distribution at the documented
    argument (sqrt(ne) + 0.12 + 0.11 / sqrt(ne)) D (stats.hpp), away from the limits 0 and 1."""
    scipy_stats = pytest.importorskip("scipy.stats")
    cat = tmp_path / "ks.sqlite"
    cli("enumerate", "--n", 6, "--gamma", "0,0.13,0.25", "--seeds", "0:80", "-c", cat, "-q")
    cli("stats", cat, "--out", tmp_path / "st", "--no-plot")
    with open(tmp_path / "st" / "gamma_independence.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["test"] == "ks_vs_rest"]
    with jamfam.Catalogue(cat) as c:
        pk = c.packings()
    interior = 0
    assert len(rows) == 3
    for r in rows:
        g = float(r["gamma"])
        a, rest = pk["phi"][pk["gamma"] == g], pk["phi"][pk["gamma"] != g]
        d = scipy_stats.ks_2samp(a, rest).statistic
        ne = len(a) * len(rest) / (len(a) + len(rest))
        p = scipy_stats.kstwobign.sf((math.sqrt(ne) + 0.12 + 0.11 / math.sqrt(ne)) * d)
        assert float(r["statistic"]) == pytest.approx(d, abs=1e-12)
        assert float(r["p_value"]) == pytest.approx(p, rel=1e-6, abs=1e-12)
        interior += 1e-3 < p < 0.999
    assert interior > 0  # not only the limits


def test_catalogue_refuses_bad_meta_and_ids(traced, tmp_path):
    """Issue 32: impossible meta values and ids that are not row ids are refused by name; a
    runs row that is not JSON is damage (OSError, as the CLI's exit 4); a reader works from
    another thread."""
    import shutil
    import sqlite3 as sq
    cat, _ = traced
    for key, value, word in [("N", "7", "meta.N"), ("N", "abc", "meta.N"), ("dim", "5", "meta.dim"),
                             ("schema_version", "4x", "meta.schema_version")]:
        bad = tmp_path / f"meta_{key}_{value}.sqlite"
        shutil.copy(cat, bad)
        with sq.connect(bad) as db:
            db.execute("UPDATE meta SET value = ? WHERE key = ?", (value, key))
        with pytest.raises(ValueError, match=word):
            jamfam.Catalogue(bad)
    with jamfam.Catalogue(cat) as c:
        with pytest.raises(ValueError, match="packing_id"):
            c.packing(1.9)  # not packing 1
        with pytest.raises(ValueError, match="packing_id"):
            c.packing(2**70)
        with pytest.raises(ValueError, match="family_id"):
            c.points(0)
        out = []
        t = threading.Thread(target=lambda: out.append(len(c.packings())))
        t.start()
        t.join()
        assert out == [len(c.packings())]
    bad = tmp_path / "runs.sqlite"
    shutil.copy(cat, bad)
    with sq.connect(bad) as db:
        db.execute("UPDATE runs SET info = 'nonjson'")
    with jamfam.Catalogue(bad) as c, pytest.raises(OSError, match="runs row"):
        c.runs()


def test_end_packing_says_what_it_is(n6):
    # An end's contacts are read off its positions: at a new-contact vertex the family's
    # network plus the closing pair (hyperstatic by one), at a force zero the family's network
    # (the contact whose force vanished still touches); forces NaN (not unique there).
    kinds = set()
    for p in n6.packings[:6]:
        for e in jamfam.trace(p).ends:
            r = repr(e.packing)
            assert f"family end {e.type}" in r and "certified=False" not in r
            c = e.packing.contacts
            assert f"contacts={len(c)} touching" in r
            assert np.isnan(c["force"]).all()
            want = {"new-contact": len(p.contacts) + 1, "force-zero": len(p.contacts)}.get(e.type)
            if want is not None:
                kinds.add(e.type)
                assert len(c) == want, (e.type, e.detail)
    assert kinds == {"new-contact", "force-zero"}  # the test needs both


def test_catalogue_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        jamfam.Catalogue(tmp_path / "missing.sqlite")
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not a database" * 100)
    with pytest.raises(ValueError, match="not a jamfam catalogue"):
        jamfam.Catalogue(junk)
    assert issubclass(jamfam.NumericError, RuntimeError)


# ---- behaviour: GIL, Ctrl-C -----------------------------------------------------------------


def test_gil_released_during_jam():
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(1)
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    jamfam.jam(32, 0.1, range(40), threads=1)  # ~0.6 s of C++ work
    stop.set()
    t.join()
    # With the GIL held through the call the counter could not run during it (0-1 ticks); a
    # loaded machine (ctest -j2 beside a build) slows its 1 ms sleeps, so ask for far fewer
    # ticks than the ~500 seen idle.
    assert len(ticks) >= 5


def test_ctrl_c_stops_jam_within_a_second():
    code = textwrap.dedent("""
        import sys, time, jamfam
        print("ready", flush=True)
        try:
            jamfam.jam(32, 0.1, range(10**6), threads=1)
        except KeyboardInterrupt:
            print("interrupted", time.time(), flush=True)
            sys.exit(0)
        sys.exit(1)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=os.environ.copy())
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(1.0)
        t_sig = time.time()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    finally:  # a child that ignored the signal (the bug this test is for) must not outlive the test
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0 and out.startswith("interrupted")
    waited = float(out.split()[1]) - t_sig  # signal to KeyboardInterrupt caught, wall clock
    # idle: ~0.05 s (one poll period and the seed being solved, ~15 ms at N = 32; measured in
    # bench/bench_python_interrupt.py); 2 s leaves room for a loaded CI machine
    assert waited < 2.0, f"KeyboardInterrupt took {waited:.2f} s"
