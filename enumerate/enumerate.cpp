#include "enumerate.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <mutex>
#include <set>
#include <thread>

#include "jamfam/base/errors.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/jobs.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

std::pair<std::uint64_t, std::uint64_t> EnumerateParams::shard_range() const {
  const std::uint64_t n = seed_hi - seed_lo;
  const auto k = static_cast<std::uint64_t>(shard - 1), K = static_cast<std::uint64_t>(shards);
  return {seed_lo + n / K * k + std::min(k, n % K), seed_lo + n / K * (k + 1) + std::min(k + 1, n % K)};
}

std::pair<double, double> same_cell_gammas(const std::vector<double>& xs, const std::vector<double>& ys) {
  for (double a : xs)
    for (double b : ys) {
      if (a == b) continue;
      const double d = (a - b) - std::round(a - b);
      if (std::abs(d) <= 1e-12) return {a, b};
    }
  return {0.0, 0.0};
}

std::string format_gamma(double g) {
  char buf[32];
  for (int digits = 15; digits <= 17; ++digits) {  // the shortest that reads back as g
    std::snprintf(buf, sizeof buf, "%.*g", digits, g);
    if (std::strtod(buf, nullptr) == g) break;
  }
  return buf;
}

namespace {
// The protocol params of each enumerate run of cat, (run id, params), read as this jamfam
// reads params: a field an older run did not record has its default.
std::vector<std::pair<std::string, nlohmann::json>> enumerate_protocols(const Catalogue& cat) {
  std::vector<std::pair<std::string, nlohmann::json>> out;
  for (const auto& run : cat.runs()) {
    const auto& info = run["info"];
    if (!info.is_object() || info.value("command", "") != "enumerate" || !info.contains("protocol")) continue;
    try {
      Protocol1Params old;
      params_from_json(old, info["protocol"], "protocol");
      out.emplace_back(run["run_id"].dump(), params_to_json(old));
    } catch (const FormatError& e) {
      throw InvalidArgument("catalogue '" + cat.path() +
                            "' was enumerated with protocol params this jamfam " + "cannot compare (run " +
                            run["run_id"].dump() + ": " + e.what() + "); use another catalogue");
    }
  }
  return out;
}

std::string first_difference(const nlohmann::json& was, const nlohmann::json& now) {
  return "protocol" + params_difference(was, now);
}
}  // namespace

void require_same_protocol(const Catalogue& cat, const EnumerateParams& p) {
  // One cell, one gamma: a catalogue holding -0.05 and 0.95 would count that cell twice.
  const auto [a, b] = same_cell_gammas(p.gammas, cat.gammas());
  if (a != b)
    throw InvalidArgument("catalogue '" + cat.path() + "' holds gamma = " + format_gamma(b) +
                          ", the same cell as --gamma " + format_gamma(a) +
                          " (the cell at gamma + 1 is the cell at gamma): use " + format_gamma(b));
  const nlohmann::json now = params_to_json(p.protocol);
  for (const auto& [run, was] : enumerate_protocols(cat))
    if (was != now)
      throw InvalidArgument("catalogue '" + cat.path() + "' was enumerated with other protocol params (run " +
                            run + ": " + first_difference(was, now) +
                            "); use another catalogue for another protocol");
}

void require_mergeable(const std::vector<const Catalogue*>& cats) {
  const Catalogue* first = nullptr;  // the first catalogue with an enumerate run
  nlohmann::json proto;
  for (const Catalogue* c : cats)
    for (const auto& [run, was] : enumerate_protocols(*c)) {
      if (!first) {
        first = c, proto = was;
      } else if (was != proto) {
        throw InvalidArgument("merge: catalogue '" + c->path() + "' (run " + run +
                              ") was enumerated with other protocol params than '" + first->path() +
                              "': " + first_difference(proto, was) + "; one catalogue holds one protocol");
      }
    }
  for (std::size_t i = 0; i < cats.size(); ++i)
    for (std::size_t j = i + 1; j < cats.size(); ++j) {
      const auto [a, b] = same_cell_gammas(cats[i]->gammas(), cats[j]->gammas());
      if (a != b)
        throw InvalidArgument("merge: '" + cats[i]->path() + "' holds gamma = " + format_gamma(a) + " and '" +
                              cats[j]->path() + "' gamma = " + format_gamma(b) +
                              ", the same cell (gamma + 1 is gamma): one cell is stored under one gamma");
    }
}

