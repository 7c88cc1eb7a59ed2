// The only translation unit that includes Ipopt.
#include "jamfam/solvers/onset_ipopt.hpp"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <tuple>

#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/solvers/settle.hpp"

namespace jamfam {

std::string to_string(IpoptOnsetStatus s) {
  switch (s) {
    case IpoptOnsetStatus::Certified:
      return "certified";
    case IpoptOnsetStatus::IpoptFailed:
      return "ipopt-failed";
    case IpoptOnsetStatus::RoundsExhausted:
      return "rounds-exhausted";
    case IpoptOnsetStatus::MissedPairs:
      return "missed-pairs";
    case IpoptOnsetStatus::NotCertified:
      return "not-certified";
  }
  return "?";
}

namespace {

template <int D>
struct Cand {
  int i, j;
  IVec<D> n;
  double s;  // shat_ij
};

using Ipopt::Index;
using Ipopt::Number;

// max a subject to g_c = |x_j - x_i + h n|^2 - (a s_c)^2 >= 0; variables (x_0..x_{N-1}, a).
template <int D>
class PackingNlp : public Ipopt::TNLP {
 public:
  PackingNlp(const Cell<D>& cell, std::vector<Vec<D>> x0, double a0, const std::vector<Cand<D>>& c,
             double box, double a_cap)
      : cell_(cell),
        N_(static_cast<int>(x0.size())),
        x(std::move(x0)),
        a(a0),
        box_(box),
        a_cap_(a_cap),
        cands_(c) {
    centre_ = x;
    for (const auto& q : cands_) shift_.push_back(cell_.lattice(q.n));
    // Hessian structure: every position coordinate's diagonal, a's, and one cross block per
    // distinct particle pair (lower triangle: row > col).
    for (int k = 0; k < D * N_ + 1; ++k) hrow_.push_back(k), hcol_.push_back(k);
    for (const auto& q : cands_) {
      if (q.i == q.j) continue;
      const int lo = std::min(q.i, q.j), hi = std::max(q.i, q.j);
      if (cross_.count({lo, hi})) continue;
      cross_[{lo, hi}] = static_cast<int>(hrow_.size());
      for (int d = 0; d < D; ++d) hrow_.push_back(hi * D + d), hcol_.push_back(lo * D + d);
    }
  }
  std::vector<double> lambda;
  bool solved = false;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h, IndexStyleEnum& style) override {
    n = D * N_ + 1;
    m = static_cast<Index>(cands_.size());
    nnz_jac = 0;
    for (const auto& q : cands_) nnz_jac += (q.i == q.j ? 1 : 2 * D + 1);
    nnz_h = static_cast<Index>(hrow_.size());
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    // Each disk in a box of half-width box_ around its start: only candidate pairs can meet.
    for (int k = 0; k < N_; ++k)
      for (int d = 0; d < D; ++d) xl[k * D + d] = centre_[k][d] - box_, xu[k * D + d] = centre_[k][d] + box_;
    for (int d = 0; d < D; ++d) xl[d] = xu[d] = x[0][d];  // disk 0 pinned: no translation mode
    xl[n - 1] = 0.0, xu[n - 1] = a_cap_;
    for (Index c = 0; c < m; ++c) gl[c] = 0.0, gu[c] = 2e19;
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* v, bool init_z, Number*, Number*, Index, bool init_l,
                          Number*) override {
    if (!init_x || init_z || init_l) return false;
    for (int k = 0; k < N_; ++k)
      for (int d = 0; d < D; ++d) v[k * D + d] = x[k][d];
    v[n - 1] = a;
    return true;
  }
  bool eval_f(Index n, const Number* v, bool, Number& f) override {
    f = -v[n - 1];
    return true;
  }
  bool eval_grad_f(Index n, const Number*, bool, Number* g) override {
    std::fill(g, g + n, 0.0);
    g[n - 1] = -1.0;
    return true;
  }
  Vec<D> sep(const Number* v, std::size_t c) const {
    const auto& q = cands_[c];
    Vec<D> d = shift_[c];
    for (int k = 0; k < D; ++k) d[k] += v[q.j * D + k] - v[q.i * D + k];
    return d;
  }
  bool eval_g(Index n, const Number* v, bool, Index m, Number* g) override {
    const double av = v[n - 1];
    for (Index c = 0; c < m; ++c) g[c] = sep(v, c).squaredNorm() - av * av * cands_[c].s * cands_[c].s;
    return true;
  }
  bool eval_jac_g(Index n, const Number* v, bool, Index m, Index, Index* row, Index* col,
                  Number* val) override {
    Index e = 0;
    for (Index c = 0; c < m; ++c) {
      const auto& q = cands_[c];
      const Vec<D> d = v ? sep(v, c) : Vec<D>::Zero();
      if (q.i != q.j)
        for (int k = 0; k < D; ++k) {
          if (val) {
            val[e] = -2 * d[k], val[e + 1] = 2 * d[k];
          } else {
            row[e] = row[e + 1] = c, col[e] = q.i * D + k, col[e + 1] = q.j * D + k;
          }
          e += 2;
        }
      if (val)
        val[e] = -2 * v[n - 1] * q.s * q.s;
      else
        row[e] = c, col[e] = n - 1;
      ++e;
    }
    return true;
  }
  bool eval_h(Index n, const Number*, bool, Number, Index m, const Number* lam, bool, Index, Index* row,
              Index* col, Number* val) override {
    if (!val) {
      std::copy(hrow_.begin(), hrow_.end(), row);
      std::copy(hcol_.begin(), hcol_.end(), col);
      return true;
    }
    std::fill(val, val + hrow_.size(), 0.0);  // the objective -a is linear
    for (Index c = 0; c < m; ++c) {
      const auto& q = cands_[c];
      val[n - 1] += -2 * lam[c] * q.s * q.s;
      if (q.i == q.j) continue;
      const int e = cross_.at({std::min(q.i, q.j), std::max(q.i, q.j)});
      for (int k = 0; k < D; ++k) {
        val[q.i * D + k] += 2 * lam[c];
        val[q.j * D + k] += 2 * lam[c];
        val[e + k] += -2 * lam[c];
      }
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* v, const Number*, const Number*, Index m,
                         const Number*, const Number* lam, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    for (int k = 0; k < N_; ++k)
      for (int d = 0; d < D; ++d) x[k][d] = v[k * D + d];
    a = v[n - 1];
    lambda.assign(lam, lam + m);
    solved = true;
  }

  // True if the optimum touches a box wall or the cap on a (then re-centre and solve again).
  bool on_bounds() const {
    for (int k = 1; k < N_; ++k)
      for (int d = 0; d < D; ++d)
        if (std::abs(x[k][d] - centre_[k][d]) > box_ * (1 - 1e-6)) return true;
    return a > a_cap_ * (1 - 1e-9);
  }

  Cell<D> cell_;
  int N_;
  std::vector<Vec<D>> x;
  double a;

 private:
  double box_, a_cap_;
  std::vector<Vec<D>> centre_;
  std::vector<Cand<D>> cands_;
  std::vector<Vec<D>> shift_;
  std::vector<Index> hrow_, hcol_;
  std::map<std::pair<int, int>, int> cross_;
};

// Pairs (every image) with |r| < factor a_cut shat_ij + extra.
template <int D>
std::vector<Cand<D>> candidates(const Configuration<D>& c, double a_cut, double factor, double extra) {
  const Cell<D> cell = c.cell();
  auto rc = [&](int i, int j) { return factor * a_cut * pair_shat(c.shat, i, j) + extra; };
  const double rmax = rc(0, 0) + rc(c.N() - 1, c.N() - 1);  // bounds every rc (bins may be larger)
  const auto pairs = image_pairs<D>(cell, c.x, rc, rmax);
  std::vector<Cand<D>> out;
  out.reserve(pairs.size());
  for (const auto& p : pairs) out.push_back({p.i, p.j, p.n, pair_shat(c.shat, p.i, p.j)});
  return out;
}

template <int D>
using Key = std::tuple<int, int, IVec<D>>;
template <int D>
Key<D> key(int i, int j, IVec<D> n) {
  if (i > j) {
    std::swap(i, j);
    for (auto& v : n) v = -v;
  }
  return {i, j, n};
}

// The largest a at which no candidate overlaps (0.999 of it: strictly feasible).
template <int D>
double feasible_a(const Configuration<D>& c, const std::vector<Cand<D>>& cs) {
  const Cell<D> cell = c.cell();
  double a = INFINITY;
  for (const auto& q : cs) a = std::min(a, (c.x[q.j] - c.x[q.i] + cell.lattice(q.n)).norm() / q.s);
  return 0.999 * a;
}

}  // namespace

template <int D>
IpoptOnsetResult<D> ipopt_onset(const Configuration<D>& start, const IpoptOnsetParams& p,
                                const NewtonParams& np, const CertParams& cp) {
  p.validate();
  np.validate();
  cp.validate();
  IpoptOnsetResult<D> res;
  Configuration<D> cfg = start;
  // a is capped at phi_target; disks move at most `box` per round, so every pair that can
  // meet within a round (|r| < a_cap shat_ij + 2 sqrt(D) box) is a candidate.
  const double a_cap = scale_for_phi(D, cfg.shat, p.phi_target, cfg.L);
  const double box = p.box * a_cap;
  const double reach = 2.0 * std::sqrt(static_cast<double>(D)) * box;

  // Debian's Ipopt 3.11 solves with sequential MUMPS, whose Fortran state is global: two
  // solves at once crash (measured: segfault with 2 threads). Serialise them.
  static std::mutex ipopt_mutex;
  std::lock_guard<std::mutex> lock(ipopt_mutex);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  auto* o = Ipopt::GetRawPtr(app->Options());
  o->SetStringValue("sb", "yes");  // no banner
  o->SetIntegerValue("print_level", p.verbose ? 5 : 0);
  o->SetNumericValue("tol", p.tol);
  o->SetIntegerValue("max_iter", p.max_iterations);
  o->SetStringValue("hessian_approximation", "exact");
  o->SetStringValue("mu_strategy", "adaptive");
  o->SetStringValue("fixed_variable_treatment", "make_parameter");
  o->SetNumericValue("bound_relax_factor", 0.0);  // no overlap allowed, not even 1e-8
  o->SetNumericValue("mu_init", p.mu_init);
  o->SetNumericValue("bound_push", p.bound_push);
  o->SetNumericValue("slack_bound_push", p.bound_push);
  if (app->Initialize() != Ipopt::Solve_Succeeded)
    throw NumericError("ipopt_onset: Ipopt failed to initialise");

  Ipopt::SmartPtr<PackingNlp<D>> nlp;
  std::vector<Cand<D>> cs;
  for (res.rounds = 1;; ++res.rounds) {
    cs = candidates(cfg, a_cap, 1.0, reach);
    res.candidates = static_cast<int>(cs.size());
    cfg.a = std::min(feasible_a(cfg, cs), a_cap * (1 - 1e-6));
    if (!(cfg.a > 0)) {
      res.reason = "no feasible start (two disks coincide)";
      return res;
    }
    nlp = new PackingNlp<D>(cfg.cell(), cfg.x, cfg.a, cs, box, a_cap);
    const auto st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(Ipopt::GetRawPtr(nlp)));
    if (Ipopt::IsValid(app->Statistics())) res.ipopt_iterations += app->Statistics()->IterationCount();
    res.ipopt_status = std::to_string(static_cast<int>(st));
    if (!(st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level) || !nlp->solved) {
      res.reason = "Ipopt returned status " + res.ipopt_status;
      return res;
    }
    cfg.x = nlp->x;
    cfg.a = nlp->a;
    if (!nlp->on_bounds()) break;  // an interior optimum of the boxes: a local max of the full problem
    if (res.rounds >= p.max_rounds) {
      res.status = IpoptOnsetStatus::RoundsExhausted;
      res.reason =
          "the optimum still moves after " + std::to_string(p.max_rounds) + " rounds (box or phi cap active)";
      return res;
    }
  }
  // Guard: no pair outside the candidates may overlap (true by construction of the boxes).
  {
    std::map<Key<D>, int> in;
    for (const auto& q : cs) in[key<D>(q.i, q.j, q.n)] = 1;
    for (const auto& q : candidates(cfg, cfg.a, 1.0 - 1e-12, 0.0))
      if (!in.count(key<D>(q.i, q.j, q.n))) {
        res.status = IpoptOnsetStatus::MissedPairs;
        res.reason = "a pair outside the candidates overlaps at the optimum";
        return res;
      }
  }
  res.phi_ipopt = packing_fraction(D, cfg.shat, cfg.a, cfg.L);
  // Newton on the network the NLP found, then the certificate as for every other method.
  res.onset = exact_onset(cfg, ContactParams{p.contact_gap}, np, cp);
  if (res.onset.newton.status == NewtonStatus::Converged) {
    // Rattlers may touch their cages at the optimum: place them with a margin, as protocol 1
    // does (FIRE defaults, the default pair-list skin).
    auto settled = settled_onset(res.onset, FireParams{}, kPairListSkin, np, cp);
    if (!settled) {
      res.status = IpoptOnsetStatus::NotCertified;
      res.reason = "a rattler does not fit in its cage at the onset";
      return res;
    }
    res.onset = std::move(*settled);
  }
  if (!res.onset.cert.certified) {
    res.status = IpoptOnsetStatus::NotCertified;
    res.reason = "not certified: " + res.onset.cert.reason;
    return res;
  }
  res.status = IpoptOnsetStatus::Certified;
  // KKT multipliers against the self-stress: f_c = -2 lambda_c |r_c|, scaled to P = 1.
  {
    std::map<Key<D>, double> lam;
    for (std::size_t k = 0; k < cs.size(); ++k) lam[key<D>(cs[k].i, cs[k].j, cs[k].n)] = nlp->lambda[k];
    const Cell<D> cell = res.onset.cfg.cell();
    std::vector<double> fi, fs;
    for (const auto& c : res.onset.net.contacts) {
      const auto it = lam.find(key<D>(c.i, c.j, c.n));
      const double r = (res.onset.cfg.x[c.j] - res.onset.cfg.x[c.i] + cell.lattice(c.n)).norm();
      fi.push_back(it == lam.end() ? 0.0 : -2 * it->second * r);
      fs.push_back(c.force);
    }
    double sxy = 0, sxx = 0, fmax = 0;
    for (std::size_t c = 0; c < fi.size(); ++c)
      sxy += fi[c] * fs[c], sxx += fi[c] * fi[c], fmax = std::max(fmax, fs[c]);
    const double scale = sxx > 0 ? sxy / sxx : 0.0;
    double dev = 0;
    for (std::size_t c = 0; c < fi.size(); ++c) dev = std::max(dev, std::abs(scale * fi[c] - fs[c]));
    res.multiplier_deviation = fmax > 0 ? dev / fmax : NAN;
  }
  return res;
}

template IpoptOnsetResult<2> ipopt_onset(const Configuration<2>&, const IpoptOnsetParams&,
                                         const NewtonParams&, const CertParams&);
template IpoptOnsetResult<3> ipopt_onset(const Configuration<3>&, const IpoptOnsetParams&,
                                         const NewtonParams&, const CertParams&);

}  // namespace jamfam
