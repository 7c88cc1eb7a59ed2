#include "jamfam/storage/catalogue.hpp"

#include <sqlite3.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <random>
#include <sstream>
#include <thread>

#include "jamfam/base/errors.hpp"
#include "jamfam/base/output_file.hpp"
#include "jamfam/geometry/model.hpp"
#include "jamfam/storage/sql.hpp"

namespace jamfam {

namespace fs = std::filesystem;

namespace {

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

// The statements and plain execution of the catalogue's SQLite access (sql.hpp).
using Stmt = SqlStatement;
void exec(sqlite3* db, const char* sql) { sql_exec(db, sql); }

const char* kSchema = R"SQL(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs(
  run_id INTEGER PRIMARY KEY,
  info TEXT NOT NULL,          -- JSON: command, N, gammas, seeds, shard, resolved params, version
  started TEXT NOT NULL,
  ended TEXT,                  -- NULL while running or if interrupted
  summary TEXT);
CREATE TABLE packings(
  packing_id INTEGER PRIMARY KEY,
  gamma REAL NOT NULL,
  network_key TEXT NOT NULL,
  phi REAL NOT NULL,
  tau_over_p REAL NOT NULL,
  sxy_over_p REAL NOT NULL,
  first_seed INTEGER NOT NULL, -- smallest seed that reached it; `record` is from that seed
  flagged INTEGER NOT NULL DEFAULT 0,  -- 1: another row has the same key at this gamma but phi differs by > 1e-9
  record TEXT NOT NULL,        -- the jamfam.packing/1 JSON record (positions, forces, certificate)
  hyperstatic INTEGER NOT NULL DEFAULT 0,      -- 1: Nc > D N' - D + 1, certified by a positive self-stress
  n_self_stresses INTEGER NOT NULL DEFAULT 1); -- Nc - rank of the rigidity matrix (1: isostatic)       -- the jamfam.packing/1 JSON record (positions, forces, certificate)
CREATE INDEX packings_by_key ON packings(gamma, network_key);
CREATE TABLE hits(
  gamma REAL NOT NULL,
  seed INTEGER NOT NULL,
  packing_id INTEGER NOT NULL REFERENCES packings(packing_id),
  PRIMARY KEY(gamma, seed));
CREATE INDEX hits_by_packing ON hits(packing_id);
CREATE TABLE failures(
  gamma REAL NOT NULL,
  seed INTEGER NOT NULL,
  reason TEXT NOT NULL,
  PRIMARY KEY(gamma, seed));
)SQL";

// The families' tables (their rows: families/family_store.cpp).
const char* kFamilySchema = R"SQL(
CREATE TABLE IF NOT EXISTS families(
  family_id INTEGER PRIMARY KEY,
  network_key TEXT NOT NULL,
  start_packing_id INTEGER NOT NULL,
  gamma_min REAL NOT NULL, gamma_max REAL NOT NULL, phi_min REAL NOT NULL, phi_max REAL NOT NULL,
  end_low TEXT NOT NULL, end_high TEXT NOT NULL, detail_low TEXT, detail_high TEXT,
  fit_ok INTEGER NOT NULL, A REAL, gamma0 REAL, phi0 REAL, fit_rms REAL, fit_max_residual REAL,
  sigma_A REAL, sigma_gamma0 REAL, sigma_phi0 REAL,
  params TEXT NOT NULL, end_low_record TEXT, end_high_record TEXT,
  probe_gamma REAL, probe_phi REAL, mirror_key TEXT, mirror_family_id INTEGER,
  origin_family_id INTEGER, origin_side TEXT);
CREATE INDEX IF NOT EXISTS families_by_key ON families(network_key);
CREATE TABLE IF NOT EXISTS family_keys(
  family_id INTEGER NOT NULL, k INTEGER NOT NULL, network_key TEXT NOT NULL, PRIMARY KEY(family_id, k));
CREATE INDEX IF NOT EXISTS family_keys_by_key ON family_keys(network_key);
CREATE TABLE IF NOT EXISTS family_points(
  family_id INTEGER NOT NULL, k INTEGER NOT NULL, gamma REAL NOT NULL, phi REAL NOT NULL,
  dphi_dgamma REAL, sxy_over_p REAL, tau_over_p REAL, min_force REAL, min_gap REAL,
  PRIMARY KEY(family_id, k));
CREATE TABLE IF NOT EXISTS family_links(
  family_id INTEGER NOT NULL, side TEXT NOT NULL, gamma REAL NOT NULL, network_key TEXT NOT NULL,
  direction INTEGER NOT NULL, is_self INTEGER NOT NULL, continues INTEGER NOT NULL DEFAULT 1);
CREATE TABLE IF NOT EXISTS family_members(packing_id INTEGER PRIMARY KEY, family_id INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS family_snapshots(family_id INTEGER NOT NULL, gamma REAL NOT NULL, snapshot TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS explored_vertices(vertex TEXT PRIMARY KEY);
)SQL";

// The landscape walk's tables (families/walk_store.cpp), created by the first `jamfam walk`
// on a catalogue (CREATE IF NOT EXISTS: older files stay readable without them). A walk
// packing is a certified packing found by the walk, not by a seed: no hits, so basin
// statistics never see it; one row per (gamma, network key), a seeded packing's key not
// repeated. walks: one row per gamma walked, its params and outcome.
const char* kWalkSchema = R"SQL(
CREATE TABLE IF NOT EXISTS walk_packings(
  walk_packing_id INTEGER PRIMARY KEY,
  gamma REAL NOT NULL,
  network_key TEXT NOT NULL,
  phi REAL NOT NULL,
  tau_over_p REAL NOT NULL,
  sxy_over_p REAL NOT NULL,
  hyperstatic INTEGER NOT NULL,
  n_self_stresses INTEGER NOT NULL,
  record TEXT NOT NULL,         -- the jamfam.packing/1 record (provenance.protocol "walk")
  UNIQUE(gamma, network_key));
CREATE TABLE IF NOT EXISTS walks(
  gamma REAL PRIMARY KEY,
  params TEXT NOT NULL,         -- WalkParams, resolved (JSON)
  closed INTEGER NOT NULL,      -- 1: nothing was left to expand
  packings INTEGER NOT NULL,    -- the closure's packings (seeded ones included)
  vertices INTEGER NOT NULL,
  edges INTEGER NOT NULL,
  failures INTEGER NOT NULL,
  seconds REAL NOT NULL,
  version TEXT NOT NULL);
)SQL";

