#include <catch2/catch.hpp>

#include "helpers.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/onset_finder.hpp"
#include "jamfam/solvers/onset_ipopt.hpp"
#include "jamfam/protocols/protocol.hpp"

using namespace jamfam;

TEMPLATE_TEST_CASE_SIG("Ipopt onset from random starts: certified, KKT multipliers are the self-stress",
                       "[ipopt]", ((int D), D), 2, 3) {
  for (int N : D == 2 ? std::vector<int>{6, 16, 32} : std::vector<int>{12, 16}) {
    int certified = 0;
    for (std::uint64_t seed = 0; seed < 6; ++seed) {
      const auto start = random_configuration<D>(N, 0.2, 0.4, seed);
      const auto r = ipopt_onset<D>(start, IpoptOnsetParams{}, NewtonParams{}, CertParams{});
      CAPTURE(N, seed, r.reason, r.ipopt_iterations, r.rounds);
      if (r.status != IpoptOnsetStatus::Certified) {
        // Allowed: a failure with its reason (never a wrong packing called certified).
        REQUIRE(!r.reason.empty());
        REQUIRE(!r.onset.cert.certified);
        continue;
      }
      ++certified;
      const std::string why = test::onset_problems(r.onset);  // judged independently
      INFO(why);
      REQUIRE(why.empty());
      // Newton moved the Ipopt optimum by little: Ipopt's tol is 1e-10, and phi_ipopt lies
      // below phi_J by 2e-11 (N = 6) to 3.5e-10 (N = 32) (measured, D = 2 and 3): 1e-9.
      REQUIRE(std::abs(r.phi_ipopt - r.onset.phi) < 1e-9);
      // Multipliers -2 lambda |r| are the contact forces up to one scale (deviation 1e-10 to
      // 3.6e-6 measured): 1e-5.
      REQUIRE(r.multiplier_deviation < 1e-5);
    }
    CAPTURE(N);
    REQUIRE(certified >= 4);
  }
}

TEMPLATE_TEST_CASE_SIG("Ipopt from a certified protocol-1 onset returns the same packing", "[ipopt]",
                       ((int D), D), 2, 3) {
  int checked = 0;
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    const auto p1 = protocol1<D>(16, 0.3, seed, Protocol1Params{});
    if (!p1.certified) continue;
    Configuration<D> start = p1.onset.cfg;
    start.a *= 1 - 1e-6;  // strictly feasible, inside the basin of this local maximum
    IpoptOnsetParams ip;
    // Start at the optimum: a small barrier, and a small box. With box 0.1 diameters the
    // interior-point steps jump to a denser local maximum nearby in 2 of 3 disk seeds; for
    // spheres, whose local maxima lie closer together, box 0.01 did so at 1 of 5 seeds
    // (phi_J + 1.4e-4) and box 0.001 at none (measured).
    ip.mu_init = 1e-10, ip.bound_push = 1e-12, ip.box = D == 2 ? 0.01 : 0.001;
    const auto r = ipopt_onset<D>(start, ip, NewtonParams{}, CertParams{});
    REQUIRE(r.status == IpoptOnsetStatus::Certified);
    REQUIRE(std::abs(r.onset.phi - p1.onset.phi) < 1e-12);
    REQUIRE(network_key(r.onset.net, r.onset.cfg.shat, 0.3) ==
            network_key(p1.onset.net, p1.onset.cfg.shat, 0.3));
    ++checked;
  }
  REQUIRE(checked >= 3);
}

TEMPLATE_TEST_CASE_SIG("the three onset finders behind one interface return certified packings or reasons",
                       "[ipopt]", ((int D), D), 2, 3) {
  for (auto m : {OnsetMethod::FireBisection, OnsetMethod::FireNewton, OnsetMethod::Ipopt}) {
    OnsetFinderParams p;
    p.method = m;
    int certified = 0;
    for (std::uint64_t seed = 0; seed < 4; ++seed) {
      const auto r = find_onset<D>(16, 1.3, seed, p);  // gamma beyond 1: reported at 1.3
      CAPTURE(to_string(m), seed, r.reason);
      if (r.status != OnsetStatus::Certified) {
        REQUIRE(!r.reason.empty());
        continue;
      }
      const std::string why = test::onset_problems(r.onset);
      INFO(why);
      REQUIRE(why.empty());
      REQUIRE(r.onset.cfg.gamma == 1.3);
      // The estimate before Newton, per finder (measured, D = 2 and 3): bisection stops in
      // the 1e-16 <= V/N <= 2e-16 window, overlaps ~1e-8, phi_J + 2.1e-8 to 2.7e-8; the
      // fast path stops at V/N <= 1e-10, overlaps ~1e-5, phi_J + 6.5e-6 to 1.4e-5; Ipopt
      // solves to its tol 1e-10 from below, phi_J - 1.0e-10 to 1.25e-10.
      const double d = r.phi_estimate - r.onset.phi;
      if (m == OnsetMethod::FireBisection) REQUIRE((d > 0 && d < 1e-7));
      if (m == OnsetMethod::FireNewton) REQUIRE((d > 1e-6 && d < 5e-5));
      if (m == OnsetMethod::Ipopt) REQUIRE((d < 0 && d > -1e-9));
      ++certified;
    }
    REQUIRE(certified >= 3);
    REQUIRE(onset_method_from_string(to_string(m)) == m);
  }
  REQUIRE_THROWS_AS(onset_method_from_string("lbfgs"), InvalidArgument);
}
