#include "continuation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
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

template <int D>
struct Tracer {
  const ContinuationParams& p;
  ContactNetwork<D> net;
  ContactSystem<D> sys;
  Configuration<D> cfg;  // current accepted point (x, a, gamma)
  SparseLU lu;
  bool analysed = false;
  Eigen::VectorXd f;  // self-stress at the factorised point (P = 1)
  long newton_its = 0;

  std::set<std::tuple<int, int, IVec<D>>> contact_set;  // both orientations
  struct Cand {
    int i, j;
    IVec<D> n;
  };
  std::vector<Cand> cands;  // non-contact pairs within 1.5 sigma when built
  double cand_gamma = NAN;
  long cand_age = 0;

  Tracer(const Configuration<D>& c, const ContactNetwork<D>& n, const ContinuationParams& pp)
      : p(pp), net(n), sys(n, c.shat), cfg(c), lu(pp.lu) {
    for (const auto& ct : n.contacts) {
      contact_set.insert({ct.i, ct.j, ct.n});
      IVec<D> m;
      for (int k = 0; k < D; ++k) m[k] = -ct.n[k];
      contact_set.insert({ct.j, ct.i, m});
    }
  }
  // Candidates for the gap events (ContinuationParams::candidate_*: why they suffice).
  void refresh_candidates(const Configuration<D>& c, bool force) {
    if (!force && std::abs(c.gamma - cand_gamma) < p.candidate_gamma && cand_age < p.candidate_steps) {
      ++cand_age;
      return;
    }
    cands.clear();
    for (const auto& q :
         all_image_pairs<D>(c.cell(), c.x, [&](int i, int j) { return c.sigma(i, j) * p.candidate_reach; }))
      if (q.i != q.j && !contact_set.count({q.i, q.j, q.n})) cands.push_back({q.i, q.j, q.n});
    cand_gamma = c.gamma;
    cand_age = 0;
  }

