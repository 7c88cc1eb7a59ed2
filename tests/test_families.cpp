#include <sqlite3.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <map>
#include <set>
#include <tuple>

#include "continuation.hpp"
#include "enumerate.hpp"
#include "explore.hpp"
#include "family_store.hpp"
#include "family_tables.hpp"
#include "helpers.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/catalogue.hpp"
#include "jamfam/storage/packing.hpp"
#include "trace.hpp"

using namespace jamfam;
namespace fs = std::filesystem;

namespace {
// Exact onsets at gamma for seeds [0, n) (N = 6: many seeds share packings).
template <int D = 2>
std::vector<Onset<D>> onsets(int N, double gamma, int n) {
  std::vector<Onset<D>> out;
  for (int s = 0; s < n; ++s) {
    auto r = protocol1<D>(N, gamma, s, Protocol1Params{});
    // Families are traced from isostatic onsets; a hyperstatic one is a vertex of the graph.
    if (r.certified && !r.onset.cert.hyperstatic) out.push_back(r.onset);
  }
  // The loops over these onsets must check something: at least half the seeds give an
  // isostatic onset (3D N = 8: ~75 %).
  REQUIRE(2 * static_cast<int>(out.size()) >= n);
  return out;
}
// The smallest system of the dimension-generic tests: N = 6 disks; N = 8 spheres (the
// smallest 3D size with isostatic packings at most seeds; ~20 % are hyperstatic, skipped).
template <int D>
constexpr int kSmallN = D == 2 ? 6 : 8;
// The solution of `net` at gamma near `c` (Newton from c's positions).
template <int D>
Configuration<D> solve_at(Configuration<D> c, const ContactNetwork<D>& net, double gamma) {
  c.gamma = gamma;
  auto nr = newton_onset(c, net, NewtonParams{});
  REQUIRE(nr.status == NewtonStatus::Converged);
  c.x = nr.x;
  c.a = nr.a;
  return c;
}
}  // namespace

TEMPLATE_TEST_CASE_SIG(
    "slope identity d ln phi / d gamma = Sigma_xy / P at every point, and |slope| <= tau/P", "[families]",
    ((int D), D), 2, 3) {
  int checked = 0;
  for (const auto& on : onsets<D>(kSmallN<D>, 0.2, 12))
    for (int dir : {-1, 1}) {
      const auto br = trace_branch(on.cfg, on.net, dir, ContinuationParams{});
      REQUIRE_FALSE(is_failure(br.end));
      for (const auto& q : br.points) {
        REQUIRE(std::abs(q.dphi_dgamma / q.phi - q.sxy_over_p) <= 1e-8);
        REQUIRE(std::abs(q.dphi_dgamma / q.phi) <= q.tau_over_p + 1e-12);
        ++checked;
      }
    }
  REQUIRE(checked > 100);
}

TEMPLATE_TEST_CASE_SIG("tangent d phi / d gamma against finite differences of solutions", "[families][fd]",
                       ((int D), D), 2, 3) {
  for (const auto& on : onsets<D>(16, 0.1, 3)) {
    const auto br = trace_branch(on.cfg, on.net, +1, ContinuationParams{});
    const double h = 1e-6;
    const auto cp = solve_at(on.cfg, on.net, on.cfg.gamma + h),
               cm = solve_at(on.cfg, on.net, on.cfg.gamma - h);
    const double fd =
        (packing_fraction(D, cp.shat, cp.a, 1.0) - packing_fraction(D, cm.shat, cm.a, 1.0)) / (2 * h);
    REQUIRE(std::abs(br.points.front().dphi_dgamma) > 1e-6);
    REQUIRE(br.points.front().dphi_dgamma == Approx(fd).epsilon(1e-6));
  }
}

TEMPLATE_TEST_CASE_SIG(
    "continuation lands on protocol-1 packings found at another gamma (same key): phi to 1e-12", "[families]",
    ((int D), D), 2, 3) {
  const double g1 = 0.10, g2 = 0.13;
  const int seeds = D == 2 ? 60 : 300;  // 3D N = 8 has many more packings: more seeds to meet twice
  const auto A = onsets<D>(kSmallN<D>, g1, seeds), B = onsets<D>(kSmallN<D>, g2, seeds);
  std::map<std::string, const Onset<D>*> at2;
  for (const auto& o : B) at2[network_key(o.net, o.cfg.shat, g2)] = &o;
  int pairs = 0;
  std::set<std::string> done;
  for (const auto& o : A) {
    const std::string k = network_key(o.net, o.cfg.shat, g1);
    if (!at2.count(k) || done.count(k)) continue;
    done.insert(k);
    ContinuationParams p;
    p.gamma_span = g2 - g1;  // stop exactly at g2
    const auto br = trace_branch(o.cfg, o.net, +1, p);
    if (br.end != EndType::Period) continue;  // the family ends before g2
    REQUIRE(br.end_gamma == Approx(g2).margin(1e-15));
    REQUIRE(std::abs(br.end_phi - at2[k]->phi) <= 1e-12);
    ++pairs;
  }
  REQUIRE(pairs >= 5);
}

