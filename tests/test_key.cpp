#include <catch2/catch.hpp>
#include <map>

#include "helpers.hpp"
#include "jamfam/network_key.hpp"

using namespace jamfam;

namespace {
// Re-derive the network and key of an exact configuration, as `jamfam check` does.
std::string key_of(const Configuration<2>& c) {
  auto on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
  REQUIRE(on.cert.certified);
  return network_key(on.net, on.cfg.shat, on.cfg.gamma);
}
}  // namespace

TEST_CASE("network key is invariant under relabelling, lattice shifts, translation, inversion", "[key]") {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    auto on = test::certified_onset(16, 0.3, seed);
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
      const Cell<2> cell = c.cell();
      c.x[0] += cell.lattice({1, 0});
      c.x[5] += cell.lattice({-2, 1});
      c.x[11] += cell.lattice({0, -1});
      auto moved = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
      bool images_changed = false;
      for (std::size_t q = 0; q < moved.net.contacts.size(); ++q)
        images_changed |= moved.net.contacts[q].n != on.net.contacts[q].n;
      REQUIRE(images_changed);
      REQUIRE(key_of(c) == k0);
    }
    {  // global translation (then wrapped back into the cell)
      auto c = on.cfg;
      const Cell<2> cell = c.cell();
      for (auto& x : c.x) {
        x += Vec<2>(0.37, -0.61);
        cell.wrap(x);
      }
      REQUIRE(key_of(c) == k0);
    }
    {  // inversion r -> -r: a symmetry of every Lees-Edwards cell
      auto c = on.cfg;
      for (auto& x : c.x) x = -x;
      REQUIRE(key_of(c) == k0);
    }
  }
}

TEST_CASE("different networks get different keys; equal keys have equal phi_J", "[key]") {
  std::map<std::string, double> phi_of_key;
  std::map<long long, std::string> key_of_phi;  // phi rounded to 1e-10
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    auto on = test::certified_onset(6, 0.2, seed);
    const std::string k = network_key(on.net, on.cfg.shat, on.cfg.gamma);
    auto it = phi_of_key.find(k);
    if (it != phi_of_key.end()) REQUIRE(std::abs(it->second - on.phi) < 1e-10);
    phi_of_key[k] = on.phi;
    key_of_phi[std::llround(on.phi * 1e10)] = k;
  }
  REQUIRE(phi_of_key.size() >= 3);                  // several distinct packings found
  REQUIRE(key_of_phi.size() == phi_of_key.size());  // distinct phi <=> distinct key here
}

TEST_CASE("same graph, different winding: a different key", "[key]") {
  auto on = test::certified_onset(16, 0.1, 4);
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
}

TEST_CASE("key distinguishes species: swapping a small and a large disk's role changes it", "[key]") {
  auto on = test::certified_onset(6, 0.1, 1);
  auto shat = on.cfg.shat;
  std::swap(shat[0], shat[5]);
  REQUIRE(network_key(on.net, shat, on.cfg.gamma) != network_key(on.net, on.cfg.shat, on.cfg.gamma));
}

TEST_CASE("key is periodic in gamma: the same positions at gamma + k give the same key", "[key]") {
  auto on = test::certified_onset(16, 0.3, 6);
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
