// Tracing the families of a catalogue (`jamfam trace`): every catalogued packing not yet on
// a known family seeds one; both branches are continued to their ends; every catalogued
// packing lying on the curve (in any integer window of gamma, with that window's key)
// becomes a member, so two seeds on one family, or on its period images, give one family.
// Each pass first attaches packings catalogued since the last pass to the families they lie
// on: one pass, several passes, a resumed or a concurrent pass give the same family set.
// Each family is one transaction: a killed run resumes.
#pragma once
#include <deque>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "continuation.hpp"
#include "family_record.hpp"
#include "jamfam/storage/catalogue.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

// A gamma reduced modulo 1 (gamma + k) is exact to ~1e-16 |k|; an end located to event_tol
// = 1e-12 is inside the family's range if within this of it.
inline constexpr double kGammaRoundOff = 1e-12;

struct TraceParams {
  ContinuationParams continuation;
  // A catalogued packing with the family's key is on the family when its phi_J agrees with
  // the curve, interpolated (cubic Hermite with d phi/d gamma) at its gamma modulo 1, to
  // member_tol. The curve is exact to ~1e-15 at its points; the interpolation error between
  // points was measured at up to 3e-10 with the default max_step 0.01 (bench_families); the
  // catalogue keeps same-key packings more than 1e-9 apart as separate (flagged) rows.
  double member_tol = 1e-8;

  static constexpr const char* kName = "TraceParams";
  template <class S, class V>
  static void fields(S& s, V&& v) {
    v.nested("continuation", s.continuation);
    v.num("member_tol", s.member_tol, open(0, 1e-3));
  }
  void validate() const { params_validate(*this); }
};

struct TraceProgress {
  // duplicates: traced seeds whose curve was already a stored family (a packing outside that
  // family's range, e.g. beyond a failure end); the seed becomes its member, nothing is added.
  // attached: packings catalogued since the last pass that lie on a family already stored.
  // vertices: hyperstatic packings, which seed no family (seeds_total counts the others).
  long families = 0, members = 0, seeds_done = 0, seeds_total = 0, failures = 0, duplicates = 0, attached = 0;
  long vertices = 0;
  // reused: traces taken from trace shards (a merge, TraceShards), not made by this pass.
  long reused = 0;
  // removed: families stored twice (two writers at once, before the writer lock), removed
  // by this pass before it traced (remove_duplicate_families).
  long removed = 0;
  double elapsed_s = 0.0;
};

// The family through the exact onset `start` (certified, re-derived with rp: the params its
// record was made with) as a storable record (members and start_packing_id left for the caller).
template <int D>
FamilyRecord trace_family(const Configuration<D>& start, const ContinuationParams& p,
                          const RederiveParams& rp = {});

// A family's canonical frame puts gamma_min in [-kFrameSlack, 1 - kFrameSlack): an end located
// to event_tol = 1e-12 just below an integer stays in the window above it, far below any
// family's length in gamma.
inline constexpr double kFrameSlack = 1e-9;

// phi of the family at gamma (modulo 1), by cubic Hermite interpolation of its points; NAN
// if gamma + k is outside [gamma_min, gamma_max] for every integer k. Ignores the key: use
// on_family to decide membership.
double family_phi_at(const FamilyRecord& f, double gamma);
// phi of the family at g in its own frame (no reduction), NAN outside [gamma_min, gamma_max].
double curve_phi(const FamilyRecord& f, double g);

// The family's key in the window of g (its own frame); empty if it has none there.
std::string window_key(const FamilyRecord& f, double g);

// True if a packing (gamma in any window, its network key, phi_J) lies on the family: in some
// window k whose key is `key`, gamma reduced to [0, 1) plus k is in the family's range and the
// curve's phi there is within tol of phi.
bool on_family(const FamilyRecord& f, double gamma, const std::string& key, double phi, double tol);

// Whether g's range holds [lo, hi] shifted by some integer (gamma modulo 1), to kFrameSlack.
// Ranges only: use it on families a look-up found through one packing (one network).
bool contains_range(const FamilyRecord& g, double lo, double hi);

