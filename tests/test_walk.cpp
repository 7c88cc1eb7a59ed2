// The landscape walk at fixed gamma (families/walk.hpp): edges, multipliers, ascent, closure.
#include <Eigen/SVD>
#include <catch2/catch.hpp>
#include <cmath>
#include <optional>
#include <set>

#include "jamfam/geometry/cell.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/network/sparse_lu.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "walk.hpp"

using namespace jamfam;

namespace {
#include "degenerate_vertex.inc"

// Certified isostatic protocol-1 packings (no hyperstatic ones) at N, gamma.
template <int D>
std::vector<Onset<D>> seeded(int N, double gamma, int count, std::uint64_t seed0 = 0) {
  std::vector<Onset<D>> out;
  for (std::uint64_t s = seed0; static_cast<int>(out.size()) < count && s < seed0 + 10 * count; ++s) {
    const auto r = protocol1<D>(N, gamma, s, Protocol1Params{});
    if (r.certified && !r.onset.cert.hyperstatic) out.push_back(r.onset);
  }
  REQUIRE(static_cast<int>(out.size()) == count);
  return out;
}
template <int D>
std::string key_of(const Onset<D>& on) {
  return network_key(on.net, on.cfg.shat, on.cfg.gamma);
}
}  // namespace

TEST_CASE("walk: the multipliers are the certificate's self-stress", "[walk]") {
  for (const auto& on : seeded<2>(6, 0.1, 5)) {
    const auto v = walk_vertex<2>(on.cfg, on.net, LuBackend::Klu);
    REQUIRE(v.f.size() == on.net.contacts.size());
    for (std::size_t k = 0; k < v.f.size(); ++k) {
      CAPTURE(k, v.f[k], on.net.contacts[k].force);
      REQUIRE(v.f[k] > 0.0);
      REQUIRE(std::abs(v.f[k] - on.net.contacts[k].force) <
              1e-10 * std::abs(on.net.contacts[k].force) + 1e-13);
    }
  }
}

TEST_CASE("walk: a square network with a floppy mode and a self-stress is not a vertex", "[walk]") {
  // The recorded point: every contact touches and J is square, so only its rank says it is on a
  // curve of solutions (the N = 8 walk met ~1e5 such points, one network at a continuum of a,
  // until walk_vertex tested singular values).
  Configuration<2> c;
  c.gamma = kDegenerateGamma, c.a = kDegenerateA, c.shat = bidisperse_shat(kDegenerateN);
  for (const auto& x : kDegenerateX) c.x.push_back(Vec<2>(x[0], x[1]));
  ContactNetwork<2> net;
  net.N = kDegenerateN;
  for (int r : kDegenerateRattler) net.rattler.push_back(static_cast<char>(r));
  for (const auto& k : kDegenerateContacts) net.contacts.push_back({k[0], k[1], IVec<2>{k[2], k[3]}, 0.0});
  const ContactSystem<2> sys(net, c.shat);
  REQUIRE(sys.n_equations() == sys.n_unknowns());
  REQUIRE(sys.residual(c.cell(), c.x, c.a).cwiseAbs().maxCoeff() < 1e-13);  // NewtonParams' residual_tol
  // KLU's pivot-ratio rcond does not see it (the old test):
  const Eigen::SparseMatrix<double> J = sys.jacobian(c.cell(), c.x, c.a);
  SparseLU lu(LuBackend::Klu);
  REQUIRE(lu.analyse(J) == LuStatus::Ok);
  REQUIRE(lu.factorise(J) == LuStatus::Ok);
  CHECK(lu.rcond() > 1e-15);
  REQUIRE_THROWS_AS(walk_vertex<2>(c, net, LuBackend::Klu), DegenerateVertex);
  // The estimate against the dense SVD's sigma_min / sigma_max, here and at true vertices (the
  // packings of 5 seeds and the vertices one edge below them): >= the ratio / sqrt(n) (|J|_F
  // <= sqrt(n) sigma_max) and, converged, <= 10 x it.
  auto dense_ratio = [](const Eigen::SparseMatrix<double>& A) {
    const Eigen::VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXd>(Eigen::MatrixXd(A)).singularValues();
    return sv[sv.size() - 1] / sv[0];
  };
  REQUIRE(dense_ratio(J) < 1e-15);
  REQUIRE(singular_ratio(J, lu) < 1e-12);  // WalkParams::singular_tol
  long compared = 0;
  for (const auto& on : seeded<2>(8, 0.0, 5)) {
    const auto v = walk_vertex<2>(on.cfg, on.net, LuBackend::Klu);  // a true vertex is still one
    std::vector<WalkVertex<2>> at{v};
    for (const auto& e : edges_of(v, -1, WalkParams{})) {
      auto r = follow_edge(v, e.drop, e.direction, WalkParams{});
      if (r.status == EdgeStatus::Vertex && !r.at.hyperstatic()) at.push_back(std::move(r.at));
    }
    for (const auto& w : at) {
      const ContactSystem<2> s(w.net, w.cfg.shat);
      const Eigen::SparseMatrix<double> Jw = s.jacobian(w.cfg.cell(), w.cfg.x, w.cfg.a);
      SparseLU f(LuBackend::Klu);
      REQUIRE(f.analyse(Jw) == LuStatus::Ok);
      REQUIRE(f.factorise(Jw) == LuStatus::Ok);
      const double est = singular_ratio(Jw, f), exact = dense_ratio(Jw);
      CAPTURE(est, exact);
      REQUIRE(exact > 1e-12);
      REQUIRE(est >= exact / std::sqrt(static_cast<double>(Jw.cols())) * (1 - 1e-9));
      REQUIRE(est <= 10.0 * exact);
      ++compared;
    }
  }
  REQUIRE(compared > 20);
}

