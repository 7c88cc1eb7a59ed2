#include <catch2/catch.hpp>
#include <map>

#include "helpers.hpp"
#include "jamfam/network/network_key.hpp"

using namespace jamfam;

namespace {
// Re-derive the network and key of an exact configuration, as `jamfam check` does.
template <int D>
std::string key_of(const Configuration<D>& c) {
  auto on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
  REQUIRE(on.cert.certified);
  return network_key(on.net, on.cfg.shat, on.cfg.gamma);
}
// Lattice index vectors (n1, n2) in 2D, (n1, n2, n3) in 3D.
template <int D>
IVec<D> iv(int n1, int n2, int n3) {
  IVec<D> n{};
  n[0] = n1, n[1] = n2;
  if constexpr (D == 3) n[2] = n3;
  return n;
}
}  // namespace

TEMPLATE_TEST_CASE_SIG("network key is invariant under relabelling, lattice shifts, translation, inversion",
                       "[key]", ((int D), D), 2, 3) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    auto on = test::certified_onset<D>(16, 0.3, seed);
    const std::string k0 = network_key(on.net, on.cfg.shat, on.cfg.gamma);
    REQUIRE(key_of(on.cfg) == k0);
    const int N = on.cfg.N(), h = N / 2;
    {  // relabel: reverse small ones, rotate large ones
      auto c = on.cfg;
      for (int k = 0; k < h; ++k) c.x[k] = on.cfg.x[h - 1 - k];
      for (int k = 0; k < h; ++k) c.x[h + k] = on.cfg.x[h + (k + 3) % h];
      REQUIRE(key_of(c) == k0);
    }
    {  // lattice shifts of several particles change contact images, not the key
      auto c = on.cfg;
      const Cell<D> cell = c.cell();
      c.x[0] += cell.lattice(iv<D>(1, 0, 0));
      c.x[5] += cell.lattice(iv<D>(-2, 1, 1));
      c.x[11] += cell.lattice(iv<D>(0, -1, -1));
      auto moved = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
      bool images_changed = false;
      for (std::size_t q = 0; q < moved.net.contacts.size(); ++q)
        images_changed |= moved.net.contacts[q].n != on.net.contacts[q].n;
      REQUIRE(images_changed);
      REQUIRE(key_of(c) == k0);
    }
    {  // global translation (then wrapped back into the cell)
      auto c = on.cfg;
      const Cell<D> cell = c.cell();
      Vec<D> t = Vec<D>::Constant(0.23);
      t[0] = 0.37, t[1] = -0.61;
      for (auto& x : c.x) {
        x += t;
        cell.wrap(x);
      }
      REQUIRE(key_of(c) == k0);
    }
    {  // inversion r -> -r: a symmetry of every Lees-Edwards cell
      auto c = on.cfg;
      for (auto& x : c.x) x = -x;
      REQUIRE(key_of(c) == k0);
    }
    if constexpr (D == 3) {  // the mirror z -> -z: a symmetry of the 3D cell at every gamma
      auto c = on.cfg;
      for (auto& x : c.x) x[2] = -x[2];
      REQUIRE(key_of(c) == k0);
      for (auto& x : c.x) x = -x;  // with the inversion: the 180-degree rotation about z
      REQUIRE(key_of(c) == k0);
    }
  }
}

TEMPLATE_TEST_CASE_SIG("different networks get different keys; equal keys have equal phi_J", "[key]",
                       ((int D), D), 2, 3) {
  std::map<std::string, double> phi_of_key;
  std::map<long long, std::string> key_of_phi;  // phi rounded to 1e-10 (isostatic packings)
  std::map<std::string, int> n_iso_keys;
  // N = 6 disks / 8 spheres: small enough that seeds repeat packings (3D N = 8 is often
  // hyperstatic: those seeds are skipped).
  int repeats = 0;
  for (std::uint64_t seed = 0; seed < (D == 2 ? 40u : 150u); ++seed) {
    auto r = protocol1<D>(D == 2 ? 6 : 8, 0.2, seed, Protocol1Params{});
    if (!r.certified) continue;
    const auto& on = r.onset;
    const std::string k = network_key(on.net, on.cfg.shat, on.cfg.gamma);
    auto it = phi_of_key.find(k);
    if (it != phi_of_key.end()) {
      REQUIRE(std::abs(it->second - on.phi) < 1e-10);
      ++repeats;
    }
    phi_of_key[k] = on.phi;
    // Distinct isostatic networks have distinct phi_J here. Hyperstatic ones need not: at 3D
    // N = 8, gamma = 0.2 seeds 103 and 107 (and 59, 133) reach two networks, 18 contacts, 3
    // self-stresses, whose phi_J agree to 1e-16 -- an over-constrained sub-structure fixes
    // phi_J and the rest closes its contacts in two ways (their force lists differ).
    if (!on.cert.hyperstatic) key_of_phi[std::llround(on.phi * 1e10)] = k, ++n_iso_keys[k];
  }
  REQUIRE(phi_of_key.size() >= 3);                  // several distinct packings found
  REQUIRE(repeats >= 3);                            // and some found more than once
  REQUIRE(key_of_phi.size() == n_iso_keys.size());  // distinct phi <=> distinct key (isostatic)
}

