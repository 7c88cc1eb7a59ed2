#include "walk.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <set>
#include <thread>
#include <tuple>

#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/cell.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/solvers/settle.hpp"

namespace jamfam {

std::string to_string(EdgeStatus s) {
  switch (s) {
    case EdgeStatus::Vertex:
      return "vertex";
    case EdgeStatus::Extremum:
      return "extremum";
    case EdgeStatus::RattlerCage:
      return "rattler-cage";
    case EdgeStatus::Coincident:
      return "coincident";
    case EdgeStatus::Degenerate:
      return "degenerate";
    case EdgeStatus::Failure:
      return "failure";
  }
  return "?";
}

std::string to_string(AscentStatus s) {
  switch (s) {
    case AscentStatus::Jammed:
      return "jammed";
    case AscentStatus::ZeroMultiplier:
      return "zero-multiplier";
    case AscentStatus::Uncertified:
      return "uncertified";
    case AscentStatus::EdgeFailed:
      return "edge-failed";
    case AscentStatus::PivotLimit:
      return "pivot-limit";
  }
  return "?";
}

namespace {

// A pair through an image, as one key whatever the order of i and j: (i <= j, n), and for a
// particle with its own image the lexicographically positive n.
template <int D>
using PairKey = std::tuple<int, int, std::array<int, D>>;
template <int D>
PairKey<D> pair_key(int i, int j, const IVec<D>& n) {
  std::array<int, D> m = n;
  bool flip = i > j;
  if (i == j) {
    const std::array<int, D> z{};
    flip = m < z;
  }
  if (flip) {
    std::swap(i, j);
    for (auto& v : m) v = -v;
  }
  return {i, j, m};
}

// The network's contacts as pair keys.
template <int D>
std::set<PairKey<D>> active_pairs(const ContactNetwork<D>& net) {
  std::set<PairKey<D>> active;
  for (const auto& k : net.contacts) active.insert(pair_key<D>(k.i, k.j, k.n));
  return active;
}

// The smallest gap g = |r| - sigma (units of L) over the pairs of backbone particles that are
// not active, and over the pairs with a rattler; with the backbone pair that has it.
template <int D>
struct GapScan {
  double backbone = INFINITY, backbone_rel = INFINITY;  // g, and g / sigma
  int i = -1, j = -1;
  IVec<D> n{};
  double rattler = INFINITY;  // smallest g over pairs with a rattler
};

// GapScans along one edge, from a candidate list: every image pair (rattler pairs included)
// within 1.5 sigma when built (nothing farther can close within one step), rebuilt once twice
// the largest displacement since plus the growth of sigma could close the margin (0.5
// sigma_min): no pair left out can have closed, so each scan is what the all-pairs search gives.
template <int D>
class GapWatch {
 public:
  GapWatch(const ContactNetwork<D>& net, const Configuration<D>& c)
      : net_(net), cell_(c.cell()), active_(active_pairs(net)) {
    smin_ = *std::min_element(c.shat.begin(), c.shat.end());
    smax_ = *std::max_element(c.shat.begin(), c.shat.end());
    build(c);
  }
  GapScan<D> scan(const Configuration<D>& c) {
    double d2 = 0.0;
    for (std::size_t k = 0; k < c.x.size(); ++k) d2 = std::max(d2, (c.x[k] - x_[k]).squaredNorm());
    if (2.0 * std::sqrt(d2) + std::abs(c.a - a_) * smax_ >= 0.5 * smin_ * std::min(c.a, a_)) build(c);
    GapScan<D> s;
    for (const auto& q : cand_) {
      const double sig = c.sigma(q.i, q.j);
      const double g = (c.x[q.j] - c.x[q.i] + cell_.lattice(q.n)).norm() - sig;
      if (net_.rattler[q.i] || net_.rattler[q.j]) {
        s.rattler = std::min(s.rattler, g);
        continue;
      }
      if (g < s.backbone) s.backbone = g, s.backbone_rel = g / sig, s.i = q.i, s.j = q.j, s.n = q.n;
    }
    return s;
  }

