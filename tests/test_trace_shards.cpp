// trace --shard and --merge (families/trace.hpp): a trace pass split over K shard files and
// merged stores exactly what one pass stores.
#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <string>

#include "enumerate.hpp"
#include "family_dump.hpp"
#include "family_store.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/storage/catalogue.hpp"
#include "trace.hpp"

using namespace jamfam;
using jamfam::testing::Dir;
using jamfam::testing::family_tables_dump;
namespace fs = std::filesystem;

namespace {
auto quiet = [](const TraceProgress&) {};

// N = 6 at three gammas: families hold packings of two or three gammas, so the shards (packing
// id modulo K) trace some curves twice and the merge must keep one.
Catalogue enumerated(const std::string& path, std::uint64_t lo, std::uint64_t hi) {
  EnumerateParams ep;
  ep.N = 6, ep.seed_lo = lo, ep.seed_hi = hi, ep.gammas = {0.0, 0.1, 0.25};
  auto c = Catalogue::open(path, 2, 6, true);
  enumerate(c, ep, [](const EnumerateProgress&) {});
  return c;
}
}  // namespace

TEST_CASE("trace shards merged store what one pass stores: the same families, ids and table rows",
          "[families][catalogue][shards]") {
  const Dir dir("jamfam_trace_shards_");
  const TraceParams p;
  auto one = enumerated(dir / "one.sqlite", 0, 200);
  const auto r1 = trace_catalogue(one, p, quiet, 1);
  CAPTURE(r1.families, r1.duplicates, r1.members);
  REQUIRE(r1.families > 50);
  REQUIRE(r1.members > r1.families);  // some families hold packings at two or three gammas
  const std::string want = family_tables_dump(one);

  { auto two = enumerated(dir / "two.sqlite", 0, 200); }
  const std::string before = Catalogue::open_read_only(dir / "two.sqlite").canonical_dump();
  long traces = 0, share = 0;
  for (int k = 1; k <= 3; ++k) {
    const auto src = Catalogue::open_read_only(dir / "two.sqlite");
    auto sh = Catalogue::open(dir.path / ("shard" + std::to_string(k) + ".sqlite"), 2, 6, true);
    const auto r = trace_shard(src, sh, p, k, 3, quiet, k == 2 ? 2 : 1);
    REQUIRE(r.families > 0);
    traces += r.families, share += r.seeds_total;
  }
  CAPTURE(traces, share);
  REQUIRE(traces >= r1.families);
  // A shard does not trace a packing one of its own traces passes through.
  REQUIRE(traces < share);
  {
    // A shard run again (a resubmitted array task) adds nothing; the catalogue was only read.
    const auto src = Catalogue::open_read_only(dir / "two.sqlite");
    auto sh = Catalogue::open(dir / "shard1.sqlite", 2, 6, true);
    REQUIRE(trace_shard(src, sh, p, 1, 3, quiet).families == 0);
    REQUIRE(src.canonical_dump() == before);
    REQUIRE(read_families(src, false).empty());
  }
  const auto s1 = Catalogue::open_read_only(dir / "shard1.sqlite");
  const auto s2 = Catalogue::open_read_only(dir / "shard2.sqlite");
  const auto s3 = Catalogue::open_read_only(dir / "shard3.sqlite");

  SECTION("all shards: nothing is traced in the merge") {
    auto two = Catalogue::open(dir / "two.sqlite", 2, 6, false);
    TraceShards shards({&s1, &s2, &s3}, two, p);
    REQUIRE(static_cast<long>(shards.size()) == traces);
    const auto r = trace_catalogue(two, p, quiet, 2, &shards);
    CAPTURE(r.reused, r.families, r.duplicates);
    REQUIRE(r.families == r1.families);
    REQUIRE(r.reused == r.families + r.duplicates);
    REQUIRE(family_tables_dump(two) == want);
  }
  SECTION("a shard missing: the merge traces its packings, the same rows") {
    auto two = Catalogue::open(dir / "two.sqlite", 2, 6, false);
    TraceShards shards({&s1, &s3}, two, p);
    const auto r = trace_catalogue(two, p, quiet, 1, &shards);
    CAPTURE(r.reused, r.families, r.duplicates);
    REQUIRE(r.reused > 0);
    REQUIRE(r.reused < r.families + r.duplicates);
    REQUIRE(family_tables_dump(two) == want);
  }
  SECTION("what is not a shard of this catalogue, with these params, is refused") {
    auto two = Catalogue::open_read_only(dir / "two.sqlite");
    REQUIRE_THROWS_AS(TraceShards({&s1, &one}, two, p), InvalidArgument);  // holds packings
    TraceParams coarse;
    coarse.continuation.max_step = 0.02;
    REQUIRE_THROWS_AS(TraceShards({&s2}, two, coarse), InvalidArgument);
    {
      auto sh = Catalogue::open(dir / "shard2.sqlite", 2, 6, false);
      REQUIRE_THROWS_AS(trace_shard(two, sh, coarse, 2, 3, quiet), InvalidArgument);
      REQUIRE_THROWS_AS(trace_shard(two, sh, p, 4, 3, quiet), InvalidArgument);
    }
    // The same packing ids, other packings: each trace must pass through its start packing.
    const auto other = enumerated(dir / "other.sqlite", 1000, 1100);
    auto osh = Catalogue::open(dir / "other_shard.sqlite", 2, 6, true);
    REQUIRE(trace_shard(other, osh, p, 1, 1, quiet).families > 0);
    // (Found when a trace is read: the packing ids exist in both.)
    auto w = Catalogue::open(dir / "two.sqlite", 2, 6, false);
    TraceShards foreign({&osh}, w, p);
    REQUIRE(foreign.size() > 0);
    REQUIRE_THROWS_AS(trace_catalogue(w, p, quiet, 1, &foreign), InvalidArgument);
  }
}
