#include <sqlite3.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <set>

#include "enumerate.hpp"
#include "helpers.hpp"
#include "jamfam/storage/catalogue.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/packing.hpp"

using namespace jamfam;
namespace fs = std::filesystem;

namespace {
struct TempDir {
  fs::path p;
  TempDir() {
    p = fs::temp_directory_path() /
        ("jamfam_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter()++));
    fs::create_directories(p);
  }
  ~TempDir() { fs::remove_all(p); }
  static int& counter() {
    static int c = 0;
    return c;
  }
  std::string file(const std::string& n) const { return (p / n).string(); }
};
std::vector<SeedResult> results(int N, double gamma, int lo, int hi) {
  std::vector<SeedResult> out;
  const Protocol1Params p;
  for (int s = lo; s < hi; ++s) out.push_back(run_seed(N, gamma, s, p, to_json(p)));
  return out;
}
}  // namespace

TEST_CASE("catalogue dedup: one row per distinct packing, hits per seed", "[catalogue]") {
  TempDir t;
  auto cat = Catalogue::open(t.file("c.sqlite"), 2, 6, true);
  const auto rs = results(6, 0.1, 0, 40);
  cat.insert(rs);
  std::set<std::string> keys;
  for (const auto& r : rs)
    if (r.certified) keys.insert(r.network_key);
  const auto rows = cat.packings(0.1);
  REQUIRE(rows.size() == keys.size());
  REQUIRE(rows.size() < 40);  // N = 6: seeds share packings
  long total = 0;
  for (const auto& p : rows) total += p.hits;
  REQUIRE(total == static_cast<long>(cat.hits(0.1).size()));
  // first_seed is the smallest seed that reached each packing
  for (const auto& p : rows)
    for (const auto& r : rs)
      if (r.certified && r.network_key == p.network_key) REQUIRE(p.first_seed <= r.seed);
  // Inserting the same seeds again changes nothing.
  const std::string before = cat.canonical_dump();
  cat.insert(rs);
  REQUIRE(cat.canonical_dump() == before);
}

TEMPLATE_TEST_CASE_SIG(
    "catalogue dedup: a relabelled, lattice-shifted copy is the same row; another packing is a new one",
    "[catalogue]", ((int D), D), 2, 3) {
  TempDir t;
  auto cat = Catalogue::open(t.file("c.sqlite"), D, 16, true);
  const Protocol1Params pp;
  auto r0 = run_seed(16, 0.2, 3, pp, to_json(pp), D);
  REQUIRE(r0.certified);
  cat.insert({r0});
  // The same packing, relabelled within species and with two particles moved by lattice
  // vectors, re-derived from scratch as a new record (seed 1000 pretends to have found it).
  // In 3D the copy is also mirrored z -> -z (the same packing under the cell's point group).
  auto c = configuration_from_json<D>(r0.record);
  std::swap(c.x[0], c.x[5]);
  std::swap(c.x[9], c.x[12]);
  IVec<D> m1{}, m2{};
  m1[0] = 1, m1[1] = -1, m2[1] = 2;
  if constexpr (D == 3) {
    m1[2] = 1;
    for (auto& x : c.x) x[2] = -x[2];
  }
  c.x[2] += c.cell().lattice(m1);
  c.x[14] += c.cell().lattice(m2);
  auto on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
  REQUIRE(on.cert.certified);
  const auto pk = make_packing(on, Provenance{1000, "protocol1", "test", {}, JAMFAM_VERSION});
  SeedResult copy{0.2, 1000, true, "", pk.network_key, pk.phi, pk.tau_over_p, pk.stress(0, 1), to_json(pk)};
  cat.insert({copy});
  REQUIRE(cat.packings(0.2).size() == 1);
  REQUIRE(cat.packings(0.2)[0].hits == 2);
  // A different packing (another seed with another phi) is a second row.
  for (int s = 4; s < 20; ++s) {
    auto r = run_seed(16, 0.2, s, pp, to_json(pp), D);
    if (r.certified && std::abs(r.phi - r0.phi) > 1e-6) {
      cat.insert({r});
      break;
    }
  }
  REQUIRE(cat.packings(0.2).size() == 2);
}

TEST_CASE("catalogue: same key with phi apart by more than 1e-9 is kept twice and flagged", "[catalogue]") {
  // The dedup tolerance is 1e-9 in phi (catalogue.hpp): probe a decade on each side of it,
  // so a tolerance moved by a factor 10 either way fails one of the two cases.
  auto r = results(6, 0.1, 0, 1)[0];
  REQUIRE(r.certified);
  for (const double dphi : {1e-10, 1e-8}) {
    TempDir t;
    auto cat = Catalogue::open(t.file("c.sqlite"), 2, 6, true);
    auto other = r;
    other.seed = 99;
    other.phi += dphi;
    cat.insert({r, other});
    const auto rows = cat.packings(0.1);
    CAPTURE(dphi);
    if (dphi < 1e-9) {  // one packing, two hits, no flag
      REQUIRE(rows.size() == 1);
      REQUIRE(rows[0].hits == 2);
      REQUIRE_FALSE(rows[0].flagged);
    } else {  // two packings with one key: both kept and flagged
      REQUIRE(rows.size() == 2);
      REQUIRE(rows[0].flagged);
      REQUIRE(rows[1].flagged);
    }
  }
}

TEST_CASE("catalogue content does not depend on insertion order", "[catalogue]") {
  TempDir t;
  auto rs = results(6, 0.3, 0, 30);
  auto a = Catalogue::open(t.file("a.sqlite"), 2, 6, true);
  auto b = Catalogue::open(t.file("b.sqlite"), 2, 6, true);
  a.insert(rs);
  std::reverse(rs.begin(), rs.end());
  for (const auto& r : rs) b.insert({r});
  REQUIRE(a.canonical_dump() == b.canonical_dump());
}

TEMPLATE_TEST_CASE_SIG("enumerate: thread count independence, shards merged equal one run",
                       "[catalogue][enumerate]", ((int D), D), 2, 3) {
  TempDir t;
  EnumerateParams p;
  const int N = D == 2 ? 6 : 8;
  p.N = N;
  p.dim = D;
  p.gammas = {0.1, 0.45};
  p.seed_lo = 0;
  p.seed_hi = 60;
  auto quiet = [](const EnumerateProgress&) {};
  p.threads = 1;
  auto one = Catalogue::open(t.file("one.sqlite"), D, N, true);
  enumerate(one, p, quiet);
  p.threads = 2;
  p.batch = 7;  // many small transactions
  auto two = Catalogue::open(t.file("two.sqlite"), D, N, true);
  enumerate(two, p, quiet);
  REQUIRE(one.canonical_dump() == two.canonical_dump());
  auto merged = Catalogue::open(t.file("merged.sqlite"), D, N, true);
  for (int k = 1; k <= 3; ++k) {
    p.shard = k;
    p.shards = 3;
    auto sh = Catalogue::open(t.file("shard" + std::to_string(k) + ".sqlite"), D, N, true);
    enumerate(sh, p, quiet);
    merged.merge_from(sh);
  }
  REQUIRE(merged.canonical_dump() == one.canonical_dump());
  // Resuming a complete catalogue does nothing.
  p.shard = p.shards = 1;
  const auto again = enumerate(one, p, quiet);
  REQUIRE(again.progress.done == 0);
  REQUIRE(again.progress.skipped == 120);
}

TEST_CASE("catalogue refuses other schema versions, non-SQLite files and other N, untouched",
          "[catalogue][bad-input]") {
  TempDir t;
  { auto c = Catalogue::open(t.file("c.sqlite"), 2, 6, true); }
  REQUIRE_THROWS_WITH(Catalogue::open(t.file("c.sqlite"), 2, 32, false), Catch::Contains("N = 6"));
  auto set_version = [&](const char* v) {
    sqlite3* db = nullptr;
    REQUIRE(sqlite3_open(t.file("c.sqlite").c_str(), &db) == SQLITE_OK);
    const std::string sql = std::string("UPDATE meta SET value = '") + v + "' WHERE key = 'schema_version'";
    REQUIRE(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr) == SQLITE_OK);
    sqlite3_close(db);
  };
  set_version("3");
  REQUIRE_THROWS_WITH(Catalogue::open(t.file("c.sqlite"), 2, 6, false), Catch::Contains("newer"));
  set_version("abc");
  REQUIRE_THROWS_WITH(Catalogue::open(t.file("c.sqlite"), 2, 6, false), Catch::Contains("unknown schema"));
  {
    std::ofstream(t.file("text.sqlite")) << "this is not a database\n";
    REQUIRE_THROWS_AS(Catalogue::open(t.file("text.sqlite"), 2, 6, true), FormatError);
    std::ifstream in(t.file("text.sqlite"));
    std::string s((std::istreambuf_iterator<char>(in)), {});
    REQUIRE(s == "this is not a database\n");
  }
}

