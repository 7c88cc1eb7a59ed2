#include "explore_work.hpp"

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "family_store.hpp"
#include "jamfam/base/errors.hpp"
#include "jamfam/base/output_file.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/base/parallel.hpp"
#include "jamfam/base/params.hpp"
#include "jamfam/storage/sql.hpp"

namespace jamfam {

std::string explore_item_hash(const std::string& text) {
  std::uint64_t h = 14695981039346656037ULL;  // FNV-1a offset basis and prime
  for (const unsigned char c : text) h = (h ^ c) * 1099511628211ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

nlohmann::json explore_result_params(const ExploreParams& p) {
  return {{"continuation", params_to_json(p.trace.continuation)}, {"vertex_offset", p.vertex_offset}};
}

template <int D>
nlohmann::json configuration_exact_json(const Configuration<D>& c) {
  nlohmann::json x = nlohmann::json::array();
  for (const auto& v : c.x) {
    nlohmann::json q = nlohmann::json::array();
    for (int k = 0; k < D; ++k) q.push_back(v[k]);
    x.push_back(std::move(q));
  }
  return {{"dim", D},       {"L", c.L}, {"gamma", c.gamma}, {"pure", c.pure}, {"a", c.a},
          {"shat", c.shat}, {"x", x}};
}

template <int D>
Configuration<D> configuration_exact(const nlohmann::json& j) {
  try {
    if (j.at("dim").get<int>() != D) throw FormatError("configuration: dim must be " + std::to_string(D));
    Configuration<D> c;
    c.L = j.at("L").get<double>();
    c.gamma = j.at("gamma").get<double>();
    c.pure = j.at("pure").get<double>();
    c.a = j.at("a").get<double>();
    c.shat = j.at("shat").get<std::vector<double>>();
    for (const auto& q : j.at("x")) {
      if (q.size() != static_cast<std::size_t>(D))
        throw FormatError("configuration: a position has " + std::to_string(q.size()) + " components");
      Vec<D> v;
      for (int k = 0; k < D; ++k) v[k] = q.at(k).get<double>();
      c.x.push_back(v);
    }
    if (c.x.size() != c.shat.size()) throw FormatError("configuration: x and shat differ in length");
    return c;
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(std::string("configuration: malformed field: ") + e.what());
  }
}
template nlohmann::json configuration_exact_json<2>(const Configuration<2>&);
template nlohmann::json configuration_exact_json<3>(const Configuration<3>&);
template Configuration<2> configuration_exact<2>(const nlohmann::json&);
template Configuration<3> configuration_exact<3>(const nlohmann::json&);

void write_explore_plan(const std::string& path, const ExplorePlan& plan) {
  OutputFile file(path);  // the output policy: a temporary renamed into place, none left on failure
  {
    std::ostream& out = file.out();
    out << nlohmann::json{{"format", kExplorePlanFormat},
                          {"dim", plan.dim},
                          {"N", plan.N},
                          {"params", plan.params},
                          {"items", plan.items.size()}}
               .dump()
        << '\n';
    for (const auto& it : plan.items)
      out << nlohmann::json{{"kind", it.kind}, {"input", it.input}}.dump() << '\n';
  }
  file.commit();
}

namespace {
// A plan is a regular file: a FIFO or device would block the read or never end (IoError).
void require_regular_plan(const std::string& path) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw IoError("explore plan '" + path + "' is not a regular file (a directory, FIFO or device)");
}
}  // namespace

namespace {
// An item's input as compute_item will read it, checked when the plan is read: a malformed
// item is the plan's fault (FormatError naming its line), not a result to store or a crash.
// nlohmann's exceptions (a field missing or mistyped, a vertex that is not JSON) are turned
// into FormatError by the caller.
void check_item_input(const ExploreItem& it, int dim, int N, const std::string& where) {
  const auto wrong = [&](const std::string& what) {
    return FormatError(where + ": " + what + " (the header says dim = " + std::to_string(dim) +
                       ", N = " + std::to_string(N) + ")");
  };
  if (it.kind == "trace") {
    const auto& s = it.input.at("start");
    if (!s.is_object() || !s.contains("x") || !s["x"].is_array() || s["x"].size() != static_cast<std::size_t>(N))
      throw wrong("the start is not a configuration of N particles");
    if (dim == 2)
      (void)configuration_exact<2>(s);
    else
      (void)configuration_exact<3>(s);
    return;
  }
  const auto v = nlohmann::json::parse(it.input.at("vertex").get<std::string>());
  if (!v.is_object() || v.value("dim", 0) != dim || !v.contains("positions") || !v["positions"].is_array() ||
      v["positions"].size() != static_cast<std::size_t>(N))
    throw wrong("the vertex is not a packing record of this dim and N");
  if (it.kind == "vertex_trace") {
    (void)it.input.at("key").get<std::string>();
    const int d = it.input.at("direction").get<int>();
    if (d != 1 && d != -1) throw FormatError(where + ": direction must be 1 or -1, got " + std::to_string(d));
  }
}
}  // namespace

bool is_explore_plan(const std::string& path) {
  require_regular_plan(path);
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line)) return false;
  const auto j = nlohmann::json::parse(line, nullptr, false);
  return j.is_object() && j.contains("format") && j["format"] == kExplorePlanFormat;
}

