// `jamfam check`: re-derive every record and compare with what it claims
// Binds the options to the library's params, validates, makes one library call, prints.
#include "jamfam/storage/check.hpp"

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
#include "jamfam/storage/export.hpp"
#include "theory_tables.hpp"
#include "trace.hpp"

namespace jamfam::cli {
namespace {
// One record's verdict and the lines that report it.
struct Verdict {
  bool ok;
  std::string text;
};

int cmd_check(const std::string& path, int threads, int dim) {
  const auto recs = read_records(path);
  require_record_dims(recs, dim, path);
  long bad = 0;
  run_ordered(
      static_cast<long>(recs.size()), resolve_threads(threads),
      [&](long k) -> Verdict {
        const std::string where = path + ":" + std::to_string(k + 1);
        CheckReport rep;
        try {
          rep = record_dim(recs[k], where) == 2 ? check_packing<2>(recs[k]) : check_packing<3>(recs[k]);
        } catch (const FormatError& e) {
          return {false, "FAIL " + where + ": unreadable record: " + e.what()};
        } catch (const InvalidArgument& e) {
          return {false, "FAIL " + where + ": " + e.what()};
        }
        char buf[256];
        std::snprintf(buf, sizeof buf, "%s %s: phi_J = %.15f key %s", rep.ok ? "OK  " : "FAIL", where.c_str(),
                      rep.phi, rep.network_key.empty() ? "-" : key_digest(rep.network_key).c_str());
        std::string line = buf;
        for (const auto& pr : rep.problems) line += "\n      " + pr;
        return {rep.ok, line};
      },
      [&](long, Verdict v) {
        bad += !v.ok;
        std::cout << v.text << '\n';
      });
  std::cout << "check: " << recs.size() - bad << "/" << recs.size() << " certified and consistent\n";
  return bad > 0 ? 1 : 0;
}
}  // namespace

Command add_check(CLI::App& app) {
  struct Args {
    std::string file;
    int threads = kAllCores, dim = 0;
  };
  auto a = std::make_shared<Args>();
  auto* check = app.add_subcommand("check",
                                   "re-derive each packing from gamma, diameters and positions; exit 1 "
                                   "unless all are certified and consistent");
  check->add_option("FILE", a->file, "JSON Lines packing file")->required();
  check->add_option("--threads", a->threads, "worker threads (default: all cores)");
  check->add_option("--dim", a->dim, "dimension every record must have: 2 or 3 (default: each record's own)");
  return {check, [a] { return cmd_check(a->file, a->threads, a->dim); }};
}

}  // namespace jamfam::cli
