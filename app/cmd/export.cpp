// `jamfam export`: catalogued packings as JSON Lines, CSV or extended XYZ
// Binds the options to the library's params, validates, makes one library call, prints.
#include "jamfam/storage/export.hpp"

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
#include "theory_tables.hpp"
#include "trace.hpp"
#include "walk_store.hpp"

namespace jamfam::cli {
namespace {
int cmd_export(const std::string& catalogue, const std::string& format, const std::string& gamma_s,
               const std::string& key, const std::string& outpath, int dim, const std::string& origin) {
  if (!fs::exists(catalogue)) throw ExitError{4, "catalogue '" + catalogue + "' does not exist"};
  refuse_same_file(outpath, {catalogue});
  if (format != "jsonl" && format != "csv" && format != "xyz")
    throw ExitError{2, "--format must be jsonl, csv or xyz, got '" + format + "'"};
  if (origin != "all" && origin != "seeds" && origin != "walk")
    throw ExitError{2, "--origin must be all, seeds or walk, got '" + origin + "'"};
  const Catalogue cat = Catalogue::open_read_only(catalogue);
  require_dim(cat, dim, catalogue);
  std::optional<double> gamma;
  if (!gamma_s.empty()) {
    const auto g = parse_gammas(gamma_s);
    if (g.size() != 1) throw ExitError{2, "--gamma for export takes one value"};
    gamma = g.front();
  }
  const ReadSnapshot view(cat);  // the numbers as of one moment, whoever writes meanwhile
  const auto rows = origin == "walk" ? std::vector<PackingRow>{} : cat.packings(gamma, key);
  // Packings the landscape walk found (no hits): after the seeded ones, packing_id "w<id>".
  std::vector<WalkPackingRow> walked;
  if (origin != "seeds")
    for (auto& w : walk_packings(cat, gamma))
      if (key.empty() || w.network_key == key) walked.push_back(std::move(w));
  Output out(outpath);
  if (format == "csv")
    out.line("gamma,packing_id,key_digest,phi,hits,first_seed,tau_over_p,sxy_over_p,flagged,network_key");
  for (const auto& p : rows) {
    if (format == "jsonl") {
      stored_record(p, catalogue);  // a damaged row is an error, never an invalid line written
      out.line(p.record);
    } else if (format == "csv") {
      char buf[256];
      std::snprintf(buf, sizeof buf, "%.17g,%ld,%s,%.17g,%ld,%llu,%.17g,%.17g,%d,", p.gamma, p.number,
                    key_digest(p.network_key).c_str(), p.phi, p.hits,
                    static_cast<unsigned long long>(p.first_seed), p.tau_over_p, p.sxy_over_p,
                    p.flagged ? 1 : 0);
      out.line(buf + ("\"" + p.network_key + "\""));  // keys contain commas: quoted
    } else {
      std::string frame = extxyz_frame(stored_record(p, catalogue));
      frame.pop_back();  // Output::line adds the newline
      out.line(frame);
    }
  }
  for (const auto& w : walked) {
    const std::string where = "catalogue '" + catalogue + "' walk packing " + std::to_string(w.id);
    if (format == "jsonl") {
      parse_record_text(w.record, where);
      out.line(w.record);
    } else if (format == "csv") {
      char buf[256];
      std::snprintf(buf, sizeof buf, "%.17g,w%ld,%s,%.17g,0,,%.17g,%.17g,0,", w.gamma, w.id,
                    key_digest(w.network_key).c_str(), w.phi, w.tau_over_p, w.sxy_over_p);
      out.line(buf + ("\"" + w.network_key + "\""));
    } else {
      std::string frame = extxyz_frame(parse_record_text(w.record, where));
      frame.pop_back();
      out.line(frame);
    }
  }
  out.commit();
  std::fprintf(stderr, "export: %zu packings as %s (%zu seeded, %zu found by the walk)\n",
               rows.size() + walked.size(), format.c_str(), rows.size(), walked.size());
  return 0;
}
}  // namespace

Command add_export(CLI::App& app) {
  struct Args {
    std::string cat, fmt = "jsonl", gamma, key, out, origin = "all";
    int dim = 0;
  };
  auto a = std::make_shared<Args>();
  auto* ex =
      app.add_subcommand("export", "write catalogued packings as JSON Lines, CSV or extended XYZ (OVITO)");
  ex->add_option("CATALOGUE", a->cat, "catalogue file")->required();
  ex->add_option("--format", a->fmt, "jsonl | csv | xyz")->capture_default_str();
  ex->add_option("--gamma", a->gamma, "only this gamma");
  ex->add_option("--key", a->key, "only this network key");
  ex->add_option("--dim", a->dim, "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");
  ex->add_option("-o,--output", a->out, "output file (default stdout)");
  ex->add_option("--origin", a->origin,
                 "all (default) | seeds | walk: the seeded packings, those `jamfam walk` found (CSV "
                 "packing_id w<id>, hits 0), or both");
  return {ex, [a] { return cmd_export(a->cat, a->fmt, a->gamma, a->key, a->out, a->dim, a->origin); }};
}

}  // namespace jamfam::cli