TEMPLATE_TEST_CASE_SIG("same graph, different winding: a different key", "[key]", ((int D), D), 2, 3) {
  auto on = test::certified_onset<D>(16, 0.1, 4);
  const std::string k0 = network_key(on.net, on.cfg.shat, on.cfg.gamma);
  for (std::size_t c : {std::size_t{0}, on.net.contacts.size() / 2}) {
    auto net = on.net;
    net.contacts[c].n[0] += 1;  // one more turn around x for one contact: not a gauge change
    REQUIRE(network_key(net, on.cfg.shat, on.cfg.gamma) != k0);
  }
  // The same change applied as a gauge transformation (all contacts of one particle) is not.
  auto net = on.net;
  const int p = net.contacts[0].i;
  for (auto& c : net.contacts) {
    if (c.i == p) c.n[1] += 1;  // x_p -> x_p - a2: contacts from p gain +a2 ...
    if (c.j == p) c.n[1] -= 1;  // ... contacts to p lose it
  }
  REQUIRE(network_key(net, on.cfg.shat, on.cfg.gamma) == k0);
  if constexpr (D == 3) {  // the same two checks along a3
    auto wound = on.net;
    wound.contacts[0].n[2] += 1;
    REQUIRE(network_key(wound, on.cfg.shat, on.cfg.gamma) != k0);
    auto gauge = on.net;
    for (auto& c : gauge.contacts) {
      if (c.i == p) c.n[2] += 1;
      if (c.j == p) c.n[2] -= 1;
    }
    REQUIRE(network_key(gauge, on.cfg.shat, on.cfg.gamma) == k0);
  }
}

TEMPLATE_TEST_CASE_SIG("key distinguishes species: swapping a small and a large particle's role changes it",
                       "[key]", ((int D), D), 2, 3) {
  auto on = test::certified_onset<D>(D == 2 ? 6 : 16, 0.1, 1);
  auto shat = on.cfg.shat;
  std::swap(shat[0], shat[on.cfg.N() - 1]);
  REQUIRE(network_key(on.net, shat, on.cfg.gamma) != network_key(on.net, on.cfg.shat, on.cfg.gamma));
}

TEMPLATE_TEST_CASE_SIG("key is periodic in gamma: the same positions at gamma + k give the same key", "[key]",
                       ((int D), D), 2, 3) {
  auto on = test::certified_onset<D>(16, 0.3, 6);
  const std::string k0 = network_key(on.net, on.cfg.shat, on.cfg.gamma);
  for (double dk : {1.0, -1.0, 7.0}) {
    auto c = on.cfg;
    c.gamma += dk;
    REQUIRE(key_of(c) == k0);
  }
}

TEST_CASE("key of a symmetric crystal: the minimum over the automorphism group is used", "[key]") {
  // Four equal disks on a square lattice (z = 4): a large automorphism group. Relabelling,
  // a lattice shift of one disk and translation must leave the key alone; one winding changed
  // must not.
  ContactNetwork<2> net;
  net.N = 4;
  net.rattler.assign(4, 0);
  // Sites 0 (0,0), 1 (1/2,0), 2 (0,1/2), 3 (1/2,1/2) of a unit cell with spacing 1/2.
  net.contacts = {{0, 1, {0, 0}}, {1, 0, {1, 0}}, {2, 3, {0, 0}}, {3, 2, {1, 0}},
                  {0, 2, {0, 0}}, {2, 0, {0, 1}}, {1, 3, {0, 0}}, {3, 1, {0, 1}}};
  const std::vector<double> shat(4, 1.0);
  const std::string k0 = network_key(net, shat, 0.0);
  auto permuted = net;  // relabel by the permutation 0->3, 1->2, 2->1, 3->0
  const int perm[4] = {3, 2, 1, 0};
  for (auto& c : permuted.contacts) c.i = perm[c.i], c.j = perm[c.j];
  REQUIRE(network_key(permuted, shat, 0.0) == k0);
  auto shifted = net;  // disk 2 moved by -a2: contacts from 2 gain +a2, contacts to 2 lose it
  for (auto& c : shifted.contacts) {
    if (c.i == 2) c.n[1] += 1;
    if (c.j == 2) c.n[1] -= 1;
  }
  REQUIRE(network_key(shifted, shat, 0.0) == k0);
  auto wound = net;
  wound.contacts[0].n[1] += 1;
  REQUIRE(network_key(wound, shat, 0.0) != k0);
}

TEST_CASE("key of a simple cubic crystal of 8 spheres: a group beyond the limit is a clear error",
          "[key][3d]") {
  // Sites (i, j, k)/2; every neighbour pair touches twice (directly and through the image
  // along its axis), so the contact multigraph has 48 x 2^12 automorphisms: more than the
  // 20000 the key enumerates. network_key says so instead of returning a partial minimum.
  ContactNetwork<3> net;
  net.N = 8;
  net.rattler.assign(8, 0);
  for (int s = 0; s < 8; ++s)
    for (int axis = 0; axis < 3; ++axis) {
      if ((s >> axis) & 1) continue;  // from the lower site of each pair along the axis
      const int t = s | (1 << axis);
      IVec<3> direct{}, image{};
      image[axis] = -1;  // x_t - x_s + h n has length 1/2 for n = 0 and n = -e_axis
      net.contacts.push_back({s, t, direct});
      net.contacts.push_back({s, t, image});
    }
  REQUIRE(net.contacts.size() == 24);
  REQUIRE_THROWS_WITH(network_key(net, std::vector<double>(8, 1.0), 0.0), Catch::Contains("20000"));
}
