#include <sqlite3.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "enumerate.hpp"
#include "helpers.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/catalogue.hpp"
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
  set_version(std::to_string(kCatalogueSchema + 1).c_str());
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

namespace {
// (number, gamma, key) of every row and (gamma, seed, number) of every hit: what an export or
// hits.csv shows of the packings' numbers.
std::string id_dump(const Catalogue& c) {
  std::ostringstream os;
  os.precision(17);
  for (const auto& p : c.packings()) os << "P " << p.number << ' ' << p.gamma << ' ' << p.network_key << '\n';
  for (const auto& h : c.hits()) os << "H " << h.gamma << ' ' << h.seed << ' ' << h.packing_number << '\n';
  return os.str();
}
void run_and_end(Catalogue& c, const std::vector<SeedResult>& rs, bool one_by_one) {
  const long run = c.begin_run({{"command", "test"}});
  if (one_by_one)
    for (const auto& r : rs) c.insert({r});
  else
    c.insert(rs);
  c.end_run(run, {});
}
}  // namespace

TEST_CASE("packing numbers do not depend on insertion order; row ids stay what they were", "[catalogue]") {
  TempDir t;
  auto rs = results(6, 0.3, 0, 30);
  const auto more = results(6, 0.1, 0, 20);
  auto a = Catalogue::open(t.file("a.sqlite"), 2, 6, true);
  auto b = Catalogue::open(t.file("b.sqlite"), 2, 6, true);
  run_and_end(a, rs, false);
  run_and_end(a, more, false);
  std::vector<SeedResult> all = more;
  all.insert(all.end(), rs.begin(), rs.end());
  std::reverse(all.begin(), all.end());
  run_and_end(b, {all.begin(), all.begin() + 25}, true);
  const auto before = b.packings();
  run_and_end(b, {all.begin() + 25, all.end()}, true);
  REQUIRE(id_dump(a) == id_dump(b));
  REQUIRE(a.packings().front().number == 1);
  REQUIRE(a.packings().back().number == static_cast<long>(a.packings().size()));
  // The family tables refer to row ids: a later run must not move them.
  std::map<long, std::string> key_now;
  for (const auto& p : b.packings()) key_now[p.id] = p.network_key;
  for (const auto& p : before) REQUIRE(key_now.at(p.id) == p.network_key);
  REQUIRE(b.integrity_problems().empty());
}

TEST_CASE("merge: idempotent (runs included) and all or nothing", "[catalogue]") {
  TempDir t;
  auto s1 = Catalogue::open(t.file("s1.sqlite"), 2, 6, true);
  auto s2 = Catalogue::open(t.file("s2.sqlite"), 2, 6, true);
  run_and_end(s1, results(6, 0.2, 0, 12), false);
  run_and_end(s2, results(6, 0.2, 12, 24), false);
  auto m = Catalogue::open(t.file("m.sqlite"), 2, 6, true);
  m.merge_from({&s1, &s2});
  const std::string once = m.canonical_dump() + id_dump(m);
  const std::size_t runs = m.runs().size();
  REQUIRE(runs == 2);
  m.merge_from({&s2, &s1});
  REQUIRE(m.canonical_dump() + id_dump(m) == once);
  REQUIRE(m.runs().size() == runs);
  // A damaged input (a stored record that is not JSON) anywhere in the list: nothing merged.
  auto s3 = Catalogue::open(t.file("s3.sqlite"), 2, 6, true);
  run_and_end(s3, results(6, 0.25, 0, 8), false);
  REQUIRE(sqlite3_exec(s3.sql(), "UPDATE packings SET record = '{\"phi\": 0.7' WHERE packing_id = 1", nullptr,
                       nullptr, nullptr) == SQLITE_OK);
  auto fresh = Catalogue::open(t.file("f.sqlite"), 2, 6, true);
  REQUIRE_THROWS_AS(fresh.merge_from({&s1, &s3}), CorruptError);
  REQUIRE(fresh.packings().empty());
  REQUIRE(fresh.hits().empty());
  REQUIRE(fresh.runs().empty());
}

TEST_CASE("catalogue creation by concurrent writers: every one succeeds, nothing is lost", "[catalogue]") {
  TempDir t;
  const std::string path = t.file("c.sqlite");
  const int writers = 4;
  std::vector<std::vector<SeedResult>> work;
  for (int k = 0; k < writers; ++k) work.push_back(results(6, 0.15, 5 * k, 5 * k + 5));
  std::vector<std::string> errors(writers);
  std::vector<std::thread> th;
  for (int k = 0; k < writers; ++k)
    th.emplace_back([&, k] {
      try {
        auto c = Catalogue::open(path, 2, 6, true);  // each its own connection, all at once
        c.insert(work[k]);
      } catch (const std::exception& e) {
        errors[k] = e.what();
      }
    });
  for (auto& x : th) x.join();
  for (const auto& e : errors) REQUIRE(e.empty());
  const auto c = Catalogue::open_read_only(path);
  REQUIRE(c.hits().size() + c.failures().size() == 5u * writers);
}

