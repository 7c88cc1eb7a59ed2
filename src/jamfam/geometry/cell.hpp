// Lees-Edwards cell: a small value type (after HOOMD-blue's BoxDim).
//
// Lattice vectors (physics.md sec. 1): a1 = (L, 0[, 0]), a2 = (gamma L, L[, 0]),
// a3 = (0, 0, L). The cell matrix h has these as columns, so a point with affine
// (fractional) coordinates s is at x = h s. h is upper triangular with the only off-diagonal
// entry h(0,1) = gamma L; det h = L^D whatever gamma, so phi does not depend on gamma.
//
// Pure shear (protocol 3, the paper's appendix C) with strain e stretches x by (1 + e) and
// shrinks y by 1/(1 + e): a1 = (L (1 + e), 0[, 0]), a2 = (gamma Ly, Ly[, 0]) with
// Ly = L/(1 + e); det h is still L^D. e = 0 (the default) is the Lees-Edwards cell above.
//
// Preconditions: L > 0 and finite; gamma finite with |gamma| <= 1e3 (gamma and gamma + 1
// give the same lattice); e finite in (-1/2, 100]. All are validated by the constructor
// (throws InvalidArgument).
#pragma once
#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <functional>
#include <vector>

namespace jamfam {

template <int D>
using Vec = Eigen::Matrix<double, D, 1>;
template <int D>
using Mat = Eigen::Matrix<double, D, D>;
template <int D>
using IVec = std::array<int, D>;

// Cartesian coordinates reach |gamma| L, so round-off in r grows like |gamma| 1e-16 L; at
// 1e3 it is 1e-13, the Newton tolerance. Larger strains: reduce gamma modulo 1 (same lattice).
inline constexpr double kMaxAbsGamma = 1e3;

template <int D>
class Cell {
  static_assert(D == 2 || D == 3, "jamfam models D = 2 and D = 3 only");

 public:
  Cell(double L, double gamma, double pure = 0.0);

  double L() const { return L_; }
  double gamma() const { return gamma_; }
  double pure() const { return pure_; }
  // Cell volume (area in 2D): L^D, independent of gamma.
  double volume() const { return std::pow(L_, D); }
  const Mat<D>& h() const { return h_; }
  const Mat<D>& h_inv() const { return h_inv_; }

  // Lattice translation n1 a1 + n2 a2 (+ n3 a3) = h n.
  Vec<D> lattice(const IVec<D>& n) const;
  // The strain rate of the images: d(h n)/d gamma = n2 dshift_dgamma() e_x (a2 slides along
  // x by Ly = L/(1 + e) per unit gamma; L in the Lees-Edwards cell).
  double dshift_dgamma() const { return h_(1, 1); }
  Vec<D> to_affine(const Vec<D>& x) const { return h_inv_ * x; }
  Vec<D> to_cartesian(const Vec<D>& s) const { return h_ * s; }

  // Wrap x into the cell (affine coordinates in [0,1)^D); returns the lattice vector m
  // with x = x_wrapped + h m.
  IVec<D> wrap(Vec<D>& x) const;

  // Calls visit(n, r) for EVERY lattice vector n with |dx + h n| < cutoff, where r = dx + h n.
  // The enumeration is exact (bounds by back-substitution through the triangular h, last
  // component first: y before x in 2D, the Lees-Edwards order), not a minimum image; so
  // it is correct for any gamma and for disks wider than L/2. cutoff must be > 0.
  template <class Visit>
  void for_each_image(const Vec<D>& dx, double cutoff, Visit&& visit) const;

