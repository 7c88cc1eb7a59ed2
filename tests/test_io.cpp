#include <sqlite3.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <sstream>

#include "continuation.hpp"
#include "ensemble.hpp"
#include "enumerate.hpp"
#include "explore.hpp"
#include "helpers.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/onset_finder.hpp"
#include "jamfam/storage/check.hpp"
#include "jamfam/storage/packing.hpp"
#include "jamfam/storage/sql.hpp"
#include "theory_tables.hpp"

using namespace jamfam;
using nlohmann::json;

namespace {
template <int D = 2>
json record(int N, double gamma, std::uint64_t seed) {
  auto on = test::certified_onset<D>(N, gamma, seed);
  Provenance prov{seed, "protocol1", "fire+fast+newton", to_json(Protocol1Params{}), JAMFAM_VERSION};
  return to_json(make_packing(on, prov));
}
}  // namespace

TEMPLATE_TEST_CASE_SIG("packing record round trip: JSON -> Packing -> JSON is the identity", "[io]",
                       ((int D), D), 2, 3) {
  const json j = record<D>(16, -0.35, 4);
  REQUIRE(j["dim"] == D);
  REQUIRE(j["positions"][0].size() == D);
  REQUIRE(j["contacts"][0]["image"].size() == D);
  const auto p = packing_from_json<D>(j);
  REQUIRE(to_json(p) == j);
  const json back = json::parse(j.dump());  // text round trip keeps every double exactly
  REQUIRE(back == j);
  REQUIRE(j["format"] == kPackingFormat);
  for (const char* f : {"dim", "N", "L", "gamma", "phi", "diameters", "positions", "contacts", "rattlers",
                        "stress", "pressure", "tau_over_p", "certificate", "network_key", "provenance"})
    REQUIRE(j.contains(f));
}

TEMPLATE_TEST_CASE_SIG("check certifies a fresh record and catches every tampered field, naming it",
                       "[io][check]", ((int D), D), 2, 3) {
  // Seed 6 at gamma 0.2: a 16-particle packing with a rattler (N = 16 disks; 3D: scanned below).
  json j;
  for (std::uint64_t seed = 6; seed < 60; ++seed) {
    j = record<D>(16, 0.2, seed);
    if (!j["rattlers"].empty()) break;
  }
  REQUIRE(!j["rattlers"].empty());  // the fixture: a rattler to tamper with
  {
    const auto good = check_packing<D>(j);
    INFO(good.problems.size());
    REQUIRE(good.ok);
    REQUIRE(good.problems.empty());
  }
  // Each edit must be caught AND reported as the problem it is.
  auto reports = [&](auto edit, const std::string& what) {
    json t = j;
    edit(t);
    const auto rep = check_packing<D>(t);
    std::string all;
    for (const auto& q : rep.problems) all += q + " | ";
    INFO("expected \"" << what << "\" among: " << all);
    REQUIRE_FALSE(rep.ok);
    REQUIRE(all.find(what) != std::string::npos);
  };
  reports([](json& t) { t["phi"] = t["phi"].get<double>() + 1e-9; }, "phi: stored");
  reports([](json& t) { t["network_key"] = "k1;d2;n16;bogus"; }, "network_key differs");
  reports([](json& t) { t["contacts"][0]["force"] = t["contacts"][0]["force"].get<double>() * 1.01; },
          "force of contact");
  reports([](json& t) { t["contacts"].erase(0); }, "contact count: stored");
  reports([](json& t) { t["certificate"]["certified"] = false; },
          "the record itself says it is not certified");
  reports([](json& t) { t["tau_over_p"] = 0.0; }, "tau_over_p differs");
  reports([](json& t) { t["contacts"][1] = t["contacts"][0]; }, "duplicates");
  reports([](json& t) { t["certificate"]["min_force"] = -5.0; }, "min_force differs");
  reports([](json& t) { t["certificate"]["rank_deficit"] = 3; }, "certificate counts");
  reports([](json& t) { t["certificate"]["n_contacts"] = 1; }, "certificate counts");
  reports([](json& t) { t["certificate"]["min_gap"] = t["certificate"]["min_gap"].get<double>() + 1e-6; },
          "min_gap differs");
  reports([](json& t) { t["certificate"]["max_residual"] = 1e-9; }, "max_residual is above");
  reports([](json& t) { t["stress"]["xy"] = t["stress"]["xy"].get<double>() + 1e-6; }, "stress differs");
  reports([](json& t) { t["pressure"] = t["pressure"].get<double>() * (1 + 1e-6); }, "pressure differs");
  reports([](json& t) { t["rattlers"].erase(0); }, "rattlers differ");
  reports([](json& t) { t["rattlers"].push_back(t["contacts"][0]["i"]); }, "rattlers differ");
  // Overlapping positions: grow one diameter so it overlaps its contacts by 1e-6.
  reports([](json& t) { t["diameters"][0] = t["diameters"][0].get<double>() * (1 + 1e-6); },
          "positions are not an exact onset");
  // Move one position: contacts open, the network is no longer the stored one.
  reports([](json& t) { t["positions"][3][0] = t["positions"][3][0].get<double>() + 1e-3; }, "not certified");
  if constexpr (D == 3) {  // the third coordinate and the third image index are checked too
    reports([](json& t) { t["positions"][3][2] = t["positions"][3][2].get<double>() + 1e-3; },
            "not certified");
    reports([](json& t) { t["contacts"][0]["image"][2] = t["contacts"][0]["image"][2].get<int>() + 1; },
            "is not a contact");
  }
}