namespace {
// The links at a new-contact end by brute force: the hyperstatic network read off the end
// configuration, minus each contact in turn, its dense J factorised on its own (FullPivLU),
// forces J_k^-T b, tangent J_k^-1 (-dg/dgamma), and the dropped pair's constraint rate along
// it. `ambiguous` counts sub-networks too close to a threshold to compare (rcond in
// (1e-16, 1e-10), or a force within 1e-8 of zero), and the comparison skips those ends. The
// zero forces are the degenerate vertices (a force vanishes where the contact forms: a
// contact swap; measured: 21 sub-networks at 15 N = 6 ends, 18 at 11 N = 8 3D ends, all with a
// force of |f| < 3e-14), where which networks continue needs the next order (issue 15).
template <int D>
std::multiset<std::tuple<std::string, int, bool>> brute_force_links(const Configuration<D>& at,
                                                                    const ContactNetwork<D>& fam,
                                                                    int& ambiguous) {
  // N+ = the family's network and the backbone pair that closes (the smallest gap of a
  // backbone pair not in the network; it is zero to 1e-12 at the end).
  const Cell<D> cell = at.cell();
  ContactNetwork<D> plus = fam;
  double best = INFINITY;
  Contact<D> closing{};
  for (const auto& q : all_image_pairs<D>(cell, at.x, [&](int i, int j) { return at.sigma(i, j) * 1.01; })) {
    if (q.i == q.j || fam.rattler[q.i] || fam.rattler[q.j]) continue;
    bool in = false;
    for (const auto& c : fam.contacts) {
      bool opposite = c.i == q.j && c.j == q.i;
      for (int d = 0; d < D && opposite; ++d) opposite = c.n[d] == -q.n[d];
      in |= (c.i == q.i && c.j == q.j && c.n == q.n) || opposite;
    }
    const double g = q.r.norm() / at.sigma(q.i, q.j) - 1.0;
    if (!in && g < best) best = g, closing = {q.i, q.j, q.n, 0.0};
  }
  REQUIRE(std::abs(best) < 1e-11);
  plus.contacts.push_back(closing);
  const ContactSystem<D> sp(plus, at.shat);
  const Eigen::MatrixXd Jp(sp.jacobian(cell, at.x, at.a));
  const Eigen::VectorXd dgp = sp.dg_dgamma(cell, at.x);
  std::multiset<std::tuple<std::string, int, bool>> out;
  for (std::size_t k = 0; k < plus.contacts.size(); ++k) {
    ContactNetwork<D> nk = plus;
    nk.contacts.erase(nk.contacts.begin() + static_cast<long>(k));
    const ContactSystem<D> sk(nk, at.shat);
    const Eigen::MatrixXd Jk(sk.jacobian(cell, at.x, at.a));
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(Jk);
    if (lu.rcond() < 1e-10) {
      ambiguous += lu.rcond() > 1e-16;
      continue;
    }
    const Eigen::VectorXd f = lu.transpose().solve(sk.self_stress_rhs(cell, at.a));
    if (std::abs(f.minCoeff()) < 1e-8) {
      ++ambiguous;
      continue;
    }
    if (f.minCoeff() < 0) continue;
    const Eigen::VectorXd t = lu.solve(-sk.dg_dgamma(cell, at.x));
    const double rate = Jp.row(static_cast<long>(k)).dot(t) + dgp[static_cast<long>(k)];
    out.insert({network_key(nk, at.shat, at.gamma), rate > 0 ? 1 : -1, k + 1 == plus.contacts.size()});
  }
  return out;
}
}  // namespace

TEMPLATE_TEST_CASE_SIG(
    "links at new-contact ends (one solve) equal the brute force (each sub-network factorised)",
    "[families][links]", ((int D), D), 2, 3) {
  int ends = 0, compared = 0, ambiguous = 0;
  for (const auto& on : onsets<D>(kSmallN<D>, 0.3, 15))
    for (int dir : {-1, 1}) {
      const auto br = trace_branch(on.cfg, on.net, dir, ContinuationParams{});
      if (br.end != EndType::NewContact) continue;
      ++ends;
      int amb = 0;
      const auto bf = brute_force_links(br.end_cfg, on.net, amb);
      ambiguous += amb;
      if (amb) continue;
      std::multiset<std::tuple<std::string, int, bool>> fast;
      for (const auto& l : br.links) fast.insert({l.network_key, l.direction, l.is_self});
      REQUIRE(fast == bf);
      compared += static_cast<int>(bf.size());
    }
  CAPTURE(ends, compared, ambiguous);
  REQUIRE(ends >= 3);
  REQUIRE(compared >= 6);
}

TEMPLATE_TEST_CASE_SIG(
    "ends: force zero within 1e-10 or gap zero within 1e-12, and past the end not certified", "[families]",
    ((int D), D), 2, 3) {
  int force_ends = 0, gap_ends = 0;
  for (const auto& on : onsets<D>(kSmallN<D>, 0.3, 15))
    for (int dir : {-1, 1}) {
      const auto br = trace_branch(on.cfg, on.net, dir, ContinuationParams{});
      const auto& e = br.points.back();
      const double beyond = br.end_gamma + dir * 1e-6;
      // The end configuration is a valid packing state: no pair overlaps, rattlers included
      // (they are re-placed at the end, not left where they were at the last point).
      REQUIRE(min_noncontact_gap(br.end_cfg, on.net) >= -kTouchTol);
      if (br.end == EndType::ForceZero) {
        REQUIRE(std::abs(e.min_force) <= 1e-10);
        {
          // The contact the end names is the one whose force vanishes there: the smallest.
          Configuration<D> at = br.end_cfg;
          ContactNetwork<D> m = on.net;
          REQUIRE(solve_self_stress(at, m));
          const auto lo = std::min_element(m.contacts.begin(), m.contacts.end(),
                                           [](const auto& a, const auto& b) { return a.force < b.force; });
          REQUIRE(std::abs(lo->force) <= 1e-10);
          REQUIRE(br.end_detail ==
                  "contact (" + std::to_string(lo->i) + "," + std::to_string(lo->j) + ") force -> 0");
        }
        auto c = solve_at(br.end_cfg, on.net, beyond);
        ContactNetwork<D> n = on.net;
        REQUIRE(solve_self_stress(c, n));
        double fmin = 1;
        for (const auto& ct : n.contacts) fmin = std::min(fmin, ct.force);
        REQUIRE(fmin < 0);  // a contact would pull: not a jammed packing
        ++force_ends;
      } else if (br.end == EndType::NewContact) {
        REQUIRE(std::abs(e.min_gap) <= 1e-12);
        auto c = solve_at(br.end_cfg, on.net, beyond);
        REQUIRE(min_noncontact_gap(c, on.net) < -1e-12);  // the pair overlaps: not certified
        REQUIRE(br.links.size() >= 1);
        bool self = false;
        for (const auto& l : br.links) self |= l.is_self && l.direction == -dir;
        REQUIRE(self);  // the family itself continues back from its own end
        ++gap_ends;
      }
    }
  REQUIRE(force_ends >= 3);
  REQUIRE(gap_ends >= 3);
}