TEST_CASE("walk: along an edge a falls at the rate of the dropped contact's force (finite differences)",
          "[walk]") {
  // J^T f = -(D L^D / a) e_a and J t' = e_k give da/dg_k = e_a . t' = -f_k a / (D L^D): the
  // edge's slope in (g_k, a) from the multiplier, against two points a short way down it.
  const auto on = seeded<2>(6, 0.0, 1).front();
  const auto v = walk_vertex<2>(on.cfg, on.net, LuBackend::Klu);
  long tested = 0;
  for (int k = 0; k < static_cast<int>(v.f.size()); ++k) {
    const double slope = -v.f[k] * v.cfg.a / (2.0 * v.cfg.L * v.cfg.L);  // da / dg_k
    REQUIRE(slope < 0.0);                                                // a nonzero derivative
    const double delta = 1e-7 * v.cfg.a;
    // a on the edge where g_k = gk, the other contacts closed: dense Newton on the square
    // system with contact k's residual shifted by gk (independent of walk.cpp's curve).
    auto point_at = [&](double gk) {
      Configuration<2> c = on.cfg;
      const ContactSystem<2> sys(on.net, c.shat);
      Eigen::VectorXd u = sys.pack(c.x, c.a);
      for (int it = 0; it < 20; ++it) {
        sys.unpack(u, c.x, c.a);
        Eigen::VectorXd g = sys.residual(c.cell(), c.x, c.a);
        g[k] -= gk;
        if (g.cwiseAbs().maxCoeff() < 1e-15) break;
        const Eigen::MatrixXd J(sys.jacobian(c.cell(), c.x, c.a));
        u -= J.partialPivLu().solve(g);
      }
      return c.a;
    };
    const double h = delta;  // g_k steps of the order of the a-steps
    const double fd = (point_at(h) - point_at(-h)) / (2.0 * h);
    CAPTURE(k, slope, fd);
    REQUIRE(std::abs(fd - slope) < 1e-6 * std::abs(slope));
    ++tested;
  }
  REQUIRE(tested >= 3);
}

