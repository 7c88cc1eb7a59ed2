#include "jamfam/network/network.hpp"

#include <Eigen/SPQRSupport>
#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/self_stress.hpp"
#include "jamfam/network/sparse_lu.hpp"

namespace jamfam {

std::string to_string(NewtonStatus s) {
  switch (s) {
    case NewtonStatus::Converged:
      return "converged";
    case NewtonStatus::MaxIterations:
      return "max-iterations";
    case NewtonStatus::Singular:
      return "singular-jacobian";
    case NewtonStatus::NonFinite:
      return "non-finite";
    case NewtonStatus::Diverged:
      return "diverged";
    case NewtonStatus::NotSquare:
      return "not-square";
    case NewtonStatus::Inconsistent:
      return "inconsistent";
  }
  return "?";
}

template <int D>
int ContactNetwork<D>::n_backbone() const {
  return static_cast<int>(std::count(rattler.begin(), rattler.end(), 0));
}
template <int D>
std::vector<int> ContactNetwork<D>::backbone() const {
  std::vector<int> b;
  for (int k = 0; k < N; ++k)
    if (!rattler[k]) b.push_back(k);
  return b;
}

template <int D>
ContactNetwork<D> read_network(const Configuration<D>& cfg, const ContactParams& p) {
  p.validate();
  const Cell<D> cell = cfg.cell();
  ContactNetwork<D> net;
  net.N = cfg.N();
  const double t = p.gap_threshold;
  auto pairs = all_image_pairs<D>(cell, cfg.x,
                                  [&](int i, int j) { return cfg.sigma(i, j) * (1.0 + std::max(t, 0.0)); });
  std::vector<Contact<D>> all;
  for (const auto& pr : pairs) {
    if (pr.i == pr.j) continue;  // a disk touching its own image carries no force balance
    const double sigma = cfg.sigma(pr.i, pr.j);
    if (pr.r.norm() / sigma - 1.0 < t) all.push_back({pr.i, pr.j, pr.n, 0.0});
  }
  // Recursive rattler removal.
  net.rattler.assign(net.N, 0);
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<int> z(net.N, 0);
    for (const auto& c : all)
      if (!net.rattler[c.i] && !net.rattler[c.j]) ++z[c.i], ++z[c.j];
    for (int k = 0; k < net.N; ++k)
      if (!net.rattler[k] && z[k] < D + 1) net.rattler[k] = 1, changed = true;
  }
  for (const auto& c : all)
    if (!net.rattler[c.i] && !net.rattler[c.j]) net.contacts.push_back(c);
  return net;
}

template <int D>
ContactSystem<D>::ContactSystem(const ContactNetwork<D>& net, const std::vector<double>& shat)
    : net_(net), shat_(shat) {
  col_.assign(net.N, -1);
  bb_col_.assign(net.N, -1);
  const auto bb = net.backbone();
  int c = 0;
  for (std::size_t k = 0; k < bb.size(); ++k) {
    bb_col_[bb[k]] = D * static_cast<int>(k);
    if (k == 0) continue;  // pinned
    col_[bb[k]] = c;
    c += D;
  }
  n_unknowns_ = bb.empty() ? 0 : c + 1;
}

template <int D>
Eigen::VectorXd ContactSystem<D>::pack(const std::vector<Vec<D>>& x, double a) const {
  Eigen::VectorXd u(n_unknowns_);
  for (int k = 0; k < net_.N; ++k)
    if (col_[k] >= 0) u.segment<D>(col_[k]) = x[k];
  u[n_unknowns_ - 1] = a;
  return u;
}

template <int D>
void ContactSystem<D>::unpack(const Eigen::VectorXd& u, std::vector<Vec<D>>& x, double& a) const {
  for (int k = 0; k < net_.N; ++k)
    if (col_[k] >= 0) x[k] = u.segment<D>(col_[k]);
  a = u[n_unknowns_ - 1];
}

