// The family graph's tables on synthetic families (issue 32: plants in these rules went
// unnoticed): which ends are vertices (is_graph_vertex: new-contact ends, and rattler-cage
// ends only where the tracer made the cage exact), and the tolerance to which two families'
// ends are one vertex (1e-9 in gamma and phi, while a link resolves to member_tol = 1e-8 in
// phi and kLinkOffset = 1e-9 off its vertex in gamma).
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "continuation.hpp"
#include "enumerate.hpp"
#include "explore.hpp"
#include "family_dump.hpp"
#include "family_store.hpp"
#include "family_tables.hpp"
#include "jamfam/storage/catalogue.hpp"

using namespace jamfam;

TEST_CASE("is_graph_vertex: new-contact ends and exact rattler-cage ends only", "[families][graph]") {
  const std::string nc = to_string(EndType::NewContact), rc = to_string(EndType::RattlerCage);
  CHECK(is_graph_vertex(nc, "pair (2,5) closes"));
  CHECK(is_graph_vertex(nc, ""));
  CHECK(is_graph_vertex(rc, "rattler 3 caged by (0,1,4)"));
  CHECK(is_graph_vertex(rc, "rattlers 3+4 caged by (0,1,2,5)"));
  // what the tracer writes where it could not make the cage exact, and older ends
  CHECK_FALSE(is_graph_vertex(rc, "a rattler's cage closed"));
  CHECK_FALSE(
      is_graph_vertex(rc, "a rattler's cage closed (another rattler pair overlaps where the cage closes)"));
  CHECK_FALSE(is_graph_vertex(rc, "caged by (0,1,4)"));
  CHECK_FALSE(is_graph_vertex(to_string(EndType::ForceZero), "rattler 3 caged by (0,1,4)"));
  CHECK_FALSE(is_graph_vertex(to_string(EndType::Period), ""));
}

namespace {
// A straight family phi = phi0 + s (gamma - g0) on [g0, g1], five points, with the given ends
// and one link at its low or high end.
FamilyRecord line(const std::string& key, double g0, double g1, double phi0, const std::string& low,
                  const std::string& high, const FamilyLinkRow& link, const std::string& low_detail = "") {
  FamilyRecord f;
  f.network_key = key;
  f.window_keys = {{0, key}};
  const double s = 0.1;
  for (int k = 0; k <= 4; ++k) {
    const double g = g0 + (g1 - g0) * k / 4.0;
    f.points.push_back({g, phi0 + s * (g - g0), s, 0.0, 0.1, 0.5, 0.01});
  }
  f.gamma_min = g0, f.gamma_max = g1;
  f.phi_min = f.points.front().phi, f.phi_max = f.points.back().phi;
  f.end_low = low, f.end_high = high;
  f.detail_low = low_detail;
  f.params = "{}";
  f.links = {link};
  return f;
}

// Two families meeting at gamma 0.3: A's high end and B's low end, B starting dgamma later and
// dphi higher; the graph summary of their tables.
nlohmann::json meet(double dgamma, double dphi, const std::string& b_low = to_string(EndType::NewContact),
                    const std::string& b_detail = "") {
  const testing::Dir dir("jamfam_graph_tables");
  Catalogue cat = Catalogue::open(dir / "c.sqlite", 2, 6, true);
  const std::string fz = to_string(EndType::ForceZero), nc = to_string(EndType::NewContact);
  const FamilyRecord a = line("kA", 0.2, 0.3, 0.80, fz, nc, {"high", 0.3, "kB", +1, false, true});
  const double phi_b = a.points.back().phi + dphi;
  const FamilyRecord b =
      line("kB", 0.3 + dgamma, 0.4, phi_b, b_low, fz, {"low", 0.3 + dgamma, "kA", -1, false, true}, b_detail);
  add_family(cat, a);
  add_family(cat, b);
  return write_family_tables(cat, dir / "out")["graph"];
}
}  // namespace

TEST_CASE("two families' ends are one vertex to 1e-9 in gamma and phi, not beyond", "[families][graph]") {
  SECTION("ends 1e-12 apart: one vertex of degree 2") {
    const auto g = meet(1e-12, 1e-12);
    CHECK(g["vertices"] == 1);
    CHECK(g["degree_distribution"]["2"] == 1);
    CHECK(g["components"] == 1);
  }
  SECTION("5e-10 apart in gamma: still one vertex") {
    const auto g = meet(5e-10, 0.0);
    CHECK(g["vertices"] == 1);
    CHECK(g["components"] == 1);
  }
  SECTION("5e-9 apart in phi: the link resolves (within member_tol), but the ends are two vertices") {
    const auto g = meet(0.0, 5e-9);
    CHECK(g["vertices"] == 2);
    CHECK(g["degree_distribution"]["1"] == 2);
    CHECK(g["components"] == 1);
    CHECK(g["unresolved_links"] == 0);
  }
  SECTION("B's low end an exact rattler-cage end: a vertex merged with A's; an inexact one: not a vertex") {
    const std::string rc = to_string(EndType::RattlerCage);
    const auto exact = meet(1e-12, 0.0, rc, "rattler 3 caged by (0,1,2)");
    CHECK(exact["vertices"] == 1);
    CHECK(exact["degree_distribution"]["2"] == 1);
    CHECK(exact["rattler_cage_vertices"] == 1);
    CHECK(exact["rattler_cage_ends_not_followed"] == 0);
    const auto inexact = meet(1e-12, 0.0, rc, "a rattler's cage closed");
    CHECK(inexact["vertices"] == 1);  // A's end alone
    CHECK(inexact["degree_distribution"]["1"] == 1);
    CHECK(inexact["rattler_cage_vertices"] == 0);
    CHECK(inexact["rattler_cage_ends_not_followed"] == 1);
  }
}

TEST_CASE("explore reports a lone vertex whose own expansion fails (it was dropped in silence)",
          "[families][graph]") {
  // A new-contact end without links is expanded directly; its end record here is an isostatic
  // jammed packing (no contact beyond the isostatic count), which vertex_continuations refuses.
  const testing::Dir dir("jamfam_lone_vertex");
  Catalogue cat = Catalogue::open(dir / "c.sqlite", 2, 6, true);
  const Protocol1Params pp;
  const SeedResult s = run_seed(6, 0.1, 0, pp, params_to_json(pp));
  REQUIRE(s.certified);
  REQUIRE_FALSE(s.hyperstatic);
  const std::string fz = to_string(EndType::ForceZero), nc = to_string(EndType::NewContact);
  FamilyRecord a =
      line("kA", 0.2, 0.3, 0.80, fz, nc, {"high", 0.3, "kA", -1, true, true});  // only the self link
  a.end_high_record = s.record.dump();
  add_family(cat, a);
  ExploreParams p;
  p.mirror = false;  // the synthetic family has no snapshot to mirror
  p.threads = 1;
  const ExploreProgress r = explore_catalogue(cat, p, [](const ExploreProgress&) {});
  REQUIRE(r.failures.size() == 1);
  CHECK(r.failures.front().family_id == 1);
  CHECK(r.failures.front().side == "high");
  CHECK(r.failures.front().reason.find("the vertex's own expansion") != std::string::npos);
  CHECK(r.vertices_expanded == 0);
}
