#include <catch2/catch.hpp>

#include "continuation.hpp"
#include "helpers.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"

using namespace jamfam;

TEMPLATE_TEST_CASE_SIG("affine shear step equals the cell's own strain update", "[protocol2]", ((int D), D),
                       2, 3) {
  auto c = test::random_cfg<D>(16, 0.3, 0.6, 2);
  const double dg = 1e-3;
  auto x = c.x;
  affine_shear<D>(x, dg);
  const Cell<D> from(1.0, 0.3), to(1.0, 0.3 + dg);
  double l2 = 0, y2 = 0;
  for (int k = 0; k < c.N(); ++k) {
    REQUIRE((x[k] - to.to_cartesian(from.to_affine(c.x[k]))).norm() < 1e-15);
    l2 += (x[k] - c.x[k]).squaredNorm();
    y2 += c.x[k][1] * c.x[k][1];
  }
  // l2 of a pure affine step with no relaxation: d gamma sqrt(sum y_i^2) before the mean is
  // removed, d gamma sqrt(sum (y_i - <y>)^2) after (a uniform translation is no distance);
  // its non-affine part is zero.
  REQUIRE(std::sqrt(l2) == Approx(dg * std::sqrt(y2)).epsilon(1e-12));
  double ym = 0, yc2 = 0;
  for (const auto& xi : c.x) ym += xi[1] / c.N();
  for (const auto& xi : c.x) yc2 += (xi[1] - ym) * (xi[1] - ym);
  REQUIRE(config_distance<D>(c.x, x) == Approx(dg * std::sqrt(yc2)).epsilon(1e-12));
  REQUIRE(config_distance<D>(c.x, x, dg) < 1e-15);
  // A uniform translation on top changes neither.
  auto moved = x;
  Vec<D> t = Vec<D>::Constant(0.2);
  t[0] = 0.3, t[1] = -0.1;
  for (auto& xi : moved) xi += t;
  REQUIRE(config_distance<D>(c.x, moved) == Approx(dg * std::sqrt(yc2)).epsilon(1e-12));
}

TEMPLATE_TEST_CASE_SIG("protocol 2 reports jammed-by-compression and censored runs as such", "[protocol2]",
                       ((int D), D), 2, 3) {
  // Dense: above every phi_J (0.9 disks, 0.72 spheres); loose: far below (0.6, 0.45).
  Protocol2Params p;
  auto dense = protocol2<D>(D == 2 ? 6 : 12, D == 2 ? 0.9 : 0.72, 1, p);
  REQUIRE(dense.status == Protocol2Status::JammedByCompression);
  p.gamma_max = 0.003;
  auto loose = protocol2<D>(16, D == 2 ? 0.6 : 0.45, 1, p);
  REQUIRE(loose.status == Protocol2Status::Censored);
  REQUIRE(loose.shear_steps.size() == 3);
  for (const auto& s : loose.shear_steps) REQUIRE(s.l > 0);
  REQUIRE(!loose.compression_steps.empty());
}

TEMPLATE_TEST_CASE_SIG("protocol 2 jams at the strain where a traced negative-slope family reaches phi",
                       "[protocol2]", ((int D), D), 2, 3) {
  // A family phi_F(gamma) decreasing on [g1, g2]: start from its packing at g1 shrunk to
  // phi = phi_F(g2) (unjammed there) and shear: it must jam at g2 on the same network.
  int checked = 0;
  for (std::uint64_t s = 0; s < 30 && checked < 2; ++s) {
    auto r = protocol1<D>(D == 2 ? 6 : 8, 0.2, s, Protocol1Params{});
    if (!r.certified || r.onset.cert.hyperstatic) continue;  // a family starts at an isostatic onset
    ContinuationParams cp;
    cp.gamma_span = 0.01;
    const auto br = trace_branch(r.onset.cfg, r.onset.net, +1, cp);
    if (br.end != EndType::Period) continue;  // the family ends before g1 + 0.01
    bool decreasing = true;
    for (const auto& q : br.points) decreasing = decreasing && q.dphi_dgamma < 0;
    if (!decreasing) continue;
    const double g2 = br.end_gamma, phi2 = br.end_phi;
    Configuration<D> start = r.onset.cfg;
    start.a = scale_for_phi(D, start.shat, phi2, 1.0);
    Protocol2Params p;
    p.gamma_max = 0.05;
    const double slope = br.points.back().dphi_dgamma;
    if (std::abs(slope) < 1e-3) continue;  // too flat: the strain of the window is ill-defined
    // Every such family must be met: the shear jams, on this network (measured: the first
    // two candidates for D = 2 and 3 all do; none is skipped).
    const auto res = protocol2_shear<D>(start, p);
    CAPTURE(s, g2, res.gamma_j, slope, to_string(res.status));
    REQUIRE(res.status == Protocol2Status::Jammed);
    const std::string k0 = network_key(r.onset.net, r.onset.cfg.shat, 0.2);
    REQUIRE(network_key(res.onset.net, res.onset.cfg.shat, res.gamma_j) == k0);
    // The V/N window leaves overlaps ~1e-8, so phi_J(window) - phi_J ~ D 1e-8 and gamma_j agrees
    // with g2 to ~D 1e-8 / |d phi / d gamma|: 1e-7 / |slope| allows a factor ~5, at most 1e-4
    // (with the flat families skipped), and 1e-6 at least.
    REQUIRE(std::abs(res.gamma_j - g2) < std::max(1e-6, 1e-7 / std::abs(slope)));
    // phi: the family's own phi at g2 to D 1e-8 (measured 2.0e-8 to 3.2e-8): 1e-7.
    REQUIRE(std::abs(res.onset.phi - phi2) < 1e-7);
    ++checked;
  }
  REQUIRE(checked >= 1);
}