template <int D>
Eigen::VectorXd ContactSystem<D>::residual(const Cell<D>& cell, const std::vector<Vec<D>>& x,
                                           double a) const {
  Eigen::VectorXd g(net_.contacts.size());
  for (std::size_t c = 0; c < net_.contacts.size(); ++c) {
    const auto& ct = net_.contacts[c];
    const Vec<D> r = x[ct.j] - x[ct.i] + cell.lattice(ct.n);
    g[c] = r.norm() - a * 0.5 * (shat_[ct.i] + shat_[ct.j]);
  }
  return g;
}

template <int D>
Eigen::SparseMatrix<double> ContactSystem<D>::jacobian(const Cell<D>& cell, const std::vector<Vec<D>>& x,
                                                       double a) const {
  (void)a;
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(net_.contacts.size() * (2 * D + 1));
  for (std::size_t c = 0; c < net_.contacts.size(); ++c) {
    const auto& ct = net_.contacts[c];
    const Vec<D> r = x[ct.j] - x[ct.i] + cell.lattice(ct.n);
    const Vec<D> u = r / r.norm();
    const int rc = static_cast<int>(c);
    for (int k = 0; k < D; ++k) {
      if (col_[ct.j] >= 0) t.emplace_back(rc, col_[ct.j] + k, u[k]);
      if (col_[ct.i] >= 0) t.emplace_back(rc, col_[ct.i] + k, -u[k]);
    }
    t.emplace_back(rc, n_unknowns_ - 1, -0.5 * (shat_[ct.i] + shat_[ct.j]));
  }
  Eigen::SparseMatrix<double> J(static_cast<int>(net_.contacts.size()), n_unknowns_);
  J.setFromTriplets(t.begin(), t.end());  // sums duplicates (i and j both an image of one)
  J.makeCompressed();
  return J;
}

template <int D>
Eigen::VectorXd ContactSystem<D>::dg_dgamma(const Cell<D>& cell, const std::vector<Vec<D>>& x) const {
  Eigen::VectorXd d(net_.contacts.size());
  for (std::size_t c = 0; c < net_.contacts.size(); ++c) {
    const auto& ct = net_.contacts[c];
    const Vec<D> r = x[ct.j] - x[ct.i] + cell.lattice(ct.n);
    d[c] = r[0] / r.norm() * ct.n[1] * cell.dshift_dgamma();
  }
  return d;
}

template <int D>
Eigen::VectorXd ContactSystem<D>::self_stress_rhs(const Cell<D>& cell, double a) const {
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n_unknowns_);
  b[n_unknowns_ - 1] = -D * cell.volume() / a;
  return b;
}

template <int D>
Eigen::SparseMatrix<double> ContactSystem<D>::rigidity_matrix(const Cell<D>& cell,
                                                              const std::vector<Vec<D>>& x) const {
  std::vector<Eigen::Triplet<double>> t;
  for (std::size_t c = 0; c < net_.contacts.size(); ++c) {
    const auto& ct = net_.contacts[c];
    const Vec<D> r = x[ct.j] - x[ct.i] + cell.lattice(ct.n);
    const Vec<D> u = r / r.norm();
    for (int k = 0; k < D; ++k) {
      t.emplace_back(static_cast<int>(c), bb_col_[ct.j] + k, u[k]);
      t.emplace_back(static_cast<int>(c), bb_col_[ct.i] + k, -u[k]);
    }
  }
  Eigen::SparseMatrix<double> R(static_cast<int>(net_.contacts.size()), D * net_.n_backbone());
  R.setFromTriplets(t.begin(), t.end());
  R.makeCompressed();
  return R;
}

