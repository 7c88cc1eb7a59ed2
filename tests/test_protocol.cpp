#include <catch2/catch.hpp>
#include <cstring>

#include "helpers.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/network/network_key.hpp"

using namespace jamfam;

TEMPLATE_TEST_CASE_SIG("protocol 1 is deterministic: same seed, same packing, bit for bit", "[protocol]",
                       ((int D), D), 2, 3) {
  Protocol1Params p;
  auto a = protocol1<D>(16, 0.25, 77, p);
  auto b = protocol1<D>(16, 0.25, 77, p);
  REQUIRE(a.certified);
  REQUIRE(std::memcmp(&a.onset.phi, &b.onset.phi, sizeof(double)) == 0);
  REQUIRE(a.onset.cfg.x.size() == b.onset.cfg.x.size());
  for (std::size_t k = 0; k < a.onset.cfg.x.size(); ++k)
    REQUIRE(std::memcmp(a.onset.cfg.x[k].data(), b.onset.cfg.x[k].data(), D * sizeof(double)) == 0);
  REQUIRE(a.fire_iterations == b.fire_iterations);
  REQUIRE(a.steps.size() == b.steps.size());
  auto c = protocol1<D>(16, 0.25, 78, p);
  REQUIRE(c.onset.phi != a.onset.phi);
}

TEMPLATE_TEST_CASE_SIG("protocol 1 step records chain up and give l for every step", "[protocol]",
                       ((int D), D), 2, 3) {
  auto r = protocol1<D>(16, 0.1, 3, Protocol1Params{});
  REQUIRE(r.certified);
  REQUIRE(static_cast<long>(r.steps.size()) == r.minimisations - 1);
  for (std::size_t k = 0; k + 1 < r.steps.size(); ++k)
    REQUIRE(r.steps[k + 1].phi == Approx(r.steps[k].phi + r.steps[k].dphi).margin(1e-15));
  double l_comp = 0;
  for (const auto& s : r.steps) {
    REQUIRE(s.l >= 0);
    if (s.dphi > 0) l_comp += s.l;
  }
  REQUIRE(l_comp > 0);  // compression moves particles
  REQUIRE(r.steps.front().dphi == Protocol1Params{}.dphi0);
}

// The fast path (early Newton) must land on the packing the full bisection finds.
TEMPLATE_TEST_CASE_SIG("fast finish and full bisection agree on network key and phi_J (>= 100 seeds each N)",
                       "[protocol][fast-vs-bisection]", ((int D), D), 2, 3) {
  struct Case {
    int N;
    double gamma;
    int seeds;
  };
  // 3D: N = 12 (not 8, where a quarter of the runs are hyperstatic and neither certifies).
  const std::vector<Case> cases = D == 2 ? std::vector<Case>{{6, 0.5, 100}, {16, 0.1, 100}, {32, 0.1, 100}}
                                         : std::vector<Case>{{12, 0.5, 100}, {16, 0.1, 100}, {32, 0.1, 100}};
  for (const Case cs : cases) {
    Protocol1Params fast, full;
    fast.finish = Finish::Fast;
    full.finish = Finish::Bisection;
    int both = 0, shorter = 0;
    double worst = 0;
    for (int s = 0; s < cs.seeds; ++s) {
      auto a = protocol1<D>(cs.N, cs.gamma, s, fast);
      auto b = protocol1<D>(cs.N, cs.gamma, s, full);
      if (!a.certified || !b.certified) continue;
      ++both;
      shorter += a.minimisations < b.minimisations;
      CAPTURE(cs.N, s);
      REQUIRE(a.minimisations <= b.minimisations);
      REQUIRE(network_key(a.onset.net, a.onset.cfg.shat, a.onset.cfg.gamma) ==
              network_key(b.onset.net, b.onset.cfg.shat, b.onset.cfg.gamma));
      worst = std::max(worst, std::abs(a.onset.phi - b.onset.phi));
      REQUIRE(std::abs(a.onset.phi - b.onset.phi) <= 1e-13);
    }
    REQUIRE(both >= cs.seeds * 95 / 100);
    // The fast path really ran: it skips the bisection's last minimisations (fewer for
    // every seed measured, 100 of 100 at each N, D = 2 and 3). phi_J agrees to 2.2e-15
    // (measured), so 1e-13 (the Newton tolerance) is the limit above.
    REQUIRE(shorter >= both * 9 / 10);
  }
}

