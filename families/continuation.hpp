// Continuation of a geometrical family phi_J(gamma): the solution of the contact system
// g(x, a; gamma) = 0 of one isostatic network, followed in gamma (after BifurcationKit.jl:
// predictor -> corrector -> step control, events located by root finding).
//
// Unknowns: the Cartesian backbone coordinates (first backbone particle pinned) and the
// diameter scale a, as in network.hpp. r_c = x_j - x_i + h(gamma) n, so at fixed x the
// strain enters only through the images: dg_c/dgamma = n_c,x n_2 L. The family curve
// phi(gamma) does not depend on this choice of coordinates (affine ones give the same a).
//
// Events that end a family (physics.md sec. 4):
//   ForceZero   a contact force reaches 0 (the packing unjams on the far side);
//   NewContact  a gap between two backbone particles not in contact reaches 0 (a
//               hyperstatic point where families meet: links record which networks go on);
//   RattlerCage a rattler can no longer be placed without overlap (its cage closed): made
//               exact where the rattler touches D + 1 backbone particles, a vertex too;
//   Period      the family came back to itself after |gamma - gamma_start| = gamma_span;
// and failures, reported as such, never as ends: NewtonFailure (step below min_step),
// RankLoss (singular contact Jacobian).
#pragma once
#include <string>
#include <vector>

#include "jamfam/network/network.hpp"
#include "jamfam/network/sparse_lu.hpp"
#include "jamfam/solvers/fire.hpp"

namespace jamfam {

struct ContinuationParams {
  double initial_step = 2e-3;  // first |d gamma|
  double min_step = 1e-10;     // below this a failing corrector is a NewtonFailure
  double max_step =
      1e-2;  // N = 6 families span ~0.05-0.5 in gamma; cubic Hermite between points is then good to ~3e-9
  // Corrector: every accepted point satisfies max |g_c| <= residual_tol (the onsets'
  // Newton tolerance); after max_iterations chord/Newton iterations the step is halved; an
  // update larger than max_step (units of L) is a failed step (the predictor is ~h^2 away;
  // a jump of 0.05 L ~ 0.3 sigma at N = 32 means another branch).
  NewtonParams corrector{1e-13, 8, 0.05};
  double event_tol = 1e-12;       // |delta gamma| of a located end
  double gamma_span = 1.0;        // trace at most this far from the start (one period)
  int store_stride = 10;          // keep positions every k accepted points (and at the ends)
  double force_floor = 0.0;       // ForceZero when a contact force (P = 1) crosses this
  LuBackend lu = LuBackend::Klu;  // measured faster than UMFPACK per step (bench_families)
  // Step control: after an easy step the next may be this much longer (up to max_step).
  double step_grow = 1.5;
  // A point counts as polished to round-off once max |g| is below this (units of L).
  double round_off = 1e-15;
  // A factorisation is usable when its reciprocal condition number exceeds this (below it
  // the contact Jacobian is numerically singular: RankLoss).
  double rcond_min = 1e-15;
  // Events: root finding stops after event_max_iterations or when the event function is
  // zero to event_zero (a slope d gap / d gamma ~ 10 would otherwise leave gaps of 1e-11).
  int event_max_iterations = 200;
  double event_zero = 1e-13;
  // A force zero and a gap closing within event_coincide in gamma are one event (a contact
  // swap at a hyperstatic point, classified NewContact): 10 event_tol.
  double event_coincide = 1e-11;
  // Gap events watch every non-contact image pair within candidate_reach sigma. The list is
  // rebuilt when gamma moved by candidate_gamma or candidate_steps steps passed since, and
  // whenever twice the largest particle displacement plus the image shift |d gamma| L reaches
  // (candidate_reach - 1) sigma_min (a Verlet skin: before that no pair left out can close).
  double candidate_reach = 1.5;
  double candidate_gamma = 0.05;
  int candidate_steps = 200;
  // Links at a new-contact end: a sub-network N+ - k continues if it is regular (|eta_k| >
  // link_rcond_min max|eta|, eta the self-stress of the hyperstatic network with zero
  // pressure: det J_k is proportional to eta_k; continuation.cpp, links_at) and every force is
  // >= link_force_min (zero at a contact swap, to the force accuracy ~1e-13 times a margin).
  double link_rcond_min = 1e-14;
  double link_force_min = -1e-10;
  // Rattlers are re-placed (FIRE with rattler_fire and skin rattler_skin, backbone frozen)
  // with a roomy margin first (rattler_margin: it then stays clear for many steps), and with
  // the exact criterion (rattler_margin_tight, settle_rattlers' own) only if the cage is tight.
  //   rattler_fire caps FIRE at 20000 iterations: a rattler that fits its cage is placed far
  //   sooner (energy 0 ends FIRE at once), while one that does not fit creeps towards an
  //   overlapping minimum and used to run to FIRE's 2e6 cap at every trial point and bisection
  //   step near the end: 12-24 s for one N = 128 family (seeds 2, 5 at gamma 0.1), 1.7 s at
  //   N = 64. With the cap, the ends and every point were identical for 600 N = 6, 300 N = 12,
  //   150 N = 16, 120 N = 32, 39 N = 64, 7 N = 128 and 200 3D N = 16 families.
  FireParams rattler_fire = [] {
    FireParams f;
    f.max_iterations = 20'000;
    return f;
  }();
  double rattler_skin = 0.15;
  double rattler_margin = 1e-6;
  double rattler_margin_tight = 1e-9;

