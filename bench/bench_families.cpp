// Opt-in benchmark of the family tracer (issue 4).
// 1. Cost of one continuation step versus N (6 ... 128): median over packings of
//    (wall time of both branches) / (accepted steps), events and links included.
// 2. The paper's way against continuation, N = 6: protocol 1 on a gamma grid of step 1e-3
//    over [g0, g0 + 0.05] (200 seeds each), every grid packing compared with the traced
//    family of its network at its gamma: the fraction found on a traced family, the
//    error of phi_J from the FIRE window (the paper's estimate) and after Newton, and the
//    time of both ways.
// Usage: bench_families [csv_out|- [N,N,...]]  (a size list: step costs at those N only)
// JAMFAM_BENCH_REPEAT=k traces each packing's fine branches k times (for perf: the
// protocol-1 runs that make the packings then weigh little).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "continuation.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "trace.hpp"

using namespace jamfam;
using clk = std::chrono::steady_clock;

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

int main(int argc, char** argv) {
  std::FILE* out = argc > 1 && std::string(argv[1]) != "-" ? std::fopen(argv[1], "w") : nullptr;
  if (out)
    std::fprintf(out, "N,packings,median_us_per_plain_step,median_ms_per_family,median_steps_per_branch\n");
  std::printf("%5s %9s %22s %18s %14s\n", "N", "packings", "median us/plain step", "median ms/family",
              "steps/branch");
  std::vector<int> sizes{6, 16, 32, 64, 128};
  const bool only = argc > 2;  // profiling one size: step costs only
  if (only) {
    sizes.clear();
    for (const char* c = argv[2]; *c;) {
      char* end = nullptr;
      sizes.push_back(static_cast<int>(std::strtol(c, &end, 10)));
      if (end == c) return std::fprintf(stderr, "bench_families: bad N list '%s'\n", argv[2]), 2;
      c = *end == ',' ? end + 1 : end;
    }
  }
  const char* rep_env = std::getenv("JAMFAM_BENCH_REPEAT");
  const int repeat = rep_env ? std::max(1, std::atoi(rep_env)) : 1;
  for (int N : sizes) {
    std::vector<double> us, steps, fam_ms;
    const int want = N <= 32 ? 20 : 5;
    for (int s = 0; static_cast<int>(us.size()) < want && s < 4 * want; ++s) {
      auto r = protocol1<2>(N, 0.1, s, Protocol1Params{});
      if (!r.certified || r.onset.cert.hyperstatic) continue;  // a vertex: no single family
      // Plain steps: a family traced with steps of 1e-5 (many steps before any event).
      ContinuationParams fine;
      fine.initial_step = fine.max_step = 1e-5;
      long st = 0;
      double sec = 0;
      for (int rep = 0; rep < repeat; ++rep)
        for (int dir : {-1, 1}) {
          const auto b = trace_branch(r.onset.cfg, r.onset.net, dir, fine);
          st += b.steps;
          sec += b.step_seconds;
        }
      if (st == 0) continue;
      us.push_back(1e6 * sec / st);
      steps.push_back(st / (2.0 * repeat));
      const auto t1 = clk::now();
      for (int dir : {-1, 1}) trace_branch(r.onset.cfg, r.onset.net, dir, ContinuationParams{});
      fam_ms.push_back(std::chrono::duration<double, std::milli>(clk::now() - t1).count());
    }
    std::printf("%5d %9zu %22.1f %18.2f %14.1f\n", N, us.size(), median(us), median(fam_ms), median(steps));
    if (out)
      std::fprintf(out, "%d,%zu,%.2f,%.3f,%.1f\n", N, us.size(), median(us), median(fam_ms), median(steps));
  }
  if (out) std::fclose(out);
  if (only) return 0;

  // 2. Protocol 1 on a grid of step 1e-3 against continuation.
  const double g0 = 0.30;
  const int ng = 51, seeds = 200;
  const auto t0 = clk::now();
  struct Hit {
    double gamma, phi_newton, phi_fire;
    std::string key;
  };
  std::vector<Hit> hits;
  Protocol1Params pb;
  pb.finish = Finish::Bisection;  // the paper's rule: phi from the FIRE packing in the window
  for (int k = 0; k < ng; ++k)
    for (int s = 0; s < seeds; ++s) {
      const double g = g0 + 1e-3 * k;
      auto r = protocol1<2>(6, g, s, pb);
      if (r.certified)
        hits.push_back({g, r.onset.phi, r.phi_fire, network_key(r.onset.net, r.onset.cfg.shat, g)});
    }
  const double t_grid = std::chrono::duration<double>(clk::now() - t0).count();
  // Continuation: the families through the distinct packings at g0 (as `jamfam trace`).
  const auto t1 = clk::now();
  std::map<std::string, FamilyRecord> fam;
  long traced = 0;
  // Seed families from the packings found at the first grid value only, then trace.
  std::map<std::string, Configuration<2>> seeds_at_g0;
  for (int s = 0; s < seeds; ++s) {
    auto r = protocol1<2>(6, g0, s, Protocol1Params{});
    if (r.certified) seeds_at_g0.emplace(network_key(r.onset.net, r.onset.cfg.shat, g0), r.onset.cfg);
  }
  const double t_seed = std::chrono::duration<double>(clk::now() - t1).count();
  const auto t2 = clk::now();
  for (const auto& [k, c] : seeds_at_g0) {
    fam.emplace(k, trace_family<2>(c, ContinuationParams{}));
    ++traced;
  }
  const double t_trace = std::chrono::duration<double>(clk::now() - t2).count();
  long on = 0, off = 0;
  double err_fire = 0, err_newton = 0;
  for (const auto& h : hits) {
    auto it = fam.find(h.key);
    const double phi = it == fam.end() ? NAN : family_phi_at(it->second, h.gamma);
    if (!std::isfinite(phi) || std::abs(phi - h.phi_newton) > 1e-6) {
      ++off;
      continue;
    }
    ++on;
    err_fire = std::max(err_fire, std::abs(h.phi_fire - phi));
    err_newton = std::max(err_newton, std::abs(h.phi_newton - phi));
  }
  std::printf(
      "\nprotocol 1 on a grid: %d gamma values (step 1e-3) x %d seeds = %zu certified packings in %.2f s\n",
      ng, seeds, hits.size(), t_grid);
  std::printf("continuation: %ld families seeded at gamma = %.2f (%d seeds, %.2f s) traced in %.3f s\n",
              traced, g0, seeds, t_seed, t_trace);
  std::printf("grid packings on a traced family: %ld, not (their family does not reach gamma = %.2f): %ld\n",
              on, g0, off);
  std::printf(
      "max |phi_J - phi_family| over them: FIRE window (paper's estimate) %.2e, after Newton %.2e (Hermite "
      "interpolation included)\n",
      err_fire, err_newton);
  std::printf("time ratio grid / (seeding + tracing) = %.0f\n", t_grid / (t_seed + t_trace));
  return 0;
}