 private:
  [[noreturn]] static void throw_nonfinite_separation();
  double L_, gamma_, pure_;
  Mat<D> h_, h_inv_;
};

// One pair (i, j) through one image: r = x_j - x_i + h n. For i == j only images with
// n lexicographically positive are listed (each self-image pair once).
template <int D>
struct ImagePair {
  int i, j;
  IVec<D> n;
  Vec<D> r;
};

// Every pair (i <= j) and image with |r| < cutoff(i, j). All pairs, all images: O(N^2).
template <int D>
std::vector<ImagePair<D>> all_image_pairs(const Cell<D>& cell, const std::vector<Vec<D>>& x,
                                          const std::function<double(int, int)>& cutoff);

// Bins per direction of cell_list_pairs' grid for this cell and largest cutoff; a count
// below 3 along any direction means cell_list_pairs falls back to all_image_pairs.
template <int D>
IVec<D> cell_list_grid(const Cell<D>& cell, double max_cutoff);

// The same set as all_image_pairs (same order of i, j within a pair; pairs in another order),
// from a cell list in affine coordinates: O(N) for a fixed density. Bins are sized from the
// largest cutoff (max_cutoff must bound cutoff(i, j)); a pair within it, through any image,
// is in neighbouring bins of the sheared grid (|ds_y| < rc/Ly, |ds_x| < rc (1 + |gamma_r|)/Lx
// with gamma_r = gamma - round(gamma), the same lattice); each candidate pair's images are
// then enumerated exactly as in all_image_pairs. Falls back to all pairs when the grid
// would have fewer than 3 bins along a direction.
template <int D>
std::vector<ImagePair<D>> cell_list_pairs(const Cell<D>& cell, const std::vector<Vec<D>>& x,
                                          const std::function<double(int, int)>& cutoff, double max_cutoff);

// The pair search every caller uses: all_image_pairs up to kCellListMinN particles,
// cell_list_pairs above (bench_pairs: 1.8x faster at N = 64, 5.7x at 512). The threshold keeps
// every result for N <= 64 bit-identical with earlier runs (the pairs come in another order).
inline constexpr int kCellListMinN = 64;
template <int D>
std::vector<ImagePair<D>> image_pairs(const Cell<D>& cell, const std::vector<Vec<D>>& x,
                                      const std::function<double(int, int)>& cutoff, double max_cutoff) {
  return static_cast<int>(x.size()) > kCellListMinN ? cell_list_pairs<D>(cell, x, cutoff, max_cutoff)
                                                    : all_image_pairs<D>(cell, x, cutoff);
}

// ---- implementation of the template member ----
template <int D>
template <class Visit>
void Cell<D>::for_each_image(const Vec<D>& dx, double cutoff, Visit&& visit) const {
  if (!dx.allFinite() || !(cutoff >= 0.0 && std::isfinite(cutoff))) throw_nonfinite_separation();
  // Shift dx to the principal cell first so the integer ranges below are small.
  Vec<D> s = h_inv_ * dx;
  IVec<D> base{};
  for (int k = 0; k < D; ++k) {
    base[k] = -static_cast<int>(std::floor(s[k] + 0.5));
    s[k] += base[k];
  }
  IVec<D> n{};
  const double rc2 = cutoff * cutoff;
  // Component k of r depends only on n_k..n_{D-1} (h upper triangular): fix n from the
  // last component down, carrying the remaining squared budget.
  auto rec = [&](auto&& self, int k, double budget, Vec<D>& r) -> void {
    double c = 0.0;  // component k of h (s + n) without the n_k L term
    c += h_(k, k) * s[k];
    for (int m = k + 1; m < D; ++m) c += h_(k, m) * (s[m] + n[m]);
    const double rad = std::sqrt(budget);
    const int lo = static_cast<int>(std::ceil((-rad - c) / h_(k, k)));
    const int hi = static_cast<int>(std::floor((rad - c) / h_(k, k)));
    for (int nk = lo; nk <= hi; ++nk) {
      const double rk = c + h_(k, k) * nk;
      const double left = budget - rk * rk;
      if (left <= 0.0) continue;
      n[k] = nk;
      r[k] = rk;
      if (k == 0) {
        IVec<D> full;
        for (int m = 0; m < D; ++m) full[m] = n[m] + base[m];
        visit(full, static_cast<const Vec<D>&>(r));
      } else {
        self(self, k - 1, left, r);
      }
    }
    n[k] = 0;
  };
  Vec<D> r = Vec<D>::Zero();
  rec(rec, D - 1, rc2, r);
}

}  // namespace jamfam
