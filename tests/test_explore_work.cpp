// Explore across nodes (families/explore_work.hpp): explore --plan, explore-work shards and
// explore --results, repeated until no plan is written, store what one explore stores.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "enumerate.hpp"
#include "explore_work.hpp"
#include "family_dump.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/params.hpp"
#include "jamfam/storage/catalogue.hpp"

using namespace jamfam;
using jamfam::testing::Dir;
using jamfam::testing::family_tables_dump;
namespace fs = std::filesystem;

namespace {

// N = 8 at gamma 0 and 0.25, 20 seeds: hyperstatic packings (expanded as vertices), vertices
// whose links do not continue (expanded directly), a mirror round: every kind of item.
void enumerated(const std::string& path) {
  EnumerateParams ep;
  ep.N = 8, ep.seed_hi = 20, ep.gammas = {0.0, 0.25};
  auto c = Catalogue::open(path, 2, 8, true);
  enumerate(c, ep, [](const EnumerateProgress&) {});
}

auto quiet = [](const ExploreProgress&) {};
const std::vector<std::string> kExplored{"explored_vertices"};

// One pass of the loop a cluster runs: explore with every results file so far and a plan;
// returns the plan's items (0: none written, the explore finished).
long plan_round(const std::string& cat_path, const std::vector<std::string>& results, const std::string& plan,
                const ExploreParams& p, ExploreProgress* out = nullptr) {
  std::vector<Catalogue> files;
  for (const auto& f : results) files.push_back(Catalogue::open_read_only(f));
  std::vector<const Catalogue*> ptrs;
  for (const auto& c : files) ptrs.push_back(&c);
  auto cat = Catalogue::open(cat_path, 2, 8, false);
  const ExploreResults res(ptrs, 2, 8, p);
  ExploreWork work;
  work.results = &res, work.plan = plan;
  const auto r = explore_catalogue(cat, p, quiet, &work);
  if (out) *out = r;
  REQUIRE((r.planned > 0) == fs::exists(plan));
  return r.planned;
}
}  // namespace

