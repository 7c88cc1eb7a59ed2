// The model: bidisperse particles, the harmonic pair law, a pair list valid in a
// Lees-Edwards cell, and energy / gradient / Hessian / stress over that list.
//
// Units: lengths in units of L (L = 1 by default), energies in eps (eps = 1), mass 1.
// Diameters are sigma_i = a * shat_i with shat = 1 (small) or 1.4 (large); the scale a sets
// phi = sum_i v_D (sigma_i / 2)^D / L^D. Positions are Cartesian and may be unwrapped.
//
// Following pele's simple_pairwise_potential: the pair law (HarmonicPair), the distance /
// box policy (Cell + PairList) and the pair loop (free functions below, templates over the
// law in pair_loops.hpp) are separate types: a second law is one struct plus an explicit
// instantiation of the loops.
#pragma once
#include <Eigen/Sparse>
#include <string>
#include <utility>
#include <vector>

#include "jamfam/geometry/cell.hpp"

namespace jamfam {

inline constexpr double kDiameterRatio = 1.4;  // sigma_L / sigma_S (the paper)
// Two reduced diameters (or affine coordinates, or strains summed to an integer) read back
// from a record agree when within this: they are written with 17 digits and read back bit
// for bit, so 1e-12 only absorbs the arithmetic (wrapping, gamma + gamma') done on them.
inline constexpr double kRecordTol = 1e-12;
// Pair-list skin in small diameters (a list stays valid until a particle moves skin / 2):
// measured flat in cost between 0.1 and 0.2 (bench_pairs).
inline constexpr double kPairListSkin = 0.15;

// The additive contact distance of a pair in units of a: shat_ij = (shat_i + shat_j) / 2,
// so sigma_ij = a shat_ij (the one place this rule is written).
inline double pair_shat(const std::vector<double>& shat, int i, int j) { return 0.5 * (shat[i] + shat[j]); }

// Reduced diameters for N particles: the first N/2 small (1), the rest large (1.4).
// Throws InvalidArgument for N odd or N < 2 (the 50/50 split is then undefined).
// N is a valid particle count: even and >= 2 (50/50 bidisperse) and <= kMaxParticles.
// Throws InvalidArgument naming N otherwise.
inline constexpr int kMaxParticles = 1024;  // the all-images pair search (cell.hpp) is O(N^2)
inline bool is_valid_particle_count(int N) { return N >= 2 && N % 2 == 0 && N <= kMaxParticles; }
void validate_particle_count(int N);
std::vector<double> bidisperse_shat(int N);

// Volume of a D-ball of unit diameter (pi/4 in 2D, pi/6 in 3D).
double unit_ball_volume(int D);
// phi for diameters a * shat in a cell of side L.
double packing_fraction(int D, const std::vector<double>& shat, double a, double L);
// The scale a giving packing fraction phi (inverse of packing_fraction).
double scale_for_phi(int D, const std::vector<double>& shat, double phi, double L);

// Harmonic repulsion V(r) = (eps/2)(1 - r/sigma)^2 for r < sigma, else 0 (eps = 1).
struct HarmonicPair {
  struct Derivs {
    double v, dv, d2v;  // V, dV/dr, d^2V/dr^2
  };
  static Derivs eval(double r, double sigma) {
    if (r >= sigma) return {0.0, 0.0, 0.0};
    const double xi = 1.0 - r / sigma;  // dimensionless overlap
    return {0.5 * xi * xi, -xi / sigma, 1.0 / (sigma * sigma)};
  }
  // The hot-loop form: V and (dV/dr)/r from r and 1/sigma (one division, by r), for r < sigma.
  struct Force {
    double v, dv_over_r;
  };
  static Force eval_inv(double r, double inv_sigma) {
    const double xi = 1.0 - r * inv_sigma;
    return {0.5 * xi * xi, -xi * inv_sigma / r};
  }
};

// Candidate pairs (i, j, image shift) within a * shat_ij + skin when built (all-images search
// for N <= 64, the sheared cell list above). Valid while
// 2 * (max displacement since build) + (a - a_built) * max(shat_ij) < skin; callers ask
// `stale()` and rebuild.
template <int D>
struct ListedPair {
  int i, j;
  double shat_ij;      // (shat_i + shat_j) / 2
  double inv_shat_ij;  // 1 / shat_ij (the energy loop multiplies instead of dividing)
  Vec<D> shift;        // h n: r_ij = x_j - x_i + shift
  IVec<D> image;       // n
};
template <int D>
struct PairList {
  std::vector<ListedPair<D>> pairs;
  std::vector<Vec<D>> x_built;
  double a_built = 0.0, skin = 0.0, shat_max = 0.0;
  // Each particle's pairs in list order, for the AVX2 energy kernel (D = 2; pair_loops.hpp):
  // slots p K .. p K + K - 1 (K = incidence_k, N rounded up to even) hold, for pair k of the
  // list, 2k where p is its j, 2n + 2k where p is its i (n = size()), and 4n for an unused slot:
  // offsets into the kernel's array [F_0 .. F_{n-1} | -F_0 .. -F_{n-1} | 0] of pair forces.
  // Written by build() and erase_if(); a list changed in any other way must call index() (a
  // list whose size differs from indexed_pairs is evaluated by the scalar loop).
  std::vector<int> incidence;
  int incidence_k = 0;
  std::size_t indexed_pairs = static_cast<std::size_t>(-1);

