#include "walk.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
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

// The smallest gap g = |r| - sigma (units of L) over the pairs of backbone particles that are
// not active, and over the pairs with a rattler; with the backbone pair that has it.
template <int D>
struct GapScan {
  double backbone = INFINITY, backbone_rel = INFINITY;  // g, and g / sigma
  int i = -1, j = -1;
  IVec<D> n{};
  double rattler = INFINITY;  // smallest g over pairs with a rattler
};

template <int D>
GapScan<D> scan_gaps(const Configuration<D>& c, const ContactNetwork<D>& net) {
  std::set<PairKey<D>> active;
  for (const auto& k : net.contacts) active.insert(pair_key<D>(k.i, k.j, k.n));
  const Cell<D> cell = c.cell();
  GapScan<D> s;
  // Pairs within 1.5 sigma: nothing farther can close within one step (max_step 2e-2 in a).
  const auto pairs = all_image_pairs<D>(cell, c.x, [&](int i, int j) { return 1.5 * c.sigma(i, j); });
  for (const auto& q : pairs) {
    if (q.i == q.j && q.n == IVec<D>{}) continue;
    const double sig = c.sigma(q.i, q.j), g = q.r.norm() - sig;
    if (net.rattler[q.i] || net.rattler[q.j]) {
      s.rattler = std::min(s.rattler, g);
      continue;
    }
    if (active.count(pair_key<D>(q.i, q.j, q.n))) continue;
    if (g < s.backbone) s.backbone = g, s.backbone_rel = g / sig, s.i = q.i, s.j = q.j, s.n = q.n;
  }
  return s;
}

// The network without the contacts in `drop`, and with every particle left with D contacts
// or fewer released as a rattler (its remaining contacts dropped too, recursively).
template <int D>
ContactNetwork<D> drop_contacts(const ContactNetwork<D>& net, const std::vector<int>& drop, int& released) {
  ContactNetwork<D> e = net;
  e.contacts.clear();
  for (int c = 0; c < static_cast<int>(net.contacts.size()); ++c)
    if (std::find(drop.begin(), drop.end(), c) == drop.end()) e.contacts.push_back(net.contacts[c]);
  released = 0;
  for (;;) {
    std::vector<int> z(e.N, 0);
    for (const auto& k : e.contacts) ++z[k.i], ++z[k.j];
    int r = -1;
    for (int i = 0; i < e.N && r < 0; ++i)
      if (!e.rattler[i] && z[i] <= D) r = i;
    if (r < 0) return e;
    e.rattler[r] = 1, ++released;
    std::erase_if(e.contacts, [&](const Contact<D>& k) { return k.i == r || k.j == r; });
  }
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

  // The unit tangent at c on the side of `prev` (t . prev > 0). False if singular.
  bool tangent(const Configuration<D>& c, const Eigen::VectorXd& prev, Eigen::VectorXd& t) {
    if (!factor(c, prev)) return false;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n());
    rhs[n() - 1] = 1.0;
    if (lu_.solve(rhs, t) != LuStatus::Ok || !t.allFinite() || t.norm() == 0.0) return false;
    t.normalize();
    if (t.dot(prev) < 0.0) t = -t;
    return true;
  }
  // The point h along t from c, corrected onto the curve: Newton iterations, or -1 if failed.
  int step(const Configuration<D>& c, const Eigen::VectorXd& t, double h, Configuration<D>& out) {
    const Eigen::VectorXd up = sys_.pack(c.x, c.a) + h * t;
    Eigen::VectorXd u = up;
    out = c;
    const Cell<D> cell = c.cell();
    for (int it = 0; it <= p_.corrector.max_iterations; ++it) {
      sys_.unpack(u, out.x, out.a);
      const Eigen::VectorXd g = sys_.residual(cell, out.x, out.a);
      const double err = g.size() ? g.cwiseAbs().maxCoeff() : 0.0;
      const double along = t.dot(u - up);
      if (!std::isfinite(err) || !(out.a > 0.0)) return -1;
      if (err <= p_.corrector.residual_tol && std::abs(along) <= 1e-15 * c.L) return it;
      if (it == p_.corrector.max_iterations || !factor(out, t)) return -1;
      Eigen::VectorXd F(n());
      F.head(n() - 1) = g;
      F[n() - 1] = along;
      Eigen::VectorXd du;
      if (lu_.solve(-F, du) != LuStatus::Ok || !du.allFinite()) return -1;
      if (du.cwiseAbs().maxCoeff() > p_.corrector.max_step * c.L) return -1;
      u += du;
    }
    return -1;
  }

 private:
  bool factor(const Configuration<D>& c, const Eigen::VectorXd& w) {
    const Eigen::SparseMatrix<double> A = with_row(sys_.jacobian(c.cell(), c.x, c.a), w);
    if (!analysed_ || A.nonZeros() != nnz_) {  // the extra row's pattern can change
      if (lu_.analyse(A) != LuStatus::Ok) return false;
      analysed_ = true, nnz_ = A.nonZeros();
    }
    return lu_.factorise(A) == LuStatus::Ok && lu_.rcond() > 1e-15;
  }
  ContactSystem<D> sys_;
  const WalkParams& p_;
  SparseLU lu_;
  bool analysed_ = false;
  Eigen::Index nnz_ = 0;
};

}  // namespace