 private:
  void build(const Configuration<D>& c) {
    x_ = c.x, a_ = c.a;
    cand_.clear();
    for (const auto& q : all_image_pairs<D>(cell_, c.x, [&](int i, int j) { return 1.5 * c.sigma(i, j); })) {
      if (q.i == q.j && q.n == IVec<D>{}) continue;
      if (!net_.rattler[q.i] && !net_.rattler[q.j] && active_.count(pair_key<D>(q.i, q.j, q.n))) continue;
      cand_.push_back(q);
    }
  }
  const ContactNetwork<D>& net_;
  Cell<D> cell_;
  std::set<PairKey<D>> active_;
  std::vector<ImagePair<D>> cand_;
  std::vector<Vec<D>> x_;
  double a_ = 0.0, smin_ = 1.0, smax_ = 1.0;
};

// One scan at c (a vertex): the same as an edge's first.
template <int D>
GapScan<D> scan_gaps(const Configuration<D>& c, const ContactNetwork<D>& net) {
  return GapWatch<D>(net, c).scan(c);
}

// The network without the contacts in `drop`; with `release`, every particle left with D
// contacts or fewer also released as a rattler (its remaining contacts dropped too, recursively).
template <int D>
ContactNetwork<D> drop_contacts(const ContactNetwork<D>& net, const std::vector<int>& drop, bool release,
                                int& released) {
  ContactNetwork<D> e = net;
  e.contacts.clear();
  for (int c = 0; c < static_cast<int>(net.contacts.size()); ++c)
    if (std::find(drop.begin(), drop.end(), c) == drop.end()) e.contacts.push_back(net.contacts[c]);
  released = 0;
  while (release) {
    std::vector<int> z(e.N, 0);
    for (const auto& k : e.contacts) ++z[k.i], ++z[k.j];
    int r = -1;
    for (int i = 0; i < e.N && r < 0; ++i)
      if (!e.rattler[i] && z[i] <= D) r = i;
    if (r < 0) return e;
    e.rattler[r] = 1, ++released;
    std::erase_if(e.contacts, [&](const Contact<D>& k) { return k.i == r || k.j == r; });
  }
  return e;
}

// [J; w^T]: the edge's Jacobian (Nc - 1 rows over the unknowns) with one more row w.
Eigen::SparseMatrix<double> with_row(const Eigen::SparseMatrix<double>& J, const Eigen::VectorXd& w) {
  std::vector<Eigen::Triplet<double>> t;
  for (int col = 0; col < J.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(J, col); it; ++it)
      t.emplace_back(static_cast<int>(it.row()), col, it.value());
  for (int col = 0; col < w.size(); ++col)
    if (w[col] != 0.0) t.emplace_back(static_cast<int>(J.rows()), col, w[col]);
  Eigen::SparseMatrix<double> A(J.rows() + 1, J.cols());
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

// The curve of an edge network E (one contact short of square), followed by pseudo-arclength
// continuation in u = (backbone coordinates, a) (units of L): an edge may pass an extremum of
// a (a descending edge whose loops around the cell straighten turns back up in a), where a
// as the parameter would be singular. Tangent: J_E t = 0, |t| = 1, oriented by continuity;
// corrector: Newton on [g_E(u) = 0, t . (u - u_pred) = 0].
template <int D>
class EdgeCurve {
 public:
  EdgeCurve(const ContactNetwork<D>& e, const WalkParams& p, const std::vector<double>& shat)
      : sys_(e, shat), p_(p), lu_(p.lu) {}
  int n() const { return sys_.n_unknowns(); }
  bool square_minus_one() const { return sys_.n_equations() + 1 == sys_.n_unknowns(); }

  // Factorises M = [J_E(c); row^T] at c: the tangent there and every chord step from c use it
  // (one factorisation per accepted step, none for the bisection's trial points). False if
  // singular.
  bool at(const Configuration<D>& c, const Eigen::VectorXd& row) {
    row_ = row;
    const Eigen::SparseMatrix<double> A = with_row(sys_.jacobian(c.cell(), c.x, c.a), row);
    if (!analysed_ || A.nonZeros() != nnz_) {  // the extra row's pattern can change
      if (lu_.analyse(A) != LuStatus::Ok) return false;
      analysed_ = true, nnz_ = A.nonZeros();
    }
    return lu_.factorise(A) == LuStatus::Ok && lu_.rcond() > 1e-15;
  }
  // The unit tangent at the factorised point, on the side of `prev` (t . prev > 0).
  bool tangent(const Eigen::VectorXd& prev, Eigen::VectorXd& t) {
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n());
    rhs[n() - 1] = 1.0;
    if (!solve(rhs, t) || t.norm() == 0.0) return false;
    t.normalize();
    if (t.dot(prev) < 0.0) t = -t;
    return true;
  }
  // The point h along t from c (the factorised point), corrected onto the curve by chord
  // iterations on [g_E(u) = 0, row . (u - u_pred) = 0]: iterations, or -1 if they failed.
  int step(const Configuration<D>& c, const Eigen::VectorXd& t, double h, Configuration<D>& out) {
    const Eigen::VectorXd up = sys_.pack(c.x, c.a) + h * t;
    Eigen::VectorXd u = up;
    out = c;
    const Cell<D> cell = c.cell();
    double last = INFINITY;
    for (int it = 0; it <= p_.corrector.max_iterations; ++it) {
      sys_.unpack(u, out.x, out.a);
      const Eigen::VectorXd g = sys_.residual(cell, out.x, out.a);
      const double err = g.size() ? g.cwiseAbs().maxCoeff() : 0.0;
      const double along = row_.dot(u - up);
      if (!std::isfinite(err) || !(out.a > 0.0)) return -1;
      if (err <= p_.corrector.residual_tol && std::abs(along) <= 1e-15 * c.L) return it;
      // A chord iteration that does not halve the residual is a step too long.
      if (it == p_.corrector.max_iterations || (it > 1 && !(err < 0.5 * last))) return -1;
      last = err;
      Eigen::VectorXd F(n());
      F.head(n() - 1) = g;
      F[n() - 1] = along;
      Eigen::VectorXd du;
      if (!solve(-F, du)) return -1;
      if (du.cwiseAbs().maxCoeff() > p_.corrector.max_step * c.L) return -1;
      u += du;
    }
    return -1;
  }

 private:
  bool solve(const Eigen::VectorXd& b, Eigen::VectorXd& x) {
    return lu_.solve(b, x) == LuStatus::Ok && x.allFinite();
  }
  ContactSystem<D> sys_;
  const WalkParams& p_;
  SparseLU lu_;
  Eigen::VectorXd row_;
  bool analysed_ = false;
  Eigen::Index nnz_ = 0;
};

}  // namespace

double singular_ratio(const Eigen::SparseMatrix<double>& J, const SparseLU& lu) {
  // Inverse iteration on J^T J from a fixed start: |(J^T J)^-1 x| -> 1 / sigma_min^2; three
  // steps suffice (a degenerate point shows at the first, its sigma_min ~1e-17 against a
  // next one ~1e-3).
  constexpr int kSteps = 3;
  Eigen::VectorXd x = Eigen::VectorXd::Ones(J.cols()) / std::sqrt(static_cast<double>(J.cols())), y, z;
  double grow = 0.0;
  for (int k = 0; k < kSteps; ++k) {
    if (lu.solve(x, y, true) != LuStatus::Ok || lu.solve(y, z, false) != LuStatus::Ok || !z.allFinite())
      return 0.0;
    grow = z.norm();
    if (!(grow > 0.0) || !std::isfinite(grow)) return 0.0;
    x = z / grow;
  }
  return 1.0 / (std::sqrt(grow) * J.norm());
}

template <int D>
WalkVertex<D> walk_vertex(const Configuration<D>& cfg, const ContactNetwork<D>& net, LuBackend lu,
                          double singular_tol) {
  const ContactSystem<D> sys(net, cfg.shat);
  WalkVertex<D> v;
  v.cfg = cfg;
  v.net = net;
  if (sys.n_equations() > sys.n_unknowns()) return v;  // hyperstatic: multipliers not unique
  if (sys.n_unknowns() != sys.n_equations())
    throw NumericError("walk: the network has fewer contacts than unknowns (" +
                       std::to_string(sys.n_equations()) + " < " + std::to_string(sys.n_unknowns()) + ")");
  const Eigen::SparseMatrix<double> J = sys.jacobian(cfg.cell(), cfg.x, cfg.a);
  // KLU's rcond (its pivots' ratio) misses a square network with a floppy mode and a
  // self-stress; the smallest singular value does not (N = 8: such points have sigma_min /
  // sigma_max <= 1e-15, vertices >= 1e-9).
  SparseLU f(lu);
  Eigen::VectorXd y;
  if (f.analyse(J) != LuStatus::Ok || f.factorise(J) != LuStatus::Ok || !(f.rcond() > 0.0))
    throw DegenerateVertex("walk: the contact Jacobian is singular (no LU factorisation): not a vertex");
  const double ratio = singular_ratio(J, f);
  if (!(ratio >= singular_tol))
    throw DegenerateVertex("walk: the contact Jacobian is singular (sigma_min / |J|_F ~ " +
                           std::to_string(ratio) + "): not a vertex");
  if (f.solve(sys.self_stress_rhs(cfg.cell(), cfg.a), y, true) != LuStatus::Ok || !y.allFinite())
    throw NumericError("walk: the contact Jacobian is singular at the vertex");
  v.f.assign(y.data(), y.data() + y.size());
  for (std::size_t k = 0; k < v.net.contacts.size(); ++k) v.net.contacts[k].force = v.f[k];
  return v;
}

namespace {
// The pairs of backbone particles, not in net, within rel (units of their sigma) of touching.
template <int D>
std::vector<Contact<D>> touching_pairs(const Configuration<D>& c, const ContactNetwork<D>& net, double rel) {
  const auto active = active_pairs(net);
  std::vector<Contact<D>> out;
  for (const auto& q : all_image_pairs<D>(c.cell(), c.x, [&](int i, int j) { return 1.5 * c.sigma(i, j); })) {
    if ((q.i == q.j && q.n == IVec<D>{}) || net.rattler[q.i] || net.rattler[q.j]) continue;
    if (active.count(pair_key<D>(q.i, q.j, q.n))) continue;
    if ((q.r.norm() - c.sigma(q.i, q.j)) / c.sigma(q.i, q.j) < rel) out.push_back({q.i, q.j, q.n, 0.0});
  }
  return out;
}

// The vertex at `at` on the square network `plus` (Newton has put it there), or, if other
// pairs touch there too (closing at the same point: symmetric cells make it common), on plus
// with them (hyperstatic, multipliers not unique), when Gauss-Newton finds every pair of it
// touching at once. closed: the indices of the pairs that closed.
template <int D>
EdgeResult<D> vertex_result(Configuration<D> at, ContactNetwork<D> plus, std::vector<int> closed,
                            const WalkParams& p, EdgeResult<D>& out) {
  const auto also = touching_pairs(at, plus, p.coincide_gap);
  if (!also.empty()) {
    ContactNetwork<D> hyper = plus;
    for (const auto& c : also)
      closed.push_back(static_cast<int>(hyper.contacts.size())), hyper.contacts.push_back(c);
    const int extra = static_cast<int>(hyper.contacts.size()) - hyper.isostatic_count();
    const auto nr = newton_onset(at, hyper, p.corrector);
    if (extra > 3 || nr.status != NewtonStatus::Converged) {
      out.status = EdgeStatus::Coincident;
      out.detail = std::to_string(also.size() + 1) + " pairs close at once (" + std::to_string(extra) +
                   " beyond isostatic; Newton: " + to_string(nr.status) + ")";
      return out;
    }
    at.x = nr.x, at.a = nr.a;
    plus = std::move(hyper);
  }
  const GapScan<D> sv = scan_gaps(at, plus);
  if (sv.backbone < 0.0) {
    out.status = EdgeStatus::Failure;
    out.detail = "a pair overlaps at the vertex";
    return out;
  }
  if (sv.rattler < 0.0 && !settle_rattlers(at, plus, p.rattler_fire, p.rattler_skin, p.rattler_margin)) {
    out.status = EdgeStatus::RattlerCage;
    out.detail = "a rattler does not fit at the vertex";
    return out;
  }
  try {
    out.at = walk_vertex<D>(at, plus, p.lu, p.singular_tol);
  } catch (const DegenerateVertex& err) {
    out.status = EdgeStatus::Degenerate;
    out.detail = err.what();
    return out;
  } catch (const NumericError& err) {
    out.status = EdgeStatus::Failure;
    out.detail = err.what();
    return out;
  }
  out.at.closed = std::move(closed);
  out.status = EdgeStatus::Vertex;
  return out;
}

// The vertex where a rattler's cage closes (lo: the last point where the rattlers fit,
// placed with margin rattler_margin, bracketed to locate_tol): the pairs with a rattler that
// are tight there (gap below kCageTight sigma; the others are far looser) are the cage, and
// the rattlers in them join the backbone with them. They must make the network square again
// (k rattlers, D k + 1 contacts: two released rattlers that touch join together); Newton puts
// the vertex there exactly.
template <int D>
EdgeResult<D> cage_vertex(const Configuration<D>& lo, const ContactNetwork<D>& e, const WalkParams& p,
                          EdgeResult<D>& out) {
  constexpr double kCageTight = 1e-6;  // 1000 x the bracket width locate_tol, far below a loose gap
  const auto pairs = all_image_pairs<D>(lo.cell(), lo.x, [&](int i, int j) { return 1.5 * lo.sigma(i, j); });
  std::vector<Contact<D>> tight;
  std::set<int> joining;
  for (const auto& q : pairs) {
    if (q.i == q.j && q.n == IVec<D>{}) continue;
    if (!e.rattler[q.i] && !e.rattler[q.j]) continue;
    if ((q.r.norm() - lo.sigma(q.i, q.j)) / lo.sigma(q.i, q.j) >= kCageTight) continue;
    tight.push_back(Contact<D>{q.i, q.j, q.n, 0.0});
    if (e.rattler[q.i]) joining.insert(q.i);
    if (e.rattler[q.j]) joining.insert(q.j);
  }
  out.status = EdgeStatus::RattlerCage;
  const int k = static_cast<int>(joining.size()), nt = static_cast<int>(tight.size());
  if (k == 0 || nt != D * k + 1) {
    out.detail = "a cage closed with " + std::to_string(nt) + " tight contacts on " + std::to_string(k) +
                 " rattlers (D k + 1 needed)";
    if (nt > D * k + 1) out.status = EdgeStatus::Coincident;
    return out;
  }
  ContactNetwork<D> plus = e;
  std::vector<int> closed;
  for (int r : joining) plus.rattler[r] = 0;
  for (const auto& c : tight)
    closed.push_back(static_cast<int>(plus.contacts.size())), plus.contacts.push_back(c);
  const auto nr = newton_onset(lo, plus, p.corrector);
  if (nr.status != NewtonStatus::Converged) {
    out.detail = "Newton at a closed cage: " + to_string(nr.status);
    return out;
  }
  Configuration<D> at = lo;
  at.x = nr.x, at.a = nr.a;
  vertex_result(at, plus, closed, p, out);
  if (out.status == EdgeStatus::Vertex)
    out.detail = std::to_string(k) + " rattler(s) caged (joining the backbone)";
  return out;
}
}  // namespace

template <int D>
EdgeResult<D> follow_edge(const WalkVertex<D>& v, const std::vector<int>& drop, int direction,
                          const WalkParams& p) {
  EdgeResult<D> out;
  const auto fail = [&](EdgeStatus s, std::string why) {
    out.status = s;
    out.detail = std::move(why);
    return out;
  };
  if (drop.empty() || (direction != 1 && direction != -1))
    throw InvalidArgument("follow_edge: drop must name contacts and direction be +1 or -1");
  for (int k : drop)
    if (k < 0 || k >= static_cast<int>(v.net.contacts.size()))
      throw InvalidArgument("follow_edge: contact " + std::to_string(k) + " is not in the vertex's network");
  // Without release_rattlers the edge of the active set: every other contact stays closed.
  const ContactNetwork<D> e = drop_contacts<D>(v.net, drop, p.release_rattlers, out.released);
  EdgeCurve<D> curve(e, p, v.cfg.shat);
  if (!curve.square_minus_one())
    return fail(EdgeStatus::Failure, "the edge network is not one contact short");
  Configuration<D> cur = v.cfg;
  const double a0 = v.cfg.a;
  double h = p.initial_step * a0;  // arclength step (units of L)
  // The first tangent leaves with a moving in `direction`; later ones keep their orientation.
  Eigen::VectorXd t = Eigen::VectorXd::Zero(curve.n());
  t[curve.n() - 1] = direction;
  if (!curve.at(cur, t) || !curve.tangent(t, t))
    return fail(EdgeStatus::Failure, "singular edge Jacobian at the vertex");
  if (t[curve.n() - 1] * direction <= 0.0) return fail(EdgeStatus::Failure, "the edge does not move a");
  // Rattlers: the edge's own (released ones included) re-placed when a pair with one overlaps.
  auto place_rattlers = [&](Configuration<D>& c, double g_rattler) {
    if (!(g_rattler < 0.0)) return true;
    return settle_rattlers(c, e, p.rattler_fire, p.rattler_skin, p.rattler_margin);
  };
  GapWatch<D> watch(e, cur);
  // Bisects the arclength in [s_lo, s_hi] from cur (on cur's factorisation) down to `tol`: lo
  // ends at the last trial point where ok(point) held.
  auto bisect = [&](double& s_lo, double& s_hi, double tol, Configuration<D>& lo, auto&& ok) {
    for (int it = 0; it < 200 && s_hi - s_lo > tol; ++it) {
      const double sm = 0.5 * (s_lo + s_hi);
      Configuration<D> mid;
      if (curve.step(cur, t, sm, mid) < 0) break;
      if (ok(mid))
        lo = mid, s_lo = sm;
      else
        s_hi = sm;
    }
  };
  Configuration<D> next;
  for (long step = 0;; ++step) {
    if (step >= p.max_steps) return fail(EdgeStatus::Failure, "max_steps along the edge");
    const int its = curve.step(cur, t, h, next);  // the factorisation at cur
    if (its < 0) {
      h *= 0.5;
      if (h < p.min_step * a0) return fail(EdgeStatus::Failure, "steps shrank below min_step");
      continue;
    }
    GapScan<D> s = watch.scan(next);
    if (!place_rattlers(next, s.rattler)) {
      // A rattler's cage closed within this step: bracket where (it still fits at lo; trial
      // points from cur, on its factorisation), then the vertex where it joins the backbone.
      double s_lo = 0.0, s_hi = h;
      Configuration<D> lo = cur;
      bisect(s_lo, s_hi, p.locate_tol * a0, lo,
             [&](Configuration<D>& m) { return place_rattlers(m, watch.scan(m).rattler); });
      return cage_vertex(lo, e, p, out);
    }
    if (s.backbone >= 0.0) {
      Eigen::VectorXd tn;
      if (!curve.at(next, t) || !curve.tangent(t, tn))
        return fail(EdgeStatus::Failure, "singular edge Jacobian");
      // An extremum of a along the edge: counted; the edge goes on to its closing pair (a
      // climbing edge that passes a maximum comes down to a vertex, where the climb resumes)
      // unless stop_at_maximum.
      if ((tn[curve.n() - 1] > 0.0) != (t[curve.n() - 1] > 0.0)) {
        ++out.extrema;
        if (p.stop_at_maximum && direction > 0 && tn[curve.n() - 1] <= 0.0)
          return fail(EdgeStatus::Extremum,
                      "a reached a maximum along the edge at a = " + std::to_string(next.a));
      }
      cur = next, t = tn;
      ++out.steps;
      if (its <= 3) h = std::min(p.max_step * a0, h * p.step_grow);
      continue;
    }
    // A pair closed within this step: bracket the first crossing in arclength from cur.
    double s_lo = 0.0, s_hi = h;
    Configuration<D> lo = cur;
    GapScan<D> shi = s;  // the scan past the crossing: its closest pair is the one that closed
    const auto open = [&](Configuration<D>& m) {
      const GapScan<D> g = watch.scan(m);
      if (g.backbone < 0.0) shi = g;
      return g.backbone >= 0.0;
    };
    bisect(s_lo, s_hi, p.locate_tol * a0, lo, open);
    // The vertex: Newton on the square network E + the closing pair, from lo. If it does not
    // converge from there, bracket 1e4 times tighter and try once more.
    ContactNetwork<D> plus = e;
    plus.contacts.push_back({shi.i, shi.j, shi.n, 0.0});
    auto nr = newton_onset(lo, plus, p.corrector);
    if (nr.status != NewtonStatus::Converged) {
      bisect(s_lo, s_hi, 1e-4 * p.locate_tol * a0, lo,
             [&](Configuration<D>& m) { return watch.scan(m).backbone >= 0.0; });
      nr = newton_onset(lo, plus, p.corrector);
    }
    if (nr.status != NewtonStatus::Converged)
      return fail(EdgeStatus::Failure, "Newton on the vertex network: " + to_string(nr.status));
    Configuration<D> at = lo;
    at.x = nr.x, at.a = nr.a;
    if (out.steps == 0 && std::abs(at.a - a0) <= p.locate_tol * a0)
      return fail(EdgeStatus::Failure,
                  "pair (" + std::to_string(shi.i) + "," + std::to_string(shi.j) +
                      ") closes at once: the edge does not leave the vertex in this direction");
    vertex_result(at, plus, {static_cast<int>(plus.contacts.size()) - 1}, p, out);
    if (out.status == EdgeStatus::Vertex)
      out.detail = "pair (" + std::to_string(shi.i) + "," + std::to_string(shi.j) + ") closed";
    return out;
  }
}

template <int D>
EdgeResult<D> follow_edge(const WalkVertex<D>& v, int drop, int direction, const WalkParams& p) {
  return follow_edge(v, std::vector<int>{drop}, direction, p);
}

namespace {
// Which contacts of v may be pivoted on: not those of a particle with D contacts or fewer
// (force balance makes their multipliers zero: they bind nothing, the particle is a rattler).
template <int D>
std::vector<char> pivotable(const WalkVertex<D>& v) {
  std::vector<int> z(v.net.N, 0);
  for (const auto& c : v.net.contacts) ++z[c.i], ++z[c.j];
  std::vector<char> ok(v.net.contacts.size(), 1);
  for (std::size_t k = 0; k < ok.size(); ++k)
    ok[k] = z[v.net.contacts[k].i] > D && z[v.net.contacts[k].j] > D;
  return ok;
}

// The packing at a vertex that no edge leaves upwards: particles with D contacts or fewer
// released as rattlers and placed in their cages, then certified as `jamfam check` would
// (exact_onset re-reads the network at the touch tolerance).
template <int D>
Onset<D> jammed_at(const WalkVertex<D>& v, const WalkParams& p) {
  int released = 0;
  const ContactNetwork<D> net = drop_contacts<D>(v.net, {}, true, released);
  Configuration<D> c = v.cfg;
  if (released > 0 && !settle_rattlers(c, net, p.rattler_fire, p.rattler_skin, p.rattler_margin)) {
    Onset<D> none;
    none.cert.reason = "a released rattler does not fit its cage";
    return none;
  }
  return exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
}
}  // namespace

template <int D>
std::vector<WalkEdge> edges_of(const WalkVertex<D>& v, int direction, const WalkParams& p) {
  std::vector<WalkEdge> out;
  const auto ok = pivotable(v);
  if (!v.hyperstatic()) {
    // da/ds = -lambda_k along the edge that opens k at unit rate: it moves a in `direction`
    // when -direction f_k > 0.
    for (int k = 0; k < static_cast<int>(v.f.size()); ++k)
      if (ok[k] && -direction * v.f[k] > p.multiplier_tol)
        out.push_back({{k}, direction, -direction * v.f[k]});
  } else {
    // A hyperstatic vertex (m contacts beyond square): drop m + 1, leaving an edge; it leaves
    // in `direction` when its tangent, oriented so, opens every dropped pair.
    const ContactSystem<D> sys(v.net, v.cfg.shat);
    const Eigen::MatrixXd J(sys.jacobian(v.cfg.cell(), v.cfg.x, v.cfg.a));
    const int nc = static_cast<int>(J.rows()), n = static_cast<int>(J.cols()), m = nc - (n - 1);
    if (m < 2 || m > 4) return out;
    std::vector<int> drop(m);
    for (int q = 0; q < m; ++q) drop[q] = q;
    for (;;) {
      Eigen::MatrixXd R(nc - m, n);
      for (int c = 0, r = 0; c < nc; ++c)
        if (std::find(drop.begin(), drop.end(), c) == drop.end()) R.row(r++) = J.row(c);
      Eigen::FullPivLU<Eigen::MatrixXd> lu(R);
      if (lu.rank() == n - 1) {
        Eigen::VectorXd t = lu.kernel().col(0).normalized();
        if (t[n - 1] * direction < 0.0) t = -t;
        bool opens = std::abs(t[n - 1]) > 1e-9;
        for (int k : drop) opens = opens && ok[k] && J.row(k).dot(t) > 1e-9;
        if (opens) out.push_back({drop, direction, std::abs(t[n - 1])});
      }
      int q = m - 1;
      while (q >= 0 && drop[q] == nc - m + q) --q;
      if (q < 0) break;
      ++drop[q];
      for (int r = q + 1; r < m; ++r) drop[r] = drop[r - 1] + 1;
    }
  }
  // Steepest first (Dantzig's rule at a square vertex).
  std::stable_sort(out.begin(), out.end(),
                   [](const WalkEdge& x, const WalkEdge& y) { return x.rate > y.rate; });
  return out;
}

template <int D>
Ascent<D> ascend(const WalkVertex<D>& v0, const WalkParams& p, const std::vector<int>& first) {
  Ascent<D> out;
  WalkVertex<D> v = v0;
  std::vector<int> drop = first;
  for (;;) {
    if (drop.empty()) {
      const auto up = edges_of(v, +1, p);
      if (up.empty()) {
        const double fmin = v.hyperstatic() ? INFINITY : [&] {
          double f = INFINITY;
          const auto ok = pivotable(v);
          for (std::size_t k = 0; k < v.f.size(); ++k)
            if (ok[k]) f = std::min(f, v.f[k]);
          return f;
        }();
        if (fmin <= p.multiplier_tol) {
          out.status = AscentStatus::ZeroMultiplier;
          out.detail = "a zero multiplier and no negative one";
          return out;
        }
        const auto on = jammed_at(v, p);
        out.packing = on;
        out.status = on.cert.certified ? AscentStatus::Jammed : AscentStatus::Uncertified;
        if (!on.cert.certified) out.detail = on.cert.reason;
        return out;
      }
      drop = up.front().drop;
    }
    if (out.pivots >= p.max_pivots) {
      out.status = AscentStatus::PivotLimit;
      return out;
    }
    const EdgeResult<D> e = follow_edge(v, drop, +1, p);
    ++out.pivots;
    out.steps += e.steps;
    if (e.status != EdgeStatus::Vertex) {
      out.status = AscentStatus::EdgeFailed;
      out.edge = e.status;
      out.detail = e.detail;
      return out;
    }
    v = e.at;
    drop.clear();
  }
}

template <int D>
Ascent<D> ascend(const WalkVertex<D>& v, const WalkParams& p, int first) {
  return ascend(v, p, first < 0 ? std::vector<int>{} : std::vector<int>{first});
}

namespace {
// A vertex's identity within one neighbours() call: its network and a (to 1e-10 relative).
template <int D>
std::string vertex_id(const WalkVertex<D>& v) {
  char a[32];
  std::snprintf(a, sizeof a, "%.10e", v.cfg.a);
  return network_key(v.net, v.cfg.shat, v.cfg.gamma) + "@" + a;
}

template <int D>
struct NeighbourSearch {
  const WalkParams& p;
  Neighbours<D>& out;
  std::set<std::string> seen;  // vertices already climbed from (climb_all)
  std::string where;           // the edge path, for failure messages

