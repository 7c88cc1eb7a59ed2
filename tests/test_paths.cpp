// `jamfam paths` (issue 16 item 5): shear paths across the plane. Each path is a chain of
// families meeting at vertices, checked against the stored families by brute force (no
// index): every step goes on where a family continues in +gamma and ends only where none
// does; the paths are resumable and do not depend on the thread count.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "enumerate.hpp"
#include "family_store.hpp"
#include "jamfam/storage/catalogue.hpp"
#include "paths.hpp"

using namespace jamfam;
namespace fs = std::filesystem;

namespace {
struct Dir {
  fs::path p = fs::temp_directory_path() / ("jamfam_paths_" + std::to_string(::getpid()));
  Dir() { fs::create_directories(p); }
  ~Dir() { fs::remove_all(p); }
  std::string file(const char* n) const { return (p / n).string(); }
};

// Two families' ends at one vertex are each located to event_tol from their own curve, so
// they differ by up to 2 event_tol in gamma (and |d phi/d gamma| < 1 times that in phi).
const double kVertexTol = 2 * ContinuationParams{}.event_tol;

PathResult run(Catalogue& cat, int threads = 1, long max_paths = 0, double span = PathParams{}.span) {
  PathParams p;
  p.span = span;
  p.explore.threads = threads;
  p.max_paths = max_paths;
  return follow_paths(cat, p, [](const ExploreProgress&) {});
}

// The families whose curve starts at (g, phi) (its low end, some integer shift k, to
// kVertexTol) other than `self`: brute force over every stored family.
std::vector<std::pair<const FamilyRecord*, long>> starting_at(const std::vector<FamilyRecord>& fams, double g,
                                                              double phi, long self) {
  std::vector<std::pair<const FamilyRecord*, long>> out;
  for (const auto& f : fams) {
    if (f.id == self) continue;
    const double k = std::round(g - f.gamma_min);
    if (std::abs(f.gamma_min + k - g) < kVertexTol && std::abs(f.points.front().phi - phi) < kVertexTol)
      out.emplace_back(&f, static_cast<long>(k));
  }
  return out;
}
}  // namespace

TEST_CASE("paths: N = 6 paths are chains of families meeting at vertices, ending only where none goes on",
          "[paths][families]") {
  Dir dir;
  auto cat = Catalogue::open(dir.file("c.sqlite"), 2, 6, true);
  EnumerateParams ep;
  ep.N = 6, ep.seed_hi = 40, ep.gammas = {0.1};
  enumerate(cat, ep, [](const EnumerateProgress&) {});
  const PathResult r = run(cat);
  const auto fams = read_families(cat, true);
  std::map<long, const FamilyRecord*> by_id;
  for (const auto& f : fams) by_id[f.id] = &f;
  // One path per seeded family.
  long seeded = 0;
  for (const auto& f : fams) seeded += f.origin_family_id == 0 && f.start_packing_id != 0;
  REQUIRE(static_cast<long>(r.seeds.size()) == seeded);
  REQUIRE(r.explore.families > 0);  // the paths go beyond the seeded families
  REQUIRE(r.explore.failures.empty());
  // Every branch, step by step.
  std::map<std::pair<long, long>, std::vector<const PathStep*>> branches;
  for (const auto& s : r.steps) branches[{s.path, s.branch}].push_back(&s);
  std::map<std::string, long> ends;
  long vertices = 0;
  for (const auto& [pb, steps] : branches) {
    const PathSeed& seed = r.seeds.at(static_cast<std::size_t>(pb.first));
    REQUIRE(steps.front()->family_id == seed.family_id);
    // The path's frame: the seed at its packing's gamma, in [0, 1) (here 0.1).
    const double start = seed.gamma + static_cast<double>(seed.offset);
    REQUIRE(steps.front()->gamma_from == start);
    REQUIRE(std::abs(start - 0.1) < 1e-12);
    for (std::size_t k = 0; k < steps.size(); ++k) {
      const PathStep& s = *steps[k];
      const FamilyRecord& f = *by_id.at(s.family_id);
      INFO("path " << s.path << " branch " << s.branch << " step " << s.step << " family " << f.id);
      REQUIRE(s.step == static_cast<long>(k));
      REQUIRE(s.gamma_to >= s.gamma_from);
      // The step lies on its family: both ends on its curve (the path's frame minus offset).
      REQUIRE(std::abs(curve_phi(f, s.gamma_from - static_cast<double>(s.offset)) - s.phi_from) < kVertexTol);
      REQUIRE(s.gamma_to <= start + PathParams{}.span + kGammaRoundOff);
      const bool last = k + 1 == steps.size();
      REQUIRE((s.end == "continues") == !last);
      if (!last) {
        // The next family starts at this one's high end (brute force) and is one of them.
        const PathStep& n = *steps[k + 1];
        REQUIRE(n.gamma_from == s.gamma_to);
        REQUIRE(s.gamma_to == f.gamma_max + static_cast<double>(s.offset));
        const auto at = starting_at(fams, f.gamma_max, f.points.back().phi, f.id);
        bool found = false;
        for (const auto& [g, shift] : at)
          found = found || (g->id == n.family_id && shift + s.offset == n.offset);
        REQUIRE(found);
        REQUIRE(s.vertex_dgamma < kVertexTol);
        REQUIRE(s.vertex_dphi < kVertexTol);
        ++vertices;
        continue;
      }
      ++ends[s.end];
      if (s.end == "span") {
        REQUIRE(s.gamma_to == start + PathParams{}.span);
      } else if (s.end == "unjams") {
        REQUIRE(f.end_high == "force-zero");
      } else if (s.end == "fold") {
        // A vertex where no family goes on in +gamma: no stored family starts there (brute
        // force) ...
        REQUIRE(is_graph_vertex(f.end_high, f.detail_high));
        REQUIRE(starting_at(fams, f.gamma_max, f.points.back().phi, f.id).empty());
        // ... and the vertex expanded directly (every isostatic sub-network, to all orders)
        // has no continuation in +gamma.
        const double gv = nlohmann::json::parse(f.end_high_record)["gamma"];
        for (const auto& [c, key] : vertex_continuations<2>(f.end_high_record, ExploreParams{}))
          REQUIRE(c.gamma < gv);
      } else {
        FAIL("unexpected path end " << s.end);
      }
    }
  }
  INFO("ends " << ends.size() << " kinds; unjams " << ends["unjams"] << ", span " << ends["span"] << ", fold "
               << ends["fold"]);
  // At N = 6 the components are small (docs/graph.md): every path unjams or folds within the
  // period (span ends are tested below, with a shorter span).
  REQUIRE(ends["unjams"] > 0);
  REQUIRE(r.passes_through.empty());  // (none at N = 6; two at N = 32, results/graph/paths)
  REQUIRE(r.vertices == vertices);
  // The sampled check: every family on a path re-derives on its curve.
  std::set<long> on_paths;
  for (const auto& s : r.steps) on_paths.insert(s.family_id);
  REQUIRE(r.check.checked == static_cast<long>(on_paths.size()));
  REQUIRE(r.check.failed.empty());
  REQUIRE(r.check.passed == r.check.checked);
  // Resumable: a rerun traces nothing and walks the same paths; two threads walk them too.
  for (int threads : {1, 2}) {
    const PathResult again = run(cat, threads);
    REQUIRE(again.explore.families == 0);
    REQUIRE(again.steps.size() == r.steps.size());
    for (std::size_t i = 0; i < r.steps.size(); ++i) {
      REQUIRE(again.steps[i].family_id == r.steps[i].family_id);
      REQUIRE(again.steps[i].gamma_to == r.steps[i].gamma_to);
      REQUIRE(again.steps[i].end == r.steps[i].end);
    }
  }
}

