#include "jamfam/base/output_file.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <nlohmann/json.hpp>
#include <system_error>

#include "jamfam/base/errors.hpp"

namespace jamfam {
namespace fs = std::filesystem;

namespace {
// Built by appending: GCC 12's -Wrestrict misfires on "'" + std::string + "'".
std::string quoted(const fs::path& p) {
  std::string s(1, '\'');
  s += p.string();
  s += '\'';
  return s;
}
}  // namespace

fs::path make_temp_beside(const fs::path& target) {
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::string name(1, '.');  // appended, not "." + ...: GCC 12's -Wrestrict misfires there
  name += target.filename().string();
  name += ".XXXXXX";
  std::string tmpl = (dir / name).string();
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0) throw IoError("cannot create a temporary file in " + quoted(dir) + ": " + std::strerror(errno));
  ::close(fd);
  // mkstemp makes it 0600; a result file is as readable as any other the user creates.
  std::error_code ec;
  fs::permissions(
      tmpl, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read | fs::perms::others_read,
      ec);
  return tmpl;
}

namespace {
// The file a chain of symlinks names, dangling or not (weakly_canonical would stop at a
// dangling link and the rename would replace the link itself). Loops are refused.
fs::path follow_links(const fs::path& target) {
  fs::path t = target;
  std::error_code ec;
  for (int hop = 0; fs::is_symlink(fs::symlink_status(t, ec)); ++hop) {
    if (hop == 40) throw IoError("too many levels of symlinks at " + quoted(target));
    const fs::path next = fs::read_symlink(t, ec);
    if (ec) throw IoError("cannot resolve the symlink " + quoted(t) + ": " + ec.message());
    t = next.is_absolute() ? next : t.parent_path() / next;
  }
  return t;
}
}  // namespace

OutputFile::OutputFile(const fs::path& target, const std::vector<fs::path>& inputs) : target_(target) {
  if (target.empty()) throw IoError("output path is empty");
  refuse_same_file(target, inputs);
  std::error_code ec;
  target_ = follow_links(target);  // the file the link names (the link is kept)
  const auto st = fs::status(target_, ec);
  if (fs::exists(st) && !fs::is_regular_file(st))
    throw IoError("refusing to replace " + quoted(target_) + ": it exists and is not a regular file");
  const fs::path dir = target_.has_parent_path() ? target_.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec))
    throw IoError("output directory " + quoted(dir) + " does not exist (for " + quoted(target) + ")");
  temp_ = make_temp_beside(target_);
  file_.open(temp_, std::ios::out | std::ios::trunc | std::ios::binary);
  if (!file_) {
    fs::remove(temp_, ec);
    throw IoError("cannot open " + quoted(temp_) + " for writing");
  }
}

OutputFile::~OutputFile() {
  if (committed_) return;
  file_.close();
  std::error_code ec;
  fs::remove(temp_, ec);
}

void OutputFile::check() const {
  if (!file_) throw IoError("write failed on " + quoted(target_) + " (disk full?)");
}

void OutputFile::finish() {
  if (!file_.is_open()) return;  // finished already
  file_.flush();
  check();
  file_.close();
  if (file_.fail()) throw IoError("closing " + quoted(target_) + " failed (disk full?)");
}

void OutputFile::publish() {
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) throw IoError("cannot rename " + quoted(temp_) + " to " + quoted(target_) + ": " + ec.message());
  committed_ = true;
}

std::ostream& OutputSet::open(const fs::path& target) {
  files_.push_back(std::make_unique<OutputFile>(target, inputs_));
  return files_.back()->out();
}

void OutputSet::commit() {
  // Every file written to the end first (a full disk shows in the last buffer's write), and
  // only then any renamed: a failure leaves none of the set.
  for (const auto& f : files_) f->finish();
  for (const auto& f : files_) f->publish();
}

std::string utf8_text(const std::string& s) {
  const std::string quoted = nlohmann::json(s).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return nlohmann::json::parse(quoted).get<std::string>();
}

void refuse_same_file(const fs::path& output, const std::vector<fs::path>& inputs) {
  std::error_code ec;
  if (!fs::exists(output, ec)) return;
  for (const auto& in : inputs)
    if (fs::exists(in, ec) && fs::equivalent(output, in, ec))
      throw InvalidArgument("the output " + quoted(output) + " is the input " + quoted(in) +
                            ": writing it would destroy what is read");
}

}  // namespace jamfam
