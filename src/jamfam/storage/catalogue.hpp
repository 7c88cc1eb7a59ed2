// The catalogue: an SQLite database of distinct jammed packings at each gamma, the seeds
// that reached each (basin statistics) and the seeds that failed. Schema: docs/catalogue.md.
//
// Writes go through insert() in one transaction per batch (WAL journal): a run killed at any
// moment keeps every committed batch, and re-running the same command skips the (gamma, seed)
// pairs already present, so it ends with exactly the catalogue an uninterrupted run gives.
// Deduplication at fixed gamma: same network key and |phi_J difference| <= kSamePhi is one
// packing; same key with phi_J further apart is kept as two rows, both flagged.
// The schema also holds the family tables (version 2): their rows are the families' own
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

inline constexpr int kCatalogueSchema = 2;  // 2: + families (v1 files are migrated on open)
inline constexpr double kSamePhi = 1e-9;    // phi_J is exact to ~1e-15; 1e-9 is the flag threshold

// One protocol outcome to store.
struct SeedResult {
  double gamma = 0.0;
  std::uint64_t seed = 0;
  bool certified = false;
  std::string failure;      // when not certified
  std::string network_key;  // when certified
  double phi = 0.0, tau_over_p = 0.0, sxy_over_p = 0.0;
  nlohmann::json record;  // the full packing record (packing-format.md)
};

struct PackingRow {
  long id = 0;
  double gamma = 0.0;
  std::string network_key;
  double phi = 0.0, tau_over_p = 0.0, sxy_over_p = 0.0;
  std::uint64_t first_seed = 0;
  long hits = 0;
  bool flagged = false;
  std::string record;  // JSON text, the record of first_seed
};
struct HitRow {
  double gamma;
  std::uint64_t seed;
  long packing_id;
};
struct FailureRow {
  double gamma;
  std::uint64_t seed;
  std::string reason;
};

class Catalogue {
 public:
  // Open or create. A new file gets the schema and (dim, N). An existing one must be an
  // SQLite file with a jamfam schema of version kCatalogueSchema built for the same dim and N
  // (N = 0: accept any); otherwise FormatError, and the file is not modified.
  static Catalogue open(const std::string& path, int dim, int N, bool create);
  // Open an existing catalogue read-only (stats, export, families, merge inputs): the same
  // checks, no migration, no journal-mode change; writes fail. Version-1 files are read
  // as they are (they have no family tables).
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

  long begin_run(const nlohmann::json& info);  // returns run_id
  void end_run(long run_id, const nlohmann::json& summary);

  // Seeds already done (hit or failure) at gamma.
  std::vector<std::uint64_t> done_seeds(double gamma) const;
  // Store a batch in one transaction; results for (gamma, seed) already present are skipped.
  void insert(const std::vector<SeedResult>& batch);

  std::vector<double> gammas() const;
  std::vector<PackingRow> packings(std::optional<double> gamma = std::nullopt,
                                   const std::string& key = "") const;
  std::vector<HitRow> hits(std::optional<double> gamma = std::nullopt) const;
  std::vector<FailureRow> failures() const;
  nlohmann::json runs() const;

  // Copy every result of `other` into this catalogue (shards -> one): the same dedup as
  // insert(), so merging shards equals one run over the union of their seeds.
  void merge_from(const Catalogue& other);

  // The database, for the rows of tables another layer owns (the families' tables, of the
  // catalogue's schema 2: families/family_store.hpp) through jamfam/storage/sql.hpp.
  sqlite3* sql() const;

  // A canonical text dump of packings, hits and failures (not runs), for comparisons.
  std::string canonical_dump() const;

 private:
  struct Impl;
  explicit Catalogue(std::unique_ptr<Impl> impl, std::string path, int dim, int N);
  static Catalogue open_impl(const std::string& path, int dim, int N, bool create, bool read_only);
  std::unique_ptr<Impl> impl_;
  std::string path_;
  int dim_ = 0, N_ = 0;
};

}  // namespace jamfam
