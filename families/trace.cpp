#include "trace.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <optional>
#include <set>

#include "family_store.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/output_file.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/statistics/stats.hpp"
#include "jamfam/storage/packing.hpp"
#include "jamfam/storage/sql.hpp"

namespace jamfam {

namespace {
// The full continuation params (lu included) as each family row's provenance.
nlohmann::json continuation_json(const ContinuationParams& p) { return params_to_json(p); }
// A plain record of an end configuration (not an isostatic onset: no certificate).
template <int D>
std::string end_record(const Configuration<D>& c0, EndType e, const std::string& detail) {
  Configuration<D> c = c0;
  const Cell<D> cell = c.cell();
  for (auto& x : c.x) cell.wrap(x);
  nlohmann::json j;
  j["format"] = kPackingFormat;
  j["dim"] = D;
  j["N"] = c.N();
  j["L"] = c.L;
  j["gamma"] = c.gamma;
  j["phi"] = packing_fraction(D, c.shat, c.a, c.L);
  nlohmann::json d = nlohmann::json::array(), x = nlohmann::json::array();
  for (double s : c.shat) d.push_back(c.a * s);
  for (const auto& v : c.x) {
    nlohmann::json p = nlohmann::json::array();
    for (int k = 0; k < D; ++k) p.push_back(v[k]);
    x.push_back(p);
  }
  j["diameters"] = d;
  j["positions"] = x;
  j["family_end"] = {{"type", to_string(e)}, {"detail", detail}};
  return j.dump();
}

// x -> -x maps the lattice vector h(gamma) n to h(-gamma) (-n1, n2[, n3]): the mirrored
// packing's network has every image's first component negated.
template <int D>
ContactNetwork<D> mirrored_network(ContactNetwork<D> net) {
  for (auto& c : net.contacts) c.n[0] = -c.n[0];
  return net;
}

// Wraps the x coordinate of every position of an end record (JSON with L, gamma, positions)
// into the cell of its gamma (affine s_x in [0, 1)): the cell's tilt changes with gamma, its
// height does not, so y and z stay. (End records carry no contacts whose images would move.)
void rewrap_x(nlohmann::json& j) {
  const double L = j["L"].get<double>(), g = j["gamma"].get<double>();
  for (auto& x : j["positions"]) {
    const double sx = x[0].get<double>() / L - g * x[1].get<double>() / L;
    x[0] = x[0].get<double>() - L * std::floor(sx);
  }
}

// Puts a traced family (gammas as traced, images of `net` in that frame) into its canonical
// frame: every gamma shifted by the integer s = floor(gamma_min + kFrameSlack), so that
// gamma_min is in [-kFrameSlack, 1 - kFrameSlack). The shifted cell is the same lattice: the
// end records' positions are wrapped into its cell, so each is a valid configuration at its new
// gamma (snapshots hold the continuation's unwrapped positions, valid in any frame). Then the window keys
// (window k of the shifted frame is window k + s of the traced one), the probe point and its mirror key.
template <int D>
void canonical_frame(FamilyRecord& f, const ContactNetwork<D>& net, const std::vector<double>& shat) {
  const double s = std::floor(f.gamma_min + kFrameSlack);
  for (auto& q : f.points) q.gamma -= s;
  for (auto& l : f.links) l.gamma -= s;
  for (auto& [g, js] : f.snapshots) {
    g -= s;
    auto j = nlohmann::json::parse(js);
    j["gamma"] = g;
    js = j.dump();
  }
  for (auto* rec : {&f.end_low_record, &f.end_high_record}) {
    auto j = nlohmann::json::parse(*rec);
    const double g0 = j["gamma"];
    j["gamma"] = g0 - s;
    if (s != 0.0) rewrap_x(j);
    *rec = j.dump();
  }
  f.gamma_min -= s, f.gamma_max -= s;
  const long k_lo = std::min(0L, static_cast<long>(std::floor(f.gamma_min - kGammaRoundOff)));
  const long k_hi = std::max(0L, static_cast<long>(std::floor(f.gamma_max + kGammaRoundOff)));
  for (long k = k_lo; k <= k_hi; ++k)
    f.window_keys.push_back({k, network_key(net, shat, static_cast<double>(k) + s)});
  for (const auto& w : f.window_keys)
    if (w.k == 0) f.network_key = w.network_key;
  const auto& mid = f.points[f.points.size() / 2];
  f.probe_gamma = mid.gamma, f.probe_phi = mid.phi;
  f.mirror_key = network_key(mirrored_network(net), shat, -(mid.gamma + s));
}
}  // namespace

template <int D>
FamilyRecord trace_family(const Configuration<D>& start, const ContinuationParams& p,
                          const RederiveParams& rp) {
  const auto on = exact_onset(start, rp.contact(), rp.newton, rp.cert);
  if (!on.cert.certified)
    throw InvalidArgument("trace_family: the start is not certified: " + on.cert.reason);
  if (on.cert.hyperstatic)
    throw InvalidArgument(
        "trace_family: the start is hyperstatic (Nc = " + std::to_string(on.cert.n_contacts) + ", " +
        std::to_string(on.cert.n_self_stresses) +
        " self-stresses): a vertex where families meet, not a point on one family (jamfam explore "
        "expands such vertices; docs/graph.md)");
  const Branch<D> lo = trace_branch(on.cfg, on.net, -1, p);
  const Branch<D> hi = trace_branch(on.cfg, on.net, +1, p);
  FamilyRecord f;
  for (auto it = lo.points.rbegin(); it != lo.points.rend(); ++it)
    f.points.push_back(
        {it->gamma, it->phi, it->dphi_dgamma, it->sxy_over_p, it->tau_over_p, it->min_force, it->min_gap});
  for (std::size_t k = 1; k < hi.points.size(); ++k) {
    const auto& q = hi.points[k];
    f.points.push_back({q.gamma, q.phi, q.dphi_dgamma, q.sxy_over_p, q.tau_over_p, q.min_force, q.min_gap});
  }
  f.gamma_min = f.points.front().gamma;
  f.gamma_max = f.points.back().gamma;
  f.phi_min = INFINITY, f.phi_max = -INFINITY;
  std::vector<double> gs, ps;
  for (const auto& q : f.points)
    f.phi_min = std::min(f.phi_min, q.phi), f.phi_max = std::max(f.phi_max, q.phi);
  f.end_low = to_string(lo.end), f.end_high = to_string(hi.end);
  f.detail_low = lo.end_detail, f.detail_high = hi.end_detail;
  f.end_low_record = end_record(lo.end_cfg, lo.end, lo.end_detail);
  f.end_high_record = end_record(hi.end_cfg, hi.end, hi.end_detail);
  for (const auto& l : lo.links)
    f.links.push_back({"low", lo.end_gamma, l.network_key, l.direction, l.is_self});
  for (const auto& l : hi.links)
    f.links.push_back({"high", hi.end_gamma, l.network_key, l.direction, l.is_self});
  for (const auto* b : {&lo, &hi})
    for (const auto& snap : b->stored) {
      nlohmann::json js = {{"gamma", snap.gamma}, {"a", snap.a}};
      nlohmann::json xs = nlohmann::json::array();
      for (const auto& v : snap.x) {
        nlohmann::json q = nlohmann::json::array();
        for (int k = 0; k < D; ++k) q.push_back(v[k]);
        xs.push_back(q);
      }
      js["positions"] = xs;
      f.snapshots.emplace_back(snap.gamma, js.dump());
    }
  std::sort(f.snapshots.begin(), f.snapshots.end());
  f.snapshots.erase(std::unique(f.snapshots.begin(), f.snapshots.end(),
                                [](const auto& a, const auto& b) { return a.first == b.first; }),
                    f.snapshots.end());
  canonical_frame(f, on.net, on.cfg.shat);
  for (const auto& q : f.points) gs.push_back(q.gamma), ps.push_back(q.phi);
  const ParabolaFit fit = fit_parabola(gs, ps);
  f.fit_ok = fit.ok;
  f.A = fit.A, f.gamma0 = fit.gamma0, f.phi0 = fit.phi0, f.fit_rms = fit.rms,
  f.fit_max_residual = fit.max_residual;
  f.sigma_A = fit.sigma_A, f.sigma_gamma0 = fit.sigma_gamma0, f.sigma_phi0 = fit.sigma_phi0;
  f.params = continuation_json(p).dump();
  return f;
}

double curve_phi(const FamilyRecord& f, double g) {
  const auto& P = f.points;
  if (P.empty() || g < f.gamma_min - kGammaRoundOff || g > f.gamma_max + kGammaRoundOff) return NAN;
  auto it =
      std::lower_bound(P.begin(), P.end(), g, [](const FamilyPointRow& q, double v) { return q.gamma < v; });
  if (it == P.end()) --it;
  if (it == P.begin()) return it->phi;
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double h = b.gamma - a.gamma;
  if (!(h > 0)) return a.phi;
  const double t = std::clamp((g - a.gamma) / h, 0.0, 1.0);  // round-off at the ends only
  const double h00 = 2 * t * t * t - 3 * t * t + 1, h10 = t * t * t - 2 * t * t + t,
               h01 = -2 * t * t * t + 3 * t * t, h11 = t * t * t - t * t;
  return h00 * a.phi + h10 * h * a.dphi_dgamma + h01 * b.phi + h11 * h * b.dphi_dgamma;
}

double family_phi_at(const FamilyRecord& f, double gamma) {
  for (long k = static_cast<long>(std::floor(f.gamma_min - gamma)) - 1;
       k <= static_cast<long>(std::ceil(f.gamma_max - gamma)) + 1; ++k) {
    const double phi = curve_phi(f, gamma + static_cast<double>(k));
    if (std::isfinite(phi)) return phi;
  }
  return NAN;
}

std::string window_key(const FamilyRecord& f, double g) {
  const double k = std::floor(g);
  for (const auto& w : f.window_keys)
    if (static_cast<double>(w.k) == k) return w.network_key;
  return {};
}

bool on_family(const FamilyRecord& f, double gamma, const std::string& key, double phi, double tol) {
  const double gr = gamma - std::floor(gamma);
  for (const auto& w : f.window_keys) {
    if (w.network_key != key) continue;
    // gr + k may fall just outside window k by round-off at an end; both neighbours are tried.
    for (long k : {w.k, w.k - 1, w.k + 1}) {
      const double g = gr + static_cast<double>(k);
      if (std::floor(g + kGammaRoundOff) != static_cast<double>(w.k) &&
          std::floor(g - kGammaRoundOff) != static_cast<double>(w.k))
        continue;
      const double c = curve_phi(f, g);
      if (std::isfinite(c) && std::abs(c - phi) <= tol) return true;
    }
  }
  return false;
}

const FamilyRecord* FamilyIndex::find_same(const FamilyRecord& f, double tol) const {
  if (f.points.empty()) return nullptr;
  if (const auto* g = find(f.probe_gamma, window_key(f, f.probe_gamma), f.probe_phi, tol)) return g;
  for (const auto& w : f.window_keys) {
    const auto it = by_key_.find(w.network_key);
    if (it == by_key_.end()) continue;
    for (const auto* g : it->second)
      if (!g->points.empty() &&
          on_family(f, g->probe_gamma, window_key(*g, g->probe_gamma), g->probe_phi, tol))
        return g;
  }
  return nullptr;
}

const FamilyRecord* FamilyIndex::find_holding(double gamma, const std::string& key, double phi, double lo,
                                              double hi, double tol) const {
  const auto it = by_key_.find(key);
  if (it == by_key_.end()) return nullptr;
  for (const auto* g : it->second)
    if (!g->points.empty() && contains_range(*g, lo, hi) && on_family(*g, gamma, key, phi, tol)) return g;
  return nullptr;
}

const FamilyRecord* FamilyIndex::find_containing(const FamilyRecord& f, double tol) const {
  if (f.points.empty()) return nullptr;
  return find_holding(f.probe_gamma, window_key(f, f.probe_gamma), f.probe_phi, f.gamma_min, f.gamma_max,
                      tol);
}

void FamilyIndex::add(const FamilyRecord& f) {
  std::set<std::string> keys;
  for (const auto& w : f.window_keys) keys.insert(w.network_key);
  for (const auto& k : keys) by_key_[k].push_back(&f);
}

bool contains_range(const FamilyRecord& g, double lo, double hi) {
  const long n0 = static_cast<long>(std::floor(g.gamma_min - hi)) - 1;
  const long n1 = static_cast<long>(std::ceil(g.gamma_max - lo)) + 1;
  for (long n = n0; n <= n1; ++n)
    if (g.gamma_min - kFrameSlack <= lo + static_cast<double>(n) &&
        hi + static_cast<double>(n) <= g.gamma_max + kFrameSlack)
      return true;
  return false;
}

const FamilyRecord* FamilyIndex::find(double gamma, const std::string& key, double phi, double tol) const {
  const auto it = by_key_.find(key);
  if (it == by_key_.end()) return nullptr;
  for (const auto* f : it->second)
    if (on_family(*f, gamma, key, phi, tol)) return f;
  return nullptr;
}

const FamilyRecord* FamilyIndex::find_link(const FamilyRecord& from, const FamilyLinkRow& l,
                                           double tol) const {
  // (The link's gamma is one of from's ends; clamped against round-off in its frame.)
  const double phi = curve_phi(from, std::clamp(l.gamma, from.gamma_min, from.gamma_max));
  if (const auto* g = find(l.gamma, l.network_key, phi, tol)) return g;
  // Off the vertex the linked curve's phi differs by |slope| kLinkOffset ~ 1e-9, within tol.
  return find(l.gamma + l.direction * kLinkOffset, l.network_key, phi, tol);
}

namespace {
// The family stored for a seed whose trace threw: its packing alone, so that a resumed run
// does not retry it forever.
FamilyRecord failed_family(const PackingRow& r, const std::string& why) {
  FamilyRecord f;
  f.network_key = r.network_key;
  const double gr = r.gamma - std::floor(r.gamma);
  f.gamma_min = f.gamma_max = gr;
  f.phi_min = f.phi_max = r.phi;
  f.window_keys = {{0, r.network_key}};
  f.end_low = f.end_high = "trace-error";
  f.detail_low = f.detail_high = why;
  f.params = "{}";
  return f;
}

}  // namespace

// Pairs every family whose mirror is not yet known with the family through its mirrored probe
// point (itself if symmetric), and stores both directions in one transaction.
void resolve_mirrors(Catalogue& cat, std::deque<FamilyRecord>& fams, const FamilyIndex& index, double tol) {
  std::vector<std::pair<long, long>> pairs;
  std::map<long, FamilyRecord*> by_id;
  for (auto& f : fams) by_id[f.id] = &f;
  for (auto& f : fams) {
    if (f.mirror_family_id != 0 || f.mirror_key.empty()) continue;
    const FamilyRecord* g = index.find(-f.probe_gamma, f.mirror_key, f.probe_phi, tol);
    // Pairs stay an involution: a family already paired with another is not taken again.
    if (!g || (g->mirror_family_id != 0 && g->mirror_family_id != f.id)) continue;
    f.mirror_family_id = g->id, by_id[g->id]->mirror_family_id = f.id;
    pairs.emplace_back(f.id, g->id);
  }
  set_mirrors(cat, pairs);
}

namespace {
// What a trace pass starts from: the catalogue's packings, its stored families (indexed) and the
// packings already on one, with the attach pass applied: packings catalogued after their family
// was traced (a later enumerate, or one that ran during the trace) are members of that family,
// not seeds of a second copy (`attach` lists them; the caller stores them or not).
struct PassStart {
  std::vector<PackingRow> rows;  // without their records (read a batch at a time: with_records)
  std::map<std::string, std::vector<const PackingRow*>> by_key;
  std::set<long> members;
  std::deque<FamilyRecord> fams;  // stable addresses for the index
  FamilyIndex index;
  std::vector<std::pair<long, long>> attach;
  long vertices = 0;  // hyperstatic packings: vertices of the family graph, they seed no family

