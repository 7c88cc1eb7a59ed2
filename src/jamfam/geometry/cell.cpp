#include "jamfam/geometry/cell.hpp"

#include <string>

#include "jamfam/base/errors.hpp"

namespace jamfam {

template <int D>
Cell<D>::Cell(double L, double gamma, double pure) : L_(L), gamma_(gamma), pure_(pure) {
  if (!(std::isfinite(L) && L > 0.0))
    throw InvalidArgument("cell: L must be finite and > 0, got " + std::to_string(L));
  if (!std::isfinite(gamma))
    throw InvalidArgument("cell: shear strain gamma must be finite, got " + std::to_string(gamma));
  // Integer image offsets must fit in an int; the lattice is periodic in gamma with period 1,
  // so a user with a larger strain can reduce it (not done silently here: positions change).
  if (std::abs(gamma) > kMaxAbsGamma)
    throw InvalidArgument(
        "cell: |gamma| must be <= 1e3 (round-off grows with |gamma|; the lattice has period 1 in gamma, so "
        "reduce it), got " +
        std::to_string(gamma));
  if (!(std::isfinite(pure) && pure > -0.5 && pure <= 100.0))
    throw InvalidArgument("cell: pure-shear strain must be finite in (-0.5, 100], got " +
                          std::to_string(pure));
  h_ = Mat<D>::Identity() * L;
  h_(0, 0) = L * (1.0 + pure);
  h_(1, 1) = L / (1.0 + pure);
  h_(0, 1) = gamma * h_(1, 1);
  h_inv_ = h_.inverse();
}

template <int D>
void Cell<D>::throw_nonfinite_separation() {
  throw InvalidArgument("cell: pair search got a non-finite separation or cutoff (NaN or inf position)");
}

template <int D>
Vec<D> Cell<D>::lattice(const IVec<D>& n) const {
  Vec<D> v;
  for (int k = 0; k < D; ++k) v[k] = n[k];
  return h_ * v;
}

template <int D>
IVec<D> Cell<D>::wrap(Vec<D>& x) const {
  Vec<D> s = h_inv_ * x;
  IVec<D> m{};
  for (int k = 0; k < D; ++k) {
    m[k] = static_cast<int>(std::floor(s[k]));
    s[k] -= m[k];
    if (s[k] >= 1.0) {  // floor of a value just below an integer can round up
      s[k] -= 1.0;
      m[k] += 1;
    }
  }
  x = h_ * s;
  return m;
}

namespace {
// Append the images of pair (i, j) within cutoff (the all_image_pairs rule for i == j).
template <int D>
void add_images(const Cell<D>& cell, const std::vector<Vec<D>>& x, int i, int j, double rc,
                std::vector<ImagePair<D>>& out) {
  const Vec<D> dx = x[j] - x[i];
  cell.for_each_image(dx, rc, [&](const IVec<D>& img, const Vec<D>& r) {
    if (i == j) {
      bool zero = true, positive = false;
      for (int k = D - 1; k >= 0; --k)
        if (img[k] != 0) {
          zero = false;
          positive = img[k] > 0;
          break;
        }
      if (zero || !positive) return;
    }
    out.push_back({i, j, img, r});
  });
}
}  // namespace

template <int D>
std::vector<ImagePair<D>> all_image_pairs(const Cell<D>& cell, const std::vector<Vec<D>>& x,
                                          const std::function<double(int, int)>& cutoff) {
  std::vector<ImagePair<D>> out;
  const int n = static_cast<int>(x.size());
  for (int i = 0; i < n; ++i) {
    for (int j = i; j < n; ++j) {
      add_images(cell, x, i, j, cutoff(i, j), out);
    }
  }
  return out;
}

template <int D>
IVec<D> cell_list_grid(const Cell<D>& cell, double max_cutoff) {
  const double gr = cell.gamma() - std::round(cell.gamma());
  const Cell<D> red(cell.L(), gr, cell.pure());
  IVec<D> nb{};
  nb[0] = static_cast<int>(std::floor(red.h()(0, 0) / (max_cutoff * (1.0 + std::abs(gr)))));
  for (int k = 1; k < D; ++k) nb[k] = static_cast<int>(std::floor(red.h()(k, k) / max_cutoff));
  return nb;
}

template <int D>
std::vector<ImagePair<D>> cell_list_pairs(const Cell<D>& cell, const std::vector<Vec<D>>& x,
                                          const std::function<double(int, int)>& cutoff, double max_cutoff) {
  const int n = static_cast<int>(x.size());
  const double gr = cell.gamma() - std::round(cell.gamma());
  const Cell<D> red(cell.L(), gr, cell.pure());  // the same lattice, a compact basis for binning
  const IVec<D> nb = cell_list_grid(cell, max_cutoff);
  bool small = false;
  for (int k = 0; k < D; ++k) small = small || nb[k] < 3;
  if (small) return all_image_pairs<D>(cell, x, cutoff);
  // Bin every particle by its affine coordinates in [0, 1)^D.
  auto bin_of = [&](const Vec<D>& xi) {
    Vec<D> s = red.to_affine(xi);
    IVec<D> b{};
    for (int k = 0; k < D; ++k) {
      double f = s[k] - std::floor(s[k]);
      b[k] = std::min(nb[k] - 1, static_cast<int>(f * nb[k]));
    }
    return b;
  };
  auto flat = [&](const IVec<D>& b) {
    int f = 0;
    for (int k = D - 1; k >= 0; --k) f = f * nb[k] + b[k];
    return f;
  };
  int nbins = 1;
  for (int k = 0; k < D; ++k) nbins *= nb[k];
  std::vector<std::vector<int>> bins(nbins);
  std::vector<IVec<D>> where(n);
  for (int i = 0; i < n; ++i) {
    if (!x[i].allFinite()) throw InvalidArgument("cell_list_pairs: non-finite position");
    where[i] = bin_of(x[i]);
    bins[flat(where[i])].push_back(i);
  }
  std::vector<ImagePair<D>> out;
  std::vector<int> nbr;
  for (int i = 0; i < n; ++i) {
    // The 3^D neighbouring bins (distinct after wrapping, since nb >= 3).
    nbr.clear();
    IVec<D> off{};
    for (int c = 0; c < static_cast<int>(std::pow(3, D)); ++c) {
      int t = c;
      IVec<D> b{};
      for (int k = 0; k < D; ++k) {
        off[k] = t % 3 - 1;
        t /= 3;
        b[k] = ((where[i][k] + off[k]) % nb[k] + nb[k]) % nb[k];
      }
      nbr.push_back(flat(b));
    }
    for (int f : nbr)
      for (int j : bins[f])
        if (j >= i) add_images(cell, x, i, j, cutoff(i, j), out);
  }
  return out;
}

template class Cell<2>;
template class Cell<3>;
template std::vector<ImagePair<2>> all_image_pairs(const Cell<2>&, const std::vector<Vec<2>>&,
                                                   const std::function<double(int, int)>&);
template std::vector<ImagePair<3>> all_image_pairs(const Cell<3>&, const std::vector<Vec<3>>&,
                                                   const std::function<double(int, int)>&);
template IVec<2> cell_list_grid<2>(const Cell<2>&, double);
template IVec<3> cell_list_grid<3>(const Cell<3>&, double);
template std::vector<ImagePair<2>> cell_list_pairs(const Cell<2>&, const std::vector<Vec<2>>&,
                                                   const std::function<double(int, int)>&, double);
template std::vector<ImagePair<3>> cell_list_pairs(const Cell<3>&, const std::vector<Vec<3>>&,
                                                   const std::function<double(int, int)>&, double);

}  // namespace jamfam