ExplorePlan read_explore_plan(const std::string& path) {
  require_regular_plan(path);
  std::ifstream in(path);
  if (!in) throw IoError("explore plan '" + path + "': cannot be read");
  ExplorePlan plan;
  std::string line;
  long n = 0, count = -1;
  static const std::set<std::string> kinds{"continuations", "vertex_trace", "trace"};
  while (std::getline(in, line)) {
    ++n;
    const std::string where = "explore plan '" + path + "' line " + std::to_string(n);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
      if (n == 1) {
        if (j.at("format") != kExplorePlanFormat)
          throw FormatError(where + ": format must be \"" + std::string(kExplorePlanFormat) + "\"");
        plan.dim = j.at("dim").get<int>(), plan.N = j.at("N").get<int>();
        plan.params = j.at("params");
        count = j.at("items").get<long>();
        if ((plan.dim != 2 && plan.dim != 3) || !is_valid_particle_count(plan.N) || count < 0)
          throw FormatError(where + ": dim must be 2 or 3, N an even particle count, items >= 0");
        continue;
      }
      ExploreItem it{j.at("kind").get<std::string>(), j.at("input")};
      if (!kinds.count(it.kind)) throw FormatError(where + ": unknown item kind '" + it.kind + "'");
      check_item_input(it, plan.dim, plan.N, where);
      plan.items.push_back(std::move(it));
    } catch (const nlohmann::json::exception& e) {
      throw FormatError(where + ": " + e.what());
    }
  }
  if (count < 0) throw FormatError("explore plan '" + path + "': empty (no header line)");
  if (static_cast<long>(plan.items.size()) != count)
    throw FormatError("explore plan '" + path + "': " + std::to_string(plan.items.size()) +
                      " items, the header says " + std::to_string(count) + " (cut short?)");
  return plan;
}

