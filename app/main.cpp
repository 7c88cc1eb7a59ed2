// jamfam: the command-line front end. The only place that parses arguments and paths; it
// calls the library and maps its typed errors to messages and exit codes:
//   0 success; 1 `check` found a packing that is not certified or disagrees with its record;
//   2 bad input (arguments, file contents); 3 `jam`: some seeds did not give a certified
//   packing (each is reported on stderr); 4 I/O error; 5 internal numeric failure.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <limits>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "catalogue_stats.hpp"
#include "ensemble.hpp"
#include "enumerate.hpp"
#include "family_tables.hpp"
#include "jamfam/catalogue.hpp"
#include "jamfam/check.hpp"
#include "jamfam/errors.hpp"
#include "jamfam/export.hpp"
#include "jamfam/model.hpp"
#include "jamfam/network_key.hpp"
#include "jamfam/onset_finder.hpp"
#include "jamfam/packing.hpp"
#include "jamfam/parallel.hpp"
#include "jamfam/protocol.hpp"
#include "jamfam/stats.hpp"
#include "theory_tables.hpp"
#include "trace.hpp"

namespace fs = std::filesystem;
using namespace jamfam;

namespace {

struct ExitError {
  int code;
  std::string message;
};

// Output to FILE goes to FILE.part, flushed line by line, renamed to FILE only when the run
// completes: an interrupted run never leaves a file that looks complete.
class Output {
 public:
  explicit Output(const std::string& path) : path_(path) {
    if (path_.empty() || path_ == "-") return;
    const fs::path p(path_);
    const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    if (!fs::is_directory(dir))
      throw ExitError{4, "output directory '" + dir.string() + "' does not exist (for -o " + path_ + ")"};
    part_ = path_ + ".part";
    file_.open(part_, std::ios::out | std::ios::trunc);
    if (!file_) throw ExitError{4, "cannot open '" + part_ + "' for writing"};
  }
  void line(const std::string& s) {
    std::ostream& os = part_.empty() ? std::cout : file_;
    os << s << '\n';
    os.flush();
    if (!os) throw ExitError{4, "write failed on '" + (part_.empty() ? "stdout" : part_) + "'"};
  }
  void commit() {
    if (part_.empty()) return;
    file_.close();
    std::error_code ec;
    fs::rename(part_, path_, ec);
    if (ec) throw ExitError{4, "cannot rename '" + part_ + "' to '" + path_ + "': " + ec.message()};
  }

 private:
  std::string path_, part_;
  std::ofstream file_;
};

std::vector<nlohmann::json> read_records(const std::string& path) {
  if (fs::is_directory(path)) throw ExitError{2, "'" + path + "' is a directory, not a packing file"};
  std::ifstream in(path);
  if (!in) throw ExitError{4, "cannot open '" + path + "' for reading"};
  return read_json_lines(in, path);
}

int record_dim(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("dim") || !j["dim"].is_number_integer())
    throw FormatError(where + ": field 'dim' missing or not an integer");
  const int d = j["dim"].get<int>();
  if (d != 2 && d != 3) throw FormatError(where + ": dim must be 2 or 3, got " + std::to_string(d));
  return d;
}

constexpr int kMaxThreads = 256;
int resolve_threads(int t) {
  if (t < 0 || t > kMaxThreads) throw ExitError{2, "--threads must be in [1, 256], got " + std::to_string(t)};
  return t;
}
int default_threads() { return std::max(1u, std::thread::hardware_concurrency()); }

// ---------------- jam ----------------
struct JamArgs {
  int n = 0;
  double gamma = 0.0;
  long long seed = 0;
  long long count = 1;
  std::string out;
  int threads = 0;
  std::string finish = "fast";
  double phi0 = Protocol1Params{}.phi0;
  double dphi = Protocol1Params{}.dphi0;
  bool trace = false;
  bool quiet = false;
  int dim = 2;
};

template <int D>
int cmd_jam_d(const JamArgs& a);

int cmd_jam(const JamArgs& a) {
  if (a.dim != 2 && a.dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(a.dim)};
  return a.dim == 2 ? cmd_jam_d<2>(a) : cmd_jam_d<3>(a);
}

