// Protocol 1 of the paper: isotropic compression at fixed shear strain gamma.
//
// From random positions at phi0 (seeded), grow all diameters by d phi, FIRE-minimise,
// and bisect on d phi: decompress with a halved step when V/N > v_high, compress with a
// halved step when a decompression leaves V/N < v_low, stop when v_low <= V/N <= v_high
// (the paper's rule, V_max = 1e-16). Then read the network and make the onset exact
// by Newton (network.hpp).
//
// Finish modes:
//  - Bisection: bisect all the way into the [1e-16, 2e-16] window, then Newton.
//  - Fast: at the first jammed minimum with V/N <= fast_v_max, try Newton + certificate on
//    the network there; if it certifies, stop; otherwise keep bisecting (and try again at
//    every further jammed minimum below fast_v_max). Decompressing a jammed isostatic
//    packing keeps its network until the onset, so both modes land on the same packing;
//    tests/test_protocol.cpp checks that on 100+ seeds.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "jamfam/network/network.hpp"
#include "jamfam/solvers/fire.hpp"
#include "jamfam/solvers/settle.hpp"

namespace jamfam {

enum class Finish { Bisection, Fast };
std::string to_string(Finish f);
Finish finish_from_string(const std::string& s);  // "bisection" | "fast"; InvalidArgument otherwise

// Strains accumulated over ~1e3 steps of 1e-3 carry ~1e-16 of round-off each: a strain
// within this of a cap has reached it (no extra step of size 1e-16).
inline constexpr double kStrainRoundOff = 1e-15;

struct Protocol1Params {
  double phi0 = 0.4;     // initial packing fraction of the random start (paper: < 0.5)
  double dphi0 = 1e-3;   // initial compression step (the O'Hern group's usual choice)
  double v_low = 1e-16;  // V/(N eps) window: the paper's V_max
  double v_high = 2e-16;
  double dphi_min = 1e-14;  // the bisection fails (reported) below this step
  double phi_max = 0.95;    // give up if no onset below this phi (2D: no disk packing is denser)
  long max_minimisations = 5000;
  double skin = kPairListSkin;  // pair-list skin, in small diameters (model.hpp)
  Finish finish = Finish::Fast;
  double fast_v_max = 1e-10;  // Fast: try Newton at jammed minima with V/N below this
  FireParams fire;
  ContactParams contact;
  NewtonParams newton;
  CertParams cert;

  static constexpr const char* kName = "Protocol1Params";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.num("phi0", s.phi0, open(0, 0.5));
    v.num("dphi0", s.dphi0, open(0, 0.1));
    v.num("v_low", s.v_low, gt(0));
    v.num("v_high", s.v_high, gt(0));
    v.num("dphi_min", s.dphi_min, gt(0));
    v.num("phi_max", s.phi_max, open(0, 1));
    v.integer("max_minimisations", s.max_minimisations, ge(1));
    v.num("skin", s.skin, open(0, 1));
    v.choice(
        "finish", s.finish, [](Finish f) { return to_string(f); }, finish_from_string);
    v.num("fast_v_max", s.fast_v_max, gt(0));
    v.nested("fire", s.fire);
    v.nested("contact", s.contact);
    v.nested("newton", s.newton);
    v.nested("cert", s.cert);
  }
  void relations(const Require& need) const {
    need(v_high > v_low, "need 0 < v_low < v_high");
    need(dphi_min < dphi0, "need 0 < dphi_min < dphi0");
    need(phi_max > phi0, "need phi0 < phi_max < 1");
    need(fast_v_max >= v_high, "fast_v_max must be >= v_high");
  }
  void validate() const { params_validate(*this); }
};

// One protocol step: the packing fraction before it, the signed step, V/N after relaxation,
// and l = sqrt(sum_i |d_i - <d>|^2) with d_i = x_i(after relaxation) - x_i(before the step)
// (config-space distance modulo a uniform translation; units of L). Compression steps give
// the paper's l1, strain steps its l2: for those d includes the affine move d gamma y_i
// (y_i in the primary cell, from its lower edge), and l_nonaffine subtracts it (the part that
// does not depend on the choice of images or origin).
struct StepRecord {
  double phi, dphi, v_per_n, l;
  long fire_iterations;
  double l_nonaffine = NAN;  // strain steps only
};

