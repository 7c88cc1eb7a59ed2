#include "theory_tables.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "ensemble_schema.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/statistics/stats.hpp"
#include "jamfam/statistics/survival.hpp"

namespace fs = std::filesystem;

#include "jamfam/base/output_file.hpp"

namespace jamfam {

namespace {

struct P1Row {
  double gamma, phi_j;
  bool certified;
};
struct P2Row {
  std::uint64_t seed;
  double phi, gamma_end, l2_sum, l2na_sum, l1_sum, slope;
  long shear_steps, l1_steps;
  std::string status;
};
struct Run {
  int N = 0;
  int dim = 0;  // from the provenance line (files before 3D support: 2)
  std::vector<P1Row> p1;
  std::vector<P2Row> p2, p3;  // p3: protocol 3 (pure shear), the same columns
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> f;
  std::stringstream ss(s);
  std::string x;
  while (std::getline(ss, x, ',')) f.push_back(x);
  if (!s.empty() && s.back() == ',') f.push_back("");
  return f;
}
double dnum(const std::string& s, const std::string& where) {
  if (s == "nan") return NAN;
  std::size_t used = 0;
  double v = NAN;
  try {
    v = std::stod(s, &used);
  } catch (...) {
    used = 0;
  }
  if (used != s.size()) throw FormatError(where + ": '" + bounded_message(s, 80) + "' is not a number");
  // The ensemble writes "nan" for what a failed seed lacks; inf is never written.
  if (std::isinf(v)) throw FormatError(where + ": '" + s + "' is not a finite number");
  return v;
}

// An ensemble CSV (ensemble_schema.hpp): its columns as its header line names them, and its
// rows (after the provenance line and the header), each with one field per column; N and dim
// from the provenance.
struct CsvTable {
  CsvColumns cols;
  std::vector<std::vector<std::string>> rows;
};
CsvTable read_csv(const fs::path& path, int& N, int& dim) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot read '" + path.string() + "'");
  std::string line;
  std::getline(in, line);
  const std::string tag = "# jamfam.ensemble/1 ";
  if (line.compare(0, tag.size(), tag) != 0)
    throw FormatError("'" + path.string() + "' is not an ensemble file (first line)");
  nlohmann::json prov;
  int n = 0;
  try {
    prov = nlohmann::json::parse(line.substr(tag.size()));
    n = prov.at("N").get<int>();
  } catch (const nlohmann::json::exception& e) {
    throw FormatError("'" + path.string() + "': the provenance line is not valid (" +
                      bounded_message(e.what(), 200) + ")");
  }
  if (N != 0 && N != n) throw FormatError("'" + path.string() + "': N differs from its sibling file");
  N = n;
  const int d = prov.value("dim", 2);
  if (dim != 0 && dim != d) throw FormatError("'" + path.string() + "': dim differs from its sibling file");
  dim = d;
  std::getline(in, line);  // header
  CsvTable t{CsvColumns(path.string(), split(line)), {}};
  while (std::getline(in, line)) {
    auto f = split(line);
    if (f.size() != t.cols.size())
      throw FormatError("'" + path.string() + "': row with " + std::to_string(f.size()) +
                        " fields, expected " + std::to_string(t.cols.size()));
    t.rows.push_back(std::move(f));
  }
  return t;
}

Run read_run(const std::string& dir) {
  Run r;
  const fs::path d(dir), f1 = d / "p1.csv", f2 = d / "p2.csv", f3 = d / "p3.csv";
  if (!fs::exists(f1) && !fs::exists(f2) && !fs::exists(f3))
    throw InvalidArgument("run directory '" + dir + "' has none of p1.csv, p2.csv, p3.csv");
  // Each column by its name in the schema (checked at compile time), found in the file's header.
  if (fs::exists(f1)) {
    const auto t = read_csv(f1, r.N, r.dim);
    auto at = [&](std::size_t k) { return t.cols.index(kP1Columns[k]); };
    const std::size_t gamma = at(column_of(kP1Columns, "gamma")), phi_j = at(column_of(kP1Columns, "phi_j")),
                      status = at(column_of(kP1Columns, "status"));
    for (std::size_t k = 0; k < t.rows.size(); ++k) {
      const auto& f = t.rows[k];
      // A status ensemble does not write, or a certified row without its onset, is not a row
      // to skip or to count as a failure: the table is not an ensemble's.
      const std::string where = "'" + f1.string() + "' data row " + std::to_string(k + 1);
      if (f[status] != "certified" && f[status] != "failed")
        throw FormatError(where + ": status must be certified or failed, got '" + f[status] + "'");
      const double phi = dnum(f[phi_j], "p1.csv phi_j");
      if (f[status] == "certified" && !std::isfinite(phi))
        throw FormatError(where + ": a certified row with phi_j = " + f[phi_j]);
      r.p1.push_back({dnum(f[gamma], "p1.csv gamma"), phi, f[status] == "certified"});
    }
  }
  for (const auto& [file, rows] : {std::pair{f2, &r.p2}, std::pair{f3, &r.p3}})
    if (fs::exists(file)) {
      const auto t = read_csv(file, r.N, r.dim);
      auto at = [&](std::size_t k) { return t.cols.index(kP2Columns[k]); };
      const std::size_t seed = at(column_of(kP2Columns, "seed")), phi = at(column_of(kP2Columns, "phi")),
                        status = at(column_of(kP2Columns, "status")),
                        gamma_end = at(column_of(kP2Columns, "gamma_end")),
                        shear_steps = at(column_of(kP2Columns, "shear_steps")),
                        l2_sum = at(column_of(kP2Columns, "l2_sum")),
                        l2na_sum = at(column_of(kP2Columns, "l2na_sum")),
                        l1_steps = at(column_of(kP2Columns, "l1_steps")),
                        l1_sum = at(column_of(kP2Columns, "l1_sum")),
                        slope = at(column_of(kP2Columns, "slope"));
      static const std::set<std::string> kStatuses = [] {
        std::set<std::string> s;
        for (auto st :
             {Protocol2Status::Jammed, Protocol2Status::JammedByCompression, Protocol2Status::Censored,
              Protocol2Status::CensoredSelfImage, Protocol2Status::Failed})
          s.insert(to_string(st));
        return s;
      }();
      for (std::size_t k = 0; k < t.rows.size(); ++k)
        if (!kStatuses.count(t.rows[k][status]))
          throw FormatError("'" + file.string() + "' data row " + std::to_string(k + 1) + ": status '" +
                            t.rows[k][status] + "' is not one an ensemble writes");
      for (const auto& f : t.rows)
        rows->push_back({std::stoull(f[seed]), dnum(f[phi], "phi"), dnum(f[gamma_end], "gamma_end"),
                         dnum(f[l2_sum], "l2_sum"), dnum(f[l2na_sum], "l2na_sum"), dnum(f[l1_sum], "l1_sum"),
                         dnum(f[slope], "slope"), std::stol(f[shear_steps]), std::stol(f[l1_steps]),
                         f[status]});
    }
  return r;
}

std::string g(double v) {
  if (!std::isfinite(v)) return "nan";
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}
nlohmann::json jnum(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// A table of the theory's output set (the output policy: all renamed together at the end).
class Table {
 public:
  Table(OutputSet& files, const fs::path& path, const std::string& header)
      : out_(files.open(path)), path_(path) {
    out_ << header << '\n';
  }
  Table& row(const std::vector<double>& v) {
    for (std::size_t k = 0; k < v.size(); ++k) out_ << (k ? "," : "") << g(v[k]);
    out_ << '\n';
    if (!out_) throw IoError("write failed on '" + path_.string() + "'");
    return *this;
  }

 private:
  std::ostream& out_;
  fs::path path_;
};

// Per (N, phi) protocol-2 results.
struct ShearPoint {
  int N = 0;
  double phi = NAN;
  long seeds = 0, sheared = 0, events = 0, uncertified_events = 0, censored = 0, failed = 0;
  long negative_slope = 0, certified_events = 0, self_image = 0;
  double naive_mean = NAN;  // mean strain of the runs that jammed (censored ones left out)
  double m1 = NAN, sigma_m1 = NAN;
  ExpFit fit;
  double l1 = NAN, sigma_l1 = NAN, l2 = NAN, sigma_l2 = NAN, alpha = NAN, sigma_alpha = NAN, l2na = NAN;
  Hazard h1;
  std::vector<KmPoint> km;
  bool usable = false;  // enters the fits
};

}  // namespace

nlohmann::json write_theory_tables(const std::vector<std::string>& run_dirs, const std::string& outdir,
                                   const TheoryParams& p) {
  p.validate();
  std::map<int, Run> runs;
  for (const auto& d : run_dirs) {
    Run r = read_run(d);
    // Disks and spheres obey different statistics: one table set is one dimension.
    if (!runs.empty() && runs.begin()->second.dim != r.dim)
      throw InvalidArgument("run directory '" + d + "' holds dim = " + std::to_string(r.dim) +
                            " ensembles, the others dim = " + std::to_string(runs.begin()->second.dim));
    if (runs.count(r.N))
      throw InvalidArgument("two run directories hold N = " + std::to_string(r.N) + " ('" + d + "')");
    runs[r.N] = std::move(r);
  }
  std::error_code ec;
  fs::create_directories(outdir, ec);
  if (!fs::is_directory(outdir)) throw IoError("cannot create '" + outdir + "'");
  const fs::path out(outdir);
  std::vector<fs::path> inputs;  // the run tables: a table of outdir linked to one is refused
  for (const auto& d : run_dirs)
    for (const char* f : {"p1.csv", "p2.csv", "p3.csv"}) inputs.push_back(fs::path(d) / f);
  OutputSet files(std::move(inputs));
  nlohmann::json summary;
  summary["dim"] = runs.empty() ? 2 : runs.begin()->second.dim;
  summary["params"] = params_to_json(p);  // every field (c1_phis included)

  // ---- protocol 1: P1, its width and peak, C1(phi, gamma) ----
  Table t_p1(files, out / "p1_summary.csv", "N,gamma,runs,certified,mean,sigma_mean,sd,sigma_sd");
  Table t_hist(files, out / "p1_hist.csv", "N,phi,density,count");
  Table t_c1(files, out / "c1.csv", "N,gamma,phi,c1,sigma");
  std::map<int, std::vector<double>> phij0;  // gamma = 0 onsets per N
  std::map<int, MeanSd> ms0;
  for (const auto& [N, r] : runs) {
    std::map<double, std::vector<double>> by_gamma;
    std::map<double, long> cert;
    long without_phi = 0;  // failed seeds ("nan"): left out of P1, and counted in the summary
    for (const auto& q : r.p1)
      if (std::isfinite(q.phi_j))
        by_gamma[q.gamma].push_back(q.phi_j), cert[q.gamma] += q.certified;
      else
        ++without_phi;
    summary["p1_rows_without_phi"][std::to_string(N)] = without_phi;
    std::set<double> c1_phis(p.c1_phis.begin(), p.c1_phis.end());
    for (const auto& q : r.p2) c1_phis.insert(q.phi);
    for (auto& [gam, v] : by_gamma) {
      std::sort(v.begin(), v.end());
      const auto m = mean_sd(v);
      t_p1.row({double(N), gam, double(v.size()), double(cert[gam]), m.mean, m.sigma_mean, m.sd, m.sigma_sd});
      for (double phi : c1_phis) {
        const double c = double(std::upper_bound(v.begin(), v.end(), phi) - v.begin()) / v.size();
        t_c1.row({double(N), gam, phi, c, std::sqrt(c * (1 - c) / v.size())});
      }
      if (gam == 0.0) {
        phij0[N] = v;
        ms0[N] = m;
        const double lo = std::floor(v.front() / p.hist_bin) * p.hist_bin;
        const int nb = static_cast<int>(std::ceil((v.back() - lo) / p.hist_bin)) + 1;
        const auto h = histogram(v, lo, lo + nb * p.hist_bin, nb);
        for (int b = 0; b < nb; ++b)
          t_hist.row({double(N), lo + (b + 0.5) * p.hist_bin, h[b] / (v.size() * p.hist_bin), double(h[b])});
      }
    }
  }

  // ---- protocol 2 (and 3) per (N, phi) ----
  auto analyse = [&](int N, const std::vector<P2Row>& all) {
    std::vector<ShearPoint> out;
    std::map<double, std::vector<const P2Row*>> by_phi;
    for (const auto& q : all) by_phi[q.phi].push_back(&q);
    for (const auto& [phi, rows] : by_phi) {
      ShearPoint s;
      s.N = N, s.phi = phi;
      CensoredSample cs;
      std::vector<double> l1s, l2s, jammed_strains;
      double l1_sum = 0, l2_sum = 0, l2na_sum = 0;
      long l1_n = 0, l2_n = 0;
      for (const P2Row* q : rows) {
        const bool jam_failed = q->status == "failed" && std::isfinite(q->gamma_end);
        if (q->status == "failed" && !jam_failed) {
          ++s.failed;
          continue;
        }
        ++s.seeds;
        if (q->l1_steps > 0) l1s.push_back(q->l1_sum / q->l1_steps), l1_sum += q->l1_sum, l1_n += q->l1_steps;
        if (q->status == "jammed-by-compression") continue;
        ++s.sheared;
        if (q->shear_steps > 0)
          l2s.push_back(q->l2_sum / q->shear_steps), l2_sum += q->l2_sum, l2_n += q->shear_steps,
              l2na_sum += q->l2na_sum;
        const bool event = q->status == "jammed" || jam_failed;
        cs.t.push_back(q->gamma_end);
        cs.event.push_back(event);
        if (event) jammed_strains.push_back(q->gamma_end);
        s.events += event;
        s.uncertified_events += jam_failed;
        s.censored += !event;
        s.self_image += q->status == "not-jammed-before-self-image";
        if (q->status == "jammed") ++s.certified_events, s.negative_slope += q->slope < 0;
      }
      if (s.seeds > 0) {
        s.m1 = double(s.sheared) / s.seeds;  // every seed unjammed at phi is sheared
        s.sigma_m1 = std::sqrt(s.m1 * (1 - s.m1) / s.seeds);
      }
      s.fit = fit_exponential_censored(cs);
      s.km = kaplan_meier(cs);
      s.naive_mean = mean_sd(jammed_strains).mean;
      auto mean_err = [](const std::vector<double>& v) { return mean_sd(v).sigma_mean; };
      if (l1_n > 0) s.l1 = l1_sum / l1_n, s.sigma_l1 = mean_err(l1s);
      if (l2_n > 0) s.l2 = l2_sum / l2_n, s.sigma_l2 = mean_err(l2s), s.l2na = l2na_sum / l2_n;
      s.alpha = s.l1 / s.l2;
      s.sigma_alpha = s.alpha * std::hypot(s.sigma_l1 / s.l1, s.sigma_l2 / s.l2);
      if (phij0.count(N)) s.h1 = hazard(phij0[N], phi, p.hazard_width);
      s.usable = s.sheared >= p.min_sheared && s.events >= p.min_events && s.fit.ok && s.h1.ok &&
                 std::isfinite(s.l1) && std::isfinite(s.l2);
      out.push_back(std::move(s));
    }
    return out;
  };
  std::vector<ShearPoint> pts, pure;
  for (const auto& [N, r] : runs) {
    for (auto& s : analyse(N, r.p2)) pts.push_back(std::move(s));
    for (auto& s : analyse(N, r.p3)) pure.push_back(std::move(s));
  }
  // Appendix C: pure against simple shear at the same (N, phi). The paper left unjammed
  // (censored) pure-shear runs out of the mean ("naive"); the censored MLE keeps them.
  Table t_pure(files, out / "pure_shear.csv",
               "N,phi,sheared,events,censored,self_image,rate,sigma_rate,gamma_j,sigma_gamma_j,naive_mean,"
               "simple_gamma_j,simple_sigma_gamma_j,simple_naive_mean");
  for (const auto& s : pure) {
    double sg = NAN, ss = NAN, sn = NAN;
    for (const auto& q : pts)
      if (q.N == s.N && q.phi == s.phi) sg = q.fit.mean, ss = q.fit.sigma_mean, sn = q.naive_mean;
    t_pure.row({double(s.N), s.phi, double(s.sheared), double(s.events), double(s.censored),
                double(s.self_image), s.fit.rate, s.fit.sigma_rate, s.fit.mean, s.fit.sigma_mean,
                s.naive_mean, sg, ss, sn});
  }

  // ---- fits across (N, phi) ----
  // Fig. 3b: one constant per N under each assumption, in log space (weights from the rates' errors).
  std::map<int, nlohmann::json> per_n;
  std::map<int, double> cA, cB;
  for (const auto& [N, r] : runs) {
    std::vector<double> la, lb, w;
    for (const auto& s : pts)
      if (s.N == N && s.usable) {
        la.push_back(std::log(s.h1.h / s.fit.rate));
        lb.push_back(std::log(s.h1.h * s.l2 / s.fit.rate));
        w.push_back(1.0 / (std::pow(s.h1.sigma / s.h1.h, 2) + std::pow(s.fit.sigma_rate / s.fit.rate, 2)));
      }
    if (la.empty()) continue;
    auto wfit = [&](const std::vector<double>& y, double& c, double& rms, double& chi2dof) {
      double sw = 0, sy = 0;
      for (std::size_t k = 0; k < y.size(); ++k) sw += w[k], sy += w[k] * y[k];
      c = sy / sw;
      double ss = 0, chi = 0;
      for (std::size_t k = 0; k < y.size(); ++k)
        ss += (y[k] - c) * (y[k] - c), chi += w[k] * (y[k] - c) * (y[k] - c);
      rms = std::sqrt(ss / y.size());
      chi2dof = y.size() > 1 ? chi / (y.size() - 1) : NAN;
    };
    double a, ra, xa, b, rb, xb;
    wfit(la, a, ra, xa);
    wfit(lb, b, rb, xb);
    cA[N] = std::exp(a), cB[N] = std::exp(b);
    per_n[N]["fig3b"] = {
        {"points", la.size()},
        {"S2_propto_S1", {{"constant", cA[N]}, {"log_rms", ra}, {"chi2_per_dof", jnum(xa)}}},
        {"S2_propto_S1_l1", {{"constant", cB[N]}, {"log_rms", rb}, {"chi2_per_dof", jnum(xb)}}}};
  }
  // Fig. 4a: gamma_j = C / (h1 l1). One C for all N (the strict test across N), and one
  // per N (the phi dependence at each N, as the paper compares); beta from the free power
  // of l1, over all (N, phi) and per N.
  struct Fit4a {
    double C = NAN, rms = NAN;
    LineFit beta;
    std::size_t points = 0;
  };
  auto fit4a = [&](int only_N) {
    std::vector<double> lx, ly, lsig, lc;
    for (const auto& s : pts)
      if (s.usable && (only_N == 0 || s.N == only_N)) {
        lx.push_back(std::log(s.l1));
        ly.push_back(std::log(s.fit.mean * s.h1.h));
        lsig.push_back(std::hypot(s.fit.sigma_mean / s.fit.mean, s.h1.sigma / s.h1.h));
        lc.push_back(std::log(s.fit.mean * s.h1.h * s.l1));
      }
    Fit4a f;
    f.points = lc.size();
    if (lc.empty()) return f;
    double sw = 0, sy = 0;
    for (std::size_t k = 0; k < lc.size(); ++k)
      sw += 1 / (lsig[k] * lsig[k]), sy += lc[k] / (lsig[k] * lsig[k]);
    f.C = std::exp(sy / sw);
    double ss = 0;
    for (double v : lc) ss += (v - std::log(f.C)) * (v - std::log(f.C));
    f.rms = std::sqrt(ss / lc.size());
    if (lc.size() >= 3) f.beta = fit_line(lx, ly, lsig);
    return f;
  };
  const Fit4a all4 = fit4a(0);
  const double C = all4.C;
  std::map<int, double> C_N;
  for (const auto& [N, r] : runs) {
    const Fit4a f = fit4a(N);
    C_N[N] = f.C;
    if (f.points > 0)
      per_n[N]["fig4a"] = {{"C", jnum(f.C)},
                           {"log_rms", jnum(f.rms)},
                           {"points", f.points},
                           {"beta", jnum(1.0 - f.beta.slope)},
                           {"sigma_beta", jnum(f.beta.sigma_slope)}};
  }
  summary["fig4a"] = {{"C", jnum(C)},
                      {"log_rms", jnum(all4.rms)},
                      {"points", all4.points},
                      {"beta", jnum(1.0 - all4.beta.slope)},
                      {"sigma_beta", jnum(all4.beta.sigma_slope)},
                      {"beta_chi2_per_dof", jnum(all4.beta.chi2_per_dof)}};

  // ---- tables of the protocol-2 points, KM curves, C2 ----
  Table t_sh(files, out / "shear.csv",
             "N,phi,seeds,m1,sigma_m1,sheared,events,uncertified_events,censored,failed,rate,sigma_rate,"
             "gamma_j,sigma_gamma_j,gof_chi2,gof_dof,gof_p,l1,sigma_l1,l2,sigma_l2,alpha,sigma_alpha,h1,"
             "sigma_h1,negative_slope_fraction,gamma_j_pred,usable,l2_nonaffine,gamma_j_pred_global");
  Table t_km(files, out / "km.csv", "N,phi,gamma,m2_over_m1,sigma,at_risk");
  Table t_c2(files, out / "c2.csv", "N,phi,gamma,c2");
  for (const auto& s : pts) {
    const double pred = C_N[s.N] / (s.h1.h * s.l1);  // the per-N constant
    t_sh.row({double(s.N),
              s.phi,
              double(s.seeds),
              s.m1,
              s.sigma_m1,
              double(s.sheared),
              double(s.events),
              double(s.uncertified_events),
              double(s.censored),
              double(s.failed),
              s.fit.rate,
              s.fit.sigma_rate,
              s.fit.mean,
              s.fit.sigma_mean,
              s.fit.chi2,
              double(s.fit.dof),
              s.fit.p,
              s.l1,
              s.sigma_l1,
              s.l2,
              s.sigma_l2,
              s.alpha,
              s.sigma_alpha,
              s.h1.h,
              s.h1.sigma,
              s.certified_events ? double(s.negative_slope) / s.certified_events : NAN,
              pred,
              double(s.usable),
              s.l2na,
              C / (s.h1.h * s.l1)});
    t_km.row({double(s.N), s.phi, 0.0, 1.0, 0.0, double(s.sheared)});
    for (const auto& k : s.km) t_km.row({double(s.N), s.phi, k.t, k.survival, k.sigma, double(k.at_risk)});
    // C2 on a strain grid: 1 - (M1/M0) S(gamma), S the KM step function.
    double gmax = 0;
    for (const auto& k : s.km) gmax = std::max(gmax, k.t);
    std::size_t j = 0;
    double surv = 1.0;
    for (int k = 0; k <= 100; ++k) {
      const double gam = gmax * k / 100.0;
      while (j < s.km.size() && s.km[j].t <= gam) surv = s.km[j++].survival;
      t_c2.row({double(s.N), s.phi, gam, 1.0 - s.m1 * surv});
    }
  }

  // ---- Fig. 4b: P1 predicted from protocol 2 ----
  Table t_pred(files, out / "p1_prediction.csv",
               "N,phi,h1_pred,m1_pred,p1_pred,p1_measured,sigma_p1_measured");
  for (const auto& [N, r] : runs) {
    std::vector<const ShearPoint*> v;
    for (const auto& s : pts)
      if (s.N == N && s.fit.ok && std::isfinite(s.l1)) v.push_back(&s);
    const double CN = C_N[N];
    if (v.empty() || !std::isfinite(CN) || !phij0.count(N)) continue;
    double lnm = std::log(v.front()->m1), h_prev = NAN, phi_prev = NAN;
    const auto& pj = phij0[N];
    for (const auto* s : v) {
      const double h = CN / (s->fit.mean * s->l1);
      if (std::isfinite(h_prev)) lnm -= 0.5 * (h + h_prev) * (s->phi - phi_prev);
      h_prev = h, phi_prev = s->phi;
      long in = 0;
      for (double x : pj) in += std::abs(x - s->phi) < 0.5 * p.hazard_width;
      const double dens = double(in) / (pj.size() * p.hazard_width);
      t_pred.row({double(N), s->phi, h, std::exp(lnm), h * std::exp(lnm), dens,
                  std::sqrt(double(in)) / (pj.size() * p.hazard_width)});
    }
  }

  // ---- width and peak against N; alpha per N; the shear-jamming window ----
  std::vector<double> ln_n, ln_w, sig_w;
  for (const auto& [N, m] : ms0)
    if (m.n >= 10)
      ln_n.push_back(std::log(double(N))), ln_w.push_back(std::log(m.sd)), sig_w.push_back(m.sigma_sd / m.sd);
  const auto wfit = fit_line(ln_n, ln_w, sig_w);
  const double lambda = -wfit.slope;
  std::vector<double> xp, yp, sp;
  for (const auto& [N, m] : ms0)
    if (m.n >= 10)
      xp.push_back(std::pow(double(N), -lambda)), yp.push_back(m.mean), sp.push_back(m.sigma_mean);
  const auto pfit = fit_line(xp, yp, sp);
  summary["p1"] = {{"lambda", jnum(lambda)},
                   {"sigma_lambda", jnum(wfit.sigma_slope)},
                   {"width_chi2_per_dof", jnum(wfit.chi2_per_dof)},
                   {"phi_peak_infinite_N", jnum(pfit.intercept)},
                   {"sigma_phi_peak_infinite_N", jnum(pfit.sigma_intercept)}};
  for (const auto& [N, m] : ms0) {
    auto& j = per_n[N];
    j["p1"] = {{"runs", m.n},
               {"mean", m.mean},
               {"sigma_mean", m.sigma_mean},
               {"sd", m.sd},
               {"sigma_sd", m.sigma_sd}};
  }
  for (const auto& [N, r] : runs) {
    auto& j = per_n[N];
    double sw = 0, sa = 0;
    double phi_half = NAN, prev_phi = NAN, prev_g = NAN;
    long ev = 0, neg = 0, cert = 0, sheared = 0, censored = 0;
    for (const auto& s : pts) {
      if (s.N != N) continue;
      ev += s.events, neg += s.negative_slope, cert += s.certified_events, sheared += s.sheared,
          censored += s.censored;
      if (s.usable && std::isfinite(s.sigma_alpha) && s.sigma_alpha > 0)
        sw += 1 / (s.sigma_alpha * s.sigma_alpha), sa += s.alpha / (s.sigma_alpha * s.sigma_alpha);
      // phi where the mean strain to jam falls through 0.5 (log-linear interpolation).
      if (s.fit.ok && std::isnan(phi_half)) {
        if (std::isfinite(prev_g) && prev_g > 0.5 && s.fit.mean <= 0.5)
          phi_half = prev_phi + (s.phi - prev_phi) * std::log(prev_g / 0.5) / std::log(prev_g / s.fit.mean);
        prev_phi = s.phi, prev_g = s.fit.mean;
      }
    }
    j["alpha"] =
        sw > 0 ? nlohmann::json{{"mean", sa / sw}, {"sigma", 1 / std::sqrt(sw)}} : nlohmann::json(nullptr);
    j["protocol2"] = {{"sheared", sheared},
                      {"events", ev},
                      {"censored", censored},
                      {"certified_events", cert},
                      {"negative_slope_fraction", cert ? double(neg) / cert : NAN},
                      {"phi_mean_strain_0.5", jnum(phi_half)}};
    if (ms0.count(N) && std::isfinite(phi_half)) j["shear_window"] = ms0[N].mean - phi_half;
  }
  for (auto& [N, j] : per_n) summary["per_N"][std::to_string(N)] = j;
  files.open(out / "summary.json") << summary.dump(2) << '\n';
  files.commit();
  return summary;
}

}  // namespace jamfam