template <int D>
NewtonResult<D> newton_onset(const Configuration<D>& cfg, const ContactNetwork<D>& net,
                             const NewtonParams& p) {
  p.validate();
  NewtonResult<D> res;
  res.x = cfg.x;
  res.a = cfg.a;
  ContactSystem<D> sys(net, cfg.shat);
  if (sys.n_unknowns() == 0 || sys.n_equations() < sys.n_unknowns()) {
    res.status = NewtonStatus::NotSquare;
    return res;
  }
  // More equations than unknowns (a hyperstatic network): Gauss-Newton, the least-squares
  // step by sparse QR. It converges quadratically when the equations have an exact solution.
  const bool square = sys.n_unknowns() == sys.n_equations();
  const Cell<D> cell = cfg.cell();
  Eigen::VectorXd u = sys.pack(res.x, res.a);
  SparseLU lu;
  bool analysed = false, polished = false;
  std::vector<Vec<D>> best_x;
  double best_a = 0.0, best_rn = INFINITY;
  for (int it = 0;; ++it) {
    const Eigen::VectorXd g = sys.residual(cell, res.x, res.a);
    const double rn = g.cwiseAbs().maxCoeff();
    res.residual_history.push_back(rn);
    if (!std::isfinite(rn)) {
      res.status = NewtonStatus::NonFinite;
      return res;
    }
    if (rn <= p.residual_tol) {
      // Polish: one more step after reaching the tolerance takes a quadratically converging
      // iterate from just below 1e-13 to round-off (~1e-16), so phi_J is reproducible to
      // ~1e-15 rather than to ~kappa * 1e-13. Kept only if it lowers the residual.
      if (polished || rn <= kResidualRoundOff) {
        res.status = NewtonStatus::Converged;
        if (polished && rn > best_rn) {
          res.x = best_x, res.a = best_a;
          res.residual_history.back() = best_rn;
        }
        return res;
      }
      polished = true;
      best_x = res.x, best_a = res.a, best_rn = rn;
    }
    if (it >= p.max_iterations) {
      res.status = NewtonStatus::MaxIterations;
      return res;
    }
    const auto J = sys.jacobian(cell, res.x, res.a);
    if (!square) {
      Eigen::SPQR<Eigen::SparseMatrix<double>> qr;
      qr.compute(J);
      if (qr.info() != Eigen::Success || qr.rank() < sys.n_unknowns()) {
        res.status = NewtonStatus::Singular;
        return res;
      }
      const Eigen::VectorXd du = qr.solve(g);
      // No exact solution: the residual stops halving above the tolerance.
      if (it >= 3 && rn > 0.5 * res.residual_history[res.residual_history.size() - 2]) {
        res.status = NewtonStatus::Inconsistent;
        return res;
      }
      if (!du.allFinite() || du.cwiseAbs().maxCoeff() > p.max_step) {
        res.status = du.allFinite() ? NewtonStatus::Diverged : NewtonStatus::NonFinite;
        return res;
      }
      u -= du;
      sys.unpack(u, res.x, res.a);
      res.iterations = it + 1;
      continue;
    }
    if (!analysed) {
      if (lu.analyse(J) != LuStatus::Ok) throw NumericError("UMFPACK symbolic analysis failed");
      analysed = true;
    }
    Eigen::VectorXd du;
    if (lu.factorise(J) != LuStatus::Ok || lu.solve(g, du) != LuStatus::Ok) {
      res.status = NewtonStatus::Singular;
      return res;
    }
    if (!du.allFinite()) {
      res.status = NewtonStatus::NonFinite;
      return res;
    }
    if (du.cwiseAbs().maxCoeff() > p.max_step) {
      res.status = NewtonStatus::Diverged;
      return res;
    }
    u -= du;
    sys.unpack(u, res.x, res.a);
    res.iterations = it + 1;
  }
}

