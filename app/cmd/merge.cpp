// `jamfam merge`: combine catalogues (shards) exactly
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
int cmd_merge(const std::vector<std::string>& inputs, const std::string& out) {
  if (inputs.empty()) throw ExitError{2, "merge: no input catalogues"};
  std::vector<Catalogue> in;
  for (const auto& f : inputs) {
    if (!fs::exists(f)) throw ExitError{4, "merge: input catalogue '" + f + "' does not exist"};
    in.push_back(Catalogue::open_read_only(f));
  }
  for (const auto& c : in)
    if (c.N() != in.front().N() || c.dim() != in.front().dim())
      throw ExitError{2, "merge: '" + c.path() + "' is for N = " + std::to_string(c.N()) + " but '" +
                             in.front().path() + "' is for N = " + std::to_string(in.front().N())};
  for (const auto& f : inputs)
    if (fs::exists(out) && fs::equivalent(f, out))
      throw ExitError{2, "merge: output '" + out + "' is also an input"};
  Catalogue dst = Catalogue::open(out, in.front().dim(), in.front().N(), true);
  for (const auto& c : in) dst.merge_from(c);
  std::fprintf(stderr, "merge: %zu catalogues into '%s': %zu packings, %zu hits, %zu failures\n", in.size(),
               out.c_str(), dst.packings().size(), dst.hits().size(), dst.failures().size());
  return 0;
}
}  // namespace

Command add_merge(CLI::App& app) {
  struct Args {
    std::vector<std::string> in;
    std::string out;
  };
  auto a = std::make_shared<Args>();
  auto* mg = app.add_subcommand(
      "merge", "combine catalogues (shards) exactly: the same as one run over all their seeds");
  mg->add_option("INPUTS", a->in, "catalogue files")->required();
  mg->add_option("-o,--output", a->out, "output catalogue (created if missing)")->required();
  return {mg, [a] { return cmd_merge(a->in, a->out); }};
}

}  // namespace jamfam::cli
