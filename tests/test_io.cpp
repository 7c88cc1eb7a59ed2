#include <catch2/catch.hpp>
#include <sstream>

#include "helpers.hpp"
#include "jamfam/check.hpp"
#include "jamfam/errors.hpp"
#include "jamfam/packing.hpp"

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

TEMPLATE_TEST_CASE_SIG("check certifies a fresh record and catches every tampered field", "[io][check]",
                       ((int D), D), 2, 3) {
  const json j = record<D>(16, 0.2, 6);
  REQUIRE(check_packing<D>(j).ok);
  auto tampered = [&](auto edit) {
    json t = j;
    edit(t);
    return check_packing<D>(t);
  };
  REQUIRE_FALSE(tampered([](json& t) { t["phi"] = t["phi"].get<double>() + 1e-9; }).ok);
  REQUIRE_FALSE(tampered([](json& t) { t["network_key"] = "k1;d2;n16;bogus"; }).ok);
  REQUIRE_FALSE(tampered([](json& t) {
                  t["contacts"][0]["force"] = t["contacts"][0]["force"].get<double>() * 1.01;
                }).ok);
  REQUIRE_FALSE(tampered([](json& t) { t["contacts"].erase(0); }).ok);
  REQUIRE_FALSE(tampered([](json& t) { t["certificate"]["certified"] = false; }).ok);
  REQUIRE_FALSE(tampered([](json& t) { t["tau_over_p"] = 0.0; }).ok);
  REQUIRE_FALSE(tampered([](json& t) { t["contacts"][1] = t["contacts"][0]; }).ok);  // duplicate contact
  REQUIRE_FALSE(tampered([](json& t) { t["certificate"]["min_force"] = -5.0; }).ok);
  REQUIRE_FALSE(tampered([](json& t) { t["certificate"]["rank_deficit"] = 3; }).ok);
  REQUIRE_FALSE(tampered([](json& t) { t["certificate"]["n_contacts"] = 1; }).ok);
  // Overlapping positions: grow one diameter so it overlaps its contacts by 1e-6.
  auto ov = tampered([](json& t) { t["diameters"][0] = t["diameters"][0].get<double>() * (1 + 1e-6); });
  REQUIRE_FALSE(ov.ok);
  // Move one position: contacts open, the network is no longer the stored one.
  auto mv = tampered([](json& t) { t["positions"][3][0] = t["positions"][3][0].get<double>() + 1e-3; });
  REQUIRE_FALSE(mv.ok);
  if constexpr (D == 3) {  // the third coordinate and the third image index are checked too
    REQUIRE_FALSE(
        tampered([](json& t) { t["positions"][3][2] = t["positions"][3][2].get<double>() + 1e-3; }).ok);
    REQUIRE_FALSE(tampered([](json& t) {
                    t["contacts"][0]["image"][2] = t["contacts"][0]["image"][2].get<int>() + 1;
                  }).ok);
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