TEST_CASE("a 3D catalogue with keys of the older 3D key version (k2) is refused for writing",
          "[catalogue][bad-input][3d]") {
  TempDir t;
  {
    auto c = Catalogue::open(t.file("c3.sqlite"), 3, 16, true);
    const Protocol1Params p;
    c.insert({run_seed(16, 0.1, 0, p, to_json(p), 3)});
    REQUIRE(c.packings().size() == 1);
    REQUIRE(c.packings().front().network_key.rfind("k3;d3;", 0) == 0);
  }
  REQUIRE_NOTHROW(Catalogue::open(t.file("c3.sqlite"), 3, 16, false));
  sqlite3* db = nullptr;  // rewrite its key as an older jamfam would have stored it
  REQUIRE(sqlite3_open(t.file("c3.sqlite").c_str(), &db) == SQLITE_OK);
  REQUIRE(sqlite3_exec(db, "UPDATE packings SET network_key = 'k2' || substr(network_key, 3)", nullptr,
                       nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(db);
  REQUIRE_THROWS_WITH(Catalogue::open(t.file("c3.sqlite"), 3, 16, false), Catch::Contains("older jamfam"));
  const auto old = Catalogue::open_read_only(t.file("c3.sqlite"));  // still readable by stats
  REQUIRE(old.has_legacy_3d_keys());
  auto fresh = Catalogue::open(t.file("new3.sqlite"), 3, 16, true);
  REQUIRE_FALSE(fresh.has_legacy_3d_keys());
  REQUIRE_THROWS_WITH(fresh.merge_from(old), Catch::Contains("older jamfam"));  // merge cannot mix them in
  REQUIRE(fresh.packings().empty());
}