  PassStart(const Catalogue& cat, const TraceParams& p) : rows(cat.packings(std::nullopt, "", false)) {
    for (const auto& r : rows) by_key[r.network_key].push_back(&r);
    const auto mv = family_members(cat);
    members.insert(mv.begin(), mv.end());
    for (auto& f : read_family_curves(cat)) fams.push_back(std::move(f));
    for (const auto& f : fams) index.add(f);
    for (const auto& r : rows) {
      vertices += r.hyperstatic ? 1 : 0;
      if (r.hyperstatic || members.count(r.id)) continue;
      if (const auto* f = index.find(r.gamma, r.network_key, r.phi, p.member_tol)) {
        attach.emplace_back(f->id, r.id);
        members.insert(r.id);
      }
    }
  }
  PassStart(const PassStart&) = delete;
  PassStart& operator=(const PassStart&) = delete;
};

// The rows of a batch with their records, read on the calling thread (the workers do not
// touch the database).
std::vector<PackingRow> with_records(const Catalogue& cat, const std::vector<const PackingRow*>& rows) {
  std::vector<PackingRow> out;
  out.reserve(rows.size());
  for (const auto* r : rows) {
    out.push_back(*r);
    out.back().record = cat.record_text(r->id);
  }
  return out;
}

// The family through catalogued packing r (its record read), or, if its trace throws, its
// failed_family (ends "trace-error": stored as such, so that a resumed run does not retry it
// forever). A damaged record stops the pass (IoError).
FamilyRecord trace_packing(const PackingRow& r, const std::string& catalogue, int dim,
                           const ContinuationParams& cp) {
  const auto j = stored_record(r, catalogue);
  try {
    const RederiveParams rp = rederive_params(j);
    return dim == 2 ? trace_family<2>(configuration_from_json<2>(j), cp, rp)
                    : trace_family<3>(configuration_from_json<3>(j), cp, rp);
  } catch (const std::exception& e) {
    return failed_family(r, e.what());
  }
}

// One catalogue, one sampling of its curves: a pass with other continuation params (trace
// --max-step, explore --gamma-span) would store curves sampled, and ended, differently beside
// the old ones, and a family of one would not be recognised as the family of the other.
// Stored params are read as this jamfam reads params (fields an older run lacked: defaults).
void require_family_params(const Catalogue& cat, const ContinuationParams& now, const char* what) {
  const nlohmann::json want = continuation_json(now);
  SqlStatement s(
      cat.sql(),
      "SELECT MIN(family_id), params FROM families WHERE end_low != 'trace-error' GROUP BY params");
  while (s.step()) {
    const std::string fam = std::to_string(s.i(0));
    const auto j = nlohmann::json::parse(s.s(1), nullptr, false);
    if (j.is_discarded())
      throw CorruptError("catalogue '" + cat.path() + "': family " + fam + ": params is not JSON");
    ContinuationParams old;
    try {
      params_from_json(old, j, "params");
    } catch (const FormatError& e) {
      throw InvalidArgument(std::string(what) + ": catalogue '" + cat.path() + "': family " + fam +
                            " was traced with continuation params this jamfam cannot compare: " + e.what());
    }
    const nlohmann::json was = continuation_json(old);
    if (was != want)
      throw InvalidArgument(std::string(what) + ": catalogue '" + cat.path() +
                            "' holds families traced with " + "other continuation params (family " + fam +
                            ": " + params_difference(was, want) +
                            "): give the options they were traced with, or trace into a copy");
  }
}

void check_pass_args(const Catalogue& cat, const TraceParams& p, int threads, const char* what) {
  p.validate();
  if (threads < 1 || threads > 1024)
    throw InvalidArgument(std::string(what) + ": threads must be in [1, 1024], got " +
                          std::to_string(threads));
  if (cat.dim() != 2 && cat.dim() != 3)
    throw InvalidArgument(std::string(what) + ": catalogue dim must be 2 or 3, got " +
                          std::to_string(cat.dim()));
}

// Packings traced per batch on `threads` threads (stored in catalogue order): 16 per thread keeps
// the threads busy while a batch, mostly one gamma whose packings lie on different families,
// wastes few traces on packings an earlier family of the batch takes.
std::size_t batch_size(int threads) { return static_cast<std::size_t>(threads == 1 ? 1 : 16 * threads); }

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

TraceProgress trace_catalogue(Catalogue& cat, const TraceParams& p,
                              const std::function<void(const TraceProgress&)>& report, int threads,
                              TraceShards* shards) {
  check_pass_args(cat, p, threads, "trace");
  const FamilyWriterLock lock(cat, "trace");
  require_family_params(cat, p.continuation, "trace");
  const long removed = remove_duplicate_families(cat);
  const int dim = cat.dim();
  const auto t0 = std::chrono::steady_clock::now();
  PassStart st(cat, p);
  auto& rows = st.rows;
  auto& members = st.members;
  auto& fams = st.fams;
  auto& index = st.index;
  TraceProgress pr;
  pr.removed = removed;
  add_members(cat, st.attach);
  pr.attached = static_cast<long>(st.attach.size());
  pr.vertices = st.vertices;
  pr.seeds_total = static_cast<long>(rows.size()) - pr.vertices;
  pr.seeds_done = static_cast<long>(members.size());
  // The packings in catalogue order, traced in batches on `threads` threads and stored in that
  // order. A packing that an earlier family of its batch turned into a member is skipped when
  // its turn comes, as the serial loop would not have traced it: the families, their ids and
  // every count are those of one thread (only the wasted traces differ). A packing a shard
  // traced takes that record (the same trace_family result), so shards change nothing either.
  // With shards, at least 256 a batch: their records are read a batch at a time (one query per
  // table), and a batch's size changes nothing stored.
  const std::size_t batch = shards ? std::max<std::size_t>(256, batch_size(threads)) : batch_size(threads);
  // Stored families are committed in groups (SqlBatch; a kill loses at most the group in
  // progress, whose packings the next pass traces again).
  SqlBatch group(cat.sql(), kFamiliesPerCommit);
  std::size_t next = 0;
  while (next < rows.size()) {
    std::vector<const PackingRow*> todo;
    for (; next < rows.size() && todo.size() < batch; ++next)
      if (!rows[next].hyperstatic && !members.count(rows[next].id)) todo.push_back(&rows[next]);
    // Taken out of the shards here, on this thread (the workers only read `ready`).
    std::vector<std::optional<FamilyRecord>> ready(todo.size());
    if (shards) {
      auto got = shards->take(todo);
      for (std::size_t i = 0; i < todo.size(); ++i)
        if (auto it = got.find(todo[i]->id); it != got.end()) ready[i] = std::move(it->second);
    }
    // The records of the packings to trace, read on this thread too.
    std::vector<PackingRow> rec(todo.size());
    for (std::size_t i = 0; i < todo.size(); ++i)
      if (!ready[i]) rec[i] = *todo[i], rec[i].record = cat.record_text(todo[i]->id);
    run_ordered(
        static_cast<long>(todo.size()), threads,
        [&](long i) {
          const auto u = static_cast<std::size_t>(i);
          return ready[u] ? std::move(*ready[u]) : trace_packing(rec[u], cat.path(), dim, p.continuation);
        },
        [&](long i, FamilyRecord&& f) {
          const PackingRow& r = *todo[static_cast<std::size_t>(i)];
          if (members.count(r.id)) return;  // on a family stored earlier in this batch
          if (ready[static_cast<std::size_t>(i)]) ++pr.reused;
          if (f.end_low == "trace-error" || is_failure_end(f.end_low) || is_failure_end(f.end_high))
            ++pr.failures;  // a trace error, or traced and stored with its failure end
          // The same curve already stored, whole (find_containing): the seed joins that family.
          // A trace that reaches beyond every stored trace of its curve (they met a rattler-cage
          // end of a rattler in another hole, or a failure end, that this one did not) is stored
          // as well: its packings beyond them lie on no other family.
          if (const auto* g = index.find_containing(f, p.member_tol)) {
            add_members(cat, {{g->id, r.id}});
            members.insert(r.id);
            ++pr.duplicates;
            return;
          }
          f.start_packing_id = r.id;
          f.members.push_back(r.id);
          std::set<std::string> keys;
          for (const auto& w : f.window_keys) keys.insert(w.network_key);
          for (const auto& key : keys)
            for (const auto* q : st.by_key[key])
              if (q->id != r.id && !members.count(q->id) &&
                  on_family(f, q->gamma, q->network_key, q->phi, p.member_tol))
                f.members.push_back(q->id);
          group.tick();
          f.id = add_family(cat, f);
          for (long m : f.members) members.insert(m);
          pr.members += static_cast<long>(f.members.size());
          trim_to_curve(f);  // stored: the index needs only the curve
          fams.push_back(std::move(f));
          index.add(fams.back());
          ++pr.families;
          pr.seeds_done = static_cast<long>(members.size());
          pr.elapsed_s = seconds_since(t0);
          report(pr);
        });
  }
  group.commit();
  resolve_mirrors(cat, fams, index, p.member_tol);
  pr.elapsed_s = seconds_since(t0);
  return pr;
}

namespace {
// A shard file holds family tables only: packings in it mean it is a catalogue, not a shard.
void require_shard_file(const Catalogue& shard, const Catalogue& src) {
  if (shard.dim() != src.dim() || shard.N() != src.N())
    throw InvalidArgument("trace shard '" + shard.path() + "' holds dim = " + std::to_string(shard.dim()) +
                          ", N = " + std::to_string(shard.N()) + " but catalogue '" + src.path() +
                          "' holds dim = " + std::to_string(src.dim()) + ", N = " + std::to_string(src.N()));
  if (!shard.packings().empty())
    throw InvalidArgument("'" + shard.path() +
                          "' holds packings: a catalogue, not a trace shard file (jamfam trace --shard "
                          "writes only family tables)");
}

// Traces made with other continuation params are other curves' samplings: a merge of them would
// not equal one pass. (A trace error's record carries no params.)
void require_params(const FamilyRecord& f, const std::string& params, const std::string& file) {
  if (f.end_low != "trace-error" && f.params != params)
    throw InvalidArgument("trace shard '" + file + "' holds a trace (start packing " +
                          std::to_string(f.start_packing_id) +
                          ") made with other continuation params than this run's: " + f.params);
}
}  // namespace

TraceProgress trace_shard(const Catalogue& src, Catalogue& out, const TraceParams& p, int k, int K,
                          const std::function<void(const TraceProgress&)>& report, int threads) {
  check_pass_args(src, p, threads, "trace --shard");
  if (K < 1 || K > 100000 || k < 1 || k > K)
    throw InvalidArgument("trace --shard k/K needs 1 <= k <= K <= 100000, got " + std::to_string(k) + "/" +
                          std::to_string(K));
  require_shard_file(out, src);
  const FamilyWriterLock lock(out, "trace --shard");
  add_lookup_indexes(out);  // a merge reads its traces a batch at a time
  const auto t0 = std::chrono::steady_clock::now();
  const PassStart st(src, p);
  const std::string params = continuation_json(p.continuation).dump();
  // This shard's traces so far (a resumed shard): their start packings are done, and a packing
  // one of them passes through is not traced again (a pass would make it that family's member).
  std::deque<FamilyRecord> mine;
  FamilyIndex index;
  std::set<long> done;
  for (auto& f : read_family_curves(out)) {
    require_params(f, params, out.path());
    done.insert(f.start_packing_id);
    mine.push_back(std::move(f));
    index.add(mine.back());
  }
  auto covered = [&](const PackingRow& r) {
    return done.count(r.id) || index.find(r.gamma, r.network_key, r.phi, p.member_tol) != nullptr;
  };
  std::vector<const PackingRow*> share;
  for (const auto& r : st.rows)
    if (!r.hyperstatic && !st.members.count(r.id) && r.id % K == k - 1) share.push_back(&r);
  TraceProgress pr;
  pr.seeds_total = static_cast<long>(share.size());
  pr.vertices = st.vertices;
  const long run = out.begin_run({{"command", "trace --shard"},
                                  {"shard", std::to_string(k) + "/" + std::to_string(K)},
                                  {"source", utf8_text(src.path())},
                                  {"source_packings", st.rows.size()},
                                  {"params", params_to_json(p)}});
  const std::size_t batch = batch_size(threads);
  SqlBatch group(out.sql(), kFamiliesPerCommit);
  std::size_t next = 0;
  while (next < share.size()) {
    std::vector<const PackingRow*> todo;
    for (; next < share.size() && todo.size() < batch; ++next)
      if (!covered(*share[next])) todo.push_back(share[next]);
    const auto recs = with_records(src, todo);
    run_ordered(
        static_cast<long>(todo.size()), threads,
        [&](long i) {
          return trace_packing(recs[static_cast<std::size_t>(i)], src.path(), src.dim(), p.continuation);
        },
        [&](long i, FamilyRecord&& f) {
          const PackingRow& r = *todo[static_cast<std::size_t>(i)];
          if (covered(r)) return;  // an earlier trace of this batch passes through it
          if (f.end_low == "trace-error" || is_failure_end(f.end_low) || is_failure_end(f.end_high))
            ++pr.failures;
          f.start_packing_id = r.id;
          group.tick();
          f.id = add_family(out, f);
          done.insert(r.id);
          trim_to_curve(f);
          mine.push_back(std::move(f));
          index.add(mine.back());
          ++pr.families;
          pr.seeds_done = static_cast<long>(next);
          pr.elapsed_s = seconds_since(t0);
          report(pr);
        });
  }
  group.commit();
  pr.seeds_done = static_cast<long>(share.size());
  pr.elapsed_s = seconds_since(t0);
  out.end_run(run, {{"traces", pr.families}, {"failures", pr.failures}, {"elapsed_s", pr.elapsed_s}});
  return pr;
}

TraceShards::TraceShards(const std::vector<const Catalogue*>& shards, const Catalogue& cat,
                         const TraceParams& p)
    : files_(shards), member_tol_(p.member_tol) {
  p.validate();
  std::set<long> ids;
  for (const auto& r : cat.packings(std::nullopt, "", false)) ids.insert(r.id);
  const std::string params = continuation_json(p.continuation).dump();
  for (std::size_t k = 0; k < shards.size(); ++k) {
    const Catalogue& sh = *shards[k];
    require_shard_file(sh, cat);
    SqlStatement s(sh.sql(),
                   "SELECT family_id, start_packing_id, end_low, params FROM families ORDER BY family_id");
    while (s.step()) {
      const long fid = static_cast<long>(s.i(0)), start = static_cast<long>(s.i(1));
      FamilyRecord f;  // what require_params reads
      f.start_packing_id = start, f.end_low = s.s(2), f.params = s.s(3);
      require_params(f, params, sh.path());
      if (!ids.count(start))
        throw InvalidArgument("trace shard '" + sh.path() + "' holds a trace from packing " +
                              std::to_string(start) + ", which catalogue '" + cat.path() +
                              "' does not hold: a shard of another catalogue");
      where_.emplace(start,
                     std::make_pair(k, fid));  // a packing traced twice (a shard run twice): one record
    }
  }
}

std::map<long, FamilyRecord> TraceShards::take(const std::vector<const PackingRow*>& rows) {
  std::map<std::size_t, std::vector<long>> wanted;  // file -> family ids
  std::map<std::pair<std::size_t, long>, const PackingRow*> start_of;
  for (const auto* r : rows) {
    const auto it = where_.find(r->id);
    if (it == where_.end()) continue;
    wanted[it->second.first].push_back(it->second.second);
    start_of[it->second] = r;
    where_.erase(it);
  }
  std::map<long, FamilyRecord> out;
  for (const auto& [k, fids] : wanted)
    for (auto& f : read_families_by_id(*files_[k], fids)) {
      const PackingRow& r = *start_of.at({k, f.id});
      // A trace passes through its start (to the curve's interpolation error, member_tol); a
      // trace error's record is the packing's key at its gamma modulo 1.
      const bool on = f.end_low == "trace-error"
                          ? f.network_key == r.network_key && f.gamma_min == r.gamma - std::floor(r.gamma)
                          : on_family(f, r.gamma, r.network_key, r.phi, member_tol_);
      if (!on)
        throw InvalidArgument("trace shard '" + files_[k]->path() + "' holds a trace from packing " +
                              std::to_string(r.id) +
                              " that does not pass through that packing: a shard of another catalogue");
      f.id = 0, f.start_packing_id = 0, f.mirror_family_id = 0;
      f.members.clear();
      out.emplace(r.id, std::move(f));
    }
  return out;
}

template FamilyRecord trace_family<2>(const Configuration<2>&, const ContinuationParams&,
                                      const RederiveParams&);
template FamilyRecord trace_family<3>(const Configuration<3>&, const ContinuationParams&,
                                      const RederiveParams&);

}  // namespace jamfam
