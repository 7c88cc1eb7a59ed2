// Hyperstatic packings (Nc > D N' - D + 1) are certified, stored and counted as packings
// (issue 15 part 2): a crystal with a known answer, a real protocol-1 packing through the
// record, `check`, the catalogue and its migration from schema 3.
#include <sqlite3.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>

#include "enumerate.hpp"
#include "helpers.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/network/network.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/catalogue.hpp"
#include "jamfam/storage/check.hpp"
#include "jamfam/storage/packing.hpp"

using namespace jamfam;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {
struct Dir {
  fs::path p = fs::temp_directory_path() / ("jamfam_hyper_" + std::to_string(::getpid()));
  Dir() { fs::create_directories(p); }
  ~Dir() { fs::remove_all(p); }
  std::string file(const char* n) const { return (p / n).string(); }
};

void sql(const std::string& path, const std::string& text) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, text.c_str(), nullptr, nullptr, &err);
  INFO((err ? err : ""));
  sqlite3_free(err);
  sqlite3_close(db);
  REQUIRE(rc == SQLITE_OK);
}

std::string meta(const std::string& path, const std::string& key) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, ("SELECT value FROM meta WHERE key='" + key + "'").c_str(), -1, &st, nullptr);
  std::string v =
      sqlite3_step(st) == SQLITE_ROW ? reinterpret_cast<const char*>(sqlite3_column_text(st, 0)) : "";
  sqlite3_finalize(st);
  sqlite3_close(db);
  return v;
}

// The first protocol-1 seed at 3D N = 8, gamma = 0 that lands on a hyperstatic packing with a
// computable key (measured, seeds 0:300: 89 hyperstatic; 11 more, seed 0 among them, are
// crystallites whose contact graph has more than 20000 automorphisms, and the key refuses).
Onset<3> first_hyperstatic_3d(std::uint64_t* seed_out) {
  for (std::uint64_t s = 0; s < 60; ++s) {
    auto r = protocol1<3>(8, 0.0, s, Protocol1Params{});
    if (!r.certified || !r.onset.cert.hyperstatic) continue;
    try {
      network_key(r.onset.net, r.onset.cfg.shat, r.onset.cfg.gamma);
    } catch (const NumericError&) {
      continue;
    }
    {
      *seed_out = s;
      return r.onset;
    }
  }
  FAIL("no hyperstatic packing among the first 60 seeds of 3D N = 8 at gamma = 0");
  return {};
}
}  // namespace

TEST_CASE("a hyperstatic crystal certifies: the 4 x 4 triangular crystal through exact_onset",
          "[hyperstatic][network][certificate]") {
  // The crystal of test_self_stress.cpp (pure-shear cell, (1 + e)^2 = 2 / sqrt 3), slightly
  // compressed so its contacts read as overlaps: Gauss-Newton makes the 48 contacts exact
  // (a = d), the rigidity rank is full (30), 48 - 30 = 18 self-stresses, and by symmetry the
  // analytic-centre forces and the LP optimum are all 2 / (48 d) at P = 1.
  Configuration<2> c;
  c.L = 1.0, c.gamma = 0.0, c.pure = std::sqrt(2.0 / std::sqrt(3.0)) - 1.0;
  const double d = (1.0 + c.pure) / 4.0;
  c.a = d * (1.0 + 1e-9);
  c.shat.assign(16, 1.0);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i)
      c.x.push_back({(i + 0.5 * (j % 2) + 0.25) * d, (j + 0.5) * std::sqrt(3.0) / 2 * d});
  const auto on = exact_onset(c, ContactParams{}, NewtonParams{}, CertParams{});
  INFO(on.cert.reason);
  REQUIRE(on.cert.certified);
  REQUIRE(on.cert.hyperstatic);
  REQUIRE_FALSE(on.cert.isostatic);
  REQUIRE(on.cert.n_contacts == 48);
  REQUIRE(on.cert.n_self_stresses == 18);
  REQUIRE(on.cert.rank_deficit == 0);
  REQUIRE(on.cfg.a == Approx(d).epsilon(1e-13));
  REQUIRE(on.cert.min_force == Approx(2.0 / (48 * d)).epsilon(1e-10));
  for (const auto& ct : on.net.contacts) REQUIRE(ct.force == Approx(2.0 / (48 * d)).epsilon(1e-10));
  REQUIRE(test::onset_problems(on) == "");
  REQUIRE_NOTHROW(network_key(on.net, on.cfg.shat, on.cfg.gamma));
}

