#include "explore.hpp"

#include <chrono>
#include <cmath>
#include <deque>
#include <set>
#include <tuple>

#include "family_store.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/network/network_key.hpp"

namespace jamfam {

namespace {
// The family through the vertex `vertex` (a new-contact end record) on the network that
// drops one contact of the vertex's hyperstatic network and whose key is `key`, started
// `offset` in gamma from the vertex in `direction` (where the dropped pair opens).
template <int D>
FamilyRecord trace_from_vertex(const std::string& vertex, const std::string& key, int direction,
                               const ExploreParams& p) {
  auto j = nlohmann::json::parse(vertex);
  // End records were wrapped into the cell at the traced gamma; the canonical frame shifted
  // gamma by an integer since, which tilts the cell: wrap x again (y and z are unchanged).
  {
    const double L = j["L"].get<double>(), g = j["gamma"].get<double>();
    for (auto& x : j["positions"]) {
      const double sx = x[0].get<double>() / L - g * x[1].get<double>() / L;
      x[0] = x[0].get<double>() - L * std::floor(sx);
    }
  }
  const Configuration<D> at = configuration_from_json<D>(j);
  // The vertex's network: the family's contacts and the pair that closed there (and a
  // contact whose force vanishes there too, at a degenerate vertex: it still touches).
  const ContactNetwork<D> plus = read_network(at, ContactParams{kTouchTol});
  std::vector<int> z(at.N(), 0);
  for (const auto& c : plus.contacts) ++z[c.i], ++z[c.j];
  for (std::size_t k = 0; k < plus.contacts.size(); ++k) {
    // As links_at: no particle left with D contacts or fewer (catalogues traced before that
    // rule may list such links; none of them is a family).
    if (z[plus.contacts[k].i] - 1 <= D || z[plus.contacts[k].j] - 1 <= D) continue;
    ContactNetwork<D> nk = plus;
    nk.contacts.erase(nk.contacts.begin() + static_cast<long>(k));
    if (nk.contacts.size() != static_cast<std::size_t>(nk.isostatic_count())) continue;
    if (network_key(nk, at.shat, at.gamma) != key) continue;
    Configuration<D> c = at;
    c.gamma = at.gamma + direction * p.vertex_offset;
    const auto nr = newton_onset(c, nk, p.trace.continuation.corrector);
    if (nr.status != NewtonStatus::Converged)
      throw NumericError("explore: Newton off the vertex on the continuing network: " + to_string(nr.status));
    c.x = nr.x, c.a = nr.a;
    FamilyRecord f = trace_family(c, p.trace.continuation, RederiveParams{});
    bool has_key = false;
    for (const auto& w : f.window_keys) has_key = has_key || w.network_key == key;
    if (!has_key) throw NumericError("explore: the start off the vertex re-derives another network");
    return f;
  }
  throw NumericError("explore: no sub-network of the vertex's network (" +
                     std::to_string(plus.contacts.size()) + " contacts) has the link's key");
}

struct Edge {
  long family_id;
  std::string side;
  std::string key;
  int direction;
  const FamilyRecord* from;
  std::size_t link;
};
}  // namespace

ExploreProgress explore_catalogue(Catalogue& cat, const ExploreParams& p,
                                  const std::function<void(const ExploreProgress&)>& report) {
  p.validate();
  const int dim = cat.dim();
  if (dim != 2 && dim != 3)
    throw InvalidArgument("explore: catalogue dim must be 2 or 3, got " + std::to_string(dim));
  const auto t0 = std::chrono::steady_clock::now();
  ExploreProgress pr;
  pr.seeded = trace_catalogue(cat, p.trace, [](const TraceProgress&) {});
  std::deque<FamilyRecord> fams;
  for (auto& f : read_families(cat, true)) fams.push_back(std::move(f));
  FamilyIndex index;
  for (const auto& f : fams) index.add(f);
  const double tol = p.trace.member_tol;
  // Edges already tried in this run that led nowhere new (a failure, or a stored curve the
  // link look-up did not find): not tried twice.
  std::set<std::tuple<long, std::string, std::size_t>> tried;
  std::set<long> held;  // catalogued packings on a family
  for (long m : family_members(cat)) held.insert(m);
  auto untraced = [&] {
    std::vector<Edge> out;
    for (const auto& f : fams)
      for (std::size_t k = 0; k < f.links.size(); ++k) {
        const auto& l = f.links[k];
        if (l.is_self || tried.count({f.id, l.side, k})) continue;
        if (index.find(l.gamma, l.network_key, curve_phi(f, l.gamma), tol)) continue;
        out.push_back({f.id, l.side, l.network_key, l.direction, &f, k});
      }
    return out;
  };
  for (;;) {
    const auto edges = untraced();
    pr.pending = static_cast<long>(edges.size());
    if (edges.empty()) {
      pr.closed = true;
      break;
    }
    if (p.max_families > 0 && pr.families >= p.max_families) break;
    ++pr.rounds;
    for (const auto& e : edges) {
      if (p.max_families > 0 && pr.families >= p.max_families) break;
      const auto& l = e.from->links[e.link];
      // An earlier edge of this round may have traced it already.
      if (index.find(l.gamma, l.network_key, curve_phi(*e.from, l.gamma), tol)) continue;
      tried.insert({e.family_id, e.side, e.link});
      const std::string& vertex = e.side == "low" ? e.from->end_low_record : e.from->end_high_record;
      FamilyRecord g;
      try {
        g = dim == 2 ? trace_from_vertex<2>(vertex, e.key, e.direction, p)
                     : trace_from_vertex<3>(vertex, e.key, e.direction, p);
      } catch (const InvalidArgument& err) {  // the start off the vertex did not certify
        pr.failures.push_back({e.family_id, e.side, e.key, err.what()});
        continue;
      } catch (const NumericError& err) {
        pr.failures.push_back({e.family_id, e.side, e.key, err.what()});
        continue;
      }
      if (index.find_same(g, tol)) {
        ++pr.duplicates;
        continue;
      }
      g.start_packing_id = 0;
      g.origin_family_id = e.family_id;
      g.origin_side = e.side;
      // Catalogued packings on the new curve that no family holds yet become its members.
      for (const auto& w : g.window_keys)
        for (const auto& r : cat.packings(std::nullopt, w.network_key))
          if (!r.hyperstatic && !held.count(r.id) && on_family(g, r.gamma, r.network_key, r.phi, tol))
            g.members.push_back(r.id), held.insert(r.id);
      g.id = add_family(cat, g);
      fams.push_back(std::move(g));
      index.add(fams.back());
      ++pr.families;
      pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      report(pr);
    }
  }
  resolve_mirrors(cat, fams, index, tol);
  pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return pr;
}

}  // namespace jamfam
