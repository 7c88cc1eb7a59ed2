// `jamfam check`: re-derive every record and compare with what it claims
// Binds the options to the library's params, validates, makes one library call, prints.
#include "jamfam/storage/check.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <set>

#include "catalogue_stats.hpp"
#include "cli.hpp"
#include "commands.hpp"
#include "ensemble.hpp"
#include "family_check.hpp"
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
#include "walk_store.hpp"

namespace jamfam::cli {
namespace {
// One record's verdict and the lines that report it.
struct Verdict {
  bool ok;
  std::string text;
};

// --sample: keep `sample` rows drawn with sample_seed (all if 0 or more than there are), in id
// order.
template <class Row>
void sample_rows(std::vector<Row>& rows, long sample, std::uint64_t sample_seed) {
  if (sample <= 0 || static_cast<std::size_t>(sample) >= rows.size()) return;
  std::mt19937_64 rng(sample_seed);
  std::shuffle(rows.begin(), rows.end(), rng);
  rows.resize(static_cast<std::size_t>(sample));
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.id < b.id; });
}

// Re-derives one record (`where` names it in the report); `expect` is what the catalogue row
// says of it (key and phi), when checking a catalogue.
Verdict check_one(const nlohmann::json& rec, const std::string& where, int dim,
                  const PackingRow* expect = nullptr) {
  CheckReport rep;
  try {
    const int d = record_dim(rec, where);
    if (dim != 0 && d != dim)
      return {false, "FAIL " + where + ": the record has dim = " + std::to_string(d) + ", but --dim " +
                         std::to_string(dim) + " was given"};
    rep = d == 2 ? check_packing<2>(rec) : check_packing<3>(rec);
  } catch (const FormatError& e) {
    return {false, "FAIL " + where + ": unreadable record: " + e.what()};
  } catch (const InvalidArgument& e) {
    return {false, "FAIL " + where + ": " + e.what()};
  }
  if (expect && rep.network_key != expect->network_key) {
    rep.ok = false;
    rep.problems.push_back("the re-derived network key is not the catalogue row's");
  }
  if (expect && !(std::abs(rep.phi - expect->phi) <= CheckTolerances{}.phi)) {
    rep.ok = false;
    rep.problems.push_back("the re-derived phi_J is not the catalogue row's");
  }
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s %s: phi_J = %.15f key %s", rep.ok ? "OK  " : "FAIL", where.c_str(),
                rep.phi, rep.network_key.empty() ? "-" : key_digest(rep.network_key).c_str());
  std::string line = buf;
  for (const auto& pr : rep.problems) line += "\n      " + pr;
  return {rep.ok, line};
}

bool is_sqlite_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char head[16] = {};
  in.read(head, sizeof head);
  return in.gcount() == 16 && std::memcmp(head, "SQLite format 3\0", 16) == 0;
}

// A JSON Lines file: every non-empty line is a record to certify. Whatever is wrong with a
// line (not JSON, not a record, not certified, inconsistent) is a FAIL line and exit 1.
int check_records(const std::string& path, int threads, int dim) {
  if (fs::is_directory(path)) throw ExitError{2, "'" + path + "' is a directory, not a packing file"};
  std::ifstream in(path);
  if (!in) throw ExitError{4, "cannot open '" + path + "' for reading"};
  std::vector<std::pair<long, std::string>> lines;  // (line number, text)
  std::string text;
  for (long n = 1; std::getline(in, text); ++n)
    if (text.find_first_not_of(" \t\r") != std::string::npos) lines.emplace_back(n, std::move(text));
  if (in.bad()) throw ExitError{4, "read error on '" + path + "'"};
  if (lines.empty()) {
    std::cout << "FAIL " << path
              << ": empty file (no packing records)\ncheck: 0/0 certified and consistent\n";
    return 1;
  }
  long bad = 0;
  run_ordered(
      static_cast<long>(lines.size()), resolve_threads(threads),
      [&](long k) -> Verdict {
        const std::string where = path + ":" + std::to_string(lines[k].first);
        nlohmann::json rec;
        try {
          rec = parse_record_text(lines[k].second, where);
        } catch (const FormatError& e) {
          return {false, "FAIL " + bounded_message(e.what())};
        }
        return check_one(rec, where, dim);
      },
      [&](long, Verdict v) {
        bad += !v.ok;
        std::cout << v.text << '\n';
      });
  std::cout << "check: " << static_cast<long>(lines.size()) - bad << "/" << lines.size()
            << " certified and consistent\n";
  return bad > 0 ? 1 : 0;
}

