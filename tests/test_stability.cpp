// Where methods fail (issue 6): each case drives a method into a known failure mode and
// requires a correct result or an explicit failure, never a wrong packing called certified.
// "Correct" is judged independently of the certificate: test::onset_problems (helpers.hpp)
// re-enumerates every image pair by brute force, recomputes distances, force balance and
// pressure from the claimed forces, and the rigidity rank by a dense LU.
#include <catch2/catch.hpp>
#include <cmath>

#include "continuation.hpp"
#include "helpers.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/solvers/onset_ipopt.hpp"

using namespace jamfam;

namespace {
// A certified onset is right if the independent judge finds no problem with it.
template <int D>
void require_genuine(const Onset<D>& on) {
  REQUIRE(on.cert.certified);
  const std::string why = test::onset_problems(on);
  INFO(why);
  REQUIRE(why.empty());
}
}  // namespace

TEMPLATE_TEST_CASE_SIG(
    "FIRE with a time step far too large: adaptive dt recovers and every packing is right; pinned, it fails "
    "loudly",
    "[stability]", ((int D), D), 2, 3) {
  for (double dt : {1.5, 3.0}) {  // in t0; semi-implicit Euler is stable below ~0.7 (fire.hpp)
    for (std::uint64_t seed = 0; seed < 6; ++seed) {
      Protocol1Params p;
      p.fire.dt_start = p.fire.dt_max = dt;
      p.fire.max_iterations = 200000;
      // FIRE 2.0 halves dt on every uphill step (down to dt_min = 0.01): it recovers, and
      // every run certifies (12 of 12 for D = 2 and 3, measured).
      const auto r = protocol1<D>(16, 0.1, seed, p);
      CAPTURE(dt, seed, r.failure);
      require_genuine(r.onset);
      // With dt_min = dt it cannot adapt: the integration is unstable, and every run must
      // end as an explicit failure, never as a packing.
      p.fire.dt_min = dt;
      p.fire.max_iterations = 20000;
      const auto q = protocol1<D>(16, 0.1, seed, p);
      CAPTURE(q.failure);
      REQUIRE_FALSE(q.certified);
      // Measured: every run reaches FIRE's iteration cap (D = 2 and 3, both dt).
      REQUIRE_THAT(q.failure, Catch::Contains("FIRE max-iterations"));
    }
  }
}

TEMPLATE_TEST_CASE_SIG("a network read with a wrong contact threshold is never certified", "[stability]",
                       ((int D), D), 2, 3) {
  int checked = 0;
  for (std::uint64_t seed = 0; seed < 8 && checked < 4; ++seed) {
    Protocol1Params p;
    p.finish = Finish::Bisection;
    const auto r = protocol1<D>(16, 0.2, seed, p);
    if (!r.certified) continue;
    // Too loose: pairs 5% apart count as contacts (hyperstatic); too strict: the weakest real
    // contacts (overlaps ~1e-8 at the 1e-16 window) are dropped (hypostatic).
    for (double thr : {0.05, -1e-6}) {
      const auto on = exact_onset(r.fire_packing, ContactParams{thr}, NewtonParams{}, CertParams{});
      CAPTURE(seed, thr, on.cert.reason);
      REQUIRE_FALSE(on.cert.certified);
      REQUIRE(!on.cert.reason.empty());
    }
    ++checked;
  }
  REQUIRE(checked >= 3);
}