namespace {
constexpr const char* kResultsTable =
    "CREATE TABLE IF NOT EXISTS explore_results(hash TEXT NOT NULL, kind TEXT NOT NULL, input TEXT NOT NULL, "
    "params TEXT NOT NULL, family_id INTEGER, continuations TEXT, error TEXT);"
    "CREATE INDEX IF NOT EXISTS explore_results_hash ON explore_results(hash);";

bool has_results_table(const Catalogue& c) {
  SqlStatement s(c.sql(), "SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = 'explore_results'");
  return s.step();
}

void require_results_file(const Catalogue& c, int dim, int N) {
  if (c.dim() != dim || c.N() != N)
    throw InvalidArgument("explore results '" + c.path() + "' hold dim = " + std::to_string(c.dim()) +
                          ", N = " + std::to_string(c.N()) + ", not dim = " + std::to_string(dim) +
                          ", N = " + std::to_string(N));
  if (!c.packings(std::nullopt, "", false).empty())
    throw InvalidArgument("'" + c.path() +
                          "' holds packings: a catalogue, not an explore results file (jamfam explore-work "
                          "writes only results)");
}

void require_params(const Catalogue& c, const std::string& params) {
  SqlStatement s(c.sql(), "SELECT DISTINCT params FROM explore_results");
  while (s.step())
    if (s.s(0) != params)
      throw InvalidArgument("explore results '" + c.path() +
                            "' were made with other params than this run's: " + s.s(0));
}

// What a worker computes for one item: the same calls, and the same errors caught, as explore.
struct Computed {
  std::optional<FamilyRecord> family;
  nlohmann::json continuations;
  std::string error;
};
template <int D>
Computed compute_item(const ExploreItem& it, const ExploreParams& p) {
  Computed r;
  try {
    if (it.kind == "continuations") {
      r.continuations = nlohmann::json::array();
      for (const auto& [c, key] : vertex_continuations<D>(it.input.at("vertex").get<std::string>(), p))
        r.continuations.push_back({{"start", configuration_exact_json(c)}, {"key", key}});
    } else if (it.kind == "vertex_trace") {
      r.family =
          trace_from_vertex<D>(it.input.at("vertex").get<std::string>(),
                               it.input.at("key").get<std::string>(), it.input.at("direction").get<int>(), p);
    } else {
      r.family =
          trace_family(configuration_exact<D>(it.input.at("start")), p.trace.continuation, RederiveParams{});
    }
  } catch (const InvalidArgument& e) {
    r.family.reset(), r.error = e.what();
  } catch (const NumericError& e) {
    r.family.reset(), r.error = e.what();
  }
  return r;
}
}  // namespace

namespace {
ExploreWorkProgress explore_work_into(const ExplorePlan& plan, const ExploreParams& p, const std::string& params,
                                      const std::string& out_path, int k, int K, int threads,
                                      std::chrono::steady_clock::time_point t0);
}  // namespace

ExploreWorkProgress explore_work(const ExplorePlan& plan, const std::string& out_path, int k, int K,
                                 int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  if (K < 1 || K > 100000 || k < 1 || k > K)
    throw InvalidArgument("explore-work --shard k/K needs 1 <= k <= K <= 100000, got " + std::to_string(k) +
                          "/" + std::to_string(K));
  if (threads < 1)
    throw InvalidArgument("explore-work: threads must be >= 1, got " + std::to_string(threads));
  ExploreParams p;
  params_from_json(p, plan.params);
  p.validate();
  const std::string params = explore_result_params(p).dump();
  std::error_code ec;
  const bool existed = std::filesystem::exists(out_path, ec);
  try {
    return explore_work_into(plan, p, params, out_path, k, K, threads, t0);
  } catch (...) {
    // A results file this run created and left without a result (it failed before its first
    // commit: a full disk, a bad item) is removed: it would read as a shard with nothing to give.
    if (!existed && std::filesystem::exists(out_path, ec)) {
      bool empty = true;
      try {
        const Catalogue c = Catalogue::open_read_only(out_path);
        if (has_results_table(c)) {
          SqlStatement s(c.sql(), "SELECT COUNT(*) FROM explore_results");
          empty = s.step() && s.i(0) == 0;
        }
      } catch (const std::exception&) {  // not even a catalogue: nothing of value in it
      }
      if (empty) {
        for (const char* ext : {"-wal", "-shm", "-journal"}) std::filesystem::remove(out_path + ext, ec);
        std::filesystem::remove(out_path, ec);
      }
    }
    throw;
  }
}