// v1 -> v3: the family tables. v2 -> v3: families become curves modulo the period (window
// keys, canonical frame, mirror partner). Version 2 keyed a family by its start window only and
// stored period images twice; its families are derived data that cannot be converted without
// re-tracing, so they are removed (`jamfam trace` traces them again; docs/catalogue.md) and
// their number is kept in meta.v2_families_removed. Runs in one transaction.
void migrate_to_v3(sqlite3* db, int version) {
  sql_transaction(db, [&] {
    if (version == 2) {
      long removed = 0;
      {
        Stmt c(db, "SELECT COUNT(*) FROM families");
        if (c.step()) removed = static_cast<long>(c.i(0));
      }
      exec(
          db,
          "DELETE FROM family_points; DELETE FROM family_links; DELETE FROM family_members; "
          "DELETE FROM family_snapshots; DELETE FROM families; "
          "ALTER TABLE families ADD COLUMN probe_gamma REAL; ALTER TABLE families ADD COLUMN probe_phi REAL; "
          "ALTER TABLE families ADD COLUMN mirror_key TEXT; "
          "ALTER TABLE families ADD COLUMN mirror_family_id INTEGER;");
      Stmt m(db, "INSERT OR REPLACE INTO meta(key, value) VALUES ('v2_families_removed', ?)");
      m.bind(1, std::to_string(removed));
      m.step();
    }
    exec(db, kFamilySchema);
    exec(db, "UPDATE meta SET value = '3' WHERE key = 'schema_version'");
  });
}

bool has_column(sqlite3* db, const char* table, const char* column) {
  Stmt s(db, (std::string("SELECT 1 FROM pragma_table_info('") + table + "') WHERE name = ?").c_str());
  s.bind(1, std::string(column));
  return s.step();
}

// v3 -> v4: hyperstatic packings are certified and stored (two columns on packings). Version 3
// kept them as failures ("not certified: hyperstatic ..."); a failure row holds no configuration,
// so those rows are removed (their number kept in meta.v3_hyperstatic_failures_removed) and a
// resumed `jamfam enumerate` runs exactly those seeds again. Runs in one transaction.
void migrate_to_v4(sqlite3* db) {
  sql_transaction(db, [&] {
    if (!has_column(db, "packings", "hyperstatic"))
      exec(db, "ALTER TABLE packings ADD COLUMN hyperstatic INTEGER NOT NULL DEFAULT 0");
    if (!has_column(db, "packings", "n_self_stresses"))
      exec(db, "ALTER TABLE packings ADD COLUMN n_self_stresses INTEGER NOT NULL DEFAULT 1");
    // Families reached by `jamfam explore` record where from (NULL: seeded by a packing).
    if (!has_column(db, "family_links", "continues"))
      exec(db, "ALTER TABLE family_links ADD COLUMN continues INTEGER NOT NULL DEFAULT 1");
    if (!has_column(db, "families", "origin_family_id"))
      exec(db,
           "ALTER TABLE families ADD COLUMN origin_family_id INTEGER; ALTER TABLE families ADD COLUMN "
           "origin_side TEXT");
    long removed = 0;
    const char* where =
        " FROM failures WHERE reason LIKE 'not certified: hyperstatic%' OR reason LIKE "
        "'not certified at the reported gamma: hyperstatic%'";
    {
      Stmt c(db, (std::string("SELECT COUNT(*)") + where).c_str());
      if (c.step()) removed = static_cast<long>(c.i(0));
    }
    exec(db, (std::string("DELETE") + where).c_str());
    Stmt m(db, "INSERT OR REPLACE INTO meta(key, value) VALUES ('v3_hyperstatic_failures_removed', ?)");
    m.bind(1, std::to_string(removed));
    m.step();
    exec(db, "UPDATE meta SET value = '4' WHERE key = 'schema_version'");
  });
}

}  // namespace

struct Catalogue::Impl {
  sqlite3* db = nullptr;
  bool hyper_columns = true;  // false: a version <= 3 file opened read-only (no hyperstatic rows)
  bool writer = false;
  ~Impl() {
    if (!db) return;
    // A writer folds the write-ahead log into the file before it closes: SQLite does so only
    // when the last connection closes, and a reader still open in this or another process
    // would leave a -wal that a plain copy of the catalogue, or an immutable reader on
    // read-only media, does not see. TRUNCATE leaves it empty; busy (a reader mid-read) is no
    // error: the next writer's close folds it.
    if (writer) sqlite3_exec(db, "PRAGMA wal_checkpoint(TRUNCATE)", nullptr, nullptr, nullptr);
    sqlite3_close(db);
  }
};

Catalogue::Catalogue(std::unique_ptr<Impl> impl, std::string path, int dim, int N)
    : impl_(std::move(impl)), path_(std::move(path)), dim_(dim), N_(N) {}
Catalogue::Catalogue(Catalogue&&) noexcept = default;
Catalogue& Catalogue::operator=(Catalogue&&) noexcept = default;
Catalogue::~Catalogue() = default;