// The distance l of a StepRecord between configurations a (before) and b (after):
// sqrt(sum_i |d_i - <d>|^2), d_i = b_i - a_i - dgamma a_i,y e_x (dgamma = 0: no affine part).
template <int D>
double config_distance(const std::vector<Vec<D>>& a, const std::vector<Vec<D>>& b, double dgamma = 0.0);
// The same with the affine field (F - 1) a_i of a general affine map F subtracted.
template <int D>
double config_distance(const std::vector<Vec<D>>& a, const std::vector<Vec<D>>& b, const Mat<D>& F);

template <int D>
struct Protocol1Result {
  bool certified = false;
  std::string failure;  // empty if certified
  Onset<D> onset;       // the exact onset (valid when the Newton stage ran), re-derived as check would
  Configuration<D> fire_packing;  // the FIRE packing handed to Newton (last attempt)
  NewtonResult<D> newton_first;   // Newton from the FIRE packing (iterations, residual history)
  double phi_fire = NAN;          // phi of the FIRE packing handed to Newton
  double v_fire = NAN;            // its V/N
  std::vector<StepRecord> steps;
  long fire_iterations = 0;
  long minimisations = 0;
  int newton_attempts = 0;
};

// Random start: positions uniform in the cell (affine coordinates from Rng(seed)).
template <int D>
Configuration<D> random_configuration(int N, double gamma, double phi0, std::uint64_t seed, double L = 1.0);

// Protocol 1 at strain gamma. The work is done at gamma_r = gamma - floor(gamma) in [0, 1)
// (the same lattice, coordinates of order L) and the onset is reported at gamma, so
// protocol1(N, gamma + k, seed) is the same packing as protocol1(N, gamma, seed) whenever
// the reduction is exact (dyadic gamma); otherwise it differs by round-off in gamma_r.
template <int D>
Protocol1Result<D> protocol1(int N, double gamma, std::uint64_t seed, const Protocol1Params& p);

// Protocol 1 from a given start configuration (its a is ignored; phi0 of p is used). The
// onset is re-derived at report_gamma if finite (it must differ from start.gamma by an
// integer: the same lattice), else at start.gamma.
template <int D>
Protocol1Result<D> protocol1_from(Configuration<D> start, const Protocol1Params& p,
                                  double report_gamma = NAN);

// FIRE-minimise cfg in place at its own a and gamma (the pair list is rebuilt as needed).
template <int D>
FireResult<D> relax(Configuration<D>& cfg, const FireParams& fp, double skin);

}  // namespace jamfam

#include "jamfam/storage/packing.hpp"

namespace jamfam {
// `jamfam relax`: FIRE at the configuration's own phi and gamma, returned as a record of the
// relaxed configuration (positions wrapped) with its physical pair forces (eps/L, not
// normalised: it is not an onset), virial stress, P and tau/P, provenance "relax"/"fire" with
// fp, and extra.relax = {status, iterations, energy_per_particle, max_force}.
template <int D>
Packing<D> relaxed_packing(const Configuration<D>& cfg, const FireParams& fp, double skin);
}  // namespace jamfam

#include <nlohmann/json.hpp>
namespace jamfam {
// The resolved parameters as JSON (written into every output's provenance).
nlohmann::json to_json(const FireParams& p);
nlohmann::json to_json(const Protocol1Params& p);
}  // namespace jamfam

