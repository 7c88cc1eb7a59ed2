// Explore across nodes: an explore's work as pure items, a plan of them, shards of a plan
// computed on other nodes (`jamfam explore-work`), and the results files looked up by item.
//
// An explore is rounds, each round's edges coming from the families the rounds before it
// stored, so its order cannot be spread; but within a batch (a round's edges, the vertices it
// expands, the continuations it traces) every item is a pure function of its input and the
// continuation params. `jamfam explore --plan FILE` runs until a batch has items no results
// file holds, writes them to FILE and stops; `jamfam explore-work FILE --shard k/K --out R`
// computes every K-th item into R; explore is run again with --results R... and replays
// everything before from the results (they are looked up by a hash of the item's text, so a
// replay takes exactly what it would have computed), storing what one run would store, until
// the next batch. Repeated until no plan is written: the catalogue then holds what one explore
// stores (the same families, ids and rows; tests/test_explore_work.cpp).
#pragma once
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "explore.hpp"
#include "jamfam/storage/catalogue.hpp"

namespace jamfam {

// The header line's "format" of a plan file.
inline constexpr const char* kExplorePlanFormat = "jamfam-explore-plan-1";

// One piece of explore's work. kind "continuations": vertex_continuations of input.vertex (a
// stored end record's text); "vertex_trace": trace_from_vertex(input.vertex, input.key,
// input.direction); "trace": trace_family from input.start (configuration_exact_json). Its
// result depends on the input and on explore_result_params(p) only.
struct ExploreItem {
  std::string kind;
  nlohmann::json input;
  // kind + "\n" + input.dump(): what the results are looked up by (text equality; hash() is
  // only the index).
  std::string text() const { return kind + "\n" + input.dump(); }
};
// 64-bit FNV-1a of text, as 16 hex digits.
std::string explore_item_hash(const std::string& text);

// The params an item's result depends on (the continuation params and vertex_offset), as
// results files record them: results made with others are refused.
nlohmann::json explore_result_params(const ExploreParams& p);

// A configuration as JSON that reads back bit for bit (reduced diameters and scale, not
// diameters: sigma / a does not round-trip), and back. FormatError naming the field.
template <int D>
nlohmann::json configuration_exact_json(const Configuration<D>& c);
template <int D>
Configuration<D> configuration_exact(const nlohmann::json& j);

struct ExplorePlan {
  int dim = 0, N = 0;
  nlohmann::json params;  // the ExploreParams (params_to_json)
  std::vector<ExploreItem> items;
};
// Writes a plan (a JSON Lines file: a header {"format", "dim", "N", "params", "items"}, then one
// {"kind", "input"} per item) whole or not at all (a temporary file renamed over `path`).
void write_explore_plan(const std::string& path, const ExplorePlan& plan);
// Whether the file at path starts with a plan's header line (explore replaces only such a file).
bool is_explore_plan(const std::string& path);
// Reads one; FormatError naming the file and line for anything malformed, or a count that is not
// the header's (a plan cut short).
ExplorePlan read_explore_plan(const std::string& path);

struct ExploreWorkProgress {
  long items = 0;     // the plan's
  long share = 0;     // this shard's (index k - 1 modulo K)
  long present = 0;   // of the share already in the results file (a resumed shard)
  long computed = 0;  // computed by this run
  long failed = 0;    // of those, with an error as result (stored: a replay reports it)
  double elapsed_s = 0.0;
};

// Computes the items of `plan` whose index is k - 1 modulo K into the results file `out` (a
// catalogue file of the plan's dim and N holding family tables and the table explore_results,
// created if missing), each item once: a rerun computes only what the file lacks. Results are
// stored in item order on `threads` threads, committed in groups (a kill loses at most a group).
// InvalidArgument if out holds packings (a catalogue, not a results file), results made with
// other params, or k/K is out of range.
ExploreWorkProgress explore_work(const ExplorePlan& plan, const std::string& out, int k, int K, int threads);

// The results of explore_work's files, looked up by item text. Opening reads each file's item
// index (hash, rowid); a result is read when asked for.
class ExploreResults {
 public:
  ExploreResults() = default;
  // InvalidArgument naming the file: another dim or N, packings in it, no explore_results
  // table, or results made with other params than p's.
  ExploreResults(const std::vector<const Catalogue*>& files, int dim, int N, const ExploreParams& p);
  struct Result {
    std::optional<FamilyRecord> family;  // kind trace / vertex_trace (id, members unset)
    nlohmann::json continuations;        // kind continuations: [{"start", "key"}]
    std::string error;                   // non-empty: the item failed with this message
  };
  // The result of the item, if a file holds it. Not thread safe (reads the files).
  std::optional<Result> find(const ExploreItem& item) const;
  std::size_t size() const { return where_.size(); }

 private:
  std::vector<const Catalogue*> files_;
  std::multimap<std::string, std::pair<std::size_t, long long>> where_;  // hash -> (file, rowid)
};

}  // namespace jamfam