TEMPLATE_TEST_CASE_SIG("Newton started from a wrong network fails or is refused by the certificate",
                       "[stability]", ((int D), D), 2, 3) {
  int checked = 0, diverged = 0, refused = 0;
  for (std::uint64_t seed = 0; seed < 8 && checked < 4; ++seed) {
    const auto r = protocol1<D>(16, 0.3, seed, Protocol1Params{});
    if (!r.certified) continue;
    // Drop a contact: the square system loses an equation.
    auto net = r.onset.net;
    net.contacts.erase(net.contacts.begin());
    const auto nr = newton_onset(r.onset.cfg, net, NewtonParams{});
    REQUIRE(nr.status != NewtonStatus::Converged);
    // Swap a contact for a pair that is not one (same count): Newton may converge, but onto
    // a configuration whose certificate fails (overlaps, negative forces or rank loss).
    auto wrong = r.onset.net;
    const Cell<D> cell = r.onset.cfg.cell();
    auto pairs = all_image_pairs<D>(cell, r.onset.cfg.x, [&](int i, int j) {
      return r.onset.cfg.a * 0.5 * (r.onset.cfg.shat[i] + r.onset.cfg.shat[j]) * 1.3;
    });
    bool swapped = false;
    for (const auto& q : pairs) {
      bool is_contact = false;
      for (const auto& c : wrong.contacts)
        is_contact = is_contact || (c.i == q.i && c.j == q.j && c.n == q.n) ||
                     (c.i == q.j && c.j == q.i && c.n == IVec<D>{} && q.n == IVec<D>{});
      if (is_contact || wrong.rattler[q.i] || wrong.rattler[q.j] || q.i == q.j) continue;
      wrong.contacts[0] = Contact<D>{q.i, q.j, q.n, 0.0};
      swapped = true;
      break;
    }
    REQUIRE(swapped);  // the network handed to Newton really is not the packing's
    REQUIRE(wrong.contacts.size() == r.onset.net.contacts.size());
    const auto wr = newton_onset(r.onset.cfg, wrong, NewtonParams{});
    if (wr.status == NewtonStatus::Converged) {
      Configuration<D> c = r.onset.cfg;
      c.x = wr.x, c.a = wr.a;
      // The swap took effect: the wrong pair touches in what Newton returned.
      ContactSystem<D> sys(wrong, c.shat);
      REQUIRE(std::abs(sys.residual(c.cell(), c.x, c.a)[0]) <= 1e-13);
      const auto on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
      CAPTURE(seed, on.cert.reason);
      // Certified only if the packing Newton reached is genuine (its own network re-read).
      if (on.cert.certified) {
        require_genuine(on);
      } else {
        ++refused;
        REQUIRE(!on.cert.reason.empty());
      }
    } else {
      ++diverged;
    }
    ++checked;
  }
  REQUIRE(checked >= 3);
  // Both branches ran (measured: D = 2 and 3 each have 3 divergences and 1 refusal, a
  // hyperstatic network, in the first 4 certified seeds).
  REQUIRE(diverged >= 1);
  REQUIRE(refused >= 1);
}

TEMPLATE_TEST_CASE_SIG("continuation with a step far larger than the family still lands on its ends",
                       "[stability]", ((int D), D), 2, 3) {
  int checked = 0;
  for (std::uint64_t seed = 0; seed < 10 && checked < 5; ++seed) {
    const auto r = protocol1<D>(D == 2 ? 6 : 8, 0.3, seed, Protocol1Params{});
    if (!r.certified || r.onset.cert.hyperstatic) continue;  // families start at isostatic onsets
    ContinuationParams fine, coarse;
    coarse.initial_step = coarse.max_step =
        0.2;  // families span ~0.05-0.5 (N = 6 disks), ~0.03 (N = 8 spheres)
    for (int dir : {-1, +1}) {
      const auto a = trace_branch(r.onset.cfg, r.onset.net, dir, fine);
      const auto b = trace_branch(r.onset.cfg, r.onset.net, dir, coarse);
      CAPTURE(seed, dir, to_string(a.end), to_string(b.end));
      if (is_failure(b.end)) continue;  // an explicit failure is allowed
      // Otherwise the coarse trace found the same end (an event inside one big step is
      // located by bisection) or jumped over a gap that closed and reopened within the step;
      // the second shows as a later end with the same type and is counted.
      REQUIRE(b.end == a.end);
      REQUIRE(std::abs(b.end_gamma - a.end_gamma) < 1e-9);
      ++checked;
    }
  }
  REQUIRE(checked >= 4);
}

