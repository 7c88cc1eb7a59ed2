#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>
#include <vector>

#include "ensemble.hpp"
#include "ensemble_schema.hpp"
#include "jamfam/base/errors.hpp"
#include "theory_tables.hpp"

using namespace jamfam;
namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
EnsembleParams small(int threads) {
  EnsembleParams p;
  p.N = 8;
  p.seed_lo = 0, p.seed_hi = 8;
  p.p1_gammas = {0.0, 0.2};
  p.p2_phis = {0.70, 0.74, 0.78};
  p.protocol.gamma_max = 0.05;
  p.threads = threads;
  return p;
}
std::vector<std::string> fields(const std::string& line) {  // every field, empty ones too
  std::vector<std::string> f(1);
  for (char c : line)
    if (c == ',')
      f.emplace_back();
    else
      f.back().push_back(c);
  return f;
}
std::string join(const std::vector<std::string>& f) {
  std::string s;
  for (std::size_t k = 0; k < f.size(); ++k) s += (k ? "," : "") + f[k];
  return s;
}
// Rewrites an ensemble CSV with its columns in the order `order` (names; the provenance line kept).
void rewrite_columns(const fs::path& file, const std::vector<std::string>& order) {
  std::stringstream in(slurp(file));
  std::string prov, head, line, out;
  std::getline(in, prov), std::getline(in, head);
  const auto names = fields(head);
  std::vector<std::size_t> from;
  for (const auto& o : order) from.push_back(std::find(names.begin(), names.end(), o) - names.begin());
  out = prov + "\n" + join(order) + "\n";
  while (std::getline(in, line)) {
    const auto f = fields(line);
    std::vector<std::string> g;
    for (auto k : from) g.push_back(f.at(k));
    out += join(g) + "\n";
  }
  std::ofstream(file, std::ios::binary) << out;
}
fs::path scratch(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("jamfam_test_ensemble_" + name);
  fs::remove_all(d);
  return d;
}
}  // namespace

TEST_CASE("ensemble files do not depend on the thread count; a cut-off run resumes to the same files",
          "[ensemble]") {
  const auto d1 = scratch("t1"), d2 = scratch("t2");
  run_ensemble(d1.string(), small(1), {});
  run_ensemble(d2.string(), small(2), {});
  for (const char* f : {"p1.csv", "p2.csv"}) REQUIRE(slurp(d1 / f) == slurp(d2 / f));
  const std::string full1 = slurp(d1 / "p1.csv"), full2 = slurp(d1 / "p2.csv");
  REQUIRE(std::count(full2.begin(), full2.end(), '\n') == 2 + 8 * 3);  // head + one row per (seed, phi)
  // As a kill would leave them: p1 cut mid-row, p2 cut inside a seed's block of rows.
  fs::resize_file(d1 / "p1.csv", full1.size() * 2 / 3);
  const auto second_row_of_last_seed = full2.rfind('\n', full2.rfind('\n', full2.size() - 2) - 1) + 5;
  fs::resize_file(d1 / "p2.csv", second_row_of_last_seed);
  const auto prog = run_ensemble(d1.string(), small(2), {});
  REQUIRE(prog.skipped == 7);  // p2: seeds 0..6 complete, seed 7 redone
  REQUIRE(slurp(d1 / "p1.csv") == full1);
  REQUIRE(slurp(d1 / "p2.csv") == full2);
  // Every status is one of the documented ones.
  std::stringstream ss(full2);
  std::string line;
  std::getline(ss, line), std::getline(ss, line);
  while (std::getline(ss, line)) {
    const auto a = line.find(','), b = line.find(',', a + 1), c = line.find(',', b + 1);
    const auto st = line.substr(b + 1, c - b - 1);
    REQUIRE((st == "jammed" || st == "jammed-by-compression" || st == "not-jammed-by-gamma-max" ||
             st == "failed"));
  }
}

TEST_CASE("an ensemble directory of another run is refused, not mixed", "[ensemble][bad-input]") {
  const auto d = scratch("other");
  run_ensemble(d.string(), small(2), {});
  auto p = small(2);
  p.protocol.gamma_max = 0.06;
  REQUIRE_THROWS_AS(run_ensemble(d.string(), p, {}), FormatError);
  auto q = small(2);
  q.p2_phis = {0.74, 0.70};
  REQUIRE_THROWS_AS(run_ensemble(d.string(), q, {}), InvalidArgument);
}

