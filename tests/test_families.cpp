#include <sqlite3.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <map>
#include <set>
#include <tuple>

#include "continuation.hpp"
#include "enumerate.hpp"
#include "family_store.hpp"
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
    if (r.certified) out.push_back(r.onset);
  }
  // The loops over these onsets must check something: at least half the seeds certify
  // (3D N = 8: ~76 %).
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
    REQUIRE(static_cast<long>(family_members(cat).size()) == static_cast<long>(cat.packings().size()));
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

TEST_CASE("catalogue schema 1 is migrated to 2 on open, keeping its packings", "[catalogue][families]") {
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
                       "family_members; DROP TABLE family_snapshots;"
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
  REQUIRE(std::string(reinterpret_cast<const char*>(sqlite3_column_text(st, 0))) == "2");
  sqlite3_finalize(st);
  sqlite3_close(db);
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
  REQUIRE(family_members(cat) == std::vector<long>{7, 9});
  REQUIRE(read_families(cat, false)[0].points.empty());  // the rows alone
  fs::remove_all(dir);
}

namespace {
// (key, gamma_min, gamma_max) of every family, sorted: what must not depend on how the
// catalogue was traced. Ends agree to round-off (1e-9 is far below any family's length).
std::vector<std::tuple<std::string, double, double>> family_set(const Catalogue& cat) {
  std::vector<std::tuple<std::string, double, double>> out;
  for (const auto& f : read_families(cat, false))
    out.emplace_back(f.network_key, std::round(f.gamma_min * 1e9) / 1e9, std::round(f.gamma_max * 1e9) / 1e9);
  std::sort(out.begin(), out.end());
  return out;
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
  REQUIRE(family_set(two) == family_set(one));
  REQUIRE(family_members(two).size() == two.packings().size());
  fs::remove_all(dir);
}

// Issue 15, part 1 (open): a family is one curve of gamma modulo 1. Today the tracer keeps one
// key per family (that of its start's window of gamma), so a packing one period away is not
// recognised and seeds a shifted copy. Hidden ([.]) until the identity lands: run it with
// `jamfam_tests "[issue15]"`; it fails today (period twins found).
TEST_CASE("no family is traced twice as period images (gamma and gamma + 1)", "[.][issue15][families]") {
  const fs::path dir = fs::temp_directory_path() / ("jamfam_twins_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  auto cat = Catalogue::open((dir / "c.sqlite").string(), 2, 6, true);
  EnumerateParams ep;
  ep.N = 6;
  ep.seed_hi = 100;
  ep.gammas = {0.0, 0.02, 0.96, 0.98};
  enumerate(cat, ep, [](const EnumerateProgress&) {});
  trace_catalogue(cat, TraceParams{}, [](const TraceProgress&) {});
  const auto fams = read_families(cat, false);
  long twins = 0;
  for (std::size_t a = 0; a < fams.size(); ++a)
    for (std::size_t b = a + 1; b < fams.size(); ++b) {
      const double s = fams[b].gamma_min - fams[a].gamma_min;
      const double k = std::round(s);
      if (k == 0 || std::abs(s - k) > 1e-9) continue;
      if (std::abs(fams[b].gamma_max - fams[a].gamma_max - k) > 1e-9) continue;
      if (std::abs(fams[b].phi_max - fams[a].phi_max) > 1e-6) continue;
      ++twins;
    }
  CAPTURE(fams.size());
  REQUIRE(twins == 0);
  fs::remove_all(dir);
}