namespace {
template <int D>
void down_and_back(int N, double gamma, int count, long need) {
  WalkParams p;
  long back = 0, edges = 0, climbed = 0;
  for (const auto& on : seeded<D>(N, gamma, count)) {
    const auto v = walk_vertex<D>(on.cfg, on.net, p.lu);
    for (int k = 0; k < static_cast<int>(v.f.size()); ++k) {
      const auto down = follow_edge(v, k, -1, p);
      ++edges;
      if (down.status != EdgeStatus::Vertex) continue;
      const auto& q = down.at;
      // (An edge leaves descending, but it may pass a minimum of a and close its pair above.)
      // An edge that passed a minimum of a before its pair closed goes back down first (the
      // closing pair's multiplier is positive there), and one that released a rattler goes
      // back through a cage: only the plain ones climb straight back.
      if (down.released || q.hyperstatic() || q.closed.size() != 1 || !(q.f[q.closed[0]] < 0.0)) continue;
      const auto up = ascend(q, p, q.closed);  // back along the same edge: the packing
      CAPTURE(k, to_string(up.status), up.detail);
      REQUIRE(up.status == AscentStatus::Jammed);
      REQUIRE(up.pivots == 1);
      REQUIRE(key_of(up.packing) == key_of(on));
      REQUIRE(std::abs(up.packing.phi - on.phi) < 1e-12);
      ++back;
      // A vertex below is rigid but not jammed: the ascent climbs to a certified packing
      // above it.
      const auto top = ascend(q, p);
      CAPTURE(to_string(top.status), top.detail);
      REQUIRE(top.status == AscentStatus::Jammed);
      REQUIRE(top.packing.cert.certified);
      REQUIRE(top.packing.phi > packing_fraction(D, q.cfg.shat, q.cfg.a, q.cfg.L));
      ++climbed;
    }
  }
  INFO("edges " << edges << ", climbed back " << back << ", climbed up " << climbed);
  REQUIRE(back >= need);
}
}  // namespace

TEST_CASE("walk: down an edge to the next vertex, and back up the edge that closes it, is the packing again",
          "[walk]") {
  down_and_back<2>(6, 0.1, 12, 10);
  down_and_back<3>(8, 0.0, 3, 5);
}

TEST_CASE("walk: the neighbours of a packing are certified packings with other networks and phi", "[walk]") {
  WalkParams p;
  const auto on = seeded<2>(6, 0.0, 1).front();
  const auto nb = neighbours(on, p);
  for (const auto& f : nb.failures) UNSCOPED_INFO(f);
  REQUIRE(nb.edges_down == static_cast<long>(on.net.contacts.size()));
  REQUIRE(!nb.packings.empty());
  for (const auto& q : nb.packings) {
    REQUIRE(q.cert.certified);
    REQUIRE(std::abs(q.cfg.gamma - on.cfg.gamma) < 1e-15);
  }
}

TEST_CASE("walk: the N = 6 closure at gamma = 0 is the exact set's 68 packings and holds every seeded one",
          "[walk][closure]") {
  // 68: results/graph/exact (the union of every seeded family map crossing gamma = 0, an
  // independent method; 20000 protocol-1 seeds find 68 there too). The walk starts from one
  // protocol-1 packing; 300 seeds' packings must all be in it.
  const auto start = seeded<2>(6, 0.0, 1);
  const auto c = walk_closure<2>(start, WalkParams{}, 0, 2);
  for (const auto& f : c.failures) UNSCOPED_INFO(f);
  REQUIRE(c.closed);
  REQUIRE(c.failures.empty());
  REQUIRE(c.packings.size() == 68);
  const std::set<std::string> keys(c.keys.begin(), c.keys.end());
  REQUIRE(keys.size() == 68);
  for (const auto& on : c.packings) {
    REQUIRE(on.cert.certified);
    REQUIRE(on.cfg.gamma == 0.0);
  }
  long seeds = 0;
  for (std::uint64_t s = 0; s < 300; ++s) {
    const auto r = protocol1<2>(6, 0.0, s, Protocol1Params{});
    if (!r.certified) continue;
    CAPTURE(s, r.onset.phi);
    REQUIRE(keys.count(key_of(r.onset)) == 1);
    ++seeds;
  }
  REQUIRE(seeds >= 290);
}

