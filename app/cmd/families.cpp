// `jamfam families`: tables and figures of the traced families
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
int cmd_families(const std::string& catalogue, std::string outdir, const std::string& csvdir, bool plot,
                 int dim) {
  if (!fs::exists(catalogue)) throw ExitError{4, "catalogue '" + catalogue + "' does not exist"};
  const Catalogue cat = Catalogue::open_read_only(catalogue);
  require_dim(cat, dim, catalogue);
  if (outdir.empty()) outdir = (fs::path("results") / "families" / fs::path(catalogue).stem()).string();
  if (outdir.find('\'') != std::string::npos)
    throw ExitError{2, "--out: a directory name with a quote is not supported"};
  const auto s = write_family_tables(cat, outdir);
  std::error_code ec;
  if (!csvdir.empty() && !fs::equivalent(csvdir, outdir, ec)) {  // one directory for both: written already
    fs::create_directories(csvdir);
    OutputSet copies(
        {catalogue});  // the copies under the output policy, never through a link to the catalogue
    for (const char* f : {"families.csv", "points.csv"}) {
      std::ifstream in(fs::path(outdir) / f, std::ios::binary);
      if (!in) throw IoError("cannot read '" + (fs::path(outdir) / f).string() + "' to copy it");
      copies.open(fs::path(csvdir) / f) << in.rdbuf();  // never empty (a header); checked by commit
    }
    copies.commit();
  }
  if (s["families"].get<std::size_t>() == 0)
    std::fprintf(stderr, "families: '%s' holds no traced families: run `jamfam trace %s` first\n",
                 catalogue.c_str(), catalogue.c_str());
  std::fprintf(stderr, "families: %zu families; end types %s; mirror check %s\n",
               s["families"].get<std::size_t>(), s["end_types"].dump().c_str(), s["mirror"].dump().c_str());
  if (s.contains("paper_family"))
    std::fprintf(stderr, "paper family (N = 6): %s\n", s["paper_family"].dump().c_str());
  if (plot) run_plot_script("plot_families.py", outdir, cat.N(), cat.dim());
  return 0;
}
}  // namespace

Command add_families(CLI::App& app) {
  struct Args {
    std::string cat, out, csv;
    bool no_plot = false;
    int dim = 0;
  };
  auto a = std::make_shared<Args>();
  auto* fam = app.add_subcommand("families",
                                 "tables and figures of the traced families: the phi-gamma map, tau/P, "
                                 "protocol-2 panel, fits, pictures");
  fam->add_option("CATALOGUE", a->cat, "catalogue file")->required();
  fam->add_option("--out", a->out, "output directory (default results/families/<catalogue name>)");
  fam->add_option("--csv", a->csv, "also copy families.csv and points.csv into this directory");
  fam->add_flag("--no-plot", a->no_plot, "tables only");
  fam->add_option("--dim", a->dim,
                  "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");
  return {fam, [a] { return cmd_families(a->cat, a->out, a->csv, !a->no_plot, a->dim); }};
}

}  // namespace jamfam::cli
