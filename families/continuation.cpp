#include "continuation.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/network/sparse_lu.hpp"
#include "jamfam/protocols/protocol.hpp"

namespace jamfam {

bool is_failure_end(const std::string& stored) {
  for (EndType e : {EndType::NewtonFailure, EndType::RankLoss})
    if (stored == to_string(e)) return true;
  return false;
}

bool is_graph_vertex(const std::string& stored_end, const std::string& detail) {
  return stored_end == to_string(EndType::NewContact) ||
         (stored_end == to_string(EndType::RattlerCage) && detail.rfind("rattler", 0) == 0 &&
          detail.find(" caged by (") != std::string::npos);
}

std::string to_string(EndType e) {
  switch (e) {
    case EndType::ForceZero:
      return "force-zero";
    case EndType::NewContact:
      return "new-contact";
    case EndType::RattlerCage:
      return "rattler-cage";
    case EndType::Period:
      return "period";
    case EndType::NewtonFailure:
      return "newton-failure";
    case EndType::RankLoss:
      return "rank-loss";
  }
  return "?";
}

namespace {

// A solution of the family's contact system g(x, a; gamma) = 0: the configuration, its
// self-stress f (P = 1) and, at accepted points and ends, the tangent t = du/dgamma. `id`
// names it for the factorisation (each solution the corrector returns gets a new one).
template <int D>
struct Point {
  Configuration<D> c;
  Eigen::VectorXd f, t;
  long id = -1;
};

// The numeric LU of the contact Jacobian J and the solution it belongs to. One LU object
// serves the branch: KLU's refactorisation keeps the pivot order of the first factorisation,
// so every J is factorised with the same pivots (reproducible round-off) on one symbolic
// analysis. Whoever needs J at a solution asks for it (at()); it is refactorised only when it
// belongs elsewhere, so nothing is restored by hand after a search.
template <int D>
class Factorisation {
 public:
  Factorisation(const ContactSystem<D>& sys, const ContinuationParams& p) : sys_(sys), p_(p), lu_(p.lu) {}
  // Factorise J at c and record it as belonging to solution `id` (-1: an iterate). False if
  // J is numerically singular (rcond <= rcond_min).
  bool factorise(const Configuration<D>& c, long id) {
    const auto J = sys_.jacobian(c.cell(), c.x, c.a);
    id_ = kNowhere;
    if (!analysed_) {
      if (lu_.analyse(J) != LuStatus::Ok) return false;
      analysed_ = true;
    }
    if (lu_.factorise(J) != LuStatus::Ok || !(lu_.rcond() > p_.rcond_min)) return false;
    id_ = id;
    return true;
  }
  bool at(const Point<D>& pt) { return (id_ == pt.id && pt.id >= 0) || factorise(pt.c, pt.id); }
  bool factorised() const { return id_ != kNowhere; }
  // Solves J u = b (transpose: J^T u = b) with the current factorisation.
  bool solve(const Eigen::VectorXd& b, Eigen::VectorXd& u, bool transpose = false) const {
    return lu_.solve(b, u, transpose) == LuStatus::Ok && u.allFinite();
  }