namespace jamfam {

// Simple shear of positions by d gamma: x' = x + d gamma y (every particle, affine), which
// keeps affine coordinates fixed when the cell goes from gamma to gamma + d gamma.
template <int D>
void affine_shear(std::vector<Vec<D>>& x, double dgamma);

// Protocol 2 of the paper: compress at gamma = 0 to phi by protocol 1's steps; if that is
// unjammed (V/N < v_low), apply simple shear in steps d gamma, minimising after each, until
// the packing jams (v_low <= V/N <= v_high; the last step is bisected), then make the onset
// exact and certify it at the jamming strain gamma_j.
//
// Protocol 3 (the paper's appendix C) is the same with deformation = PureShear: the cell's
// sides become L (1 + e) and L/(1 + e) (cell.hpp), strain steps d e, and a run is censored
// (CensoredSelfImage) before the thin side L/(1 + e) falls to the largest diameter, where a
// disk would meet its own image. All strains below (d gamma, gamma_max, gamma_j) are then e.
enum class Deformation { SimpleShear, PureShear };
std::string to_string(Deformation d);
Deformation deformation_from_string(const std::string& s);  // "simple-shear" | "pure-shear"

// The affine map F of positions (x -> F x) when the strain of deformation d grows by ds
// from the cell of c: simple shear F = 1 + ds e_x e_y^T; pure shear diag(lam, 1/lam, 1) with
// lam = (1 + e + ds) / (1 + e), e = c.pure, so the cell's sides L (1 + e) and L / (1 + e)
// follow (cell.hpp). apply_strain moves c's positions by F and updates its strain.
template <int D>
Mat<D> strain_map(const Configuration<D>& c, Deformation d, double ds);
template <int D>
void apply_strain(Configuration<D>& c, Deformation d, double ds);

struct Protocol2Params {
  Protocol1Params compression;  // phi0, d phi, the V/N window, FIRE, Newton, certificate
  Deformation deformation = Deformation::SimpleShear;
  double dgamma = 1e-3;       // strain step (the paper: < 1e-3)
  double gamma_max = 2.0;     // no onset by then: censored (not a failure)
  double dgamma_min = 1e-14;  // the bisection of the last step fails below this

  static constexpr const char* kName = "Protocol2Params";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.nested("compression", s.compression);
    v.choice(
        "deformation", s.deformation, [](Deformation d) { return to_string(d); }, deformation_from_string);
    v.num("dgamma", s.dgamma, open_closed(0, 0.01));
    v.num("gamma_max", s.gamma_max, open_closed(0, kMaxAbsGamma));
    v.num("dgamma_min", s.dgamma_min, gt(0));
  }
  void relations(const Require& need) const { need(dgamma_min < dgamma, "need 0 < dgamma_min < dgamma"); }
  void validate() const { params_validate(*this); }
};

enum class Protocol2Status { Jammed, JammedByCompression, Censored, CensoredSelfImage, Failed };
std::string to_string(Protocol2Status s);

template <int D>
struct Protocol2Result {
  Protocol2Status status = Protocol2Status::Failed;
  std::string failure;
  double gamma_j = NAN;  // strain at the certified onset (Jammed); for a Failed run that did jam
                         // but could not be certified, the strain where it jammed (else NAN)
  Onset<D> onset;
  std::vector<StepRecord> compression_steps;  // l1 records (phi, d phi, V/N, l, FIRE its)
  // One record per strain step: phi holds gamma before the step, dphi the signed d gamma,
  // l the configuration-space distance l2 between the packing before the step and the
  // relaxed packing after it.
  std::vector<StepRecord> shear_steps;
};

// From a given unjammed configuration at its own gamma and a (the compression stage skipped).
template <int D>
Protocol2Result<D> protocol2_shear(Configuration<D> cfg, const Protocol2Params& p);

template <int D>
Protocol2Result<D> protocol2(int N, double phi, std::uint64_t seed, const Protocol2Params& p);

// Protocol 2 at several packing fractions from one seed, sharing the compression: one pass
// at gamma = 0 through phi0 + k d phi0 (k = 1, 2, ...; the targets inserted as extra stops),
// and at each target still unjammed a copy of the configuration is sheared by
// protocol2_shear. at[k] is the outcome at phis[k] (sorted ascending, in (phi0, 1)); it
// equals protocol2(N, phis[k], seed) up to the shorter step before an off-grid target.
// Once the pass jams (V/N > v_low) every further target is JammedByCompression.
template <int D>
struct Protocol2Pass {
  std::vector<Protocol2Result<D>> at;  // one per target phi (compression_steps empty)
  std::vector<StepRecord>
      compression_steps;          // the pass: l1 per step (unjammed steps, and the first jammed one)
  double phi_first_jammed = NAN;  // phi of the first minimum with V/N > v_low (NAN: none)
};
template <int D>
Protocol2Pass<D> protocol2_pass(int N, const std::vector<double>& phis, std::uint64_t seed,
                                const Protocol2Params& p);

}  // namespace jamfam
