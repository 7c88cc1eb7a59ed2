// Enumeration: protocol 1 from every seed at every gamma, each certified packing into the
// catalogue (deduplicated there), with parallel workers and batched transactional inserts.
// Results do not depend on the thread count or on interruptions: every (gamma, seed) is
// computed deterministically, and the catalogue content does not depend on insertion order.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <vector>

#include "jamfam/storage/catalogue.hpp"
#include "jamfam/protocols/protocol.hpp"

namespace jamfam {

struct EnumerateParams {
  int N = 0;
  int dim = 2;  // 2: disks; 3: spheres (the catalogue records its dim)
  std::vector<double> gammas;
  std::uint64_t seed_lo = 0, seed_hi = 0;  // seeds [seed_lo, seed_hi)
  int shard = 1, shards = 1;               // this run does block `shard` of `shards` of the seed range
  int threads = 1;
  int batch = 512;  // results per insert transaction (also flushed every second)
  Protocol1Params protocol;
  void validate() const;
  // The seeds [lo, hi) of this shard: the k-th of K contiguous blocks.
  std::pair<std::uint64_t, std::uint64_t> shard_range() const;
};

struct EnumerateProgress {
  long done = 0, total = 0, certified = 0, failed = 0, skipped = 0;
  double elapsed_s = 0.0;
};

struct EnumerateSummary {
  EnumerateProgress progress;
  double insert_seconds = 0.0;  // wall time spent inside catalogue inserts
  long batches = 0;
};

// Runs the work not yet in the catalogue. `report` is called from the calling thread
// after each batch (and at the end).
EnumerateSummary enumerate(Catalogue& cat, const EnumerateParams& p,
                           const std::function<void(const EnumerateProgress&)>& report);

// The protocol-1 outcome for one (gamma, seed) as a catalogue row (pure; used by enumerate).
SeedResult run_seed(int N, double gamma, std::uint64_t seed, const Protocol1Params& p,
                    const nlohmann::json& params_json, int dim = 2);

}  // namespace jamfam
