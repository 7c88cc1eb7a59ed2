// The output policy (issue 14): every file jamfam writes is written all or nothing.
//
// OutputFile writes to a temporary file in the target's directory (".NAME.XXXXXX"); commit()
// flushes, checks that every write and the close succeeded, and renames it over the target,
// so a reader sees either the old file or the complete new one. Without commit() (an error,
// an exception) the temporary is removed; only a kill -9 can leave one behind, never a
// half-written target. Refused with IoError naming the path: a target that exists and is
// not a regular file (device, FIFO, socket, directory: replacing /dev/null or a FIFO is never
// what was meant), and a directory that does not exist. A symlink as target is followed, a
// dangling one and a chain of links included: the file it names is replaced (or created) and
// the link kept (the user pointed the link there).
#pragma once
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace jamfam {

// A new empty file ".NAME.XXXXXX" next to target (mode 0644), for a result built under a
// temporary name and then renamed or linked into place. IoError naming the directory.
std::filesystem::path make_temp_beside(const std::filesystem::path& target);

class OutputFile {
 public:
  // `inputs`: files the command reads; a target that is one of them, by a link or not, is
  // refused with InvalidArgument before anything is written (it would destroy the input).
  explicit OutputFile(const std::filesystem::path& target,
                      const std::vector<std::filesystem::path>& inputs = {});
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  std::ostream& out() { return file_; }
  // Throws IoError if a write has failed so far (for long outputs: fail early).
  void check() const;
  // Flush, close, rename over the target. Throws IoError (the temporary is then removed).
  void commit() {
    finish();
    publish();
  }
  // The two halves of commit(): flush and close, checking that every byte arrived (a full
  // disk often shows only here, when the buffer is written); then the rename.
  void finish();
  void publish();
  const std::filesystem::path& target() const { return target_; }

 private:
  std::filesystem::path target_, temp_;
  std::ofstream file_;
  bool committed_ = false;
};

// Several files a command writes together into a directory (its tables and summary.json):
// each under the output policy above, and all renamed by commit() only once every one was
// written, so a failure (disk full, an exception, a FIFO among the targets) leaves none of
// them, old files untouched. open() returns the file's stream (valid until the set is
// destroyed). Every target is checked against the set's `inputs` (the catalogue or the run
// files the tables are computed from): a table in the directory that is a link to an input
// is refused (InvalidArgument), never written through.
class OutputSet {
 public:
  explicit OutputSet(std::vector<std::filesystem::path> inputs = {}) : inputs_(std::move(inputs)) {}
  std::ostream& open(const std::filesystem::path& target);
  void commit();

 private:
  std::vector<std::filesystem::path> inputs_;
  std::vector<std::unique_ptr<OutputFile>> files_;
};

// s as valid UTF-8, each invalid byte replaced by U+FFFD: for a path or other OS text written
// into JSON (a summary's "catalogue"), which must be UTF-8 (a file name need not be).
std::string utf8_text(const std::string& s);

// Throws InvalidArgument if `output` is the same file as one of `inputs` (a command would
// otherwise overwrite what it reads). Paths that do not exist are never the same file.
void refuse_same_file(const std::filesystem::path& output, const std::vector<std::filesystem::path>& inputs);

}  // namespace jamfam