 private:
  static constexpr long kNowhere = -2;
  const ContactSystem<D>& sys_;
  const ContinuationParams& p_;
  SparseLU lu_;
  bool analysed_ = false;
  long id_ = kNowhere;
};

// Gaps r/sigma - 1 of the non-contact image pairs, for the gap events. Watches every pair
// within candidate_reach sigma, rebuilt as ContinuationParams::candidate_* says (why that
// suffices is written there).
template <int D>
class GapWatch {
 public:
  struct Gap {
    double gap;
    int i, j;
    IVec<D> n;
  };
  GapWatch(const ContactNetwork<D>& net, const ContinuationParams& p) : net_(net), p_(p) {
    for (const auto& ct : net.contacts) {
      contacts_.insert({ct.i, ct.j, ct.n});
      IVec<D> m;
      for (int k = 0; k < D; ++k) m[k] = -ct.n[k];
      contacts_.insert({ct.j, ct.i, m});
    }
  }
  void refresh(const Configuration<D>& c, bool force) {
    if (!force && std::abs(c.gamma - built_gamma_) < p_.candidate_gamma && age_ < p_.candidate_steps &&
        !moved(c)) {
      ++age_;
      return;
    }
    cands_.clear();
    const auto reach = [&](int i, int j) { return c.sigma(i, j) * p_.candidate_reach; };
    const double shat_max = *std::max_element(c.shat.begin(), c.shat.end());
    const auto pairs = image_pairs<D>(c.cell(), c.x, reach, c.a * shat_max * p_.candidate_reach);
    for (const auto& q : pairs)
      if (q.i != q.j && !contacts_.count({q.i, q.j, q.n})) cands_.push_back({q.i, q.j, q.n});
    built_gamma_ = c.gamma;
    built_a_ = c.a;
    x_built_ = c.x;
    age_ = 0;
  }
  // Every watched pair with a rattler (rattler_pairs) or without, whose gap is below `below`.
  std::vector<Gap> gaps_below(const Configuration<D>& c, bool rattler_pairs, double below) {
    refresh(c, false);
    std::vector<Gap> out;
    const Cell<D> cell = c.cell();
    for (const auto& q : cands_) {
      if ((net_.rattler[q.i] || net_.rattler[q.j]) != rattler_pairs) continue;
      const double g = (c.x[q.j] - c.x[q.i] + cell.lattice(q.n)).norm() / c.sigma(q.i, q.j) - 1.0;
      if (g < below) out.push_back({g, q.i, q.j, q.n});
    }
    return out;
  }
  // Whether a pair outside the list may have closed: a Verlet-skin test. A pair left out was
  // farther than reach sigma at the build; it can touch only once twice the largest particle
  // displacement plus the image shift |d gamma| L (an image with |n_y| = 1; the cell is wider
  // than the reach) exceeds the margin (reach - 1) sigma_min less what the diameters grew.
  // Rattlers re-placed in their cages move far less, so a placement skips the full image
  // search (at N = 128 that search after every placement was 27% of a step). At N >~ 100 it
  // also rebuilds before candidate_gamma, which assumed sigma >~ 0.17 L.
  bool moved(const Configuration<D>& c) const {
    if (x_built_.size() != c.x.size()) return true;
    double d2 = 0.0;
    for (std::size_t k = 0; k < c.x.size(); ++k) d2 = std::max(d2, (c.x[k] - x_built_[k]).squaredNorm());
    const double shat_min = *std::min_element(c.shat.begin(), c.shat.end());
    const double margin = shat_min * ((p_.candidate_reach - 1.0) * built_a_ - std::max(0.0, c.a - built_a_));
    return 2.0 * std::sqrt(d2) + std::abs(c.gamma - built_gamma_) * c.L >= margin;
  }
  // The smallest gap below 0.5 (else {0.5, -1, -1}) among pairs with a rattler
  // (rattler_pairs) or among backbone-backbone pairs.
  Gap min_gap(const Configuration<D>& c, bool rattler_pairs) {
    refresh(c, false);
    Gap best{0.5, -1, -1, {}};
    const Cell<D> cell = c.cell();
    for (const auto& q : cands_) {
      const bool rat = net_.rattler[q.i] || net_.rattler[q.j];
      if (rat != rattler_pairs) continue;
      const Vec<D> r = c.x[q.j] - c.x[q.i] + cell.lattice(q.n);
      const double g = r.norm() / c.sigma(q.i, q.j) - 1.0;
      if (g < best.gap) best = {g, q.i, q.j, q.n};
    }
    return best;
  }

