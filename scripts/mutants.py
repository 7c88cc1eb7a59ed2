#!/usr/bin/python3
"""Mutation check of the test suite (issue 12): plant each bug below, one at a time, rebuild,
run the tests that should catch it, and require that they fail; then restore the source.

    scripts/mutants.py [ID ...]        # all mutants, or the named ones; needs build/ (Release)

Each mutant is a small plausible bug (or a broken test input) with the tests that must catch
it. Prints one line per mutant (caught / MISSED, seconds) and exits 1 if any was missed.
Opt-in: it rebuilds once per mutant (~1 min each on 2 cores), so it is not part of CI.
Sources are restored from their text before the run (not from git), also on Ctrl-C.
"""
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
T = "build/tests/jamfam_tests"
FG = ["ctest", "--test-dir", "build", "-R", "cli_fault_graph"]
PY = ["ctest", "--test-dir", "build", "-R", "^python$"]
ED = ["/usr/bin/python3", "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_exact_density.py"]

# id, [(file, old, new), ...], command that must FAIL with the mutant, what it plants.
MUTANTS = [
    ("rattler-rule", [("src/jamfam/network/network.cpp", "z[k] < D + 1", "z[k] < D")],
     [T, "rattler rule*"], "a particle with exactly D contacts kept in the backbone"),
    ("abs-min-force", [("src/jamfam/network/network.cpp", "cert.min_force = std::min(cert.min_force, c.force);",
                        "cert.min_force = std::min(cert.min_force, std::abs(c.force));")],
     [T, "certificate: an isostatic network with a negative force*"], "negative forces pass the certificate"),
    ("fire-no-reset", [("src/jamfam/solvers/fire.cpp", "      s.v[k].setZero();\n", "")],
     [T, "[fire],[golden]"], "FIRE 2.0 without the velocity reset on an uphill step"),
    ("dedup-1e-6", [("src/jamfam/storage/catalogue.hpp", "kSamePhi = 1e-9;", "kSamePhi = 1e-6;")],
     [T, "catalogue: same key with phi apart*"], "catalogue dedup tolerance 1e-9 -> 1e-6"),
    ("pure-shear-lam", [("src/jamfam/protocols/protocol.cpp", "F(0, 0) = lam, F(1, 1) = 1.0 / lam;",
                         "F(0, 0) = 1.0 / lam, F(1, 1) = lam;")],
     [T, "pure-shear step*"], "protocol 3's strain map with lam and 1/lam swapped"),
    ("stencil-3d", [("src/jamfam/geometry/cell.cpp", "c < static_cast<int>(std::pow(3, D))",
                     "c < static_cast<int>(std::pow(3, D)) - 1")],
     [T, "cell list finds exactly the pairs of the all-images search (N up to 1024) - 3"], "one bin dropped from the cell-list stencil (3D instance)"),
    ("predictor-sign", [("families/continuation.cpp", "+ (gamma - from.c.gamma) * from.t", "- (gamma - from.c.gamma) * from.t")],
     [T, "the predictor follows the tangent*"], "continuation predictor with the wrong sign"),
    ("self-stress-scale", [("src/jamfam/network/network.cpp", "net.contacts[c].force = f[c];",
                            "net.contacts[c].force = f[c] * (1 + 1e-6);")],
     [T, "[stability]"], "forces off by 1e-6 (positive, so the certificate cannot see it)"),
    ("newton-chord", [("src/jamfam/network/network.cpp", "    if (lu.factorise(J) != LuStatus::Ok || lu.solve(g, du) != LuStatus::Ok) {",
                       "    if ((it == 0 && lu.factorise(J) != LuStatus::Ok) || lu.solve(g, du) != LuStatus::Ok) {")],
     [T, "Newton converges quadratically*"], "Newton as a chord method (Jacobian of the first iterate)"),
    ("hyperstatic-count", [("src/jamfam/network/self_stress.cpp", "out.n_self_stresses = static_cast<int>(k) + 1;",
                            "out.n_self_stresses = static_cast<int>(k);")],
     [T, "[hyperstatic]"], "self-stress count without the pressure-bearing one"),
    ("hyperstatic-refused", [("src/jamfam/network/network.cpp", "    cert.hyperstatic = true;\n",
                              "    return fail(\"hyperstatic\");\n")],
     [T, "[hyperstatic]"], "hyperstatic packings refused again (the version-3 behaviour)"),
    ("hypostatic-unchecked", [("src/jamfam/network/network.cpp", "  if (cert.n_contacts < out.net.isostatic_count())\n",
                               "  if (false)\n")],
     [T, "certificate: a separated contact*"], "hypostatic networks handed to Newton"),
    ("event-unlocated", [("families/continuation.cpp", "it < p.event_max_iterations && (std::abs(hi - lo) > p.event_tol", "it < 3 && (std::abs(hi - lo) > p.event_tol"),
                         ("families/continuation.cpp", "if (std::abs(hi - lo) > p.event_tol && std::abs(flo) > p.event_zero) return std::nullopt;", "")],
     [T, "continuation with a step far larger*"], "events taken after 3 root-finding iterations"),
    ("fit-constant", [("families/trace.cpp", "f.A = fit.A,", "f.A = 0 * fit.A,")],
     [T, "trace a catalogue*"], "a stored parabola with A = 0 (a constant)"),
    ("p2-no-bisection", [("src/jamfam/protocols/protocol.cpp", "    while (v > q.v_high || v < q.v_low) {  // until the V/N window",
                          "    while (false) {")],
     [T, "protocol 2 jams at the strain*"], "protocol 2 without the strain bisection of the last step"),
    ("check-pressure", [("src/jamfam/storage/check.cpp", 'problem("pressure differs");', "(void)0;")],
     [T, "check certifies a fresh record*"], "check no longer compares the pressure"),
    ("check-rattlers", [("src/jamfam/storage/check.cpp", 'problem("rattlers differ from the re-derived rattlers");', "(void)0;")],
     [T, "check certifies a fresh record*"], "check no longer compares the rattlers"),
    ("mirror-unmirrored", [("src/jamfam/storage/packing_io.cpp", "  for (auto& x : c.x) x[0] = -x[0];\n  c.gamma = gamma_partner;",
                            "  c.gamma = gamma_partner;")],
     ["ctest", "--test-dir", "build", "-R", "cli_enumerate|mirrored_key"], "mirrored_key without the mirror"),
    ("resume-from-scratch", [("enumerate/enumerate.cpp", "      if (done.count(s))\n", "      if (false)\n")],
     ["ctest", "--test-dir", "build", "-R", "cli_enumerate"], "enumerate reruns seeds already committed"),
    ("merge-no-failures", [("src/jamfam/storage/catalogue.cpp",
                            "    rest.push_back(std::move(r));\n  }\n  insert_rows(first);", "  }\n  insert_rows(first);")],
     ["ctest", "--test-dir", "build", "-R", "cli_enumerate"], "merge drops the failures table (2D shards)"),
    ("io-exit-code", [("app/cli.hpp", "if (!in) throw ExitError{4, \"cannot open '\"", "if (!in) throw ExitError{2, \"cannot open '\"")],
     ["ctest", "--test-dir", "build", "-R", "cli_bad_input"], "an unreadable input reported as bad input (exit 2, not 4)"),
    ("fast-is-bisection", [("src/jamfam/protocols/protocol.cpp", "if (p.finish == Finish::Fast && jammed",
                            "if (false && p.finish == Finish::Fast && jammed")],
     [T, "fast finish and full bisection agree*"], "the fast finish never taken"),
    ("finder-estimate", [("src/jamfam/protocols/onset_finder.cpp", "    res.phi_estimate = r.phi_fire;", "    res.phi_estimate = res.onset.phi;")],
     [T, "the three onset finders*"], "the FIRE finders report phi_J as their estimate"),
    ("loop-names-law", [("src/jamfam/geometry/pair_loops.hpp", "const auto d = Law::eval_inv(rn, inv_a * pp.inv_shat_ij);",
                         "const auto d = HarmonicPair::eval_inv(rn, inv_a * pp.inv_shat_ij);")],
     [T, "[pair-law]"], "the energy loop names the harmonic law instead of its Law parameter"),
    ("check-default-params", [("src/jamfam/storage/check.cpp", "return check_packing_with<D>(record, rederive_params(record), tol);",
                               "return check_packing_with<D>(record, RederiveParams{}, tol);")],
     [T, "check re-derives a record with the params recorded*"], "check ignores the params a record was made with"),
    ("params-nested-unchecked", [("src/jamfam/base/params.hpp", "  params_validate(p, prefix + name + \".\");", "  (void)p, (void)name;")],
     [T, "[params]"], "nested Params are not validated"),
    # Hardening, round 2 (issue 32): each fix undone, caught by tests/cli_fault_graph_test.sh.
    ("outputset-no-inputs", [("src/jamfam/base/output_file.hpp", ": inputs_(std::move(inputs)) {}", "{ (void)inputs; }")],
     FG, "a directory output writes through a link to its catalogue"),
    ("family-orphan-deref", [("families/family_store.cpp", "    if (it == by.end())\n      throw CorruptError(",
                              "    if (false)\n      throw CorruptError(")], FG, "a row of a missing family dereferenced"),
    ("family-no-points", [("families/family_store.cpp", 'if (f.end_low != "trace-error" && f.points.size() < 2)\n        throw',
                           "if (false)\n        throw")], FG, "a family without points read as a curve"),
    ("paths-start-unchecked", [("families/explore.cpp", "if (it == packing_gamma.end())\n            throw",
                                "if (false)\n            throw")], FG, "paths reads the gamma of a packing not stored"),
    ("writer-lock-noop", [("families/family_store.cpp", "  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {", "  if (false) {")],
     FG, "two family writers at once"),
    ("check-no-family-tables", [("app/cmd/check.cpp", "const auto fam_problems = family_table_problems(cat, fp);",
                                 "const std::vector<std::string> fam_problems;")], FG, "check skips the family tables"),
    ("check-no-duplicates", [("families/family_check.cpp", "if (std::abs(v[a]->gamma_min - v[b]->gamma_min) <= p.range_tol &&",
                              "if (false &&")], FG, "check misses a family stored twice"),
    ("check-middle-only", [("families/family_check.cpp", "if (!(g > f.gamma_min + p.range_tol && g < f.gamma_max - p.range_tol)) continue;",
                            "if (!(g > f.gamma_min + p.range_tol && g < f.gamma_max - p.range_tol) || "
                            "std::abs(g - 0.5 * (f.gamma_min + f.gamma_max)) > 0.02) continue;")],
     FG, "check re-derives a family near its middle only"),
    ("wal-left", [("src/jamfam/storage/catalogue.cpp", "impl->writer = !read_only;", "impl->writer = false;")],
     FG, "a writer closes without folding the write-ahead log"),
    ("plan-fifo", [("families/explore_work.cpp", "!std::filesystem::is_regular_file(st))\n    throw IoError(\"explore plan",
                    "false)\n    throw IoError(\"explore plan")], FG, "a FIFO read as a plan (blocks)"),
    ("integer-clamped", [("app/main.cpp", "&& !cli::plain_integer(r)", "&& false")], FG, "integer options clamped by CLI11"),
    ("help-full-ok", [("app/main.cpp", "    if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout)) {\n      std::cerr",
                       "    if (false) {\n      std::cerr")], FG, "--help > /dev/full exits 0"),
    ("dangling-link-replaced", [("src/jamfam/base/output_file.cpp", "  target_ = follow_links(target);",
                                 "  target_ = fs::is_symlink(fs::symlink_status(target, ec)) ? fs::weakly_canonical(target, ec) : target;")],
     FG, "-o a dangling symlink replaces the link"),
    ("csv-copy-file", [("app/cmd/families.cpp", "if (!csvdir.empty() && !fs::equivalent(csvdir, outdir, ec))", "if (!csvdir.empty())"),
                       ("app/cmd/families.cpp", "copies.open(fs::path(csvdir) / f) << in.rdbuf();",
                        "fs::copy_file(fs::path(outdir) / f, fs::path(csvdir) / f, fs::copy_options::overwrite_existing);")],
     FG, "families --csv copies with copy_file (through links, and onto itself)"),
    ("meta-unchecked", [("src/jamfam/storage/catalogue.cpp", 'if (sdim != "2" && sdim != "3")\n    throw', "if (false)\n    throw"),
                        ("src/jamfam/storage/catalogue.cpp", "if (!is_valid_particle_count(fN))\n    throw", "if (false)\n    throw")],
     FG, "impossible meta values read as numbers"),
    ("params-mixed", [("families/trace.cpp", "    if (was != want)\n      throw InvalidArgument(std::string(what)",
                       "    if (false)\n      throw InvalidArgument(std::string(what)")], FG, "families traced with two continuation param sets"),
    ("plan-items-unchecked", [("families/explore_work.cpp", "      check_item_input(it, plan.dim, plan.N, where);\n", "")],
     FG, "malformed plan items computed (exit 5, results files)"),
    ("results-unchecked", [("families/explore_work.cpp", "      if (!ok)\n        throw FormatError(\"explore results '\"",
                            "      if (false)\n        throw FormatError(\"explore results '\"")], FG, "garbage continuations decoded"),
    ("outputset-per-file", [("src/jamfam/base/output_file.cpp", "  for (const auto& f : files_) f->finish();\n  for (const auto& f : files_) f->publish();",
                             "  for (const auto& f : files_) f->commit();")], FG, "a set renamed file by file (a full disk leaves part of it)"),
    ("empty-catalogue-left", [("src/jamfam/storage/catalogue.cpp", "if (create && !existed && fs::exists(path, ec) && fs::file_size(path, ec) == 0) {",
                               "if (false) {")], FG, "a 0-byte catalogue left by a failed create"),
    ("results-file-left", [("families/explore_work.cpp", "if (!existed && std::filesystem::exists(out_path, ec)) {", "if (false) {")],
     FG, "an empty results file left by a failed explore-work"),
    ("merge-protocols", [("enumerate/enumerate.cpp", "      } else if (was != proto) {", "      } else if (false) {")],
     FG, "catalogues of two protocols merged"),
    ("merge-cells", [("enumerate/enumerate.cpp", "      if (a != b)\n        throw InvalidArgument(\"merge: '\"", "      if (false)\n        throw InvalidArgument(\"merge: '\"")],
     FG, "one cell merged under two gammas"),
    ("theory-status", [("theory/theory_tables.cpp", 'if (f[status] != "certified" && f[status] != "failed")', "if (false)")],
     FG, "a p1 status ensemble does not write, read as a failure"),
    ("theory-nan", [("theory/theory_tables.cpp", 'if (f[status] == "certified" && !std::isfinite(phi))', "if (false)")],
     FG, "a certified p1 row without phi_J ignored"),
    ("stats-all-failed", [("enumerate/catalogue_stats.cpp", "  if (packings.empty()) phi_lo = phi_hi = 0.5;", "")],
     FG, "stats on a catalogue of failures only"),
    ("shard-sloppy", [("app/cli.hpp", 'text.find_first_not_of("0123456789/") != std::string::npos', "false")],
     FG, "--shard ' 1/2' and '+1/2' accepted"),
    ("gamma-trailing-comma", [("app/cli.hpp", "if (!spec.empty() && spec.back() == ',') throw", "if (false) throw")],
     FG, "--gamma '0.1,' accepted"),
    ("gamma-too-fine", [("app/cli.hpp", "if (std::abs(canon(v) - v) > 1e-13 * std::max(1.0, std::abs(v)))", "if (false)")],
     FG, "--gamma 5e-13 stored as 1e-12"),
    ("vertex-merge-phi", [("families/family_tables.cpp", "if (dg < 1e-9 && std::abs(end_phi(eg) - end_phi(e)) < 1e-9)",
                           "if (dg < 1e-9 && std::abs(end_phi(eg) - end_phi(e)) < 1e-7)")],
     [T, "two families' ends are one vertex*"], "graph vertices merged to 1e-7 in phi"),
    ("vertex-merge-gamma", [("families/family_tables.cpp", "if (dg < 1e-9 && std::abs(end_phi(eg) - end_phi(e)) < 1e-9)",
                             "if (dg < 1e-13 && std::abs(end_phi(eg) - end_phi(e)) < 1e-9)")],
     [T, "two families' ends are one vertex*"], "graph vertices merged only to 1e-13 in gamma"),
    ("rattler-vertex-any", [("families/continuation.cpp", 'detail.rfind("rattler", 0) == 0 &&\n          detail.find(" caged by (") != std::string::npos)',
                             "true)")],
     [T, "is_graph_vertex*"], "an inexact rattler-cage end counted as a vertex"),
    ("lone-vertex-dropped", [("families/explore.cpp", "        if (fails.empty())  // a lone vertex", "        if (false)  // a lone vertex")],
     [T, "explore reports a lone vertex*"], "a lone vertex's expansion error dropped"),
    ("force-zero-names-max", [("families/continuation.cpp", "std::min_element(at->f.data(), at->f.data() + at->f.size())",
                               "std::max_element(at->f.data(), at->f.data() + at->f.size())")],
     [T, "ends: force zero within 1e-10*"], "a force-zero end names the contact with the largest force"),
    ("utf8-raw", [("enumerate/catalogue_stats.cpp", "summary[\"catalogue\"] = utf8_text(cat.path());",
                   "summary[\"catalogue\"] = cat.path();")], FG, "a non-UTF-8 catalogue path dumped raw (exit 5)"),
    ("plan-link-removed", [("families/explore.cpp", "std::filesystem::remove(std::filesystem::canonical(work->plan));",
                            "std::filesystem::remove(work->plan);")], FG, "--plan LINK: the link removed, not its plan"),
    ("duplicates-kept", [("families/trace.cpp", "const long removed = remove_duplicate_families(cat);",
                          "const long removed = 0;")], FG, "a family stored twice left in place by trace"),
    ("py-columns-swapped", [("python/jamfam/__init__.py", 'names = ("gamma", "phi", "dphi_dgamma", "sxy_over_p", "tau_over_p", "min_force", "min_gap")',
                             'names = ("gamma", "phi", "dphi_dgamma", "tau_over_p", "sxy_over_p", "min_force", "min_gap")')],
     PY, "Family's sxy_over_p and tau_over_p columns swapped"),
    ("py-links-self", [("python/jamfam/__init__.py", "network_key=k, direction=dr, is_self=bool(i))",
                        "network_key=k, direction=dr, is_self=not bool(i))")], PY, "Family.links with is_self inverted"),
    ("ed-hermite", [("scripts/exact_density.py", "h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2",
                     "h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 + t**2")],
     ED, "exact_density: a wrong Hermite basis function"),
    ("ed-overlap", [("scripts/exact_density.py", "phi - out[-1][1] <= TOL_PHI:", "phi - out[-1][1] < 0:")],
     ED, "exact_density: one packing on two families counted twice"),
    ("ed-period", [("scripts/exact_density.py", "if min(abs(g - h), 1 - abs(g - h)) < TOL_GAMMA_MIN", "if abs(g - h) < TOL_GAMMA_MIN")],
     ED, "exact_density: family identity not modulo the period"),
    ("ed-chao1", [("scripts/exact_density.py", "f1 * (f1 - 1) / 2 if f2 == 0 else f1 * f1 / (2 * f2)", "f1 * (f1 - 1) / 2 if f2 == 0 else f1 * f1 / f2")],
     ED, "exact_density: Chao1 without the factor 2"),
    # Broken test inputs: each must make its own test fail for the reason the test names.
    ("wrong-network-noop", [("tests/test_stability.cpp", "wrong.contacts[0] = Contact<D>{q.i, q.j, q.n, 0.0};",
                             "wrong.contacts[0] = wrong.contacts[0];")],
     [T, "Newton started from a wrong network*"], "the 'wrong' network is the right one (no swap)"),
    ("dt-unpinned", [("tests/test_stability.cpp", "p.fire.dt_min = dt;", "p.fire.dt_min = 0.01;")],
     [T, "FIRE with a time step far too large*"], "the pinned-dt runs may adapt after all"),
    ("ipopt-tol-fine", [("tests/test_stability.cpp", "loose.tol = 1e-4;", "loose.tol = 1e-12;")],
     [T, "Ipopt from degenerate and infeasible starts*"], "the 'loose' Ipopt tolerance is the default"),
    ("newton-other-packing", [("tests/test_network.cpp", "c.x[k] = r.fire_packing.x[N - 1 - k] + cell.lattice(m) + t;",
                               "c.x[k] = r.fire_packing.x[N - 1 - k] + cell.lattice(m) + t + Vec<D>::Constant(k == 0 ? 2e-3 : 0.0);")],
     [T, "Newton from a relabelled*"], "the relabelled input is another configuration"),
    ("wrong-threshold", [("src/jamfam/network/network.cpp", "if (!(cert.min_gap > certp.gap_tol))", "if (false)")],
     [T, "certificate: a separated contact*"], "an overlapping rattler passes the certificate"),
    ("emit-unjoined", [("src/jamfam/base/parallel.hpp", "        for (auto& t : pool) t.join();\n        throw;\n", "        throw;\n")],
     [T, "run_ordered rethrows*"], "an exception from emit leaves joinable threads (std::terminate)"),
    # The landscape walk (issue 33): families/walk.cpp, tests/test_walk.cpp, tests/cli_walk_test.sh.
    ("walk-multiplier-solve", [("families/walk.cpp", "f.solve(sys.self_stress_rhs(cfg.cell(), cfg.a), y, true)",
                                "f.solve(sys.self_stress_rhs(cfg.cell(), cfg.a), y, false)")],
     [T, "[walk]"], "the multipliers from J instead of J^T (not the self-stress)"),
    ("walk-up-only", [("families/walk.cpp", "for (const auto* set : {&up, &down})", "for (const auto* set : {&up})")],
     [T, "[closure]"], "the vertex walk follows rising edges only"),
    ("walk-no-cage", [("families/walk.cpp", "      return cage_vertex(lo, e, p, out);\n",
                       "      return fail(EdgeStatus::RattlerCage, \"cage\");\n")],
     [T, "walk: a rattler whose cage*"], "a closing rattler cage ends the edge instead of making a vertex"),
    ("walk-stores-seeded", [("families/walk_store.cpp", "      if (seeded.count(c.keys[k])) {", "      if (false) {")],
     ["ctest", "--test-dir", "build", "-R", "cli_walk"], "the walk stores seeded packings again"),
    ("walk-no-degenerate-test", [("families/walk.cpp", "  if (!(ratio >= singular_tol))", "  if (false)")],
     [T, "walk: a square network with a floppy*"], "a singular square network taken for a vertex (KLU's rcond only)"),
    ("walk-skip-wrong-edge", [("families/walk.cpp", "followed.insert(edge_key(w, w.closed));",
                               "followed.insert(edge_key(w, std::vector<int>{0}));")],
     [T, "walk: the closure is the same*"], "the edge recorded at the vertex reached is not the one followed"),
]