// Spheres (D = 3): the cell of physics.md sec. 1 with a3 = (0, 0, L), isostatic count
// 3 N' - 2, rattlers with fewer than 4 contacts; the packing format carries 3-vectors.
template <int D>
int cmd_jam_d(const JamArgs& a) {
  if (a.n < 2 || a.n % 2 != 0)
    throw ExitError{2, "--n must be even and >= 2 (50/50 bidisperse), got " + std::to_string(a.n)};
  if (a.n > 1024)
    throw ExitError{
        2, "--n " + std::to_string(a.n) + " is too large: the all-images pair search supports N <= 1024"};
  if (!std::isfinite(a.gamma) || std::abs(a.gamma) > kMaxAbsGamma)
    throw ExitError{
        2,
        "--gamma must be a finite number with |gamma| <= 1e3 (the lattice has period 1 in gamma: reduce it)"};
  if (a.seed < 0) throw ExitError{2, "--seed must be >= 0, got " + std::to_string(a.seed)};
  if (a.count < 1 || a.count > 100'000'000)
    throw ExitError{2, "--count must be in [1, 1e8], got " + std::to_string(a.count)};
  if (a.seed > std::numeric_limits<long long>::max() - a.count)
    throw ExitError{2, "--seed + --count overflows the seed range [0, 2^63)"};
  if (a.threads < 0 || a.threads > kMaxThreads) throw ExitError{2, "--threads must be in [1, 256]"};
  Protocol1Params p;
  const bool ipopt = a.finish == "ipopt";
  if (a.finish == "fast" || ipopt)
    p.finish = Finish::Fast;
  else if (a.finish == "bisection")
    p.finish = Finish::Bisection;
  else
    throw ExitError{2, "--finish must be 'fast', 'bisection' or 'ipopt', got '" + a.finish + "'"};
  p.phi0 = a.phi0;
  p.dphi0 = a.dphi;
  p.validate();
  OnsetFinderParams fp;
  fp.method = OnsetMethod::Ipopt;
  fp.protocol = p;
  nlohmann::json params = to_json(p);
  if (ipopt)
    params["ipopt"] = {{"tol", fp.ipopt.tol},
                       {"max_iterations", fp.ipopt.max_iterations},
                       {"phi_target", fp.ipopt.phi_target},
                       {"box", fp.ipopt.box},
                       {"max_rounds", fp.ipopt.max_rounds},
                       {"contact_gap", fp.ipopt.contact_gap},
                       {"mu_init", fp.ipopt.mu_init},
                       {"bound_push", fp.ipopt.bound_push}};
  const int threads = a.threads > 0 ? a.threads : default_threads();
  Output out(a.out);
  long failed = 0, certified = 0;
  double cpu_total = 0.0;
  std::mutex cpu_mu;
  run_ordered(
      a.count, threads,
      [&](long k) -> std::string {
        const auto seed = static_cast<std::uint64_t>(a.seed + k);
        const auto t0 = std::chrono::steady_clock::now();
        Protocol1Result<D> r;
        if (ipopt) {  // the NLP from the same random start (onset_finder.hpp)
          auto q = find_onset<D>(a.n, a.gamma, seed, fp);
          r.certified = q.status == OnsetStatus::Certified;
          r.failure = q.reason;
          r.onset = std::move(q.onset);
          r.phi_fire = q.phi_estimate;
        } else {
          r = protocol1<D>(a.n, a.gamma, seed, p);
        }
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        {
          std::lock_guard<std::mutex> lock(cpu_mu);
          cpu_total += ms;
        }
        if (!r.certified) return "F" + std::to_string(seed) + "\t" + r.failure;
        Provenance prov{seed, ipopt ? "nlp-max-phi" : "protocol1",
                        ipopt                      ? "ipopt+newton"
                        : p.finish == Finish::Fast ? "fire+fast+newton"
                                                   : "fire+bisection+newton",
                        params, JAMFAM_VERSION};
        Packing<D> pk;
        try {
          pk = make_packing(r.onset, prov);
        } catch (const NumericError& e) {  // e.g. a crystal whose key cannot be computed
          return "F" + std::to_string(seed) + "\t" + e.what();
        }
        pk.extra["protocol_stats"] = {{"minimisations", r.minimisations},
                                      {"fire_iterations", r.fire_iterations},
                                      {"newton_iterations", r.newton_first.iterations},
                                      {"phi_fire", r.phi_fire},
                                      {"v_per_n_fire", r.v_fire}};
        if (a.trace) {
          nlohmann::json steps = nlohmann::json::array();
          for (const auto& s : r.steps) steps.push_back({s.phi, s.dphi, s.v_per_n, s.l, s.fire_iterations});
          pk.extra["trajectory"] = {{"columns", {"phi", "dphi", "v_per_n", "l", "fire_iterations"}},
                                    {"steps", steps}};
        }
        char summary[512];
        std::snprintf(
            summary, sizeof summary,
            "seed %llu: phi_J = %.15f  Nc = %d  N' = %d  rattlers = %d  tau/P = %.4f  key %s  (%.1f ms)",
            static_cast<unsigned long long>(seed), pk.phi, pk.cert.n_contacts, pk.cert.n_backbone,
            static_cast<int>(pk.rattlers.size()), pk.tau_over_p, key_digest(pk.network_key).c_str(), ms);
        return "C" + std::string(summary) + "\n" + to_json(pk).dump();
      },
      [&](long, const std::string& r) {
        if (r[0] == 'F') {
          ++failed;
          const auto tab = r.find('\t');
          std::cerr << "seed " << r.substr(1, tab - 1) << ": FAILED: " << r.substr(tab + 1) << '\n';
          return;
        }
        ++certified;
        const auto nl = r.find('\n');
        if (!a.quiet) std::cerr << r.substr(1, nl - 1) << '\n';
        out.line(r.substr(nl + 1));
      });
  out.commit();
  std::fprintf(stderr,
               "jam%s: N = %d, gamma = %g: %ld/%lld certified, %ld failed; %.2f ms per packing (wall, summed "
               "over threads)\n",
               D == 3 ? " (3D)" : "", a.n, a.gamma, certified, a.count, failed,
               cpu_total / static_cast<double>(a.count));
  return failed > 0 ? 3 : 0;
}

