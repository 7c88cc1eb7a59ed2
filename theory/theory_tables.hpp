// The paper's statistics from ensemble runs (ensemble.hpp): tables and a summary for the
// absorption model (physics.md sec. 5-6, the paper's Figs. 1, 3, 4). Reads the run
// directories, writes CSV tables and summary.json into an output directory.
//
// Definitions (per N; phi_J of protocol 1 at gamma = 0 unless said otherwise):
//  - P1(phi): histogram density of phi_J; width = sample sd of phi_J; peak = mean of phi_J.
//  - C1(phi, gamma) = fraction of protocol-1 runs at gamma with phi_J <= phi.
//  - M1(phi)/M0 = fraction of protocol-2 seeds not jammed by the compression to phi.
//  - M2(phi, gamma)/M1(phi) = Kaplan-Meier survival of the sheared trajectories (censored at
//    gamma_max); C2(phi, gamma) = 1 - (M1/M0) M2/M1.
//  - k2(phi) = F S2 l2: maximum-likelihood rate of M2/M1 = exp(-k2 gamma) with censoring;
//    mean strain to jam gamma_j = 1/k2 (Eq. 2).
//  - h1(phi) = -d ln M1/d phi = F S1 l1 from protocol 1 (hazard of phi_J in a window
//    hazard_width wide).
//  - l1 = mean distance per unit phi of compression steps, l2 per unit strain of shear
//    steps; alpha = l1/l2.
//  - Fig. 3b: h1 against k2 under S2 ~ S1 (h1 = cA k2) and S2 ~ S1 l1 (h1 = cB k2/l2), one
//    constant per N fitted in log space; the log-rms residual says which holds.
//  - Fig. 4a: gamma_j against C / (h1 l1) (Eq. 3, C = alpha/c): one constant per N (the
//    figure, gamma_j_pred) and one for all N (gamma_j_pred_global, the strict test); beta from
//    log(gamma_j h1) = const - (beta - 1) log l1 over all (N, phi) and per N.
//  - Fig. 4b: P1 predicted from protocol 2: h1_pred = C_N / (gamma_j l1), M1 integrated from
//    the first phi (anchored to the measured M1/M0 there), P1_pred = h1_pred M1_pred.
//  - lambda from log width = const - lambda log N; phi_inf from mean = phi_inf + b N^-lambda.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jamfam/base/params.hpp"

namespace jamfam {

struct TheoryParams {
  double hazard_width = 0.005;  // phi window of the protocol-1 hazard h1 at each target phi
  double hist_bin = 0.0025;     // P1 histogram bin in phi
  long min_sheared = 20;        // a (N, phi) enters the fits with at least this many sheared runs
  long min_events = 10;         // ... and this many jamming events
  std::vector<double> c1_phis{0.815, 0.824, 0.832};  // Fig. 1b packing fractions

  static constexpr const char* kName = "TheoryParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.num("hazard_width", s.hazard_width, open(0, 0.1));
    v.num("hist_bin", s.hist_bin, open(0, 0.1));
    v.integer("min_sheared", s.min_sheared, ge(2));
    v.integer("min_events", s.min_events, ge(2));
    v.list("c1_phis", s.c1_phis, finite());  // C1 at any phi is defined (0 or 1 outside the data)
  }
  void validate() const { params_validate(*this); }
};

// Reads every run directory (each holding p1.csv, p2.csv and/or p3.csv of one N; two directories
// with the same N are an InvalidArgument), writes the tables into outdir and returns the
// summary (also written as outdir/summary.json).
nlohmann::json write_theory_tables(const std::vector<std::string>& run_dirs, const std::string& outdir,
                                   const TheoryParams& p);

}  // namespace jamfam