  static constexpr const char* kName = "ContinuationParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.num("initial_step", s.initial_step, gt(0));
    v.num("min_step", s.min_step, gt(0));
    v.num("max_step", s.max_step, open_closed(0, 0.25));
    v.nested("corrector", s.corrector);
    v.num("event_tol", s.event_tol, gt(0));
    v.num("gamma_span", s.gamma_span, open_closed(0, 10));
    v.integer("store_stride", s.store_stride, ge(1));
    v.num("force_floor", s.force_floor, finite());
    v.choice(
        "lu", s.lu, [](LuBackend b) { return to_string(b); }, lu_backend_from_string);
    v.num("step_grow", s.step_grow, gt(1));
    v.num("round_off", s.round_off, ge(0));
    v.num("rcond_min", s.rcond_min, ge(0));
    v.integer("event_max_iterations", s.event_max_iterations, ge(1));
    v.num("event_zero", s.event_zero, gt(0));
    v.num("event_coincide", s.event_coincide, ge(0));
    v.num("candidate_reach", s.candidate_reach, gt(1));
    v.num("candidate_gamma", s.candidate_gamma, gt(0));
    v.integer("candidate_steps", s.candidate_steps, ge(1));
    v.num("link_rcond_min", s.link_rcond_min, ge(0));
    v.num("link_force_min", s.link_force_min, closed(-1e-3, 0));
    v.nested("rattler_fire", s.rattler_fire);
    v.num("rattler_skin", s.rattler_skin, open(0, 1));
    v.num("rattler_margin", s.rattler_margin, gt(0));
    v.num("rattler_margin_tight", s.rattler_margin_tight, gt(0));
  }
  void relations(const Require& need) const {
    need(initial_step >= min_step && max_step >= initial_step,
         "need 0 < min_step <= initial_step <= max_step");
    need(event_tol < min_step * 1e3, "event_tol must be > 0 (and not coarser than the steps)");
    need(corrector.max_iterations >= 2, "corrector.max_iterations must be >= 2 (a chord step and its check)");
  }
  void validate() const { params_validate(*this); }
};

enum class EndType { ForceZero, NewContact, RattlerCage, Period, NewtonFailure, RankLoss };
std::string to_string(EndType e);
inline bool is_failure(EndType e) { return e == EndType::NewtonFailure || e == EndType::RankLoss; }
// An end as stored (to_string of an EndType, or another word such as "trace-error") is a
// failure end iff it names a failure EndType.
bool is_failure_end(const std::string& stored);
// Whether an end as stored (type and detail) is a vertex of the family graph: a new-contact
// end, or a rattler-cage end the tracer made exact (detail "rattler r caged by (...)"; ends
// traced before that, or where the cage did not close as a simplex, are not).
bool is_graph_vertex(const std::string& stored_end, const std::string& detail);

struct FamilyPoint {
  double gamma, phi, dphi_dgamma, sxy_over_p, tau_over_p, min_force, min_gap;
};

// A network that continues from a NewContact end: the hyperstatic network there minus one
// contact, with all forces non-negative (to 1e-10; zero at a contact swap), and the direction (+1/-1 in
// gamma) in which its dropped pair opens.
struct FamilyLink {
  std::string network_key;
  int direction;
  bool is_self;  // the family itself (dropping the new contact), going back
};

template <int D>
struct Branch {
  int direction = +1;
  std::vector<FamilyPoint> points;  // in tracing order, starting at the start point
  // Snapshots (gamma, a, positions of backbone and rattlers) at points[k * store_stride]
  // and at the end.
  struct Snapshot {
    double gamma, a;
    std::vector<Vec<D>> x;
  };
  std::vector<Snapshot> stored;
  EndType end = EndType::Period;
  double end_gamma = 0.0, end_phi = 0.0;
  std::string end_detail;         // which contact / pair / rattler
  Configuration<D> end_cfg;       // the packing at the end
  std::vector<FamilyLink> links;  // NewContact ends only
  long steps = 0, rejected = 0, newton_iterations = 0;
  double step_seconds = 0.0;  // wall time in accepted steps (predictor, corrector, self-stress, checks)
};

// Follow the family of `net` from the exact onset `start` (certified, rattlers placed) in
// direction +1 or -1 until an end. The start must satisfy g = 0 to corrector.residual_tol.
template <int D>
Branch<D> trace_branch(const Configuration<D>& start, const ContactNetwork<D>& net, int direction,
                       const ContinuationParams& p);

}  // namespace jamfam
