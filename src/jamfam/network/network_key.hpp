// Canonical key of a periodic contact network (a "voltage graph": each contact carries the
// lattice image n of r_c = x_j - x_i + h n).
//
// Invariant under: relabelling particles of the same size; moving any particle by a lattice
// vector (a gauge change n_c -> n_c + m_i - m_j on its contacts); global translation (the
// key does not use positions); and the inversion r -> -r (n_c -> -n_c), a symmetry of every
// Lees-Edwards cell: a packing and its 180-degree rotation are one packing. In 3D also the
// mirror z -> -z (n3 -> -n3), a symmetry of the 3D cell at every gamma (a3 = (0, 0, L) is
// normal to the shear plane); with the inversion it makes the 180-degree rotation about z,
// so the 3D key is invariant under the whole point group {1, -1, m_z, 2_z} of the sheared
// cell. Two networks with the same graph but different windings get different keys. Not
// identified: the mirror x -> -x, which maps gamma to -gamma (a symmetry of the cell only at
// gamma = 0, 1/2). Keys start "k2;d2" (2D) and "k3;d3" (3D).
//
// Method: nauty canonically labels the graph whose vertices are the particles (coloured by
// size and rattler status) and one vertex per contact (so multi-contacts through different
// images are kept apart). Under each automorphism of that graph, and for n and -n (and n3 -> -n3 in 3D), the
// voltages are gauge-fixed on a canonical BFS spanning forest; the key is the
// lexicographically least voltage list.
#pragma once
#include <string>
#include <vector>

#include "jamfam/network/network.hpp"

namespace jamfam {

// gamma: the cell's strain; images are re-expressed in the basis of gamma reduced to [0, 1),
// so the key of a packing is periodic in gamma (gamma and gamma + 1 are the same lattice); a
// network with fixed images (a traced family) has one key per integer window of gamma
// (docs/families.md, "Identity"). Rattlers enter
// as counts per size only. Throws NumericError if the automorphism group of the backbone
// network exceeds 20000 elements (no disordered packing comes close; a crystal might).
template <int D>
std::string network_key(const ContactNetwork<D>& net, const std::vector<double>& shat, double gamma);

// 16-hex-digit FNV-1a digest of a key, for display only (the key itself is the identity).
std::string key_digest(const std::string& key);

}  // namespace jamfam