  // Factorise J at (x, a, gamma). Returns false if singular.
  bool factor(const Configuration<D>& c) {
    const auto J = sys.jacobian(c.cell(), c.x, c.a);
    if (!analysed) {
      if (lu.analyse(J) != LuStatus::Ok) return false;
      analysed = true;
    }
    return lu.factorise(J) == LuStatus::Ok && lu.rcond() > p.rcond_min;
  }
  // Tangent du/dgamma from J t = -dg/dgamma at the factorised point.
  bool tangent(const Configuration<D>& c, Eigen::VectorXd& t) {
    const Eigen::VectorXd rhs = -sys.dg_dgamma(c.cell(), c.x);
    return lu.solve(rhs, t) == LuStatus::Ok && t.allFinite();
  }
  bool self_stress(const Configuration<D>& c) {
    Eigen::VectorXd b = Eigen::VectorXd::Zero(sys.n_unknowns());
    b[sys.n_unknowns() - 1] = -D * c.cell().volume() / c.a;
    return lu.solve(b, f, true) == LuStatus::Ok && f.allFinite();
  }
  // Corrector at gamma from the predictor u: chord iterations with the factorisation left
  // by the last call (at the previous accepted point: steps are small, so it converges
  // linearly and fast), refactorising only if the residual stops halving; on success c holds
  // the solution and J is factorised there (for the tangent and the self-stress). One
  // factorisation per step instead of one per iteration.
  bool correct(double gamma, Eigen::VectorXd u, Configuration<D>& c) {
    c = cfg;
    c.gamma = gamma;
    sys.unpack(u, c.x, c.a);
    const Cell<D> cell = c.cell();
    double prev = INFINITY;
    bool newton = !analysed;
    if (newton && !factor(c)) return false;
    for (int it = 0; it <= p.newton_max; ++it) {
      const Eigen::VectorXd g = sys.residual(cell, c.x, c.a);
      const double rn = g.cwiseAbs().maxCoeff();
      if (!std::isfinite(rn)) return false;
      if (rn <= p.newton_tol && (rn <= p.round_off || rn >= 0.5 * prev))
        return factor(c);  // polished to round-off
      if (it == p.newton_max) return false;
      if (it > 0 && rn > 0.5 * prev && !newton) newton = true;  // chord too slow: Newton from here
      if (newton && !factor(c)) return false;
      Eigen::VectorXd du;
      if (lu.solve(g, du) != LuStatus::Ok || !du.allFinite() ||
          du.cwiseAbs().maxCoeff() > p.corrector_max_update)
        return false;
      u -= du;
      sys.unpack(u, c.x, c.a);
      prev = rn;
      ++newton_its;
    }
    return false;
  }
  // Gaps r/sigma - 1 of every non-contact image pair within 0.5 sigma; `rattler_only`
  // selects pairs with a rattler, else backbone-backbone pairs.
  struct Gap {
    double gap;
    int i, j;
    IVec<D> n;
  };
  Gap min_gap(const Configuration<D>& c, bool rattler_pairs) {
    refresh_candidates(c, false);
    Gap best{0.5, -1, -1, {}};
    const Cell<D> cell = c.cell();
    for (const auto& q : cands) {
      const bool rat = net.rattler[q.i] || net.rattler[q.j];
      if (rat != rattler_pairs) continue;
      const Vec<D> r = c.x[q.j] - c.x[q.i] + cell.lattice(q.n);
      const double g = r.norm() / c.sigma(q.i, q.j) - 1.0;
      if (g < best.gap) best = {g, q.i, q.j, q.n};
    }
    return best;
  }
  double pair_gap(const Configuration<D>& c, int i, int j, const IVec<D>& n) const {
    const Vec<D> r = c.x[j] - c.x[i] + c.cell().lattice(n);
    return r.norm() / c.sigma(i, j) - 1.0;
  }
  FamilyPoint point(const Configuration<D>& c, const Eigen::VectorXd& t, double min_gap_backbone) {
    FamilyPoint fp{};
    fp.gamma = c.gamma;
    fp.phi = packing_fraction(D, c.shat, c.a, c.L);
    fp.dphi_dgamma = D * fp.phi * t[t.size() - 1] / c.a;
    ContactNetwork<D> withf = net;
    for (std::size_t k = 0; k < withf.contacts.size(); ++k) withf.contacts[k].force = f[k];
    const Mat<D> S = network_stress(c, withf);
    const auto inv = stress_invariants<D>(S);
    fp.sxy_over_p = S(0, 1) / inv.pressure;
    fp.tau_over_p = inv.tau / inv.pressure;
    fp.min_force = f.minCoeff();
    fp.min_gap = min_gap_backbone;
    return fp;
  }
};

}  // namespace