// ---------------- check ----------------
// --dim on check and relax: 0 (not given) takes each record's own dim; a given one must be
// every record's (a mixed or mistaken file is refused before any work).
void require_record_dims(const std::vector<nlohmann::json>& recs, int dim, const std::string& path) {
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

int cmd_check(const std::string& path, int threads, int dim) {
  const auto recs = read_records(path);
  require_record_dims(recs, dim, path);
  long bad = 0;
  run_ordered(
      static_cast<long>(recs.size()), resolve_threads(threads) > 0 ? threads : default_threads(),
      [&](long k) -> std::string {
        const std::string where = path + ":" + std::to_string(k + 1);
        CheckReport rep;
        try {
          rep = record_dim(recs[k], where) == 2 ? check_packing<2>(recs[k]) : check_packing<3>(recs[k]);
        } catch (const FormatError& e) {
          return "FAIL " + where + ": unreadable record: " + e.what();
        } catch (const InvalidArgument& e) {
          return "FAIL " + where + ": " + e.what();
        }
        char buf[256];
        std::snprintf(buf, sizeof buf, "%s %s: phi_J = %.15f key %s", rep.ok ? "OK  " : "FAIL", where.c_str(),
                      rep.phi, rep.network_key.empty() ? "-" : key_digest(rep.network_key).c_str());
        std::string line = buf;
        for (const auto& pr : rep.problems) line += "\n      " + pr;
        return line;
      },
      [&](long, const std::string& line) {
        if (line.rfind("FAIL", 0) == 0) ++bad;
        std::cout << line << '\n';
      });
  std::cout << "check: " << recs.size() - bad << "/" << recs.size() << " certified and consistent\n";
  return bad > 0 ? 1 : 0;
}

// ---------------- relax ----------------
template <int D>
std::string relax_record(const nlohmann::json& rec, const FireParams& fp) {
  Packing<D> pk = relaxed_packing(configuration_from_json<D>(rec), fp, Protocol1Params{}.skin);
  if (rec.contains("provenance") && rec["provenance"].is_object() && rec["provenance"].contains("seed") &&
      rec["provenance"]["seed"].is_number_unsigned())
    pk.prov.seed = rec["provenance"]["seed"].get<std::uint64_t>();
  return to_json(pk).dump();
}

int cmd_relax(const std::string& path, const std::string& outpath, int threads, int dim) {
  const auto recs = read_records(path);
  require_record_dims(recs, dim, path);
  FireParams fp;
  Output out(outpath);
  long bad = 0;
  run_ordered(
      static_cast<long>(recs.size()), resolve_threads(threads) > 0 ? threads : default_threads(),
      [&](long k) -> std::string {
        const std::string where = path + ":" + std::to_string(k + 1);
        try {
          return "R" + (record_dim(recs[k], where) == 2 ? relax_record<2>(recs[k], fp)
                                                        : relax_record<3>(recs[k], fp));
        } catch (const FormatError& e) {
          return "F" + where + ": unreadable record: " + e.what();
        }
      },
      [&](long, const std::string& r) {
        if (r[0] == 'F') {
          ++bad;
          std::cerr << r.substr(1) << '\n';
        } else {
          out.line(r.substr(1));
        }
      });
  if (bad > 0)
    throw ExitError{
        2, std::to_string(bad) + " record(s) of '" + path + "' could not be read; no output written"};
  out.commit();
  return 0;
}

// ---------------- enumerate / merge / stats / export ----------------

// "0.1,0.2" or "start:stop:step" (stop inclusive to 1e-9 of a step), or a mix separated by
// commas. Values are rounded to 12 decimals so that 0:0.5:0.1 gives 0.3, not
// 0.30000000000000004, every time (the catalogue matches gamma exactly).
std::string fmt_g(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

// A list of numbers "a,b,start:stop:step,..." for option `opt`, each in [lo, hi]; sorted, unique.
std::vector<double> parse_number_list(const std::string& spec, const std::string& opt, double lo, double hi) {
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
  auto canon = [](double v) { return std::round(v * 1e12) / 1e12; };
  while (std::getline(ss, item, ',')) {
    if (item.empty()) throw ExitError{2, opt + ": empty item in '" + spec + "'"};
    const auto c1 = item.find(':');
    if (c1 == std::string::npos) {
      out.push_back(canon(num(item)));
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

std::vector<double> parse_gammas(const std::string& spec) {
  return parse_number_list(spec, "--gamma", -kMaxAbsGamma, kMaxAbsGamma);
}

std::pair<std::uint64_t, std::uint64_t> parse_seed_range(const std::string& spec) {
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

struct EnumArgs {
  int n = 0;
  std::string gamma, seeds, catalogue, shard = "1/1", finish = "fast";
  int threads = 0;
  bool quiet = false;
  int dim = 2;
};

void print_catalogue_summary(const Catalogue& cat) {
  std::fprintf(stderr, "%10s %8s %8s %9s %9s %9s\n", "gamma", "seeds", "failed", "distinct", "Chao1",
               "coverage");
  std::map<double, long> fails;
  for (const auto& f : cat.failures()) ++fails[f.gamma];
  for (double g : cat.gammas()) {
    std::vector<long> h;
    for (const auto& p : cat.packings(g)) h.push_back(p.hits);
    const Coverage c = coverage(h);
    std::fprintf(stderr, "%10.6g %8ld %8ld %9ld %9.1f %9.4f\n", g, c.seeds + fails[g], fails[g], c.distinct,
                 c.chao1, c.good_turing);
  }
}

int cmd_enumerate(const EnumArgs& a) {
  EnumerateParams p;
  if (a.n < 2 || a.n % 2) throw ExitError{2, "--n must be even and >= 2, got " + std::to_string(a.n)};
  if (a.n > 1024) throw ExitError{2, "--n " + std::to_string(a.n) + " is too large (N <= 1024)"};
  p.N = a.n;
  p.gammas = parse_gammas(a.gamma);
  std::tie(p.seed_lo, p.seed_hi) = parse_seed_range(a.seeds);
  const auto slash = a.shard.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t u1 = 0, u2 = 0;
    p.shard = std::stoi(a.shard.substr(0, slash), &u1);
    p.shards = std::stoi(a.shard.substr(slash + 1), &u2);
    if (u1 != slash || u2 != a.shard.size() - slash - 1) throw std::invalid_argument("junk");
  } catch (const std::exception&) {
    throw ExitError{2, "--shard must be k/K (e.g. 3/10), got '" + a.shard + "'"};
  }
  if (p.shards < 1 || p.shard < 1 || p.shard > p.shards)
    throw ExitError{2, "--shard k/K needs 1 <= k <= K, got '" + a.shard + "'"};
  p.threads = resolve_threads(a.threads) > 0 ? a.threads : default_threads();
  if (a.finish == "fast")
    p.protocol.finish = Finish::Fast;
  else if (a.finish == "bisection")
    p.protocol.finish = Finish::Bisection;
  else
    throw ExitError{2, "--finish must be 'fast' or 'bisection', got '" + a.finish + "'"};
  p.validate();
  const fs::path cp(a.catalogue);
  if (cp.has_parent_path() && !fs::is_directory(cp.parent_path()))
    throw ExitError{4, "catalogue directory '" + cp.parent_path().string() + "' does not exist"};
  if (a.dim != 2 && a.dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(a.dim)};
  p.dim = a.dim;
  Catalogue cat = Catalogue::open(a.catalogue, a.dim, p.N, true);
  nlohmann::json gl = p.gammas;
  const auto [lo, hi] = p.shard_range();
  const long run = cat.begin_run({{"command", "enumerate"},
                                  {"N", p.N},
                                  {"gammas", gl},
                                  {"seeds", {p.seed_lo, p.seed_hi}},
                                  {"shard", a.shard},
                                  {"shard_seeds", {lo, hi}},
                                  {"threads", p.threads},
                                  {"protocol", to_json(p.protocol)},
                                  {"version", JAMFAM_VERSION}});
  Progress prog(a.quiet);
  const auto sum = enumerate(cat, p, [&](const EnumerateProgress& e) { prog(e); });
  cat.end_run(run, {{"done", sum.progress.done},
                    {"skipped", sum.progress.skipped},
                    {"certified", sum.progress.certified},
                    {"failed", sum.progress.failed},
                    {"elapsed_s", sum.progress.elapsed_s},
                    {"insert_s", sum.insert_seconds},
                    {"batches", sum.batches}});
  std::fprintf(stderr,
               "enumerate: N = %d, %zu gamma values, shard %s seeds [%llu, %llu): %ld run (%ld already in "
               "the catalogue), "
               "%ld certified, %ld failed in %.1f s wall (%.2f s in %ld insert transactions)\n",
               p.N, p.gammas.size(), a.shard.c_str(), static_cast<unsigned long long>(lo),
               static_cast<unsigned long long>(hi), sum.progress.done, sum.progress.skipped,
               sum.progress.certified, sum.progress.failed, sum.progress.elapsed_s, sum.insert_seconds,
               sum.batches);
  if (!a.quiet) print_catalogue_summary(cat);
  return 0;
}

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

// Draw the figures of a tables directory with scripts/<name> (matplotlib), found by walking
// up from the executable (build/jamfam -> scripts/).
void run_plot_script(const std::string& name, const std::string& outdir, int N, int dim) {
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
void require_dim(const Catalogue& cat, int dim, const std::string& catalogue) {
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

int cmd_stats(const std::string& catalogue, std::string outdir, int phi_bins, bool plot, int dim) {
  if (!fs::exists(catalogue)) throw ExitError{4, "catalogue '" + catalogue + "' does not exist"};
  const Catalogue cat = Catalogue::open_read_only(catalogue);
  require_dim(cat, dim, catalogue);
  if (outdir.empty()) outdir = (fs::path("results") / "stats" / fs::path(catalogue).stem()).string();
  if (outdir.find('\'') != std::string::npos)
    throw ExitError{2, "--out: a directory name with a quote is not supported"};
  StatsOptions opt;
  opt.phi_bins = phi_bins;
  const auto s = write_stats(cat, outdir, opt);
  print_catalogue_summary(cat);
  const auto& gi = s["gamma_independence"];
  std::fprintf(stderr,
               "gamma independence of the density of distinct packings: chi2 = %.3f, dof = %d, p = %.3g (%d "
               "phi bins)\n",
               gi["chi2"].get<double>(), gi["dof"].get<int>(), gi["p"].get<double>(),
               gi["phi_bins"].get<int>());
  const auto& m = s["mirror"];
  std::fprintf(stderr,
               "mirror check: %zu gamma pairs, %ld packings without a mirror partner, max |dphi_J| = %.2e\n",
               m["pairs"].size(), m["unmatched"].get<long>(), m["max_abs_dphi"].get<double>());
  std::ofstream(fs::path(outdir) / "summary.json") << s.dump(2) << '\n';
  std::fprintf(stderr, "stats: CSV tables and summary.json in %s\n", outdir.c_str());
  if (plot) run_plot_script("plot_stats.py", outdir, cat.N(), cat.dim());
  return 0;
}

int cmd_export(const std::string& catalogue, const std::string& format, const std::string& gamma_s,
               const std::string& key, const std::string& outpath, int dim) {
  if (!fs::exists(catalogue)) throw ExitError{4, "catalogue '" + catalogue + "' does not exist"};
  if (format != "jsonl" && format != "csv" && format != "xyz")
    throw ExitError{2, "--format must be jsonl, csv or xyz, got '" + format + "'"};
  const Catalogue cat = Catalogue::open_read_only(catalogue);
  require_dim(cat, dim, catalogue);
  std::optional<double> gamma;
  if (!gamma_s.empty()) {
    const auto g = parse_gammas(gamma_s);
    if (g.size() != 1) throw ExitError{2, "--gamma for export takes one value"};
    gamma = g.front();
  }
  const auto rows = cat.packings(gamma, key);
  Output out(outpath);
  if (format == "csv")
    out.line("gamma,packing_id,key_digest,phi,hits,first_seed,tau_over_p,sxy_over_p,flagged,network_key");
  for (const auto& p : rows) {
    if (format == "jsonl") {
      out.line(p.record);
    } else if (format == "csv") {
      char buf[256];
      std::snprintf(buf, sizeof buf, "%.17g,%ld,%s,%.17g,%ld,%llu,%.17g,%.17g,%d,", p.gamma, p.id,
                    key_digest(p.network_key).c_str(), p.phi, p.hits,
                    static_cast<unsigned long long>(p.first_seed), p.tau_over_p, p.sxy_over_p,
                    p.flagged ? 1 : 0);
      out.line(buf + ("\"" + p.network_key + "\""));  // keys contain commas: quoted
    } else {
      std::string frame = extxyz_frame(nlohmann::json::parse(p.record));
      frame.pop_back();  // Output::line adds the newline
      out.line(frame);
    }
  }
  out.commit();
  std::fprintf(stderr, "export: %zu packings as %s\n", rows.size(), format.c_str());
  return 0;
}

int cmd_trace(const std::string& catalogue, double max_step, bool quiet, int dim) {
  if (!fs::exists(catalogue)) throw ExitError{4, "catalogue '" + catalogue + "' does not exist"};
  require_dim(Catalogue::open_read_only(catalogue), dim, catalogue);  // before anything is written
  Catalogue cat = Catalogue::open(catalogue, 0, 0, false);
  TraceParams p;
  if (max_step > 0) {
    p.continuation.max_step = max_step;
    p.continuation.initial_step = std::min(p.continuation.initial_step, max_step);
  }
  p.validate();
  const bool tty = isatty(fileno(stderr)) != 0;
  double last = -1e9;
  const auto r = trace_catalogue(cat, p, [&](const TraceProgress& t) {
    if (quiet) return;
    const double rate = t.elapsed_s > 0 ? t.families / t.elapsed_s : 0.0;
    if (tty) {
      std::fprintf(stderr, "\rtrace: %ld families, %ld/%ld packings on a family, %.0f families/s   ",
                   t.families, t.seeds_done, t.seeds_total, rate);
    } else if (t.elapsed_s - last >= 10.0) {
      last = t.elapsed_s;
      std::fprintf(stderr, "trace: %ld families, %ld/%ld packings on a family\n", t.families, t.seeds_done,
                   t.seeds_total);
    }
  });
  if (tty && !quiet) std::fprintf(stderr, "\n");
  std::fprintf(stderr,
               "trace: %ld new families (%ld catalogued packings on them, %ld with a failure end or a trace "
               "error) in %.2f s\n",
               r.families, r.members, r.failures, r.elapsed_s);
  return 0;
}

int cmd_families(const std::string& catalogue, std::string outdir, const std::string& csvdir, bool plot,
                 int dim) {
  if (!fs::exists(catalogue)) throw ExitError{4, "catalogue '" + catalogue + "' does not exist"};
  const Catalogue cat = Catalogue::open_read_only(catalogue);
  require_dim(cat, dim, catalogue);
  if (outdir.empty()) outdir = (fs::path("results") / "families" / fs::path(catalogue).stem()).string();
  if (outdir.find('\'') != std::string::npos)
    throw ExitError{2, "--out: a directory name with a quote is not supported"};
  const auto s = write_family_tables(cat, outdir);
  if (!csvdir.empty()) {
    fs::create_directories(csvdir);
    for (const char* f : {"families.csv", "points.csv"})
      fs::copy_file(fs::path(outdir) / f, fs::path(csvdir) / f, fs::copy_options::overwrite_existing);
  }
  std::ofstream(fs::path(outdir) / "summary.json") << s.dump(2) << '\n';
  std::fprintf(stderr, "families: %zu families; end types %s; mirror check %s\n",
               s["families"].get<std::size_t>(), s["end_types"].dump().c_str(), s["mirror"].dump().c_str());
  if (s.contains("paper_family"))
    std::fprintf(stderr, "paper family (N = 6): %s\n", s["paper_family"].dump().c_str());
  if (plot) run_plot_script("plot_families.py", outdir, cat.N(), cat.dim());
  return 0;
}

// ---------------- shear (protocol 2) ----------------
struct ShearArgs {
  int n = 0;
  double phi = 0.0, dgamma = 1e-3, gamma_max = 2.0;
  long long seed = 0, count = 1;
  int threads = 0;
  std::string out;
  bool pure = false;
  int dim = 2;
};

template <int D>
int cmd_shear_d(const ShearArgs& a);

int cmd_shear(const ShearArgs& a) {
  if (a.dim != 2 && a.dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(a.dim)};
  return a.dim == 2 ? cmd_shear_d<2>(a) : cmd_shear_d<3>(a);
}

template <int D>
int cmd_shear_d(const ShearArgs& a) {
  if (a.n < 2 || a.n % 2 != 0) throw ExitError{2, "--n must be even and >= 2, got " + std::to_string(a.n)};
  if (a.n > 1024) throw ExitError{2, "--n " + std::to_string(a.n) + " is too large (N <= 1024)"};
  if (!std::isfinite(a.phi)) throw ExitError{2, "--phi must be a finite number"};
  if (a.seed < 0) throw ExitError{2, "--seed must be >= 0, got " + std::to_string(a.seed)};
  if (a.count < 1 || a.count > 100'000'000) throw ExitError{2, "--count must be in [1, 1e8]"};
  if (a.seed > std::numeric_limits<long long>::max() - a.count)
    throw ExitError{2, "--seed + --count overflows"};
  Protocol2Params p;
  p.dgamma = a.dgamma;
  p.gamma_max = a.gamma_max;
  if (a.pure) p.deformation = Deformation::PureShear;
  p.validate();
  if (!(a.phi > p.compression.phi0 && a.phi < 1.0))
    throw ExitError{2, "--phi must be in (phi0 = " + std::to_string(p.compression.phi0) + ", 1)"};
  const nlohmann::json params = params_to_json(p);
  Output out(a.out);
  long jammed = 0, censored = 0, by_compression = 0, failed = 0;
  run_ordered(
      a.count, resolve_threads(a.threads) > 0 ? a.threads : default_threads(),
      [&](long k) -> std::string {
        const auto seed = static_cast<std::uint64_t>(a.seed + k);
        auto r = protocol2<D>(a.n, a.phi, seed, p);
        std::string head = std::to_string(seed) + "\t" + to_string(r.status) + "\t";
        if (r.status != Protocol2Status::Jammed)
          return "S" + head + (r.status == Protocol2Status::Failed ? r.failure : "");
        Packing<D> pk;
        try {
          pk = make_packing(r.onset, Provenance{seed, a.pure ? "protocol3" : "protocol2",
                                                "fire+shear-bisection+newton", params, JAMFAM_VERSION});
        } catch (const NumericError& e) {
          return "S" + std::to_string(seed) + "\tfailed\t" + e.what();
        }
        nlohmann::json l2 = nlohmann::json::array();
        for (const auto& st : r.shear_steps) l2.push_back({st.phi, st.dphi, st.v_per_n, st.l});
        pk.extra["protocol2"] = {
            {"phi_target", a.phi},
            {"gamma_j", r.gamma_j},
            {"shear_steps", {{"columns", {"gamma", "dgamma", "v_per_n", "l2"}}, {"steps", l2}}}};
        char buf[200];
        std::snprintf(buf, sizeof buf, "gamma_j = %.12f phi_J = %.15f", r.gamma_j, pk.phi);
        return "J" + head + buf + "\n" + to_json(pk).dump();
      },
      [&](long, const std::string& r) {
        const auto nl = r.find('\n');
        const std::string line = r.substr(1, nl == std::string::npos ? std::string::npos : nl - 1);
        std::string shown = line;
        std::replace(shown.begin(), shown.end(), '\t', ' ');
        std::cerr << "seed " << shown << '\n';
        if (r[0] == 'J') {
          ++jammed;
          out.line(r.substr(nl + 1));
        } else if (line.find("\tnot-jammed-by-gamma-max") != std::string::npos ||
                   line.find("\tnot-jammed-before-self-image") != std::string::npos) {
          ++censored;
        } else if (line.find("\tjammed-by-compression") != std::string::npos) {
          ++by_compression;
        } else {
          ++failed;
        }
      });
  out.commit();
  std::fprintf(stderr,
               "shear: N = %d, phi = %g: %ld jammed by shear, %ld jammed by compression, %ld not jammed by "
               "gamma_max = %g (censored), %ld failed\n",
               a.n, a.phi, jammed, by_compression, censored, a.gamma_max, failed);
  return failed > 0 ? 3 : 0;
}

// ---------------- ensemble (protocol 1 and protocol 2 statistics) ----------------
struct EnsembleArgs {
  int n = 0;
  std::string seeds, gamma, phi, out;
  double dgamma = 1e-3, gamma_max = 2.0;
  int threads = 0;
  bool quiet = false, pure = false;
  int dim = 2;
};

int cmd_ensemble(const EnsembleArgs& a) {
  if (a.n < 2 || a.n % 2 != 0) throw ExitError{2, "--n must be even and >= 2, got " + std::to_string(a.n)};
  if (a.n > 1024) throw ExitError{2, "--n " + std::to_string(a.n) + " is too large (N <= 1024)"};
  if (a.dim != 2 && a.dim != 3) throw ExitError{2, "--dim must be 2 or 3, got " + std::to_string(a.dim)};
  EnsembleParams p;
  p.N = a.n;
  p.dim = a.dim;
  std::tie(p.seed_lo, p.seed_hi) = parse_seed_range(a.seeds);
  if (!a.gamma.empty()) p.p1_gammas = parse_gammas(a.gamma);
  if (!a.phi.empty()) p.p2_phis = parse_number_list(a.phi, "--phi", 0.0, 1.0);
  if (p.p1_gammas.empty() && p.p2_phis.empty())
    throw ExitError{2, "give --gamma (protocol 1), --phi (protocol 2) or both"};
  for (double v : p.p2_phis)
    if (!(v > p.protocol.compression.phi0 && v < 1.0))
      throw ExitError{
          2, "--phi: " + fmt_g(v) + " is not in (phi0 = " + fmt_g(p.protocol.compression.phi0) + ", 1)"};
  if (!(a.dgamma > 0 && a.dgamma <= 0.01))
    throw ExitError{2, "--dgamma must be in (0, 0.01], got " + fmt_g(a.dgamma)};
  if (!(a.gamma_max > 0 && a.gamma_max <= 100))
    throw ExitError{2, "--gamma-max must be in (0, 100], got " + fmt_g(a.gamma_max)};
  p.protocol.dgamma = a.dgamma;
  p.protocol.gamma_max = a.gamma_max;
  if (a.pure) {
    if (p.p2_phis.empty()) throw ExitError{2, "--pure needs --phi (the packing fractions to shear)"};
    p.protocol.deformation = Deformation::PureShear;
  }
  p.threads = resolve_threads(a.threads) > 0 ? a.threads : default_threads();
  const auto t0 = std::chrono::steady_clock::now();
  auto report = [&](const EnsembleProgress& pr) {
    if (a.quiet) return;
    std::string st;
    for (const auto& [k, v] : pr.status) st += " " + k + " " + std::to_string(v);
    std::fprintf(stderr, "%s: %ld/%ld seeds (%ld already done) %.0f s:%s\n", pr.part.c_str(), pr.done,
                 pr.total, pr.skipped, pr.elapsed_s, st.c_str());
  };
  run_ensemble(a.out, p, report);
  std::fprintf(stderr, "ensemble: N = %d written to %s in %.1f s\n", a.n, a.out.c_str(),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}

// ---------------- theory (tables and figures from ensemble runs) ----------------
int cmd_theory(const std::vector<std::string>& dirs, std::string outdir, bool plot) {
  for (const auto& d : dirs)
    if (!fs::is_directory(d)) throw ExitError{4, "run directory '" + d + "' does not exist"};
  if (outdir.empty()) outdir = "results/theory";
  const auto s = write_theory_tables(dirs, outdir, TheoryParams{});
  std::fprintf(stderr, "theory: %zu run directories -> %s (lambda = %s, beta = %s)\n", dirs.size(),
               outdir.c_str(), s["p1"]["lambda"].dump().c_str(), s["fig4a"]["beta"].dump().c_str());
  if (plot) run_plot_script("plot_theory.py", outdir, 0, 0);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"jamfam: jammed packings of bidisperse harmonic disks in a Lees-Edwards cell"};
  app.require_subcommand(1);
  app.set_version_flag("--version", JAMFAM_VERSION);

  JamArgs ja;
  auto* jam = app.add_subcommand(
      "jam", "certified jammed packings by protocol 1 (compression at fixed gamma), JSON Lines");
  jam->add_option("--n", ja.n, "number of disks N (even; half small, half large)")->required();
  jam->add_option("--gamma", ja.gamma, "shear strain gamma of the Lees-Edwards cell (any finite real)")
      ->required();
  jam->add_option("--seed", ja.seed, "first seed S (packings from seeds S ... S+K-1)")->required();
  jam->add_option("--count", ja.count, "number of seeds K")->capture_default_str();
  jam->add_option("-o,--output", ja.out,
                  "output file (JSON Lines; written as FILE.part, renamed when done); default stdout");
  jam->add_option("--dim", ja.dim, "dimension: 2 (disks) or 3 (spheres, the paper's appendix A)")
      ->capture_default_str();
  jam->add_option("--threads", ja.threads,
                  "worker threads (default: all cores); results do not depend on it");
  jam->add_option(
         "--finish", ja.finish,
         "onset finder: 'fast' (FIRE, early Newton), 'bisection' (FIRE to the 1e-16 window) or 'ipopt' "
         "(max phi as an NLP from the same random start; another packing)")
      ->capture_default_str();
  jam->add_option("--phi0", ja.phi0, "packing fraction of the random start (< 0.5)")->capture_default_str();
  jam->add_option("--dphi", ja.dphi, "initial compression step d phi")->capture_default_str();
  jam->add_flag("--trace", ja.trace,
                "add each protocol step (phi, dphi, V/N, l, FIRE iterations) to the record");
  jam->add_flag("-q,--quiet", ja.quiet, "no per-packing summary on stderr");

  std::string check_file;
  int check_threads = 0, check_dim = 0;
  auto* check = app.add_subcommand("check",
                                   "re-derive each packing from gamma, diameters and positions; exit 1 "
                                   "unless all are certified and consistent");
  check->add_option("FILE", check_file, "JSON Lines packing file")->required();
  check->add_option("--threads", check_threads, "worker threads (default: all cores)");
  check->add_option("--dim", check_dim,
                    "dimension every record must have: 2 or 3 (default: each record's own)");

  std::string relax_file, relax_out;
  int relax_threads = 0, relax_dim = 0;
  auto* rel = app.add_subcommand(
      "relax", "FIRE-minimise each configuration at its own phi and gamma (plain energy minimisation)");
  rel->add_option("FILE", relax_file, "JSON Lines packing file")->required();
  rel->add_option("-o,--output", relax_out, "output file (default stdout)");
  rel->add_option("--threads", relax_threads, "worker threads (default: all cores)");
  rel->add_option("--dim", relax_dim,
                  "dimension every record must have: 2 or 3 (default: each record's own)");

  EnumArgs ea;
  auto* en = app.add_subcommand(
      "enumerate", "protocol 1 from every seed at every gamma into an SQLite catalogue (resumable)");
  en->add_option("--n", ea.n, "number of disks N (even)")->required();
  en->add_option("--gamma", ea.gamma,
                 "gamma values: a list 0.1,0.2 and/or grids start:stop:step (stop inclusive)")
      ->required();
  en->add_option("--seeds", ea.seeds, "seed range A:B (seeds A ... B-1)")->required();
  en->add_option("-c,--catalogue", ea.catalogue, "catalogue file (created if missing; re-running resumes)")
      ->required();
  en->add_option("--shard", ea.shard, "run block k of K of the seed range (cluster arrays), e.g. 3/10")
      ->capture_default_str();
  en->add_option("--threads", ea.threads, "worker threads (default: all cores); results do not depend on it");
  en->add_option("--dim", ea.dim, "dimension: 2 (disks) or 3 (spheres)")->capture_default_str();
  en->add_option("--finish", ea.finish, "onset finish: fast or bisection")->capture_default_str();
  en->add_flag("-q,--quiet", ea.quiet, "no progress bar and no summary table");

  std::vector<std::string> merge_in;
  std::string merge_out;
  auto* mg = app.add_subcommand(
      "merge", "combine catalogues (shards) exactly: the same as one run over all their seeds");
  mg->add_option("INPUTS", merge_in, "catalogue files")->required();
  mg->add_option("-o,--output", merge_out, "output catalogue (created if missing)")->required();

  std::string stats_cat, stats_out;
  int stats_bins = 0, stats_dim = 0;
  bool stats_no_plot = false;
  auto* st = app.add_subcommand("stats",
                                "enumeration statistics: CSV tables and PNG/SVG figures (saturation, "
                                "completeness, basins, P(phi), density, gamma independence, mirror check)");
  st->add_option("CATALOGUE", stats_cat, "catalogue file")->required();
  st->add_option("--out", stats_out, "output directory (default results/stats/<catalogue name>)");
  st->add_option("--dim", stats_dim,
                 "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");
  st->add_flag("--no-plot", stats_no_plot, "tables only (figures need /usr/bin/python3 with matplotlib)");
  st->add_option("--phi-bins", stats_bins,
                 "number of phi_J bins (default: about 5 packings per bin and gamma)");

  std::string ex_cat, ex_fmt = "jsonl", ex_gamma, ex_key, ex_out;
  int ex_dim = 0;
  auto* ex =
      app.add_subcommand("export", "write catalogued packings as JSON Lines, CSV or extended XYZ (OVITO)");
  ex->add_option("CATALOGUE", ex_cat, "catalogue file")->required();
  ex->add_option("--format", ex_fmt, "jsonl | csv | xyz")->capture_default_str();
  ex->add_option("--gamma", ex_gamma, "only this gamma");
  ex->add_option("--key", ex_key, "only this network key");
  ex->add_option("--dim", ex_dim, "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");
  ex->add_option("-o,--output", ex_out, "output file (default stdout)");

  std::string tr_cat;
  double tr_step = 0.0;
  bool tr_quiet = false;
  int tr_dim = 0;
  auto* trc = app.add_subcommand(
      "trace", "trace every catalogued packing's geometrical family phi(gamma) by continuation (resumable)");
  trc->add_option("CATALOGUE", tr_cat, "catalogue file")->required();
  trc->add_option("--max-step", tr_step, "largest continuation step in gamma (default 0.02)");
  trc->add_flag("-q,--quiet", tr_quiet, "no progress");
  trc->add_option("--dim", tr_dim,
                  "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");

  std::string fa_cat, fa_out, fa_csv;
  bool fa_no_plot = false;
  int fa_dim = 0;
  auto* fam = app.add_subcommand("families",
                                 "tables and figures of the traced families: the phi-gamma map, tau/P, "
                                 "protocol-2 panel, fits, pictures");
  fam->add_option("CATALOGUE", fa_cat, "catalogue file")->required();
  fam->add_option("--out", fa_out, "output directory (default results/families/<catalogue name>)");
  fam->add_option("--csv", fa_csv, "also copy families.csv and points.csv into this directory");
  fam->add_flag("--no-plot", fa_no_plot, "tables only");
  fam->add_option("--dim", fa_dim,
                  "dimension the catalogue must hold: 2 or 3 (default: the catalogue's own)");

  ShearArgs sa;
  auto* sh = app.add_subcommand("shear",
                                "protocol 2: compress at gamma = 0 to phi, then simple shear until the "
                                "packing jams (certified, JSON Lines)");
  sh->add_option("--n", sa.n, "number of disks N (even)")->required();
  sh->add_option("--phi", sa.phi, "packing fraction held fixed during the shear")->required();
  sh->add_option("--seed", sa.seed, "first seed S (seeds S ... S+K-1)")->required();
  sh->add_option("--count", sa.count, "number of seeds K")->capture_default_str();
  sh->add_option("--dgamma", sa.dgamma, "strain step (the paper: < 1e-3)")->capture_default_str();
  sh->add_option("--gamma-max", sa.gamma_max, "strain cap: not jammed by then is reported as censored")
      ->capture_default_str();
  sh->add_option("--threads", sa.threads, "worker threads (default: all cores)");
  sh->add_option("-o,--output", sa.out, "output file for the jammed packings (JSON Lines; default stdout)");
  sh->add_option("--dim", sa.dim, "dimension: 2 (disks) or 3 (spheres; simple shear in x, gradient in y)")
      ->capture_default_str();
  sh->add_flag(
      "--pure", sa.pure,
      "protocol 3: pure shear (sides L (1 + e), L/(1 + e)) instead of simple shear; censored before a "
      "disk meets its own image");

  EnsembleArgs ena;
  auto* ens = app.add_subcommand(
      "ensemble",
      "many protocol-1 and protocol-2 trajectories for the paper's statistics (CSV, resumable): P1, C1, "
      "C2, M2/M1, l1, l2, strain to jam");
  ens->add_option("--n", ena.n, "number of disks N (even)")->required();
  ens->add_option("--seeds", ena.seeds, "seed range A:B (seeds A ... B-1)")->required();
  ens->add_option("--gamma", ena.gamma, "protocol 1 at these strains: list and grids, e.g. 0,0.1:0.5:0.1");
  ens->add_option("--phi", ena.phi,
                  "protocol 2 at these packing fractions (one compression pass per seed, sheared at each)");
  ens->add_option("--dgamma", ena.dgamma, "protocol-2 strain step")->capture_default_str();
  ens->add_option("--gamma-max", ena.gamma_max, "protocol-2 strain cap (censored beyond)")
      ->capture_default_str();
  ens->add_option("--threads", ena.threads,
                  "worker threads (default: all cores); results do not depend on it");
  ens->add_option("--out", ena.out, "run directory (p1.csv, p2.csv; an existing run there is resumed)")
      ->required();
  ens->add_option("--dim", ena.dim, "dimension: 2 (disks) or 3 (spheres)")->capture_default_str();
  ens->add_flag("--pure", ena.pure,
                "the --phi runs use pure shear (protocol 3, the paper's appendix C), written to p3.csv");
  ens->add_flag("-q,--quiet", ena.quiet, "no progress");

  std::vector<std::string> th_dirs;
  std::string th_out;
  bool th_no_plot = false;
  auto* th =
      app.add_subcommand("theory",
                         "the paper's statistics from ensemble runs: P1 width and peak, C1, C2, "
                         "M2/M1 decay rates, l1/l2, strain to jam against its prediction (CSV, JSON, PNG)");
  th->add_option("RUNS", th_dirs, "ensemble run directories (one per N)")->required();
  th->add_option("--out", th_out, "output directory (default results/theory)");
  th->add_flag("--no-plot", th_no_plot, "tables only");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  try {
    if (*jam) return cmd_jam(ja);
    if (*ens) return cmd_ensemble(ena);
    if (*th) return cmd_theory(th_dirs, th_out, !th_no_plot);
    if (*check) return cmd_check(check_file, check_threads, check_dim);
    if (*rel) return cmd_relax(relax_file, relax_out, relax_threads, relax_dim);
    if (*en) return cmd_enumerate(ea);
    if (*mg) return cmd_merge(merge_in, merge_out);
    if (*st) return cmd_stats(stats_cat, stats_out, stats_bins, !stats_no_plot, stats_dim);
    if (*ex) return cmd_export(ex_cat, ex_fmt, ex_gamma, ex_key, ex_out, ex_dim);
    if (*trc) return cmd_trace(tr_cat, tr_step, tr_quiet, tr_dim);
    if (*fam) return cmd_families(fa_cat, fa_out, fa_csv, !fa_no_plot, fa_dim);
    if (*sh) return cmd_shear(sa);
  } catch (const ExitError& e) {
    std::cerr << "jamfam: error: " << e.message << '\n';
    return e.code;
  } catch (const InvalidArgument& e) {
    std::cerr << "jamfam: invalid argument: " << e.what() << '\n';
    return 2;
  } catch (const FormatError& e) {
    std::cerr << "jamfam: bad input: " << e.what() << '\n';
    return 2;
  } catch (const IoError& e) {
    std::cerr << "jamfam: I/O error: " << e.what() << '\n';
    return 4;
  } catch (const NumericError& e) {
    std::cerr << "jamfam: numeric failure: " << e.what() << '\n';
    return 5;
  } catch (const std::exception& e) {
    std::cerr << "jamfam: internal error: " << e.what() << '\n';
    return 5;
  }
  return 0;
}
