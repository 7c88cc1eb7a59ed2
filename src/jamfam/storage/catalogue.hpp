// The catalogue: an SQLite database of distinct jammed packings at each gamma, the seeds
// that reached each (basin statistics) and the seeds that failed. Schema: docs/catalogue.md.
//
// Writes go through insert() in one transaction per batch (WAL journal): a run killed at any
// moment keeps every committed batch, and re-running the same command skips the (gamma, seed)
// pairs already present, so it ends with exactly the catalogue an uninterrupted run gives.
// Deduplication at fixed gamma: same network key and |phi_J difference| <= kSamePhi is one
// packing; same key with phi_J further apart is kept as two rows, both flagged.
// The schema also holds the family tables (version 3): their rows are the families' own
// (families/family_store.hpp).
#pragma once
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

struct sqlite3;

namespace jamfam {

// 2: + families; 3: families modulo the period; 4: hyperstatic packings stored (older files are
// migrated on open by a writer; readers read them as they are).
inline constexpr int kCatalogueSchema = 4;
inline constexpr double kSamePhi = 1e-9;  // phi_J is exact to ~1e-15; 1e-9 is the flag threshold

// One protocol outcome to store.
struct SeedResult {
  double gamma = 0.0;
  std::uint64_t seed = 0;
  bool certified = false;
  std::string failure;      // when not certified
  std::string network_key;  // when certified
  double phi = 0.0, tau_over_p = 0.0, sxy_over_p = 0.0;
  nlohmann::json record;     // the full packing record (packing-format.md)
  std::string record_text;   // or its JSON text, stored as it is when not empty (a merge copies rows)
  bool hyperstatic = false;  // certified with Nc > D N' - D + 1 (a vertex of the family graph)
  int n_self_stresses = 1;   // Nc - rank of the rigidity matrix
};

// A packing has two numbers. `id` (the packing_id column) is its row's identity inside this
// file: stable while the file lives (the family tables refer to it), but it follows insertion
// order. `number` is what outputs show (export, stats, families): its rank in (gamma, phi,
// network_key, first_seed) order, which depends only on the seeds done, not on threads, shards,
// restarts or merge order (it changes only when packings are added).
struct PackingRow {
  long id = 0;
  double gamma = 0.0;
  std::string network_key;
  double phi = 0.0, tau_over_p = 0.0, sxy_over_p = 0.0;
  std::uint64_t first_seed = 0;
  long hits = 0;
  bool flagged = false;
  std::string record;  // JSON text, the record of first_seed
  long number = 0;     // the canonical number (above)
  bool hyperstatic = false;
  int n_self_stresses = 1;
};
struct HitRow {
  double gamma;
  std::uint64_t seed;
  long packing_id;      // the row's id (PackingRow::id)
  long packing_number;  // its canonical number (PackingRow::number)
};
struct FailureRow {
  double gamma;
  std::uint64_t seed;
  std::string reason;
};

// The parsed record of a catalogue row; IoError ("catalogue ... is damaged") when the stored
// text is not a JSON object.
nlohmann::json stored_record(const PackingRow& row, const std::string& catalogue);

class Catalogue {
 public:
  // Open or create. A new (or empty, zero-byte) file gets the schema and (dim, N); processes
  // creating one file at once all succeed (one writes the schema, the others wait and find it).
  // An existing one must be an SQLite file with a jamfam schema of version kCatalogueSchema
  // built for the same dim and N (N = 0: accept any); otherwise FormatError, and the file is
  // not modified. A file or directory that cannot be written: IoError. A damaged file
  // (SQLite: "malformed"): IoError with SQLite's reason.
  static Catalogue open(const std::string& path, int dim, int N, bool create);
  // Open an existing catalogue read-only (stats, export, families, merge inputs): the same
  // checks, no migration, no journal-mode change; writes fail. Version-1 files are read
  // as they are (they have no family tables). On read-only media (where SQLite cannot make
  // the -shm file a WAL-mode file needs) the file is opened immutable.
  static Catalogue open_read_only(const std::string& path);
  Catalogue(Catalogue&&) noexcept;
  Catalogue& operator=(Catalogue&&) noexcept;
  ~Catalogue();