 private:
  struct Cand {
    int i, j;
    IVec<D> n;
  };
  const ContactNetwork<D>& net_;
  const ContinuationParams& p_;
  std::set<std::tuple<int, int, IVec<D>>> contacts_;  // both orientations
  std::vector<Cand> cands_;
  double built_gamma_ = NAN, built_a_ = NAN;
  std::vector<Vec<D>> x_built_;
  long age_ = 0;
};

// Step control: the next |d gamma|, halved after a failed step, longer after an easy one.
struct StepControl {
  const ContinuationParams& p;
  double h;
  explicit StepControl(const ContinuationParams& pp) : p(pp), h(pp.initial_step) {}
  // Halve; false if the step would fall below min_step (the caller then fails).
  bool halve_or_fail() {
    if (h * 0.5 < p.min_step) return false;
    h *= 0.5;
    return true;
  }
  // After an accepted step that took `its` corrector iterations.
  void accepted(long its) {
    if (its <= 2)
      h = std::min(h * p.step_grow, p.max_step);
    else if (its >= 5)
      h = std::max(h * 0.5, p.min_step);
  }
};

// An end located by an event: its type, the point, and what happened there.
template <int D>
struct EventHit {
  EndType type;
  Point<D> at;
  std::string detail;
};

// A closing cage: rattlers `moving` (a cluster joined by nearly touching pairs) and the
// pairs `pairs` (i, j, image n, r = x_j - x_i + lattice(n)), D |moving| + 1 of them, each with
// at least one end in the cluster.
template <int D>
struct CageCluster {
  std::vector<int> moving;
  std::vector<std::tuple<int, int, IVec<D>>> pairs;
};
// The positions of the cluster where every pair has the same relative gap s (r / sigma - 1 =
// s), by Newton on (positions, s) from c's positions, the rest of c held: the largest
// common clearance of the cage there; s = 0 is where it closes. Writes the positions into c.
// False if Newton did not converge to 1e-15 or the system is singular.
template <int D>
bool equal_gap_point(const CageCluster<D>& cg, Configuration<D>& c, double& s) {
  const int m = static_cast<int>(cg.moving.size()), n = D * m + 1;
  std::map<int, int> slot;
  for (int k = 0; k < m; ++k) slot[cg.moving[static_cast<std::size_t>(k)]] = k;
  const Cell<D> cell = c.cell();
  const auto rvec = [&](const auto& pr) {
    const auto& [i, j, im] = pr;
    return Vec<D>(c.x[j] - c.x[i] + cell.lattice(im));
  };
  s = 0.0;
  for (const auto& pr : cg.pairs)
    s += (rvec(pr).norm() / c.sigma(std::get<0>(pr), std::get<1>(pr)) - 1.0) / n;
  for (int it = 0; it < 50; ++it) {
    Eigen::VectorXd F(n);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, n);
    for (int k = 0; k < n; ++k) {
      const auto& pr = cg.pairs[static_cast<std::size_t>(k)];
      const int i = std::get<0>(pr), j = std::get<1>(pr);
      const Vec<D> r = rvec(pr);
      const double sig = c.sigma(i, j), rn = r.norm();
      F[k] = rn / sig - 1.0 - s;
      const Vec<D> dr = r / (rn * sig);  // d (r / sigma) / d x_j
      if (slot.count(j)) J.row(k).segment<D>(D * slot[j]) += dr.transpose();
      if (slot.count(i)) J.row(k).segment<D>(D * slot[i]) -= dr.transpose();
      J(k, n - 1) = -1.0;
    }
    if (F.cwiseAbs().maxCoeff() <= 1e-15) return true;
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(J);
    if (lu.rank() < n) return false;
    const Eigen::VectorXd dz = lu.solve(F);
    for (int k = 0; k < m; ++k) c.x[cg.moving[static_cast<std::size_t>(k)]] -= dz.segment<D>(D * k);
    s -= dz[n - 1];
    if (!dz.allFinite()) return false;
  }
  return false;
}

template <int D>
class Tracer {
 public:
  Tracer(const ContactNetwork<D>& n, const std::vector<double>& shat, const ContinuationParams& pp)
      : p(pp), net(n), sys(n, shat), fac(sys, pp), watch(net, pp) {}

  const ContinuationParams& p;
  const ContactNetwork<D> net;
  const ContactSystem<D> sys;
  Factorisation<D> fac;
  GapWatch<D> watch;
  long newton_its = 0;

  enum class Solve { Ok, NoSolution, Singular };

