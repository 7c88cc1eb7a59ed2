// `jamfam explore` (issue 15 parts 3-4): the family graph closed under its new-contact
// vertices. A closure does not depend on where it was seeded within a component, it is
// resumable, and every family it finds is a genuine family.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <deque>
#include <filesystem>
#include <map>
#include <set>

#include "enumerate.hpp"
#include "explore.hpp"
#include "family_store.hpp"
#include "helpers.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/catalogue.hpp"
#include "jamfam/storage/packing.hpp"

using namespace jamfam;
namespace fs = std::filesystem;

namespace {
struct Dir {
  fs::path p = fs::temp_directory_path() / ("jamfam_explore_" + std::to_string(::getpid()));
  Dir() { fs::create_directories(p); }
  ~Dir() { fs::remove_all(p); }
  std::string file(const char* n) const { return (p / n).string(); }
};

// The families of a catalogue and the undirected graph their resolved links make.
struct Graph {
  std::deque<FamilyRecord> fams;
  FamilyIndex index;
  std::map<long, std::set<long>> adj;
  long unresolved = 0;
  explicit Graph(const Catalogue& cat) {
    for (auto& f : read_families(cat, true)) fams.push_back(std::move(f));
    for (const auto& f : fams) index.add(f), adj[f.id];
    for (const auto& f : fams)
      for (const auto& l : f.links) {
        if (l.is_self || !l.continues) continue;
        const auto* g = index.find(l.gamma, l.network_key, curve_phi(f, l.gamma), TraceParams{}.member_tol);
        if (!g) {
          ++unresolved;
          continue;
        }
        adj[f.id].insert(g->id), adj[g->id].insert(f.id);
      }
  }
  std::set<long> component(long id) const {
    std::set<long> seen{id};
    std::vector<long> todo{id};
    while (!todo.empty()) {
      const long v = todo.back();
      todo.pop_back();
      for (long w : adj.at(v))
        if (seen.insert(w).second) todo.push_back(w);
    }
    return seen;
  }
  const FamilyRecord& by_id(long id) const {
    for (const auto& f : fams)
      if (f.id == id) return f;
    FAIL("no family " << id);
    return fams.front();
  }
};

// Two catalogues' families are the same rows: ids, networks, ranges, origins, mirror partners,
// members and links.
void require_same_families(const std::vector<FamilyRecord>& fa, const std::vector<FamilyRecord>& fb) {
  REQUIRE(fa.size() == fb.size());
  for (std::size_t k = 0; k < fa.size(); ++k) {
    CAPTURE(k, fa[k].id, fb[k].id);
    REQUIRE(fa[k].id == fb[k].id);
    REQUIRE(fa[k].network_key == fb[k].network_key);
    REQUIRE(fa[k].gamma_min == fb[k].gamma_min);
    REQUIRE(fa[k].gamma_max == fb[k].gamma_max);
    REQUIRE(fa[k].origin_family_id == fb[k].origin_family_id);
    REQUIRE(fa[k].origin_side == fb[k].origin_side);
    REQUIRE(fa[k].mirror_family_id == fb[k].mirror_family_id);
    REQUIRE(fa[k].members == fb[k].members);
    REQUIRE(fa[k].links.size() == fb[k].links.size());
    for (std::size_t l = 0; l < fa[k].links.size(); ++l) {
      REQUIRE(fa[k].links[l].network_key == fb[k].links[l].network_key);
      REQUIRE(fa[k].links[l].continues == fb[k].links[l].continues);
    }
  }
}

// Closed under the vertices only by default (mirror = false): a component is then what one
// seeded family reaches; the mirror pass has its own test.
ExploreProgress explore(Catalogue& cat, long max_families = 0, int threads = 1, bool mirror = false) {
  ExploreParams p;
  p.max_families = max_families;
  p.threads = threads;
  p.mirror = mirror;
  return explore_catalogue(cat, p, [](const ExploreProgress&) {});
}
}  // namespace

