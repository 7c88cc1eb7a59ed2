// Neighbour pairs from CGAL's regular (power) triangulation of the disks and their periodic
// images (issue 6). CGAL 5.5's periodic 2D triangulation takes square domains only, so a
// sheared cell is handled with explicit images: the wrapped disks and their copies shifted
// by h m, m in {-k..k}^2, go into one Regular_triangulation_2 with weights r_i^2.
//
// Every pair of tangent, otherwise non-overlapping disks is an edge (its tangent point has
// zero power to both and positive power to every other disk), so the edge set holds every
// contact of an exact packing, and the pairs that can touch next under a small deformation
// are among the edges too. Overlapping disks (a FIRE packing) can hide a pair behind a third
// disk: use the cutoff searches of cell.hpp for energies.
#pragma once
#include <vector>

#include "jamfam/geometry/cell.hpp"

namespace jamfam {

// The edges of the power triangulation as image pairs (i <= j; for i == j only n
// lexicographically positive), each once, with r = x_j - x_i + h n; images within
// `layers` cells of the primary one (1 suffices when every disk is smaller than L/3).
// 2D only. radius.size() == x.size().
std::vector<ImagePair<2>> power_triangulation_pairs(const Cell<2>& cell, const std::vector<Vec<2>>& x,
                                                    const std::vector<double>& radius, int layers = 1);

}  // namespace jamfam
