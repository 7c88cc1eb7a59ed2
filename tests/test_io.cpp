#include <catch2/catch.hpp>
#include <sstream>

#include "continuation.hpp"
#include "helpers.hpp"
#include "jamfam/storage/check.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/onset_finder.hpp"
#include "jamfam/storage/packing.hpp"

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
    const std::string rec = to_json(make_packing(a.onset, prov)).dump();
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