def run(cmd):
    return subprocess.run(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode


def main(argv):
    chosen = [m for m in MUTANTS if not argv or m[0] in argv]
    missed = []
    # Baseline: every command must pass on the unmutated code and (Catch) match some test.
    run(["cmake", "--build", "build", "-j2"])
    for mid, _, cmd, _ in chosen:
        base = cmd + ["-w", "NoTests"] if cmd[0] == T else cmd
        if run(base) != 0:
            raise SystemExit(f"mutant {mid}: its test command fails (or matches no test) without the mutant: {base}")
    for mid, edits, cmd, what in chosen:
        saved = {}
        t0 = time.time()
        try:
            for f, old, new in edits:
                path = ROOT / f
                text = saved.setdefault(f, path.read_text())
                cur = path.read_text()
                if cur.count(old) != 1:
                    raise SystemExit(f"mutant {mid}: '{old[:60]}' occurs {cur.count(old)} times in {f}")
                path.write_text(cur.replace(old, new))
            if run(["cmake", "--build", "build", "-j2"]) != 0:
                print(f"{mid:22s} caught by the compiler ({what})")
                continue
            rc = run(cmd)
            verdict = "caught" if rc != 0 else "MISSED"
            if rc == 0:
                missed.append(mid)
            print(f"{mid:22s} {verdict:7s} {time.time() - t0:5.0f} s  {what}  [{' '.join(cmd[1:])}]", flush=True)
        finally:
            for f, text in saved.items():
                (ROOT / f).write_text(text)
    run(["cmake", "--build", "build", "-j2"])
    print(f"{len(chosen) - len(missed)} of {len(chosen)} mutants caught" + (f"; missed: {' '.join(missed)}" if missed else ""))
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