TEMPLATE_TEST_CASE_SIG("pure-shear step equals the cell's own strain update; its non-affine distance is zero",
                       "[protocol2][protocol3]", ((int D), D), 2, 3) {
  // The production step (the one protocol 3 takes) against the cell's own affine map.
  auto c = test::random_cfg<D>(16, 0.0, 0.6, 4);
  c.pure = 0.2;
  const double de = 1e-3;
  const Mat<D> F = strain_map(c, Deformation::PureShear, de);
  const Cell<D> from = c.cell(), to(1.0, 0.0, 0.2 + de);
  auto moved = c;
  apply_strain(moved, Deformation::PureShear, de);
  REQUIRE(moved.pure == 0.2 + de);
  REQUIRE(moved.gamma == 0.0);
  for (int k = 0; k < c.N(); ++k) {
    REQUIRE((moved.x[k] - to.to_cartesian(from.to_affine(c.x[k]))).norm() < 1e-15);
    REQUIRE((F * c.x[k] - moved.x[k]).norm() < 1e-15);
  }
  REQUIRE(F(0, 0) > 1.0);  // stretched along x, compressed along y, z untouched
  REQUIRE(F(1, 1) == Approx(1.0 / F(0, 0)).epsilon(1e-15));
  REQUIRE(config_distance<D>(c.x, moved.x, F) < 1e-15);
  REQUIRE(config_distance<D>(c.x, moved.x) > 1e-5);
  // Simple shear through the same entry point is the cell's tilt update.
  auto sheared = c;
  sheared.pure = 0.0;
  apply_strain(sheared, Deformation::SimpleShear, de);
  const Cell<D> s0(1.0, 0.0), s1(1.0, de);
  for (int k = 0; k < c.N(); ++k)
    REQUIRE((sheared.x[k] - s1.to_cartesian(s0.to_affine(c.x[k]))).norm() < 1e-15);
}

TEMPLATE_TEST_CASE_SIG("protocol 3 is censored before a particle meets its own image", "[protocol3]",
                       ((int D), D), 2, 3) {
  Protocol2Params p;
  p.deformation = Deformation::PureShear;
  p.gamma_max = 100;
  p.dgamma = 0.01;
  // N = 6 far from jamming (disks at phi = 0.55, spheres at 0.45): the thin side reaches the
  // large diameter first.
  const double phi = D == 2 ? 0.55 : 0.45;
  const auto r = protocol2<D>(6, phi, 3, p);
  REQUIRE(r.status == Protocol2Status::CensoredSelfImage);
  REQUIRE(!r.shear_steps.empty());
  const double e = r.shear_steps.back().phi + r.shear_steps.back().dphi;  // strain reached
  const double a = scale_for_phi(D, std::vector<double>{1, 1, 1, 1.4, 1.4, 1.4}, phi, 1.0);
  REQUIRE(1.0 / (1.0 + e) > 1.4 * a);              // never met
  REQUIRE(1.0 / (1.0 + e + p.dgamma) <= 1.4 * a);  // the next step would have
  // Pure shear is refused a tilted start (protocol 3 starts rectangular).
  auto c = test::random_cfg<D>(6, 0.1, phi, 1);
  REQUIRE_THROWS_AS(protocol2_shear<D>(c, p), InvalidArgument);
}