  void fail(const std::string& what, const std::string& why) {
    out.failures.push_back(where + what + ": " + why);
  }
  static std::string name(const std::vector<int>& drop) {
    std::string s;
    for (int k : drop) {
      if (!s.empty()) s += '+';
      s += std::to_string(k);
    }
    return s;
  }

  // Up every rising edge of q but `back` (then Dantzig's single path, or every branch with
  // climb_all: a rises at each vertex, and vertices are climbed from once).
  void climb(const WalkVertex<D>& q, const std::vector<int>& back) {
    for (const auto& edge : edges_of(q, +1, p)) {
      if (edge.drop == back) continue;
      ++out.climbs;
      if (!p.climb_all) {
        const Ascent<D> up = ascend(q, p, edge.drop);
        if (up.status == AscentStatus::Jammed)
          out.packings.push_back(up.packing);
        else
          fail(name(edge.drop) + " up", to_string(up.status) + ": " + up.detail);
        continue;
      }
      const EdgeResult<D> e = follow_edge(q, edge.drop, +1, p);
      if (e.status != EdgeStatus::Vertex) {
        fail(name(edge.drop) + " up", to_string(e.status) + ": " + e.detail);
        continue;
      }
      if (!seen.insert(vertex_id(e.at)).second) continue;
      if (edges_of(e.at, +1, p).empty()) {
        const Ascent<D> top = ascend(e.at, p, std::vector<int>{});
        if (top.status == AscentStatus::Jammed)
          out.packings.push_back(top.packing);
        else
          fail(name(edge.drop) + " up", to_string(top.status) + ": " + top.detail);
      } else {
        climb(e.at, {});
      }
    }
  }

