#include "family_check.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "explore.hpp"
#include "family_store.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/network/network.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/sql.hpp"
#include "trace.hpp"

namespace jamfam {

template <int D>
std::pair<bool, double> check_family(const FamilyRecord& f, double near, double tol) {
  const Configuration<D> c = snapshot_configuration<D>(f, near, false);
  const auto on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
  const double dphi = std::abs(on.phi - curve_phi(f, on.cfg.gamma));
  if (!on.cert.certified || on.cert.hyperstatic) return {false, dphi};
  const std::string key = network_key(on.net, on.cfg.shat, on.cfg.gamma);
  return {on_family(f, on.cfg.gamma, key, on.phi, tol), dphi};
}
template std::pair<bool, double> check_family<2>(const FamilyRecord&, double, double);
template std::pair<bool, double> check_family<3>(const FamilyRecord&, double, double);

namespace {
std::string fam(long id) { return "family " + std::to_string(id); }
std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

bool has_table(sqlite3* db, const char* name) {
  SqlStatement t(db, "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = ?");
  t.bind(1, std::string(name));
  return t.step() && t.i(0) > 0;
}

// Rows that name what is not stored: read_families would refuse them, so they are counted
// by SQL first.
void dangling_references(sqlite3* db, std::vector<std::string>& out) {
  struct Ref {
    const char* what;
    const char* sql;
  };
  const Ref refs[] = {
      {"family_keys rows of a family not in families",
       "SELECT DISTINCT family_id FROM family_keys WHERE family_id NOT IN (SELECT family_id FROM families)"},
      {"family_points rows of a family not in families",
       "SELECT DISTINCT family_id FROM family_points WHERE family_id NOT IN (SELECT family_id FROM "
       "families)"},
      {"family_links rows of a family not in families",
       "SELECT DISTINCT family_id FROM family_links WHERE family_id NOT IN (SELECT family_id FROM families)"},
      {"family_snapshots rows of a family not in families",
       "SELECT DISTINCT family_id FROM family_snapshots WHERE family_id NOT IN (SELECT family_id FROM "
       "families)"},
      {"family_members rows naming a family not in families",
       "SELECT DISTINCT family_id FROM family_members WHERE family_id NOT IN (SELECT family_id FROM "
       "families)"},
      {"family_members rows naming a packing not in packings (packing ids)",
       "SELECT packing_id FROM family_members WHERE packing_id NOT IN (SELECT packing_id FROM packings)"},
      {"families starting from a packing not in packings (family ids)",
       "SELECT family_id FROM families WHERE start_packing_id != 0 AND start_packing_id NOT IN (SELECT "
       "packing_id FROM packings)"},
      {"families whose mirror_family_id is not a family (family ids)",
       "SELECT family_id FROM families WHERE mirror_family_id IS NOT NULL AND mirror_family_id != 0 AND "
       "mirror_family_id NOT IN (SELECT family_id FROM families)"},
  };
  for (const auto& r : refs) {
    SqlStatement s(db, r.sql);
    std::vector<long long> ids;
    while (s.step()) ids.push_back(s.i(0));
    if (ids.empty()) continue;
    std::string m = std::to_string(ids.size()) + " " + r.what + ":";
    for (std::size_t k = 0; k < ids.size() && k < 5; ++k) m += " " + std::to_string(ids[k]);
    if (ids.size() > 5) m += " ...";
    out.push_back(m);
  }
  SqlStatement has_origin(db, "SELECT 1 FROM pragma_table_info('families') WHERE name = 'origin_family_id'");
  if (has_origin.step()) {
    SqlStatement s(
        db,
        "SELECT family_id FROM families WHERE origin_family_id IS NOT NULL AND origin_family_id != 0 "
        "AND origin_family_id NOT IN (SELECT family_id FROM families)");
    while (s.step()) out.push_back(fam(static_cast<long>(s.i(0))) + ": origin_family_id is not a family");
  }
}

// A family's own rows against each other: its range and phi range are those of its points,
// in the canonical frame, its window-0 key is its key, its records and params are JSON.
void row_problems(const FamilyRecord& f, double tol, std::vector<std::string>& out) {
  const std::string who = fam(f.id);
  if (f.end_low == "trace-error") return;  // a failed trace: a row that says so, no curve
  if (f.points.size() < 2) {
    out.push_back(who + ": " + std::to_string(f.points.size()) + " points (a curve has at least 2)");
    return;
  }
  double lo = 1e300, hi = -1e300;
  for (std::size_t k = 0; k < f.points.size(); ++k) {
    const auto& q = f.points[k];
    if (!std::isfinite(q.gamma) || !std::isfinite(q.phi) || !(q.phi > 0 && q.phi < 1)) {
      out.push_back(who + ": point " + std::to_string(k) + " has gamma " + num(q.gamma) + ", phi " +
                    num(q.phi));
      return;
    }
    if (k > 0 && !(q.gamma > f.points[k - 1].gamma)) {
      out.push_back(who + ": points not increasing in gamma at point " + std::to_string(k));
      return;
    }
    lo = std::min(lo, q.phi), hi = std::max(hi, q.phi);
  }
  auto differs = [&](double a, double b) { return !(std::abs(a - b) <= tol); };
  if (differs(f.points.front().gamma, f.gamma_min) || differs(f.points.back().gamma, f.gamma_max))
    out.push_back(who + ": gamma range [" + num(f.gamma_min) + ", " + num(f.gamma_max) +
                  "] is not its points' [" + num(f.points.front().gamma) + ", " + num(f.points.back().gamma) +
                  "]");
  if (differs(lo, f.phi_min) || differs(hi, f.phi_max))
    out.push_back(who + ": phi range [" + num(f.phi_min) + ", " + num(f.phi_max) + "] is not its points' [" +
                  num(lo) + ", " + num(hi) + "]");
  if (!(f.gamma_min >= -kFrameSlack && f.gamma_min < 1 - kFrameSlack))
    out.push_back(who + ": gamma_min " + num(f.gamma_min) + " is outside the canonical frame [0, 1)");
  const auto w0 = std::find_if(f.window_keys.begin(), f.window_keys.end(),
                               [](const FamilyWindowKey& w) { return w.k == 0; });
  if (w0 == f.window_keys.end() || w0->network_key != f.network_key)
    out.push_back(who + ": its key in window 0 (family_keys) is not its network_key");
  if (!nlohmann::json::accept(f.params)) out.push_back(who + ": params is not JSON");
  for (const auto* r : {&f.end_low_record, &f.end_high_record})
    if (!r->empty() && !nlohmann::json::accept(*r)) out.push_back(who + ": an end record is not JSON");
  for (const auto& l : f.links)
    if (l.side != "low" && l.side != "high")
      out.push_back(who + ": a link of side '" + l.side + "' (low or high)");
    else if (differs(l.gamma, l.side == "low" ? f.gamma_min : f.gamma_max))
      out.push_back(who + ": a " + l.side + " link at gamma " + num(l.gamma) + ", not at that end");
}
}  // namespace

std::vector<std::string> family_table_problems(const Catalogue& cat, const FamilyCheckParams& p) {
  std::vector<std::string> out;
  sqlite3* db = cat.sql();
  if (!has_table(db, "families")) return out;  // a version-1 file: no family tables
  try {
    dangling_references(db, out);
    if (!out.empty()) return out;  // the rows cannot be read as families
    const std::vector<FamilyRecord> fams = read_families(cat, true);
    std::map<long, const FamilyRecord*> by_id;
    for (const auto& f : fams) by_id[f.id] = &f;
    for (const auto& f : fams) {
      row_problems(f, p.range_tol, out);
      if (f.mirror_family_id != 0) {
        const auto* m = by_id.at(f.mirror_family_id);
        if (m->mirror_family_id != f.id)
          out.push_back(fam(f.id) + ": its mirror " + fam(m->id) + " names " + fam(m->mirror_family_id) +
                        " as its own mirror");
      }
    }
    // One identity, two rows: the same key over the same range (what two writers at once
    // left before the writer lock).
    std::map<std::string, std::vector<const FamilyRecord*>> by_key;
    for (const auto& f : fams)
      if (f.end_low != "trace-error") by_key[f.network_key].push_back(&f);
    for (const auto& [key, v] : by_key)
      for (std::size_t a = 0; a < v.size(); ++a)
        for (std::size_t b = a + 1; b < v.size(); ++b)
          if (std::abs(v[a]->gamma_min - v[b]->gamma_min) <= p.range_tol &&
              std::abs(v[a]->gamma_max - v[b]->gamma_max) <= p.range_tol)
            out.push_back(fam(v[b]->id) + " is " + fam(v[a]->id) + " stored twice (same key and range)");
    // Members on their family (key in the packing's window, phi on the curve).
    std::map<long, const PackingRow*> rows;
    const auto packings = cat.packings(std::nullopt, "", false);
    for (const auto& r : packings) rows[r.id] = &r;
    for (const auto& f : fams)
      for (long m : f.members) {
        const PackingRow* r = rows.at(m);
        if (f.points.size() >= 2 && !on_family(f, r->gamma, r->network_key, r->phi, p.tol))
          out.push_back(fam(f.id) + ": member packing " + std::to_string(m) + " (gamma " + num(r->gamma) +
                        ", phi " + num(r->phi) + ") does not lie on it");
      }
    // The curve itself: a sample of families, each re-derived at every interior snapshot (the
    // stored positions at every store_stride-th point: exact onset and certificate there must
    // give the stored point, to tol).
    std::vector<const FamilyRecord*> todo;
    for (const auto& f : fams)
      if (f.points.size() >= 2 && !f.snapshots.empty()) todo.push_back(&f);
    if (p.sample > 0 && static_cast<std::size_t>(p.sample) < todo.size()) {
      std::mt19937_64 rng(p.seed);
      std::shuffle(todo.begin(), todo.end(), rng);
      todo.resize(static_cast<std::size_t>(p.sample));
      std::sort(todo.begin(), todo.end(), [](auto* a, auto* b) { return a->id < b->id; });
    }
    const int dim = cat.dim();
    run_ordered(
        static_cast<long>(todo.size()), p.threads,
        [&](long i) -> std::string {
          const FamilyRecord& f = *todo[static_cast<std::size_t>(i)];
          for (const auto& [g, snap] : f.snapshots) {
            if (!(g > f.gamma_min + p.range_tol && g < f.gamma_max - p.range_tol)) continue;  // an end
            try {
              const auto [ok, dphi] = dim == 2 ? check_family<2>(f, g, p.tol) : check_family<3>(f, g, p.tol);
              if (!ok)
                return fam(f.id) + ": re-derived at its snapshot at gamma " + num(g) +
                       ", it is not on its stored curve (|dphi| = " + num(dphi) + ")";
            } catch (const std::exception& e) {
              return fam(f.id) + ": cannot be re-derived at its snapshot at gamma " + num(g) + ": " +
                     e.what();
            }
          }
          return {};
        },
        [&](long, std::string&& s) {
          if (!s.empty()) out.push_back(std::move(s));
        });
  } catch (const std::exception& e) {  // a damaged row read as a family: reported, not thrown
    out.push_back(std::string("the family tables cannot be read: ") + e.what());
  }
  return out;
}

}  // namespace jamfam
