// The only translation unit that includes CGAL.
#include "jamfam/geometry/power_pairs.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Regular_triangulation_2.h>
#include <CGAL/Regular_triangulation_vertex_base_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <set>
#include <string>
#include <tuple>

#include "jamfam/base/errors.hpp"

namespace jamfam {

namespace {
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
struct Tag {
  int particle;
  IVec<2> n;     // lattice offset of this copy relative to the particle's original position
  bool primary;  // the copy in the primary cell (edges far out in the patch are not periodic)
};
using Vb0 = CGAL::Regular_triangulation_vertex_base_2<K>;
using Vb = CGAL::Triangulation_vertex_base_with_info_2<Tag, K, Vb0>;
using Fb = CGAL::Regular_triangulation_face_base_2<K>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using RT = CGAL::Regular_triangulation_2<K, Tds>;
using WP = K::Weighted_point_2;
}  // namespace

std::vector<ImagePair<2>> power_triangulation_pairs(const Cell<2>& cell, const std::vector<Vec<2>>& x,
                                                    const std::vector<double>& radius, int layers) {
  if (radius.size() != x.size()) throw InvalidArgument("power_triangulation_pairs: one radius per disk");
  if (layers < 1 || layers > 4) throw InvalidArgument("power_triangulation_pairs: layers in [1, 4]");
  const int N = static_cast<int>(x.size());
  std::vector<std::pair<WP, Tag>> pts;
  pts.reserve(static_cast<std::size_t>(N) * (2 * layers + 1) * (2 * layers + 1));
  for (int i = 0; i < N; ++i) {
    if (!x[i].allFinite()) throw InvalidArgument("power_triangulation_pairs: non-finite position");
    Vec<2> w = x[i];
    const IVec<2> m = cell.wrap(w);  // x_i = w + h m
    for (int a = -layers; a <= layers; ++a)
      for (int b = -layers; b <= layers; ++b) {
        const Vec<2> p = w + cell.lattice({a, b});
        // This copy sits at x_i + h (a - m0, b - m1).
        pts.push_back({WP(K::Point_2(p[0], p[1]), radius[i] * radius[i]),
                       Tag{i, {a - m[0], b - m[1]}, a == 0 && b == 0}});
      }
  }
  RT rt(pts.begin(), pts.end());
  std::set<std::tuple<int, int, int, int>> seen;
  std::vector<ImagePair<2>> out;
  for (auto e = rt.finite_edges_begin(); e != rt.finite_edges_end(); ++e) {
    const auto u = e->first->vertex(RT::cw(e->second)), v = e->first->vertex(RT::ccw(e->second));
    Tag a = u->info(), b = v->info();
    if (!a.primary && !b.primary) continue;
    // Separation x_j - x_i + h n with n = n_b - n_a; order i <= j (swap negates n).
    int i = a.particle, j = b.particle;
    IVec<2> n{b.n[0] - a.n[0], b.n[1] - a.n[1]};
    if (i > j || (i == j && (n[1] < 0 || (n[1] == 0 && n[0] < 0)))) {
      std::swap(i, j);
      n = {-n[0], -n[1]};
    }
    if (i == j && n[0] == 0 && n[1] == 0) continue;
    if (!seen.insert({i, j, n[0], n[1]}).second) continue;
    out.push_back({i, j, n, x[j] - x[i] + cell.lattice(n)});
  }
  return out;
}

}  // namespace jamfam
