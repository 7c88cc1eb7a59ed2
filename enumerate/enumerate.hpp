// Enumeration: protocol 1 from every seed at every gamma, each certified packing into the
// catalogue (deduplicated there), with parallel workers and batched transactional inserts.
// Results do not depend on the thread count or on interruptions: every (gamma, seed) is
// computed deterministically, and the catalogue content does not depend on insertion order.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "jamfam/base/parallel.hpp"
#include "jamfam/base/params.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/storage/catalogue.hpp"

namespace jamfam {

// The first pair (a in xs, b in ys) of different gammas that are equal modulo 1 (to 1e-12:
// gamma + k is exact to ~1e-16 |k|), or (0, 0) if there is none.
std::pair<double, double> same_cell_gammas(const std::vector<double>& xs, const std::vector<double>& ys);
// A gamma in the fewest significant digits (15 to 17) that read back as the same double.
std::string format_gamma(double g);

struct EnumerateParams {
  int N = 0;
  int dim = 2;  // 2: disks; 3: spheres (the catalogue records its dim)
  std::vector<double> gammas;
  std::uint64_t seed_lo = 0, seed_hi = 0;  // seeds [seed_lo, seed_hi)
  int shard = 1, shards = 1;               // this run does block `shard` of `shards` of the seed range
  int threads = 1;
  int batch = 512;  // results per insert transaction (also flushed every second)
  Protocol1Params protocol;

  static constexpr const char* kName = "EnumerateParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.integer("N", s.N, ge(2));
    v.integer("dim", s.dim, closed(2, 3));
    v.list("gammas", s.gammas, closed(-kMaxAbsGamma, kMaxAbsGamma));
    v.integer("seed_lo", s.seed_lo, ge(0));
    v.integer("seed_hi", s.seed_hi, ge(0));
    v.integer("shard", s.shard, ge(1));
    v.integer("shards", s.shards, ge(1));
    v.integer("threads", s.threads, ge(1));
    v.integer("batch", s.batch, ge(1));
    v.nested("protocol", s.protocol);
  }
  void relations(const Require& need) const {
    need(is_valid_particle_count(N), "N must be even, >= 2 and <= " + std::to_string(kMaxParticles) +
                                         " (50/50 bidisperse; the all-images pair search), got " +
                                         std::to_string(N));
    need(!gammas.empty(), "no gamma values");
    const auto [a, b] = same_cell_gammas(gammas, gammas);
    need(a == b, "gamma values " + format_gamma(a) + " and " + format_gamma(b) +
                     " are the same cell (the cell at gamma + 1 is the cell at gamma): give one of them");
    need(seed_hi > seed_lo, "empty seed range");
    need(
        static_cast<double>(seed_hi - seed_lo) / shards * static_cast<double>(gammas.size()) <= kMaxRunItems,
        "seeds x gamma values of one run (shard) must be <= 1e7; split the job with --shard k/K or into seed "
        "ranges");
    need(shard <= shards,
         "shard must be k/K with 1 <= k <= K, got " + std::to_string(shard) + "/" + std::to_string(shards));
  }
  void validate() const { params_validate(*this); }
  // The seeds [lo, hi) of this shard: the k-th of K contiguous blocks.
  std::pair<std::uint64_t, std::uint64_t> shard_range() const;
};

struct EnumerateProgress {
  long done = 0, total = 0, certified = 0, failed = 0, skipped = 0;
  long hyperstatic = 0;  // of the certified: hyperstatic (vertices of the family graph)
  double elapsed_s = 0.0;
};

struct EnumerateSummary {
  EnumerateProgress progress;
  double insert_seconds = 0.0;  // wall time spent inside catalogue inserts
  long batches = 0;
};

// Refuses (InvalidArgument naming the first field that differs) to add to a catalogue whose
// earlier enumerate runs used other protocol params (p.protocol: finish, FIRE, Newton,
// certificate, ...): one catalogue holds one protocol's basins, as one ensemble directory does.
// Seeds, gammas, shards, threads and batch may differ between runs. Also refuses a gamma of p
// that is the same cell (equal modulo 1) as a different gamma the catalogue holds: one cell is
// stored under one gamma, or every count would see it twice.
void require_same_protocol(const Catalogue& cat, const EnumerateParams& p);

// Refuses (InvalidArgument naming the catalogues and the first field that differs) to merge
// catalogues whose enumerate runs used different protocol params, or that hold one cell under
// two gammas (0 in one, 1 in another): the merge would leave a file that every resume refuses
// and whose statistics count that cell twice. `cats` includes an existing merge output.
void require_mergeable(const std::vector<const Catalogue*>& cats);

// Runs the work not yet in the catalogue. `report` is called from the calling thread
// after each batch (and at the end).
EnumerateSummary enumerate(Catalogue& cat, const EnumerateParams& p,
                           const std::function<void(const EnumerateProgress&)>& report);

// The protocol-1 outcome for one (gamma, seed) as a catalogue row (pure; used by enumerate).
SeedResult run_seed(int N, double gamma, std::uint64_t seed, const Protocol1Params& p,
                    const nlohmann::json& params_json, int dim = 2);

}  // namespace jamfam
