// `jamfam merge`: combine catalogues (shards) exactly
// Binds the options to the library's params, validates, makes one library call, prints.
#include <fcntl.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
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
// A new catalogue built under a temporary name next to its target and published by
// publish(): a merge killed or failed part-way leaves no catalogue that looks complete.
class NewCatalogueFile {
 public:
  explicit NewCatalogueFile(const fs::path& target) : target_(target), temp_(make_temp_beside(target)) {}
  ~NewCatalogueFile() {
    if (published_) return;
    std::error_code ec;
    for (const char* ext : {"", "-wal", "-shm", "-journal"}) fs::remove(temp_.string() + ext, ec);
  }
  NewCatalogueFile(const NewCatalogueFile&) = delete;
  NewCatalogueFile& operator=(const NewCatalogueFile&) = delete;
  const fs::path& temp() const { return temp_; }
  // After the catalogue on temp() is closed: link it as the target (never replacing a file
  // another process made meanwhile), then drop the temporary name.
  void publish() {
    if (::link(temp_.c_str(), target_.c_str()) == 0) {
      published_ = true;
      ::unlink(temp_.c_str());
      return;
    }
    // Filesystems without hard links (FAT, some network mounts): a rename that refuses to
    // replace an existing file does the same.
    if (errno != EEXIST &&
        ::renameat2(AT_FDCWD, temp_.c_str(), AT_FDCWD, target_.c_str(), RENAME_NOREPLACE) == 0) {
      published_ = true;
      return;
    }
    throw IoError("cannot create '" + target_.string() + "': " + std::strerror(errno));
  }

 private:
  fs::path target_, temp_;
  bool published_ = false;
};

void report_merge(std::size_t inputs, const std::string& out) {
  const auto n = Catalogue::open_read_only(out).row_counts();
  std::fprintf(stderr, "merge: %zu catalogues into '%s': %ld packings, %ld hits, %ld failures\n", inputs,
               out.c_str(), n.packings, n.hits, n.failures);
}

// All or nothing: an existing output takes every input in one transaction; a new one is built
// under a temporary name and published whole. Idempotent: merging an input again adds nothing.
int cmd_merge(const std::vector<std::string>& inputs, const std::string& out) {
  if (inputs.empty()) throw ExitError{2, "merge: no input catalogues"};
  std::vector<Catalogue> in;
  for (const auto& f : inputs) {
    if (!fs::exists(f)) throw ExitError{4, "merge: input catalogue '" + f + "' does not exist"};
    in.push_back(Catalogue::open_read_only(f));
  }
  for (const auto& c : in)
    if (c.N() != in.front().N() || c.dim() != in.front().dim())
      throw ExitError{2, "merge: '" + c.path() + "' holds dim = " + std::to_string(c.dim()) +
                             ", N = " + std::to_string(c.N()) + " packings but '" + in.front().path() +
                             "' holds dim = " + std::to_string(in.front().dim()) +
                             ", N = " + std::to_string(in.front().N())};
  for (const auto& f : inputs)
    if (fs::exists(out) && fs::equivalent(f, out))
      throw ExitError{2, "merge: output '" + out + "' is also an input"};
  std::vector<const Catalogue*> srcs;
  for (const auto& c : in) srcs.push_back(&c);
  if (fs::exists(out)) {
    if (!fs::is_regular_file(out)) throw ExitError{4, "merge: output '" + out + "' is not a regular file"};
    {
      const Catalogue existing = Catalogue::open_read_only(out);
      std::vector<const Catalogue*> all{&existing};
      all.insert(all.end(), srcs.begin(), srcs.end());
      require_mergeable(all);  // before the output is opened for writing: refused = untouched
    }
    Catalogue dst = Catalogue::open(out, in.front().dim(), in.front().N(), false);
    dst.merge_from(srcs);
  } else {
    require_mergeable(srcs);
    const fs::path target(out);
    if (target.has_parent_path() && !fs::is_directory(target.parent_path()))
      throw ExitError{4, "merge: output directory '" + target.parent_path().string() + "' does not exist"};
    NewCatalogueFile file(target);
    {
      Catalogue dst = Catalogue::open(file.temp().string(), in.front().dim(), in.front().N(), true);
      // The file is private until published: in rollback-journal mode the merge's one
      // transaction writes its pages once into the file (in WAL mode every page went to the log
      // first, as large as the catalogue, then was copied in: 2x the disk and the writes).
      dst.fold_journal();
      dst.merge_from(srcs);
      dst.fold_journal();  // the file alone is the catalogue: nothing left in a -wal beside it
    }
    file.publish();
  }
  report_merge(in.size(), out);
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
  mg->add_option("-o,--output", a->out,
                 "output catalogue (created if missing; merging into an existing one is one transaction, and "
                 "merging an input twice adds nothing)")
      ->required();
  return {mg, [a] { return cmd_merge(a->in, a->out); }};
}

}  // namespace jamfam::cli