TEMPLATE_TEST_CASE_SIG("check accepts a record at negative gamma and at gamma > 1", "[io][check]",
                       ((int D), D), 2, 3) {
  const int N = D == 2 ? 6 : 16;
  REQUIRE(check_packing<D>(record<D>(N, -0.9, 2)).ok);
  REQUIRE(check_packing<D>(record<D>(N, 1.3, 2)).ok);
}

TEST_CASE("bad 3D records: vectors of the wrong length and a dim mismatch", "[io][bad-input][3d]") {
  const json j = record<3>(16, 0.1, 1);
  auto err = [&](auto edit) {
    json t = j;
    edit(t);
    try {
      packing_from_json<3>(t);
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  REQUIRE(err([](json&) {}) == "no error");
  REQUIRE_THAT(err([](json& t) { t["positions"][4] = {0.1, 0.2}; }), Catch::Contains("positions[4]"));
  REQUIRE_THAT(err([](json& t) { t["contacts"][0]["image"] = {0, 0}; }), Catch::Contains("image"));
  REQUIRE_THAT(err([](json& t) { t["dim"] = 2; }), Catch::Contains("dim"));
}

TEST_CASE("bad records: clear FormatError naming the field", "[io][bad-input]") {
  const json j = record(6, 0.1, 1);
  auto err = [&](auto edit) {
    json t = j;
    edit(t);
    try {
      packing_from_json<2>(t);
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  REQUIRE_THAT(err([](json& t) { t["positions"][2][0] = nullptr; }),
               Catch::Contains("positions[2]"));  // NaN is written as null
  REQUIRE_THAT(err([](json& t) { t["positions"][1][1] = 1.5; }), Catch::Contains("outside the cell"));
  REQUIRE_THAT(err([](json& t) { t["format"] = "other/1"; }), Catch::Contains("format"));
  REQUIRE_THAT(err([](json& t) { t.erase("gamma"); }), Catch::Contains("gamma"));
  REQUIRE_THAT(err([](json& t) { t["gamma"] = "0.1"; }), Catch::Contains("gamma"));
  REQUIRE_THAT(err([](json& t) { t["diameters"][0] = -0.1; }), Catch::Contains("diameters[0]"));
  REQUIRE_THAT(err([](json& t) { t["N"] = 7; }), Catch::Contains("N = 7"));
  REQUIRE_THAT(err([](json& t) { t["dim"] = 3; }), Catch::Contains("dim"));
  REQUIRE_THAT(err([](json& t) { t["contacts"][0]["j"] = 99; }), Catch::Contains("out of range"));
  REQUIRE_THAT(err([](json& t) { t["contacts"][0]["image"] = {"a", 0}; }), Catch::Contains("image"));
  REQUIRE_THAT(err([](json& t) { t["contacts"][0]["image"] = {0.5, 0}; }), Catch::Contains("integer"));
  REQUIRE_THAT(err([](json& t) { t["rattlers"] = {"x"}; }), Catch::Contains("rattler"));
  REQUIRE_THAT(err([](json& t) { t["N"] = 4294967328ULL; }), Catch::Contains("'N'"));
  REQUIRE_THAT(err([](json& t) { t["certificate"]["rank_deficit"] = "x"; }), Catch::Contains("rank_deficit"));
  REQUIRE_THAT(err([](json& t) { t["provenance"]["seed"] = -5; }), Catch::Contains("seed"));
}

TEST_CASE("JSON Lines reader: empty, truncated and non-JSON input", "[io][bad-input]") {
  {
    std::istringstream in("");
    REQUIRE_THROWS_WITH(read_json_lines(in, "empty.jsonl"), Catch::Contains("empty"));
  }
  {
    const std::string line = record(6, 0.1, 1).dump();
    std::istringstream in(line + "\n" + line.substr(0, line.size() / 2) + "\n");
    REQUIRE_THROWS_WITH(read_json_lines(in, "cut.jsonl"), Catch::Contains("cut.jsonl:2"));
  }
  {
    std::istringstream in("hello world\n");
    REQUIRE_THROWS_AS(read_json_lines(in, "text.txt"), FormatError);
  }
}

TEMPLATE_TEST_CASE_SIG("mirrored_key is the key protocol 1 finds from the mirrored start at -gamma",
                       "[io][mirror]", ((int D), D), 2, 3) {
  // Independent of mirrored_key's own construction: run protocol 1 at -gamma from the
  // mirror image (x -> -x) of the start used at gamma; every step is mirrored, so it must
  // land on the mirror packing, whose key mirrored_key predicts from the record alone.
  int checked = 0;
  for (std::uint64_t seed = 0; seed < 8 && checked < 3; ++seed) {
    const double gamma = 0.15;
    const auto a = protocol1<D>(D == 2 ? 6 : 12, gamma, seed, Protocol1Params{});
    if (!a.certified) continue;
    auto start = random_configuration<D>(D == 2 ? 6 : 12, gamma, Protocol1Params{}.phi0, seed);
    for (auto& x : start.x) x[0] = -x[0];
    start.gamma = -gamma;
    const auto b = protocol1_from<D>(start, Protocol1Params{});
    if (!b.certified) continue;
    CAPTURE(seed);
    REQUIRE(std::abs(b.onset.phi - a.onset.phi) < 1e-12);
    const Provenance prov{seed, "protocol1", "test", {}, JAMFAM_VERSION};
    const json rec = to_json(make_packing(a.onset, prov));
    const std::string kb = network_key(b.onset.net, b.onset.cfg.shat, -gamma);
    REQUIRE(mirrored_key(rec, -gamma) == kb);
    REQUIRE_THROWS_AS(mirrored_key(rec, gamma + 0.1), InvalidArgument);
    ++checked;
  }
  REQUIRE(checked >= 2);
}

TEMPLATE_TEST_CASE_SIG("check re-derives a record with the params recorded in it, not the defaults",
                       "[io][check][params]", ((int D), D), 2, 3) {
  // A packing next to a force-zero end: its weakest force lies in (0, 1e-10], below the
  // default certificate's force_tol. Made with cert.force_tol = 0 it is certified and its
  // record says so; check must use that recorded force_tol (ok), and the defaults reject it.
  Protocol1Params made;
  made.cert.force_tol = 0.0;
  bool found = false;
  for (std::uint64_t seed = 0; seed < 30 && !found; ++seed) {
    const auto r = protocol1<D>(D == 2 ? 6 : 12, 0.3, seed, Protocol1Params{});
    if (!r.certified) continue;
    for (int dir : {-1, +1}) {
      const auto b = trace_branch(r.onset.cfg, r.onset.net, dir, ContinuationParams{});
      if (b.end != EndType::ForceZero) continue;
      for (double back : {1e-11, 3e-12, 3e-11, 1e-10}) {
        Configuration<D> c = b.end_cfg;
        c.gamma = b.end_gamma - dir * back;
        const auto on = exact_onset(c, ContactParams{made.cert.gap_tol}, made.newton, made.cert);
        if (!on.cert.certified || on.cert.min_force >= CertParams{}.force_tol) continue;
        CAPTURE(seed, dir, back, on.cert.min_force);
        const Provenance prov{seed, "protocol1", "test", to_json(made), JAMFAM_VERSION};
        const json rec = to_json(make_packing(on, prov));
        REQUIRE(rederive_params(rec).cert.force_tol == 0.0);
        REQUIRE(check_packing<D>(rec).ok);
        const auto with_defaults = check_packing_with<D>(rec, RederiveParams{});
        REQUIRE_FALSE(with_defaults.ok);
        REQUIRE_THAT(with_defaults.problems.at(0), Catch::Contains("non-positive contact force"));
        found = true;
        break;
      }
      if (found) break;
    }
  }
  REQUIRE(found);
  // The other way: a record whose recorded certificate is stricter than its weakest force
  // fails check, although the defaults would pass it.
  auto on = test::certified_onset<D>(16, 0.2, 6);
  Protocol1Params strict;
  strict.cert.force_tol = 2 * on.cert.min_force;
  const json rec =
      to_json(make_packing(on, Provenance{6, "protocol1", "test", to_json(strict), JAMFAM_VERSION}));
  REQUIRE(check_packing_with<D>(rec, RederiveParams{}).ok);
  const auto rep = check_packing<D>(rec);
  REQUIRE_FALSE(rep.ok);
  // A protocol-2 record states its params under "compression".
  Protocol2Params p2;
  p2.compression.cert.force_tol = 2 * on.cert.min_force;
  const json rec2 =
      to_json(make_packing(on, Provenance{6, "protocol2", "test", params_to_json(p2), JAMFAM_VERSION}));
  REQUIRE(rederive_params(rec2).cert.force_tol == p2.compression.cert.force_tol);
  REQUIRE_FALSE(check_packing<D>(rec2).ok);
}

TEST_CASE("Params describe themselves: JSON round trip, bounds named, unknown fields refused", "[params]") {
  // Non-default values everywhere it is easy to get wrong (nested, enums, integers).
  Protocol2Params p;
  p.compression.phi0 = 0.35;
  p.compression.finish = Finish::Bisection;
  p.compression.fire.n_delay = 7;
  p.compression.fire.max_iterations = 123456;
  p.compression.newton.max_iterations = 11;
  p.compression.cert.gap_tol = 3e-12;
  p.compression.contact.gap_threshold = -2e-13;
  p.deformation = Deformation::PureShear;
  p.dgamma_min = 1e-13;
  const json j = params_to_json(p);
  REQUIRE(j["compression"]["fire"]["n_delay"] == 7);
  REQUIRE(j["deformation"] == "pure-shear");
  REQUIRE(j["compression"]["finish"] == "bisection");
  Protocol2Params q;
  params_from_json(q, j);
  REQUIRE(params_to_json(q) == j);
  REQUIRE(q.compression.fire.max_iterations == 123456);
  REQUIRE(q.deformation == Deformation::PureShear);
  // The record format's Protocol1Params JSON is the old hand-written one, key for key.
  const json p1 = to_json(Protocol1Params{});
  for (const char* k : {"phi0", "dphi0", "v_low", "v_high", "dphi_min", "phi_max", "max_minimisations",
                        "skin", "finish", "fast_v_max", "fire", "contact", "newton", "cert"})
    REQUIRE(p1.contains(k));
  REQUIRE(p1.size() == 14);
  REQUIRE(p1["fire"]["variant"].is_string());
  // Every other Params round-trips too.
  ContinuationParams c;
  c.lu = LuBackend::Umfpack;
  c.store_stride = 3;
  ContinuationParams c2;
  params_from_json(c2, params_to_json(c));
  REQUIRE(params_to_json(c2) == params_to_json(c));
  REQUIRE(params_to_json(c)["lu"] == "umfpack");
  OnsetFinderParams o;
  o.method = OnsetMethod::Ipopt;
  o.ipopt.verbose = true;
  OnsetFinderParams o2;
  params_from_json(o2, params_to_json(o));
  REQUIRE(o2.method == OnsetMethod::Ipopt);
  REQUIRE(o2.ipopt.verbose);
  // A bool field is JSON true / false, and nothing else.
  ExploreParams e;
  e.mirror = false;
  REQUIRE(params_to_json(e)["mirror"] == false);
  ExploreParams e2;
  params_from_json(e2, params_to_json(e));
  REQUIRE_FALSE(e2.mirror);
  json e_int = params_to_json(e);
  e_int["mirror"] = 0;
  REQUIRE_THROWS_WITH(params_from_json(e2, e_int), Catch::Contains("mirror: not true or false"));
  // Validation names the struct, the field path and the bound.
  Protocol1Params bad;
  bad.fire.f_dec = 1.5;
  REQUIRE_THROWS_WITH(bad.validate(), Catch::Contains("fire.f_dec must be in (0, 1), got 1.5"));
  bad = Protocol1Params{};
  bad.dphi0 = NAN;
  REQUIRE_THROWS_WITH(bad.validate(), Catch::Contains("dphi0"));
  bad = Protocol1Params{};
  bad.v_high = bad.v_low / 2;
  REQUIRE_THROWS_WITH(bad.validate(), Catch::Contains("v_low < v_high"));
  // Reading: an unknown (misspelt) field, a wrong type and a bad value are FormatErrors naming it.
  json typo = j;
  typo["compression"]["fire"]["dt_strat"] = 0.5;
  REQUIRE_THROWS_WITH(params_from_json(q, typo), Catch::Contains("unknown field 'dt_strat'"));
  json wrong = j;
  wrong["compression"]["newton"]["max_iterations"] = "many";
  REQUIRE_THROWS_WITH(params_from_json(q, wrong), Catch::Contains("newton.max_iterations: not an integer"));
  json out_of_range = j;
  out_of_range["dgamma"] = 0.5;
  REQUIRE_THROWS_AS(params_from_json(q, out_of_range), FormatError);
}

TEST_CASE("EnumerateParams, EnsembleParams, TheoryParams: every field round-trips, bad values are named",
          "[params]") {
  // Through JSON text (as read from a file), with a value other than the default in every field:
  // a field missing from a field list keeps its default here and fails its REQUIRE.
  auto through_text = [](const auto& p) {
    std::remove_cvref_t<decltype(p)> q;
    params_from_json(q, json::parse(params_to_json(p).dump()));
    REQUIRE(params_to_json(q) == params_to_json(p));
    return q;
  };
  EnumerateParams e;
  e.N = 16, e.dim = 3, e.gammas = {-0.5, 0.1, 0.3};
  // Beyond int64: unsigned 64-bit seeds (a short range: one run lists at most kMaxRunItems).
  e.seed_lo = (std::uint64_t{1} << 63) + 5, e.seed_hi = (std::uint64_t{1} << 63) + 7;
  e.shard = 2, e.shards = 3, e.threads = 4, e.batch = 64;
  e.protocol.finish = Finish::Bisection, e.protocol.fire.n_delay = 9;
  e.validate();
  const json je = params_to_json(e);
  REQUIRE(je.size() == 10);
  REQUIRE(je["gammas"] == json::array({-0.5, 0.1, 0.3}));
  const EnumerateParams e2 = through_text(e);
  REQUIRE(e2.N == 16);
  REQUIRE(e2.dim == 3);
  REQUIRE(e2.gammas == e.gammas);
  REQUIRE(e2.seed_lo == e.seed_lo);
  REQUIRE(e2.seed_hi == e.seed_hi);
  REQUIRE((e2.shard == 2 && e2.shards == 3 && e2.threads == 4 && e2.batch == 64));
  REQUIRE(e2.protocol.finish == Finish::Bisection);
  REQUIRE(e2.protocol.fire.n_delay == 9);

  EnsembleParams n;
  n.N = 32, n.dim = 3, n.seed_lo = 10, n.seed_hi = 20, n.p1_gammas = {0.0, 0.25}, n.p2_phis = {0.6, 0.65};
  n.l1_window = 0.01, n.threads = 3;
  n.protocol.dgamma = 5e-4, n.protocol.deformation = Deformation::PureShear,
  n.protocol.compression.phi0 = 0.3;
  n.validate();
  REQUIRE(params_to_json(n).size() == 9);
  const EnsembleParams n2 = through_text(n);
  REQUIRE((n2.N == 32 && n2.dim == 3 && n2.seed_lo == 10 && n2.seed_hi == 20 && n2.threads == 3));
  REQUIRE(n2.p1_gammas == n.p1_gammas);
  REQUIRE(n2.p2_phis == n.p2_phis);
  REQUIRE(n2.l1_window == 0.01);
  REQUIRE(n2.protocol.dgamma == 5e-4);
  REQUIRE(n2.protocol.deformation == Deformation::PureShear);
  REQUIRE(n2.protocol.compression.phi0 == 0.3);

  TheoryParams t;
  t.hazard_width = 0.01, t.hist_bin = 0.002, t.min_sheared = 30, t.min_events = 12, t.c1_phis = {0.8};
  t.validate();
  REQUIRE(params_to_json(t).size() == 5);
  const TheoryParams t2 = through_text(t);
  REQUIRE((t2.hazard_width == 0.01 && t2.hist_bin == 0.002 && t2.min_sheared == 30 && t2.min_events == 12));
  REQUIRE(t2.c1_phis == t.c1_phis);

  // Validation: each kind of bad value (integer, list element, number, nested, relation) is an
  // InvalidArgument naming the struct and the field.
  auto bad = [](auto p, auto&& spoil, const std::string& what) {
    spoil(p);
    REQUIRE_THROWS_AS(p.validate(), InvalidArgument);
    REQUIRE_THROWS_WITH(p.validate(), Catch::Contains(what));
  };
  bad(
      e, [](EnumerateParams& p) { p.N = 1; }, "EnumerateParams: N must be >= 2, got 1");
  bad(
      e, [](EnumerateParams& p) { p.N = 7; },
      "EnumerateParams: N must be even, >= 2 and <= 1024 (50/50 bidisperse; the all-images pair search), got "
      "7");
  bad(
      e, [](EnumerateParams& p) { p.N = 2048; }, "EnumerateParams: N must be even, >= 2 and <= 1024");
  bad(
      e, [](EnumerateParams& p) { p.seed_lo = 0, p.seed_hi = 100'000'000'000; }, "must be <= 1e7");
  bad(
      e, [](EnumerateParams& p) { p.dim = 4; }, "EnumerateParams: dim must be in [2, 3], got 4");
  bad(
      e,
      [](EnumerateParams& p) {
        p.gammas = {0.1, 2e3};
      },
      "gammas[1] must be in [-1000, 1000], got 2000");
  bad(
      e, [](EnumerateParams& p) { p.gammas = {NAN}; }, "gammas[0] must be");
  bad(
      e, [](EnumerateParams& p) { p.gammas.clear(); }, "EnumerateParams: no gamma values");
  bad(
      e, [](EnumerateParams& p) { p.seed_hi = p.seed_lo; }, "EnumerateParams: empty seed range");
  bad(
      e, [](EnumerateParams& p) { p.shard = 4; }, "shard must be k/K with 1 <= k <= K, got 4/3");
  bad(
      e, [](EnumerateParams& p) { p.threads = 0; }, "threads must be >= 1, got 0");
  bad(
      e, [](EnumerateParams& p) { p.batch = 0; }, "batch must be >= 1, got 0");
  bad(
      e, [](EnumerateParams& p) { p.protocol.phi0 = 0.5; }, "protocol.phi0 must be in (0, 0.5), got 0.5");
  bad(
      n, [](EnsembleParams& p) { p.N = 9; }, "EnsembleParams: N must be even");
  bad(
      n, [](EnsembleParams& p) { p.seed_hi = 3; }, "EnsembleParams: empty seed range");
  bad(
      n, [](EnsembleParams& p) { p.p1_gammas = {INFINITY}; }, "p1_gammas[0] must be");
  bad(
      n,
      [](EnsembleParams& p) {
        p.p2_phis = {0.6, 1.0};
      },
      "p2_phis[1] must be in (0, 1), got 1");
  bad(
      n, [](EnsembleParams& p) { p.p2_phis = {0.2}; }, "phi must be in (phi0, 1), got 0.2");
  bad(
      n,
      [](EnsembleParams& p) {
        p.p2_phis = {0.65, 0.6};
      },
      "phi values must be strictly increasing");
  bad(
      n, [](EnsembleParams& p) { p.p1_gammas.clear(), p.p2_phis.clear(); }, "nothing to run");
  bad(
      n, [](EnsembleParams& p) { p.l1_window = 0.2; }, "l1_window must be in (0, 0.1), got 0.2");
  bad(
      n, [](EnsembleParams& p) { p.threads = 0; }, "threads must be >= 1");
  bad(
      n, [](EnsembleParams& p) { p.protocol.dgamma = 0.5; }, "protocol.dgamma must be in (0, 0.01]");
  bad(
      t, [](TheoryParams& p) { p.hazard_width = 0; },
      "TheoryParams: hazard_width must be in (0, 0.1), got 0");
  bad(
      t, [](TheoryParams& p) { p.hist_bin = 0.1; }, "hist_bin must be in (0, 0.1), got 0.1");
  bad(
      t, [](TheoryParams& p) { p.min_sheared = 1; }, "min_sheared must be >= 2, got 1");
  bad(
      t, [](TheoryParams& p) { p.min_events = 1; }, "min_events must be >= 2, got 1");
  bad(
      t,
      [](TheoryParams& p) {
        p.c1_phis = {0.8, NAN};
      },
      "c1_phis[1] must be finite");

  // Reading: a negative or oversized integer, a list that is not one, an unknown field: a
  // FormatError naming the field.
  auto refused = [](auto p, json j, const std::string& what) {
    REQUIRE_THROWS_AS(params_from_json(p, j), FormatError);
    REQUIRE_THROWS_WITH(params_from_json(p, j), Catch::Contains(what));
  };
  refused(e, {{"seed_lo", -1}}, "EnumerateParams.seed_lo: integer -1 out of range");
  refused(e, json::parse(R"({"seed_hi": 18446744073709551616})"), "seed_hi");  // 2^64: not an integer
  refused(e, {{"N", std::int64_t{1} << 40}}, "EnumerateParams.N: integer 1099511627776 out of range");
  refused(e, {{"gammas", 0.1}}, "EnumerateParams.gammas: not a list of numbers");
  refused(n, {{"p2_phis", json::array({0.6, "0.7"})}}, "EnsembleParams.p2_phis: not a list of numbers");
  refused(n, {{"p2_phis", json::array({0.6, 1.5})}}, "p2_phis[1] must be in (0, 1)");
  refused(n, {{"protocol", {{"dgamma", "small"}}}}, "EnsembleParams.protocol.dgamma: not a number");
  refused(t, {{"c1_phi", json::array({0.8})}}, "TheoryParams: unknown field 'c1_phi'");
  refused(t, {{"min_events", 2.5}}, "TheoryParams.min_events: not an integer");
}

TEST_CASE("parse_record_text: duplicate keys, numbers beyond double and huge lines are FormatErrors",
          "[io][bad-input]") {
  auto refused = [](const std::string& text, const char* expect) {
    try {
      parse_record_text(text, "f.jsonl:7");
      FAIL("accepted: " << text.substr(0, 80));
    } catch (const FormatError& e) {
      const std::string m = e.what();
      REQUIRE_THAT(m, Catch::StartsWith("f.jsonl:7: ") && Catch::Contains(expect));
      REQUIRE(m.size() < 1000);  // bounded whatever the input
    }
  };
  REQUIRE(parse_record_text(R"({"a": 1, "b": {"a": 2}, "c": [{"a": 3}, {"a": 4}]})", "x")["c"][1]["a"] == 4);
  refused(R"({"a": 1, "b": 2, "a": 3})", "key 'a' appears twice");
  refused(R"({"b": {"x": 1, "x": 1}})", "key 'x' appears twice");
  refused(R"({"c": [{"y": 1}, {"y": 2, "y": 3}]})", "key 'y' appears twice");
  refused(R"({"positions": [[1e400, 0.5]]})", "out of the range of double");
  refused(R"({"positions": [[-1e400, 0.5]]})", "out of the range of double");
  refused(std::string(1'000'000, '1'), "out of the range of double");
  refused("{\"phi\": 0.7", "not valid JSON");
  refused(std::string(1'000'000, '['), "not valid JSON");  // deep nesting: an error, not a stack overflow
}

TEST_CASE("SqlBatch: groups of k commit, a group in progress is lost on a failure, never a committed one",
          "[io][catalogue]") {
  namespace fs = std::filesystem;
  const fs::path path =
      fs::temp_directory_path() / ("jamfam_sqlbatch_" + std::to_string(::getpid()) + ".sqlite");
  fs::remove(path);
  sqlite3* db = nullptr;
  sqlite3* other = nullptr;  // a second connection sees committed rows only
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  REQUIRE(sqlite3_open(path.c_str(), &other) == SQLITE_OK);
  sql_exec(db, "PRAGMA journal_mode=WAL; CREATE TABLE t(v INTEGER)");
  const auto rows = [&] {
    SqlStatement q(other, "SELECT COUNT(*) FROM t");
    REQUIRE(q.step());
    return q.i(0);
  };
  const auto insert = [&](int v) {
    sql_transaction(db, [&] {  // runs inside the batch's transaction
      SqlStatement s(db, "INSERT INTO t VALUES (?)");
      s.bind(1, static_cast<long long>(v));
      s.step();
    });
  };
  try {
    SqlBatch batch(db, 3);
    for (int v = 0; v < 5; ++v) {
      batch.tick();
      insert(v);
      REQUIRE(rows() == (v < 3 ? 0 : 3));  // the first three committed when the fourth began
    }
    throw IoError("a write failed");  // two rows in the open group
  } catch (const IoError&) {
  }
  REQUIRE(rows() == 3);
  REQUIRE(sqlite3_get_autocommit(db) != 0);  // rolled back, no transaction left open
  {
    SqlBatch batch(db, 100);
    batch.tick();
    insert(7);
    batch.commit();
  }
  REQUIRE(rows() == 4);
  insert(8);  // no batch: its own transaction
  REQUIRE(rows() == 5);
  sqlite3_close(other);
  sqlite3_close(db);
  fs::remove(path);
}