namespace {
ExploreWorkProgress explore_work_into(const ExplorePlan& plan, const ExploreParams& p, const std::string& params,
                                      const std::string& out_path, int k, int K, int threads,
                                      std::chrono::steady_clock::time_point t0) {
  Catalogue out = Catalogue::open(out_path, plan.dim, plan.N, true);
  require_results_file(out, plan.dim, plan.N);
  sql_exec(out.sql(), kResultsTable);
  add_lookup_indexes(out);  // results are read a family at a time
  require_params(out, params);
  ExploreWorkProgress pr;
  pr.items = static_cast<long>(plan.items.size());
  // What the file holds already (a resumed shard): by text.
  std::set<std::string> present;
  {
    SqlStatement s(out.sql(), "SELECT kind, input FROM explore_results");
    while (s.step()) present.insert(s.s(0) + "\n" + s.s(1));
  }
  std::vector<const ExploreItem*> todo;
  for (std::size_t i = 0; i < plan.items.size(); ++i) {
    if (static_cast<long>(i % static_cast<std::size_t>(K)) != k - 1) continue;
    ++pr.share;
    if (present.count(plan.items[i].text()))
      ++pr.present;
    else
      todo.push_back(&plan.items[i]);
  }
  SqlBatch group(out.sql(), kFamiliesPerCommit);
  SqlStatement ins(out.sql(),
                   "INSERT INTO explore_results(hash, kind, input, params, family_id, continuations, error) "
                   "VALUES (?, ?, ?, ?, ?, ?, ?)");
  run_ordered(
      static_cast<long>(todo.size()), threads,
      [&](long i) {
        const ExploreItem& it = *todo[static_cast<std::size_t>(i)];
        return plan.dim == 2 ? compute_item<2>(it, p) : compute_item<3>(it, p);
      },
      [&](long i, Computed&& r) {
        const ExploreItem& it = *todo[static_cast<std::size_t>(i)];
        group.tick();
        const std::string text = it.text();
        ins.reset();
        ins.bind(1, explore_item_hash(text)).bind(2, it.kind).bind(3, it.input.dump()).bind(4, params);
        if (r.family)
          ins.bind(5, static_cast<long long>(add_family(out, *r.family)));
        else
          ins.bind_null(5);
        if (it.kind == "continuations" && r.error.empty())
          ins.bind(6, r.continuations.dump());
        else
          ins.bind_null(6);
        if (!r.error.empty())
          ins.bind(7, r.error), ++pr.failed;
        else
          ins.bind_null(7);
        ins.step();
        ++pr.computed;
      });
  group.commit();
  pr.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return pr;
}
}  // namespace

ExploreResults::ExploreResults(const std::vector<const Catalogue*>& files, int dim, int N,
                               const ExploreParams& p)
    : files_(files) {
  const std::string params = explore_result_params(p).dump();
  for (std::size_t k = 0; k < files.size(); ++k) {
    const Catalogue& c = *files[k];
    require_results_file(c, dim, N);
    if (!has_results_table(c))
      throw InvalidArgument("'" + c.path() + "' holds no explore results (no table explore_results)");
    require_params(c, params);
    SqlStatement s(c.sql(), "SELECT hash, rowid FROM explore_results");
    while (s.step()) where_.emplace(s.s(0), std::make_pair(k, s.i(1)));
  }
}

std::optional<ExploreResults::Result> ExploreResults::find(const ExploreItem& item) const {
  const std::string text = item.text();
  const auto range = where_.equal_range(explore_item_hash(text));
  for (auto it = range.first; it != range.second; ++it) {
    const Catalogue& c = *files_[it->second.first];
    SqlStatement s(
        c.sql(), "SELECT kind, input, family_id, continuations, error FROM explore_results WHERE rowid = ?");
    s.bind(1, it->second.second);
    if (!s.step() || s.s(0) + "\n" + s.s(1) != text) continue;  // a hash collision
    Result r;
    r.error = s.s(4);
    if (!s.null(3)) {
      // What the explore decodes (each continuation's start and key), checked: a damaged row
      // is named, not a crash.
      r.continuations = nlohmann::json::parse(s.s(3), nullptr, false);
      bool ok = r.continuations.is_array();
      for (const auto& c : ok ? r.continuations : nlohmann::json::array())
        ok = ok && c.is_object() && c.contains("start") && c["start"].is_object() && c.contains("key") &&
             c["key"].is_string();
      if (!ok)
        throw FormatError("explore results '" + c.path() + "' row " + std::to_string(it->second.second) +
                          ": continuations is not a list of {start, key}");
    }
    if (!s.null(2)) {
      auto fs = read_families_by_id(c, {static_cast<long>(s.i(2))});
      if (fs.size() != 1)
        throw FormatError("explore results '" + c.path() + "': the family of a result (id " +
                          std::to_string(s.i(2)) + ") is missing");
      r.family = std::move(fs.front());
      r.family->id = 0, r.family->start_packing_id = 0, r.family->mirror_family_id = 0;
      r.family->members.clear();
    }
    return r;
  }
  return std::nullopt;
}

}  // namespace jamfam
