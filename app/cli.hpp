// The command layer's shared pieces (no CLI11 here: it costs ~5 s per translation unit).
// Only app/ parses arguments and paths. Exit codes (README): 0 ok; 1 `check` found a bad
// packing; 2 bad input; 3 `jam`: some seeds failed; 4 I/O error; 5 internal numeric failure.
#pragma once
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "enumerate.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/output_file.hpp"
#include "jamfam/statistics/stats.hpp"
#include "jamfam/storage/catalogue.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam::cli {
namespace fs = std::filesystem;

struct ExitError {
  int code;
  std::string message;
};

// Output to FILE (-o FILE) follows the output policy of base/output_file.hpp: written to a
// temporary file next to FILE, flushed line by line, renamed to FILE only when the run
// completes (an interrupted run never leaves a file that looks complete); devices, FIFOs and
// directories are refused. No -o, or -o -, is standard output; a write error there is exit 4.
class Output {
 public:
  explicit Output(const std::string& path) {
    if (path.empty() || path == "-") return;
    file_ = std::make_unique<OutputFile>(path);
  }
  void line(const std::string& s) {
    std::ostream& os = file_ ? file_->out() : std::cout;
    os << s << '\n';
    os.flush();
    if (!os)
      throw ExitError{4, "write failed on " +
                             (file_ ? "'" + file_->target().string() + "'" : std::string("standard output"))};
  }
  // Standard output needs nothing here: line() checks every line and main() the final flush.
  void commit() {
    if (file_) file_->commit();
  }

 private:
  std::unique_ptr<OutputFile> file_;
};

// An optional '-' and decimal digits, within long long (what an integer option may be given).
inline bool plain_integer(const std::string& s) {
  const std::size_t start = !s.empty() && s[0] == '-' ? 1 : 0;
  if (s.size() == start || s.find_first_not_of("0123456789", start) != std::string::npos) return false;
  errno = 0;
  (void)std::strtoll(s.c_str(), nullptr, 10);
  return errno != ERANGE;
}

inline std::vector<nlohmann::json> read_records(const std::string& path) {
  if (fs::is_directory(path)) throw ExitError{2, "'" + path + "' is a directory, not a packing file"};
  std::ifstream in(path);
  if (!in) throw ExitError{4, "cannot open '" + path + "' for reading"};
  return read_json_lines(in, path);
}

inline int record_dim(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("dim") || !j["dim"].is_number_integer())
    throw FormatError(where + ": field 'dim' missing or not an integer");
  const int d = j["dim"].get<int>();
  if (d != 2 && d != 3) throw FormatError(where + ": dim must be 2 or 3, got " + std::to_string(d));
  return d;
}

// --shard k/K (enumerate, trace): the pair, with 1 <= k <= K; anything else is refused.
inline std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  int k = 0, K = 0;
  try {
    // Digits only on both sides: std::stoi would also take " 1" and "+1" (but not "1 ").
    if (slash == std::string::npos || text.find_first_not_of("0123456789/") != std::string::npos)
      throw std::invalid_argument("not k/K");
    std::size_t u1 = 0, u2 = 0;
    k = std::stoi(text.substr(0, slash), &u1);
    K = std::stoi(text.substr(slash + 1), &u2);
    if (u1 != slash || u2 != text.size() - slash - 1) throw std::invalid_argument("junk");
  } catch (const std::exception&) {
    throw ExitError{2, "--shard must be k/K (e.g. 3/10), got '" + text + "'"};
  }
  if (K < 1 || k < 1 || k > K) throw ExitError{2, "--shard k/K needs 1 <= k <= K, got '" + text + "'"};
  return {k, K};
}

// --threads: omitted (kAllCores) means every core; a given value must be in [1, 256] (0 is
// refused, not read as "all": one rule for every command).
inline constexpr int kMaxThreads = 256;
inline constexpr int kAllCores = -1;
inline int default_threads() { return std::max(1u, std::thread::hardware_concurrency()); }
inline int resolve_threads(int t) {
  if (t == kAllCores) return default_threads();
  if (t < 1 || t > kMaxThreads)
    throw ExitError{2, "--threads must be in [1, 256] (omit it for all cores), got " + std::to_string(t)};
  return t;
}