  void build(const Cell<D>& cell, const std::vector<Vec<D>>& x, const std::vector<double>& shat, double a,
             double skin);
  bool stale(const std::vector<Vec<D>>& x, double a) const;
  std::size_t size() const { return pairs.size(); }
  // Remove the pairs for which pred(pair) holds, keeping the others' order; re-indexes.
  template <class Pred>
  void erase_if(Pred&& pred) {
    std::erase_if(pairs, std::forward<Pred>(pred));
    index();
  }
  void index();  // rebuild incidence from pairs (x_built.size() particles)
};

// The pair loops, with the pair law a type parameter (definitions in pair_loops.hpp; the
// harmonic law is instantiated in model.cpp and is the default).
//
// Total energy V (units eps) and, if grad != nullptr, dV/dx_i (size N, units eps/L).
template <int D, class Law = HarmonicPair>
double energy_gradient(const PairList<D>& pl, const std::vector<Vec<D>>& x, double a,
                       std::vector<Vec<D>>* grad);

// The same loop, always the plain scalar code (the twin every fast path is tested against).
template <int D, class Law = HarmonicPair>
double energy_gradient_scalar(const PairList<D>& pl, const std::vector<Vec<D>>& x, double a,
                              std::vector<Vec<D>>* grad);

// How energy_gradient runs for D = 2 and the harmonic law (other D and laws: always Scalar).
// Avx2 does the per-pair arithmetic four pairs per instruction and keeps every sum in pair
// order, so it returns the same bits as Scalar (tests/test_model.cpp checks them); it is the
// default where the CPU has AVX2. The choice is process-wide; results never depend on it.
enum class PairKernel { Scalar, Avx2 };
std::string to_string(PairKernel k);
bool pair_kernel_available(PairKernel k);
PairKernel pair_kernel();
// Throws InvalidArgument if k is not available on this CPU (nothing falls back silently).
void use_pair_kernel(PairKernel k);

// Sparse Hessian d^2V/dx dx (D N x D N, coordinate-major index D*i + k), analytic:
// block K = V'' n n^T + (V'/r)(I - n n^T) for each overlapping pair.
template <int D, class Law = HarmonicPair>
Eigen::SparseMatrix<double> hessian(const PairList<D>& pl, const std::vector<Vec<D>>& x, double a);

// Virial stress of the pair forces, Sigma_ab = (1/L^D) sum_pairs f n_a r_b with
// f = -dV/dr >= 0 (compression positive).
template <int D, class Law = HarmonicPair>
Mat<D> virial_stress(const Cell<D>& cell, const PairList<D>& pl, const std::vector<Vec<D>>& x, double a);

// The overlapping pairs (self-images excluded) with their physical force f = -dV/dr
// (eps/L, > 0 repulsive): the contacts of a relaxed, not exactly jammed, configuration.
template <int D>
struct PairForce {
  int i, j;
  IVec<D> image;
  double force;
};
template <int D, class Law = HarmonicPair>
std::vector<PairForce<D>> pair_forces(const PairList<D>& pl, const std::vector<Vec<D>>& x, double a);

// Pressure P = tr(Sigma)/D and anisotropy tau = (Sigma_max - Sigma_min)/2 from the
// eigenvalues of the symmetric part (2D: tau = |Sigma_1 - Sigma_2| / 2, as in the paper).
template <int D>
struct StressInvariants {
  double pressure, tau;
};
template <int D>
StressInvariants<D> stress_invariants(const Mat<D>& sigma);

}  // namespace jamfam