TEST_CASE("paths: max_paths takes every k-th seeded family; a short span ends paths there; 2 threads agree",
          "[paths][families]") {
  Dir dir;
  auto a = Catalogue::open(dir.file("a.sqlite"), 2, 6, true);
  auto b = Catalogue::open(dir.file("b.sqlite"), 2, 6, true);
  EnumerateParams ep;
  ep.N = 6, ep.seed_hi = 30, ep.gammas = {0.0, 0.3};
  enumerate(a, ep, [](const EnumerateProgress&) {});
  enumerate(b, ep, [](const EnumerateProgress&) {});
  constexpr double kSpan = 0.05;
  const PathResult ra = run(a, 1, 5, kSpan), rb = run(b, 2, 5, kSpan);
  REQUIRE(ra.seeds.size() == 5);
  long at_span = 0;
  for (std::size_t i = 0; i < ra.steps.size(); ++i) {
    const auto& s = ra.steps[i];
    const auto& sd = ra.seeds[static_cast<std::size_t>(s.path)];
    const double start = sd.gamma + static_cast<double>(sd.offset);
    REQUIRE(s.gamma_to <= start + kSpan + kGammaRoundOff);
    const bool last =
        i + 1 == ra.steps.size() || ra.steps[i + 1].step == 0 || ra.steps[i + 1].branch != s.branch;
    if (!last || s.end != "span") continue;
    ++at_span;
    REQUIRE(s.gamma_to == start + kSpan);
  }
  REQUIRE(at_span > 0);
  for (std::size_t i = 1; i < ra.seeds.size(); ++i)
    REQUIRE(ra.seeds[i].family_id > ra.seeds[i - 1].family_id);
  REQUIRE(ra.explore.families == rb.explore.families);
  REQUIRE(ra.steps.size() == rb.steps.size());
  for (std::size_t i = 0; i < ra.steps.size(); ++i) {
    REQUIRE(ra.steps[i].family_id == rb.steps[i].family_id);
    REQUIRE(ra.steps[i].gamma_to == rb.steps[i].gamma_to);
  }
  // Fewer paths than seeded families: the seeds are spread over the ids, not the first five.
  long seeded = 0;
  for (const auto& f : read_families(a, false)) seeded += f.origin_family_id == 0 && f.start_packing_id != 0;
  REQUIRE(seeded > 5);
  REQUIRE(ra.seeds.back().family_id > 5);
}