  // Predictor: the point on the tangent of `from` at gamma.
  Eigen::VectorXd predict(const Point<D>& from, double gamma) const {
    return sys.pack(from.c.x, from.c.a) + (gamma - from.c.gamma) * from.t;
  }
  // Corrector at gamma from the predictor u (rattlers and the cell copied from `like`):
  // chord iterations with the factorisation as it stands (the latest solution of this
  // search: steps are small, so the chord converges linearly and fast), Newton from the
  // iterate where the residual stops halving. A converged point is polished to round-off,
  // J is factorised there and its self-stress solved: one factorisation per step, not one
  // per iteration. NoSolution: no convergence in corrector.max_iterations, a jump larger
  // than corrector.max_step, or a singular J; Singular: the self-stress solve failed.
  Solve correct(double gamma, Eigen::VectorXd u, const Configuration<D>& like, Point<D>& out) {
    const NewtonParams& np = p.corrector;
    out = Point<D>{like, {}, {}, -1};
    out.c.gamma = gamma;
    sys.unpack(u, out.c.x, out.c.a);
    const Cell<D> cell = out.c.cell();
    double prev = INFINITY;
    bool newton = !fac.factorised();
    if (newton && !fac.factorise(out.c, -1)) return Solve::NoSolution;
    for (int it = 0; it <= np.max_iterations; ++it) {
      const Eigen::VectorXd g = sys.residual(cell, out.c.x, out.c.a);
      const double rn = g.cwiseAbs().maxCoeff();
      if (!std::isfinite(rn)) return Solve::NoSolution;
      if (rn <= np.residual_tol && (rn <= p.round_off || rn >= 0.5 * prev)) return finish_solution(out);
      if (it == np.max_iterations) return Solve::NoSolution;
      if (it > 0 && rn > 0.5 * prev && !newton) newton = true;  // chord too slow: Newton from here
      if (newton && !fac.factorise(out.c, -1)) return Solve::NoSolution;
      Eigen::VectorXd du;
      if (!fac.solve(g, du) || du.cwiseAbs().maxCoeff() > np.max_step) return Solve::NoSolution;
      u -= du;
      sys.unpack(u, out.c.x, out.c.a);
      prev = rn;
      ++newton_its;
    }
    return Solve::NoSolution;
  }
  // The family at gamma, predicted from the accepted point `cur`, the chord starting from
  // the factorisation at `chord_from` (cur, or the latest solution of a search).
  Solve solve_at(const Point<D>& cur, const Point<D>& chord_from, double gamma, Point<D>& out) {
    if (!fac.at(chord_from)) return Solve::NoSolution;
    return correct(gamma, predict(cur, gamma), cur.c, out);
  }
  // Tangent t = du/dgamma from J t = -dg/dgamma (J factorised at pt).
  bool tangent(Point<D>& pt) { return fac.at(pt) && fac.solve(-sys.dg_dgamma(pt.c.cell(), pt.c.x), pt.t); }
  // Re-places the rattlers of c inside their cages with the backbone frozen: a roomy margin
  // first (the rattler then stays clear for many steps), the exact criterion only if the
  // cage is that tight. False if they do not fit.
  bool place_rattlers(Configuration<D>& c) const {
    Configuration<D> moved = c;
    bool placed = settle_rattlers(moved, net, p.rattler_fire, p.rattler_skin, p.rattler_margin);
    if (!placed)
      moved = c, placed = settle_rattlers(moved, net, p.rattler_fire, p.rattler_skin, p.rattler_margin_tight);
    if (placed) c.x = moved.x;
    return placed;
  }
  // Whether a rattler overlaps at the trial point pt after it got a chance to find room in
  // its (changed) cage (place_rattlers).
  bool cage_closed(Point<D>& pt) {
    if (!(watch.min_gap(pt.c, true).gap < 0)) return false;
    if (!place_rattlers(pt.c)) return true;
    watch.refresh(pt.c, false);  // the rattlers moved: rebuilt if they moved far (GapWatch::moved)
    return watch.min_gap(pt.c, true).gap < 0;
  }
  FamilyPoint family_point(const Point<D>& pt, double min_gap_backbone) const {
    const Configuration<D>& c = pt.c;
    FamilyPoint fp{};
    fp.gamma = c.gamma;
    fp.phi = packing_fraction(D, c.shat, c.a, c.L);
    fp.dphi_dgamma = D * fp.phi * pt.t[pt.t.size() - 1] / c.a;
    ContactNetwork<D> withf = net;
    for (std::size_t k = 0; k < withf.contacts.size(); ++k) withf.contacts[k].force = pt.f[k];
    const Mat<D> S = network_stress(c, withf);
    const auto inv = stress_invariants<D>(S);
    fp.sxy_over_p = S(0, 1) / inv.pressure;
    fp.tau_over_p = inv.tau / inv.pressure;
    fp.min_force = pt.f.minCoeff();
    fp.min_gap = min_gap_backbone;
    return fp;
  }

  // Events (physics.md sec. 4), as BifurcationKit's: a continuous event has an event
  // function, > 0 on the family, whose zero is the end, located by the Illinois method; a
  // discrete event is a yes/no condition, located by bisection.
  struct ContinuousEvent {
    EndType type;
    std::function<double(const Point<D>&)> value;
  };
  ContinuousEvent force_zero() {
    // The smallest force (continuous; another contact may cross before the one that is
    // smallest at the far end of the step).
    return {EndType::ForceZero, [this](const Point<D>& pt) { return pt.f.minCoeff() - p.force_floor; }};
  }
  ContinuousEvent new_contact() {
    return {EndType::NewContact, [this](const Point<D>& pt) { return watch.min_gap(pt.c, false).gap; }};
  }
  // The root of ev between the accepted point cur (value v_cur > 0) and gamma_hi (value
  // v_hi <= 0): the last point on the valid side (value >= 0 to round-off), located to
  // event_tol in gamma or event_zero in value; nullopt if it was not.
  std::optional<Point<D>> locate(const ContinuousEvent& ev, const Point<D>& cur, double v_cur,
                                 double gamma_hi, double v_hi) {
    double lo = cur.c.gamma, flo = v_cur, hi = gamma_hi, fhi = v_hi;
    int side = 0;
    Point<D> last = cur, c;
    for (int it = 0;
         it < p.event_max_iterations && (std::abs(hi - lo) > p.event_tol || std::abs(flo) > p.event_zero);
         ++it) {
      if (std::abs(hi - lo) < p.round_off) break;  // the bracket is at round-off in gamma
      double m = hi - fhi * (hi - lo) / (fhi - flo);
      if (!(m > std::min(lo, hi) && m < std::max(lo, hi))) m = 0.5 * (lo + hi);
      if (solve_at(cur, last, m, c) != Solve::Ok) return std::nullopt;
      last = c;
      const double fm = ev.value(c);
      if (fm > 0) {
        lo = m, flo = fm;
        if (side == -1) fhi *= 0.5;
        side = -1;
      } else {
        hi = m, fhi = fm;
        if (side == +1) flo *= 0.5;
        side = +1;
      }
    }
    if (std::abs(hi - lo) > p.event_tol && std::abs(flo) > p.event_zero) return std::nullopt;
    Point<D> at;
    if (solve_at(cur, last, lo, at) != Solve::Ok) return std::nullopt;
    return at;
  }
  // RattlerCage, a discrete event ("the rattlers can be placed", exact margin): the last
  // point in [cur, gamma_hi] where they can, to event_tol, with the rattlers placed there.
  std::optional<Point<D>> locate_cage(const Point<D>& cur, double gamma_hi) {
    double lo = cur.c.gamma, hi = gamma_hi;
    Point<D> ok = cur, last = cur, c;
    while (std::abs(hi - lo) > p.event_tol) {
      const double m = 0.5 * (lo + hi);
      if (solve_at(cur, last, m, c) != Solve::Ok) return std::nullopt;
      last = c;
      if (settle_rattlers(c.c, net, p.rattler_fire, p.rattler_skin, p.rattler_margin_tight))
        lo = m, ok = c;
      else
        hi = m;
    }
    return ok;
  }