TEMPLATE_TEST_CASE_SIG("phi_J is reproducible to 1e-13 across re-solves from other starts", "[protocol]",
                       ((int D), D), 2, 3) {
  int checked = 0;
  for (std::uint64_t s = 0; s < 10; ++s) {
    Protocol1Params p;
    p.finish = Finish::Bisection;
    auto r = protocol1<D>(32, 0.1, s, p);
    if (!r.certified) continue;
    // (a) the FIRE packing with particles relabelled within each species (another pinned
    //     particle, another unknown ordering), (b) the exact onset perturbed by 1e-7.
    auto relabelled = r.fire_packing;
    const int h = relabelled.N() / 2;
    for (int k = 0; k < h; ++k) relabelled.x[k] = r.fire_packing.x[(k + 5) % h];
    for (int k = 0; k < h; ++k) relabelled.x[h + k] = r.fire_packing.x[h + (h - 1 - k)];
    auto a = exact_onset(relabelled, ContactParams{}, NewtonParams{}, CertParams{});
    auto perturbed = r.onset.cfg;
    Rng rng(s);
    for (auto& x : perturbed.x)
      for (int k = 0; k < D; ++k) x[k] += 1e-7 * (rng.uniform() - 0.5);
    auto b = exact_onset(perturbed, ContactParams{1e-5}, NewtonParams{}, CertParams{});
    CAPTURE(s);
    REQUIRE(a.newton.iterations >= 1);
    REQUIRE(b.newton.iterations >= 1);
    REQUIRE(std::abs(a.phi - r.onset.phi) <= 1e-13);
    REQUIRE(std::abs(b.phi - r.onset.phi) <= 1e-13);
    ++checked;
  }
  REQUIRE(checked >= 5);
}

TEMPLATE_TEST_CASE_SIG("protocol 1 at gamma + k is the same packing (period), reported at the user's gamma",
                       "[protocol]", ((int D), D), 2, 3) {
  // The work is done at gamma - floor(gamma); for dyadic gamma that reduction is exact, so
  // the runs are bit-identical up to the basis of the report. (For other gamma it differs by
  // round-off, and the chaotic FIRE trajectory may then reach another packing.)
  Protocol1Params p;
  for (double g : {0.25, 0.5, -0.375}) {
    auto a = protocol1<D>(16, g, 4, p);
    auto b = protocol1<D>(16, g + 1.0, 4, p);
    auto c = protocol1<D>(16, g - 3.0, 4, p);
    REQUIRE(a.certified);
    REQUIRE(b.certified);
    REQUIRE(c.certified);
    REQUIRE(b.onset.cfg.gamma == g + 1.0);
    REQUIRE(std::abs(a.onset.phi - b.onset.phi) <= 1e-13);
    REQUIRE(std::abs(a.onset.phi - c.onset.phi) <= 1e-13);
    REQUIRE(network_key(a.onset.net, a.onset.cfg.shat, g) ==
            network_key(b.onset.net, b.onset.cfg.shat, g + 1.0));
    REQUIRE(network_key(a.onset.net, a.onset.cfg.shat, g) ==
            network_key(c.onset.net, c.onset.cfg.shat, g - 3.0));
  }
  auto far = protocol1<D>(16, 100.1, 4, p);  // large strains work (computed at 0.1)
  REQUIRE(far.certified);
  REQUIRE(far.onset.cfg.gamma == 100.1);
}

TEST_CASE("protocol parameters are validated", "[protocol][bad-input]") {
  Protocol1Params p;
  p.phi0 = 0.6;
  REQUIRE_THROWS_AS(protocol1<2>(6, 0.1, 0, p), InvalidArgument);
  REQUIRE_THROWS_AS(protocol1<2>(7, 0.1, 0, Protocol1Params{}), InvalidArgument);
  REQUIRE_THROWS_AS(protocol1<2>(6, NAN, 0, Protocol1Params{}), InvalidArgument);
}

TEST_CASE("protocol 1 works in 3D (compiled and exercised)", "[protocol][3d]") {
  auto r = protocol1<3>(16, 0.1, 1, Protocol1Params{});
  INFO(r.failure);
  REQUIRE(r.certified);
  REQUIRE(r.onset.cert.n_contacts == 3 * r.onset.cert.n_backbone - 2);
}