Catalogue Catalogue::open_read_only(const std::string& path) { return open_impl(path, 0, 0, false, true); }

Catalogue Catalogue::open(const std::string& path, int dim, int N, bool create) {
  std::error_code ec;
  const bool existed = fs::exists(path, ec);
  try {
    return open_impl(path, dim, N, create, false);
  } catch (...) {
    // A file this call created and could not make a catalogue of (a full disk) is removed
    // while it is still empty: no 0-byte "catalogue" is left behind. (Size 0: no concurrent
    // creator has written its schema into it.)
    if (create && !existed && fs::exists(path, ec) && fs::file_size(path, ec) == 0) {
      for (const char* ext : {"-wal", "-shm", "-journal"}) fs::remove(path + ext, ec);
      fs::remove(path, ec);
    }
    throw;
  }
}

namespace {

// Reads the meta table into `meta`; returns SQLite's result code (SQLITE_OK or the error).
int read_meta(sqlite3* db, std::map<std::string, std::string>& meta) {
  sqlite3_stmt* st = nullptr;
  int rc = sqlite3_prepare_v2(db, "SELECT key, value FROM meta", -1, &st, nullptr);
  if (rc != SQLITE_OK) return rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    const auto* k = sqlite3_column_text(st, 0);
    const auto* v = sqlite3_column_text(st, 1);
    meta[k ? reinterpret_cast<const char*>(k) : ""] = v ? reinterpret_cast<const char*>(v) : "";
  }
  sqlite3_finalize(st);
  return rc == SQLITE_DONE ? SQLITE_OK : rc;
}

// "file:PATH?immutable=1" with PATH percent-escaped (URI syntax: '%', '?' and '#' are special).
std::string immutable_uri(const std::string& path) {
  std::string u = "file://";  // + an absolute path: an empty authority, whatever the path
  for (const char ch : fs::absolute(path).string()) {
    if (ch == '%' || ch == '?' || ch == '#') {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", static_cast<unsigned char>(ch));
      u += buf;
    } else {
      u += ch;
    }
  }
  return u + "?immutable=1";
}

// Writes the schema into an empty database, once: BEGIN IMMEDIATE serialises concurrent
// creators (the second waits on the busy timeout, then finds the schema there and leaves it).
// A database that already has tables is left alone (validation then judges it).
void create_schema_once(sqlite3* db, int dim, int N) {
  sql_transaction(db, [&] {
    const bool empty = [&] {
      Stmt q(db, "SELECT COUNT(*) FROM sqlite_master");
      q.step();
      return q.i(0) == 0;
    }();
    if (empty) {
      exec(db, kSchema);
      exec(db, kFamilySchema);
      Stmt m(db, "INSERT INTO meta(key, value) VALUES (?, ?)");
      for (const auto& [k, v] : std::vector<std::pair<std::string, std::string>>{
               {"format", "jamfam.catalogue"},
               {"schema_version", std::to_string(kCatalogueSchema)},
               {"dim", std::to_string(dim)},
               {"N", std::to_string(N)},
               {"created", now_utc()},
               {"created_by", std::string("jamfam ") + JAMFAM_VERSION}}) {
        m.bind(1, k).bind(2, v);
        m.step();
        m.reset();
      }
    }
  });
}