  // The first end between the accepted point cur (its family point fp_cur) and the trial
  // point nxt that crossed: every crossed event located, the nearest taken (a force zero
  // and a gap closing within event_coincide are one event, a contact swap at a hyperstatic
  // point, classified NewContact), and the rattlers placed at the end (if they no longer
  // fit, a cage closed first, and that is the end). nullopt if an event search failed.
  std::optional<EventHit<D>> first_end(const Point<D>& cur, const FamilyPoint& fp_cur, const Point<D>& nxt,
                                       double nxt_gap, bool crossed_force, bool crossed_gap,
                                       bool crossed_cage) {
    std::optional<EventHit<D>> best;
    const auto dist = [&](const Point<D>& pt) { return std::abs(pt.c.gamma - cur.c.gamma); };
    if (crossed_force) {
      const auto ev = force_zero();
      auto at = locate(ev, cur, fp_cur.min_force - p.force_floor, nxt.c.gamma, ev.value(nxt));
      if (!at) return std::nullopt;
      const auto cz = static_cast<std::size_t>(std::min_element(at->f.data(), at->f.data() + at->f.size()) -
                                               at->f.data());
      const auto& cc = net.contacts[cz];
      best = EventHit<D>{EndType::ForceZero, std::move(*at),
                         "contact (" + std::to_string(cc.i) + "," + std::to_string(cc.j) + ") force -> 0"};
    }
    if (crossed_gap) {
      auto at = locate(new_contact(), cur, fp_cur.min_gap, nxt.c.gamma, nxt_gap);
      if (!at) return std::nullopt;
      if (!best || dist(*at) < dist(best->at) + p.event_coincide) {
        const auto nc = watch.min_gap(at->c, false);  // the pair that closes
        best = EventHit<D>{EndType::NewContact, std::move(*at),
                           "new contact (" + std::to_string(nc.i) + "," + std::to_string(nc.j) + ")"};
      }
    }
    const auto cage_before = [&](double gamma_hi) {
      auto ok = locate_cage(cur, gamma_hi);
      if (!ok) return false;
      if (!best || dist(*ok) < dist(best->at))
        best = EventHit<D>{EndType::RattlerCage, *ok, "a rattler's cage closed"};
      return true;
    };
    if (crossed_cage && !cage_before(nxt.c.gamma)) return std::nullopt;
    // A force or gap end is located with the rattlers where they were at cur, and the
    // backbone has moved since: place them as at every accepted point.
    if (best && best->type != EndType::RattlerCage) {
      watch.refresh(best->at.c, true);
      if (watch.min_gap(best->at.c, true).gap < 0 && !place_rattlers(best->at.c) &&
          !cage_before(best->at.c.gamma))
        return std::nullopt;
    }
    return best;
  }

