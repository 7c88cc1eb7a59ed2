#include "paths.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "family_check.hpp"
#include "family_store.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/output_file.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/network/network_key.hpp"

namespace jamfam {

std::vector<PathSeed> path_seeds(const std::vector<const FamilyRecord*>& fams,
                                 const std::function<double(long)>& packing_gamma, long max_paths) {
  std::vector<const FamilyRecord*> seeded;
  for (const auto* f : fams)
    if (f->origin_family_id == 0 && f->start_packing_id != 0) seeded.push_back(f);
  std::sort(seeded.begin(), seeded.end(), [](const auto* a, const auto* b) { return a->id < b->id; });
  const auto n = static_cast<long>(seeded.size());
  const long m = (max_paths > 0 && max_paths < n) ? max_paths : n;
  std::vector<PathSeed> out;
  for (long i = 0; i < m; ++i) {
    const FamilyRecord& f = *seeded[static_cast<std::size_t>(i * n / m)];
    // The seed's gamma (in [0, 1)) in the family's frame: the integer shift that puts it in
    // the family's range (a hyperstatic seed is at the family's low end, to event_tol).
    const double g = packing_gamma(f.start_packing_id);
    double in = g + std::ceil(f.gamma_min - kFrameSlack - g);
    if (in > f.gamma_max + kFrameSlack) in = f.gamma_min;  // not in its range: start at its low end
    in = std::clamp(in, f.gamma_min, f.gamma_max);
    out.push_back({f.id, in, std::lround(g - in)});
  }
  return out;
}

std::vector<ForwardLink> forward_links(const FamilyRecord& f, const FamilyIndex& index, double tol) {
  std::vector<ForwardLink> out;
  if (!is_graph_vertex(f.end_high, f.detail_high)) return out;
  const double gv = f.gamma_max;
  for (const auto& l : f.links) {
    if (!is_forward_link(l)) continue;
    const FamilyRecord* g = index.find_link(f, l, tol);
    if (!g) continue;
    // The offset that puts the vertex nearest g's low end within g's range (a family passing
    // through the vertex, longer than a period, has several): floor with a margin far above
    // the ~1e-12 by which the two families' ends of one vertex differ.
    constexpr double kMargin = 1e-6;
    const long offset = static_cast<long>(std::floor(gv - g->gamma_min + kMargin));
    if (gv - static_cast<double>(offset) > g->gamma_max + kMargin) continue;
    bool seen = false;  // two links (directions of one key) leading to one family count once
    for (const auto& o : out) seen = seen || (o.to == g && o.offset == offset);
    if (!seen) out.push_back({g, offset});
  }
  return out;
}

namespace {
// How a path ends at a high end that is not a vertex (a rattler-cage end the tracer could not
// make exact and a period end keep their names).
std::string dead_end(const FamilyRecord& f) {
  if (f.end_high == "force-zero") return "unjams";
  if (is_failure_end(f.end_high)) return "failure";
  return f.end_high;
}

// Walks every path from its seed through the families of the index (depth first, links in
// order), appending its steps.
class Walker {
 public:
  Walker(const PathParams& p, const FamilyIndex& index, std::vector<PathStep>& out)
      : p_(p), index_(index), out_(out) {}

  void walk(long path, const FamilyRecord& seed, const PathSeed& s) {
    const double from = s.gamma + static_cast<double>(s.offset);
    path_ = path, leaves_ = 0, end_ = from + p_.span;
    prefix_.clear();
    visit(seed, s.offset, from, curve_phi(seed, s.gamma));
  }

 private:
  // A path's steps are bounded by its span; this guards against a loop of zero-length
  // families (none seen), within the depth the recursion can take.
  static constexpr std::size_t kMaxSteps = 10000;

  void emit(PathStep st) {
    for (auto s : prefix_) s.branch = leaves_, out_.push_back(s);
    st.branch = leaves_++;
    out_.push_back(st);
  }

  void visit(const FamilyRecord& f, long offset, double from, double phi_from) {
    PathStep st;
    st.path = path_, st.step = static_cast<long>(prefix_.size()), st.family_id = f.id, st.offset = offset;
    st.gamma_from = from, st.phi_from = phi_from;
    st.end_detail = f.detail_high;
    const double hi = f.gamma_max + static_cast<double>(offset);
    if (hi >= end_ - kGammaRoundOff) {
      st.gamma_to = end_, st.phi_to = curve_phi(f, std::min(end_ - static_cast<double>(offset), f.gamma_max));
      st.end = "span";
      return emit(st);
    }
    st.gamma_to = hi, st.phi_to = f.points.back().phi;
    if (!is_graph_vertex(f.end_high, f.detail_high)) {
      st.end = dead_end(f);
      return emit(st);
    }
    const auto next = forward_links(f, index_, p_.explore.trace.member_tol);
    if (next.empty()) {
      // A +gamma link that no stored family carries: its trace failed.
      const bool link = std::any_of(f.links.begin(), f.links.end(), is_forward_link);
      st.end = link ? "untraced" : "fold";
      return emit(st);
    }
    if (prefix_.size() >= kMaxSteps) {
      st.end = "step-cap";
      return emit(st);
    }
    st.end = "continues";
    for (const auto& [g, off] : next) {
      if (leaves_ >= p_.max_branches) {
        st.end = "branch-cap";
        return emit(st);
      }
      const long o = offset + off;
      st.vertex_dgamma = std::abs(g->gamma_min + static_cast<double>(o) - hi);
      st.vertex_dphi = std::abs(g->points.front().phi - st.phi_to);
      prefix_.push_back(st);
      const double in = std::clamp(hi - static_cast<double>(o), g->gamma_min, g->gamma_max);
      visit(*g, o, hi, curve_phi(*g, in));
      prefix_.pop_back();
    }
  }

