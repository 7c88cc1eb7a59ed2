#include <catch2/catch.hpp>

#include "continuation.hpp"
#include "helpers.hpp"
#include "jamfam/model.hpp"
#include "jamfam/network_key.hpp"

using namespace jamfam;

TEST_CASE("affine shear step equals the cell's own strain update", "[protocol2]") {
  auto c = test::random_cfg<2>(16, 0.3, 0.6, 2);
  const double dg = 1e-3;
  auto x = c.x;
  affine_shear<2>(x, dg);
  const Cell<2> from(1.0, 0.3), to(1.0, 0.3 + dg);
  double l2 = 0, y2 = 0;
  for (int k = 0; k < c.N(); ++k) {
    REQUIRE((x[k] - to.to_cartesian(from.to_affine(c.x[k]))).norm() < 1e-15);
    l2 += (x[k] - c.x[k]).squaredNorm();
    y2 += c.x[k][1] * c.x[k][1];
  }
  // l2 of a pure affine step with no relaxation: d gamma sqrt(sum y_i^2).
  REQUIRE(std::sqrt(l2) == Approx(dg * std::sqrt(y2)).epsilon(1e-12));
}

TEST_CASE("protocol 2 reports jammed-by-compression and censored runs as such", "[protocol2]") {
  Protocol2Params p;
  auto dense = protocol2<2>(6, 0.9, 1, p);
  REQUIRE(dense.status == Protocol2Status::JammedByCompression);
  p.gamma_max = 0.003;
  auto loose = protocol2<2>(16, 0.6, 1, p);
  REQUIRE(loose.status == Protocol2Status::Censored);
  REQUIRE(loose.shear_steps.size() == 3);
  for (const auto& s : loose.shear_steps) REQUIRE(s.l > 0);
  REQUIRE(!loose.compression_steps.empty());
}

TEST_CASE("protocol 2 jams at the strain where a traced negative-slope family reaches phi", "[protocol2]") {
  // A family phi_F(gamma) decreasing on [g1, g2]: start from its packing at g1 shrunk to
  // phi = phi_F(g2) (unjammed there) and shear: it must jam at g2 on the same network.
  int checked = 0;
  for (std::uint64_t s = 0; s < 30 && checked < 2; ++s) {
    auto r = protocol1<2>(6, 0.2, s, Protocol1Params{});
    if (!r.certified) continue;
    ContinuationParams cp;
    cp.gamma_span = 0.01;
    const auto br = trace_branch(r.onset.cfg, r.onset.net, +1, cp);
    if (br.end != EndType::Period) continue;  // the family ends before g1 + 0.01
    bool decreasing = true;
    for (const auto& q : br.points) decreasing = decreasing && q.dphi_dgamma < 0;
    if (!decreasing) continue;
    const double g2 = br.end_gamma, phi2 = br.end_phi;
    Configuration<2> start = r.onset.cfg;
    start.a = scale_for_phi(2, start.shat, phi2, 1.0);
    Protocol2Params p;
    p.gamma_max = 0.05;
    const auto res = protocol2_shear<2>(start, p);
    if (res.status != Protocol2Status::Jammed) continue;
    const std::string k0 = network_key(r.onset.net, r.onset.cfg.shat, 0.2);
    if (network_key(res.onset.net, res.onset.cfg.shat, res.gamma_j) != k0) continue;  // left the basin
    CAPTURE(s, g2, res.gamma_j);
    // The V/N window leaves overlaps ~1e-8: gamma_j agrees with g2 to ~1e-8 / |d phi / d gamma|.
    REQUIRE(std::abs(res.gamma_j - g2) < 1e-6);
    REQUIRE(std::abs(res.onset.phi - phi2) < 1e-6);
    ++checked;
  }
  REQUIRE(checked >= 1);
}