  // A rattler-cage end made exact (docs/families.md, "Rattler-cage vertices"). `end` is the
  // last point where the rattlers fit with the exact margin (to event_tol): the caged rattler
  // sits in what is left of its cage, its nearly touching pairs (relative gap < kCageNear)
  // closing. A cluster is a rattler, or rattlers touching each other so, with exactly
  // D |cluster| + 1 such pairs (D + 1 for one rattler). The cage closes where the cluster's
  // clearance s(gamma) (equal_gap_point, the backbone on the family) is zero: found by the
  // secant method along the family to |s| <= event_zero. There the cluster touches its cage on
  // every pair and balances with positive forces on all of them (the null vector of its
  // equilibrium matrix has one sign): the backbone with the cluster is one contact beyond
  // isostatic, a vertex explore expands. On success `end` becomes that point and the detail
  // names the cluster and its cage; else `end` is left as located and nullopt returned, with
  // the reason in `why`.
  std::optional<std::string> close_cage(const Point<D>& cur, Point<D>& end, int direction, std::string& why) {
    static constexpr double kCageNear = 1e-6;  // a margin-placed rattler rests at ~1e-9
    watch.refresh(end.c, true);
    const auto near = watch.gaps_below(end.c, true, kCageNear);
    // Clusters: rattlers joined by nearly touching rattler-rattler pairs (union-find).
    std::map<int, int> parent;
    const auto root = [&](int r) {
      while (parent.at(r) != r) r = parent[r] = parent[parent[r]];
      return r;
    };
    for (const auto& g : near)
      for (int q : {g.i, g.j})
        if (net.rattler[q]) parent.emplace(q, q);
    for (const auto& g : near)
      if (net.rattler[g.i] && net.rattler[g.j]) parent[root(g.i)] = root(g.j);
    std::map<int, CageCluster<D>> clusters;
    for (const auto& [r, pr] : parent) clusters[root(r)].moving.push_back(r);
    for (const auto& g : near) clusters[root(net.rattler[g.i] ? g.i : g.j)].pairs.emplace_back(g.i, g.j, g.n);
    std::optional<CageCluster<D>> cage;
    double s_best = INFINITY;
    for (const auto& [r0, cg] : clusters) {
      if (cg.pairs.size() != D * cg.moving.size() + 1) continue;
      Configuration<D> c = end.c;
      double sc = 0;
      if (equal_gap_point<D>(cg, c, sc) && std::abs(sc) < s_best) s_best = std::abs(sc), cage = cg;
    }
    if (!cage) {
      why = "no rattler or touching rattlers have D per rattler + 1 nearly touching pairs";
      return std::nullopt;
    }
    // Secant on s(gamma), from the located end and a point 1e-9 beyond (s ~ 1e-9 there).
    double g0 = end.c.gamma, s0 = 0, g1 = g0 + direction * 1e-9, s1 = 0;
    Configuration<D> placed = end.c;  // the cluster's positions, warm-started along the search
    equal_gap_point<D>(*cage, placed, s0);
    Point<D> pt, last = end;
    const auto at = [&](double g, double& sg) {
      if (solve_at(cur, last, g, pt) != Solve::Ok) return false;
      last = pt;
      for (int r : cage->moving) pt.c.x[r] = placed.x[r];
      if (!equal_gap_point<D>(*cage, pt.c, sg)) return false;
      placed = pt.c;
      return true;
    };
    if (!at(g1, s1)) {
      why = "the clearance of the caged rattlers could not be evaluated";
      return std::nullopt;
    }
    for (int it = 0; it < 30 && std::abs(s1) > p.event_zero; ++it) {
      if (!(s1 != s0)) break;
      const double g2 = g1 - s1 * (g1 - g0) / (s1 - s0);
      g0 = g1, s0 = s1, g1 = g2;
      if (std::abs(g1 - end.c.gamma) > 1e-6 || !at(g1, s1)) {
        why = "the cage did not close within 1e-6 of the located end";
        return std::nullopt;
      }
    }
    if (!(std::abs(s1) <= p.event_zero)) {
      why = "the clearance did not reach zero";
      return std::nullopt;
    }
    // The cluster's balance: pair forces w_p >= 0 with sum over its pairs of w_p (+-u_p) = 0
    // on each of its rattlers (u_p = r_p / |r_p|): the null vector of the equilibrium matrix
    // (D |cluster| x pairs, rank D |cluster|), all of one sign iff it is held.
    const int m = static_cast<int>(cage->moving.size()), np = static_cast<int>(cage->pairs.size());
    std::map<int, int> slot;
    for (int k = 0; k < m; ++k) slot[cage->moving[static_cast<std::size_t>(k)]] = k;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(D * m, np);
    const Cell<D> cell = pt.c.cell();
    for (int k = 0; k < np; ++k) {
      const auto& [i, j, im] = cage->pairs[static_cast<std::size_t>(k)];
      const Vec<D> u = (pt.c.x[j] - pt.c.x[i] + cell.lattice(im)).normalized();
      if (slot.count(i)) A.col(k).segment<D>(D * slot[i]) -= u;
      if (slot.count(j)) A.col(k).segment<D>(D * slot[j]) += u;
    }
    const Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
    const Eigen::VectorXd w = lu.rank() == D * m ? Eigen::VectorXd(lu.kernel().col(0)) : Eigen::VectorXd();
    if (w.size() != np || !((w.array() > 0).all() || (w.array() < 0).all())) {
      why = "the caged rattlers would not be held by their contacts (no positive balance)";
      return std::nullopt;
    }
    for (int k = 0; k < net.N; ++k)
      if (net.rattler[k] && !slot.count(k)) pt.c.x[k] = end.c.x[k];  // the others as placed at the end
    watch.refresh(pt.c, true);
    for (const auto& g : watch.gaps_below(pt.c, true, 0.0))
      if (g.gap < -kTouchTol) {
        why = "another rattler pair overlaps where the cage closes";
        return std::nullopt;
      }
    end = pt;
    std::string who, cage_of;
    for (int r : cage->moving) who += (who.empty() ? "" : "+") + std::to_string(r);
    std::set<int> others;
    for (const auto& [i, j, im] : cage->pairs)
      for (int q : {i, j})
        if (!slot.count(q)) others.insert(q);
    for (int q : others) cage_of += (cage_of.empty() ? "" : ",") + std::to_string(q);
    return (m == 1 ? "rattler " : "rattlers ") + who + " caged by (" + cage_of + ")";
  }

