#include "family_tables.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "family_store.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/output_file.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/packing.hpp"
#include "trace.hpp"

namespace jamfam {

namespace {
// A table of the set (the output policy: all renamed together at the end), 17 digits.
std::ostream& csv(OutputSet& files, const std::filesystem::path& p, const std::string& header) {
  std::ostream& f = files.open(p);
  f.precision(17);
  f << header << '\n';
  return f;
}
double frac(double g) { return g - std::floor(g); }

// The family graph: vertices are new-contact ends and exact rattler-cage ends, merged where families meet (an
// end whose link resolves to a family with an end at the same gamma modulo 1 and phi is one vertex with that
// end); edges are the families. Writes vertices.csv, edges.csv, components.csv.
nlohmann::json graph_tables(const std::vector<FamilyRecord>& fams, const FamilyIndex& index, double tol,
                            OutputSet& files, const std::filesystem::path& d) {
  const std::size_t n = fams.size();
  std::map<long, std::size_t> pos;
  for (std::size_t k = 0; k < n; ++k) pos[fams[k].id] = k;
  // Ends 2k (low) and 2k + 1 (high); union-find over them.
  std::vector<std::size_t> parent(2 * n);
  for (std::size_t e = 0; e < parent.size(); ++e) parent[e] = e;
  auto root = [&](std::size_t e) {
    while (parent[e] != e) e = parent[e] = parent[parent[e]];
    return e;
  };
  auto end_gamma = [&](std::size_t e) { return e % 2 ? fams[e / 2].gamma_max : fams[e / 2].gamma_min; };
  auto end_phi = [&](std::size_t e) {
    const auto& f = fams[e / 2];
    return e % 2 ? f.points.back().phi : f.points.front().phi;
  };
  auto is_vertex = [&](std::size_t e) {
    const auto& f = fams[e / 2];
    return e % 2 ? is_graph_vertex(f.end_high, f.detail_high) : is_graph_vertex(f.end_low, f.detail_low);
  };
  std::vector<std::set<std::size_t>> adj(n);  // families meeting at a vertex
  std::vector<long> unresolved(2 * n, 0);
  for (std::size_t k = 0; k < n; ++k)
    for (const auto& l : fams[k].links) {
      if (l.is_self || !l.continues) continue;
      const std::size_t e = 2 * k + (l.side == "high" ? 1 : 0);
      const auto* g = index.find_link(fams[k], l, tol);
      if (!g) {
        ++unresolved[e];
        continue;
      }
      const std::size_t m = pos.at(g->id);
      adj[k].insert(m), adj[m].insert(k);
      for (std::size_t eg : {2 * m, 2 * m + 1}) {
        double dg = std::abs(frac(end_gamma(eg)) - frac(end_gamma(e)));
        dg = std::min(dg, 1.0 - dg);
        if (dg < 1e-9 && std::abs(end_phi(eg) - end_phi(e)) < 1e-9) parent[root(eg)] = root(e);
      }
    }
  // Vertices in order of their first end.
  std::map<std::size_t, long> vid;
  std::map<long, std::set<long>> incident;
  std::map<long, long> vunres;
  for (std::size_t e = 0; e < 2 * n; ++e) {
    if (!is_vertex(e)) continue;
    const auto r = root(e);
    if (!vid.count(r)) vid[r] = static_cast<long>(vid.size());
    incident[vid[r]].insert(fams[e / 2].id);
    vunres[vid[r]] += unresolved[e];
  }
  auto& vt = csv(files, d / "vertices.csv", "vertex_id,gamma,phi,degree,families,unresolved_links");
  std::map<long, long> degree_hist;
  for (const auto& [r, v] : vid) {
    std::string ids;
    for (long id : incident[v]) ids += (ids.empty() ? "" : " ") + std::to_string(id);
    const long deg = static_cast<long>(incident[v].size());
    ++degree_hist[deg];
    vt << v << ',' << frac(end_gamma(r)) << ',' << end_phi(r) << ',' << deg << ',' << ids << ',' << vunres[v]
       << '\n';
  }
  // Components of the families under "meet at a vertex".
  std::vector<long> comp(n, -1);
  std::vector<std::vector<std::size_t>> comps;
  for (std::size_t k = 0; k < n; ++k) {
    if (comp[k] >= 0) continue;
    comps.emplace_back();
    std::vector<std::size_t> todo{k};
    comp[k] = static_cast<long>(comps.size() - 1);
    while (!todo.empty()) {
      const auto v = todo.back();
      todo.pop_back();
      comps.back().push_back(v);
      for (auto w : adj[v])
        if (comp[w] < 0) comp[w] = comp[k], todo.push_back(w);
    }
  }
  auto& et = csv(files, d / "edges.csv",
                 "family_id,origin_family_id,vertex_low,vertex_high,end_low,end_high,component");
  for (std::size_t k = 0; k < n; ++k) {
    auto v = [&](std::size_t e) { return is_vertex(e) ? vid.at(root(e)) : -1L; };
    et << fams[k].id << ',' << fams[k].origin_family_id << ',' << v(2 * k) << ',' << v(2 * k + 1) << ','
       << fams[k].end_low << ',' << fams[k].end_high << ',' << comp[k] << '\n';
  }
  auto& ct = csv(files, d / "components.csv", "component,families,seeded,from_vertices,first_family_id");
  long largest = 0, unres_total = 0, rattler_ends = 0;
  for (std::size_t c = 0; c < comps.size(); ++c) {
    long seeded = 0;
    for (auto k : comps[c]) seeded += fams[k].origin_family_id == 0;
    const long size = static_cast<long>(comps[c].size());
    largest = std::max(largest, size);
    ct << c << ',' << size << ',' << seeded << ',' << size - seeded << ',' << fams[comps[c].front()].id
       << '\n';
  }
  for (long u : unresolved) unres_total += u;
  long rattler_vertices = 0;
  for (const auto& f : fams)
    for (const auto& [end, detail] :
         {std::pair{f.end_low, f.detail_low}, std::pair{f.end_high, f.detail_high}})
      if (end == to_string(EndType::RattlerCage))
        ++(is_graph_vertex(end, detail) ? rattler_vertices : rattler_ends);
  nlohmann::json deg = nlohmann::json::object();
  for (const auto& [k, c] : degree_hist) deg[std::to_string(k)] = c;
  // Closed: every link at a vertex leads to a stored family. Rattler-cage ends are vertices
  // once the tracer made them exact (the rattler joins the backbone); those it could not
  // (or traced by an older jamfam) are not followed and are counted apart.
  return {{"vertices", vid.size()},
          {"edges", n},
          {"components", comps.size()},
          {"largest_component", largest},
          {"degree_distribution", deg},
          {"unresolved_links", unres_total},
          {"closed_under_new_contact_vertices", unres_total == 0},
          {"rattler_cage_vertices", rattler_vertices},
          {"rattler_cage_ends_not_followed", rattler_ends}};
}
}  // namespace

nlohmann::json write_family_tables(const Catalogue& cat, const std::string& dir) {
  const ReadSnapshot view(cat);   // families and packings as of one moment
  OutputSet files({cat.path()});  // a table linked to the catalogue is refused
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  const fs::path d(dir);
  auto fams = read_families(cat, true);
  std::erase_if(fams,
                [](const FamilyRecord& f) { return f.end_low == "trace-error" || f.points.size() < 2; });
  nlohmann::json sum;
  sum["families"] = fams.size();
  long explored = 0, mirrored = 0;
  for (const auto& f : fams) {
    mirrored += f.origin_family_id != 0 && f.origin_side == "mirror";
    explored += f.origin_family_id != 0 && f.origin_side != "mirror";
  }
  // seeded: traced from a catalogued packing; from_vertices: reached by `jamfam explore` from
  // a vertex; from_mirror: traced by explore as the mirror image of a stored family.
  sum["origin"] = {{"seeded", static_cast<long>(fams.size()) - explored - mirrored},
                   {"from_vertices", explored},
                   {"from_mirror", mirrored}};
  std::map<std::string, long> ends;
  auto& ft =
      csv(files, d / "families.csv",
          "family_id,network_key,gamma_min,gamma_max,phi_min,phi_max,end_low,end_high,A,gamma0,phi0,fit_rms,"
          "fit_max_residual,sigma_A,sigma_gamma0,sigma_phi0,n_points,members,key_digest,origin_family_id,"
          "origin_side");
  auto& pt =
      csv(files, d / "points.csv", "family_id,gamma,phi,dphi_dgamma,sxy_over_p,tau_over_p,min_force,min_gap");
  auto& lk = csv(files, d / "links.csv",
                 "family_id,side,gamma,direction,is_self,key_digest,linked_family_id,continues");
  FamilyIndex index;
  for (const auto& f : fams) index.add(f);
  // Links are resolved with the same membership rule as packings: the linked network's key
  // at the end's gamma, and phi there (the end is on both families).
  const double kLinkPhiTol = TraceParams{}.member_tol;
  double worst_fit = 0.0;
  long fitted = 0, links_other = 0, links_unresolved = 0;
  for (const auto& f : fams) {
    ++ends[f.end_low], ++ends[f.end_high];
    auto opt = [](double v) {  // full precision; empty when undefined
      if (!std::isfinite(v)) return std::string();
      std::ostringstream os;
      os.precision(17);
      os << v;
      return os.str();
    };
    ft << f.id << ",\"" << f.network_key << "\"," << f.gamma_min << ',' << f.gamma_max << ',' << f.phi_min
       << ',' << f.phi_max << ',' << f.end_low << ',' << f.end_high << ',' << opt(f.A) << ',' << opt(f.gamma0)
       << ',' << opt(f.phi0) << ',' << opt(f.fit_rms) << ',' << opt(f.fit_max_residual) << ','
       << opt(f.sigma_A) << ',' << opt(f.sigma_gamma0) << ',' << opt(f.sigma_phi0) << ',' << f.points.size()
       << ',' << f.members.size() << ',' << key_digest(f.network_key) << ',' << f.origin_family_id << ','
       << f.origin_side << '\n';
    if (f.fit_ok) ++fitted, worst_fit = std::max(worst_fit, f.fit_max_residual);
    for (const auto& q : f.points)
      pt << f.id << ',' << q.gamma << ',' << q.phi << ',' << q.dphi_dgamma << ',' << q.sxy_over_p << ','
         << q.tau_over_p << ',' << q.min_force << ',' << q.min_gap << '\n';
    for (const auto& l : f.links) {
      long other = -1;
      if (const auto* g = index.find_link(f, l, kLinkPhiTol)) other = g->id;
      if (!l.is_self && l.continues) ++links_other, links_unresolved += other < 0;
      lk << f.id << ',' << l.side << ',' << l.gamma << ',' << l.direction << ',' << (l.is_self ? 1 : 0) << ','
         << key_digest(l.network_key) << ',' << other << ',' << (l.continues ? 1 : 0) << '\n';
    }
  }
  sum["end_types"] = ends;
  // Links to networks other than the family itself, and how many of them lead to no traced
  // family (the edges of the family graph not yet followed).
  sum["links"] = {{"to_other_networks", links_other}, {"unresolved", links_unresolved}};
  long failed = 0;
  for (const auto& f : fams) failed += is_failure_end(f.end_low) || is_failure_end(f.end_high);
  sum["families_with_a_failure_end"] = failed;
  sum["fitted"] = fitted;
  sum["worst_fit_residual"] = worst_fit;

  // The paper's N = 6 family: phi = 0.776 (gamma - 0.35)^2 + 0.665. The traced family closest
  // to it by the rms distance between the curves over the family's own points (gammas in the
  // canonical frame, so a family is compared once, not once per period image), reported only
  // if that distance is below kPaperRms: the paper quotes its coefficients to 3 digits (a curve
  // error ~1e-3); distinct N = 6 families near gamma = 0.35 differ by >= 1e-2 in phi.
  constexpr double kPaperRms = 2e-3;
  if (cat.N() == 6 && cat.dim() == 2) {
    double best = INFINITY;
    const FamilyRecord* bf = nullptr;
    for (const auto& f : fams) {
      double s2 = 0.0;
      for (const auto& q : f.points) {
        const double g = q.gamma;
        s2 += std::pow(q.phi - (0.776 * (g - 0.35) * (g - 0.35) + 0.665), 2);
      }
      const double rms = std::sqrt(s2 / f.points.size());
      if (f.gamma_max - f.gamma_min > 0.05 && rms < best) best = rms, bf = &f;
    }
    sum["paper_family_present"] = bf && best <= kPaperRms;
    if (bf && best <= kPaperRms)
      sum["paper_family"] = {{"family_id", bf->id},
                             {"rms_distance_to_paper_curve", best},
                             {"A", bf->A},
                             {"gamma0", bf->gamma0},
                             {"phi0", bf->phi0},
                             {"sigma_A", bf->sigma_A},
                             {"sigma_gamma0", bf->sigma_gamma0},
                             {"sigma_phi0", bf->sigma_phi0},
                             {"fit_max_residual", bf->fit_max_residual},
                             {"gamma_min", bf->gamma_min},
                             {"gamma_max", bf->gamma_max},
                             {"paper", {{"A", 0.776}, {"gamma0", 0.35}, {"phi0", 0.665}}}};
  }

  // Protocol-2 panel: at fixed phi, straining from gamma = 0 upward, the first family met
  // with a negative slope (phi_J(gamma) decreasing through phi).
  double plo = INFINITY, phi_hi = -INFINITY;
  for (const auto& f : fams) plo = std::min(plo, f.phi_min), phi_hi = std::max(phi_hi, f.phi_max);
  auto& p2 = csv(files, d / "protocol2.csv", "phi,gamma_first,family_id");
  const int nphi = 60;
  for (int k = 0; k <= nphi && plo < phi_hi; ++k) {
    const double phi = plo + (phi_hi - plo) * k / nphi;
    double gbest = INFINITY;
    long fbest = -1;
    for (const auto& f : fams)
      for (std::size_t i = 0; i + 1 < f.points.size(); ++i) {
        const auto &a = f.points[i], &b = f.points[i + 1];
        if (!((a.phi - phi) * (b.phi - phi) <= 0) || !(b.phi < a.phi)) continue;
        const double g = a.gamma + (phi - a.phi) * (b.gamma - a.gamma) / (b.phi - a.phi);
        const double gm = frac(g);
        if (gm < gbest) gbest = gm, fbest = f.id;
      }
    if (fbest >= 0) p2 << phi << ',' << gbest << ',' << fbest << '\n';
  }

  // Coverage: the fraction of gamma in [0, 1) where some family passes through each phi bin.
  auto& cv = csv(files, d / "coverage.csv", "phi_lo,phi_hi,gamma_fraction_covered,families");
  const int nb = 20, ng = 2000;
  for (int b = 0; b < nb && plo < phi_hi; ++b) {
    const double lo = plo + (phi_hi - plo) * b / nb, hi = plo + (phi_hi - plo) * (b + 1) / nb;
    std::vector<char> hit(ng, 0);
    long nf = 0;
    for (const auto& f : fams) {
      bool any = false;
      for (std::size_t i = 0; i + 1 < f.points.size(); ++i) {
        const auto &a = f.points[i], &c = f.points[i + 1];
        if (std::max(a.phi, c.phi) < lo || std::min(a.phi, c.phi) >= hi) continue;
        any = true;
        for (double g = a.gamma; g <= c.gamma; g += 0.5 / ng) hit[static_cast<int>(frac(g) * ng) % ng] = 1;
      }
      nf += any;
    }
    cv << lo << ',' << hi << ',' << static_cast<double>(std::count(hit.begin(), hit.end(), 1)) / ng << ','
       << nf << '\n';
  }

  // Mirror partners (x -> -x, gamma -> -gamma), found by trace (trace.cpp, resolve_mirrors):
  // the family through the mirror image of each family's probe point. Counts modulo the
  // mirror: a symmetric family is its own partner, a pair counts once, an unmatched family
  // (its partner not traced) once.
  const auto rows = cat.packings();
  std::map<long, const PackingRow*> pk;
  for (const auto& r : rows) pk[r.id] = &r;
  auto& mf = csv(files, d / "mirror.csv", "family_id,probe_gamma,probe_phi,mirror_family_id");
  long matched = 0, symmetric = 0, classes = 0;
  std::set<long> ids;
  for (const auto& f : fams) ids.insert(f.id);
  for (const auto& f : fams) {
    const bool has = f.mirror_family_id != 0 && ids.count(f.mirror_family_id);
    matched += has, symmetric += has && f.mirror_family_id == f.id;
    classes += !has || f.mirror_family_id >= f.id;
    mf << f.id << ',' << f.probe_gamma << ',' << f.probe_phi << ',' << (has ? f.mirror_family_id : -1)
       << '\n';
  }
  sum["mirror"] = {{"families", fams.size()},
                   {"matched", matched},
                   {"symmetric", symmetric},
                   {"families_modulo_mirror", classes}};

  sum["graph"] = graph_tables(fams, index, kLinkPhiTol, files, d);

  // Pictures: the start packings of the four longest families.
  std::vector<const FamilyRecord*> longest;
  for (const auto& f : fams) longest.push_back(&f);
  std::sort(longest.begin(), longest.end(),
            [](auto* a, auto* b) { return a->gamma_max - a->gamma_min > b->gamma_max - b->gamma_min; });
  std::ostream& pics = files.open(d / "pictures.jsonl");
  for (std::size_t k = 0; k < std::min<std::size_t>(4, longest.size()); ++k) {
    auto it = pk.find(longest[k]->start_packing_id);
    if (it == pk.end()) continue;
    auto j = stored_record(*it->second, cat.path());
    j["family_id"] = longest[k]->id;
    pics << j.dump() << '\n';
  }
  files.open(d / "summary.json") << sum.dump(2) << '\n';
  files.commit();
  return sum;
}

}  // namespace jamfam