// Switches to the WAL journal (readers and one writer at once). The switch needs the file to
// itself, and SQLite answers "busy" at once, without the busy handler, while another process
// holds it (e.g. creators racing on one new file): retried for up to the busy timeout.
void use_wal(sqlite3* db) {
  for (int attempt = 0;; ++attempt) {
    sqlite3_stmt* st = nullptr;
    int rc = sqlite3_prepare_v2(db, "PRAGMA journal_mode=WAL", -1, &st, nullptr);
    std::string mode;
    if (rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
      const auto* t = sqlite3_column_text(st, 0);
      mode = t ? reinterpret_cast<const char*>(t) : "";
      rc = SQLITE_OK;
    }
    sqlite3_finalize(st);
    if (rc == SQLITE_OK && mode == "wal") return;
    const bool busy =
        (rc & 0xff) == SQLITE_BUSY || (rc & 0xff) == SQLITE_LOCKED || (rc == SQLITE_OK && mode != "wal");
    if (!busy || attempt >= 1000) {
      if (rc != SQLITE_OK) sql_fail(db, rc, false);
      throw IoError(sql_where(db) + ": cannot switch to the WAL journal (mode stays '" + mode + "')");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace

Catalogue Catalogue::open_impl(const std::string& path, int dim, int N, bool create, bool read_only) {
  const bool exists = fs::exists(path);
  if (!exists && !create) throw IoError("catalogue '" + path + "' does not exist");
  if (exists && fs::is_directory(path)) throw FormatError("catalogue '" + path + "' is a directory");
  if (create && (dim != 2 && dim != 3)) throw InvalidArgument("catalogue: dim must be 2 or 3 to create one");
  if (create && N < 2) throw InvalidArgument("catalogue: N must be >= 2 to create one");
  if (!read_only) {
    // A writer needs the file and its directory (SQLite's -wal and -shm files live there).
    const fs::path dir = fs::absolute(path).parent_path();
    if (exists && ::access(path.c_str(), W_OK) != 0)
      throw IoError("catalogue '" + path + "' cannot be written: " + std::strerror(errno));
    if (::access(dir.c_str(), W_OK) != 0)
      throw IoError("catalogue '" + path + "': its directory '" + dir.string() +
                    "' cannot be written (SQLite keeps its journal there): " + std::strerror(errno));
  }
  auto impl = std::make_unique<Impl>();
  impl->writer = !read_only;
  const int flags =
      (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0)) |
      SQLITE_OPEN_NOMUTEX;
  if (sqlite3_open_v2(path.c_str(), &impl->db, flags, nullptr) != SQLITE_OK)
    throw IoError("cannot open catalogue '" + path + "': " + sqlite3_errmsg(impl->db));
  sqlite3_busy_timeout(impl->db, 10000);
  if (create) create_schema_once(impl->db, dim, N);
  // Validate before touching anything: an SQLite file with our meta table and version.
  std::map<std::string, std::string> meta;
  int rc = read_meta(impl->db, meta);
  if (read_only && ((rc & 0xff) == SQLITE_CANTOPEN || (rc & 0xff) == SQLITE_READONLY)) {
    // Read-only media: a WAL-mode file cannot be read without creating its -shm file next to
    // it. Nobody can write there either, so the file is read as immutable (no locks, no -shm)
    // -- unless a -wal with committed pages lies beside it, which immutable would ignore.
    std::error_code ec;
    if (fs::exists(path + "-wal", ec) && fs::file_size(path + "-wal", ec) > 0)
      throw IoError("cannot read catalogue '" + path + "' on read-only media: its journal '" + path +
                    "-wal' holds pages not yet in the file (open it once where it can be written)");
    sqlite3_close(impl->db);
    impl->db = nullptr;
    if (sqlite3_open_v2(immutable_uri(path).c_str(), &impl->db, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI,
                        nullptr) != SQLITE_OK)
      throw IoError("cannot open catalogue '" + path + "': " + sqlite3_errmsg(impl->db));
    meta.clear();
    rc = read_meta(impl->db, meta);
  }
  sqlite3* db = impl->db;
  if ((rc & 0xff) == SQLITE_CORRUPT) sql_fail(db, rc, false);
  if (rc != SQLITE_OK && (rc & 0xff) != SQLITE_ERROR && (rc & 0xff) != SQLITE_NOTADB)  // busy, I/O, ...
    throw IoError("cannot read catalogue '" + path + "': " + sqlite3_errmsg(db));
  if (rc != SQLITE_OK)
    throw FormatError(
        "'" + path + "' is not a jamfam catalogue (" +
        (fs::file_size(path) == 0 ? std::string("an empty file") : std::string(sqlite3_errmsg(db))) + ")");
  if (meta["format"] != "jamfam.catalogue")
    throw FormatError("'" + path + "' is not a jamfam catalogue (meta.format missing)");
  int version = std::atoi(meta["schema_version"].c_str());
  if (meta["schema_version"] != std::to_string(version)) version = -1;
  if (version > kCatalogueSchema)
    throw FormatError("catalogue '" + path + "' has schema version " + std::to_string(version) +
                      ", newer than this jamfam (" + std::to_string(kCatalogueSchema) + "): upgrade jamfam");
  if (version != kCatalogueSchema && version != 1 && version != 2 && version != 3)
    throw FormatError("catalogue '" + path + "' has unknown schema version '" + meta["schema_version"] + "'");
  // meta.dim and meta.N exactly as jamfam writes them: an edited or damaged value (N = 7 or
  // 'abc', dim = 5) is refused by every reader and writer, never read as 0 or as its digits.
  const std::string sdim = meta.count("dim") ? meta["dim"] : std::string("2");  // before 3D: disks
  if (sdim != "2" && sdim != "3")
    throw FormatError("catalogue '" + path + "': meta.dim must be 2 or 3, got '" + sdim + "'");
  const std::string sN = meta["N"];
  const bool digits =
      !sN.empty() && sN.size() <= 6 && sN.find_first_not_of("0123456789") == std::string::npos;
  const int fdim = sdim == "3" ? 3 : 2, fN = digits ? std::stoi(sN) : -1;
  if (!is_valid_particle_count(fN))
    throw FormatError("catalogue '" + path + "': meta.N must be an even number of particles in [2, " +
                      std::to_string(kMaxParticles) + "], got '" + sN + "'");
  if (dim != 0 && fdim != dim)
    throw FormatError("catalogue '" + path + "' holds dim = " + std::to_string(fdim) +
                      " packings, not dim = " + std::to_string(dim));
  if (N != 0 && fN != N)
    throw FormatError("catalogue '" + path + "' was built for N = " + std::to_string(fN) +
                      ", not N = " + std::to_string(N));
  // A writer migrates to the current schema below; a reader reads what is there.
  impl->hyper_columns = !read_only || has_column(db, "packings", "hyperstatic");
  Catalogue c(std::move(impl), path, fdim, fN);
  if (read_only) return c;
  if (c.has_legacy_3d_keys())
    throw FormatError("catalogue '" + path +
                      "' holds 3D network keys of an older jamfam (k2: mirror images z -> -z kept "
                      "apart); enumerate into a new catalogue");
  use_wal(db);
  exec(db, "PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;");
  if (version == 1 || version == 2) migrate_to_v3(db, version);
  if (version <= 3) migrate_to_v4(db);
  // Columns added to version 4 while it was current (family_links.continues): files written
  // before them get them on the first writer's open (a reader reads them as absent).
  if (!has_column(db, "family_links", "continues"))
    exec(db, "ALTER TABLE family_links ADD COLUMN continues INTEGER NOT NULL DEFAULT 1");
  return c;
}

long Catalogue::begin_run(const nlohmann::json& info) {
  // run_uid: the run's identity when catalogues are merged (merging twice adds it once); two
  // runs with the same params in the same second are still two runs.
  nlohmann::json with_uid = info;
  if (!with_uid.contains("run_uid")) {
    std::random_device rd;
    char uid[20];
    std::snprintf(uid, sizeof uid, "%08x%08x", rd(), rd());
    with_uid["run_uid"] = uid;
  }
  Stmt s(impl_->db, "INSERT INTO runs(info, started) VALUES (?, ?)");
  s.bind(1, with_uid.dump()).bind(2, now_utc());
  s.step();
  return static_cast<long>(sqlite3_last_insert_rowid(impl_->db));
}

void Catalogue::end_run(long run_id, const nlohmann::json& summary) {
  Stmt s(impl_->db, "UPDATE runs SET ended = ?, summary = ? WHERE run_id = ?");
  s.bind(1, now_utc()).bind(2, summary.dump()).bind(3, static_cast<long long>(run_id));
  s.step();
}

std::vector<std::uint64_t> Catalogue::done_seeds(double gamma) const {
  std::vector<std::uint64_t> out;
  Stmt s(impl_->db,
         "SELECT seed FROM hits WHERE gamma = ?1 UNION SELECT seed FROM failures WHERE gamma = ?1");
  s.bind(1, gamma);
  while (s.step()) out.push_back(static_cast<std::uint64_t>(s.i(0)));
  return out;
}

void Catalogue::insert(const std::vector<SeedResult>& batch) {
  sql_transaction(impl_->db, [&] { insert_rows(batch); });
}

void Catalogue::insert_rows(const std::vector<SeedResult>& batch) {
  sqlite3* db = impl_->db;
  {
    Stmt seen(db,
              "SELECT 1 FROM hits WHERE gamma = ?1 AND seed = ?2 UNION ALL "
              "SELECT 1 FROM failures WHERE gamma = ?1 AND seed = ?2");
    Stmt same_key(db, "SELECT packing_id, phi, first_seed FROM packings WHERE gamma = ? AND network_key = ?");
    Stmt add_packing(
        db,
        "INSERT INTO packings(gamma, network_key, phi, tau_over_p, sxy_over_p, first_seed, flagged, record, "
        "hyperstatic, n_self_stresses) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
    Stmt flag(db, "UPDATE packings SET flagged = 1 WHERE gamma = ? AND network_key = ?");
    Stmt lower_seed(db,
                    "UPDATE packings SET first_seed = ?, phi = ?, tau_over_p = ?, sxy_over_p = ?, record = ? "
                    "WHERE packing_id = ?");
    Stmt add_hit(db, "INSERT INTO hits(gamma, seed, packing_id) VALUES (?, ?, ?)");
    Stmt add_fail(db, "INSERT INTO failures(gamma, seed, reason) VALUES (?, ?, ?)");
    for (const auto& r : batch) {
      const auto seed = static_cast<long long>(r.seed);
      seen.bind(1, r.gamma).bind(2, seed);
      const bool already = seen.step();
      seen.reset();
      if (already) continue;
      if (!r.certified) {
        add_fail.bind(1, r.gamma).bind(2, seed).bind(3, r.failure);
        add_fail.step();
        add_fail.reset();
        continue;
      }
      same_key.bind(1, r.gamma).bind(2, r.network_key);
      long match = -1;
      long long match_seed = 0;
      bool any_same_key = false;
      double best = kSamePhi;
      while (same_key.step()) {  // the nearest row within kSamePhi
        any_same_key = true;
        const double d = std::abs(same_key.d(1) - r.phi);
        if (d <= best) best = d, match = static_cast<long>(same_key.i(0)), match_seed = same_key.i(2);
      }
      same_key.reset();
      if (match < 0) {
        add_packing.bind(1, r.gamma)
            .bind(2, r.network_key)
            .bind(3, r.phi)
            .bind(4, r.tau_over_p)
            .bind(5, r.sxy_over_p);
        add_packing.bind(6, seed)
            .bind(7, static_cast<long long>(any_same_key ? 1 : 0))
            .bind(8, r.record_text.empty() ? r.record.dump() : r.record_text)
            .bind(9, static_cast<long long>(r.hyperstatic ? 1 : 0))
            .bind(10, static_cast<long long>(r.n_self_stresses));
        add_packing.step();
        add_packing.reset();
        match = static_cast<long>(sqlite3_last_insert_rowid(db));
        if (any_same_key) {
          flag.bind(1, r.gamma).bind(2, r.network_key);
          flag.step();
          flag.reset();
        }
      } else if (seed < match_seed) {
        // Keep the record of the smallest seed: the row does not depend on insertion order.
        lower_seed.bind(1, seed)
            .bind(2, r.phi)
            .bind(3, r.tau_over_p)
            .bind(4, r.sxy_over_p)
            .bind(5, r.record_text.empty() ? r.record.dump() : r.record_text);
        lower_seed.bind(6, static_cast<long long>(match));
        lower_seed.step();
        lower_seed.reset();
      }
      add_hit.bind(1, r.gamma).bind(2, seed).bind(3, static_cast<long long>(match));
      add_hit.step();
      add_hit.reset();
    }
  }
}

std::vector<double> Catalogue::gammas() const {
  std::vector<double> g;
  Stmt s(impl_->db, "SELECT gamma FROM hits UNION SELECT gamma FROM failures ORDER BY 1");
  while (s.step()) g.push_back(s.d(0));
  return g;
}

// The packings with their canonical number: rank in (gamma, phi, network_key, first_seed)
// order over the whole catalogue. Each term is a function of the seeds done (first_seed is the
// smallest, and its record gives phi), so the number does not depend on threads, shards,
// restarts or merge order; packing_id (the rowid) is the stable internal identity.
const char* kNumbered =
    "(SELECT p.*, ROW_NUMBER() OVER (ORDER BY p.gamma, p.phi, p.network_key, p.first_seed) AS number "
    "FROM packings p)";
const char* kNumberedLight =
    "(SELECT p.packing_id, p.gamma, p.network_key, p.phi, p.tau_over_p, p.sxy_over_p, p.first_seed, "
    "p.flagged, "
    "p.hyperstatic, p.n_self_stresses, "
    "ROW_NUMBER() OVER (ORDER BY p.gamma, p.phi, p.network_key, p.first_seed) AS number FROM packings p)";
const char* kNumberedLightV1 =  // a file read as it is, made before the hyperstatic columns
    "(SELECT p.packing_id, p.gamma, p.network_key, p.phi, p.tau_over_p, p.sxy_over_p, p.first_seed, "
    "p.flagged, "
    "ROW_NUMBER() OVER (ORDER BY p.gamma, p.phi, p.network_key, p.first_seed) AS number FROM packings p)";

std::string Catalogue::record_text(long id) const {
  Stmt s(impl_->db, "SELECT record FROM packings WHERE packing_id = ?");
  s.bind(1, static_cast<long long>(id));
  if (!s.step()) throw CorruptError("catalogue '" + path_ + "' holds no packing " + std::to_string(id));
  return s.s(0);
}

std::vector<PackingRow> Catalogue::packings(std::optional<double> gamma, const std::string& key,
                                            bool with_records) const {
  std::string sql =
      "SELECT p.packing_id, p.gamma, p.network_key, p.phi, p.tau_over_p, p.sxy_over_p, p.first_seed, "
      "(SELECT COUNT(*) FROM hits h WHERE h.packing_id = p.packing_id), p.flagged, ";
  sql += with_records ? "p.record" : "''";
  sql += ", p.number, ";
  sql += impl_->hyper_columns ? "p.hyperstatic, p.n_self_stresses FROM " : "0, 1 FROM ";
  // Without records the numbering runs over the other columns only (the window's sort would
  // copy every record otherwise).
  sql += with_records ? kNumbered : impl_->hyper_columns ? kNumberedLight : kNumberedLightV1;
  sql += " p WHERE 1";
  if (gamma) sql += " AND p.gamma = ?1";
  if (!key.empty()) sql += " AND p.network_key = ?2";
  sql += " ORDER BY p.number";
  Stmt s(impl_->db, sql.c_str());
  if (gamma) s.bind(1, *gamma);
  if (!key.empty()) s.bind(2, key);
  std::vector<PackingRow> out;
  while (s.step())
    out.push_back({static_cast<long>(s.i(0)), s.d(1), s.s(2), s.d(3), s.d(4), s.d(5),
                   static_cast<std::uint64_t>(s.i(6)), static_cast<long>(s.i(7)), s.i(8) != 0, s.s(9),
                   static_cast<long>(s.i(10)), s.i(11) != 0, static_cast<int>(s.i(12))});
  return out;
}

Catalogue::RowCounts Catalogue::row_counts() const {
  Stmt s(
      impl_->db,
      "SELECT (SELECT COUNT(*) FROM packings), (SELECT COUNT(*) FROM hits), (SELECT COUNT(*) FROM failures)");
  s.step();
  return {static_cast<long>(s.i(0)), static_cast<long>(s.i(1)), static_cast<long>(s.i(2))};
}

std::vector<HitRow> Catalogue::hits(std::optional<double> gamma) const {
  std::string sql = "SELECT h.gamma, h.seed, h.packing_id, p.number FROM hits h JOIN ";
  sql += kNumbered;
  sql += " p ON p.packing_id = h.packing_id";
  if (gamma) sql += " WHERE h.gamma = ?1";
  sql += " ORDER BY h.gamma, h.seed";
  Stmt s(impl_->db, sql.c_str());
  if (gamma) s.bind(1, *gamma);
  std::vector<HitRow> out;
  while (s.step())
    out.push_back(
        {s.d(0), static_cast<std::uint64_t>(s.i(1)), static_cast<long>(s.i(2)), static_cast<long>(s.i(3))});
  return out;
}

std::vector<FailureRow> Catalogue::failures() const {
  Stmt s(impl_->db, "SELECT gamma, seed, reason FROM failures ORDER BY gamma, seed");
  std::vector<FailureRow> out;
  while (s.step()) out.push_back({s.d(0), static_cast<std::uint64_t>(s.i(1)), s.s(2)});
  return out;
}

nlohmann::json Catalogue::runs() const {
  Stmt s(impl_->db, "SELECT run_id, info, started, ended, summary FROM runs ORDER BY run_id");
  nlohmann::json out = nlohmann::json::array();
  auto parse = [&](const std::string& text, long long id) {
    try {
      return nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw CorruptError("catalogue '" + path_ + "' is damaged: run " + std::to_string(id) +
                         " is not valid JSON (" + bounded_message(e.what()) + ")");
    }
  };
  while (s.step())
    out.push_back({{"run_id", s.i(0)},
                   {"info", parse(s.s(1), s.i(0))},
                   {"started", s.s(2)},
                   {"ended", s.null(3) ? nlohmann::json(nullptr) : nlohmann::json(s.s(3))},
                   {"summary", s.null(4) ? nlohmann::json(nullptr) : parse(s.s(4), s.i(0))}});
  return out;
}

bool Catalogue::has_legacy_3d_keys() const {
  if (dim_ != 3) return false;
  Stmt q(impl_->db, "SELECT 1 FROM packings WHERE network_key LIKE 'k2;d3;%' LIMIT 1");
  return q.step();
}

void Catalogue::merge_from(const Catalogue& other) { merge_from(std::vector<const Catalogue*>{&other}); }

void Catalogue::merge_from(const std::vector<const Catalogue*>& others) {
  for (const Catalogue* o : others) {
    if (o->has_legacy_3d_keys())
      throw FormatError("merge: '" + o->path_ +
                        "' holds 3D network keys of an older jamfam (k2: mirror images z -> -z kept apart); "
                        "they would not deduplicate against current keys");
    if (o->dim_ != dim_ || o->N_ != N_)
      throw FormatError("merge: '" + o->path_ + "' holds dim = " + std::to_string(o->dim_) +
                        ", N = " + std::to_string(o->N_) + " packings; '" + path_ +
                        "' holds dim = " + std::to_string(dim_) + ", N = " + std::to_string(N_));
  }
  // A page cache of up to 256 MiB while merging (SQLite's default is 2 MiB): the look-ups of
  // every row (seen, same key) otherwise go to the file through a read() each, and the pages
  // of the one transaction spill to the log before its commit.
  exec(impl_->db, "PRAGMA cache_size = -262144");
  // One transaction: a merge killed part-way leaves this catalogue as it was.
  sql_transaction(impl_->db, [&] {
    for (const Catalogue* o : others) merge_one(*o);
  });
  exec(impl_->db, "PRAGMA cache_size = -2000");
}

void Catalogue::merge_one(const Catalogue& other) {
  const ReadSnapshot view(other);  // a shard still being written is read as of one moment
  sqlite3* src = other.impl_->db;
  {
    Stmt orphan(
        src, "SELECT packing_id FROM hits WHERE packing_id NOT IN (SELECT packing_id FROM packings) LIMIT 1");
    if (orphan.step())
      throw CorruptError("catalogue '" + other.path_ + "' is damaged: a hit names packing " +
                         std::to_string(orphan.i(0)) + ", which it does not hold");
  }
  // Streamed in chunks, so that a shard's records need not fit in memory (10^6 N = 32 rows are
  // ~7.5 GB): first each packing's first-seed hit, which carries its record (copied as stored),
  // then the other hits, in (gamma, seed) order each.
  constexpr std::size_t kChunk = 4096;
  auto stream = [&](bool first) {
    std::string sql =
        "SELECT h.gamma, h.seed, p.network_key, p.phi, p.tau_over_p, p.sxy_over_p, p.hyperstatic, "
        "p.n_self_stresses, p.packing_id";
    sql += first ? ", p.record" : "";
    // CROSS JOIN: hits outer, scanned in (gamma, seed) order by their primary key, each packing
    // found by its id: no sort (which would copy every record to a temporary file).
    sql += " FROM hits h CROSS JOIN packings p ON p.packing_id = h.packing_id WHERE h.seed ";
    sql += first ? "=" : "!=";
    sql += " p.first_seed ORDER BY h.gamma, h.seed";
    Stmt s(src, sql.c_str());
    std::vector<SeedResult> chunk;
    while (s.step()) {
      SeedResult r;
      r.gamma = s.d(0);
      r.seed = static_cast<std::uint64_t>(s.i(1));
      r.certified = true;
      r.network_key = s.s(2);
      r.phi = s.d(3), r.tau_over_p = s.d(4), r.sxy_over_p = s.d(5);
      r.hyperstatic = s.i(6) != 0;
      r.n_self_stresses = static_cast<int>(s.i(7));
      if (first) {
        r.record_text = s.s(9);
        // A record cut short (a damaged page, a truncated write) is refused here; its content is
        // not re-parsed (that was half the merge's time at N = 32): `jamfam check` and the
        // catalogue's integrity check read every record.
        const auto b = r.record_text.find_first_not_of(" \t\r\n");
        const auto e = r.record_text.find_last_not_of(" \t\r\n");
        if (b == std::string::npos || r.record_text[b] != '{' || r.record_text[e] != '}')
          throw CorruptError("catalogue '" + other.path_ + "' is damaged: the record of packing " +
                             std::to_string(s.i(8)) + " is not a valid record (not a JSON object)");
      }
      chunk.push_back(std::move(r));
      if (chunk.size() == kChunk) insert_rows(chunk), chunk.clear();
    }
    insert_rows(chunk);
  };
  stream(true);
  stream(false);
  std::vector<SeedResult> failed;
  for (const auto& f : other.failures()) {
    SeedResult r;
    r.gamma = f.gamma;
    r.seed = f.seed;
    r.failure = f.reason;
    failed.push_back(std::move(r));
  }
  insert_rows(failed);
  // Keep the shard's run history, each run once: a run already here (the same run_uid; for
  // runs recorded before run_uid, the same info apart from merged_from and the same start and
  // end) is not added again, so re-running a merge adds nothing.
  auto same_run = [](nlohmann::json a, nlohmann::json b) {
    if (a["info"].contains("run_uid") || b["info"].contains("run_uid"))
      return a["info"].value("run_uid", std::string()) == b["info"].value("run_uid", std::string());
    a["info"].erase("merged_from");
    b["info"].erase("merged_from");
    a.erase("run_id");
    b.erase("run_id");
    return a == b;
  };
  const nlohmann::json have = runs();
  for (const auto& run : other.runs()) {
    bool dup = false;
    for (const auto& h : have) dup = dup || same_run(h, run);
    if (dup) continue;
    Stmt s(impl_->db, "INSERT INTO runs(info, started, ended, summary) VALUES (?, ?, ?, ?)");
    nlohmann::json info = run["info"];
    if (!info.contains("merged_from")) info["merged_from"] = utf8_text(other.path_);
    s.bind(1, info.dump()).bind(2, run["started"].get<std::string>());
    if (run["ended"].is_null())
      s.bind_null(3);
    else
      s.bind(3, run["ended"].get<std::string>());
    if (run["summary"].is_null())
      s.bind_null(4);
    else
      s.bind(4, run["summary"].dump());
    s.step();
  }
}

nlohmann::json stored_record(const PackingRow& row, const std::string& catalogue) {
  try {
    nlohmann::json j = nlohmann::json::parse(row.record);
    if (!j.is_object()) throw std::runtime_error("not a JSON object");
    return j;
  } catch (const std::exception& e) {
    throw CorruptError("catalogue '" + catalogue + "' is damaged: the record of packing " +
                       std::to_string(row.id) + " is not a valid record (" + bounded_message(e.what()) + ")");
  }
}

sqlite3* Catalogue::sql() const { return impl_->db; }

void Catalogue::fold_journal() {
  Stmt q(impl_->db, "PRAGMA journal_mode=DELETE");
  if (!q.step() || q.s(0) != "delete")
    throw IoError("catalogue '" + path_ + "': cannot fold the journal into the file (" +
                  sqlite3_errmsg(impl_->db) + ")");
}

ReadSnapshot::ReadSnapshot(const Catalogue& cat) : db_(cat.sql()) { exec(db_, "BEGIN DEFERRED"); }
ReadSnapshot::~ReadSnapshot() { sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr); }

void Catalogue::ensure_walk_tables() { exec(impl_->db, kWalkSchema); }

bool Catalogue::has_walk_tables() const {
  Stmt q(impl_->db, "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'walk_packings'");
  q.step();
  return q.i(0) > 0;
}

std::string Catalogue::canonical_dump() const {
  std::ostringstream os;
  os.precision(17);
  std::map<long, std::string> key_of;
  for (const auto& p : packings()) {
    os << "P " << p.gamma << ' ' << p.network_key << ' ' << p.phi << ' ' << p.first_seed << ' ' << p.hits
       << ' ' << p.flagged << ' ' << p.hyperstatic << ' ' << p.n_self_stresses << ' ' << p.record << '\n';
    std::ostringstream k;
    k.precision(17);
    k << p.network_key << " " << p.phi;
    key_of[p.id] = k.str();
  }
  for (const auto& h : hits()) os << "H " << h.gamma << ' ' << h.seed << ' ' << key_of[h.packing_id] << '\n';
  for (const auto& f : failures()) os << "F " << f.gamma << ' ' << f.seed << ' ' << f.reason << '\n';
  return os.str();
}

std::vector<std::string> Catalogue::integrity_problems(std::size_t max_problems) const {
  sqlite3* db = impl_->db;
  std::vector<std::string> out;
  auto add = [&](std::string s) {
    if (out.size() < max_problems) out.push_back(std::move(s));
  };
  {  // SQLite's own: pages, indexes, constraints
    Stmt q(db, "PRAGMA integrity_check(100)");
    while (q.step())
      if (q.s(0) != "ok") add("SQLite integrity_check: " + q.s(0));
  }
  {
    Stmt q(db, "PRAGMA foreign_key_check");
    while (q.step()) add("foreign key: a row of " + q.s(0) + " names a missing " + q.s(2) + " row");
  }
  if (!out.empty()) return out;  // the rows below may not be readable
  {
    Stmt q(db,
           "SELECT h.gamma, h.seed FROM hits h JOIN failures f ON f.gamma = h.gamma AND f.seed = h.seed "
           "LIMIT 10");
    while (q.step())
      add("seed " + std::to_string(q.i(1)) + " at gamma " + std::to_string(q.d(0)) +
          " is both a hit and a failure");
  }
  {
    Stmt q(db,
           "SELECT p.packing_id, p.first_seed, MIN(h.seed), COUNT(h.seed) FROM packings p "
           "LEFT JOIN hits h ON h.packing_id = p.packing_id GROUP BY p.packing_id");
    while (q.step()) {
      const std::string id = "packing " + std::to_string(q.i(0));
      if (q.i(3) == 0)
        add(id + " has no hits");
      else if (q.i(1) != q.i(2))
        add(id + ": first_seed " + std::to_string(q.i(1)) + " is not its smallest seed " +
            std::to_string(q.i(2)));
    }
  }
  for (const auto& p : packings()) {  // each row against its own record
    const std::string id = "packing " + std::to_string(p.id);
    nlohmann::json j;
    try {
      j = stored_record(p, path_);
    } catch (const CorruptError& e) {
      add(e.what());
      continue;
    }
    auto num_is = [&](const char* k, double v) {
      return j.contains(k) && j[k].is_number() && j[k].get<double>() == v;
    };
    if (!num_is("gamma", p.gamma)) add(id + ": the record's gamma differs from the row's");
    if (!num_is("phi", p.phi)) add(id + ": the record's phi differs from the row's");
    if (j.value("network_key", std::string()) != p.network_key)
      add(id + ": the record's network_key differs from the row's");
    const auto prov = j.find("provenance");
    if (prov == j.end() || !prov->is_object() || !prov->contains("seed") ||
        !(*prov)["seed"].is_number_unsigned() || (*prov)["seed"].get<std::uint64_t>() != p.first_seed)
      add(id + ": the record's provenance.seed is not the row's first_seed");
    const auto cert = j.find("certificate");
    const bool has_cert = cert != j.end() && cert->is_object();
    const auto hy = has_cert ? cert->find("hyperstatic") : j.end();
    const auto ns = has_cert ? cert->find("n_self_stresses") : j.end();
    // Records written before schema 4 have neither field: isostatic, one self-stress.
    const bool rec_hyper = has_cert && hy != cert->end() && hy->is_boolean() && hy->get<bool>();
    const long rec_ns = !has_cert                 ? -1
                        : ns == cert->end()       ? 1
                        : ns->is_number_integer() ? ns->get<long>()
                                                  : -1;
    if (rec_hyper != p.hyperstatic || rec_ns != p.n_self_stresses)
      add(id + ": the record's certificate (hyperstatic, n_self_stresses) differs from the row's");
  }
  return out;
}

}  // namespace jamfam