template <int D>
WalkVertex<D> walk_vertex(const Configuration<D>& cfg, const ContactNetwork<D>& net, LuBackend lu) {
  const ContactSystem<D> sys(net, cfg.shat);
  if (sys.n_unknowns() != sys.n_equations())
    throw NumericError("walk: the network is not square (" + std::to_string(sys.n_equations()) +
                       " contacts, " + std::to_string(sys.n_unknowns()) + " unknowns)");
  const Eigen::SparseMatrix<double> J = sys.jacobian(cfg.cell(), cfg.x, cfg.a);
  SparseLU f(lu);
  Eigen::VectorXd y;
  if (f.analyse(J) != LuStatus::Ok || f.factorise(J) != LuStatus::Ok || !(f.rcond() > 1e-15) ||
      f.solve(sys.self_stress_rhs(cfg.cell(), cfg.a), y, true) != LuStatus::Ok || !y.allFinite())
    throw NumericError("walk: the contact Jacobian is singular at the vertex");
  WalkVertex<D> v;
  v.cfg = cfg;
  v.net = net;
  v.f.assign(y.data(), y.data() + y.size());
  for (std::size_t k = 0; k < v.net.contacts.size(); ++k) v.net.contacts[k].force = v.f[k];
  return v;
}

namespace {
// The vertex where a rattler's cage closes (lo: the last point where it fits, placed): the
// rattler whose (D+1)-th smallest gap to the backbone is smallest joins the backbone with
// those D + 1 contacts (the network is square again), Newton puts it there exactly.
template <int D>
EdgeResult<D> cage_vertex(const Configuration<D>& lo, const ContactNetwork<D>& e, const WalkParams& p,
                          EdgeResult<D>& out) {
  const auto pairs = all_image_pairs<D>(lo.cell(), lo.x, [&](int i, int j) { return 1.5 * lo.sigma(i, j); });
  int best = -1;
  double best_gap = INFINITY;
  std::vector<Contact<D>> best_contacts;
  for (int r = 0; r < e.N; ++r) {
    if (!e.rattler[r]) continue;
    std::vector<std::pair<double, Contact<D>>> near;
    for (const auto& q : pairs) {
      if (q.i == q.j) continue;
      const int other = q.i == r ? q.j : (q.j == r ? q.i : -1);
      if (other < 0 || e.rattler[other]) continue;
      near.push_back({q.r.norm() - lo.sigma(q.i, q.j), Contact<D>{q.i, q.j, q.n, 0.0}});
    }
    if (static_cast<int>(near.size()) < D + 1) continue;
    std::sort(near.begin(), near.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    if (near[D].first < best_gap) {
      best_gap = near[D].first, best = r;
      best_contacts.clear();
      for (int k = 0; k <= D; ++k) best_contacts.push_back(near[k].second);
    }
  }
  out.status = EdgeStatus::RattlerCage;
  if (best < 0) {
    out.detail = "a rattler's cage closed but no rattler has D + 1 backbone neighbours";
    return out;
  }
  ContactNetwork<D> plus = e;
  plus.rattler[best] = 0;
  const int first = static_cast<int>(plus.contacts.size());
  for (const auto& c : best_contacts) plus.contacts.push_back(c);
  const auto nr = newton_onset(lo, plus, p.corrector);
  if (nr.status != NewtonStatus::Converged) {
    out.detail = "Newton at the closed cage of rattler " + std::to_string(best) + ": " + to_string(nr.status);
    return out;
  }
  Configuration<D> at = lo;
  at.x = nr.x, at.a = nr.a;
  const GapScan<D> sv = scan_gaps(at, plus);
  if (sv.backbone_rel < p.coincide_gap) {
    out.status = EdgeStatus::Coincident;
    out.detail = "rattler " + std::to_string(best) + " caged while another pair closes";
    return out;
  }
  if (sv.rattler < 0.0 && !settle_rattlers(at, plus, p.rattler_fire, p.rattler_skin, p.rattler_margin)) {
    out.detail = "another rattler does not fit where rattler " + std::to_string(best) + " is caged";
    return out;
  }
  try {
    out.at = walk_vertex<D>(at, plus, p.lu);
  } catch (const NumericError& err) {
    out.status = EdgeStatus::Failure;
    out.detail = err.what();
    return out;
  }
  out.at.closed = first;
  out.status = EdgeStatus::Vertex;
  out.detail = "rattler " + std::to_string(best) + " caged (joins the backbone)";
  return out;
}
}  // namespace

template <int D>
EdgeResult<D> follow_edge(const WalkVertex<D>& v, int drop, int direction, const WalkParams& p) {
  EdgeResult<D> out;
  const auto fail = [&](EdgeStatus s, std::string why) {
    out.status = s;
    out.detail = std::move(why);
    return out;
  };
  if (drop < 0 || drop >= static_cast<int>(v.net.contacts.size()) || (direction != 1 && direction != -1))
    throw InvalidArgument("follow_edge: drop must index a contact and direction be +1 or -1");
  const ContactNetwork<D> e = drop_contacts<D>(v.net, {drop}, out.released);
  EdgeCurve<D> curve(e, p, v.cfg.shat);
  if (!curve.square_minus_one())
    return fail(EdgeStatus::Failure, "the edge network is not one contact short");
  Configuration<D> cur = v.cfg;
  const double a0 = v.cfg.a;
  double h = p.initial_step * a0;  // arclength step (units of L)
  // The first tangent leaves with a moving in `direction`; later ones keep their orientation.
  Eigen::VectorXd t = Eigen::VectorXd::Zero(curve.n());
  t[curve.n() - 1] = direction;
  if (!curve.tangent(cur, t, t)) return fail(EdgeStatus::Failure, "singular edge Jacobian at the vertex");
  if (t[curve.n() - 1] * direction <= 0.0) return fail(EdgeStatus::Failure, "the edge does not move a");
  // Rattlers: the edge's own (released ones included) re-placed when a pair with one overlaps.
  auto place_rattlers = [&](Configuration<D>& c, double g_rattler) {
    if (!(g_rattler < 0.0)) return true;
    return settle_rattlers(c, e, p.rattler_fire, p.rattler_skin, p.rattler_margin);
  };
  Configuration<D> next;
  for (long step = 0;; ++step) {
    if (step >= p.max_steps) return fail(EdgeStatus::Failure, "max_steps along the edge");
    const int its = curve.step(cur, t, h, next);
    if (its < 0) {
      h *= 0.5;
      if (h < p.min_step * a0) return fail(EdgeStatus::Failure, "steps shrank below min_step");
      continue;
    }
    Eigen::VectorXd tn;
    if (!curve.tangent(next, t, tn)) return fail(EdgeStatus::Failure, "singular edge Jacobian");
    // Climbing: a maximum of a along the edge before any pair closes ends the climb there.
    if (direction > 0 && tn[curve.n() - 1] <= 0.0)
      return fail(EdgeStatus::Extremum,
                  "a reached a maximum along the edge at a = " + std::to_string(next.a));
    GapScan<D> s = scan_gaps(next, e);
    if (!place_rattlers(next, s.rattler)) {
      // A rattler's cage closed within this step: bracket where (it still fits at lo), then
      // the vertex where it touches D + 1 backbone particles and joins the backbone.
      double s_lo = 0.0, s_hi = h;
      Configuration<D> lo = cur;
      for (int it = 0; it < 60 && s_hi - s_lo > p.locate_tol * a0; ++it) {
        const double sm = 0.5 * (s_lo + s_hi);
        Configuration<D> mid;
        if (curve.step(cur, t, sm, mid) < 0) break;
        if (place_rattlers(mid, scan_gaps(mid, e).rattler))
          lo = mid, s_lo = sm;
        else
          s_hi = sm;
      }
      return cage_vertex(lo, e, p, out);
    }
    if (s.backbone >= 0.0) {
      cur = next, t = tn;
      ++out.steps;
      if (its <= 3) h = std::min(p.max_step * a0, h * p.step_grow);
      continue;
    }
    // A pair closed within this step: bracket the first crossing in arclength from cur.
    double s_lo = 0.0, s_hi = h;
    Configuration<D> lo = cur, hi = next;
    GapScan<D> shi = s;
    for (int it = 0; it < 200 && s_hi - s_lo > p.locate_tol * a0; ++it) {
      const double sm = 0.5 * (s_lo + s_hi);
      Configuration<D> mid;
      if (curve.step(cur, t, sm, mid) < 0) break;
      const GapScan<D> smid = scan_gaps(mid, e);
      if (smid.backbone < 0.0)
        hi = mid, shi = smid, s_hi = sm;
      else
        lo = mid, s_lo = sm;
    }
    // The vertex: Newton on the square network E + the closing pair, from lo.
    ContactNetwork<D> plus = e;
    plus.contacts.push_back({shi.i, shi.j, shi.n, 0.0});
    const auto nr = newton_onset(lo, plus, p.corrector);
    if (nr.status != NewtonStatus::Converged)
      return fail(EdgeStatus::Failure, "Newton on the vertex network: " + to_string(nr.status));
    Configuration<D> at = lo;
    at.x = nr.x, at.a = nr.a;
    if (out.steps == 0 && std::abs(at.a - a0) <= p.locate_tol * a0)
      return fail(EdgeStatus::Failure, "the dropped pair does not open in this direction");
    const GapScan<D> sv = scan_gaps(at, plus);
    if (sv.backbone_rel < p.coincide_gap)
      return fail(EdgeStatus::Coincident, "pairs (" + std::to_string(shi.i) + "," + std::to_string(shi.j) +
                                              ") and (" + std::to_string(sv.i) + "," + std::to_string(sv.j) +
                                              ") close at once (a hyperstatic vertex)");
    if (!place_rattlers(at, sv.rattler))
      return fail(EdgeStatus::RattlerCage, "a rattler does not fit at the vertex");
    try {
      out.at = walk_vertex<D>(at, plus, p.lu);
    } catch (const NumericError& err) {
      return fail(EdgeStatus::Failure, err.what());
    }
    out.at.closed = static_cast<int>(plus.contacts.size()) - 1;
    out.status = EdgeStatus::Vertex;
    out.detail = "pair (" + std::to_string(shi.i) + "," + std::to_string(shi.j) + ") closed";
    return out;
  }
}

template <int D>
Ascent<D> ascend(const WalkVertex<D>& v0, const WalkParams& p, int first) {
  Ascent<D> out;
  WalkVertex<D> v = v0;
  int drop = first;
  for (;;) {
    if (drop < 0) {
      // Dantzig's rule: the steepest rising edge (da/ds = -lambda_k at unit opening rate).
      double fmin = INFINITY;
      for (int k = 0; k < static_cast<int>(v.f.size()); ++k)
        if (v.f[k] < fmin) fmin = v.f[k], drop = k;
      if (fmin > p.multiplier_tol) {
        const auto on = exact_onset(v.cfg, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
        out.packing = on;
        out.status = on.cert.certified ? AscentStatus::Jammed : AscentStatus::Uncertified;
        if (!on.cert.certified) out.detail = on.cert.reason;
        return out;
      }
      if (fmin >= -p.multiplier_tol) {
        out.status = AscentStatus::ZeroMultiplier;
        out.detail = "a zero multiplier and no negative one";
        return out;
      }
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
    drop = -1;
  }
}

template <int D>
Neighbours<D> neighbours(const Onset<D>& packing, const WalkParams& p) {
  p.validate();
  Neighbours<D> out;
  const WalkVertex<D> v = walk_vertex<D>(packing.cfg, packing.net, p.lu);
  for (int k = 0; k < static_cast<int>(v.f.size()); ++k) {
    const EdgeResult<D> down = follow_edge(v, k, -1, p);
    ++out.edges_down;
    if (down.status != EdgeStatus::Vertex) {
      out.failures.push_back("edge " + std::to_string(k) + " down: " + to_string(down.status) + ": " +
                             down.detail);
      continue;
    }
    const WalkVertex<D>& q = down.at;
    for (int m = 0; m < static_cast<int>(q.f.size()); ++m) {
      if (m == q.closed || !(q.f[m] < -p.multiplier_tol)) continue;
      const Ascent<D> up = ascend(q, p, m);
      ++out.climbs;
      if (up.status == AscentStatus::Jammed)
        out.packings.push_back(up.packing);
      else
        out.failures.push_back("edge " + std::to_string(k) + " down, " + std::to_string(m) +
                               " up: " + to_string(up.status) + ": " + up.detail);
    }
  }
  return out;
}

template <int D>
Closure<D> walk_closure(const std::vector<Onset<D>>& start, const WalkParams& p, long max_packings,
                        int threads) {
  p.validate();
  if (threads < 1) throw InvalidArgument("walk: threads must be >= 1");
  Closure<D> out;
  std::set<std::string> seen;
  auto add = [&](const Onset<D>& on, int depth) {
    if (max_packings > 0 && static_cast<long>(out.packings.size()) >= max_packings) return;
    std::string key = network_key(on.net, on.cfg.shat, on.cfg.gamma);
    if (!seen.insert(key).second) return;
    out.packings.push_back(on);
    out.keys.push_back(std::move(key));
    out.depth.push_back(depth);
  };
  for (const auto& on : start) add(on, 0);
  std::size_t next = 0;
  for (int level = 0; next < out.packings.size(); ++level) {
    const std::size_t end = out.packings.size();
    std::vector<Neighbours<D>> found(end - next);
    std::atomic<std::size_t> cursor{next};
    auto work = [&] {
      for (std::size_t i; (i = cursor++) < end;) {
        const Onset<D>& on = out.packings[i];
        if (on.cert.hyperstatic) continue;
        try {
          found[i - next] = neighbours(on, p);
        } catch (const NumericError& e) {
          found[i - next].failures.push_back(std::string("its vertex: ") + e.what());
        }
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& th : pool) th.join();
    for (std::size_t i = next; i < end; ++i) {
      const auto& nb = found[i - next];
      if (!out.packings[i].cert.hyperstatic) ++out.expanded;
      out.edges_down += nb.edges_down, out.climbs += nb.climbs;
      for (const auto& f : nb.failures) out.failures.push_back("packing " + std::to_string(i) + ": " + f);
      for (const auto& q : nb.packings) add(q, level + 1);
    }
    next = end;
    if (max_packings > 0 && static_cast<long>(out.packings.size()) >= max_packings) break;
  }
  out.closed = next == out.packings.size();
  return out;
}

#define JAMFAM_INSTANTIATE(D)                                                                       \
  template WalkVertex<D> walk_vertex(const Configuration<D>&, const ContactNetwork<D>&, LuBackend); \
  template EdgeResult<D> follow_edge(const WalkVertex<D>&, int, int, const WalkParams&);            \
  template Ascent<D> ascend(const WalkVertex<D>&, const WalkParams&, int);                          \
  template Neighbours<D> neighbours(const Onset<D>&, const WalkParams&);                            \
  template Closure<D> walk_closure(const std::vector<Onset<D>>&, const WalkParams&, long, int);
JAMFAM_INSTANTIATE(2)
JAMFAM_INSTANTIATE(3)
#undef JAMFAM_INSTANTIATE

}  // namespace jamfam
