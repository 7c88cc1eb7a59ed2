// `jamfam stats`: enumeration statistics: CSV tables and figures
// Binds the options to the library's params, validates, makes one library call, prints.
#include "jamfam/statistics/stats.hpp"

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
#include "jamfam/storage/check.hpp"
#include "jamfam/storage/export.hpp"
#include "theory_tables.hpp"
#include "trace.hpp"

namespace jamfam::cli {
namespace {
int cmd_stats(const std::string& catalogue, std::string outdir, int phi_bins, bool plot, int dim) {
  if (!fs::exists(catalogue)) throw ExitError{4, "catalogue '" + catalogue + "' does not exist"};
  const Catalogue cat = Catalogue::open_read_only(catalogue);
  require_dim(cat, dim, catalogue);
  if (outdir.empty()) outdir = (fs::path("results") / "stats" / fs::path(catalogue).stem()).string();
  if (outdir.find('\'') != std::string::npos)
    throw ExitError{2, "--out: a directory name with a quote is not supported"};
  StatsOptions opt;
  opt.phi_bins = phi_bins;
  const auto s = write_stats(cat, outdir, opt);
  print_catalogue_summary(cat);
  const auto& gi = s["gamma_independence"];
  std::fprintf(stderr,
               "gamma independence of the density of distinct packings: chi2 = %.3f, dof = %d, p = %.3g (%d "
               "phi bins)\n",
               gi["chi2"].get<double>(), gi["dof"].get<int>(), gi["p"].get<double>(),
               gi["phi_bins"].get<int>());
  const auto& m = s["mirror"];
  std::fprintf(stderr,
               "mirror check: %zu gamma pairs, %ld packings without a mirror partner, max |dphi_J| = %.2e\n",
               m["pairs"].size(), m["unmatched"].get<long>(), m["max_abs_dphi"].get<double>());
  std::fprintf(stderr, "stats: CSV tables and summary.json in %s\n", outdir.c_str());
  if (plot) run_plot_script("plot_stats.py", outdir, cat.N(), cat.dim());
  return 0;
}
}  // namespace

Command add_stats(CLI::App& app) {
  struct Args {
    std::string cat, out;
    int bins = 0, dim = 0;
    bool no_plot = false;
  };
  auto a = std::make_shared<Args>();
  auto* st = app.add_subcommand("stats",
                                "enumeration statistics: CSV tables and PNG/SVG figures (saturation, "
                                "completeness, basins, P(phi), density, gamma independence, mirror check)");
  st->add_option("CATALOGUE", a->cat, "catalogue file")->required();
  st->add_option("--out", a->out, "output directory (default results/stats/<catalogue name>)");
  st->add_option("--dim", a->dim, "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");
  st->add_flag("--no-plot", a->no_plot, "tables only (figures need /usr/bin/python3 with matplotlib)");
  auto* bins =
      st->add_option("--phi-bins", a->bins,
                     "number of phi_J bins, 1 ... 10000 (default: about 5 packings per bin and gamma)");
  return {st, [a, bins] {
            if (bins->count() > 0 && !(a->bins >= 1 && a->bins <= 10000))
              throw ExitError{2, "--phi-bins must be in [1, 10000], got " + std::to_string(a->bins)};
            return cmd_stats(a->cat, a->out, bins->count() > 0 ? a->bins : 0, !a->no_plot, a->dim);
          }};
}

}  // namespace jamfam::cli
