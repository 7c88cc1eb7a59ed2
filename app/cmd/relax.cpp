// `jamfam relax`: plain FIRE minimisation of each record at its own phi and gamma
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
#include "jamfam/storage/jobs.hpp"
#include "theory_tables.hpp"
#include "trace.hpp"

namespace jamfam::cli {
namespace {
// A relaxed record (ok), or why a record could not be read.
struct Relaxed {
  bool ok;
  std::string text;
};

int cmd_relax(const std::string& path, const std::string& outpath, int threads, int dim) {
  refuse_same_file(outpath, {path});
  const auto recs = read_records(path);
  require_record_dims(recs, dim, path);
  FireParams fp;
  Output out(outpath);
  long bad = 0;
  run_ordered(
      static_cast<long>(recs.size()), resolve_threads(threads),
      [&](long k) -> Relaxed {
        const std::string where = path + ":" + std::to_string(k + 1);
        try {
          return {true, record_dim(recs[k], where) == 2 ? relax_record<2>(recs[k], fp).dump()
                                                        : relax_record<3>(recs[k], fp).dump()};
        } catch (const FormatError& e) {
          return {false, where + ": unreadable record: " + e.what()};
        }
      },
      [&](long, Relaxed r) {
        if (!r.ok) {
          ++bad;
          std::cerr << r.text << '\n';
        } else {
          out.line(r.text);
        }
      });
  if (bad > 0)
    throw ExitError{
        2, std::to_string(bad) + " record(s) of '" + path + "' could not be read; no output written"};
  out.commit();
  return 0;
}
}  // namespace

Command add_relax(CLI::App& app) {
  struct Args {
    std::string file, out;
    int threads = kAllCores, dim = 0;
  };
  auto a = std::make_shared<Args>();
  auto* rel = app.add_subcommand(
      "relax", "FIRE-minimise each configuration at its own phi and gamma (plain energy minimisation)");
  rel->add_option("FILE", a->file, "JSON Lines packing file")->required();
  rel->add_option("-o,--output", a->out, "output file (default stdout)");
  rel->add_option("--threads", a->threads, "worker threads (default: all cores)");
  rel->add_option("--dim", a->dim, "dimension every record must have: 2 or 3 (default: each record's own)");
  return {rel, [a] { return cmd_relax(a->file, a->out, a->threads, a->dim); }};
}

}  // namespace jamfam::cli