  // The networks that go on from a new-contact end `end` (re-derived: J factorised there,
  // forces f and tangent t), the pair nc closing: the hyperstatic network N+ = N + nc minus one
  // contact k, kept if it is regular and every force is >= link_force_min (at a contact swap
  // the continuing network starts with one zero force), with the direction in which the
  // dropped pair opens. All from one solve (not one factorisation per k): the P = 1
  // self-stresses of N+ are fp + s eta, fp = (f, 0) and eta = (-J^-T j_new, 1) spanning
  // null(J+^T); N+ - k has the one with f_k = 0, fp - (fp_k / eta_k) eta, and is regular iff
  // eta_k != 0 (its J is J with row k replaced by j_new: det J_k = -eta_k det J), taken as
  // |eta_k| > link_rcond_min max|eta|. Its tangent is t + c J^-1 e_k with c fixed by the new
  // row: the dropped pair's constraint changes at the rate c = r_new / eta_k, r_new =
  // j_new . t + dg_new/dgamma the rate of the closing pair along the family.
  std::vector<FamilyLink> links_at(Point<D>& end) {
    const Configuration<D>& at = end.c;
    const auto nc = watch.min_gap(at, false);
    ContactNetwork<D> plus = net;
    plus.contacts.push_back({nc.i, nc.j, nc.n, 0.0});
    const Cell<D> cell = at.cell();
    const ContactSystem<D> sp(plus, at.shat);
    const int last = static_cast<int>(net.contacts.size());
    const Eigen::SparseMatrix<double, Eigen::RowMajor> Jp(sp.jacobian(cell, at.x, at.a));
    const Eigen::VectorXd jn = Jp.row(last).transpose();
    const double r_new = jn.dot(end.t) + sp.dg_dgamma(cell, at.x)[last];
    Eigen::VectorXd y;
    std::vector<FamilyLink> links;
    if (!fac.at(end) || !fac.solve(jn, y, true)) return links;
    Eigen::VectorXd eta(last + 1), fp(last + 1);
    eta.head(last) = -y, eta[last] = 1.0;
    fp.head(last) = end.f, fp[last] = 0.0;
    const double eta_max = eta.cwiseAbs().maxCoeff();
    std::vector<int> z(at.N(), 0);  // contacts per particle in N+
    for (const auto& c : plus.contacts) ++z[c.i], ++z[c.j];
    for (int k = 0; k <= last; ++k) {
      if (!(std::abs(eta[k]) > p.link_rcond_min * eta_max)) continue;
      // Dropping k must not leave a particle with D contacts or fewer: its forces would have
      // to vanish to balance (fk >= link_force_min lets zeros through), and the network
      // re-read there is another one (that particle a rattler).
      const auto& ck = plus.contacts[k];
      if (z[ck.i] - 1 <= D || z[ck.j] - 1 <= D) continue;
      const Eigen::VectorXd fk = fp - (fp[k] / eta[k]) * eta;
      double fmin = INFINITY;
      for (int m = 0; m <= last; ++m)
        if (m != k) fmin = std::min(fmin, fk[m]);
      if (!(fmin > p.link_force_min)) continue;
      ContactNetwork<D> nk = plus;
      nk.contacts.erase(nk.contacts.begin() + k);
      links.push_back({network_key(nk, at.shat, at.gamma), r_new / eta[k] > 0 ? +1 : -1, k == last});
    }
    return links;
  }

  // An end point re-derived exactly where it is (rattlers placed): J, tangent, self-stress.
  void rederive(Point<D>& end) {
    end.id = next_id++;
    fac.factorise(end.c, end.id);
    tangent(end);
    fac.solve(sys.self_stress_rhs(end.c.cell(), end.c.a), end.f, true);
  }

 private:
  long next_id = 0;

  Solve finish_solution(Point<D>& out) {
    out.id = next_id++;
    if (!fac.factorise(out.c, out.id)) return Solve::NoSolution;
    return fac.solve(sys.self_stress_rhs(out.c.cell(), out.c.a), out.f, true) ? Solve::Ok : Solve::Singular;
  }
};

}  // namespace