template <int D>
bool solve_self_stress(const Configuration<D>& cfg, ContactNetwork<D>& net) {
  ContactSystem<D> sys(net, cfg.shat);
  if (sys.n_unknowns() == 0 || sys.n_unknowns() != sys.n_equations()) return false;
  const Cell<D> cell = cfg.cell();
  const auto J = sys.jacobian(cell, cfg.x, cfg.a);
  SparseLU lu;
  if (lu.analyse(J) != LuStatus::Ok || lu.factorise(J) != LuStatus::Ok) return false;
  const Eigen::VectorXd b = sys.self_stress_rhs(cell, cfg.a);
  Eigen::VectorXd f;
  if (lu.solve(b, f, /*transpose=*/true) != LuStatus::Ok || !f.allFinite()) return false;
  for (std::size_t c = 0; c < net.contacts.size(); ++c) net.contacts[c].force = f[c];
  return true;
}

template <int D>
Mat<D> network_stress(const Configuration<D>& cfg, const ContactNetwork<D>& net) {
  const Cell<D> cell = cfg.cell();
  Mat<D> s = Mat<D>::Zero();
  for (const auto& c : net.contacts) {
    const Vec<D> r = cfg.x[c.j] - cfg.x[c.i] + cell.lattice(c.n);
    s += (c.force / r.norm()) * r * r.transpose();
  }
  return s / cell.volume();
}

template <int D>
double min_noncontact_gap(const Configuration<D>& cfg, const ContactNetwork<D>& net, double gap_search) {
  const Cell<D> cell = cfg.cell();
  const auto reach = [&](int i, int j) { return cfg.sigma(i, j) * (1.0 + gap_search); };
  const double shat_max = *std::max_element(cfg.shat.begin(), cfg.shat.end());
  const auto pairs = image_pairs<D>(cell, cfg.x, reach, cfg.a * shat_max * (1.0 + gap_search));
  // The contacts in both orientations, for an O(log Nc) look-up per pair (a scan of every
  // contact per pair made this O(N^2 Nc)).
  std::set<std::tuple<int, int, IVec<D>>> contacts;
  for (const auto& c : net.contacts) {
    IVec<D> m;
    for (int k = 0; k < D; ++k) m[k] = -c.n[k];
    contacts.insert({c.i, c.j, c.n});
    contacts.insert({c.j, c.i, m});
  }
  double g = gap_search;
  for (const auto& p : pairs) {
    if (contacts.count({p.i, p.j, p.n})) continue;
    const double sigma = cfg.sigma(p.i, p.j);
    g = std::min(g, p.r.norm() / sigma - 1.0);
  }
  return g;
}