template <int D>
Branch<D> trace_branch(const Configuration<D>& start, const ContactNetwork<D>& net, int direction,
                       const ContinuationParams& p) {
  p.validate();
  if (direction != 1 && direction != -1) throw InvalidArgument("trace_branch: direction must be +1 or -1");
  Tracer<D> tr(start, net, p);
  Branch<D> br;
  br.direction = direction;
  if (tr.sys.n_unknowns() == 0 || tr.sys.n_unknowns() != tr.sys.n_equations())
    throw InvalidArgument("trace_branch: the network is not isostatic");
  auto finish = [&](EndType e, const Configuration<D>& c, std::string detail) {
    br.end = e;
    br.end_gamma = c.gamma;
    br.end_phi = packing_fraction(D, c.shat, c.a, c.L);
    br.end_cfg = c;
    br.end_detail = std::move(detail);
    br.newton_iterations = tr.newton_its;
    br.stored.push_back({c.gamma, c.a, c.x});
    return br;
  };
  // The start point.
  Configuration<D> cur = start;
  {
    Eigen::VectorXd u = tr.sys.pack(cur.x, cur.a);
    if (!tr.correct(cur.gamma, u, cur)) return finish(EndType::NewtonFailure, cur, "start is not a solution");
  }
  Eigen::VectorXd t;
  if (!tr.tangent(cur, t) || !tr.self_stress(cur))
    return finish(EndType::RankLoss, cur, "singular at the start");
  tr.cfg = cur;
  tr.refresh_candidates(cur, true);
  br.points.push_back(tr.point(cur, t, tr.min_gap(cur, false).gap));
  br.stored.push_back({cur.gamma, cur.a, cur.x});
  const double g_start = start.gamma;
  double h = p.initial_step;

  // Evaluate the family at gamma from the accepted point (cur, t): Newton from the predictor.
  auto solve_at = [&](double gamma, Configuration<D>& out) {
    const Eigen::VectorXd u0 = tr.sys.pack(cur.x, cur.a);
    return tr.correct(gamma, u0 + (gamma - cur.gamma) * t, out);
  };
  // Root of fn(solution at gamma) on [lo, hi] with fn(lo) > 0 >= fn(hi) (Illinois).
  auto locate = [&](double lo, double flo, double hi, double fhi,
                    const std::function<double(const Configuration<D>&)>& fn, Configuration<D>& at) -> bool {
    int side = 0;
    Configuration<D> c;
    // Until the bracket is below event_tol and the event function is zero to round-off
    // (a slope of d gap / d gamma ~ 10 would otherwise leave gaps of 1e-11).
    for (int it = 0;
         it < p.event_max_iterations && (std::abs(hi - lo) > p.event_tol || std::abs(flo) > p.event_zero);
         ++it) {
      if (std::abs(hi - lo) < p.round_off) break;  // the bracket is at round-off in gamma
      double m = hi - fhi * (hi - lo) / (fhi - flo);
      if (!(m > std::min(lo, hi) && m < std::max(lo, hi))) m = 0.5 * (lo + hi);
      if (!solve_at(m, c)) return false;
      tr.self_stress(c);
      const double fm = fn(c);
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
    // Located only if the bracket and the event function are both resolved.
    if (std::abs(hi - lo) > p.event_tol && std::abs(flo) > p.event_zero) return false;
    // The end is the last point on the valid side (fn >= 0 to round-off).
    if (!solve_at(lo, at)) return false;
    tr.self_stress(at);
    return true;
  };

  for (long step = 0;; ++step) {
    if (std::abs(cur.gamma - g_start) >= p.gamma_span - p.round_off)
      return finish(EndType::Period, cur, "traced one full gamma_span");
    const auto step_t0 = std::chrono::steady_clock::now();
    double g_next = cur.gamma + direction * h;
    if (std::abs(g_next - g_start) > p.gamma_span) g_next = g_start + direction * p.gamma_span;
    Configuration<D> nxt;
    const long its0 = tr.newton_its;
    if (!solve_at(g_next, nxt)) {
      ++br.rejected;
      h *= 0.5;
      // Re-factorise at cur (correct() left the LU at the failed iterate).
      tr.factor(cur);
      if (h < p.min_step) return finish(EndType::NewtonFailure, cur, "corrector failed with step < min_step");
      continue;
    }
    const long its = tr.newton_its - its0;
    if (!tr.self_stress(nxt)) return finish(EndType::RankLoss, nxt, "self-stress solve failed");
    // Events between cur and nxt.
    const double fmin = tr.f.minCoeff();
    const auto gb = tr.min_gap(nxt, false);
    auto rgap = tr.min_gap(nxt, true);
    if (rgap.gap < 0) {  // a rattler is overlapped: let it find room in its (changed) cage
      // A roomy margin first (1e-6: the rattler then stays clear for many steps), the exact
      // criterion (1e-9) only if the cage is that tight.
      Configuration<D> moved = nxt;
      bool placed = settle_rattlers(moved, net, p.rattler_fire, p.rattler_skin, p.rattler_margin);
      if (!placed)
        moved = nxt,
        placed = settle_rattlers(moved, net, p.rattler_fire, p.rattler_skin, p.rattler_margin_tight);
      if (placed) {
        nxt.x = moved.x;
        tr.refresh_candidates(nxt, true);
        rgap = tr.min_gap(nxt, true);
      }
    }
    const bool ev_force = fmin <= p.force_floor, ev_gap = gb.gap <= 0.0, ev_rat = rgap.gap < 0.0;
    if (ev_force || ev_gap || ev_rat) {
      // Re-factorise at cur for the predictor tangent (solve_at uses t at cur).
      tr.factor(cur);
      Configuration<D> at;
      double best_g = g_next;
      EndType type = EndType::ForceZero;
      std::string detail;
      Configuration<D> end_cfg;
      bool located_all = true;
      if (ev_force) {
        // The event function is the smallest force (continuous; another contact may cross
        // before the one that is smallest at the far end of the step).
        const double fmin0 = br.points.back().min_force;
        if (locate(
                cur.gamma, fmin0 - p.force_floor, g_next, fmin - p.force_floor,
                [&](const Configuration<D>&) { return tr.f.minCoeff() - p.force_floor; }, at)) {
          const int cz =
              static_cast<int>(std::min_element(tr.f.data(), tr.f.data() + tr.f.size()) - tr.f.data());
          const auto& cc = net.contacts[cz];
          best_g = at.gamma, type = EndType::ForceZero, end_cfg = at;
          detail = "contact (" + std::to_string(cc.i) + "," + std::to_string(cc.j) + ") force -> 0";
        } else {
          located_all = false;
        }
        tr.factor(cur);
      }
      if (ev_gap) {
        const double g0 = br.points.back().min_gap;
        const bool gap_located = locate(
            cur.gamma, g0, g_next, gb.gap,
            [&](const Configuration<D>& c) { return tr.min_gap(c, false).gap; }, at);
        if (!gap_located) located_all = false;
        if (gap_located &&
            // A force that vanishes where the new contact forms (to event_coincide) is the same
            // event: the contact swap at a hyperstatic point; it is classified NewContact.
            (end_cfg.x.empty() ||
             std::abs(at.gamma - cur.gamma) < std::abs(best_g - cur.gamma) + p.event_coincide)) {
          best_g = at.gamma, type = EndType::NewContact, end_cfg = at;
          const auto nc = tr.min_gap(at, false);  // the pair that closes
          detail = "new contact (" + std::to_string(nc.i) + "," + std::to_string(nc.j) + ")";
          // Links: which networks go on from the hyperstatic point.
          ContactNetwork<D> plus = net;
          plus.contacts.push_back({nc.i, nc.j, nc.n, 0.0});
          br.links.clear();
          for (std::size_t k = 0; k < plus.contacts.size(); ++k) {
            ContactNetwork<D> nk = plus;
            nk.contacts.erase(nk.contacts.begin() + static_cast<long>(k));
            ContactSystem<D> sk(nk, at.shat);
            SparseLU luk;
            const auto Jk = sk.jacobian(at.cell(), at.x, at.a);
            if (luk.analyse(Jk) != LuStatus::Ok || luk.factorise(Jk) != LuStatus::Ok ||
                luk.rcond() < p.link_rcond_min)
              continue;
            Eigen::VectorXd b = Eigen::VectorXd::Zero(sk.n_unknowns()), fk, tk;
            b[sk.n_unknowns() - 1] = -D * at.cell().volume() / at.a;
            // Forces non-negative to round-off: at a contact swap (a force vanishing where
            // the new contact forms) the continuing network starts with one zero force.
            if (luk.solve(b, fk, true) != LuStatus::Ok || !(fk.minCoeff() > p.link_force_min)) continue;
            if (luk.solve(-sk.dg_dgamma(at.cell(), at.x), tk) != LuStatus::Ok) continue;
            // d gap_k / d gamma of the dropped pair along N_k's tangent.
            const auto& dk = plus.contacts[k];
            std::vector<Vec<D>> dx(at.N(), Vec<D>::Zero());
            double da = 0.0;
            sk.unpack(tk, dx, da);
            const Vec<D> r = at.x[dk.j] - at.x[dk.i] + at.cell().lattice(dk.n);
            Vec<D> dh_n = Vec<D>::Zero();
            dh_n[0] = dk.n[1] * at.L;
            const double drdg = r.normalized().dot(dx[dk.j] - dx[dk.i] + dh_n);
            const double dgap = drdg - pair_shat(at.shat, dk.i, dk.j) * da;
            const int dir = dgap > 0 ? +1 : -1;
            br.links.push_back({network_key(nk, at.shat, at.gamma), dir, k + 1 == plus.contacts.size()});
          }
        }
        tr.factor(cur);
      }
      // Bisection on "the rattlers can be placed" (a yes/no event) on [cur.gamma, hi]; the
      // cage end replaces a later end.
      auto cage_end = [&](double hi) {
        double lo = cur.gamma;
        Configuration<D> ok = cur;
        while (std::abs(hi - lo) > p.event_tol) {
          const double m = 0.5 * (lo + hi);
          Configuration<D> c;
          if (!solve_at(m, c)) {
            located_all = false;  // handled below like a failed event search
            return;
          }
          Configuration<D> moved = c;
          const bool fits =
              settle_rattlers(moved, net, p.rattler_fire, p.rattler_skin, p.rattler_margin_tight);
          if (fits)
            lo = m, ok = moved;
          else
            hi = m;
        }
        if (end_cfg.x.empty() || std::abs(lo - cur.gamma) < std::abs(best_g - cur.gamma)) {
          type = EndType::RattlerCage, end_cfg = ok, best_g = lo;
          detail = "a rattler's cage closed";
          br.links.clear();
        }
      };
      if (ev_rat) cage_end(g_next);
      // A force or gap end is located with the rattlers where they were at cur, and the
      // backbone has moved since: place them at the end as at every accepted point. If they
      // no longer fit, a cage closed first, and that is the end.
      if (located_all && !end_cfg.x.empty() && type != EndType::RattlerCage) {
        tr.refresh_candidates(end_cfg, true);
        if (tr.min_gap(end_cfg, true).gap < 0) {
          Configuration<D> moved = end_cfg;
          bool placed = settle_rattlers(moved, net, p.rattler_fire, p.rattler_skin, p.rattler_margin);
          if (!placed)
            moved = end_cfg,
            placed = settle_rattlers(moved, net, p.rattler_fire, p.rattler_skin, p.rattler_margin_tight);
          if (placed)
            end_cfg.x = moved.x;
          else
            cage_end(best_g);
        }
      }
      // An event whose search failed may have come first. The corrector failing inside the
      // bracket usually means the step jumped (to another solution, or across a sharp turn
      // of a nearly singular family): retry with a shorter step; fail only below min_step.
      if (end_cfg.x.empty() || !located_all) {
        br.links.clear();  // links of a new contact found in this (rejected) step
        if (h * 0.5 >= p.min_step) {
          ++br.rejected;
          h *= 0.5;
          tr.factor(cur);
          continue;
        }
        return finish(EndType::NewtonFailure, cur, "an event could not be located to event_tol");
      }
      if (type != EndType::NewContact) br.links.clear();
      tr.factor(end_cfg);
      Eigen::VectorXd te;
      tr.tangent(end_cfg, te);
      tr.self_stress(end_cfg);
      tr.cfg = end_cfg;
      br.points.push_back(tr.point(end_cfg, te, tr.min_gap(end_cfg, false).gap));
      ++br.steps;
      return finish(type, end_cfg, detail);
    }
    // Accept.
    cur = nxt;
    tr.cfg = cur;
    if (!tr.tangent(cur, t)) return finish(EndType::RankLoss, cur, "tangent solve failed");
    br.points.push_back(tr.point(cur, t, gb.gap));
    ++br.steps;
    br.step_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - step_t0).count();
    if (br.steps % p.store_stride == 0) br.stored.push_back({cur.gamma, cur.a, cur.x});
    // Step control: quick convergence -> longer steps.
    if (its <= 2)
      h = std::min(h * p.step_grow, p.max_step);
    else if (its >= 5)
      h = std::max(h * 0.5, p.min_step);
  }
}

template Branch<2> trace_branch(const Configuration<2>&, const ContactNetwork<2>&, int,
                                const ContinuationParams&);
template Branch<3> trace_branch(const Configuration<3>&, const ContactNetwork<3>&, int,
                                const ContinuationParams&);

}  // namespace jamfam