TEST_CASE("explore: N = 6 closure from one seeded family is that family's whole component",
          "[explore][families]") {
  Dir dir;
  // All seeds: N = 6 at gamma = 0 and 0.25, 300 seeds each, closed under the vertices.
  auto all = Catalogue::open(dir.file("all.sqlite"), 2, 6, true);
  EnumerateParams ep;
  ep.N = 6, ep.seed_hi = 300, ep.gammas = {0.0, 0.1, 0.25};
  enumerate(all, ep, [](const EnumerateProgress&) {});
  const auto r = explore(all);
  REQUIRE(r.closed);
  // The closure holds every family seeding found: every catalogued (isostatic) packing is a
  // member of one; and at gamma = 0.1 it has at least as many families as seeding found
  // distinct packings there.
  REQUIRE(family_members(all).size() == all.packings().size());
  long through = 0;
  for (const auto& f : read_families(all, true)) through += std::isfinite(family_phi_at(f, 0.1));
  REQUIRE(through >= static_cast<long>(all.packings(0.1).size()));
  REQUIRE(r.failures.empty());  // every link is a network that continues (a spurious link fails)
  REQUIRE(r.families > 0);      // the vertices lead beyond the seeded families
  const Graph g(all);
  REQUIRE(g.unresolved == 0);
  // The components of the closed graph.
  std::set<long> left;
  for (const auto& f : g.fams) left.insert(f.id);
  std::vector<std::set<long>> comps;
  while (!left.empty()) {
    comps.push_back(g.component(*left.begin()));
    for (long v : comps.back()) left.erase(v);
  }
  std::sort(comps.begin(), comps.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  INFO("families " << g.fams.size() << ", components " << comps.size() << ", largest " << comps[0].size());
  // One seeded packing of the largest component, alone in a new catalogue, closed again.
  const FamilyRecord* seed_family = nullptr;
  for (long id : comps[0])
    if (g.by_id(id).origin_family_id == 0) seed_family = &g.by_id(id);
  REQUIRE(seed_family != nullptr);
  PackingRow row;
  for (const auto& p : all.packings())
    if (p.id == seed_family->start_packing_id) row = p;
  REQUIRE(row.id == seed_family->start_packing_id);
  auto one = Catalogue::open(dir.file("one.sqlite"), 2, 6, true);
  const Protocol1Params pp;
  one.insert({run_seed(6, row.gamma, row.first_seed, pp, to_json(pp))});
  // Resumable: a budget of 3 families stops early; the next run goes on to the same closure.
  const auto part = explore(one, 3);
  REQUIRE_FALSE(part.closed);
  REQUIRE(part.families == 3);
  const auto rest = explore(one);
  REQUIRE(rest.closed);
  const Graph h(one);
  REQUIRE(h.unresolved == 0);
  // The same families as the component: each one found in the full closure, in that
  // component, and as many.
  REQUIRE(h.fams.size() == comps[0].size());
  std::set<long> matched;
  for (const auto& f : h.fams) {
    const auto* same = g.index.find_same(f, TraceParams{}.member_tol);
    REQUIRE(same != nullptr);
    REQUIRE(comps[0].count(same->id) == 1);
    matched.insert(same->id);
  }
  REQUIRE(matched.size() == comps[0].size());
  // Every family reached from a vertex records where from, and is a genuine family: a
  // snapshot of it re-derives as a certified isostatic packing with the family's key there,
  // on the curve.
  long checked = 0;
  for (const auto& f : h.fams) {
    if (f.origin_family_id == 0) continue;
    REQUIRE((f.origin_side == "low" || f.origin_side == "high"));
    REQUIRE(f.start_packing_id == 0);
    const auto& [gs, js] = f.snapshots[f.snapshots.size() / 2];
    const auto j = nlohmann::json::parse(js);
    Configuration<2> c = configuration_from_json<2>(stored_record(one.packings().front(), one.path()));
    c.gamma = gs, c.a = j["a"];
    c.x.clear();
    for (const auto& x : j["positions"]) c.x.push_back({x[0].get<double>(), x[1].get<double>()});
    const auto on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
    if (!on.cert.certified) continue;  // a snapshot at an end touches by construction
    REQUIRE_FALSE(on.cert.hyperstatic);
    REQUIRE(network_key(on.net, on.cfg.shat, on.cfg.gamma) == window_key(f, gs));
    REQUIRE(std::abs(on.phi - curve_phi(f, gs)) < 1e-9);
    ++checked;
  }
  REQUIRE(checked >= 3);
}

TEST_CASE("explore: a vertex's continuations decided directly agree with the tracer's links",
          "[explore][links]") {
  // Twin of links_at (one linear solve at the vertex: the self-stress eta of the hyperstatic
  // network) by brute force: every isostatic sub-network put 1e-7 off the vertex in each
  // direction and certified there. At every new-contact end of the N = 6 families seeded at
  // gamma = 0.25 the two sets of (network, direction) must be equal.
  Dir dir;
  auto cat = Catalogue::open(dir.file("v.sqlite"), 2, 6, true);
  EnumerateParams ep;
  ep.N = 6, ep.seed_hi = 200, ep.gammas = {0.25};
  enumerate(cat, ep, [](const EnumerateProgress&) {});
  trace_catalogue(cat, TraceParams{}, [](const TraceProgress&) {});
  long vertices = 0, with_other = 0, differ = 0;
  for (const auto& f : read_families(cat, true))
    for (const char* side : {"low", "high"}) {
      const bool low = std::string(side) == "low";
      if ((low ? f.end_low : f.end_high) != "new-contact") continue;
      const auto& rec = low ? f.end_low_record : f.end_high_record;
      const double gv = low ? f.gamma_min : f.gamma_max;
      std::set<std::pair<std::string, int>> direct, linked;
      for (const auto& [c, key] : vertex_continuations<2>(rec, ExploreParams{}))
        direct.insert({key, c.gamma > gv ? +1 : -1});
      for (const auto& l : f.links)
        if (l.side == side) linked.insert({l.network_key, l.direction});
      ++vertices;
      with_other += linked.size() > 1;
      CAPTURE(f.id, side, direct.size(), linked.size());
      if (direct != linked) ++differ;
    }
  INFO("vertices " << vertices << ", with a link to another network " << with_other << ", differing "
                   << differ);
  REQUIRE(vertices >= 20);
  REQUIRE(with_other >= 10);
  REQUIRE(differ == 0);
}

TEST_CASE("explore: N = 8 vertices where two pairs close at once are expanded directly", "[explore]") {
  // At N = 8 some vertices have two closing pairs (small cells: a pair touches through two
  // images); the tracer's link keeps one of them closed and does not continue there. The
  // vertex's own expansion finds the continuing networks: no edge is left failed.
  Dir dir;
  auto cat = Catalogue::open(dir.file("n8.sqlite"), 2, 8, true);
  EnumerateParams ep;
  ep.N = 8, ep.seed_hi = 400, ep.gammas = {0.0, 0.25};
  enumerate(cat, ep, [](const EnumerateProgress&) {});
  // The same catalogue explored on 2 threads: the same families, ids, origins and links.
  auto twin = Catalogue::open(dir.file("n8t.sqlite"), 2, 8, true);
  enumerate(twin, ep, [](const EnumerateProgress&) {});
  const auto r = explore(cat);
  const auto r2 = explore(twin, 0, 2);
  const auto fa = read_families(cat, true);
  require_same_families(fa, read_families(twin, true));
  REQUIRE(r2.families == r.families);
  REQUIRE((r2.seeded.families == r.seeded.families && r2.seeded.duplicates == r.seeded.duplicates));
  CAPTURE(r.families, r.vertices_expanded, r.links_superseded);
  REQUIRE(r.closed);
  REQUIRE(r.vertices_expanded >= 1);
  REQUIRE(r.hyperstatic_vertices >= 1);  // the catalogue's hyperstatic packings expanded too
  REQUIRE(r.links_superseded >= 1);      // links that kept a second closing pair closed
  REQUIRE(r.failures.empty());
  // Run again: the vertices it expanded are in explored_vertices, so nothing is expanded twice
  // and nothing new is found.
  const auto again = explore(cat);
  CAPTURE(again.vertices_expanded, again.hyperstatic_vertices);
  REQUIRE((again.closed && again.families == 0 && again.vertices_expanded == 0 &&
           again.hyperstatic_vertices == 0));
  REQUIRE(read_families(cat, false).size() == fa.size());
  const Graph g(cat);
  REQUIRE(g.unresolved == 0);
}

TEST_CASE("explore: the mirror pass closes the map under x -> -x, gamma -> -gamma", "[explore][families]") {
  Dir dir;
  // Seeded at gamma = 0.1 only: the mirror images (at -0.1 = 0.9 modulo 1) of most families
  // are not seeded, and the vertices do not lead to them.
  auto cat = Catalogue::open(dir.file("mirror.sqlite"), 2, 6, true);
  EnumerateParams ep;
  ep.N = 6, ep.seed_hi = 150, ep.gammas = {0.1};
  enumerate(cat, ep, [](const EnumerateProgress&) {});
  const auto first = explore(cat);
  REQUIRE(first.closed);
  REQUIRE(first.mirror_families == 0);
  // The ends are located to event_tol = 1e-12 in gamma, phi there to the slope times that.
  constexpr double kEndTol = 1e-9;
  // Brute force (no index): a stored family of f's mirror key holds f's reflected curve,
  // [-gamma_max, -gamma_min] shifted by an integer, with phi(-g) = phi(g) at the probe.
  auto image_of = [&](const std::vector<FamilyRecord>& fams, const FamilyRecord& f) -> const FamilyRecord* {
    for (const auto& m : fams)
      for (long n = -2; n <= 2; ++n) {
        const double lo = -f.gamma_max + static_cast<double>(n), hi = -f.gamma_min + static_cast<double>(n);
        const double gp = -f.probe_gamma + static_cast<double>(n);
        if (m.gamma_min - kEndTol <= lo && hi <= m.gamma_max + kEndTol && window_key(m, gp) == f.mirror_key &&
            std::abs(curve_phi(m, gp) - f.probe_phi) < kEndTol)
          return &m;
      }
    return nullptr;
  };
  long missing = 0;
  {
    const auto fams = read_families(cat, true);
    for (const auto& f : fams) missing += image_of(fams, f) == nullptr;
    INFO("families " << fams.size() << ", without their mirror image " << missing);
    REQUIRE(missing > 0);  // the test needs some
  }
  // Resumed with the mirror pass: every family's image is stored, traced from its mirrored
  // snapshot, and an image traced is the reflected curve end to end.
  const auto r = explore(cat, 0, 1, true);
  REQUIRE(r.closed);
  for (const auto& f : r.failures)
    UNSCOPED_INFO("failure: family " << f.family_id << " " << f.side << ": " << f.reason);
  REQUIRE(r.failures.empty());
  REQUIRE(r.mirror_rounds >= 1);
  REQUIRE(r.mirror_families >= missing / 2);  // one image can serve a symmetric pair
  const auto fams = read_families(cat, true);
  std::map<long, const FamilyRecord*> by_id;
  for (const auto& f : fams) by_id[f.id] = &f;
  long traced = 0;
  for (const auto& f : fams) {
    INFO("family " << f.id << " [" << f.gamma_min << ", " << f.gamma_max << "]");
    REQUIRE(image_of(fams, f) != nullptr);
    if (f.origin_side != "mirror") continue;
    ++traced;
    const FamilyRecord& o = *by_id.at(f.origin_family_id);  // f is o's image: exactly
    const double shift = f.gamma_min + o.gamma_max;
    REQUIRE(std::abs(shift - std::round(shift)) < kEndTol);
    REQUIRE(std::abs((f.gamma_max - f.gamma_min) - (o.gamma_max - o.gamma_min)) < kEndTol);
    // phi at the ends (phi_min / phi_max are minima over sampled points, which differ)
    REQUIRE(std::abs(f.points.front().phi - o.points.back().phi) < kEndTol);
    REQUIRE(std::abs(f.points.back().phi - o.points.front().phi) < kEndTol);
    REQUIRE(f.end_low == o.end_high);
    REQUIRE(f.end_high == o.end_low);
  }
  REQUIRE(traced == r.mirror_families);
  // Closed under both now: a rerun adds nothing.
  const auto again = explore(cat, 0, 1, true);
  REQUIRE((again.closed && again.families == 0 && again.mirror_families == 0));
}

TEST_CASE("explore: stopped by a budget again and again, then resumed, gives the families and ids of one run",
          "[explore][families]") {
  // The budget is checked between rounds (each round one transaction), so every resumed run
  // starts at a round boundary and goes on as one run does: same ids, origins, links and
  // members, the mirror rounds included. (A round stored in part permuted ids: the rest of
  // its edges were traced with the next round's.)
  Dir dir;
  EnumerateParams ep;
  ep.N = 6, ep.seed_hi = 150, ep.gammas = {0.0, 0.25};
  auto whole = Catalogue::open(dir.file("whole.sqlite"), 2, 6, true);
  auto parts = Catalogue::open(dir.file("parts.sqlite"), 2, 6, true);
  enumerate(whole, ep, [](const EnumerateProgress&) {});
  enumerate(parts, ep, [](const EnumerateProgress&) {});
  const auto one = explore(whole, 0, 1, true);
  REQUIRE(one.closed);
  long runs = 0;
  for (;;) {
    const auto r = explore(parts, 5, 1, true);
    ++runs;
    if (r.closed) break;
    REQUIRE(r.families >= 5);  // a run stops only once the budget is reached
    REQUIRE(runs < 1000);
  }
  INFO("families " << one.families << " in one run, resumed " << runs << " times");
  REQUIRE(runs >= 3);  // the test needs stops in several rounds
  require_same_families(read_families(whole, true), read_families(parts, true));
}