template <int D>
Onset<D> exact_onset(const Configuration<D>& cfg0, const ContactParams& cp, const NewtonParams& np,
                     const CertParams& certp) {
  certp.validate();
  Onset<D> out;
  out.cfg = cfg0;
  out.net = read_network(cfg0, cp);
  Certificate& cert = out.cert;
  cert.n_contacts = static_cast<int>(out.net.contacts.size());
  cert.n_backbone = out.net.n_backbone();
  cert.n_rattlers = out.net.N - cert.n_backbone;
  cert.isostatic = cert.n_backbone > 0 && cert.n_contacts == out.net.isostatic_count();
  auto fail = [&](std::string why) {
    cert.certified = false;
    cert.reason = std::move(why);
    return out;
  };
  if (cert.n_backbone == 0) return fail("no backbone: every particle is a rattler (unjammed)");
  auto rigidity_rank = [&](const Configuration<D>& c) {
    ContactSystem<D> sys(out.net, c.shat);
    Eigen::SPQR<Eigen::SparseMatrix<double>> qr;
    qr.compute(sys.rigidity_matrix(c.cell(), c.x));
    return static_cast<int>(qr.rank());
  };
  const int full_rank = D * cert.n_backbone - D;
  const bool hyper = cert.n_contacts > out.net.isostatic_count();
  if (hyper) {
    // A hyperstatic network must be rigid to be jammed; a floppy one is a failure (rank loss).
    const int rank = rigidity_rank(cfg0);
    cert.rank_deficit = full_rank - rank;
    if (rank < full_rank)
      return fail("rank loss: hyperstatic network (Nc = " + std::to_string(cert.n_contacts) +
                  " > D N' - D + 1 = " + std::to_string(out.net.isostatic_count()) +
                  ") is not rigid (rigidity rank " + std::to_string(rank) + " of " +
                  std::to_string(full_rank) + ")");
  }
  if (cert.n_contacts < out.net.isostatic_count())
    return fail("hypostatic: Nc = " + std::to_string(cert.n_contacts) +
                " < D N' - D + 1 = " + std::to_string(out.net.isostatic_count()));
  out.newton = newton_onset(cfg0, out.net, np);
  out.cfg.x = out.newton.x;
  out.cfg.a = out.newton.a;
  cert.max_residual = out.newton.residual_history.empty() ? NAN : out.newton.residual_history.back();
  if (out.newton.status != NewtonStatus::Converged) return fail("newton: " + to_string(out.newton.status));
  if (!(out.cfg.a > 0)) return fail("newton: non-positive diameter scale");
  out.phi = packing_fraction(D, out.cfg.shat, out.cfg.a, out.cfg.L);
  cert.rank_deficit = full_rank - rigidity_rank(out.cfg);
  if (hyper) {
    // The whole self-stress space: some P = 1 self-stress strictly positive on every contact
    // (self_stress.hpp); the forces are its analytic centre, min_force the LP's t*.
    ContactSystem<D> sys(out.net, out.cfg.shat);
    const Eigen::MatrixXd J(sys.jacobian(out.cfg.cell(), out.cfg.x, out.cfg.a));
    const auto ps = positive_self_stress(J, sys.self_stress_rhs(out.cfg.cell(), out.cfg.a));
    if (!ps.full_rank) return fail("self-stress: singular contact system");
    cert.hyperstatic = true;
    cert.n_self_stresses = ps.n_self_stresses;
    for (std::size_t c = 0; c < out.net.contacts.size(); ++c) out.net.contacts[c].force = ps.f[c];
    cert.min_force = ps.t_star;
  } else {
    if (!solve_self_stress(out.cfg, out.net)) return fail("self-stress: singular contact system");
    cert.n_self_stresses = 1;
    cert.min_force = INFINITY;
    for (const auto& c : out.net.contacts) cert.min_force = std::min(cert.min_force, c.force);
  }
  out.stress = network_stress(out.cfg, out.net);
  const auto inv = stress_invariants<D>(out.stress);
  out.tau_over_p = inv.tau / inv.pressure;
  cert.min_gap = min_noncontact_gap(out.cfg, out.net);
  if (cert.rank_deficit != 0) return fail("rigidity rank deficit " + std::to_string(cert.rank_deficit));
  if (!(cert.max_residual <= certp.residual_tol)) return fail("residual above tolerance");
  if (!(cert.min_force > certp.force_tol))
    return fail("non-positive contact force (min f = " + std::to_string(cert.min_force) + ")");
  if (!(cert.min_gap > certp.gap_tol))
    return fail("non-contact pair touching or overlapping (min gap = " + std::to_string(cert.min_gap) + ")");
  cert.certified = true;
  return out;
}

#define JAMFAM_INSTANTIATE(D)                                                                       \
  template struct ContactNetwork<D>;                                                                \
  template class ContactSystem<D>;                                                                  \
  template ContactNetwork<D> read_network(const Configuration<D>&, const ContactParams&);           \
  template NewtonResult<D> newton_onset(const Configuration<D>&, const ContactNetwork<D>&,          \
                                        const NewtonParams&);                                       \
  template bool solve_self_stress(const Configuration<D>&, ContactNetwork<D>&);                     \
  template Mat<D> network_stress(const Configuration<D>&, const ContactNetwork<D>&);                \
  template double min_noncontact_gap(const Configuration<D>&, const ContactNetwork<D>&, double);    \
  template Onset<D> exact_onset(const Configuration<D>&, const ContactParams&, const NewtonParams&, \
                                const CertParams&);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam
