// Golden references: where behaviour must not drift. A change of FIRE's trajectory, of the
// compression schedule or of the key moves every basin statistic without failing any
// property test (each run is still a certified packing), so for a few fixed seeds the exact
// outcome of protocol 1 is pinned here.
//
// Written once from a reviewed run (JAMFAM_GOLDEN_PRINT=1 build/tests/jamfam_tests "[golden]" prints the
// table; reviewed: every one certified and passing test::onset_problems). The integers (FIRE iterations,
// minimisations) are exact for this compiler and flags (Debian 12, g++ 12, -O2 Release; CI is the same);
// phi_J is compared to 1e-13, the Newton tolerance, so a change of round-off alone does not fail. If a change
// is meant to alter trajectories (a new FIRE variant, a new schedule), regenerate with
// JAMFAM_GOLDEN_PRINT=1 and say so in the commit.
#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>

#include "helpers.hpp"
#include "jamfam/network/network_key.hpp"

using namespace jamfam;

namespace {
struct Golden {
  int dim, N;
  double gamma;
  std::uint64_t seed;
  double phi;
  const char* digest;  // key_digest of the network key
  long fire_iterations, minimisations;
};
const Golden kGolden[] = {
#include "golden_protocol1.inc"
};

template <int D>
void check_golden(const Golden& g) {
  const auto r = protocol1<D>(g.N, g.gamma, g.seed, Protocol1Params{});
  REQUIRE(r.certified);
  const std::string why = test::onset_problems(r.onset);
  INFO(why);
  REQUIRE(why.empty());
  const std::string digest = key_digest(network_key(r.onset.net, r.onset.cfg.shat, g.gamma));
  if (std::getenv("JAMFAM_GOLDEN_PRINT")) {  // regenerate tests/golden_protocol1.inc
    std::printf("    {%d, %d, %.17g, %llu, %.17g, \"%s\", %ld, %ld},\n", D, g.N, g.gamma,
                static_cast<unsigned long long>(g.seed), r.onset.phi, digest.c_str(), r.fire_iterations,
                r.minimisations);
    return;
  }
  CAPTURE(D, g.N, g.gamma, g.seed);
  REQUIRE(std::abs(r.onset.phi - g.phi) <= 1e-13);
  REQUIRE(digest == g.digest);
  REQUIRE(r.minimisations == g.minimisations);
  REQUIRE(r.fire_iterations == g.fire_iterations);
}
}  // namespace

TEST_CASE("golden: protocol 1 for fixed seeds gives the reviewed phi_J, key and FIRE iteration counts",
          "[golden][protocol]") {
  for (const auto& g : kGolden) {
    if (g.dim == 2)
      check_golden<2>(g);
    else
      check_golden<3>(g);
  }
}