TEST_CASE("a real hyperstatic packing (3D N = 8): certified, judged, recorded and checked",
          "[hyperstatic][io]") {
  std::uint64_t seed = 0;
  const auto on = first_hyperstatic_3d(&seed);
  CAPTURE(seed);
  REQUIRE(on.cert.n_contacts > on.net.isostatic_count());
  REQUIRE(on.cert.n_self_stresses == on.cert.n_contacts - on.net.isostatic_count() + 1);
  REQUIRE(on.cert.min_force > CertParams{}.force_tol);
  REQUIRE(test::onset_problems(on) == "");  // brute-force contacts, balance, P = 1, dense rank
  const Provenance prov{seed, "protocol1", "fire+fast+newton", to_json(Protocol1Params{}), JAMFAM_VERSION};
  const json j = to_json(make_packing(on, prov));
  REQUIRE(j["certificate"]["hyperstatic"] == true);
  REQUIRE(j["certificate"]["n_self_stresses"] == on.cert.n_self_stresses);
  REQUIRE(to_json(packing_from_json<3>(j)) == j);
  {
    // check re-derives the same certificate: the analytic-centre forces are unique, so the
    // per-contact forces agree within check's 1e-9.
    const auto rep = check_packing<3>(j);
    std::string all;
    for (const auto& q : rep.problems) all += q + " | ";
    INFO(all);
    REQUIRE(rep.ok);
  }
  for (auto edit : {+[](json& t) { t["certificate"]["n_self_stresses"] = 1; },
                    +[](json& t) { t["certificate"]["hyperstatic"] = false; }}) {
    json t = j;
    edit(t);
    const auto rep = check_packing<3>(t);
    REQUIRE_FALSE(rep.ok);
    std::string all;
    for (const auto& q : rep.problems) all += q;
    REQUIRE_THAT(all, Catch::Contains("certificate counts"));
  }
  json bad = j;
  bad["certificate"]["hyperstatic"] = "yes";
  REQUIRE_THROWS_WITH(packing_from_json<3>(bad), Catch::Contains("certificate.hyperstatic"));
  // A record written before the two fields existed (an isostatic packing) still checks.
  json old = to_json(make_packing(test::certified_onset<2>(16, 0.1, 2), prov));
  old["certificate"].erase("hyperstatic");
  old["certificate"].erase("n_self_stresses");
  REQUIRE(check_packing<2>(old).ok);
}

TEST_CASE("catalogue: hyperstatic packings are rows with their flag, counted apart, merged, checked",
          "[hyperstatic][catalogue]") {
  Dir dir;
  const std::string path = dir.file("h.sqlite");
  {
    auto cat = Catalogue::open(path, 3, 8, true);
    EnumerateParams ep;
    ep.N = 8, ep.dim = 3, ep.seed_hi = 40, ep.gammas = {0.0};
    const auto sum = enumerate(cat, ep, [](const EnumerateProgress&) {});
    long rows_hyper = 0, hits_hyper = 0;
    for (const auto& p : cat.packings()) {
      const json rec = stored_record(p, path);
      REQUIRE(p.hyperstatic == rec["certificate"]["hyperstatic"].get<bool>());
      REQUIRE(p.n_self_stresses == rec["certificate"]["n_self_stresses"].get<int>());
      REQUIRE(p.n_self_stresses == (p.hyperstatic ? rec["certificate"]["n_contacts"].get<int>() -
                                                        (3 * rec["certificate"]["n_backbone"].get<int>() - 3)
                                                  : 1));
      if (p.hyperstatic) ++rows_hyper, hits_hyper += p.hits;
    }
    REQUIRE(rows_hyper > 0);
    REQUIRE(sum.progress.hyperstatic == hits_hyper);
    for (const auto& f : cat.failures()) REQUIRE_THAT(f.reason, !Catch::Contains("hyperstatic"));
    REQUIRE(cat.integrity_problems().empty());
    // A merge carries the flags.
    auto copy = Catalogue::open(dir.file("m.sqlite"), 3, 8, true);
    copy.merge_from(cat);
    REQUIRE(copy.canonical_dump() == cat.canonical_dump());
  }
  // A row whose flag disagrees with its record is reported.
  sql(path, "UPDATE packings SET hyperstatic = 1 - hyperstatic WHERE packing_id = 1");
  const auto probs = Catalogue::open_read_only(path).integrity_problems();
  REQUIRE(probs.size() == 1);
  REQUIRE_THAT(probs[0], Catch::Contains("hyperstatic, n_self_stresses"));
}