// Families by window key, for membership look-ups (pointers must outlive the index).
class FamilyIndex {
 public:
  void add(const FamilyRecord& f);
  // The first family (in the order added) the packing lies on, or nullptr.
  const FamilyRecord* find(double gamma, const std::string& key, double phi, double tol) const;
  // The first family the packing lies on whose range holds [lo, hi] (contains_range), or
  // nullptr: several traces of one network can pass the packing, cut short at different ends
  // (rattler-cage ends of a rattler in another hole).
  const FamilyRecord* find_holding(double gamma, const std::string& key, double phi, double lo, double hi,
                                   double tol) const;
  // The family a link of `from` leads to: one with the link's key through the vertex at phi
  // (curve_phi of `from` there) to tol, looked up at the vertex and, failing that, kLinkOffset
  // off it on the side the link goes: the ends of one vertex are each located to event_tol
  // from their own family, so they differ by up to ~2e-12 in gamma and the vertex may lie
  // just outside the other family's range. nullptr if none.
  static constexpr double kLinkOffset = 1e-9;
  const FamilyRecord* find_link(const FamilyRecord& from, const FamilyLinkRow& l, double tol) const;
  // The first family that is the same curve as f: f's probe point lies on it, or its probe
  // point lies on f (a family cut short by an end that another trace of the curve did not
  // meet, e.g. a rattler-cage end, docs/families.md), or nullptr.
  const FamilyRecord* find_same(const FamilyRecord& f, double tol) const;
  // The first family that holds f's whole curve: f's probe point lies on it and its range
  // holds f's (find_holding). A trace of the curve that reaches beyond every stored one
  // (the other traces were cut short by a rattler-cage end of a rattler in another hole, or a
  // failure end) is not held: stored too, its packings are on no other family. nullptr if none.
  const FamilyRecord* find_containing(const FamilyRecord& f, double tol) const;

 private:
  std::map<std::string, std::vector<const FamilyRecord*>> by_key_;
};

// The traces of shard files made by trace_shard from a catalogue, looked up by start packing
// id. Opening checks each file and reads only which packing each trace starts from; a batch's
// records are read when the pass asks for them (a merge of 10^6 traces does not hold them all).
class TraceShards {
 public:
  TraceShards() = default;
  // The shard files of `cat` made with p's continuation params. InvalidArgument naming the file
  // if one is not a shard file of cat (a different dim or N, packings in it, a trace whose start
  // packing cat does not hold) or holds traces made with other continuation params.
  TraceShards(const std::vector<const Catalogue*>& shards, const Catalogue& cat, const TraceParams& p);
  // The records traced from these packings (what trace_family gives; id, members, mirror and
  // start unset), each once: a record taken is gone. Packings no shard traced are left out.
  // InvalidArgument if a record does not pass through its start packing (rows: cat's,
  // by id; a shard of another catalogue).
  std::map<long, FamilyRecord> take(const std::vector<const PackingRow*>& rows);
  std::size_t size() const { return where_.size(); }

 private:
  std::vector<const Catalogue*> files_;
  std::map<long, std::pair<std::size_t, long>> where_;  // start packing id -> (file, family id)
  double member_tol_ = 0;
};

// threads: workers tracing the packings (in batches, stored in catalogue order): the same
// families, ids and counts for any number. shards: traces made beforehand (TraceShards);
// the pass stores exactly what it would store without them (the same families, ids and rows),
// tracing only the packings no shard traced.
TraceProgress trace_catalogue(Catalogue& cat, const TraceParams& p,
                              const std::function<void(const TraceProgress&)>& report, int threads = 1,
                              TraceShards* shards = nullptr);

// One shard of a trace pass, for a cluster (`jamfam trace --shard k/K --out FILE`): the packings
// a pass over `src` would trace (not hyperstatic, on no stored family, attaching to none) whose
// packing id is k - 1 modulo K, each traced unless a trace this shard made already passes
// through it, and stored with its start packing id in `out`, a catalogue of src's dim and N that
// holds only family tables (no packings; its members empty). src is only read. Resumable: a
// rerun into the same `out` traces only what is missing. Shards overlap a little (two shards
// can trace one curve from different packings); a merge (trace_catalogue with the shards) keeps
// what one pass keeps. Returns families = traces stored, seeds_total = the shard's packings.
// InvalidArgument: k, K out of range (1 <= k <= K <= 100000), out not a shard file of src's
// dim and N, or holding traces made with other continuation params.
TraceProgress trace_shard(const Catalogue& src, Catalogue& out, const TraceParams& p, int k, int K,
                          const std::function<void(const TraceProgress&)>& report, int threads = 1);

// Pairs every family of fams whose mirror partner is not yet known with the family of the
// index through its mirrored probe point (itself if symmetric); stores both directions.
void resolve_mirrors(Catalogue& cat, std::deque<FamilyRecord>& fams, const FamilyIndex& index, double tol);

}  // namespace jamfam
