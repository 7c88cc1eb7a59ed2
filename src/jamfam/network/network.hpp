// The contact network as a first-class object, its square contact system g(x, a) = 0
// (physics.md sec. 3), Newton on it, the self-stress and the jamming certificate.
//
// Conventions. Contact c = (i, j, n): r_c = x_j - x_i + h n (Cartesian, units of L),
// g_c = |r_c| - a shat_ij. Unknowns of the contact system: the Cartesian coordinates of
// every backbone particle except the first (pinned: removes the D translations), then a.
// At fixed gamma this is equivalent to affine coordinates (x = h s is linear).
// Forces f_c > 0 are repulsive; the self-stress solves J^T f = (0, ..., 0, -D L^D / a),
// i.e. force balance on every backbone particle and P = tr(Sigma)/D = 1 with
// Sigma_ab = (1/L^D) sum_c f_c n_a r_b (compression positive).
#pragma once
#include <Eigen/Sparse>
#include <string>
#include <vector>

#include "jamfam/base/params.hpp"
#include "jamfam/geometry/cell.hpp"
#include "jamfam/geometry/model.hpp"

namespace jamfam {

// Plain configuration data: what a packing is before anything is derived from it.
template <int D>
struct Configuration {
  double L = 1.0;
  double gamma = 0.0;
  double pure = 0.0;         // pure-shear strain (protocol 3; cell.hpp); 0 everywhere else
  std::vector<double> shat;  // reduced diameters (1 small, 1.4 large)
  double a = 0.0;            // diameter scale: sigma_i = a shat_i
  std::vector<Vec<D>> x;     // Cartesian positions (need not be wrapped)
  Cell<D> cell() const { return Cell<D>(L, gamma, pure); }
  int N() const { return static_cast<int>(x.size()); }
  double sigma(int i, int j) const { return a * pair_shat(shat, i, j); }  // contact distance, units of L
};

template <int D>
struct Contact {
  int i, j;
  IVec<D> n;
  double force = 0.0;  // self-stress component, P = 1 normalisation; 0 until solved
};

// A pair is in contact when its gap r/sigma_ij - 1 is below `gap_threshold`.
//  - On a FIRE packing at the 1e-16 window (overlaps xi = 1 - r/sigma ~ 1e-8) the default
//    -1e-13 keeps every pair whose overlap exceeds 1e-13: ~50x the overlap a residual force
//    of FireParams::f_tol leaves on a rattler (~ f_tol sigma), and 1e-5 of a typical contact.
//  - On an exact packing (jamfam check) use kTouchTol: contacts touch to round-off.
struct ContactParams {
  double gap_threshold = -1e-13;
  static constexpr const char* kName = "ContactParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.num("gap_threshold", s.gap_threshold, closed(-0.1, 0.1));
  }
  void validate() const { params_validate(*this); }
};
// |gap| below which two disks of an exact (Newton-solved) packing touch, and above which
// a non-contact pair counts as separated. Positions are exact to ~1e-15 L after Newton, so
// anything within 1e-11 is a contact, not a coincidence.
inline constexpr double kTouchTol = 1e-11;
// A contact residual |g_c| below this is round-off: |r_c| ~ 0.1-1 L carries ~1e-16 of
// error, so 1e-15 leaves a 10x margin (Newton stops polishing there).
inline constexpr double kResidualRoundOff = 1e-15;

template <int D>
struct ContactNetwork {
  int N = 0;
  std::vector<Contact<D>> contacts;  // backbone contacts (rattlers' contacts removed)
  std::vector<char> rattler;         // size N; 1 = rattler
  int n_backbone() const;
  std::vector<int> backbone() const;  // backbone particle indices, ascending
  // Isostatic count at fixed boundary: D N' - D + 1.
  int isostatic_count() const { return D * n_backbone() - D + 1; }
};

// Read the network off a configuration and remove rattlers recursively (fewer than D + 1
// contacts; removing a rattler's contacts can make a neighbour a rattler).
template <int D>
ContactNetwork<D> read_network(const Configuration<D>& cfg, const ContactParams& p);

// Square contact system for an isostatic network.
template <int D>
class ContactSystem {
 public:
  ContactSystem(const ContactNetwork<D>& net, const std::vector<double>& shat);
  int n_unknowns() const { return n_unknowns_; }
  int n_equations() const { return static_cast<int>(net_.contacts.size()); }
  Eigen::VectorXd pack(const std::vector<Vec<D>>& x, double a) const;
  void unpack(const Eigen::VectorXd& u, std::vector<Vec<D>>& x, double& a) const;
  // g_c = |r_c| - a shat_ij (units of L).
  Eigen::VectorXd residual(const Cell<D>& cell, const std::vector<Vec<D>>& x, double a) const;
  // dg/du: rows dg_c/dx_j = n_c, dg_c/dx_i = -n_c, dg_c/da = -shat_ij (pinned columns dropped).
  Eigen::SparseMatrix<double> jacobian(const Cell<D>& cell, const std::vector<Vec<D>>& x, double a) const;
  // dg/dgamma at fixed Cartesian x: r_c depends on gamma only through h(gamma) n, so
  // dg_c/dgamma = n_c . (dh/dgamma n) = n_c,x n_2 L.
  Eigen::VectorXd dg_dgamma(const Cell<D>& cell, const std::vector<Vec<D>>& x) const;
  // Right-hand side of the self-stress equations J^T f = b: b = (0, ..., 0, -D L^D / a), i.e.
  // force balance on every unknown and P = 1 (the a-row of J^T f is -sum_c shat_c f_c).
  Eigen::VectorXd self_stress_rhs(const Cell<D>& cell, double a) const;
  // dg/dx over ALL backbone coordinates (Nc x D N'): its rank must be D N' - D.
  Eigen::SparseMatrix<double> rigidity_matrix(const Cell<D>& cell, const std::vector<Vec<D>>& x) const;
  const ContactNetwork<D>& network() const { return net_; }