TEST_CASE("walk: the closure is the same on 1 and 2 threads (N = 6, gamma = 0.1: the exact set's 55)",
          "[walk][closure]") {
  const auto start = seeded<2>(6, 0.1, 1);
  const auto one = walk_closure<2>(start, WalkParams{}, 0, 1);
  const auto two = walk_closure<2>(start, WalkParams{}, 0, 2);
  REQUIRE(one.closed);
  REQUIRE(one.packings.size() == 55);
  REQUIRE(one.keys == two.keys);
  REQUIRE(one.depth == two.depth);
  REQUIRE(one.vertices == two.vertices);
  REQUIRE(one.edges_down == two.edges_down);
  for (std::size_t k = 0; k < one.packings.size(); ++k) REQUIRE(one.packings[k].phi == two.packings[k].phi);
  // Each edge from one end only: the vertices and packings of following every edge from both.
  WalkParams both;
  both.each_edge_once = false;
  const auto all = walk_closure<2>(start, both, 0, 2);
  REQUIRE(all.edges_skipped == 0);
  REQUIRE(one.edges_skipped > 0);
  REQUIRE(one.edges_down + one.edges_skipped == all.edges_down);
  REQUIRE(one.vertices == all.vertices);
  REQUIRE(std::set<std::string>(one.keys.begin(), one.keys.end()) ==
          std::set<std::string>(all.keys.begin(), all.keys.end()));
}

TEST_CASE("walk: a rattler whose cage closes joins the backbone at an exact vertex", "[walk]") {
  // N = 8, gamma = 0: the first protocol-1 packing with a rattler. Down its edges the cages
  // grow and shrink again (edges pass minima of a), and up from the vertices below they shrink:
  // where one closes, the rattler joins with D + 1 contacts. Each such vertex must be exact
  // (the active contacts are what the positions show at the touch tolerance: touching, and
  // nothing else touching or overlapping) and climb to a certified packing.
  WalkParams p;
  std::optional<Onset<2>> with_rattler;
  for (std::uint64_t s = 0; s < 200 && !with_rattler; ++s) {
    const auto r = protocol1<2>(8, 0.0, s, Protocol1Params{});
    if (r.certified && !r.onset.cert.hyperstatic && r.onset.cert.n_rattlers > 0) with_rattler = r.onset;
  }
  REQUIRE(with_rattler);
  const auto v = walk_vertex<2>(with_rattler->cfg, with_rattler->net, p.lu);
  long cages = 0;
  auto check_cage = [&](const EdgeResult<2>& e) {
    if (e.status != EdgeStatus::Vertex || e.detail.find("caged") == std::string::npos) return;
    ++cages;
    const auto& q = e.at;
    // Brute force over every image pair: the touching ones (|r / sigma - 1| < 1e-9, round-off
    // being ~1e-15) are exactly the active contacts, and none overlaps.
    long touching = 0, overlapping = 0;
    for (const auto& pr :
         all_image_pairs<2>(q.cfg.cell(), q.cfg.x, [&](int i, int j) { return 1.5 * q.cfg.sigma(i, j); })) {
      if (pr.i == pr.j && pr.n == IVec<2>{}) continue;
      const double g = pr.r.norm() / q.cfg.sigma(pr.i, pr.j) - 1.0;
      touching += std::abs(g) < 1e-9;
      overlapping += g <= -1e-9;
    }
    CAPTURE(e.detail, touching, overlapping, q.net.contacts.size());
    REQUIRE(overlapping == 0);
    REQUIRE(touching == static_cast<long>(q.net.contacts.size()));
    const auto top = ascend(q, p);
    CAPTURE(to_string(top.status), top.detail);
    REQUIRE(top.status == AscentStatus::Jammed);
  };
  for (const auto& down : edges_of(v, -1, p)) {
    const auto d = follow_edge(v, down.drop, -1, p);
    check_cage(d);
    if (d.status != EdgeStatus::Vertex) continue;
    for (const auto& up : edges_of(d.at, +1, p)) check_cage(follow_edge(d.at, up.drop, +1, p));
  }
  INFO("cage vertices " << cages);
  REQUIRE(cages >= 3);
}