TEST_CASE("explore across nodes: plan, shards, results, repeated, store what one explore stores",
          "[explore][families][shards]") {
  const Dir dir("jamfam_explore_work_");
  ExploreParams p;
  enumerated(dir / "one.sqlite");
  enumerated(dir / "multi.sqlite");
  {
    auto one = Catalogue::open(dir / "one.sqlite", 2, 8, false);
    const auto r = explore_catalogue(one, p, quiet);
    CAPTURE(r.families, r.hyperstatic_vertices, r.vertices_expanded, r.links_superseded, r.mirror_rounds);
    REQUIRE(r.closed);
    REQUIRE(r.hyperstatic_vertices > 0);
    REQUIRE(r.links_superseded > 0);
    REQUIRE(r.mirror_families > 0);
  }
  const std::string want = family_tables_dump(Catalogue::open_read_only(dir / "one.sqlite"), kExplored);

  // The loop, 2 shards per plan (one on 2 threads); from round 3 on, the first plan of 2 items
  // or more loses shard 2 (a killed task):
  // the next plan is exactly its items, and the result is the same.
  std::vector<std::string> results;
  int rounds = 0;
  long lost = 0;
  bool dropped = false, replanned = false;
  for (; rounds < 80; ++rounds) {
    const std::string plan = dir / ("plan-" + std::to_string(rounds) + ".jsonl");
    const long n = plan_round(dir / "multi.sqlite", results, plan, p);
    if (n == 0) break;
    if (lost > 0) {
      REQUIRE(n == lost);  // the lost shard's items, nothing else
      replanned = true, lost = 0;
    }
    const ExplorePlan pl = read_explore_plan(plan);
    REQUIRE(static_cast<long>(pl.items.size()) == n);
    for (int k = 1; k <= 2; ++k) {
      const std::string out = dir / ("res-" + std::to_string(rounds) + "-" + std::to_string(k) + ".sqlite");
      if (rounds >= 3 && !dropped && n >= 2 && k == 2) {
        lost = n / 2, dropped = true;  // items 1, 3, ...
        continue;
      }
      const auto w = explore_work(pl, out, k, 2, k == 2 ? 2 : 1);
      REQUIRE(w.computed == w.share);
      results.push_back(out);
    }
  }
  CAPTURE(rounds, results.size());
  REQUIRE(rounds > 5);
  REQUIRE(rounds < 80);
  REQUIRE(replanned);
  REQUIRE(family_tables_dump(Catalogue::open_read_only(dir / "multi.sqlite"), kExplored) == want);

  // Run again with every result: nothing is planned and nothing is added.
  ExploreProgress again;
  REQUIRE(plan_round(dir / "multi.sqlite", results, dir / "plan-again.jsonl", p, &again) == 0);
  REQUIRE(again.families == 0);
  REQUIRE(family_tables_dump(Catalogue::open_read_only(dir / "multi.sqlite"), kExplored) == want);

  SECTION("a shard computed again adds nothing") {
    const ExplorePlan pl = read_explore_plan(dir / "plan-0.jsonl");
    const auto w = explore_work(pl, dir / "res-0-1.sqlite", 1, 2, 1);
    REQUIRE(w.share > 0);
    REQUIRE(w.present == w.share);
    REQUIRE(w.computed == 0);
  }
  SECTION("what is not a results file of these params, a bad shard or a damaged plan is refused") {
    const auto cat = Catalogue::open_read_only(dir / "one.sqlite");
    const auto r0 = Catalogue::open_read_only(dir / "res-0-1.sqlite");
    REQUIRE_THROWS_AS(ExploreResults({&cat}, 2, 8, p), InvalidArgument);  // holds packings
    REQUIRE_THROWS_AS(ExploreResults({&r0}, 2, 10, p), InvalidArgument);  // another N
    ExploreParams coarse;
    coarse.trace.continuation.max_step = 0.02;
    REQUIRE_THROWS_AS(ExploreResults({&r0}, 2, 8, coarse), InvalidArgument);
    const ExplorePlan pl = read_explore_plan(dir / "plan-0.jsonl");
    REQUIRE_THROWS_AS(explore_work(pl, dir / "res-x.sqlite", 3, 2, 1), InvalidArgument);
    REQUIRE_THROWS_AS(explore_work(pl, dir / "one.sqlite", 1, 2, 1), InvalidArgument);
    ExplorePlan other = pl;
    other.params = params_to_json(coarse);
    REQUIRE_THROWS_AS(explore_work(other, dir / "res-0-1.sqlite", 1, 2, 1), InvalidArgument);
    // --plan naming a file that is not a plan (here the other catalogue): refused, not replaced.
    {
      auto m = Catalogue::open(dir / "multi.sqlite", 2, 8, false);
      ExploreWork work;
      work.plan = dir / "one.sqlite";
      REQUIRE_THROWS_AS(explore_catalogue(m, p, quiet, &work), InvalidArgument);
      REQUIRE(Catalogue::open_read_only(dir / "one.sqlite").packings().size() > 0);
    }
    // A plan cut short (its last line lost), or not a plan.
    std::ifstream in(dir / "plan-0.jsonl");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    text.erase(text.rfind('\n', text.size() - 2) + 1);
    std::ofstream(dir / "cut.jsonl") << text;
    REQUIRE_THROWS_AS(read_explore_plan(dir / "cut.jsonl"), FormatError);
    std::ofstream(dir / "bad.jsonl") << "{\"format\": \"something else\"}\n";
    REQUIRE_THROWS_AS(read_explore_plan(dir / "bad.jsonl"), FormatError);
  }
}

TEST_CASE("explore items: configurations read back bit for bit, the hash is FNV-1a", "[explore][shards]") {
  Configuration<2> c;
  c.L = 1.0, c.gamma = 0.1 + 0.2, c.pure = 0.0, c.a = 1.0 / 3.0;
  c.shat = {1.0, 1.4, 1.4};
  c.x = {{0.1, 1.0 / 7.0}, {-0.0, 5e-324}, {0.999999999999999, 1e-17}};
  const auto back = configuration_exact<2>(nlohmann::json::parse(configuration_exact_json(c).dump()));
  REQUIRE(back.gamma == c.gamma);
  REQUIRE(back.a == c.a);
  REQUIRE(back.shat == c.shat);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 2; ++k) REQUIRE(back.x[i][k] == c.x[i][k]);
  REQUIRE_THROWS_AS(configuration_exact<3>(configuration_exact_json(c)), FormatError);
  // The published FNV-1a 64 test values: "" and "a".
  REQUIRE(explore_item_hash("") == "cbf29ce484222325");
  REQUIRE(explore_item_hash("a") == "af63dc4c8601ec8c");
}