 private:
  ContactNetwork<D> net_;
  std::vector<double> shat_;
  std::vector<int> col_;     // particle -> first column of its coordinates, -1 if not unknown
  std::vector<int> bb_col_;  // particle -> first column in the rigidity matrix
  int n_unknowns_ = 0;
};

// Newton on g(x, a) = 0 with UMFPACK (symbolic analysis once, numeric factorisation per
// iteration). Defaults: residual max|g_c| <= 1e-13 L (issue target; round-off in |r| is
// ~1e-16), at most 30 iterations (quadratic convergence from a FIRE packing needs 2-4),
// a step larger than max_step L is rejected as divergence (the start is ~1e-6 L away).
struct NewtonParams {
  double residual_tol = 1e-13;
  int max_iterations = 30;
  double max_step = 0.05;
  static constexpr const char* kName = "NewtonParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.num("residual_tol", s.residual_tol, gt(0));
    v.integer("max_iterations", s.max_iterations, ge(1));
    v.num("max_step", s.max_step, gt(0));
  }
  void validate() const { params_validate(*this); }
};
// Inconsistent: an overdetermined (hyperstatic) system whose Gauss-Newton iterates stop
// improving with the residual above tolerance (no exact solution: a near-contact read as a contact).
enum class NewtonStatus { Converged, MaxIterations, Singular, NonFinite, Diverged, NotSquare, Inconsistent };
std::string to_string(NewtonStatus s);

template <int D>
struct NewtonResult {
  NewtonStatus status = NewtonStatus::NotSquare;
  int iterations = 0;
  std::vector<double> residual_history;  // max|g| before each iteration, and at the end
  std::vector<Vec<D>> x;
  double a = 0.0;
};
template <int D>
NewtonResult<D> newton_onset(const Configuration<D>& cfg, const ContactNetwork<D>& net,
                             const NewtonParams& p);

// Self-stress with P = 1 on the solved configuration; writes Contact::force. Returns
// false if the transposed solve fails.
template <int D>
bool solve_self_stress(const Configuration<D>& cfg, ContactNetwork<D>& net);

// Virial stress of the network's forces, Sigma = (1/L^D) sum f_c n_c r_c^T.
template <int D>
Mat<D> network_stress(const Configuration<D>& cfg, const ContactNetwork<D>& net);

// Thresholds of the certificate. force_tol: forces are accurate to ~1e-13 at P = 1; a force
// below 1e-10 cannot be told from an opening contact (a family end).
// gap_tol is also the touching rule when an exact packing is re-derived (check, trace,
// mirrored keys): pairs within gap_tol of contact are contacts (ContactParams{gap_tol}).
struct CertParams {
  double force_tol = 1e-10;
  double gap_tol = kTouchTol;
  double residual_tol = 1e-13;
  static constexpr const char* kName = "CertParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.num("force_tol", s.force_tol, ge(0));
    v.num("gap_tol", s.gap_tol, ge(0));
    v.num("residual_tol", s.residual_tol, gt(0));
  }
  void validate() const { params_validate(*this); }
};

struct Certificate {
  double max_residual = NAN;  // max |g_c| over backbone contacts, units of L
  double min_gap = NAN;       // min (r/sigma - 1) over non-contact pairs, rattlers included
  double min_force = NAN;     // min f_c at P = 1
  int rank_deficit = -1;      // (D N' - D) - rank(rigidity matrix)
  bool isostatic = false;
  bool hyperstatic = false;  // Nc > D N' - D + 1, rigid, certified by a positive self-stress
  int n_self_stresses = 0;   // Nc - rank of the rigidity matrix (1 when isostatic)
  bool certified = false;
  int n_contacts = 0, n_backbone = 0, n_rattlers = 0;
  std::string reason;  // empty when certified, else why not
};

// Min gap over every non-contact image pair within gap_search * sigma_ij (rattler pairs
// included); returns +gap_search if none is that close.
template <int D>
double min_noncontact_gap(const Configuration<D>& cfg, const ContactNetwork<D>& net, double gap_search = 0.5);

// Everything from a configuration near onset (FIRE packing, or a stored exact packing) to a
// certified exact onset: read network, rattlers, count, Newton, self-stress, certificate.
template <int D>
struct Onset {
  Configuration<D> cfg;  // exact onset (backbone moved by Newton; rattlers unmoved; a = a_J)
  ContactNetwork<D> net;
  NewtonResult<D> newton;
  Certificate cert;
  Mat<D> stress = Mat<D>::Zero();  // P = 1
  double tau_over_p = NAN;
  double phi = NAN;
};
template <int D>
Onset<D> exact_onset(const Configuration<D>& cfg, const ContactParams& cp, const NewtonParams& np,
                     const CertParams& certp);

}  // namespace jamfam