  // Down the edge `drop` of v, then climb; with depth > 1 also down each falling edge of the
  // vertex reached (but back) before climbing.
  void descend(const WalkVertex<D>& v, const std::vector<int>& drop, int depth) {
    const EdgeResult<D> down = follow_edge(v, drop, -1, p);
    ++out.edges_down;
    const std::string at = where;
    where += "edge " + name(drop) + " down, ";
    if (down.status != EdgeStatus::Vertex) {
      fail("", to_string(down.status) + ": " + down.detail);
    } else {
      climb(down.at, down.at.closed);
      if (depth > 1)
        for (const auto& edge : edges_of(down.at, -1, p))
          if (edge.drop != down.at.closed) descend(down.at, edge.drop, depth - 1);
    }
    where = at;
  }
};
}  // namespace

template <int D>
Neighbours<D> neighbours(const Onset<D>& packing, const WalkParams& p) {
  p.validate();
  Neighbours<D> out;
  const WalkVertex<D> v = walk_vertex<D>(packing.cfg, packing.net, p.lu, p.singular_tol);
  NeighbourSearch<D> search{p, out, {}, {}};
  for (const auto& edge : edges_of(v, -1, p)) search.descend(v, edge.drop, p.depth);
  return out;
}

namespace {
// Runs work(i) for i in [0, n) on `threads` threads (each i once; results are the caller's).
template <class F>
void parallel_for(std::size_t n, int threads, F&& work) {
  std::atomic<std::size_t> cursor{0};
  auto run = [&] {
    for (std::size_t i; (i = cursor++) < n;) work(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads && static_cast<std::size_t>(t) < n; ++t) pool.emplace_back(run);
  run();
  for (auto& th : pool) th.join();
}

// An edge as seen from one of its ends: the key of the network left when `drop` is dropped at
// v, and a there. The same edge from its other end has the same network; a copy of v under a
// relabelling or the inversion gives the same key (network_key), and so does an edge v's
// automorphisms map onto this one (it leads to a copy of the same vertex).
// A network's key at v's point, with a to 1e-9 relative: a vertex's own network names the
// vertex (walk_closure), an edge's network names the edge at that end (edge_key).
template <int D>
std::string key_at(const ContactNetwork<D>& net, const WalkVertex<D>& v) {
  char a[32];
  std::snprintf(a, sizeof a, "%.9e", v.cfg.a);
  return network_key(net, v.cfg.shat, v.cfg.gamma) + "@" + a;
}

template <int D>
std::string edge_key(const WalkVertex<D>& v, const std::vector<int>& drop) {
  int released = 0;
  return key_at(drop_contacts<D>(v.net, drop, false, released), v);
}

// What expanding one vertex gives: the vertices its edges reach, in edge order, and the
// packing it is if no edge leaves it upwards.
template <int D>
struct Expansion {
  std::vector<WalkVertex<D>> reached;
  std::optional<Onset<D>> packing;
  std::vector<std::string> failures;
  long edges = 0, skipped = 0;
};

template <int D>
Expansion<D> expand_vertex(const WalkVertex<D>& v, const WalkParams& p, const std::set<std::string>& known) {
  Expansion<D> out;
  const auto up = edges_of(v, +1, p), down = edges_of(v, -1, p);
  if (up.empty()) {
    const Ascent<D> top = ascend(v, p, std::vector<int>{});
    if (top.status == AscentStatus::Jammed)
      out.packing = top.packing;
    else
      out.failures.push_back("a vertex no edge leaves upwards: " + to_string(top.status) + ": " + top.detail);
  }
  for (const auto* set : {&up, &down})
    for (const auto& e : *set) {
      if (!known.empty() && known.count(edge_key(v, e.drop))) {  // empty: each_edge_once off
        ++out.skipped;
        continue;
      }
      ++out.edges;
      EdgeResult<D> r = follow_edge(v, e.drop, e.direction, p);
      if (r.status == EdgeStatus::Vertex)
        out.reached.push_back(std::move(r.at));
      else
        out.failures.push_back("an edge " + std::string(e.direction > 0 ? "up" : "down") + ": " +
                               to_string(r.status) + ": " + r.detail);
    }
  return out;
}

}  // namespace

template <int D>
Closure<D> walk_closure(const std::vector<Onset<D>>& start, const WalkParams& p, long max_packings,
                        int threads) {
  return walk_closure<D>(start, p, max_packings, threads, [](const WalkLevel&) {});
}

template <int D>
Closure<D> walk_closure(const std::vector<Onset<D>>& start, const WalkParams& p, long max_packings,
                        int threads, const std::function<void(const WalkLevel&)>& report) {
  p.validate();
  if (threads < 1) throw InvalidArgument("walk: threads must be >= 1");
  Closure<D> out;
  std::set<std::string> seen;
  const auto full = [&] {
    return max_packings > 0 && static_cast<long>(out.packings.size()) >= max_packings;
  };
  auto add = [&](const Onset<D>& on, int depth) {
    if (full()) return;
    std::string key = network_key(on.net, on.cfg.shat, on.cfg.gamma);
    if (!seen.insert(key).second) return;
    out.packings.push_back(on);
    out.keys.push_back(std::move(key));
    out.depth.push_back(depth);
  };
  if (!p.all_vertices) {
    // Jammed packings closed under neighbours (down one edge, up every rising edge).
    for (const auto& on : start) add(on, 0);
    std::size_t next = 0;
    for (int level = 0; next < out.packings.size() && !full(); ++level) {
      const std::size_t end = out.packings.size();
      std::vector<Neighbours<D>> found(end - next);
      parallel_for(end - next, threads, [&](std::size_t i) {
        try {
          found[i] = neighbours(out.packings[next + i], p);
        } catch (const NumericError& e) {
          found[i].failures.push_back(std::string("its vertex: ") + e.what());
        }
      });
      for (std::size_t i = next; i < end; ++i) {
        const auto& nb = found[i - next];
        ++out.expanded;
        out.edges_down += nb.edges_down, out.climbs += nb.climbs;
        for (const auto& f : nb.failures) out.failures.push_back("packing " + std::to_string(i) + ": " + f);
        for (const auto& q : nb.packings) add(q, level + 1);
      }
      next = end;
    }
    out.closed = next == out.packings.size();
    return out;
  }
  // Every vertex of the feasible set's edge graph at this gamma, breadth first from the
  // packings' vertices, every edge followed in both directions; the packings are the vertices
  // that no edge leaves upwards. A vertex is known by its network and a (to 1e-9 relative).
  std::set<std::string> known;
  std::vector<WalkVertex<D>> level_now;
  // Each edge once: when an edge is followed to a vertex, its key there (edge_key) is recorded
  // and that vertex's expansion skips it. A level is expanded in chunks of a fixed size, each
  // merged before the next, so that edges within a level are skipped too; the set of edges
  // followed still does not depend on the thread count.
  constexpr std::size_t kChunk = 64;
  std::set<std::string> followed;
  auto vertex_key = [](const WalkVertex<D>& v) { return key_at(v.net, v); };
  for (const auto& on : start) {
    WalkVertex<D> v = walk_vertex<D>(on.cfg, on.net, p.lu, p.singular_tol);
    if (known.insert(vertex_key(v)).second) level_now.push_back(std::move(v));
  }
  for (int level = 0; !level_now.empty() && !full(); ++level) {
    std::vector<WalkVertex<D>> level_next;
    for (std::size_t c0 = 0; c0 < level_now.size(); c0 += kChunk) {
      const std::size_t nc = std::min(kChunk, level_now.size() - c0);
      std::vector<Expansion<D>> ex(nc);
      parallel_for(nc, threads, [&](std::size_t i) {
        try {
          ex[i] = expand_vertex(level_now[c0 + i], p, followed);
        } catch (const NumericError& e) {
          ex[i].failures.push_back(std::string("a vertex: ") + e.what());
        }
      });
      for (std::size_t i = 0; i < nc; ++i) {
        ++out.expanded;
        out.edges_down += ex[i].edges, out.edges_skipped += ex[i].skipped;
        for (const auto& f : ex[i].failures) out.failures.push_back(f);
        if (ex[i].packing) add(*ex[i].packing, level);
        for (auto& w : ex[i].reached) {
          if (p.each_edge_once) followed.insert(edge_key(w, w.closed));
          if (known.insert(vertex_key(w)).second) level_next.push_back(std::move(w));
        }
      }
    }
    level_now = std::move(level_next);
    report({level + 1, static_cast<long>(known.size()), static_cast<long>(level_now.size()),
            static_cast<long>(out.packings.size())});
  }
  out.vertices = static_cast<long>(known.size());
  out.closed = level_now.empty();
  return out;
}

#define JAMFAM_INSTANTIATE(D)                                                                                \
  template WalkVertex<D> walk_vertex(const Configuration<D>&, const ContactNetwork<D>&, LuBackend, double);  \
  template EdgeResult<D> follow_edge(const WalkVertex<D>&, int, int, const WalkParams&);                     \
  template EdgeResult<D> follow_edge(const WalkVertex<D>&, const std::vector<int>&, int, const WalkParams&); \
  template std::vector<WalkEdge> edges_of(const WalkVertex<D>&, int, const WalkParams&);                     \
  template Ascent<D> ascend(const WalkVertex<D>&, const WalkParams&, const std::vector<int>&);               \
  template Ascent<D> ascend(const WalkVertex<D>&, const WalkParams&, int);                                   \
  template Neighbours<D> neighbours(const Onset<D>&, const WalkParams&);                                     \
  template Closure<D> walk_closure(const std::vector<Onset<D>>&, const WalkParams&, long, int);              \
  template Closure<D> walk_closure(const std::vector<Onset<D>>&, const WalkParams&, long, int,               \
                                   const std::function<void(const WalkLevel&)>&);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam
