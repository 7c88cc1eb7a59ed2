#include "walk_store.hpp"

#include <chrono>
#include <map>
#include <set>

#include "jamfam/base/errors.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/storage/packing.hpp"
#include "jamfam/storage/sql.hpp"

namespace jamfam {

std::vector<WalkPackingRow> walk_packings(const Catalogue& cat, std::optional<double> gamma) {
  std::vector<WalkPackingRow> out;
  if (!cat.has_walk_tables()) return out;
  SqlStatement q(cat.sql(), gamma
                                ? "SELECT walk_packing_id, gamma, network_key, phi, tau_over_p, sxy_over_p, "
                                  "hyperstatic, n_self_stresses, record FROM walk_packings WHERE gamma = ? "
                                  "ORDER BY gamma, walk_packing_id"
                                : "SELECT walk_packing_id, gamma, network_key, phi, tau_over_p, sxy_over_p, "
                                  "hyperstatic, n_self_stresses, record FROM walk_packings "
                                  "ORDER BY gamma, walk_packing_id");
  if (gamma) q.bind(1, *gamma);
  while (q.step())
    out.push_back({static_cast<long>(q.i(0)), q.d(1), q.s(2), q.d(3), q.d(4), q.d(5), q.i(6) != 0,
                   static_cast<int>(q.i(7)), q.s(8)});
  return out;
}

namespace {
// The exact onset of a stored record, re-derived as `jamfam check` does.
template <int D>
Onset<D> onset_of(const std::string& record, const std::string& where) {
  const auto j = parse_record_text(record, where);
  const RederiveParams rp = rederive_params(j);
  const auto on = exact_onset(configuration_from_json<D>(j), rp.contact(), rp.newton, rp.cert);
  if (!on.cert.certified)
    throw CorruptError(where + " does not re-derive as a certified packing: " + on.cert.reason);
  return on;
}

template <int D>
WalkRun walk_d(Catalogue& cat, double gamma, const WalkParams& p, long max_packings, int threads,
               const std::function<void(const WalkLevel&)>& report) {
  const auto t0 = std::chrono::steady_clock::now();
  WalkRun run;
  run.gamma = gamma;
  std::vector<Onset<D>> start;
  std::map<std::string, long> seeded;  // key -> packing id, at gamma
  for (const auto& r : cat.packings(gamma)) {
    seeded[r.network_key] = r.id;
    start.push_back(onset_of<D>(r.record, "catalogue '" + cat.path() + "' packing " + std::to_string(r.id)));
  }
  std::set<std::string> walk_known;
  for (const auto& w : walk_packings(cat, gamma)) {
    walk_known.insert(w.network_key);
    start.push_back(
        onset_of<D>(w.record, "catalogue '" + cat.path() + "' walk packing " + std::to_string(w.id)));
  }
  if (start.empty()) {
    run.from_protocol1 = true;
    for (std::uint64_t s = 0; s < 100 && start.empty(); ++s) {
      const auto r = protocol1<D>(cat.N(), gamma, s, Protocol1Params{});
      if (r.certified && !r.onset.cert.hyperstatic) start.push_back(r.onset);
    }
    if (start.empty())
      throw NumericError("walk: no certified isostatic protocol-1 packing at gamma " + std::to_string(gamma) +
                         " from seeds 0-99 to start from");
  }
  run.starts = static_cast<long>(start.size());
  const Closure<D> c = walk_closure<D>(start, p, max_packings, threads, report);
  run.packings = static_cast<long>(c.packings.size());
  run.vertices = c.vertices, run.edges = c.edges_down, run.closed = c.closed, run.failures = c.failures;
  const std::set<std::string> in(c.keys.begin(), c.keys.end());
  for (const auto& r : cat.packings(gamma, "", false))
    if (!r.hyperstatic && !in.count(r.network_key)) run.seeded_missing.push_back(r.id);
  cat.ensure_walk_tables();
  const nlohmann::json params = params_to_json(p);
  run.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sql_transaction(cat.sql(), [&] {
    SqlStatement ins(cat.sql(),
                     "INSERT OR IGNORE INTO walk_packings(gamma, network_key, phi, tau_over_p, sxy_over_p, "
                     "hyperstatic, n_self_stresses, record) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
    for (std::size_t k = 0; k < c.packings.size(); ++k) {
      if (seeded.count(c.keys[k])) {
        ++run.seeded;
        continue;
      }
      if (walk_known.count(c.keys[k])) {
        ++run.walk_known;
        continue;
      }
      Onset<D> on = c.packings[k];
      on.cfg.gamma = gamma;  // the catalogue's cell label (the closure keeps it)
      Provenance prov;
      prov.protocol = "walk";
      prov.method = p.all_vertices ? "vertex-graph" : "neighbours";
      prov.params = {{"walk", params}};
      Packing<D> pk = make_packing(on, prov);
      pk.extra["walk"] = {{"gamma", gamma}, {"level", c.depth[k]}};
      ins.bind(1, gamma)
          .bind(2, pk.network_key)
          .bind(3, pk.phi)
          .bind(4, pk.tau_over_p)
          .bind(5, pk.stress(0, 1) / pk.pressure)
          .bind(6, static_cast<long long>(pk.cert.hyperstatic))
          .bind(7, static_cast<long long>(pk.cert.n_self_stresses))
          .bind(8, to_json(pk).dump());
      ins.step();
      ins.reset();
      ++run.stored;
    }
    SqlStatement w(cat.sql(),
                   "INSERT OR REPLACE INTO walks(gamma, params, closed, packings, vertices, edges, failures, "
                   "seconds, version) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
    w.bind(1, gamma)
        .bind(2, params.dump())
        .bind(3, static_cast<long long>(run.closed))
        .bind(4, static_cast<long long>(run.packings))
        .bind(5, static_cast<long long>(run.vertices))
        .bind(6, static_cast<long long>(run.edges))
        .bind(7, static_cast<long long>(run.failures.size()))
        .bind(8, run.elapsed_s)
        .bind(9, std::string(JAMFAM_VERSION));
    w.step();
  });
  return run;
}
}  // namespace

WalkRun walk_catalogue(Catalogue& cat, double gamma, const WalkParams& p, long max_packings, int threads,
                       const std::function<void(const WalkLevel&)>& report) {
  p.validate();
  if (!std::isfinite(gamma)) throw InvalidArgument("walk: gamma must be finite");
  if (max_packings < 0) throw InvalidArgument("walk: max_packings must be >= 0 (0: no limit)");
  if (threads < 1) throw InvalidArgument("walk: threads must be >= 1");
  const int dim = cat.dim();
  if (dim != 2 && dim != 3)
    throw InvalidArgument("walk: catalogue dim must be 2 or 3, got " + std::to_string(dim));
  return dim == 2 ? walk_d<2>(cat, gamma, p, max_packings, threads, report)
                  : walk_d<3>(cat, gamma, p, max_packings, threads, report);
}

}  // namespace jamfam