TEMPLATE_TEST_CASE_SIG(
    "mirror and period: the family of the mirrored / shifted packing is the mirrored / shifted curve",
    "[families][invariance]", ((int D), D), 2, 3) {
  for (const auto& on : onsets<D>(kSmallN<D>, 0.15, 4)) {
    const ContinuationParams p;
    const auto up = trace_branch(on.cfg, on.net, +1, p);
    // Mirror: x -> -x, gamma -> -gamma; the +gamma branch becomes the -gamma branch.
    auto m = on.cfg;
    m.gamma = -on.cfg.gamma;
    for (auto& x : m.x) x[0] = -x[0];
    const auto mo = exact_onset(m, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    REQUIRE(mo.cert.certified);
    const auto down = trace_branch(mo.cfg, mo.net, -1, p);
    REQUIRE(to_string(down.end) == to_string(up.end));
    REQUIRE(down.end_gamma == Approx(-up.end_gamma).margin(1e-11));
    REQUIRE(down.end_phi == Approx(up.end_phi).margin(1e-12));
    // Period: the same positions at gamma + 1.
    auto s = on.cfg;
    s.gamma += 1.0;
    const auto so = exact_onset(s, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    const auto up1 = trace_branch(so.cfg, so.net, +1, p);
    REQUIRE(up1.end_gamma == Approx(up.end_gamma + 1.0).margin(1e-11));
    REQUIRE(up1.end_phi == Approx(up.end_phi).margin(1e-12));
  }
}

TEMPLATE_TEST_CASE_SIG("step control: a 10x smaller max step gives the same ends to 1e-11", "[families]",
                       ((int D), D), 2, 3) {
  for (const auto& on : onsets<D>(kSmallN<D>, 0.25, 6))
    for (int dir : {-1, 1}) {
      ContinuationParams coarse, fine;
      fine.max_step = coarse.max_step / 10;
      fine.initial_step = coarse.initial_step / 10;
      const auto a = trace_branch(on.cfg, on.net, dir, coarse), b = trace_branch(on.cfg, on.net, dir, fine);
      REQUIRE(to_string(a.end) == to_string(b.end));
      REQUIRE(std::abs(a.end_gamma - b.end_gamma) <= 1e-11);
      REQUIRE(std::abs(a.end_phi - b.end_phi) <= 1e-11);
      REQUIRE(b.points.size() > a.points.size());
    }
}

TEMPLATE_TEST_CASE_SIG("the predictor follows the tangent: a family costs < 10 steps per max_step of length",
                       "[families]", ((int D), D), 2, 3) {
  // A predictor u + h t with t = du/dgamma leaves an O(h^2) residual; a wrong one (sign,
  // scale) leaves O(h), and step control then shortens the steps, although the corrector
  // still lands on the same curve and ends. Measured over these 12 branches: 5.7 (D = 2) and
  // 6.7 (D = 3) accepted steps per max_step of family length (steps include the event
  // location solves); with the predictor's sign flipped, 16 and 22.
  long steps = 0;
  double ideal = 0;
  for (const auto& on : onsets<D>(kSmallN<D>, 0.25, 6))
    for (int dir : {-1, 1}) {
      const auto b = trace_branch(on.cfg, on.net, dir, ContinuationParams{});
      steps += b.steps;
      ideal += std::ceil(std::abs(b.end_gamma - on.cfg.gamma) / ContinuationParams{}.max_step);
    }
  REQUIRE(ideal >= 40);
  CAPTURE(steps, ideal);
  REQUIRE(steps < 10 * ideal);
}

TEMPLATE_TEST_CASE_SIG(
    "trace a catalogue: one family for seeds on the same family, resumable, parabola fitted",
    "[families][catalogue]", ((int D), D), 2, 3) {
  const fs::path dir =
      fs::temp_directory_path() / ("jamfam_fam" + std::to_string(D) + "_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "c.sqlite").string();
  {
    auto cat = Catalogue::open(path, D, kSmallN<D>, true);
    EnumerateParams ep;
    ep.N = kSmallN<D>;
    ep.dim = D;
    ep.gammas = {0.3, 0.32};
    ep.seed_lo = 0;
    ep.seed_hi = D == 2 ? 80 : 300;
    enumerate(cat, ep, [](const EnumerateProgress&) {});
    const auto first = trace_catalogue(cat, TraceParams{}, [](const TraceProgress&) {});
    REQUIRE(first.failures == 0);
    REQUIRE(first.families > 0);
    // Packings at 0.3 and 0.32 with the same key on one curve are one family.
    REQUIRE(first.families < static_cast<long>(cat.packings().size()));
    // Every isostatic packing is on a family; the hyperstatic ones are vertices, on none.
    long hyper = 0;
    for (const auto& r : cat.packings()) hyper += r.hyperstatic ? 1 : 0;
    REQUIRE(first.vertices == hyper);
    REQUIRE(static_cast<long>(family_members(cat).size()) ==
            static_cast<long>(cat.packings().size()) - hyper);
    if constexpr (D == 3) REQUIRE(hyper > 0);  // 3D N = 8: about a quarter of the seeds
    const auto again = trace_catalogue(cat, TraceParams{}, [](const TraceProgress&) {});
    REQUIRE(again.families == 0);
    int fitted = 0;
    std::vector<double> ratios;  // fit_max_residual / phi span
    for (const auto& f : read_families(cat)) {
      REQUIRE(f.points.size() >= 2);
      REQUIRE(f.gamma_min <= f.gamma_max);
      fitted += f.fit_ok;
      REQUIRE(f.snapshots.size() >= 2);  // positions at the ends (and at the stride), D-vectors
      REQUIRE(nlohmann::json::parse(f.snapshots.front().second)["positions"][0].size() == D);
      if (!f.fit_ok) continue;
      // The stored parabola phi = A (gamma - gamma0)^2 + phi0 reproduces the stored points to
      // its stated max residual (recomputed here), and that residual is small against the
      // family's own phi span: a constant misses by >= span / 2, a line through a parabola's
      // vertex by ~span / 4.
      double worst = 0;
      for (const auto& q : f.points)
        worst = std::max(worst, std::abs(f.A * (q.gamma - f.gamma0) * (q.gamma - f.gamma0) + f.phi0 - q.phi));
      REQUIRE(worst == Approx(f.fit_max_residual).epsilon(1e-6).margin(1e-15));
      const double span = f.phi_max - f.phi_min;
      if (span > 1e-6) {
        // A constant misses any curve by >= 0.5 span; worst measured 0.046 span (D = 2, 35
        // families), 0.106 (D = 3, 316 families; the worst 3D arcs are not quite parabolic).
        REQUIRE(f.fit_max_residual <= 0.25 * span);
        ratios.push_back(f.fit_max_residual / span);
      }
    }
    REQUIRE(fitted > 0);
    // Typical families are fitted far better: median 0.009 span (D = 2), 0.0018 (D = 3)
    // measured; a straight line along a monotone parabolic arc misses by 0.125 span.
    REQUIRE(ratios.size() >= 10);
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    REQUIRE(ratios[ratios.size() / 2] < 0.02);
  }
  fs::remove_all(dir);
}

TEST_CASE("catalogue schema 1 is migrated to the current schema on open, keeping its packings",
          "[catalogue][families]") {
  const fs::path dir = fs::temp_directory_path() / ("jamfam_mig_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "v1.sqlite").string();
  {
    auto cat = Catalogue::open(path, 2, 6, true);
    const Protocol1Params pp;
    cat.insert({run_seed(6, 0.1, 0, pp, to_json(pp))});
  }
  sqlite3* db = nullptr;  // make it a version-1 file: no family tables
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  REQUIRE(sqlite3_exec(db,
                       "DROP TABLE families; DROP TABLE family_points; DROP TABLE family_links; DROP TABLE "
                       "family_members; DROP TABLE family_snapshots; DROP TABLE family_keys;"
                       "UPDATE meta SET value='1' WHERE key='schema_version'",
                       nullptr, nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(db);
  {
    auto cat = Catalogue::open(path, 2, 6, false);
    REQUIRE(cat.packings().size() == 1);
    REQUIRE(read_families(cat).empty());
  }
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT value FROM meta WHERE key='schema_version'", -1, &st, nullptr);
  REQUIRE(sqlite3_step(st) == SQLITE_ROW);
  REQUIRE(std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, 0))) ==
          std::to_string(kCatalogueSchema));
  sqlite3_finalize(st);
  sqlite3_close(db);
  fs::remove_all(dir);
}

namespace {
std::string meta_value(const std::string& path, const std::string& key) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, ("SELECT value FROM meta WHERE key='" + key + "'").c_str(), -1, &st, nullptr);
  std::string v =
      sqlite3_step(st) == SQLITE_ROW ? reinterpret_cast<const char*>(sqlite3_column_text(st, 0)) : "";
  sqlite3_finalize(st);
  sqlite3_close(db);
  return v;
}
}  // namespace

TEST_CASE("catalogue schema 2: read-only readers refuse its families with a hint, writers migrate it",
          "[catalogue][families]") {
  const fs::path dir = fs::temp_directory_path() / ("jamfam_mig2_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "v2.sqlite").string();
  {
    auto cat = Catalogue::open(path, 2, 6, true);
    EnumerateParams ep;
    ep.N = 6, ep.seed_hi = 20, ep.gammas = {0.1};
    enumerate(cat, ep, [](const EnumerateProgress&) {});
    trace_catalogue(cat, TraceParams{}, [](const TraceProgress&) {});
  }
  const auto n_packings = Catalogue::open_read_only(path).packings().size();
  const auto n_families = read_families(Catalogue::open_read_only(path), false).size();
  REQUIRE(n_families > 0);
  sqlite3* db = nullptr;  // make it a version-2 file: no window keys, no identity columns
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  REQUIRE(sqlite3_exec(db,
                       "DROP TABLE family_keys; ALTER TABLE families DROP COLUMN probe_gamma; ALTER TABLE "
                       "families DROP COLUMN probe_phi; ALTER TABLE families DROP COLUMN mirror_key; ALTER "
                       "TABLE families DROP COLUMN mirror_family_id; "
                       "UPDATE meta SET value='2' WHERE key='schema_version'",
                       nullptr, nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(db);
  REQUIRE_THROWS_WITH(
      read_families(Catalogue::open_read_only(path)),
      Catch::Matchers::Contains("schema version 2") && Catch::Matchers::Contains("jamfam trace"));
  {
    auto cat = Catalogue::open(path, 2, 6, false);  // a writer migrates: the old families are removed
    REQUIRE(cat.packings().size() == n_packings);
    REQUIRE(read_families(cat).empty());
    REQUIRE(family_members(cat).empty());
    trace_catalogue(cat, TraceParams{}, [](const TraceProgress&) {});
    REQUIRE(read_families(cat, false).size() == n_families);
  }
  REQUIRE(meta_value(path, "schema_version") == std::to_string(kCatalogueSchema));
  REQUIRE(meta_value(path, "v2_families_removed") == std::to_string(n_families));
  fs::remove_all(dir);
}

TEMPLATE_TEST_CASE_SIG("a corrector that cannot converge is reported as a failure, not as an end",
                       "[families]", ((int D), D), 2, 3) {
  const auto on = onsets<D>(kSmallN<D>, 0.2, 2).front();
  ContinuationParams p;
  p.corrector.residual_tol = 1e-18;  // below round-off: never met
  p.min_step = p.initial_step;       // the first failure is final
  const auto br = trace_branch(on.cfg, on.net, +1, p);
  REQUIRE(is_failure(br.end));
  REQUIRE(br.end == EndType::NewtonFailure);
}

TEST_CASE("a FamilyRecord round-trips through the catalogue's family tables, field for field",
          "[catalogue][families]") {
  const fs::path dir = fs::temp_directory_path() / ("jamfam_famrec_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "c.sqlite").string();
  FamilyRecord f;
  f.network_key = "k;test";
  f.start_packing_id = 7;
  f.gamma_min = 0.1, f.gamma_max = 0.4, f.phi_min = 0.6, f.phi_max = 0.7;
  f.end_low = "force-zero", f.end_high = "new-contact", f.detail_low = "contact 3",
  f.detail_high = "pair (1, 2)";
  f.fit_ok = true;
  f.A = 0.8, f.gamma0 = 0.25, f.phi0 = 0.68, f.fit_rms = 1e-5, f.fit_max_residual = 3e-5;
  f.sigma_A = 0.01, f.sigma_gamma0 = NAN, f.sigma_phi0 = 2e-6;  // NAN is stored as NULL, read back as NAN
  f.params = R"({"max_step":0.01})", f.end_low_record = "{}", f.end_high_record = R"({"N":6})";
  f.points = {{0.1, 0.6, 0.5, 0.01, 0.02, 1e-3, 1e-4}, {0.4, 0.7, -0.5, 0.03, 0.04, 2e-3, 2e-4}};
  f.links = {{"low", 0.1, "k;other", -1, false}, {"high", 0.4, "k;test", 1, true}};
  f.members = {7, 9};
  f.snapshots = {{0.1, R"({"gamma":0.1})"}, {0.4, R"({"gamma":0.4})"}};
  f.window_keys = {{0, "k;test"}, {1, "k;test-1"}};
  f.probe_gamma = 0.25, f.probe_phi = 0.65, f.mirror_key = "k;mirror";
  {
    auto cat = Catalogue::open(path, 2, 6, true);
    f.id = add_family(cat, f);
  }
  const auto cat = Catalogue::open_read_only(path);
  const auto all = read_families(cat);
  REQUIRE(all.size() == 1);
  const FamilyRecord& g = all[0];
  REQUIRE(g.id == f.id);
  REQUIRE((g.network_key == f.network_key && g.start_packing_id == 7));
  REQUIRE((g.gamma_min == 0.1 && g.gamma_max == 0.4 && g.phi_min == 0.6 && g.phi_max == 0.7));
  REQUIRE((g.end_low == f.end_low && g.end_high == f.end_high));
  REQUIRE((g.detail_low == f.detail_low && g.detail_high == f.detail_high));
  REQUIRE(g.fit_ok);
  REQUIRE(
      (g.A == 0.8 && g.gamma0 == 0.25 && g.phi0 == 0.68 && g.fit_rms == 1e-5 && g.fit_max_residual == 3e-5));
  REQUIRE((g.sigma_A == 0.01 && std::isnan(g.sigma_gamma0) && g.sigma_phi0 == 2e-6));
  REQUIRE((g.params == f.params && g.end_low_record == f.end_low_record &&
           g.end_high_record == f.end_high_record));
  REQUIRE(g.points.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto &a = f.points[k], &b = g.points[k];
    REQUIRE((a.gamma == b.gamma && a.phi == b.phi && a.dphi_dgamma == b.dphi_dgamma &&
             a.sxy_over_p == b.sxy_over_p && a.tau_over_p == b.tau_over_p && a.min_force == b.min_force &&
             a.min_gap == b.min_gap));
  }
  REQUIRE(g.links.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto &a = f.links[k], &b = g.links[k];
    REQUIRE((a.side == b.side && a.gamma == b.gamma && a.network_key == b.network_key &&
             a.direction == b.direction && a.is_self == b.is_self));
  }
  REQUIRE(g.members == f.members);
  REQUIRE(g.snapshots == f.snapshots);
  REQUIRE(g.window_keys.size() == 2);
  for (std::size_t k = 0; k < 2; ++k)
    REQUIRE((g.window_keys[k].k == f.window_keys[k].k &&
             g.window_keys[k].network_key == f.window_keys[k].network_key));
  REQUIRE((g.probe_gamma == 0.25 && g.probe_phi == 0.65 && g.mirror_key == "k;mirror"));
  REQUIRE(g.mirror_family_id == 0);  // unknown: stored as NULL
  REQUIRE(family_members(cat) == std::vector<long>{7, 9});
  REQUIRE(read_families(cat, false)[0].points.empty());  // the rows alone
  fs::remove_all(dir);
}

namespace {
// (key, gamma_min, gamma_max) of every family, sorted: what must not depend on how the
// catalogue was traced.
std::vector<std::tuple<std::string, double, double>> family_set(const Catalogue& cat) {
  std::vector<std::tuple<std::string, double, double>> out;
  for (const auto& f : read_families(cat, false)) out.emplace_back(f.network_key, f.gamma_min, f.gamma_max);
  std::sort(out.begin(), out.end());
  return out;
}
// Equal family sets: ends traced from different seeds agree to ~1e-12 (event_tol); 1e-9 is far
// below any family's length, so the sort orders agree too.
bool same_family_sets(const Catalogue& a, const Catalogue& b) {
  const auto x = family_set(a), y = family_set(b);
  if (x.size() != y.size()) return false;
  for (std::size_t k = 0; k < x.size(); ++k)
    if (std::get<0>(x[k]) != std::get<0>(y[k]) || std::abs(std::get<1>(x[k]) - std::get<1>(y[k])) > 1e-9 ||
        std::abs(std::get<2>(x[k]) - std::get<2>(y[k])) > 1e-9)
      return false;
  return true;
}
}  // namespace

TEST_CASE("tracing is idempotent: one pass over all gammas = a pass, more packings, another pass",
          "[families][catalogue]") {
  const fs::path dir = fs::temp_directory_path() / ("jamfam_passes_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  EnumerateParams ep;
  ep.N = 6;
  ep.seed_hi = 150;
  auto quiet_e = [](const EnumerateProgress&) {};
  auto quiet_t = [](const TraceProgress&) {};
  auto one = Catalogue::open((dir / "one.sqlite").string(), 2, 6, true);
  ep.gammas = {0.0, 0.05, 0.1};
  enumerate(one, ep, quiet_e);
  trace_catalogue(one, TraceParams{}, quiet_t);
  auto two = Catalogue::open((dir / "two.sqlite").string(), 2, 6, true);
  ep.gammas = {0.0};
  enumerate(two, ep, quiet_e);
  trace_catalogue(two, TraceParams{}, quiet_t);
  ep.gammas = {0.0, 0.05, 0.1};
  enumerate(two, ep, quiet_e);
  trace_catalogue(two, TraceParams{}, quiet_t);
  CAPTURE(family_set(one).size(), family_set(two).size());
  REQUIRE(same_family_sets(two, one));
  REQUIRE(family_members(two).size() == two.packings().size());
  fs::remove_all(dir);
}

TEST_CASE("trace on several threads stores the families, ids and counts of one thread",
          "[families][catalogue]") {
  // Packings at three gammas: batches span gamma boundaries, so a packing of a batch can lie on
  // the family an earlier packing of the same batch stores (traced, then skipped as a member).
  const fs::path dir = fs::temp_directory_path() / ("jamfam_trace_threads_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  EnumerateParams ep;
  ep.N = 6, ep.seed_hi = 200, ep.gammas = {0.0, 0.1, 0.25};
  auto a = Catalogue::open((dir / "a.sqlite").string(), 2, 6, true);
  auto b = Catalogue::open((dir / "b.sqlite").string(), 2, 6, true);
  enumerate(a, ep, [](const EnumerateProgress&) {});
  enumerate(b, ep, [](const EnumerateProgress&) {});
  const auto ra = trace_catalogue(
      a, TraceParams{}, [](const TraceProgress&) {}, 1);
  const auto rb = trace_catalogue(
      b, TraceParams{}, [](const TraceProgress&) {}, 3);
  CAPTURE(ra.families, ra.members, ra.duplicates, ra.failures);
  REQUIRE(ra.families > 50);
  REQUIRE(ra.members > ra.families);  // some families hold packings at two or three gammas
  REQUIRE((rb.families == ra.families && rb.members == ra.members && rb.duplicates == ra.duplicates &&
           rb.failures == ra.failures && rb.seeds_done == ra.seeds_done));
  const auto fa = read_families(a, true), fb = read_families(b, true);
  REQUIRE(fa.size() == fb.size());
  for (std::size_t k = 0; k < fa.size(); ++k) {
    CAPTURE(k);
    REQUIRE(fa[k].id == fb[k].id);
    REQUIRE(fa[k].start_packing_id == fb[k].start_packing_id);
    REQUIRE(fa[k].network_key == fb[k].network_key);
    REQUIRE(fa[k].members == fb[k].members);
    REQUIRE(fa[k].points.size() == fb[k].points.size());
    REQUIRE(fa[k].gamma_max == fb[k].gamma_max);
    REQUIRE(fa[k].end_high_record == fb[k].end_high_record);
    REQUIRE(fa[k].mirror_family_id == fb[k].mirror_family_id);
  }
  REQUIRE_THROWS_AS(trace_catalogue(
                        a, TraceParams{}, [](const TraceProgress&) {}, 0),
                    InvalidArgument);
  fs::remove_all(dir);
}

namespace {
double frac(double g) { return g - std::floor(g); }
// Distance between two gammas modulo 1.
double circular(double a, double b) {
  const double d = frac(a - b);
  return std::min(d, 1.0 - d);
}
// Same curve modulo the period, whatever frame each is stored in: starts agree modulo 1,
// lengths and phi ranges agree. Ends are located to 1e-12 and phi is exact to ~1e-15 at the
// ends; 1e-9 is far below the length of any family and the phi gap between distinct ones.
bool period_images(const FamilyRecord& a, const FamilyRecord& b) {
  return circular(a.gamma_min, b.gamma_min) < 1e-9 &&
         std::abs((a.gamma_max - a.gamma_min) - (b.gamma_max - b.gamma_min)) < 1e-9 &&
         std::abs(a.phi_max - b.phi_max) < 1e-9 && std::abs(a.phi_min - b.phi_min) < 1e-6;
}
}  // namespace

namespace {
// A synthetic family on phi = 0.7 + (gamma - 0.3)^2 over [g0, g1] (points every 0.01, exact
// slopes), key "K<k>" in window k, probe at the middle point.
FamilyRecord parabola_family(double g0, double g1) {
  FamilyRecord f;
  const int n = static_cast<int>(std::lround((g1 - g0) / 0.01));
  for (int i = 0; i <= n; ++i) {
    const double g = g0 + (g1 - g0) * i / n;
    f.points.push_back({g, 0.7 + (g - 0.3) * (g - 0.3), 2 * (g - 0.3), 0, 0, 0, 0});
  }
  f.gamma_min = g0, f.gamma_max = g1;
  for (long k = static_cast<long>(std::floor(g0)); k <= static_cast<long>(std::floor(g1)); ++k) {
    std::string key = "K";
    key += std::to_string(k);  // (not "K" + ...: GCC 12 warns falsely, -Wrestrict)
    f.window_keys.push_back({k, key});
  }
  f.probe_gamma = f.points[f.points.size() / 2].gamma, f.probe_phi = f.points[f.points.size() / 2].phi;
  return f;
}
}  // namespace

TEST_CASE("on_family: a packing is on a family in the window of its key, at its gamma modulo 1",
          "[families]") {
  const FamilyRecord f = parabola_family(-0.2, 0.4);  // windows -1 (key K-1) and 0 (key K0)
  const double tol = TraceParams{}.member_tol;
  auto phi = [](double g) { return 0.7 + (g - 0.3) * (g - 0.3); };
  REQUIRE(on_family(f, 0.1, "K0", phi(0.1), tol));
  REQUIRE(on_family(f, 1.1, "K0", phi(0.1), tol));    // the same cell one period up
  REQUIRE(on_family(f, 0.9, "K-1", phi(-0.1), tol));  // gamma -0.1 reduced: window -1's key
  REQUIRE(on_family(f, -0.1, "K-1", phi(-0.1), tol));
  REQUIRE_FALSE(on_family(f, 0.9, "K0", phi(-0.1), tol));  // the key of another window
  REQUIRE_FALSE(on_family(f, 0.1, "K-1", phi(0.1), tol));
  REQUIRE_FALSE(on_family(f, 0.1, "K0", phi(0.1) + 1e-7, tol));  // off the curve
  REQUIRE_FALSE(on_family(f, 0.5, "K0", phi(0.5), tol));         // outside the range
  REQUIRE(on_family(f, 0.4, "K0", phi(0.4), tol));               // at an end
  REQUIRE(std::abs(curve_phi(f, 0.123) - phi(0.123)) < 1e-12);   // Hermite is exact on a parabola
}

TEST_CASE("find_same: a curve cut short by an end is the same family as the full curve, either way round",
          "[families]") {
  const double tol = TraceParams{}.member_tol;
  const FamilyRecord shortf = parabola_family(0.1, 0.2), longf = parabola_family(0.1, 0.5);
  REQUIRE_FALSE(on_family(shortf, longf.probe_gamma, "K0", longf.probe_phi, tol));  // long's probe: off short
  FamilyIndex a;
  a.add(shortf);
  REQUIRE(a.find_same(longf, tol) == &shortf);  // short's probe lies on the long curve
  FamilyIndex b;
  b.add(longf);
  REQUIRE(b.find_same(shortf, tol) == &longf);
  FamilyRecord other = parabola_family(0.1, 0.5);
  for (auto& q : other.points) q.phi += 1e-6;  // another curve of the same key
  other.probe_phi += 1e-6;
  REQUIRE(a.find_same(other, tol) == nullptr);
}

// Issue 15, part 1: a family is one curve of gamma modulo 1. Seeds on both sides of gamma = 0
// (0, 0.02 and 0.96, 0.98 = -0.04, -0.02) land on families that cross the reduction boundary
// of gamma, where their key changes. Before window keys, 32 of 97 families were period twins.
TEST_CASE("no family is traced twice as period images (gamma and gamma + 1)", "[families][catalogue]") {
  const fs::path dir = fs::temp_directory_path() / ("jamfam_twins_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto cat = Catalogue::open((dir / "c.sqlite").string(), 2, 6, true);
  EnumerateParams ep;
  ep.N = 6;
  ep.seed_hi = 100;
  ep.gammas = {0.0, 0.02, 0.96, 0.98};
  enumerate(cat, ep, [](const EnumerateProgress&) {});
  trace_catalogue(cat, TraceParams{}, [](const TraceProgress&) {});
  const auto fams = read_families(cat, true);
  long twins = 0, crossing = 0;
  for (std::size_t a = 0; a < fams.size(); ++a) {
    REQUIRE(fams[a].gamma_min >= -kFrameSlack);
    REQUIRE(fams[a].gamma_min < 1 - kFrameSlack);
    crossing += fams[a].window_keys.size() > 1;
    for (std::size_t b = a + 1; b < fams.size(); ++b) twins += period_images(fams[a], fams[b]);
  }
  CAPTURE(fams.size(), crossing);
  REQUIRE(twins == 0);
  REQUIRE(crossing >= 10);  // the case is exercised: many families cross an integer gamma
  // Every packing lies on the family it is a member of (its own window's key, its phi).
  const auto rows = cat.packings();
  std::map<long, const PackingRow*> pk;
  for (const auto& r : rows) pk[r.id] = &r;
  std::size_t n_members = 0;
  for (const auto& f : fams)
    for (long m : f.members) {
      ++n_members;
      REQUIRE(on_family(f, pk.at(m)->gamma, pk.at(m)->network_key, pk.at(m)->phi, TraceParams{}.member_tol));
    }
  REQUIRE(n_members == rows.size());
  fs::remove_all(dir);
}

TEST_CASE(
    "the family set does not depend on the order gammas are traced in; mirror partners are an involution",
    "[families][catalogue]") {
  const fs::path dir = fs::temp_directory_path() / ("jamfam_order_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  EnumerateParams ep;
  ep.N = 6;
  ep.seed_hi = 100;
  auto quiet_e = [](const EnumerateProgress&) {};
  auto quiet_t = [](const TraceProgress&) {};
  auto late = Catalogue::open((dir / "late.sqlite").string(), 2, 6, true);
  ep.gammas = {0.96, 0.98};
  enumerate(late, ep, quiet_e);
  trace_catalogue(late, TraceParams{}, quiet_t);
  ep.gammas = {0.0, 0.02};
  enumerate(late, ep, quiet_e);
  trace_catalogue(late, TraceParams{}, quiet_t);
  auto all = Catalogue::open((dir / "all.sqlite").string(), 2, 6, true);
  ep.gammas = {0.0, 0.02, 0.96, 0.98};
  enumerate(all, ep, quiet_e);
  trace_catalogue(all, TraceParams{}, quiet_t);
  CAPTURE(family_set(late).size(), family_set(all).size());
  REQUIRE(same_family_sets(late, all));
  const auto fams = read_families(all, false);
  std::map<long, const FamilyRecord*> by;
  for (const auto& f : fams) by[f.id] = &f;
  long paired = 0;
  for (const auto& f : fams) {
    if (f.mirror_family_id == 0) continue;
    ++paired;
    const FamilyRecord& m = *by.at(f.mirror_family_id);
    REQUIRE(m.mirror_family_id == f.id);
    // The mirror image of [gamma_min, gamma_max] is [-gamma_max, -gamma_min] modulo 1.
    REQUIRE(circular(m.gamma_min, -f.gamma_max) < 1e-9);
    REQUIRE(std::abs((m.gamma_max - m.gamma_min) - (f.gamma_max - f.gamma_min)) < 1e-9);
    REQUIRE(std::abs(m.phi_max - f.phi_max) < 1e-9);
  }
  CAPTURE(fams.size(), paired);
  // The seeded gammas are mirror symmetric (0.02 <-> 0.98, 0 <-> 0): most families have their
  // partner traced.
  REQUIRE(paired * 2 > static_cast<long>(fams.size()));
  fs::remove_all(dir);
}

TEST_CASE("families names the paper's N = 6 family only when it is traced, never the nearest other one",
          "[families][catalogue]") {
  const fs::path dir = fs::temp_directory_path() / ("jamfam_paper_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  EnumerateParams ep;
  ep.N = 6;
  ep.seed_hi = 400;
  auto quiet_e = [](const EnumerateProgress&) {};
  auto quiet_t = [](const TraceProgress&) {};
  // Seeded far from its range (gamma in [0.21, 0.49]): the issue's case, which once reported
  // A = 1.69, gamma0 = 0.26 for the nearest family.
  auto far = Catalogue::open((dir / "far.sqlite").string(), 2, 6, true);
  ep.gammas = {0.0, 0.05, 0.1};
  enumerate(far, ep, quiet_e);
  trace_catalogue(far, TraceParams{}, quiet_t);
  const auto s_far = write_family_tables(far, (dir / "far").string());
  REQUIRE(s_far["families"].get<long>() > 10);
  REQUIRE_FALSE(s_far["paper_family_present"].get<bool>());
  REQUIRE_FALSE(s_far.contains("paper_family"));
  // Seeded inside its range: found, with the paper's coefficients to their 3 digits.
  auto near = Catalogue::open((dir / "near.sqlite").string(), 2, 6, true);
  ep.gammas = {0.3, 0.35, 0.4};
  enumerate(near, ep, quiet_e);
  trace_catalogue(near, TraceParams{}, quiet_t);
  const auto s = write_family_tables(near, (dir / "near").string());
  REQUIRE(s["paper_family_present"].get<bool>());
  const auto& pf = s["paper_family"];
  REQUIRE(std::abs(pf["A"].get<double>() - 0.776) < 0.02);
  REQUIRE(std::abs(pf["gamma0"].get<double>() - 0.35) < 0.005);
  REQUIRE(std::abs(pf["phi0"].get<double>() - 0.665) < 0.001);
  fs::remove_all(dir);
}

TEST_CASE("gap events: a candidate list kept by its Verlet test alone finds the default list's ends",
          "[families]") {
  // Reach 1.002 sigma and no rebuilds by gamma or step count: only GapWatch's displacement
  // and image-shift test rebuilds the list, and a pair it left out would close unseen (the
  // family would run past an overlap and end elsewhere).
  ContinuationParams tight;
  tight.candidate_reach = 1.002;
  tight.candidate_gamma = 10.0;
  tight.candidate_steps = 1'000'000'000;
  int ends = 0, new_contacts = 0;
  for (const auto& on : onsets<2>(16, 0.2, 8))
    for (int dir : {-1, 1}) {
      const auto a = trace_branch(on.cfg, on.net, dir, ContinuationParams{});
      const auto b = trace_branch(on.cfg, on.net, dir, tight);
      REQUIRE(a.end == b.end);
      REQUIRE(std::abs(a.end_gamma - b.end_gamma) <= 1e-11);
      ++ends;
      new_contacts += a.end == EndType::NewContact;
    }
  REQUIRE(ends >= 12);
  REQUIRE(new_contacts >= 3);
}

TEST_CASE(
    "a rattler-cage end is an exact vertex: the rattler touches D + 1 backbone particles, and explore "
    "expands it",
    "[families][graph]") {
  // N = 8 and 12 at gamma = 0.3: ~5 % of the ends are rattler-cage ends; at N = 12 some cages
  // close on two rattlers resting on each other (a cluster, moved together).
  int cages = 0, exact = 0, continued = 0, clusters = 0;
  std::vector<Onset<2>> all = onsets<2>(8, 0.3, 60);
  for (auto& o : onsets<2>(12, 0.3, 150)) all.push_back(std::move(o));
  for (const auto& on : all) {
    const FamilyRecord f = trace_family<2>(on.cfg, ContinuationParams{}, RederiveParams{});
    for (int side = 0; side < 2; ++side) {
      const std::string& end = side ? f.end_high : f.end_low;
      const std::string& detail = side ? f.detail_high : f.detail_low;
      const std::string& record = side ? f.end_high_record : f.end_low_record;
      if (end != to_string(EndType::RattlerCage)) continue;
      ++cages;
      CAPTURE(detail);
      if (!is_graph_vertex(end, detail)) {
        WARN("rattler-cage end not made a vertex: " << detail);
        continue;
      }
      ++exact;
      // The vertex network read off the stored end: the family's contacts and D m + 1 more, on
      // the m caged rattlers ("rattler r" or "rattlers r1+r2"), now in the backbone: one
      // contact beyond isostatic, every new contact touching to 1e-12.
      const auto at = configuration_from_json<2>(nlohmann::json::parse(record));
      const auto plus = read_network(at, ContactParams{kTouchTol});
      std::set<int> caged;
      {
        std::size_t k = detail.find(' ') + 1;
        for (;;) {
          std::size_t used = 0;
          caged.insert(std::stoi(detail.substr(k), &used));
          k += used;
          if (detail[k] != '+') break;
          ++k;
        }
      }
      clusters += caged.size() > 1;
      for (int r : caged) {
        REQUIRE(on.net.rattler[r]);
        REQUIRE_FALSE(plus.rattler[r]);
      }
      const int r = *caged.begin();
      REQUIRE(plus.contacts.size() == on.net.contacts.size() + 2 * caged.size() + 1);
      REQUIRE(static_cast<int>(plus.contacts.size()) == plus.isostatic_count() + 1);
      for (const auto& c : plus.contacts)
        if (caged.count(c.i) || caged.count(c.j)) {
          const Vec<2> d = at.x[c.j] - at.x[c.i] + at.cell().lattice(c.n);
          REQUIRE(std::abs(d.norm() / at.sigma(c.i, c.j) - 1.0) <= 1e-12);
        }
      // Up to the vertex the rattler fits (the family is valid to its end).
      REQUIRE(min_noncontact_gap(at, on.net) >= -kTouchTol);
      // Its continuations: certified isostatic packings next to the vertex, the rattler held.
      const auto cont = vertex_continuations<2>(record, ExploreParams{});
      for (const auto& [c, key] : cont) {
        const auto o = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
        REQUIRE(o.cert.certified);
        REQUIRE_FALSE(o.net.rattler[r]);
        REQUIRE(std::abs(c.gamma - at.gamma) <= 2 * ExploreParams{}.vertex_offset);
      }
      continued += !cont.empty();
    }
  }
  CAPTURE(cages, exact, continued, clusters);
  REQUIRE(cages >= 3);
  REQUIRE(exact >= 0.9 * cages);  // a cage that closes otherwise is rare (N = 12, 600 x 2 seeds: 7 of 274)
  REQUIRE(continued >= 1);
  REQUIRE(clusters >= 1);
}

TEST_CASE("find_link: a vertex located 2e-12 past the linked family's end still resolves, on its side only",
          "[families][graph]") {
  // The two ends of one vertex are located to event_tol from each family (N = 8 graph: 2
  // links had the vertex 1.7e-12 outside the other family's range and stayed "unresolved").
  const auto on = onsets<2>(6, 0.2, 4).front();
  const FamilyRecord f = trace_family<2>(on.cfg, ContinuationParams{}, RederiveParams{});
  REQUIRE(f.gamma_max > f.gamma_min);
  FamilyIndex index;
  index.add(f);
  const double tol = TraceParams{}.member_tol;
  FamilyRecord from = f;  // a family ending at (almost) the same vertex
  FamilyLinkRow l{"high", f.gamma_max + 2e-12, window_key(f, f.gamma_max), -1, false, true};
  REQUIRE(index.find(l.gamma, l.network_key, curve_phi(from, f.gamma_max), tol) == nullptr);
  REQUIRE(index.find_link(from, l, tol) == &f);
  l.direction = +1;  // a link going away from f's range is not f
  REQUIRE(index.find_link(from, l, tol) == nullptr);
}

TEST_CASE("find_containing: a trace reaching beyond a stored trace of its curve is not a duplicate",
          "[families][graph]") {
  // Two traces of one network can end at different gammas (a rattler-cage end of a rattler in
  // another hole, N = 8: 8 seeded packings lay beyond the family they were filed under). The
  // longer one is not held by the shorter: find_same sees one curve, find_containing does not.
  const auto on = onsets<2>(6, 0.2, 4).front();
  const FamilyRecord f = trace_family<2>(on.cfg, ContinuationParams{}, RederiveParams{});
  REQUIRE(f.points.size() > 8);
  const double cut = f.probe_gamma + 0.5 * (f.gamma_max - f.probe_gamma);  // past the probe
  FamilyRecord shorter = f;
  std::erase_if(shorter.points, [&](const FamilyPointRow& q) { return q.gamma > cut; });
  shorter.gamma_max = shorter.points.back().gamma;
  REQUIRE(shorter.gamma_max < f.gamma_max - 1e-6);
  const double tol = TraceParams{}.member_tol;
  FamilyIndex index;
  index.add(shorter);
  REQUIRE(index.find_same(f, tol) == &shorter);       // one curve
  REQUIRE(index.find_containing(f, tol) == nullptr);  // but f reaches beyond it
  REQUIRE(index.find_containing(shorter, tol) == &shorter);
  index.add(f);
  REQUIRE(index.find_containing(f, tol) == &f);
  REQUIRE(contains_range(f, shorter.gamma_min + 1.0, shorter.gamma_max + 1.0));  // modulo 1
  REQUIRE_FALSE(contains_range(shorter, f.gamma_min, f.gamma_max));
}