TEST_CASE("catalogue schema 3: hyperstatic failures are removed by the first writer and rerun on resume",
          "[hyperstatic][catalogue]") {
  Dir dir;
  const std::string path = dir.file("v3.sqlite");
  EnumerateParams ep;
  ep.N = 6, ep.seed_hi = 20, ep.gammas = {0.1};
  {
    auto cat = Catalogue::open(path, 2, 6, true);
    enumerate(cat, ep, [](const EnumerateProgress&) {});
  }
  const std::string before = Catalogue::open_read_only(path).canonical_dump();
  // Make it a version-3 file whose seeds 20 and 21 failed as hyperstatic, as version 3 did.
  // (The version-3 packings table, rebuilt: SQLite 3.40's DROP COLUMN cannot parse the
  // schema's comments.)
  sql(path,
      "CREATE TABLE p3(packing_id INTEGER PRIMARY KEY, gamma REAL NOT NULL, network_key TEXT NOT NULL, "
      "phi REAL NOT NULL, tau_over_p REAL NOT NULL, sxy_over_p REAL NOT NULL, first_seed INTEGER NOT NULL, "
      "flagged INTEGER NOT NULL DEFAULT 0, record TEXT NOT NULL); INSERT INTO p3 SELECT packing_id, gamma, "
      "network_key, phi, tau_over_p, sxy_over_p, first_seed, flagged, record FROM packings; DROP TABLE "
      "packings; ALTER TABLE p3 RENAME TO packings; CREATE INDEX packings_by_key ON packings(gamma, "
      "network_key); "
      "INSERT INTO failures VALUES (0.1, 20, 'not certified: hyperstatic: Nc = 12 > D N'' - D + 1 = 11 "
      "(rigidity rank 10 of 10, 2 self-stresses)'), (0.1, 21, 'not certified: FIRE cap'); "
      "UPDATE meta SET value = '3' WHERE key = 'schema_version'");
  {
    const auto ro = Catalogue::open_read_only(path);  // a reader reads version 3 as it is
    REQUIRE(ro.failures().size() == 2);
    for (const auto& p : ro.packings()) REQUIRE((!p.hyperstatic && p.n_self_stresses == 1));
  }
  REQUIRE(meta(path, "schema_version") == "3");
  {
    auto cat = Catalogue::open(path, 2, 6, false);  // a writer migrates
    REQUIRE(cat.failures().size() == 1);            // the FIRE-cap failure stays
    REQUIRE(cat.failures()[0].seed == 21);
    REQUIRE(cat.canonical_dump() == before + "F 0.10000000000000001 21 not certified: FIRE cap\n");
    ep.seed_hi = 22;  // the resumed run reruns seed 20 only
    const auto sum = enumerate(cat, ep, [](const EnumerateProgress&) {});
    REQUIRE(sum.progress.done == 1);
    REQUIRE(sum.progress.skipped == 21);
  }
  REQUIRE(meta(path, "schema_version") == std::to_string(kCatalogueSchema));
  REQUIRE(meta(path, "v3_hyperstatic_failures_removed") == "1");
}