TEST_CASE("theory tables count every protocol-2 row once and agree with protocol 1", "[ensemble]") {
  const auto d = scratch("theory"), out = scratch("theory_out");
  auto p = small(2);
  p.seed_hi = 24;
  run_ensemble(d.string(), p, {});
  const auto s = write_theory_tables({d.string()}, out.string(), TheoryParams{});
  std::ifstream in(out / "shear.csv");
  std::string line;
  std::getline(in, line);
  int rows = 0;
  while (std::getline(in, line)) {
    std::vector<double> f;
    std::stringstream ls(line);
    std::string x;
    while (std::getline(ls, x, ',')) f.push_back(x == "nan" ? NAN : std::stod(x));
    // seeds + failed = 24; sheared = events + censored; M1/M0 = sheared / seeds.
    REQUIRE(f[2] + f[9] == 24);
    REQUIRE(f[5] == f[6] + f[8]);
    REQUIRE(f[3] == Approx(f[5] / f[2]));
    ++rows;
  }
  REQUIRE(rows == 3);
  const long runs = s["per_N"]["8"]["p1"]["runs"].get<long>();  // gamma = 0 only
  REQUIRE((runs >= 20 && runs <= 24));                          // failures without a FIRE phi are left out
  REQUIRE_THROWS_AS(write_theory_tables({d.string(), d.string()}, out.string(), TheoryParams{}),
                    InvalidArgument);
}

TEST_CASE("ensembles of spheres (D = 3): one row per (gamma, seed) and per (seed, phi)", "[ensemble]") {
  const auto d = scratch("d3");
  EnsembleParams p;
  p.N = 16, p.dim = 3;
  p.seed_lo = 0, p.seed_hi = 4;
  p.p1_gammas = {0.0};
  p.p2_phis = {0.55, 0.60};
  p.protocol.gamma_max = 0.02;
  p.threads = 2;
  run_ensemble(d.string(), p, {});
  const std::string p1 = slurp(d / "p1.csv"), p2 = slurp(d / "p2.csv");
  REQUIRE(p1.find("\"dim\":3") != std::string::npos);
  REQUIRE(std::count(p1.begin(), p1.end(), '\n') == 2 + 4);
  REQUIRE(std::count(p2.begin(), p2.end(), '\n') == 2 + 4 * 2);
  REQUIRE(p1.find(",certified,") != std::string::npos);  // 3D protocol 1 certifies (Nc = 3 N' - 2)
  // Theory tables know the dimension, and refuse to mix disks with spheres.
  const auto out = scratch("d3_out");
  REQUIRE(write_theory_tables({d.string()}, out.string(), TheoryParams{})["dim"] == 3);
  const auto d2 = scratch("d2");
  auto q = p;
  q.dim = 2, q.N = 8;
  run_ensemble(d2.string(), q, {});
  REQUIRE(write_theory_tables({d2.string()}, out.string(), TheoryParams{})["dim"] == 2);
  REQUIRE_THROWS_WITH(write_theory_tables({d2.string(), d.string()}, out.string(), TheoryParams{}),
                      Catch::Contains("dim = 3"));
}