// A catalogue: SQLite's integrity check and the catalogue's invariants, then every record
// (or `sample` of them, drawn with sample_seed) re-derived and compared with its row.
int check_catalogue(const std::string& path, int threads, int dim, long sample, std::uint64_t sample_seed) {
  std::optional<Catalogue> opened;
  std::vector<std::string> problems;
  try {  // a damaged file is a failed verification (exit 1), not an I/O error
    opened.emplace(Catalogue::open_read_only(path));
    require_dim(*opened, dim, path);
    problems = opened->integrity_problems();
  } catch (const CorruptError& e) {
    problems.push_back(e.what());
  } catch (const FormatError& e) {  // SQLite's header, but not a catalogue this jamfam reads
    problems.push_back(e.what());
  } catch (const ExitError& e) {  // --dim: the catalogue holds another dimension
    if (e.code != 2) throw;
    problems.push_back(e.message);
  }
  for (const auto& pr : problems) std::cout << "FAIL " << path << ": " << pr << '\n';
  std::cout << "check: " << path << ": integrity " << (problems.empty() ? "ok" : "FAILED") << '\n';
  if (!problems.empty()) return 1;
  const Catalogue& cat = *opened;
  FamilyCheckParams fp;
  fp.sample = sample, fp.seed = sample_seed, fp.threads = resolve_threads(threads);
  const auto fam_problems = family_table_problems(cat, fp);
  for (const auto& pr : fam_problems) std::cout << "FAIL " << path << ": " << pr << '\n';
  std::cout << "check: " << path << ": family tables " << (fam_problems.empty() ? "ok" : "FAILED") << '\n';
  auto rows = cat.packings();
  const std::size_t all = rows.size();
  sample_rows(rows, sample, sample_seed);
  long bad = 0;
  run_ordered(
      static_cast<long>(rows.size()), resolve_threads(threads),
      [&](long k) -> Verdict {
        const std::string where = path + ": packing " + std::to_string(rows[k].id);
        return check_one(stored_record(rows[k], path), where, 0, &rows[k]);
      },
      [&](long, Verdict v) {
        bad += !v.ok;
        std::cout << v.text << '\n';
      });
  std::cout << "check: " << static_cast<long>(rows.size()) - bad << "/" << rows.size()
            << " re-derived packings certified and consistent with their rows (" << all
            << " in the catalogue)\n";
  // The packings the landscape walk stored (walk_packings), re-derived the same way.
  auto walked = walk_packings(cat);
  const std::size_t walked_all = walked.size();
  sample_rows(walked, sample, sample_seed);
  long bad_walk = 0;
  run_ordered(
      static_cast<long>(walked.size()), resolve_threads(threads),
      [&](long k) -> Verdict {
        const auto& w = walked[static_cast<std::size_t>(k)];
        const std::string where = path + ": walk packing " + std::to_string(w.id);
        PackingRow expect;
        expect.id = w.id, expect.gamma = w.gamma, expect.network_key = w.network_key, expect.phi = w.phi;
        try {
          return check_one(parse_record_text(w.record, where), where, 0, &expect);
        } catch (const FormatError& e) {
          return {false, "FAIL " + where + ": unreadable record: " + e.what()};
        }
      },
      [&](long, Verdict v) {
        bad_walk += !v.ok;
        std::cout << v.text << '\n';
      });
  if (walked_all > 0)
    std::cout << "check: " << static_cast<long>(walked.size()) - bad_walk << "/" << walked.size()
              << " re-derived walk packings certified and consistent with their rows (" << walked_all
              << " in the catalogue)\n";
  return bad > 0 || bad_walk > 0 || !fam_problems.empty() ? 1 : 0;
}

int cmd_check(const std::string& path, int threads, int dim, std::optional<long> sample_opt,
              std::uint64_t sample_seed) {
  if (dim != 0 && dim != 2 && dim != 3)
    throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(dim)};
  if (sample_opt && *sample_opt < 1)
    throw ExitError{2,
                    "--sample must be >= 1 (omit it for every record), got " + std::to_string(*sample_opt)};
  const long sample = sample_opt.value_or(0);
  if (!fs::exists(path)) throw ExitError{4, "cannot open '" + path + "' for reading (it does not exist)"};
  if (is_sqlite_file(path)) return check_catalogue(path, threads, dim, sample, sample_seed);
  if (sample > 0) throw ExitError{2, "--sample applies to a catalogue; '" + path + "' is a JSON Lines file"};
  return check_records(path, threads, dim);
}
}  // namespace

Command add_check(CLI::App& app) {
  struct Args {
    std::string file;
    int threads = kAllCores, dim = 0;
    long sample = 0;
    std::uint64_t sample_seed = 0;
  };
  auto a = std::make_shared<Args>();
  auto* check = app.add_subcommand(
      "check",
      "re-derive each packing of a JSON Lines file or a catalogue from gamma, diameters and positions; "
      "exit 1 unless all are certified and consistent (a catalogue: SQLite's integrity check first)");
  check->add_option("FILE", a->file, "JSON Lines packing file, or a catalogue (SQLite)")->required();
  check->add_option("--threads", a->threads, "worker threads (default: all cores)");
  check->add_option("--dim", a->dim, "dimension every record must have: 2 or 3 (default: each record's own)");
  auto* sample =
      check->add_option("--sample", a->sample,
                        "catalogue only: re-derive K packings drawn at random (default: all; the integrity "
                        "check always covers every row)");
  check->add_option("--sample-seed", a->sample_seed, "seed of the --sample draw")->capture_default_str();
  return {check, [a, sample] {
            return cmd_check(a->file, a->threads, a->dim,
                             sample->count() > 0 ? std::optional<long>(a->sample) : std::nullopt,
                             a->sample_seed);
          }};
}

}  // namespace jamfam::cli
