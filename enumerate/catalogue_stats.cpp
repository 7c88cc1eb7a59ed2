#include "catalogue_stats.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "jamfam/base/errors.hpp"
#include "jamfam/base/output_file.hpp"
#include "jamfam/network/network.hpp"
#include "jamfam/storage/sql.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/statistics/stats.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

namespace {
// A table of the set (the output policy: all renamed together at the end), 17 digits.
std::ostream& open_csv(OutputSet& files, const std::filesystem::path& p, const std::string& header) {
  std::ostream& f = files.open(p);
  f.precision(17);
  f << header << '\n';
  return f;
}
bool mirror_partners(double a, double b) { return gammas_mirror(a, b); }
}  // namespace

nlohmann::json write_stats(const Catalogue& cat, const std::string& dir, const StatsOptions& opt) {
  const ReadSnapshot view(cat);  // packings and hits as of one moment, whoever writes meanwhile
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  const fs::path d(dir);
  const auto gammas = cat.gammas();
  const auto packings = cat.packings();
  const auto hits = cat.hits();
  const auto failures = cat.failures();
  std::map<double, std::vector<const PackingRow*>> by_gamma;
  for (const auto& p : packings) by_gamma[p.gamma].push_back(&p);

  OutputSet files({cat.path()});  // a table linked to the catalogue is refused
  nlohmann::json summary;
  summary["N"] = cat.N();
  summary["catalogue"] = utf8_text(cat.path());

  // Per gamma: saturation, coverage.
  auto& sat = open_csv(files, d / "saturation.csv", "gamma,seeds_tried,distinct");
  auto& comp = open_csv(files, d / "completeness.csv",
                        "gamma,seeds,certified,failed,distinct,f1,f2,chao1,good_turing_coverage,"
                        "distinct_isostatic,distinct_hyperstatic,certified_hyperstatic");
  auto& hitf = open_csv(files, d / "hits.csv",
                        "gamma,packing_id,key_digest,phi,hits,first_seed,sxy_over_p,tau_over_p,flagged,"
                        "hyperstatic,n_self_stresses");
  auto& pts = open_csv(files, d / "points.csv", "gamma,phi,hits,sxy_over_p,tau_over_p,hyperstatic");
  nlohmann::json per_gamma = nlohmann::json::array();
  double phi_lo = 1.0, phi_hi = 0.0;
  for (const auto& p : packings) phi_lo = std::min(phi_lo, p.phi), phi_hi = std::max(phi_hi, p.phi);
  for (double g : gammas) {
    std::map<std::uint64_t, long> seed_to_packing;
    for (const auto& h : hits)
      if (h.gamma == g) seed_to_packing[h.seed] = h.packing_id;
    long nfail = 0;
    for (const auto& f : failures)
      if (f.gamma == g) seed_to_packing[f.seed] = -1, ++nfail;
    std::vector<long> order;
    for (const auto& [s, pid] : seed_to_packing) order.push_back(pid);
    const auto curve = saturation_curve(order);
    // The curve is a staircase: its steps and its end describe it exactly.
    for (std::size_t k = 0; k < curve.size(); ++k)
      if (k == 0 || k + 1 == curve.size() || curve[k] != curve[k - 1])
        sat << g << ',' << k + 1 << ',' << curve[k] << '\n';
    std::vector<long> counts;
    long distinct_hyper = 0, certified_hyper = 0;
    for (const auto* p : by_gamma[g]) {
      counts.push_back(p->hits);
      if (p->hyperstatic) ++distinct_hyper, certified_hyper += p->hits;
      hitf << g << ',' << p->number << ',' << key_digest(p->network_key) << ',' << p->phi << ',' << p->hits
           << ',' << p->first_seed << ',' << p->sxy_over_p << ',' << p->tau_over_p << ','
           << (p->flagged ? 1 : 0) << ',' << (p->hyperstatic ? 1 : 0) << ',' << p->n_self_stresses << '\n';
      pts << g << ',' << p->phi << ',' << p->hits << ',' << p->sxy_over_p << ',' << p->tau_over_p << ','
          << (p->hyperstatic ? 1 : 0) << '\n';
    }
    // Chao1 and coverage count isostatic and hyperstatic packings together: both are what
    // protocol 1 lands on, and a seed's outcome is one of them.
    const Coverage cv = coverage(counts);
    comp << g << ',' << seed_to_packing.size() << ',' << cv.seeds << ',' << nfail << ',' << cv.distinct << ','
         << cv.f1 << ',' << cv.f2 << ',' << cv.chao1 << ',' << cv.good_turing << ','
         << cv.distinct - distinct_hyper << ',' << distinct_hyper << ',' << certified_hyper << '\n';
    per_gamma.push_back({{"gamma", g},
                         {"seeds", seed_to_packing.size()},
                         {"failed", nfail},
                         {"distinct", cv.distinct},
                         {"distinct_hyperstatic", distinct_hyper},
                         {"certified_hyperstatic", certified_hyper},
                         {"chao1", cv.chao1},
                         {"coverage", cv.good_turing}});
  }
  summary["per_gamma"] = per_gamma;
  // The landscape walk's closures (`jamfam walk`, table walks): the packings it holds at each
  // gamma walked beside what the seeds found there. Its packings have no hits: none of the
  // basin statistics above counts them.
  nlohmann::json walks = nlohmann::json::array();
  if (cat.has_walk_tables()) {
    SqlStatement q(cat.sql(),
                   "SELECT w.gamma, w.closed, w.packings, w.vertices, w.edges, w.failures, w.seconds, "
                   "(SELECT COUNT(*) FROM walk_packings p WHERE p.gamma = w.gamma) FROM walks w ORDER BY w.gamma");
    while (q.step()) {
      const double g = q.d(0);
      std::vector<long> counts;
      const auto it = by_gamma.find(g);
      if (it != by_gamma.end())
        for (const auto* p : it->second) counts.push_back(p->hits);
      const Coverage cv = coverage(counts);
      walks.push_back({{"gamma", g},
                       {"closed", q.i(1) != 0},
                       {"packings", q.i(2)},
                       {"walk_only", q.i(7)},
                       {"seeded_distinct", cv.distinct},
                       {"seeded_chao1", cv.chao1},
                       {"vertices", q.i(3)},
                       {"edges", q.i(4)},
                       {"failures", q.i(5)},
                       {"seconds", q.d(6)}});
    }
  }
  summary["walk"] = walks;

  // P(phi_J) (hit-weighted) and the density of distinct packings per (phi, gamma) bin.
  long total_distinct = static_cast<long>(packings.size());
  const int G = std::max<int>(1, static_cast<int>(gammas.size()));
  int nb = opt.phi_bins > 0 ? opt.phi_bins : std::clamp(static_cast<int>(total_distinct / (5L * G)), 2, 40);
  if (packings.empty()) phi_lo = phi_hi = 0.5;  // every seed failed: empty histograms, not an error
  if (!(phi_hi > phi_lo)) phi_lo -= 1e-3, phi_hi += 1e-3;
  const double lo = phi_lo, hi = phi_hi + 1e-12 * (phi_hi - phi_lo + 1.0);
  auto& ph = open_csv(files, d / "phi_hist.csv", "gamma,phi_lo,phi_hi,seeds,distinct");
  std::vector<std::vector<double>> table;
  for (double g : gammas) {
    std::vector<double> phis_hits, phis_distinct;
    for (const auto* p : by_gamma[g]) {
      phis_distinct.push_back(p->phi);
      for (long k = 0; k < p->hits; ++k) phis_hits.push_back(p->phi);
    }
    const auto hh = histogram(phis_hits, lo, hi, nb), hd = histogram(phis_distinct, lo, hi, nb);
    for (int b = 0; b < nb; ++b)
      ph << g << ',' << lo + (hi - lo) * b / nb << ',' << lo + (hi - lo) * (b + 1) / nb << ',' << hh[b] << ','
         << hd[b] << '\n';
    table.emplace_back(hd.begin(), hd.end());
  }
  // Is the density of distinct packings over phi the same at every gamma?
  auto& gi = open_csv(files, d / "gamma_independence.csv", "test,gamma,statistic,dof,p_value,note");
  // Pool sparse phi bins so every expected count is >= 5 on average (chi-square validity).
  const auto pooled = merge_sparse_columns(table, 5.0 * static_cast<double>(table.size()));
  const int nb_used = pooled.empty() ? 0 : static_cast<int>(pooled.front().size());
  const Chi2 chi = chi2_homogeneity(pooled);
  gi << "chi2_homogeneity,all," << chi.stat << ',' << chi.dof << ',' << chi.p
     << ",distinct packings per phi bin across gamma values (" << nb << " bins pooled to " << nb_used
     << " with >= 5 expected per cell on average)\n";
  nlohmann::json ks_rows = nlohmann::json::array();
  for (double g : gammas) {
    std::vector<double> a, rest;
    for (const auto& p : packings) (p.gamma == g ? a : rest).push_back(p.phi);
    const KS ks = ks_two_sample(a, rest);
    gi << "ks_vs_rest," << g << ',' << ks.d << ",," << ks.p
       << ",phi_J of distinct packings at gamma vs all other gammas\n";
    ks_rows.push_back({{"gamma", g}, {"D", ks.d}, {"p", ks.p}});
  }
  summary["gamma_independence"] = {
      {"chi2", chi.stat}, {"dof", chi.dof}, {"p", chi.p}, {"phi_bins", nb_used}, {"ks_vs_rest", ks_rows}};

  // Mirror check: packings at gamma and at its partner -gamma (mod 1) must correspond.
  auto& mir = open_csv(files, d / "mirror.csv",
                       "gamma,gamma_partner,distinct,distinct_partner,matched,only_here,max_abs_dphi");
  auto& mun = open_csv(files, d / "mirror_unmatched.csv", "gamma,gamma_partner,packing_id,phi,hits");
  nlohmann::json mrows = nlohmann::json::array();
  double worst = 0.0;
  long unmatched = 0;
  for (double g : gammas) {
    const auto partner =
        std::find_if(gammas.begin(), gammas.end(), [&](double h) { return mirror_partners(g, h); });
    if (partner == gammas.end()) continue;
    std::map<std::string, std::vector<double>> there;  // key -> phis at the partner
    for (const auto* p : by_gamma[*partner]) there[p->network_key].push_back(p->phi);
    long matched = 0, only = 0;
    double maxd = 0.0;
    for (const auto* p : by_gamma[g]) {
      const std::string mk = mirrored_key(stored_record(*p, cat.path()), *partner);
      bool ok = false;
      auto it = there.find(mk);
      if (it != there.end())
        for (double phi2 : it->second)
          if (std::abs(phi2 - p->phi) <= opt.mirror_tol)
            ok = true, maxd = std::max(maxd, std::abs(phi2 - p->phi));
      if (ok) {
        ++matched;
      } else {
        ++only;
        mun << g << ',' << *partner << ',' << p->number << ',' << p->phi << ',' << p->hits << '\n';
      }
    }
    mir << g << ',' << *partner << ',' << by_gamma[g].size() << ',' << by_gamma[*partner].size() << ','
        << matched << ',' << only << ',' << maxd << '\n';
    worst = std::max(worst, maxd);
    unmatched += only;
    mrows.push_back({{"gamma", g},
                     {"partner", *partner},
                     {"matched", matched},
                     {"only_here", only},
                     {"max_abs_dphi", maxd}});
  }
  summary["mirror"] = {{"pairs", mrows}, {"max_abs_dphi", worst}, {"unmatched", unmatched}};
  files.open(d / "summary.json") << summary.dump(2) << '\n';
  files.commit();
  return summary;
}

}  // namespace jamfam