  const PathParams& p_;
  const FamilyIndex& index_;
  std::vector<PathStep>& out_;
  std::vector<PathStep> prefix_;
  long path_ = 0, leaves_ = 0;
  double end_ = 0;
};

}  // namespace

PathResult follow_paths(Catalogue& cat, const PathParams& p,
                        const std::function<void(const ExploreProgress&)>& report) {
  PathResult r;
  r.explore = explore_paths(cat, p, r.seeds, report);
  const std::vector<FamilyRecord> fams = read_families(cat, true);
  FamilyIndex index;
  std::map<long, const FamilyRecord*> by_id;
  for (const auto& f : fams) index.add(f), by_id[f.id] = &f;
  Walker walker(p, index, r.steps);
  for (std::size_t i = 0; i < r.seeds.size(); ++i)
    walker.walk(static_cast<long>(i), *by_id.at(r.seeds[i].family_id), r.seeds[i]);
  for (std::size_t i = 0; i < r.steps.size(); ++i)
    if (i + 1 == r.steps.size() || r.steps[i + 1].step == 0) ++r.ends[r.steps[i].end], ++r.branches;
  std::set<std::pair<long, long>> through;
  for (std::size_t i = 0; i + 1 < r.steps.size(); ++i) {
    const PathStep& s = r.steps[i];
    if (s.end != "continues") continue;
    if (s.vertex_dgamma > PathResult::kPassesThrough) {
      if (through.insert({s.family_id, r.steps[i + 1].family_id}).second)
        r.passes_through.emplace_back(s.family_id, r.steps[i + 1].family_id);
      continue;
    }
    ++r.vertices;
    r.vertices_within_1e12 += s.vertex_dgamma <= 1e-12 && s.vertex_dphi <= 1e-12;
    r.max_vertex_dgamma = std::max(r.max_vertex_dgamma, s.vertex_dgamma);
    r.max_vertex_dphi = std::max(r.max_vertex_dphi, s.vertex_dphi);
  }
  // The sampled check: each family on a path once, at the middle of the first stretch a path
  // runs along it (its frame).
  std::vector<std::pair<const FamilyRecord*, double>> todo;
  std::set<long> seen;
  for (const auto& s : r.steps)
    if (seen.insert(s.family_id).second)
      todo.emplace_back(by_id.at(s.family_id),
                        0.5 * (s.gamma_from + s.gamma_to) - static_cast<double>(s.offset));
  const int dim = cat.dim();
  std::vector<std::pair<bool, double>> res(todo.size(), {false, NAN});
  run_ordered(
      static_cast<long>(todo.size()), p.explore.threads,
      [&](long i) -> std::pair<bool, double> {
        const auto& [f, g] = todo[static_cast<std::size_t>(i)];
        try {
          return dim == 2 ? check_family<2>(*f, g, p.check_tol) : check_family<3>(*f, g, p.check_tol);
        } catch (const InvalidArgument&) {
          return {false, NAN};
        } catch (const NumericError&) {
          return {false, NAN};
        }
      },
      [&](long i, std::pair<bool, double>&& v) { res[static_cast<std::size_t>(i)] = v; });
  for (std::size_t i = 0; i < todo.size(); ++i) {
    ++r.check.checked;
    if (res[i].first)
      ++r.check.passed;
    else
      r.check.failed.push_back(todo[i].first->id);
    if (std::isfinite(res[i].second)) r.check.max_dphi = std::max(r.check.max_dphi, res[i].second);
  }
  return r;
}

void write_paths_tables(const PathResult& r, const nlohmann::json& summary, const std::string& dir,
                        const std::vector<std::string>& inputs) {
  std::filesystem::create_directories(dir);
  OutputSet files(std::vector<std::filesystem::path>(inputs.begin(), inputs.end()));
  auto& o = files.open(std::filesystem::path(dir) / "paths.csv");
  o.precision(17);
  o << "path,branch,step,family_id,offset,gamma_from,phi_from,gamma_to,phi_to,end,vertex_dgamma,vertex_dphi,"
       "end_detail\n";
  for (const auto& s : r.steps) {
    std::string d = s.end_detail;
    std::replace(d.begin(), d.end(), '"', '\'');
    o << s.path << ',' << s.branch << ',' << s.step << ',' << s.family_id << ',' << s.offset << ','
      << s.gamma_from << ',' << s.phi_from << ',' << s.gamma_to << ',' << s.phi_to << ',' << s.end << ','
      << s.vertex_dgamma << ',' << s.vertex_dphi << ",\"" << d << "\"\n";
  }
  files.open(std::filesystem::path(dir) / "summary.json") << summary.dump(2) << '\n';
  files.commit();
}

}  // namespace jamfam
