#include "explore.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include "explore_work.hpp"
#include "family_store.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/base/params.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/sql.hpp"
#include "paths.hpp"

namespace jamfam {

namespace {
// The family through the vertex `vertex` (a new-contact end record) on the network that
// drops one contact of the vertex's hyperstatic network and whose key is `key`, started
// `offset` in gamma from the vertex in `direction` (where the dropped pair opens).
template <int D>
Configuration<D> vertex_configuration(const std::string& vertex) {
  auto j = nlohmann::json::parse(vertex);
  // Catalogues traced before canonical_frame re-wrapped end records hold them wrapped at the
  // traced gamma, outside the cell of their shifted gamma: wrap x again (a no-op otherwise).
  {
    const double L = j["L"].get<double>(), g = j["gamma"].get<double>();
    for (auto& x : j["positions"]) {
      const double sx = x[0].get<double>() / L - g * x[1].get<double>() / L;
      x[0] = x[0].get<double>() - L * std::floor(sx);
    }
  }
  return configuration_from_json<D>(j);
}

// Calls visit(nk) for every sub-network of `plus` that drops m = Nc - (D N' - D + 1) contacts
// (1 to 3) and leaves no particle with D contacts or fewer; stops when visit returns true.
template <int D, class Visit>
void isostatic_subnetworks(const ContactNetwork<D>& plus, int N, Visit&& visit) {
  const int m = static_cast<int>(plus.contacts.size()) - plus.isostatic_count();
  const int nc = static_cast<int>(plus.contacts.size());
  if (m < 1 || m > 3)
    throw NumericError("explore: the vertex's network has " + std::to_string(m) +
                       " contacts beyond the isostatic count (1 to 3 are handled)");
  std::vector<int> drop(m);
  for (int q = 0; q < m; ++q) drop[q] = q;
  for (;;) {
    std::vector<int> z(N, 0);
    std::vector<char> dropped(nc, 0);
    for (int q : drop) dropped[q] = 1;
    ContactNetwork<D> nk = plus;
    nk.contacts.clear();
    for (int c = 0; c < nc; ++c)
      if (!dropped[c])
        nk.contacts.push_back(plus.contacts[c]), ++z[plus.contacts[c].i], ++z[plus.contacts[c].j];
    bool ok = true;
    for (int q : drop) ok = ok && z[plus.contacts[q].i] > D && z[plus.contacts[q].j] > D;
    if (ok && visit(nk)) return;
    int q = m - 1;  // the next m-subset in lexicographic order
    while (q >= 0 && drop[q] == nc - m + q) --q;
    if (q < 0) return;
    ++drop[q];
    for (int r = q + 1; r < m; ++r) drop[r] = drop[r - 1] + 1;
  }
}

}  // namespace

// Declared in explore.hpp.
template <int D>
std::vector<std::pair<Configuration<D>, std::string>> vertex_continuations(const std::string& vertex,
                                                                           const ExploreParams& p) {
  const Configuration<D> at = vertex_configuration<D>(vertex);
  const ContactNetwork<D> plus = read_network(at, ContactParams{kTouchTol});
  std::vector<std::pair<Configuration<D>, std::string>> out;
  isostatic_subnetworks<D>(plus, at.N(), [&](const ContactNetwork<D>& nk) {
    const std::string key = network_key(nk, at.shat, at.gamma);
    for (int dir : {-1, +1}) {
      Configuration<D> c = at;
      c.gamma = at.gamma + dir * p.vertex_offset;
      const auto nr = newton_onset(c, nk, p.trace.continuation.corrector);
      if (nr.status != NewtonStatus::Converged) continue;
      c.x = nr.x, c.a = nr.a;
      const auto on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
      if (!on.cert.certified || on.cert.hyperstatic) continue;
      if (network_key(on.net, on.cfg.shat, on.cfg.gamma) != key) continue;
      out.emplace_back(on.cfg, key);
    }
    return false;
  });
  return out;
}

template std::vector<std::pair<Configuration<2>, std::string>> vertex_continuations<2>(const std::string&,
                                                                                       const ExploreParams&);
template std::vector<std::pair<Configuration<3>, std::string>> vertex_continuations<3>(const std::string&,
                                                                                       const ExploreParams&);

// Declared in explore.hpp.
template <int D>
FamilyRecord trace_from_vertex(const std::string& vertex, const std::string& key, int direction,
                               const ExploreParams& p) {
  const Configuration<D> at = vertex_configuration<D>(vertex);
  // The vertex's network: the family's contacts and the pair that closed there (and a
  // contact whose force vanishes there too, at a degenerate vertex: it still touches). The
  // link's network drops one contact, or more where several pairs close at once (the
  // tracer's link then dropped one of the family's contacts or its closing pair, and the
  // other closing pairs are not in it).
  const ContactNetwork<D> plus = read_network(at, ContactParams{kTouchTol});
  std::optional<FamilyRecord> found;
  isostatic_subnetworks<D>(plus, at.N(), [&](const ContactNetwork<D>& nk) {
    if (network_key(nk, at.shat, at.gamma) != key) return false;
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
    found = std::move(f);
    return true;
  });
  if (!found)
    throw NumericError("explore: no sub-network of the vertex's network (" +
                       std::to_string(plus.contacts.size()) + " contacts) has the link's key");
  return std::move(*found);
}
template FamilyRecord trace_from_vertex<2>(const std::string&, const std::string&, int, const ExploreParams&);
template FamilyRecord trace_from_vertex<3>(const std::string&, const std::string&, int, const ExploreParams&);

// Declared in explore.hpp.
template <int D>
Configuration<D> snapshot_configuration(const FamilyRecord& f, double near, bool mirror) {
  const auto* best = static_cast<const std::pair<double, std::string>*>(nullptr);
  for (const auto& s : f.snapshots) {
    const bool interior = s.first > f.gamma_min + kFrameSlack && s.first < f.gamma_max - kFrameSlack;
    if (interior && (!best || std::abs(s.first - near) < std::abs(best->first - near))) best = &s;
  }
  if (!best) throw InvalidArgument("family " + std::to_string(f.id) + " has no interior snapshot");
  Configuration<D> c = vertex_configuration<D>(f.end_low_record);
  const auto j = nlohmann::json::parse(best->second);
  const double sign = mirror ? -1.0 : 1.0;
  c.gamma = sign * static_cast<double>(j.at("gamma"));
  c.a = static_cast<double>(j.at("a"));
  c.x.clear();
  for (const auto& q : j.at("positions")) {
    Vec<D> v;
    for (int k = 0; k < D; ++k) v[k] = static_cast<double>(q.at(k));
    v[0] = sign * v[0];
    c.x.push_back(v);
  }
  return c;
}
template Configuration<2> snapshot_configuration<2>(const FamilyRecord&, double, bool);
template Configuration<3> snapshot_configuration<3>(const FamilyRecord&, double, bool);

namespace {
struct Edge {
  long family_id;
  std::string side;
  std::string key;
  int direction;
  const FamilyRecord* from;
  std::size_t link;
};
}  // namespace

namespace {
// A step that may fail for a reason the caller reports: a start off a vertex that does not
// certify (InvalidArgument) or a numeric library's failure (NumericError).
template <class T>
struct Attempt {
  std::optional<T> value;
  std::string error;
};
template <class F>
auto attempt(F&& f) -> Attempt<std::invoke_result_t<F&>> {
  Attempt<std::invoke_result_t<F&>> a;
  try {
    a.value.emplace(f());
  } catch (const InvalidArgument& e) {
    a.error = e.what();
  } catch (const NumericError& e) {
    a.error = e.what();
  }
  return a;
}

// paths: explore_paths (only the edges paths need; the chosen seeds into *seeds), or nullptr
// for the whole graph.
// Thrown by explore_d when it has written a plan (ExploreWork): the explore stops there.
struct PlanStop {};

// work: ExploreWork or nullptr. pr: the progress (also when a plan stops the explore).
template <int D>
void explore_d(Catalogue& cat, const ExploreParams& p,
               const std::function<void(const ExploreProgress&)>& report, const PathParams* paths,
               std::vector<PathSeed>* seeds, const ExploreWork* work, ExploreProgress& pr) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool fwd = paths != nullptr;
  pr.seeded = trace_catalogue(
      cat, p.trace, [](const TraceProgress&) {}, p.threads);
  std::deque<FamilyRecord> fams;
  for (auto& f : read_families(cat, true)) fams.push_back(std::move(f));
  FamilyIndex index;
  std::map<long, FamilyRecord*> by_id;  // deque elements stay put as families are appended
  for (auto& f : fams) index.add(f), by_id[f.id] = &f;
  const double tol = p.trace.member_tol;
  // Edges already tried in this run that led nowhere new (a failure, or a stored curve the
  // link look-up did not find): not tried twice.
  std::set<std::tuple<long, std::string, std::size_t>> tried;
  std::set<long> mirror_tried;  // families whose mirror image this run traced (or tried)
  std::set<long> held;          // catalogued packings on a family
  for (long m : family_members(cat)) held.insert(m);
  // The isostatic packings on no family yet, by key (without their records: read once).
  struct Loose {
    long id;
    double gamma, phi;
  };
  std::map<std::string, std::vector<Loose>> loose;
  std::map<long, double> packing_gamma;
  for (const auto& r : cat.packings()) {
    packing_gamma[r.id] = r.gamma;
    if (!r.hyperstatic && !held.count(r.id)) loose[r.network_key].push_back({r.id, r.gamma, r.phi});
  }
  // Link edges that did not continue, by vertex (family id, side); vertices expanded.
  std::map<std::pair<long, std::string>, std::vector<ExploreFailure>> failed_at;
  std::set<std::pair<long, std::string>> expanded;
  // Vertices expanded by earlier runs (explored_vertices): their continuations are stored.
  const std::set<std::string> explored = explored_vertices(cat);
  auto vertex_name = [](long id, const std::string& side) {
    return "family:" + std::to_string(id) + ":" + side;
  };
  for (const auto& f : fams)
    for (const char* side : {"low", "high"})
      if (explored.count(vertex_name(f.id, side))) expanded.insert({f.id, side});
  // Each round (and each phase before the rounds) is one transaction (SqlBatch): a run killed
  // at any moment loses at most the round in progress, which the rerun replays from its start
  // as one run would do it, and --max-families is checked between rounds, so a run stopped
  // by it and resumed gives the families and ids of one run. (A round stored in part would
  // not resume as one run goes on: the rest of its edges would be traced together with the
  // next round's, in family-id order, and the vertices its edges failed at expanded after
  // them, not before: other ids.) A plan stop within a round rolls the round back the same way.
  const bool planning = work && !work->plan.empty();
  SqlBatch batch(cat.sql(), std::numeric_limits<int>::max());
  // A duplicate is a curve a stored family holds whole (find_containing): a trace of the
  // same network cut short elsewhere does not hold this one's points.
  auto store = [&](FamilyRecord g, long from_id, const std::string& side, long start_packing = 0) {
    if (index.find_containing(g, tol)) {
      ++pr.duplicates;
      return;
    }
    g.start_packing_id = start_packing;
    g.origin_family_id = from_id;
    g.origin_side = side;
    // Catalogued packings on the new curve that no family holds yet become its members.
    for (const auto& w : g.window_keys) {
      const auto it = loose.find(w.network_key);
      if (it == loose.end()) continue;
      for (const auto& r : it->second)
        if (!held.count(r.id) && on_family(g, r.gamma, w.network_key, r.phi, tol))
          g.members.push_back(r.id), held.insert(r.id);
    }
    batch.tick();
    g.id = add_family(cat, g);
    fams.push_back(std::move(g));
    index.add(fams.back());
    by_id[fams.back().id] = &fams.back();
    ++pr.families;
    pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report(pr);
  };
  // Paths: the earliest start (seed gamma, in the family's frame) of every family a path from
  // the seeds reaches through stored families (forward_links), recomputed each round; the
  // edges at a family's high end are needed while that start is less than the span behind it.
  std::map<long, double> reach;
  auto update_reach = [&] {
    reach.clear();
    std::deque<long> queue;
    for (const auto& sd : *seeds)
      if (!reach.count(sd.family_id) || sd.gamma < reach[sd.family_id])
        reach[sd.family_id] = sd.gamma, queue.push_back(sd.family_id);
    while (!queue.empty()) {
      const FamilyRecord& f = *by_id.at(queue.front());
      queue.pop_front();
      const double start = reach.at(f.id);
      if (f.gamma_max - start >= paths->span - kGammaRoundOff) continue;
      for (const auto& [g, offset] : forward_links(f, index, tol)) {
        const auto it = reach.find(g->id);
        if (it == reach.end() || start - offset < it->second - kGammaRoundOff)
          reach[g->id] = start - offset, queue.push_back(g->id);
      }
    }
  };
  auto short_of_span = [&](const FamilyRecord& f) {
    const auto it = reach.find(f.id);
    return it != reach.end() && f.gamma_max - it->second < paths->span - kGammaRoundOff;
  };
  auto untraced = [&] {
    std::vector<Edge> out;
    for (const auto& f : fams)
      for (std::size_t k = 0; k < f.links.size(); ++k) {
        const auto& l = f.links[k];
        if (l.is_self || !l.continues || tried.count({f.id, l.side, k})) continue;
        if (fwd && !(is_forward_link(l) && short_of_span(f))) continue;
        if (index.find_link(f, l, tol)) continue;
        out.push_back({f.id, l.side, l.network_key, l.direction, &f, k});
      }
    return out;
  };
  // A new-contact end with no link to another network (each sub-network's linear forces had a
  // sign the link rule refused, or a force vanishes there too), and a rattler-cage vertex (the
  // tracer lists no links there): expanded directly as well.
  auto lone_vertices = [&] {
    long n = 0;
    for (const auto& f : fams)
      for (const char* side : {"low", "high"}) {
        const std::pair<long, std::string> v{f.id, side};
        if (!is_graph_vertex(v.second == "low" ? f.end_low : f.end_high,
                             v.second == "low" ? f.detail_low : f.detail_high) ||
            expanded.count(v) || failed_at.count(v))
          continue;
        if (fwd && !(v.second == "high" && short_of_span(f))) continue;
        bool other = false;  // a link going on (paths: in +gamma)
        for (const auto& l : f.links)
          other = other || (fwd ? is_forward_link(l) : l.side == v.second && !l.is_self && l.continues);
        if (!other) failed_at[v], ++n;
      }
    return n;
  };
  const auto budget_left = [&] { return p.max_families == 0 || pr.families < p.max_families; };
  using Continuations = std::vector<std::pair<Configuration<D>, std::string>>;
  // With a plan (ExploreWork): at least plan_min items no results file holds are written to it
  // and the explore stops (the round in progress rolled back: `batch` above).
  auto plan_or_go = [&](std::vector<ExploreItem>&& missing) {
    if (!planning || missing.empty() || static_cast<long>(missing.size()) < work->plan_min) return;
    pr.planned = static_cast<long>(missing.size());
    write_explore_plan(work->plan, ExplorePlan{D, cat.N(), params_to_json(p), std::move(missing)});
    throw PlanStop{};
  };
  // A batch of n items of one kind (explore_work.hpp): input(i) is item i's input. Without
  // ExploreWork each is compute(i) on p.threads threads; with it, an item the results files
  // hold is taken from them (decoded: what compute(i) gives), and with a plan a batch of at
  // least plan_min items they lack is written to the plan and the explore stopped before it
  // (PlanStop, after committing). done(i, result) in item order: ids do not depend on threads.
  auto run_items = [&](const char* kind, long n, auto&& input, auto&& compute, auto&& decode, auto&& done) {
    using R = std::decay_t<decltype(compute(0L))>;
    std::vector<std::optional<R>> have(work ? static_cast<std::size_t>(n) : 0);
    if (work) {
      std::vector<ExploreItem> missing;
      for (long i = 0; i < n; ++i) {
        ExploreItem it{kind, input(i)};
        if (work->results)
          if (auto r = work->results->find(it)) {
            have[static_cast<std::size_t>(i)].emplace(decode(std::move(*r)));
            ++pr.from_results;
            continue;
          }
        missing.push_back(std::move(it));
      }
      plan_or_go(std::move(missing));
    }
    run_ordered(
        n, p.threads,
        [&](long i) -> R {
          if (work) {
            auto& h = have[static_cast<std::size_t>(i)];
            if (h) return std::move(*h);
          }
          return compute(i);
        },
        done);
  };
  auto decode_family = [](ExploreResults::Result&& r) {
    Attempt<FamilyRecord> a;
    a.error = std::move(r.error);
    if (a.error.empty()) a.value = std::move(r.family);
    return a;
  };
  // Each vertex record's continuations (vertex_continuations), on p.threads threads.
  auto expand = [&](const std::vector<std::string>& records) {
    std::vector<Attempt<Continuations>> out(records.size());
    run_items(
        "continuations", static_cast<long>(records.size()),
        [&](long i) {
          return nlohmann::json{{"vertex", records[static_cast<std::size_t>(i)]}};
        },
        [&](long i) {
          return attempt([&] { return vertex_continuations<D>(records[static_cast<std::size_t>(i)], p); });
        },
        [](ExploreResults::Result&& r) {
          Attempt<Continuations> a;
          a.error = std::move(r.error);
          if (!a.error.empty()) return a;
          a.value.emplace();
          for (const auto& c : r.continuations)
            a.value->emplace_back(configuration_exact<D>(c.at("start")), c.at("key").get<std::string>());
          return a;
        },
        [&](long i, Attempt<Continuations>&& r) { out[static_cast<std::size_t>(i)] = std::move(r); });
    return out;
  };
  // Continuations off vertices that no stored family carries, traced on p.threads threads;
  // done(i, family or error) in start order, so ids do not depend on the thread count.
  auto trace_starts = [&](const std::vector<Configuration<D>>& starts, auto&& done) {
    run_items(
        "trace", static_cast<long>(starts.size()),
        [&](long i) {
          return nlohmann::json{{"start", configuration_exact_json(starts[static_cast<std::size_t>(i)])}};
        },
        [&](long i) {
          return attempt([&] {
            return trace_family(starts[static_cast<std::size_t>(i)], p.trace.continuation, RederiveParams{});
          });
        },
        decode_family, done);
  };
  auto is_new = [&](const Configuration<D>& c, const std::string& key) {
    return !index.find(c.gamma, key, packing_fraction(D, c.shat, c.a, c.L), tol);
  };
  // Hyperstatic packings of the catalogue are vertices too: their continuations decided
  // directly, and the families not stored traced from there (origin: that packing, as
  // start_packing_id, like a seeded family). Vertices with more than 3 contacts beyond the
  // isostatic count are skipped (counted).
  {
    std::vector<long> ids;
    std::vector<double> at;  // the packing's gamma
    std::vector<std::string> records;
    for (auto& r : cat.packings())
      if (r.hyperstatic && !explored.count("packing:" + std::to_string(r.id)))
        ids.push_back(r.id), at.push_back(r.gamma), records.push_back(stored_record(r, cat.path()).dump());
    const auto ex = expand(records);
    std::vector<Configuration<D>> starts;
    std::vector<std::size_t> from;         // the packing each start leaves
    std::vector<long> left(ex.size(), 0);  // its starts not handled yet
    std::vector<char> failed(ex.size(), 0);
    for (std::size_t i = 0; i < ex.size(); ++i) {
      if (!ex[i].value) {  // more than 3 contacts beyond isostatic, or its network unreadable
        ++pr.hyperstatic_skipped;
        continue;
      }
      ++pr.hyperstatic_vertices;
      for (const auto& [c, key] : *ex[i].value) {
        // Paths take the continuations in +gamma only; the packing is then not marked
        // explored (its other continuations are not stored), so `jamfam explore` expands it.
        if (fwd && c.gamma < at[i]) {
          failed[i] = 1;
          continue;
        }
        if (is_new(c, key)) starts.push_back(c), from.push_back(i), ++left[i];
      }
    }
    // A packing is marked explored once each of its starts is stored (its continuations are
    // not stored as links: a run stopped before would lose them); one with a failed start is
    // expanded, and its failure reported, again on the next run.
    std::vector<std::string> done;
    for (std::size_t i = 0; i < ex.size(); ++i)
      if (left[i] == 0 && !failed[i]) done.push_back("packing:" + std::to_string(ids[i]));
    trace_starts(starts, [&](long i, Attempt<FamilyRecord>&& t) {
      const std::size_t k = from[static_cast<std::size_t>(i)];
      if (!t.value) {
        pr.failures.push_back({0, "", "", "a continuation of a hyperstatic packing: " + t.error, 0, ids[k]});
        failed[k] = 1;
      } else {
        store(std::move(*t.value), 0, "", ids[k]);
      }
      if (--left[k] == 0 && !failed[k]) done.push_back("packing:" + std::to_string(ids[k]));
    });
    mark_explored(cat, done);
    batch.commit();
  }
  if (fwd) {
    std::vector<const FamilyRecord*> all;
    for (const auto& f : fams) all.push_back(&f);
    *seeds = path_seeds(
        all,
        [&](long id) {
          const auto it = packing_gamma.find(id);
          if (it == packing_gamma.end())
            throw CorruptError("catalogue '" + cat.path() + "': a family starts from packing " +
                               std::to_string(id) +
                               ", which is not in table packings (the family tables are "
                               "damaged; `jamfam check " +
                               cat.path() + "` lists what is wrong)");
          return it->second;
        },
        paths->max_paths);
  }
  for (;;) {
    if (fwd) update_reach();
    const auto edges = untraced();
    pr.pending = static_cast<long>(edges.size());
    const long lone = lone_vertices();
    if (edges.empty() && lone == 0) {
      // Closed under the vertices: now the mirror images of the families whose partner is
      // not stored (each tried once per run), whose own edges the next rounds follow.
      std::vector<Configuration<D>> starts;
      std::vector<long> from;
      if (p.mirror && !fwd) {
        if (!budget_left()) break;  // the mirror round not started: not closed
        batch.commit();
        resolve_mirrors(cat, fams, index, tol);
        // A family's mirror image is stored when a family of its mirror key through its
        // mirrored probe point holds its whole reflected range [-gamma_max, -gamma_min] (the
        // partner resolve_mirrors pairs may be a trace of that network cut short elsewhere).
        auto mirrored = [&](const FamilyRecord& f) {
          return index.find_holding(-f.probe_gamma, f.mirror_key, f.probe_phi, -f.gamma_max, -f.gamma_min,
                                    tol);
        };
        for (const auto& f : fams)
          if (!f.mirror_key.empty() && !mirrored(f) && mirror_tried.insert(f.id).second) {
            auto a = attempt([&] { return snapshot_configuration<D>(f, f.probe_gamma, true); });
            if (a.value)
              starts.push_back(std::move(*a.value)), from.push_back(f.id);
            else
              pr.failures.push_back({f.id, "mirror", "", "its mirror image: " + a.error, 0});
          }
      }
      if (starts.empty()) {
        pr.closed = true;
        break;
      }
      ++pr.mirror_rounds;
      trace_starts(starts, [&](long i, Attempt<FamilyRecord>&& t) {
        const long id = from[static_cast<std::size_t>(i)];
        if (!t.value) {
          pr.failures.push_back({id, "mirror", "", "its mirror image: " + t.error, 0});
          return;
        }
        const long before = pr.families;
        store(std::move(*t.value), id, "mirror");
        pr.mirror_families += pr.families - before;
      });
      batch.commit();
      continue;
    }
    if (!budget_left()) break;  // between rounds only: a resumed run goes on as one run
    ++pr.rounds;
    // Link edges: traced on p.threads threads, stored in edge order (ids do not depend on the
    // thread count). An edge whose link a family stored earlier in this round now carries is
    // skipped, as a serial run would skip it before tracing.
    batch.tick();  // the round's transaction, which the vertices' links join
    const auto vertex_of = [](const Edge& e) -> const std::string& {
      return e.side == "low" ? e.from->end_low_record : e.from->end_high_record;
    };
    run_items(
        "vertex_trace", static_cast<long>(edges.size()),
        [&](long i) {
          const auto& e = edges[static_cast<std::size_t>(i)];
          return nlohmann::json{{"vertex", vertex_of(e)}, {"key", e.key}, {"direction", e.direction}};
        },
        [&](long i) {
          const auto& e = edges[static_cast<std::size_t>(i)];
          return attempt([&] { return trace_from_vertex<D>(vertex_of(e), e.key, e.direction, p); });
        },
        decode_family,
        [&](long i, Attempt<FamilyRecord>&& t) {
          const auto& e = edges[static_cast<std::size_t>(i)];
          const auto& l = e.from->links[e.link];
          if (index.find_link(*e.from, l, tol)) return;
          tried.insert({e.family_id, e.side, e.link});
          if (!t.value) {
            failed_at[{e.family_id, e.side}].push_back({e.family_id, e.side, e.key, t.error, e.direction});
            return;
          }
          store(std::move(*t.value), e.family_id, e.side);
        });
    // Vertices whose link did not continue (several pairs closing at once, or a force zero
    // there too) and lone vertices: their continuations decided directly (in parallel), what
    // they showed stored as links, and the continuations not stored yet traced (in parallel,
    // stored in order).
    std::vector<std::pair<long, std::string>> todo;
    for (const auto& [v, fails] : failed_at)
      if (!expanded.count(v)) todo.push_back(v);
    std::vector<std::string> records;
    for (const auto& [id, side] : todo)
      records.push_back(side == "low" ? by_id.at(id)->end_low_record : by_id.at(id)->end_high_record);
    const auto ex = expand(records);
    // The continuations not stored yet, traced after the vertices' links are stored.
    std::vector<Configuration<D>> starts;
    std::vector<std::size_t> from;  // the vertex (index into todo) each start leaves
    for (std::size_t i = 0; i < todo.size(); ++i) {
      if (!ex[i].value) continue;
      const double gvr = nlohmann::json::parse(records[i])["gamma"];
      for (const auto& [c, key] : *ex[i].value)
        if (is_new(c, key) && (!fwd || c.gamma > gvr)) starts.push_back(c), from.push_back(i);
    }
    for (std::size_t i = 0; i < todo.size(); ++i) {
      const auto& v = todo[i];
      expanded.insert(v);
      auto& fails = failed_at[v];
      if (!ex[i].value) {
        if (fails.empty())  // a lone vertex (no link there failed): its expansion is the failure
          fails.push_back({v.first, v.second, "", "the vertex's own expansion: " + ex[i].error, 0});
        else
          for (auto& f : fails) f.reason += "; the vertex's own expansion: " + ex[i].error;
        pr.failures.insert(pr.failures.end(), fails.begin(), fails.end());
        continue;
      }
      FamilyRecord& fam = *by_id.at(v.first);
      ++pr.vertices_expanded;
      pr.links_superseded += static_cast<long>(fails.size());
      // Store what the vertex showed: the failed links do not continue; the continuations
      // that are not the family itself (going back) nor a link already stored are links.
      const double gv = v.second == "low" ? fam.gamma_min : fam.gamma_max;
      const int back = v.second == "low" ? +1 : -1;
      const double gvr = nlohmann::json::parse(records[i])["gamma"];
      std::vector<std::pair<std::string, int>> continuing;
      for (const auto& [c, key] : *ex[i].value) continuing.emplace_back(key, c.gamma > gvr ? +1 : -1);
      std::set<std::pair<std::string, int>> have;
      for (const auto& l : fam.links)
        if (l.side == v.second && l.continues) have.insert({l.network_key, l.direction});
      std::vector<std::string> dead;
      for (const auto& f : fails)
        if (std::find(continuing.begin(), continuing.end(),
                      std::make_pair(f.network_key, f.failed_direction)) == continuing.end())
          dead.push_back(f.network_key);
      std::vector<FamilyLinkRow> added;
      for (const auto& [key, d] : continuing) {
        if ((d == back && key == window_key(fam, gv)) || have.count(std::make_pair(key, d))) continue;
        added.push_back({v.second, gv, key, d, false, true});
        have.insert(std::make_pair(key, d));
      }
      set_vertex_links(cat, fam.id, v.second, dead, added);
      mark_explored(cat, {vertex_name(fam.id, v.second)});  // its continuations are links now
      for (auto& l : fam.links)
        if (l.side == v.second && !l.is_self &&
            std::find(dead.begin(), dead.end(), l.network_key) != dead.end())
          l.continues = false;
      fam.links.insert(fam.links.end(), added.begin(), added.end());
    }
    trace_starts(starts, [&](long i, Attempt<FamilyRecord>&& t) {
      const auto& v = todo[from[static_cast<std::size_t>(i)]];
      if (!t.value) {
        pr.failures.push_back({v.first, v.second, "", "a direct continuation: " + t.error, 0});
        return;
      }
      store(std::move(*t.value), v.first, v.second);
    });
    batch.commit();
  }
  batch.commit();
  resolve_mirrors(cat, fams, index, tol);
  pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

namespace {
// explore_d for the catalogue's dimension (`what` names the command in the error).
ExploreProgress explore_dim(Catalogue& cat, const ExploreParams& p,
                            const std::function<void(const ExploreProgress&)>& report,
                            const PathParams* paths, std::vector<PathSeed>* seeds, const char* what,
                            const ExploreWork* work = nullptr) {
  const int dim = cat.dim();
  if (dim != 2 && dim != 3)
    throw InvalidArgument(std::string(what) + ": catalogue dim must be 2 or 3, got " + std::to_string(dim));
  const FamilyWriterLock lock(cat, what);
  const auto t0 = std::chrono::steady_clock::now();
  ExploreProgress pr;
  try {
    if (dim == 2)
      explore_d<2>(cat, p, report, paths, seeds, work, pr);
    else
      explore_d<3>(cat, p, report, paths, seeds, work, pr);
  } catch (const PlanStop&) {
    pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return pr;
}
}  // namespace

ExploreProgress explore_catalogue(Catalogue& cat, const ExploreParams& p,
                                  const std::function<void(const ExploreProgress&)>& report,
                                  const ExploreWork* work) {
  p.validate();
  if (work && work->plan_min < 1)
    throw InvalidArgument("explore: plan_min must be >= 1, got " + std::to_string(work->plan_min));
  // A plan left from an earlier run is stale: only a run that stops for a batch writes one. A
  // file there that is not a plan (the catalogue named by mistake) is not touched.
  if (work && !work->plan.empty() && std::filesystem::exists(work->plan)) {
    if (!is_explore_plan(work->plan))
      throw InvalidArgument("explore: the plan file '" + work->plan +
                            "' exists and is not an explore plan (not overwritten)");
    std::filesystem::remove(std::filesystem::canonical(work->plan));  // a link's file: the link is kept
  }
  return explore_dim(cat, p, report, nullptr, nullptr, "explore", work);
}

ExploreProgress explore_paths(Catalogue& cat, const PathParams& p, std::vector<PathSeed>& seeds,
                              const std::function<void(const ExploreProgress&)>& report) {
  p.validate();
  return explore_dim(cat, p.explore, report, &p, &seeds, "paths");
}

}  // namespace jamfam
