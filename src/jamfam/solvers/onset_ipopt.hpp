// Jamming onset as a nonlinear program, solved by Ipopt (issue 6, method (c)).
//
// At fixed cell (gamma), maximise the diameter scale a over positions x and a subject to
// no overlap for every candidate pair c = (i, j, image n):
//   g_c(x, a) = |x_j - x_i + h n|^2 - (a shat_ij)^2 >= 0,     shat_ij = (shat_i + shat_j)/2,
// with disk 0 pinned (the translation zero mode). Exact first and second derivatives go
// through Ipopt's TNLP interface (the Lagrangian Hessian is sum_c lambda_c grad^2 g_c: 2 on
// the position blocks, -2 shat_ij^2 on a). A local maximum is a jammed packing at its onset:
// its active constraints are the contacts and the KKT multipliers their forces,
// f_c ~ -2 lambda_c |r_c| (checked against the network's self-stress).
//
// Each round confines every disk to a box of half-width `box` small diameters around where
// it starts and caps a at phi_target, so the candidates (pairs closer than
// a_cap shat_ij + 2 sqrt(D) box) are every pair that can meet: without that the NLP is
// unbounded (disks would slip past images that are not constrained). An optimum on a box
// wall starts another round from there (at most max_rounds). The optimum is then handed
// to exact_onset (network read with a loose threshold, Newton to round-off, certificate):
// the result is a certified packing or a failure with its reason, never an unchecked one.
// Thread safety: Ipopt 3.11 + sequential MUMPS keeps global Fortran state, so concurrent
// calls are serialised by a mutex inside (threads then gain nothing for this method).
#pragma once
#include <string>
#include <vector>

#include "jamfam/network/network.hpp"

namespace jamfam {

struct IpoptOnsetParams {
  double tol = 1e-12;         // Ipopt `tol` (scaled KKT error); Newton finishes to 1e-13
  int max_iterations = 3000;  // Ipopt `max_iter`
  double phi_target = 0.92;   // cap on phi (a local max above it is reported, not returned)
  double box = 0.5;           // per-round move limit of each disk, in small diameters at the cap
  int max_rounds = 20;        // rounds before giving up
  double contact_gap = 1e-6;  // reading the network off the Ipopt optimum: gap below this
  // Barrier start: Ipopt's default 0.1 suits random starts; from a packing already at (or
  // next to) an onset use ~1e-10 with bound_push 1e-12 so the path stays in its basin.
  double mu_init = 0.1;
  double bound_push = 0.01;  // Ipopt `bound_push` and `slack_bound_push`
  bool verbose = false;      // Ipopt's own output (print_level 5) instead of silence

  static constexpr const char* kName = "IpoptOnsetParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.num("tol", s.tol, open(0, 1e-3));
    v.integer("max_iterations", s.max_iterations, ge(1));
    v.num("phi_target", s.phi_target, open(0, 1));
    v.num("box", s.box, open_closed(0, 2));
    v.integer("max_rounds", s.max_rounds, ge(1));
    v.num("contact_gap", s.contact_gap, open(0, 1e-3));
    v.num("mu_init", s.mu_init, open_closed(0, 1));
    v.num("bound_push", s.bound_push, open(0, 0.5));
    v.choice(
        "verbose", s.verbose, [](bool b) { return std::string(b ? "yes" : "no"); },
        [](const std::string& t) {
          if (t != "yes" && t != "no") throw InvalidArgument("verbose must be 'yes' or 'no'");
          return t == "yes";
        });
  }
  void validate() const { params_validate(*this); }
};

// RoundsExhausted: the optimum still touched a move box (or the phi cap) after max_rounds;
// MissedPairs: a pair outside the candidates overlaps at the optimum (a guard; impossible by
// construction of the boxes).
enum class IpoptOnsetStatus { Certified, IpoptFailed, RoundsExhausted, MissedPairs, NotCertified };
std::string to_string(IpoptOnsetStatus s);

template <int D>
struct IpoptOnsetResult {
  IpoptOnsetStatus status = IpoptOnsetStatus::IpoptFailed;
  std::string reason;        // empty when certified
  std::string ipopt_status;  // Ipopt's ApplicationReturnStatus, as text
  int ipopt_iterations = 0;  // summed over the rounds
  int rounds = 0;
  int candidates = 0;                 // pairs in the last NLP
  double phi_ipopt = NAN;             // packing fraction at Ipopt's optimum
  Onset<D> onset;                     // after exact_onset (certified when status == Certified)
  double multiplier_deviation = NAN;  // max |f_ipopt - f_selfstress| / max f, both at P = 1
};

// From any configuration at its gamma (its a is replaced by a feasible start: the largest a
// without overlap among the candidates, times 0.999).
template <int D>
IpoptOnsetResult<D> ipopt_onset(const Configuration<D>& start, const IpoptOnsetParams& p,
                                const NewtonParams& np, const CertParams& cp);

}  // namespace jamfam