template <int D>
Branch<D> trace_branch(const Configuration<D>& start, const ContactNetwork<D>& net, int direction,
                       const ContinuationParams& p) {
  p.validate();
  if (direction != 1 && direction != -1) throw InvalidArgument("trace_branch: direction must be +1 or -1");
  Tracer<D> tr(net, start.shat, p);
  if (tr.sys.n_unknowns() == 0 || tr.sys.n_unknowns() != tr.sys.n_equations())
    throw InvalidArgument("trace_branch: the network is not isostatic");
  Branch<D> br;
  br.direction = direction;
  const auto finish = [&](EndType e, const Configuration<D>& c, std::string detail) {
    br.end = e;
    br.end_gamma = c.gamma;
    br.end_phi = packing_fraction(D, c.shat, c.a, c.L);
    br.end_cfg = c;
    br.end_detail = std::move(detail);
    br.newton_iterations = tr.newton_its;
    br.stored.push_back({c.gamma, c.a, c.x});
    return br;
  };
  // The start point, polished by the corrector.
  Point<D> cur;
  const auto s0 = tr.correct(start.gamma, tr.sys.pack(start.x, start.a), start, cur);
  if (s0 == Tracer<D>::Solve::NoSolution)
    return finish(EndType::NewtonFailure, start, "start is not a solution");
  if (s0 == Tracer<D>::Solve::Singular || !tr.tangent(cur))
    return finish(EndType::RankLoss, cur.c, "singular at the start");
  tr.watch.refresh(cur.c, true);
  br.points.push_back(tr.family_point(cur, tr.watch.min_gap(cur.c, false).gap));
  br.stored.push_back({cur.c.gamma, cur.c.a, cur.c.x});
  const double g_start = start.gamma;
  StepControl step(p);

  for (;;) {
    if (std::abs(cur.c.gamma - g_start) >= p.gamma_span - p.round_off)
      return finish(EndType::Period, cur.c, "traced one full gamma_span");
    const auto step_t0 = std::chrono::steady_clock::now();
    double g_next = cur.c.gamma + direction * step.h;
    if (std::abs(g_next - g_start) > p.gamma_span) g_next = g_start + direction * p.gamma_span;
    Point<D> nxt;
    const long its0 = tr.newton_its;
    const auto solved = tr.solve_at(cur, cur, g_next, nxt);
    if (solved == Tracer<D>::Solve::NoSolution) {
      ++br.rejected;
      if (!step.halve_or_fail())
        return finish(EndType::NewtonFailure, cur.c, "corrector failed with step < min_step");
      continue;
    }
    if (solved == Tracer<D>::Solve::Singular)
      return finish(EndType::RankLoss, nxt.c, "self-stress solve failed");
    const long its = tr.newton_its - its0;
    // Did the step cross an end?
    const auto gb = tr.watch.min_gap(nxt.c, false);
    const bool cage_closed = tr.cage_closed(nxt);
    const bool crossed_force = nxt.f.minCoeff() <= p.force_floor, crossed_gap = gb.gap <= 0.0;
    if (crossed_force || crossed_gap || cage_closed) {
      auto hit = tr.first_end(cur, br.points.back(), nxt, gb.gap, crossed_force, crossed_gap, cage_closed);
      // An event search failing usually means the step jumped (to another solution, or
      // across a sharp turn of a nearly singular family): retry with a shorter step.
      if (!hit) {
        if (step.halve_or_fail()) {
          ++br.rejected;
          continue;
        }
        return finish(EndType::NewtonFailure, cur.c, "an event could not be located to event_tol");
      }
      Point<D>& end = hit->at;
      if (hit->type == EndType::RattlerCage) {
        std::string why;
        if (auto d = tr.close_cage(cur, end, direction, why))
          hit->detail = *d;
        else
          hit->detail += " (not a vertex: " + why + ")";
      }
      tr.rederive(end);
      if (hit->type == EndType::NewContact) br.links = tr.links_at(end);
      br.points.push_back(tr.family_point(end, tr.watch.min_gap(end.c, false).gap));
      ++br.steps;
      return finish(hit->type, end.c, hit->detail);
    }
    // Accept.
    cur = std::move(nxt);
    if (!tr.tangent(cur)) return finish(EndType::RankLoss, cur.c, "tangent solve failed");
    br.points.push_back(tr.family_point(cur, gb.gap));
    ++br.steps;
    br.step_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - step_t0).count();
    if (br.steps % p.store_stride == 0) br.stored.push_back({cur.c.gamma, cur.c.a, cur.c.x});
    step.accepted(its);
  }
}

template Branch<2> trace_branch(const Configuration<2>&, const ContactNetwork<2>&, int,
                                const ContinuationParams&);
template Branch<3> trace_branch(const Configuration<3>&, const ContactNetwork<3>&, int,
                                const ContinuationParams&);

}  // namespace jamfam