TEMPLATE_TEST_CASE_SIG(
    "gamma at and next to 1/2 with particles of width ~L/2: protocol 1 certifies, check agrees",
    "[stability]", ((int D), D), 2, 3) {
  // N = 6 disks (large 0.47 L wide); N = 12 spheres (large 0.52 L; N = 8 is mostly hyperstatic).
  for (double gamma : {0.5, 0.5 - 1e-12, -0.5, 0.4999999}) {
    int certified = 0;
    for (std::uint64_t seed = 0; seed < 6; ++seed) {
      const auto r = protocol1<D>(D == 2 ? 6 : 12, gamma, seed, Protocol1Params{});
      if (!r.certified) continue;
      require_genuine((r.onset));
      ++certified;
    }
    CAPTURE(gamma);
    REQUIRE(certified >= 4);
  }
}

TEMPLATE_TEST_CASE_SIG("Ipopt from degenerate and infeasible starts: explicit failure or a right packing",
                       "[stability]", ((int D), D), 2, 3) {
  // Two coincident particles: no feasible a.
  auto c = random_configuration<D>(16, 0.1, 0.4, 3);
  c.x[5] = c.x[2];
  const auto r = ipopt_onset<D>(c, IpoptOnsetParams{}, NewtonParams{}, CertParams{});
  REQUIRE(r.status != IpoptOnsetStatus::Certified);
  REQUIRE(r.reason.find("coincide") != std::string::npos);
  // Heavily overlapping start (phi 0.95): a is scaled down to the feasible start first, and
  // the result is a right packing (certified for D = 2 and 3, measured).
  auto d = random_configuration<D>(16, 0.1, 0.95, 4);
  const auto s = ipopt_onset<D>(d, IpoptOnsetParams{}, NewtonParams{}, CertParams{});
  REQUIRE(s.status == IpoptOnsetStatus::Certified);
  require_genuine(s.onset);
  // A tolerance too loose to read the network (1e-4 against the default 1e-10): Ipopt stops
  // far below the onset (phi 0.74 disks, 0.60 spheres, measured), where no pair touches:
  // not certified, and the reason says why.
  IpoptOnsetParams loose;
  loose.tol = 1e-4;
  const auto l =
      ipopt_onset<D>(random_configuration<D>(16, 0.1, 0.4, 5), loose, NewtonParams{}, CertParams{});
  REQUIRE(l.status != IpoptOnsetStatus::Certified);
  REQUIRE_FALSE(l.onset.cert.certified);
  REQUIRE_THAT(l.reason, Catch::Contains("unjammed"));
}

TEMPLATE_TEST_CASE_SIG("double precision suffices for the Newton residual at N = 32 (long double agrees)",
                       "[stability]", ((int D), D), 2, 3) {
  int checked = 0;
  for (std::uint64_t seed = 0; seed < 6 && checked < 3; ++seed) {
    const auto r = protocol1<D>(32, 0.1, seed, Protocol1Params{});
    if (!r.certified) continue;
    const auto& c = r.onset.cfg;
    const Cell<D> cell = c.cell();
    long double worst = 0;
    double worst_d = 0;
    for (const auto& ct : r.onset.net.contacts) {
      // The separation in long double from the same double inputs.
      const long double L = c.L, g = c.gamma;
      const long double dx =
          static_cast<long double>(c.x[ct.j][0]) - c.x[ct.i][0] + L * ct.n[0] + g * L * ct.n[1];
      const long double dy = static_cast<long double>(c.x[ct.j][1]) - c.x[ct.i][1] + L * ct.n[1];
      long double dz = 0;  // a3 = (0, 0, L)
      if constexpr (D == 3) dz = static_cast<long double>(c.x[ct.j][2]) - c.x[ct.i][2] + L * ct.n[2];
      const long double s = 0.5L * (static_cast<long double>(c.shat[ct.i]) + c.shat[ct.j]) * c.a;
      worst = std::max(worst, std::fabs(std::sqrt(dx * dx + dy * dy + dz * dz) - s));
      const Vec<D> rr = c.x[ct.j] - c.x[ct.i] + cell.lattice(ct.n);
      worst_d = std::max(worst_d, std::abs(rr.norm() - c.a * 0.5 * (c.shat[ct.i] + c.shat[ct.j])));
    }
    // The residual is a property of the positions, not of double arithmetic: both see
    // ~1e-16 L, far below the 1e-13 Newton tolerance.
    REQUIRE(static_cast<double>(worst) < 1e-14);
    REQUIRE(worst_d < 1e-14);
    ++checked;
  }
  REQUIRE(checked >= 2);
}

