// The landscape at fixed gamma (physics.md sec. 4c): jammed packings are the strict local
// maxima of the diameter scale a over configurations without overlaps, an isostatic one a
// vertex of that feasible set whose multipliers are its contact forces. This module moves
// between such vertices exactly:
//
//   follow_edge  drop one active contact (or m + 1 at a vertex m contacts beyond square)
//                and follow the curve the remaining contacts define by pseudo-arclength
//                continuation in (backbone coordinates, a) - it may pass extrema of a - until
//                another pair closes (bracketed by bisection, then Newton on the new square
//                network: the vertex to round-off), several at once (a hyperstatic vertex), or
//                a rattler's cage closes (it joins the backbone with its D + 1 contacts);
//   ascend       from a vertex, pivot on the steepest rising edge (Dantzig's rule) until no
//                edge rises, then certify the packing as `jamfam check` would (exact_onset);
//   neighbours   the jammed packings reached from a packing by descending each of its edges
//                to the first vertex and climbing every rising edge there other than back;
//   walk_closure every vertex of the edge graph at one gamma, breadth first, each edge both
//                ways; the jammed packings are the vertices no edge leaves upwards (or the
//                packings closed under neighbours: measured to miss some, docs/walk.md).
//
// Units and signs: a in units of L (sigma_i = a shat_i); gaps g_c = |r_c| - a shat_c in units
// of L; multipliers are the self-stress f with J^T f = (0, ..., 0, -D L^D / a) (P = 1, as
// network.hpp), so f_c > 0 means dropping c lowers a (da/ds = -lambda_c along the edge that
// opens c at unit rate), f_c < 0 means that edge rises.
//
// Rattlers stay obstacles: after every accepted step they are re-placed in their cages if a
// pair with a rattler overlaps (settle_rattlers, backbone frozen); a rattler that no longer
// fits is bracketed and joins the backbone there (a vertex), and a particle left with D
// contacts at a vertex (its multipliers vanish) is released when the packing is certified.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "continuation.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/params.hpp"
#include "jamfam/network/network.hpp"
#include "jamfam/network/sparse_lu.hpp"
#include "jamfam/solvers/fire.hpp"

namespace jamfam {

struct WalkParams {
  // Corrector at each step along an edge: every accepted point satisfies max |g_c| <=
  // residual_tol (the onsets' tolerance); an update above max_step L is a failed step.
  NewtonParams corrector{1e-13, 10, 0.05};
  double initial_step = 1e-4;  // first |delta a| / a along an edge
  double max_step = 2e-2;      // largest |delta a| / a (N = 6 edges span ~1e-3 to 5e-2 in a / a)
  double min_step = 1e-14;     // below this a failing corrector ends the edge (an extremum of a)
  double step_grow = 1.5;      // after an easy step (<= 3 Newton iterations) the next may be longer
  // A closing pair is bracketed in a to this relative width before Newton on the new network
  // (Newton converges from ~1e-8 away in 2-3 iterations).
  double locate_tol = 1e-9;
  // |f_c| below this (P = 1) is a zero multiplier: CertParams::force_tol, the certificate's.
  double multiplier_tol = 1e-10;
  // Another pair within this gap (units of its sigma) of touching at a located vertex closes
  // at the same time (a hyperstatic vertex): 100 x the touch tolerance.
  double coincide_gap = 1e-9;
  // A square network whose J has sigma_min / |J|_F below this (singular_ratio) is degenerate
  // (a floppy mode beside a self-stress: its solutions form a curve, not a vertex). At N = 8,
  // gamma = 0 such points have sigma_min / sigma_max <= 1e-15 and true vertices >= 1e-9.
  double singular_tol = 1e-12;
  // Neighbours: descend through this many vertices before climbing (1: the edge's first
  // vertex; physics.md sec. 4c's depth), and climb every rising edge at every vertex on the way
  // up (climb_all) rather than the steepest one only (Dantzig's rule).
  // The closure (walk_closure): over every vertex of the feasible set's edge graph, each edge
  // followed both ways, the packings being the vertices no edge leaves upwards (true: the
  // default, complete where measured), or over jammed packings by neighbours (false).
  bool all_vertices = true;
  // all_vertices: follow each edge from one end only (the other end, reached, skips it);
  // false follows it from both, as a check (the same vertices; N = 6: 38% fewer edges followed).
  bool each_edge_once = true;
  int depth = 1;
  // Dropping a contact of a particle with D + 1 contacts: release the particle as a rattler at
  // once (true), or keep its other D contacts closed, the edge of the active set (false: it
  // slides on its neighbours and may close a pair of its own; a vertex where it still has D
  // contacts has zero multipliers there and releases it then).
  bool release_rattlers = false;
  // A climbing edge that reaches a maximum of a before any pair closes: stop there (Extremum)
  // or follow it on down to its closing pair and climb again from that vertex.
  bool stop_at_maximum = false;
  bool climb_all = false;
  int max_pivots = 500;    // an ascent that pivots more often is stopped (PivotLimit)
  int max_steps = 100000;  // steps along one edge
  // KLU (the tracer's): at N = 6 a dense partial-pivot LU of the same systems was slower (8.6-9.1 s
  // against 7.0 s for the gamma = 0 closure, one run each, the machine shared).
  LuBackend lu = LuBackend::Klu;
  // Rattlers re-placed as the tracer places them (ContinuationParams' defaults).
  FireParams rattler_fire = ContinuationParams{}.rattler_fire;
  double rattler_skin = ContinuationParams{}.rattler_skin;
  double rattler_margin = ContinuationParams{}.rattler_margin_tight;

