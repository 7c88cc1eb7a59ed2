// `jamfam theory`: the paper's statistics from ensemble runs (tables, summary.json, figures)
// Binds the options to the library's params, validates, makes one library call, prints.
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <set>

#include "catalogue_stats.hpp"
#include "cli.hpp"
#include "commands.hpp"
#include "ensemble.hpp"
#include "family_tables.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/protocols/onset_finder.hpp"
#include "jamfam/protocols/protocol.hpp"
#include "jamfam/statistics/stats.hpp"
#include "jamfam/storage/check.hpp"
#include "jamfam/storage/export.hpp"
#include "theory_tables.hpp"
#include "trace.hpp"

namespace jamfam::cli {
namespace {
int cmd_theory(const std::vector<std::string>& dirs, std::string outdir, bool plot) {
  for (const auto& d : dirs) {
    if (!fs::exists(d)) throw ExitError{4, "run directory '" + d + "' does not exist"};
    if (!fs::is_directory(d))
      throw ExitError{2,
                      "'" + d + "' is a file: theory takes ensemble run directories (the --out of ensemble)"};
    for (const char* f : {"p1.csv", "p2.csv"})
      if (fs::is_directory(fs::path(d) / f))
        throw ExitError{2, "'" + (fs::path(d) / f).string() + "' is a directory, not an ensemble table"};
  }
  if (outdir.empty()) outdir = "results/theory";
  const auto s = write_theory_tables(dirs, outdir, TheoryParams{});
  for (const auto& [N, k] : s["p1_rows_without_phi"].items())
    if (k.get<long>() > 0)
      std::fprintf(stderr,
                   "theory: N = %s: %ld protocol-1 rows without phi_J (failed seeds) left out of P1\n",
                   N.c_str(), k.get<long>());
  std::fprintf(stderr, "theory: %zu run directories -> %s (lambda = %s, beta = %s)\n", dirs.size(),
               outdir.c_str(), s["p1"]["lambda"].dump().c_str(), s["fig4a"]["beta"].dump().c_str());
  if (plot) run_plot_script("plot_theory.py", outdir, 0, 0);
  return 0;
}
}  // namespace

Command add_theory(CLI::App& app) {
  struct Args {
    std::vector<std::string> dirs;
    std::string out;
    bool no_plot = false;
  };
  auto a = std::make_shared<Args>();
  auto* th =
      app.add_subcommand("theory",
                         "the paper's statistics from ensemble runs: P1 width and peak, C1, C2, "
                         "M2/M1 decay rates, l1/l2, strain to jam against its prediction (CSV, JSON, PNG)");
  th->add_option("RUNS", a->dirs, "ensemble run directories (one per N)")->required();
  th->add_option("--out", a->out, "output directory (default results/theory)");
  th->add_flag("--no-plot", a->no_plot, "tables only");
  return {th, [a] { return cmd_theory(a->dirs, a->out, !a->no_plot); }};
}

}  // namespace jamfam::cli