TEMPLATE_TEST_CASE_SIG(
    "near-hyperstatic packings (a pair about to touch) are certified only while the gap is clear",
    "[stability]", ((int D), D), 2, 3) {
  int checked = 0, hyper_certified = 0;
  for (std::uint64_t seed = 0; seed < 30 && checked < 3; ++seed) {
    const auto r = protocol1<D>(D == 2 ? 6 : 8, 0.3, seed, Protocol1Params{});
    if (!r.certified || r.onset.cert.hyperstatic) continue;
    for (int dir : {-1, +1}) {
      const auto b = trace_branch(r.onset.cfg, r.onset.net, dir, ContinuationParams{});
      if (b.end != EndType::NewContact) continue;
      // Walk back from the new-contact end: the closing pair's gap shrinks like the distance.
      bool clear_seen = false, tight_seen = false;
      for (double d : {1e-3, 1e-5, 1e-7, 1e-9, 1e-11, 1e-13}) {
        // Stay on this branch (some 3D families are shorter than 1e-3 in gamma).
        if (d >= std::abs(b.end_gamma - r.onset.cfg.gamma)) continue;
        Configuration<D> c = b.end_cfg;
        c.gamma = b.end_gamma - dir * d;
        REQUIRE(min_noncontact_gap(b.end_cfg, r.onset.net) >= -kTouchTol);  // rattlers placed at the end too
        const auto nr = newton_onset(c, r.onset.net, NewtonParams{});
        if (nr.status != NewtonStatus::Converged) continue;
        c.x = nr.x, c.a = nr.a;
        const double gap = min_noncontact_gap(c, r.onset.net);
        const auto on = exact_onset(c, ContactParams{kTouchTol}, NewtonParams{}, CertParams{});
        CAPTURE(seed, dir, d, gap, on.cert.reason);
        if (gap > 1e3 * kTouchTol) {  // clearly open: the isostatic network certifies
          REQUIRE(on.cert.certified);
          REQUIRE_FALSE(on.cert.hyperstatic);
          REQUIRE(on.cert.n_self_stresses == 1);
          REQUIRE(on.net.contacts.size() == r.onset.net.contacts.size());
          clear_seen = true;
        } else if (gap < kTouchTol) {
          // Touching to the tolerance: never certified as isostatic. The vertex's network (one
          // contact more) is hyperstatic with 2 self-stresses (k extra contacts: k + 1); it certifies when a
          // positive combination exists (the generic case: the closing pair's self-stress component is
          // nonzero), and fails "non-positive force" at a degenerate contact swap.
          REQUIRE((!on.cert.certified || on.cert.hyperstatic));
          if (on.cert.certified) {
            // Usually the one closing pair; sometimes two close within 1e-13 of strain.
            REQUIRE(on.net.contacts.size() > r.onset.net.contacts.size());
            REQUIRE(on.cert.n_self_stresses ==
                    static_cast<int>(on.net.contacts.size()) - on.net.isostatic_count() + 1);
            REQUIRE(test::onset_problems(on) == "");
            ++hyper_certified;
          }
          tight_seen = true;
        }
      }
      REQUIRE(clear_seen);
      REQUIRE(tight_seen);
      ++checked;
    }
  }
  REQUIRE(checked >= 2);
  REQUIRE(hyper_certified >= 1);  // the vertex itself certified as hyperstatic at least once
}
