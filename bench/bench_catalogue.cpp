// Opt-in benchmark: catalogue insert throughput (is SQLite ever the bottleneck of an
// enumeration?). Inserts R results of real N = 32 records (one record reused under distinct
// keys, so every insert creates a packing row, the worst case) plus R repeat hits of known
// packings, in batches of 512, and reports rows per second.
// Usage: bench_catalogue [R=20000] [file=/tmp/jamfam_bench_catalogue.sqlite]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "enumerate.hpp"

using namespace jamfam;

int main(int argc, char** argv) {
  const long R = argc > 1 ? std::atol(argv[1]) : 20000;
  const std::string path = argc > 2 ? argv[2] : "/tmp/jamfam_bench_catalogue.sqlite";
  std::filesystem::remove(path);
  std::filesystem::remove(path + "-wal");
  std::filesystem::remove(path + "-shm");
  const Protocol1Params p;
  SeedResult proto = run_seed(32, 0.1, 0, p, to_json(p));
  if (!proto.certified) return 1;
  auto cat = Catalogue::open(path, 2, 32, true);
  auto timed = [&](bool repeat) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<SeedResult> batch;
    for (long k = 0; k < R; ++k) {
      SeedResult r = proto;
      r.seed = static_cast<std::uint64_t>(repeat ? R + k : k);
      r.network_key = proto.network_key + (repeat ? "#" + std::to_string(k % 100) : "#" + std::to_string(k));
      batch.push_back(std::move(r));
      if (batch.size() == 512 || k + 1 == R) {
        cat.insert(batch);
        batch.clear();
      }
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  const double t_new = timed(false), t_hit = timed(true);
  std::printf("record size %zu bytes\n", proto.record.dump().size());
  std::printf("new packings: %ld rows in %.3f s = %.0f rows/s\n", R, t_new, R / t_new);
  std::printf("repeat hits:  %ld rows in %.3f s = %.0f rows/s\n", R, t_hit, R / t_hit);
  std::printf("file size %.1f MB\n", std::filesystem::file_size(path) / 1e6);
  return 0;
}