  static constexpr const char* kName = "WalkParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.nested("corrector", s.corrector);
    v.num("initial_step", s.initial_step, open(0, 1));
    v.num("max_step", s.max_step, open(0, 1));
    v.num("min_step", s.min_step, gt(0));
    v.num("step_grow", s.step_grow, gt(1));
    v.num("locate_tol", s.locate_tol, open(0, 1e-3));
    v.num("multiplier_tol", s.multiplier_tol, gt(0));
    v.num("coincide_gap", s.coincide_gap, open(0, 1e-3));
    v.num("singular_tol", s.singular_tol, open(0, 1e-3));
    v.boolean("all_vertices", s.all_vertices);
    v.boolean("each_edge_once", s.each_edge_once);
    v.integer("depth", s.depth, closed(1, 4));
    v.boolean("climb_all", s.climb_all);
    v.boolean("release_rattlers", s.release_rattlers);
    v.boolean("stop_at_maximum", s.stop_at_maximum);
    v.integer("max_pivots", s.max_pivots, ge(1));
    v.integer("max_steps", s.max_steps, ge(1));
    v.choice(
        "lu", s.lu, [](LuBackend b) { return to_string(b); }, lu_backend_from_string);
    v.nested("rattler_fire", s.rattler_fire);
    v.num("rattler_skin", s.rattler_skin, open(0, 1));
    v.num("rattler_margin", s.rattler_margin, gt(0));
  }
  void relations(const Require& need) const {
    need(min_step <= initial_step && initial_step <= max_step, "need min_step <= initial_step <= max_step");
  }
  void validate() const { params_validate(*this); }
};

// A point of the feasible set with a square active network (Nc = D N' - D + 1 contacts on
// its backbone N'), every active pair touching to round-off and every other pair open.
template <int D>
struct WalkVertex {
  Configuration<D> cfg;
  ContactNetwork<D> net;    // the active contacts; rattler flags for the rest
  std::vector<double> f;    // multipliers (self-stress at P = 1) in net.contacts order; empty
                            // at a hyperstatic vertex (pairs closing at once: not unique)
  std::vector<int> closed;  // the contacts (indices) that closed last: going back drops them
  bool hyperstatic() const { return f.empty(); }
};

// An edge leaving a vertex: the contacts it drops (one at a square vertex; m + 1 at a vertex
// m contacts beyond square) and the direction of a along it; rate: how steeply a moves (-f_k
// direction at a square vertex, |t_a| of the unit tangent at a hyperstatic one).
struct WalkEdge {
  std::vector<int> drop;
  int direction;
  double rate;
};

// A square network whose Jacobian is singular at the point (singular_ratio below
// WalkParams::singular_tol): the point lies on a curve of such points, not at a vertex.
struct DegenerateVertex : NumericError {
  using NumericError::NumericError;
};

// An estimate of sigma_min(J) / |J|_F for a square J factorised by `lu` (inverse iteration on
// J^T J, three steps; >= the true ratio / sqrt(n) once converged); 0 if a solve fails. The
// test of walk_vertex's singular_tol (tested against a dense SVD).
double singular_ratio(const Eigen::SparseMatrix<double>& J, const SparseLU& lu);

// The vertex of a network at a configuration that satisfies it (a certified packing's, or one
// Newton put there): its multipliers if square; none if hyperstatic. DegenerateVertex if J is
// singular (singular_tol), NumericError if the LU fails or the network has fewer contacts than
// unknowns.
template <int D>
WalkVertex<D> walk_vertex(const Configuration<D>& cfg, const ContactNetwork<D>& net, LuBackend lu,
                          double singular_tol = WalkParams{}.singular_tol);

enum class EdgeStatus {
  Vertex,       // a pair closed: the next vertex
  Extremum,     // a reached an extremum along the edge before any pair closed
  RattlerCage,  // a rattler's cage closed and could not be made a vertex (reported)
  Coincident,   // more pairs closed at once than handled (4 or more beyond square: reported)
  Degenerate,   // the pair closed onto a singular square network (DegenerateVertex: reported)
  Failure       // a singular system, a step limit, or the dropped pair not opening
};
std::string to_string(EdgeStatus s);