TEST_CASE("the first two lines of every ensemble file are frozen: old run directories stay resumable",
          "[ensemble]") {
  // Made by jamfam 0.1.0 before EnsembleParams had a field list (the guard lines of its p1.csv,
  // p2.csv, p3.csv). If this fails on purpose (a new parameter the files depend on), existing
  // run directories (results/theory/runs) can no longer be resumed: say so in the change.
  const std::string p1 =
      R"P1({"cert":{"force_tol":1e-10,"gap_tol":1e-11,"residual_tol":1e-13},"contact":{"gap_threshold":-1e-13},"dphi0":0.001,"dphi_min":1e-14,"fast_v_max":1e-10,"finish":"fast","fire":{"alpha_start":0.1,"dt_max":0.5,"dt_min":0.01,"dt_start":0.5,"energy_floor":1e-20,"f_alpha":0.99,"f_dec":0.5,"f_inc":1.1,"f_tol":1e-14,"f_tol_rel":1e-06,"k_tol":1e-30,"k_tol_rel":1e-12,"max_iterations":2000000,"n_delay":5,"time_unit":"sqrt(m sigma_S^2 / eps)","variant":"FIRE 2.0 (Guenole 2020), semi-implicit Euler, half step back"},"max_minimisations":5000,"newton":{"max_iterations":30,"max_step":0.05,"residual_tol":1e-13},"phi0":0.4,"phi_max":0.95,"skin":0.15,"v_high":2e-16,"v_low":1e-16})P1";
  const std::string tag = "# jamfam.ensemble/1 ";
  EnsembleParams p;
  p.N = 6, p.seed_lo = 0, p.seed_hi = 6;
  p.p1_gammas = {0.0, 0.1};
  p.p2_phis = {0.7, 0.75, 0.8};
  p.protocol.gamma_max = 0.2;
  p.threads = 3;  // not in the files: results do not depend on it
  REQUIRE(tag + ensemble_file_params(p, EnsembleFile::P1).dump() ==
          tag + R"({"N":6,"dim":2,"p1_gammas":[0.0,0.1],"protocol1":)" + p1 + R"(,"seeds":[0,6]})");
  REQUIRE(tag + ensemble_file_params(p, EnsembleFile::P2).dump() ==
          tag + R"({"N":6,"dim":2,"l1_window":0.005,"p2_phis":[0.7,0.75,0.8],"protocol1":)" + p1 +
              R"(,"protocol2":{"dgamma":0.001,"dgamma_min":1e-14,"gamma_max":0.2},"seeds":[0,6]})");
  p.seed_hi = 4, p.p2_phis = {0.72, 0.78}, p.protocol.gamma_max = 0.3;
  p.protocol.deformation = Deformation::PureShear;
  REQUIRE(
      tag + ensemble_file_params(p, EnsembleFile::P2).dump() ==
      tag + R"({"N":6,"dim":2,"l1_window":0.005,"p2_phis":[0.72,0.78],"protocol1":)" + p1 +
          R"(,"protocol2":{"deformation":"pure-shear","dgamma":0.001,"dgamma_min":1e-14,"gamma_max":0.3},)" +
          R"("seeds":[0,4]})");
  REQUIRE(
      csv_header(kP1Columns) ==
      "gamma,seed,status,phi_j,phi_fire,v_fire,tau_over_p,slope,nc,nprime,rattlers,minimisations,failure");
  REQUIRE(csv_header(kP2Columns) ==
          "seed,phi,status,gamma_end,shear_steps,l2_sum,l2na_sum,l1_steps,l1_sum,phi_j,tau_over_p,slope,nc,"
          "nprime,failure");
}

TEST_CASE(
    "theory reads the ensemble columns by name: the same tables from reordered columns; a missing "
    "column is named",
    "[ensemble][bad-input]") {
  const auto d = scratch("cols"), out1 = scratch("cols_out1"), out2 = scratch("cols_out2");
  const auto p = small(2);
  run_ensemble(d.string(), p, {});
  // The files' head is the guard and the schema's header.
  for (const auto& [f, file, cols] : {std::tuple{"p1.csv", EnsembleFile::P1, csv_header(kP1Columns)},
                                      std::tuple{"p2.csv", EnsembleFile::P2, csv_header(kP2Columns)}}) {
    std::stringstream in(slurp(d / f));
    std::string l1, l2;
    std::getline(in, l1), std::getline(in, l2);
    REQUIRE(l1 == "# jamfam.ensemble/1 " + ensemble_file_params(p, file).dump());
    REQUIRE(l2 == cols);
  }
  const auto s1 = write_theory_tables({d.string()}, out1.string(), TheoryParams{});
  // The columns in reverse order: every reader must find its column by its name.
  std::vector<std::string> r1(kP1Columns.rbegin(), kP1Columns.rend()),
      r2(kP2Columns.rbegin(), kP2Columns.rend());
  rewrite_columns(d / "p1.csv", r1);
  rewrite_columns(d / "p2.csv", r2);
  const auto s2 = write_theory_tables({d.string()}, out2.string(), TheoryParams{});
  REQUIRE(s2.dump() == s1.dump());  // (NAN entries: compared as written)
  for (const char* t : {"shear.csv", "km.csv", "c1.csv", "c2.csv", "p1_summary.csv", "p1_hist.csv"})
    REQUIRE(slurp(out2 / t) == slurp(out1 / t));
  REQUIRE(s1["per_N"]["8"]["p1"]["runs"].get<long>() > 0);  // the tables are not empty
  // A column missing from a file: FormatError naming the file and the column.
  r1.erase(std::find(r1.begin(), r1.end(), "phi_j"));
  rewrite_columns(d / "p1.csv", r1);
  REQUIRE_THROWS_AS(write_theory_tables({d.string()}, out2.string(), TheoryParams{}), FormatError);
  REQUIRE_THROWS_WITH(write_theory_tables({d.string()}, out2.string(), TheoryParams{}),
                      Catch::Contains("p1.csv' has no column 'phi_j'"));
}