// --dim on check and relax: 0 (not given) takes each record's own dim; a given one must be
// every record's (a mixed or mistaken file is refused before any work).
inline void require_record_dims(const std::vector<nlohmann::json>& recs, int dim, const std::string& path) {
  if (dim == 0) return;
  if (dim != 2 && dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(dim)};
  for (std::size_t k = 0; k < recs.size(); ++k) {
    const std::string where = path + ":" + std::to_string(k + 1);
    if (recs[k].is_object() && recs[k].contains("dim") && recs[k]["dim"].is_number_integer() &&
        recs[k]["dim"].get<int>() != dim)
      throw ExitError{2, where + ": the record has dim = " + std::to_string(recs[k]["dim"].get<int>()) +
                             ", but --dim " + std::to_string(dim) + " was given"};
  }
}

// "0.1,0.2" or "start:stop:step" (stop inclusive to 1e-9 of a step), or a mix separated by
// commas. Values are rounded to 12 decimals so that 0:0.5:0.1 gives 0.3, not
// 0.30000000000000004, every time (the catalogue matches gamma exactly).
inline std::string fmt_g(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

// A list of numbers "a,b,start:stop:step,..." for option `opt`, each in [lo, hi]; sorted, unique.
inline std::vector<double> parse_number_list(const std::string& spec, const std::string& opt, double lo,
                                             double hi) {
  std::vector<double> out;
  std::stringstream ss(spec);
  std::string item;
  auto num = [&](const std::string& t) {
    std::size_t used = 0;
    double v = NAN;
    try {
      v = std::stod(t, &used);
    } catch (...) {
      used = 0;
    }
    if (used != t.size() || !std::isfinite(v) || v < lo || v > hi)
      throw ExitError{2, opt + ": '" + t + "' is not a number in [" + fmt_g(lo) + ", " + fmt_g(hi) + "]"};
    return v;
  };
  // Rounded to 1e-12 so that 0.1 and 0.1000000000000001 are one gamma; + 0.0 stores -0 as 0
  // (a record's text must not depend on how the value was typed).
  auto canon = [](double v) { return std::round(v * 1e12) / 1e12 + 0.0; };
  // getline drops a trailing empty item: "0.1," is refused as ",0.1" is.
  if (!spec.empty() && spec.back() == ',') throw ExitError{2, opt + ": empty item in '" + spec + "'"};
  while (std::getline(ss, item, ',')) {
    if (item.empty()) throw ExitError{2, opt + ": empty item in '" + spec + "'"};
    const auto c1 = item.find(':');
    if (c1 == std::string::npos) {
      // A value is stored to 1e-12; one given finer would be stored as another (5e-13 as 1e-12).
      const double v = num(item);
      if (std::abs(canon(v) - v) > 1e-13 * std::max(1.0, std::abs(v)))
        throw ExitError{2, opt + ": '" + item + "' has more than 12 decimals (values are stored to 1e-12)"};
      out.push_back(canon(v));
      continue;
    }
    const auto c2 = item.find(':', c1 + 1);
    if (c2 == std::string::npos) throw ExitError{2, opt + ": a grid is start:stop:step, got '" + item + "'"};
    const double a = num(item.substr(0, c1)), b = num(item.substr(c1 + 1, c2 - c1 - 1)),
                 st = num(item.substr(c2 + 1));
    if (!(st > 0) || b < a)
      throw ExitError{2, opt + ": grid '" + item + "' needs step > 0 and stop >= start"};
    const double n = std::floor((b - a) / st + 1e-9);
    if (n > 1e5) throw ExitError{2, opt + ": grid '" + item + "' has more than 1e5 values"};
    for (long k = 0; k <= static_cast<long>(n); ++k) out.push_back(canon(a + k * st));
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  if (out.empty()) throw ExitError{2, opt + ": no values in '" + spec + "'"};
  return out;
}

inline std::vector<double> parse_gammas(const std::string& spec) {
  return parse_number_list(spec, "--gamma", -kMaxAbsGamma, kMaxAbsGamma);
}

inline std::pair<std::uint64_t, std::uint64_t> parse_seed_range(const std::string& spec) {
  const auto c = spec.find(':');
  auto num = [&](const std::string& t) -> long long {
    std::size_t used = 0;
    long long v = -1;
    try {
      v = std::stoll(t, &used);
    } catch (...) {
      used = 0;
    }
    if (used != t.size() || v < 0) throw ExitError{2, "--seeds: '" + t + "' is not a seed in [0, 2^63)"};
    return v;
  };
  if (c == std::string::npos) throw ExitError{2, "--seeds must be A:B (seeds A ... B-1), got '" + spec + "'"};
  const long long a = num(spec.substr(0, c)), b = num(spec.substr(c + 1));
  if (b <= a) throw ExitError{2, "--seeds A:B needs B > A, got '" + spec + "'"};
  return {static_cast<std::uint64_t>(a), static_cast<std::uint64_t>(b)};
}

// Progress: a bar with rate and ETA on a terminal, plain lines every 10 s otherwise.
class Progress {
 public:
  explicit Progress(bool quiet) : tty_(isatty(fileno(stderr)) != 0), quiet_(quiet) {}
  void operator()(const EnumerateProgress& p) {
    if (quiet_) return;
    const double rate = p.elapsed_s > 0 ? p.done / p.elapsed_s : 0.0;
    const double eta = rate > 0 ? (p.total - p.done) / rate : 0.0;
    const double frac = p.total > 0 ? static_cast<double>(p.done) / p.total : 1.0;
    if (tty_) {
      const int w = 30, fill = static_cast<int>(frac * w);
      std::fprintf(stderr, "\r[%s%s] %5.1f%% %ld/%ld  %.0f seeds/s  ETA %.0fs  certified %ld failed %ld ",
                   std::string(fill, '#').c_str(), std::string(w - fill, '.').c_str(), 100 * frac, p.done,
                   p.total, rate, eta, p.certified, p.failed);
      if (p.done == p.total) std::fprintf(stderr, "\n");
    } else if (p.elapsed_s - last_ >= 10.0 || p.done == p.total) {
      last_ = p.elapsed_s;
      std::fprintf(stderr, "progress: %ld/%ld (%.1f%%) %.0f seeds/s ETA %.0fs certified %ld failed %ld\n",
                   p.done, p.total, 100 * frac, rate, eta, p.certified, p.failed);
    }
  }

 private:
  bool tty_, quiet_;
  double last_ = -1e9;
};

// Draw the figures of a tables directory with scripts/<name> (matplotlib), found by walking
// up from the executable (build/jamfam -> scripts/).
inline void run_plot_script(const std::string& name, const std::string& outdir, int N, int dim) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  fs::path script;
  for (fs::path d = exe.parent_path(); !d.empty() && d != d.root_path(); d = d.parent_path())
    if (fs::exists(d / "scripts" / name)) {
      script = d / "scripts" / name;
      break;
    }
  if (script.empty() || !fs::exists("/usr/bin/python3"))
    throw ExitError{4, "tables written, but no figures: scripts/" + name +
                           " or /usr/bin/python3 not found (run scripts/install-deps.sh, or use --no-plot)"};
  // The title names the system when there is one (N > 0); theory tables span several N.
  const std::string title =
      N > 0 ? " --title 'N = " + std::to_string(N) + (dim == 3 ? " spheres" : "") + "'" : "";
  const std::string cmd = "/usr/bin/python3 '" + script.string() + "' '" + outdir + "'" + title;
  if (std::system(cmd.c_str()) != 0) throw ExitError{4, "the plotting script failed: " + cmd};
}

// --dim on the commands that read a catalogue: 0 (not given) takes the catalogue's own
// dimension; a given one must match it.
inline void require_dim(const Catalogue& cat, int dim, const std::string& catalogue) {
  if (cat.has_legacy_3d_keys())
    std::fprintf(stderr,
                 "warning: catalogue '%s' holds 3D keys of an older jamfam (k2): its mirror check compares "
                 "them with current (k3) keys and finds no partners\n",
                 catalogue.c_str());
  if (dim == 0) return;
  if (dim != 2 && dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(dim)};
  if (cat.dim() != dim)
    throw ExitError{2, "catalogue '" + catalogue + "' holds dim = " + std::to_string(cat.dim()) +
                           " packings, but --dim " + std::to_string(dim) + " was given"};
}

// The per-gamma table of a catalogue: seeds, failures, distinct packings (of them
// hyperstatic), Chao1, coverage (isostatic and hyperstatic packings together).
inline void print_catalogue_summary(const Catalogue& cat) {
  std::fprintf(stderr, "%10s %8s %8s %9s %9s %9s %9s\n", "gamma", "seeds", "failed", "distinct", "hyper",
               "Chao1", "coverage");
  std::map<double, long> fails;
  for (const auto& f : cat.failures()) ++fails[f.gamma];
  for (double g : cat.gammas()) {
    std::vector<long> h;
    long hyper = 0;
    for (const auto& p : cat.packings(g)) {
      h.push_back(p.hits);
      hyper += p.hyperstatic ? 1 : 0;
    }
    const Coverage c = coverage(h);
    std::fprintf(stderr, "%10.6g %8ld %8ld %9ld %9ld %9.1f %9.4f\n", g, c.seeds + fails[g], fails[g],
                 c.distinct, hyper, c.chao1, c.good_turing);
  }
}

}  // namespace jamfam::cli