  int dim() const { return dim_; }
  // True if the catalogue holds 3D keys of the older key version ("k2;d3": the z mirror not
  // identified). Such keys do not deduplicate against current ones: writing is refused.
  bool has_legacy_3d_keys() const;
  int N() const { return N_; }
  const std::string& path() const { return path_; }

  // Records a run (info: its params and command) and returns its run_id; info gains a random
  // run_uid, the run's identity across merges.
  long begin_run(const nlohmann::json& info);
  void end_run(long run_id, const nlohmann::json& summary);

  // Seeds already done (hit or failure) at gamma.
  std::vector<std::uint64_t> done_seeds(double gamma) const;
  // Store a batch in one transaction; results for (gamma, seed) already present are skipped.
  void insert(const std::vector<SeedResult>& batch);

  std::vector<double> gammas() const;
  // Packing rows in number order; with_records = false leaves each `record` empty (a pass over
  // 10^6 rows then holds ~100 bytes a row, not its record: record_text reads one when needed).
  std::vector<PackingRow> packings(std::optional<double> gamma = std::nullopt, const std::string& key = "",
                                   bool with_records = true) const;
  // The stored record text of packing `id`; CorruptError if the catalogue holds no such row.
  std::string record_text(long id) const;
  std::vector<HitRow> hits(std::optional<double> gamma = std::nullopt) const;
  // How many packing, hit and failure rows it holds (counted, not read).
  struct RowCounts {
    long packings = 0, hits = 0, failures = 0;
  };
  RowCounts row_counts() const;
  std::vector<FailureRow> failures() const;
  nlohmann::json runs() const;

  // Copy every result of the others into this catalogue (shards -> one): the same dedup as
  // insert(), so merging shards equals one run over the union of their seeds. One transaction:
  // all or nothing. Idempotent: merging a catalogue again adds no row (runs included).
  void merge_from(const std::vector<const Catalogue*>& others);
  void merge_from(const Catalogue& other);

  // Folds the write-ahead log into the file and leaves it in rollback-journal mode, so that
  // the file alone is the catalogue (merge builds a new one under a temporary name, then links
  // it into place). IoError if SQLite cannot.
  void fold_journal();

  // The database, for the rows of tables another layer owns (the families' tables, of the
  // catalogue's schema 3: families/family_store.hpp) through jamfam/storage/sql.hpp.
  sqlite3* sql() const;

  // What is wrong with the file, in words (empty: nothing found), at most max_problems: SQLite's
  // integrity and foreign-key checks, then the catalogue's own invariants (hits and failures
  // disjoint, each packing hit, first_seed its smallest seed, each row's gamma, phi, key and
  // first seed those of its stored record). Records are not re-derived here (storage/check.hpp).
  std::vector<std::string> integrity_problems(std::size_t max_problems = 100) const;

  // A canonical text dump of packings, hits and failures (not runs), for comparisons.
  std::string canonical_dump() const;
  // The landscape walk's tables (walk_packings, walks; docs/catalogue.md): created if missing
  // (a writer), and whether they exist (older files have none).
  void ensure_walk_tables();
  bool has_walk_tables() const;

 private:
  struct Impl;
  explicit Catalogue(std::unique_ptr<Impl> impl, std::string path, int dim, int N);
  static Catalogue open_impl(const std::string& path, int dim, int N, bool create, bool read_only);
  void insert_rows(const std::vector<SeedResult>& batch);  // inside the caller's transaction
  void merge_one(const Catalogue& other);                  // inside the caller's transaction
  std::unique_ptr<Impl> impl_;
  std::string path_;
  int dim_ = 0, N_ = 0;
};

// A consistent view for a reader that makes several queries (packings, then hits, ...): while
// it lives, every query on `cat` sees the catalogue as of one moment, even while another
// process writes to it (an SQLite read transaction; WAL lets the writer go on). Not for use
// around writes.
class ReadSnapshot {
 public:
  explicit ReadSnapshot(const Catalogue& cat);
  ~ReadSnapshot();
  ReadSnapshot(const ReadSnapshot&) = delete;
  ReadSnapshot& operator=(const ReadSnapshot&) = delete;

 private:
  sqlite3* db_;
};

}  // namespace jamfam
