#include "ensemble.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "ensemble_schema.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/protocols/onset_finder.hpp"

namespace fs = std::filesystem;

namespace jamfam {

nlohmann::json ensemble_file_params(const EnsembleParams& p, EnsembleFile file) {
  nlohmann::json j = {{"N", p.N},
                      {"dim", p.dim},
                      {"seeds", {p.seed_lo, p.seed_hi}},
                      {"protocol1", params_to_json(p.protocol.compression)}};
  if (file == EnsembleFile::P1) {
    j["p1_gammas"] = p.p1_gammas;
    return j;
  }
  j["p2_phis"] = p.p2_phis;
  j["l1_window"] = p.l1_window;
  j["protocol2"] = {{"dgamma", p.protocol.dgamma},
                    {"gamma_max", p.protocol.gamma_max},
                    {"dgamma_min", p.protocol.dgamma_min}};
  if (p.protocol.deformation == Deformation::PureShear) j["protocol2"]["deformation"] = "pure-shear";
  return j;
}

namespace {

std::string num(double v) {
  if (std::isnan(v)) return "nan";
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
std::string clean(std::string s) {
  for (char& c : s)
    if (c == ',' || c == '\n' || c == '\r') c = ';';
  return s;
}

// An append-only CSV with a provenance line and a header. Opening an existing file checks
// both lines, returns its complete rows, and cuts off a partial last line.
class AppendCsv {
 public:
  AppendCsv(const fs::path& path, const std::string& provenance, const std::string& header) : path_(path) {
    const std::string head = "# jamfam.ensemble/1 " + provenance + "\n" + header + "\n";
    if (fs::exists(path)) {
      std::ifstream in(path, std::ios::binary);
      if (!in) throw IoError("cannot read '" + path.string() + "'");
      std::stringstream ss;
      ss << in.rdbuf();
      std::string all = ss.str();
      if (all.compare(0, head.size(), head) != 0)
        throw FormatError("'" + path.string() +
                          "' belongs to another ensemble run (its parameters or columns differ); use another "
                          "directory");
      std::size_t pos = head.size(), keep = head.size();
      while (pos < all.size()) {
        const auto nl = all.find('\n', pos);
        if (nl == std::string::npos) break;  // partial last line: dropped
        rows_.push_back(all.substr(pos, nl - pos));
        ends_.push_back(nl + 1);
        pos = keep = nl + 1;
      }
      if (keep != all.size()) fs::resize_file(path, keep);
    } else {
      std::ofstream out(path, std::ios::binary);
      out << head;
      if (!out) throw IoError("cannot write '" + path.string() + "'");
    }
  }
  const std::vector<std::string>& rows() const { return rows_; }
  // Byte offset just past row k.
  std::size_t end_of(std::size_t k) const { return ends_[k]; }
  void truncate_rows(std::size_t n, std::size_t header_bytes) {
    fs::resize_file(path_, n == 0 ? header_bytes : ends_[n - 1]);
    rows_.resize(n), ends_.resize(n);
  }
  void open_append() {
    out_.open(path_, std::ios::binary | std::ios::app);
    if (!out_) throw IoError("cannot append to '" + path_.string() + "'");
  }
  void write(const std::string& block) {
    out_ << block;
    out_.flush();
    if (!out_) throw IoError("write failed on '" + path_.string() + "'");
  }

 private:
  fs::path path_;
  std::vector<std::string> rows_;
  std::vector<std::size_t> ends_;
  std::ofstream out_;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> f;
  std::stringstream ss(s);
  std::string x;
  while (std::getline(ss, x, ',')) f.push_back(x);
  return f;
}

class Reporter {
 public:
  Reporter(EnsembleProgress& p, const std::function<void(const EnsembleProgress&)>& f) : p_(p), f_(f) {}
  void tick(bool force = false) {
    p_.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    if (f_ && (force || p_.elapsed_s - last_ >= 10.0)) last_ = p_.elapsed_s, f_(p_);
  }

 private:
  EnsembleProgress& p_;
  const std::function<void(const EnsembleProgress&)>& f_;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
  double last_ = 0.0;
};

template <int D>
std::string p1_row(const OnsetFinderResult<D>& r, double g, std::uint64_t seed) {
  const bool ok = r.status == OnsetStatus::Certified;
  const double phi = ok ? r.onset.phi : r.phi_estimate;
  std::string tau = "nan", slope = "nan", nc = "0", nprime = "0", rattlers = "0";
  if (ok) {
    tau = num(r.onset.tau_over_p), slope = num(r.onset.stress(0, 1));
    nc = std::to_string(r.onset.net.contacts.size()), nprime = std::to_string(r.onset.net.n_backbone());
    rattlers = std::to_string(r.onset.net.N - r.onset.net.n_backbone());
  }
  return csv_row(kP1Columns, num(g), std::to_string(seed), ok ? "certified" : "failed", num(phi),
                 num(r.phi_estimate), num(r.v_estimate), tau, slope, nc, nprime, rattlers,
                 std::to_string(r.minimisations), clean(r.reason));
}

void run_p1(const fs::path& dir, const EnsembleParams& p, const std::string& prov, EnsembleProgress& prog,
            const std::function<void(const EnsembleProgress&)>& report) {
  // The file's header is the schema's (AppendCsv checks it), so its columns are the schema's.
  AppendCsv csv(dir / "p1.csv", prov, csv_header(kP1Columns));
  constexpr std::size_t kGamma = column_of(kP1Columns, "gamma"), kSeed = column_of(kP1Columns, "seed");
  std::set<std::pair<std::string, std::uint64_t>> done;
  for (const auto& r : csv.rows()) {
    const auto f = split(r);
    if (f.size() < 3) throw FormatError("p1.csv: malformed row '" + r + "'");
    done.insert({f[kGamma], std::stoull(f[kSeed])});
  }
  const std::uint64_t S = p.seed_hi - p.seed_lo;
  std::vector<std::pair<double, std::uint64_t>> todo;
  for (double g : p.p1_gammas)
    for (std::uint64_t k = 0; k < S; ++k)
      if (!done.count({num(g), p.seed_lo + k})) todo.push_back({g, p.seed_lo + k});
  prog = EnsembleProgress{"p1", 0, static_cast<long>(todo.size()), static_cast<long>(done.size()), {}, 0.0};
  csv.open_append();
  Reporter rep(prog, report);
  const OnsetFinderParams finder = fire_finder(p.protocol.compression);
  run_ordered(
      static_cast<long>(todo.size()), p.threads,
      [&](long k) -> std::pair<bool, std::string> {  // (certified, CSV row)
        const auto [g, seed] = todo[k];
        if (p.dim == 3) {
          const auto r = find_onset<3>(p.N, g, seed, finder);
          return {r.status == OnsetStatus::Certified, p1_row(r, g, seed)};
        }
        const auto r = find_onset<2>(p.N, g, seed, finder);
        return {r.status == OnsetStatus::Certified, p1_row(r, g, seed)};
      },
      [&](long, std::pair<bool, std::string> row) {
        csv.write(row.second);
        ++prog.done;
        ++prog.status[row.first ? "certified" : "failed"];
        rep.tick();
      });
  rep.tick(true);
}

template <int D>
std::string p2_block(const Protocol2Pass<D>& pass, const EnsembleParams& p, std::uint64_t seed) {
  std::string block;
  for (std::size_t t = 0; t < p.p2_phis.size(); ++t) {
    const double phi = p.p2_phis[t];
    const auto& r = pass.at[t];
    double l1 = 0.0;
    long n1 = 0;
    for (const auto& st : pass.compression_steps) {
      const double end = st.phi + st.dphi;
      if (end > phi - p.l1_window + 1e-9 && end <= phi + 1e-9 && st.dphi > 0) l1 += st.l / st.dphi, ++n1;
    }
    double l2 = 0.0, l2na = 0.0;
    for (const auto& st : r.shear_steps) l2 += st.l / st.dphi, l2na += st.l_nonaffine / st.dphi;
    double g_end = NAN;
    if (r.status == Protocol2Status::Jammed || r.status == Protocol2Status::Failed) g_end = r.gamma_j;
    if (r.status == Protocol2Status::JammedByCompression) g_end = 0.0;
    if (r.status == Protocol2Status::Censored || r.status == Protocol2Status::CensoredSelfImage)
      g_end = r.shear_steps.empty() ? 0.0 : r.shear_steps.back().phi + r.shear_steps.back().dphi;
    std::string phi_j = "nan", tau = "nan", slope = "nan", nc = "0", nprime = "0";
    if (r.status == Protocol2Status::Jammed) {
      phi_j = num(r.onset.phi), tau = num(r.onset.tau_over_p), slope = num(r.onset.stress(0, 1));
      nc = std::to_string(r.onset.net.contacts.size()), nprime = std::to_string(r.onset.net.n_backbone());
    }
    block += csv_row(kP2Columns, std::to_string(seed), num(phi), to_string(r.status), num(g_end),
                     std::to_string(r.shear_steps.size()), num(l2), num(l2na), std::to_string(n1), num(l1),
                     phi_j, tau, slope, nc, nprime, clean(r.failure));
  }
  return block;
}

void run_p2(const fs::path& dir, const EnsembleParams& p, const std::string& prov, EnsembleProgress& prog,
            const std::function<void(const EnsembleProgress&)>& report) {
  const std::string header = csv_header(kP2Columns);
  const std::string file = p.protocol.deformation == Deformation::PureShear ? "p3.csv" : "p2.csv";
  AppendCsv csv(dir / file, prov, header);  // its columns are the schema's (the header is checked)
  constexpr std::size_t kSeed = column_of(kP2Columns, "seed");
  // Complete seeds have one row per target; a seed cut short by a kill is the last one.
  std::map<std::uint64_t, std::size_t> count;
  std::size_t last_start = 0;
  std::uint64_t last_seed = ~0ull;
  for (std::size_t k = 0; k < csv.rows().size(); ++k) {
    const auto f = split(csv.rows()[k]);
    if (f.size() <= kSeed) throw FormatError(file + ": empty row");
    const auto seed = std::stoull(f[kSeed]);
    if (seed != last_seed) last_seed = seed, last_start = k;
    ++count[seed];
  }
  if (!count.empty() && count[last_seed] != p.p2_phis.size()) {
    const std::size_t header_bytes =
        ("# jamfam.ensemble/1 " + prov + "\n").size() + header.size() + 1;  // the two head lines
    csv.truncate_rows(last_start, header_bytes);
    count.erase(last_seed);
  }
  std::vector<std::uint64_t> todo;
  for (std::uint64_t s = p.seed_lo; s < p.seed_hi; ++s)
    if (!count.count(s)) todo.push_back(s);
  prog = EnsembleProgress{"p2", 0, static_cast<long>(todo.size()), static_cast<long>(count.size()), {}, 0.0};
  csv.open_append();
  Reporter rep(prog, report);
  run_ordered(
      static_cast<long>(todo.size()), p.threads,
      [&](long k) -> std::pair<std::vector<Protocol2Status>, std::string> {  // (status per phi, CSV rows)
        const std::uint64_t seed = todo[k];
        std::vector<Protocol2Status> st;
        if (p.dim == 3) {
          const auto pass = protocol2_pass<3>(p.N, p.p2_phis, seed, p.protocol);
          for (const auto& r : pass.at) st.push_back(r.status);
          return {st, p2_block(pass, p, seed)};
        }
        const auto pass = protocol2_pass<2>(p.N, p.p2_phis, seed, p.protocol);
        for (const auto& r : pass.at) st.push_back(r.status);
        return {st, p2_block(pass, p, seed)};
      },
      [&](long, std::pair<std::vector<Protocol2Status>, std::string> block) {
        csv.write(block.second);
        ++prog.done;
        for (const auto s : block.first) ++prog.status[to_string(s)];
        rep.tick();
      });
  rep.tick(true);
}

}  // namespace

EnsembleProgress run_ensemble(const std::string& dir, const EnsembleParams& p,
                              const std::function<void(const EnsembleProgress&)>& report) {
  p.validate();
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw IoError("cannot create the ensemble directory '" + dir + "'");
  // Each file carries only the parameters it depends on, so one directory can hold the
  // protocol-1 and protocol-2 runs of one N made by separate commands.
  EnsembleProgress prog;
  if (!p.p1_gammas.empty()) run_p1(dir, p, ensemble_file_params(p, EnsembleFile::P1).dump(), prog, report);
  if (!p.p2_phis.empty()) run_p2(dir, p, ensemble_file_params(p, EnsembleFile::P2).dump(), prog, report);
  return prog;
}

}  // namespace jamfam