template <int D>
SeedResult run_seed_d(int N, double gamma, std::uint64_t seed, const Protocol1Params& p,
                      const nlohmann::json& params_json) {
  SeedResult r;
  r.gamma = gamma;
  r.seed = seed;
  auto res = jam_seed<D>(N, gamma, seed, fire_finder(p), params_json);
  r.certified = res.status == OnsetStatus::Certified;
  if (!r.certified) {
    r.failure = res.reason;
    return r;
  }
  const Packing<D>& pk = res.packing;
  r.network_key = pk.network_key;
  r.phi = pk.phi;
  r.tau_over_p = pk.tau_over_p;
  r.sxy_over_p = pk.stress(0, 1) / pk.pressure;
  r.hyperstatic = pk.cert.hyperstatic;
  r.n_self_stresses = pk.cert.n_self_stresses;
  r.record = to_json(pk);
  return r;
}

SeedResult run_seed(int N, double gamma, std::uint64_t seed, const Protocol1Params& p,
                    const nlohmann::json& params_json, int dim) {
  if (dim != 2 && dim != 3) throw InvalidArgument("run_seed: dim must be 2 or 3, got " + std::to_string(dim));
  return dim == 2 ? run_seed_d<2>(N, gamma, seed, p, params_json)
                  : run_seed_d<3>(N, gamma, seed, p, params_json);
}

EnumerateSummary enumerate(Catalogue& cat, const EnumerateParams& p,
                           const std::function<void(const EnumerateProgress&)>& report) {
  p.validate();
  if (cat.N() != p.N || cat.dim() != p.dim)
    throw FormatError("catalogue '" + cat.path() + "' is for dim = " + std::to_string(cat.dim()) +
                      ", N = " + std::to_string(cat.N()) + ", not dim = " + std::to_string(p.dim) +
                      ", N = " + std::to_string(p.N));
  const auto [lo, hi] = p.shard_range();
  struct Item {
    double gamma;
    std::uint64_t seed;
  };
  std::vector<Item> work;
  EnumerateSummary sum;
  for (double g : p.gammas) {
    const auto done_v = cat.done_seeds(g);
    const std::set<std::uint64_t> done(done_v.begin(), done_v.end());
    for (std::uint64_t s = lo; s < hi; ++s) {
      if (done.count(s))
        ++sum.progress.skipped;
      else
        work.push_back({g, s});
    }
  }
  sum.progress.total = static_cast<long>(work.size());
  const nlohmann::json params_json = jam_provenance_params(fire_finder(p.protocol));
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };

  std::mutex mu;
  std::condition_variable cv;
  std::deque<SeedResult> ready;
  std::atomic<std::size_t> next{0};
  std::atomic<int> running{0};
  std::exception_ptr error;
  auto worker = [&] {
    for (;;) {
      const std::size_t k = next++;
      if (k >= work.size()) break;
      SeedResult r;
      try {
        r = run_seed(p.N, work[k].gamma, work[k].seed, p.protocol, params_json, p.dim);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        next = work.size();
        break;
      }
      std::lock_guard<std::mutex> lock(mu);
      ready.push_back(std::move(r));
      cv.notify_one();
    }
    std::lock_guard<std::mutex> lock(mu);
    --running;
    cv.notify_one();
  };
  const int nt = static_cast<int>(std::min<std::size_t>(p.threads, std::max<std::size_t>(work.size(), 1)));
  running = nt;
  std::vector<std::thread> pool;
  for (int t = 0; t < nt; ++t) pool.emplace_back(worker);

  auto last_flush = std::chrono::steady_clock::now();
  for (;;) {
    std::vector<SeedResult> batch;
    bool finished = false;
    {
      std::unique_lock<std::mutex> lock(mu);
      cv.wait_for(lock, std::chrono::milliseconds(200),
                  [&] { return static_cast<int>(ready.size()) >= p.batch || running == 0; });
      const bool due = std::chrono::steady_clock::now() - last_flush > std::chrono::seconds(1);
      if (static_cast<int>(ready.size()) >= p.batch || running == 0 || (due && !ready.empty())) {
        batch.assign(std::make_move_iterator(ready.begin()), std::make_move_iterator(ready.end()));
        ready.clear();
      }
      finished = running == 0 && ready.empty();
    }
    if (!batch.empty()) {
      const auto ti = std::chrono::steady_clock::now();
      cat.insert(batch);
      sum.insert_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - ti).count();
      ++sum.batches;
      last_flush = std::chrono::steady_clock::now();
      for (const auto& r : batch) {
        (r.certified ? sum.progress.certified : sum.progress.failed)++;
        if (r.certified && r.hyperstatic) ++sum.progress.hyperstatic;
      }
      sum.progress.done += static_cast<long>(batch.size());
      sum.progress.elapsed_s = elapsed();
      report(sum.progress);
    }
    if (finished) break;
  }
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  sum.progress.elapsed_s = elapsed();
  if (sum.batches == 0) report(sum.progress);  // nothing to do: still say so once
  return sum;
}

}  // namespace jamfam