template <int D>
struct EdgeResult {
  EdgeStatus status = EdgeStatus::Failure;
  WalkVertex<D> at;    // the vertex reached (status Vertex)
  std::string detail;  // which pair closed, or why not
  long steps = 0;      // accepted steps
  int released = 0;    // particles released as rattlers when the contact was dropped
  int extrema = 0;     // extrema of a passed along the edge
};

// Follow the edge of v that drops v.net.contacts[drop], with a moving in `direction` (+1 up,
// -1 down), to the next vertex. The dropped pair must open in that direction (it does when
// direction = -sign(f_drop)).
template <int D>
EdgeResult<D> follow_edge(const WalkVertex<D>& v, const std::vector<int>& drop, int direction,
                          const WalkParams& p);
template <int D>
EdgeResult<D> follow_edge(const WalkVertex<D>& v, int drop, int direction, const WalkParams& p);

// The edges that leave v with a moving in `direction`, steepest first: at a square vertex one
// per contact whose multiplier has the sign -direction (contacts of particles with D contacts
// or fewer excluded: their multipliers vanish); at a hyperstatic vertex (1 to 3 beyond
// square) every set of m + 1 contacts whose dropping leaves an edge that opens them all.
template <int D>
std::vector<WalkEdge> edges_of(const WalkVertex<D>& v, int direction, const WalkParams& p);

enum class AscentStatus {
  Jammed,          // every multiplier positive and certified: a jammed packing
  ZeroMultiplier,  // no negative multiplier but a zero one: a degenerate vertex (reported)
  Uncertified,     // every multiplier positive but exact_onset does not certify it
  EdgeFailed,      // an edge on the way ended otherwise than at a vertex (EdgeStatus in detail)
  PivotLimit       // WalkParams::max_pivots reached
};
std::string to_string(AscentStatus s);

template <int D>
struct Ascent {
  AscentStatus status = AscentStatus::EdgeFailed;
  EdgeStatus edge = EdgeStatus::Vertex;  // the failing edge's status (EdgeFailed)
  Onset<D> packing;                      // the certified packing (Jammed)
  int pivots = 0;
  long steps = 0;
  std::string detail;
};

// Climb from v to a jammed packing: first along the edge that drops `first` (-1: the most
// negative multiplier), then at each vertex along the most negative multiplier's edge.
template <int D>
Ascent<D> ascend(const WalkVertex<D>& v, const WalkParams& p, int first = -1);
template <int D>
Ascent<D> ascend(const WalkVertex<D>& v, const WalkParams& p, const std::vector<int>& first);

template <int D>
struct Neighbours {
  std::vector<Onset<D>> packings;     // one per (descended edge, rising edge) that certified
  std::vector<std::string> failures;  // edges and climbs that ended otherwise, and why
  long edges_down = 0, climbs = 0;
};

// The neighbours of a certified isostatic packing (physics.md sec. 4c).
template <int D>
Neighbours<D> neighbours(const Onset<D>& packing, const WalkParams& p);

// The jammed packings at one gamma that the walk reaches from `start` (certified packings at
// that gamma). WalkParams::all_vertices (the default): every vertex of the feasible set's edge
// graph breadth first from the packings' vertices, each edge followed both ways, a packing
// wherever no edge leaves a vertex upwards; otherwise the packings closed under neighbours.
// Level by level on `threads` threads, merged in order: the set, its order and every count do
// not depend on the thread count. One packing per network key (the first reached);
// hyperstatic ones kept. Stops when nothing is left to expand (closed) or max_packings are
// held (0: no limit).
template <int D>
struct Closure {
  std::vector<Onset<D>> packings;  // in the order found (the start first)
  std::vector<std::string> keys;   // their network keys
  std::vector<int> depth;          // BFS level: 0 for the start
  std::vector<std::string> failures;
  long edges_down = 0, climbs = 0, expanded = 0;  // all_vertices: edges followed, vertices expanded
  long edges_skipped = 0;  // all_vertices: edges not followed again from their other end
  long vertices = 0;       // all_vertices: vertices found
  bool closed = false;
};
template <int D>
Closure<D> walk_closure(const std::vector<Onset<D>>& start, const WalkParams& p, long max_packings = 0,
                        int threads = 1);

// Progress of a closure after each level: levels done, vertices known, vertices queued for the
// next level, packings held.
struct WalkLevel {
  int level = 0;
  long vertices = 0, queued = 0, packings = 0;
};
template <int D>
Closure<D> walk_closure(const std::vector<Onset<D>>& start, const WalkParams& p, long max_packings,
                        int threads, const std::function<void(const WalkLevel&)>& report);

}  // namespace jamfam
