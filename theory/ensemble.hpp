// Ensembles of protocol-1 and protocol-2 trajectories for the paper's statistics
// (physics.md sec. 5): many seeds in parallel, deterministic per seed, written as
// append-only CSV files that a later run resumes (seeds already written are skipped).
//
// Files in the run directory (first line "# jamfam.ensemble/1 <params JSON>" with the
// parameters that file depends on, ensemble_file_params; then a header, the column names
// defined once in ensemble_schema.hpp):
//  - p1.csv, one row per (gamma, seed): protocol 1 at fixed gamma (P1, C1(phi, gamma)).
//      gamma,seed,status,phi_j,phi_fire,v_fire,tau_over_p,slope,nc,nprime,rattlers,
//      minimisations,failure
//    status: certified | failed; phi_j = the certified onset, or for a failure the FIRE-window
//    phi (the paper's estimate; NAN if the run had none). slope = Sigma_xy/P = d ln phi/d gamma
//    of the family at the onset.
//  - p2.csv, one row per (seed, target phi), rows of a seed written together:
//      seed,phi,status,gamma_end,shear_steps,l2_sum,l2na_sum,l1_steps,l1_sum,phi_j,tau_over_p,slope,
//      nc,nprime,failure
//    status: jammed | jammed-by-compression | not-jammed-by-gamma-max | failed; gamma_end =
//    gamma_j (jammed), the strain reached (censored), 0 (jammed by compression), and for a
//    failure the strain where it jammed if it did (V/N jumped over the window), else NAN.
//    l2_sum = sum over the strain steps of l/d gamma (l2na_sum: of l_nonaffine/d gamma); l1_sum = sum of l/d
//    phi over the compression steps ending in (phi - l1_window, phi] (l1_steps of them). Distances l in units
//    of L (physics.md sec. 5).
//  - p3.csv: the same for protocol 3 (Protocol2Params::deformation = PureShear; strains are
//    the pure-shear e; status also not-jammed-before-self-image).
// A kill at any moment loses at most the rows being written: a partial last line or a seed
// with fewer rows than targets is cut off when the run is resumed.
#pragma once
#include <algorithm>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "jamfam/base/parallel.hpp"
#include "jamfam/base/params.hpp"
#include "jamfam/protocols/protocol.hpp"

namespace jamfam {

struct EnsembleParams {
  int N = 0;
  int dim = 2;                             // 2: disks; 3: spheres (the paper's appendix A)
  std::uint64_t seed_lo = 0, seed_hi = 0;  // seeds [seed_lo, seed_hi)
  std::vector<double> p1_gammas;           // protocol 1 at each (sorted; may be empty)
  std::vector<double> p2_phis;             // protocol 2 targets (strictly increasing; may be empty)
  double l1_window = 0.005;                // l1 at phi averages the steps ending in (phi - w, phi]
  int threads = 1;                         // results do not depend on it
  Protocol2Params protocol;                // .compression serves protocol 1 too

  static constexpr const char* kName = "EnsembleParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.integer("N", s.N, ge(2));
    v.integer("dim", s.dim, closed(2, 3));
    v.integer("seed_lo", s.seed_lo, ge(0));
    v.integer("seed_hi", s.seed_hi, ge(0));
    v.list("p1_gammas", s.p1_gammas, closed(-kMaxAbsGamma, kMaxAbsGamma));
    v.list("p2_phis", s.p2_phis, open(0, 1));
    v.num("l1_window", s.l1_window, open(0, 0.1));
    v.integer("threads", s.threads, ge(1));
    v.nested("protocol", s.protocol);
  }
  void relations(const Require& need) const {
    need(is_valid_particle_count(N), "N must be even, >= 2 and <= " + std::to_string(kMaxParticles) +
                                         " (50/50 bidisperse; the all-images pair search), got " +
                                         std::to_string(N));
    need(seed_hi > seed_lo, "empty seed range");
    need(static_cast<double>(seed_hi - seed_lo) *
                 static_cast<double>(std::max<std::size_t>(p1_gammas.size(), 1)) <=
             kMaxRunItems,
         "seeds x gamma values of one run must be <= 1e7; split the seed range into consecutive runs");
    need(!p1_gammas.empty() || !p2_phis.empty(), "nothing to run (no gamma, no phi)");
    for (std::size_t k = 0; k < p2_phis.size(); ++k) {
      need(p2_phis[k] > protocol.compression.phi0,
           "phi must be in (phi0, 1), got " + std::to_string(p2_phis[k]));
      need(k == 0 || p2_phis[k] > p2_phis[k - 1], "phi values must be strictly increasing");
    }
  }
  void validate() const { params_validate(*this); }
};

// The files of a run directory and the parameters each depends on: its first line is
// "# jamfam.ensemble/1 " + ensemble_file_params(p, file).dump(), and a resumed run refuses a
// file whose line differs. This is a file format, not params_to_json(p): existing run
// directories must stay resumable, so its shape is frozen (tests/test_ensemble.cpp pins it):
//  - p1.csv: N, dim, seeds [seed_lo, seed_hi], p1_gammas, protocol1 (the Protocol1Params of
//    protocol.compression, as params_to_json);
//  - p2.csv, p3.csv: N, dim, seeds, p2_phis, l1_window, protocol1, protocol2 {dgamma,
//    gamma_max, dgamma_min, and deformation "pure-shear" for p3.csv only}.
// threads is in neither (results do not depend on it).
enum class EnsembleFile { P1, P2 };  // P2: p2.csv or p3.csv by protocol.deformation
nlohmann::json ensemble_file_params(const EnsembleParams& p, EnsembleFile file);

struct EnsembleProgress {
  std::string part;  // "p1" or "p2"
  long done = 0, total = 0, skipped = 0;
  std::map<std::string, long> status;  // rows per status
  double elapsed_s = 0.0;
};

// Runs what is not yet in dir (created if missing). Throws IoError on file errors and
// FormatError if dir holds files of another run (other parameters).
EnsembleProgress run_ensemble(const std::string& dir, const EnsembleParams& p,
                              const std::function<void(const EnsembleProgress&)>& report);

}  // namespace jamfam