TEST_CASE("enumerate refuses to resume a catalogue with other protocol params", "[catalogue][enumerate]") {
  TempDir t;
  EnumerateParams p;
  p.N = 6;
  p.gammas = {0.1};
  p.seed_hi = 4;
  auto c = Catalogue::open(t.file("c.sqlite"), 2, 6, true);
  REQUIRE_NOTHROW(require_same_protocol(c, p));  // an empty catalogue takes any
  nlohmann::json info = params_to_json(p);
  info["command"] = "enumerate";
  c.end_run(c.begin_run(info), {});
  p.seed_hi = 40;  // more seeds, other threads: the same protocol
  p.threads = 2;
  REQUIRE_NOTHROW(require_same_protocol(c, p));
  p.protocol.finish = Finish::Bisection;
  REQUIRE_THROWS_WITH(require_same_protocol(c, p), Catch::Contains("protocol/finish"));
  p.protocol.finish = Finish::Fast;
  p.protocol.fire.f_tol *= 10;
  REQUIRE_THROWS_WITH(require_same_protocol(c, p), Catch::Contains("protocol/fire/f_tol"));
}

TEST_CASE("one cell, one gamma: gammas equal modulo 1 are refused in a run and against the catalogue",
          "[catalogue][enumerate][bad-input]") {
  EnumerateParams p;
  p.N = 6;
  p.seed_hi = 3;
  p.gammas = {-0.05, 0.1, 0.95};
  REQUIRE_THROWS_WITH(p.validate(), Catch::Contains("-0.05") && Catch::Contains("0.95") &&
                                        Catch::Contains("same cell"));
  p.gammas = {0.1, 0.1000000001};  // different cells, however close
  REQUIRE_NOTHROW(p.validate());
  p.gammas = {0.0, 1.0};
  REQUIRE_THROWS_WITH(p.validate(), Catch::Contains("same cell"));
  TempDir t;
  auto c = Catalogue::open(t.file("c.sqlite"), 2, 6, true);
  p.gammas = {0.1};
  enumerate(c, p, [](const EnumerateProgress&) {});
  p.gammas = {0.1, 0.3};  // the same gamma again, and a new cell: fine
  REQUIRE_NOTHROW(require_same_protocol(c, p));
  p.gammas = {1.1};
  REQUIRE_THROWS_WITH(require_same_protocol(c, p), Catch::Contains("holds gamma = 0.1") && Catch::Contains("use 0.1"));
  p.gammas = {-0.9};
  REQUIRE_THROWS_WITH(require_same_protocol(c, p), Catch::Contains("same cell"));
}

TEST_CASE("integrity_problems: clean catalogue passes; tampered rows and damaged records are named",
          "[catalogue]") {
  TempDir t;
  auto c = Catalogue::open(t.file("c.sqlite"), 2, 6, true);
  run_and_end(c, results(6, 0.2, 0, 10), false);
  REQUIRE(c.integrity_problems().empty());
  auto tamper = [&](const char* sql, const char* expect) {
    REQUIRE(sqlite3_exec(c.sql(), "SAVEPOINT t", nullptr, nullptr, nullptr) == SQLITE_OK);
    REQUIRE(sqlite3_exec(c.sql(), sql, nullptr, nullptr, nullptr) == SQLITE_OK);
    const auto pr = c.integrity_problems();
    REQUIRE_FALSE(pr.empty());
    REQUIRE_THAT(pr.front(), Catch::Contains(expect));
    REQUIRE(sqlite3_exec(c.sql(), "ROLLBACK TO t; RELEASE t", nullptr, nullptr, nullptr) == SQLITE_OK);
  };
  tamper("UPDATE packings SET phi = phi + 1e-6 WHERE packing_id = 1", "phi differs");
  tamper("UPDATE packings SET network_key = 'x' WHERE packing_id = 2", "network_key differs");
  tamper("UPDATE packings SET record = '[1' WHERE packing_id = 1", "damaged");
  tamper("UPDATE packings SET first_seed = first_seed + 100 WHERE packing_id = 1", "first_seed");
  tamper("PRAGMA defer_foreign_keys = ON; UPDATE hits SET packing_id = 999 WHERE seed = 0", "foreign key");
  tamper("INSERT INTO failures SELECT gamma, seed, 'x' FROM hits LIMIT 1", "both a hit and a failure");
  REQUIRE(c.integrity_problems().empty());
}
