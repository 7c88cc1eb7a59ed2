#include "jamfam/storage/catalogue.hpp"

#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <sstream>

#include "jamfam/base/errors.hpp"

namespace jamfam {

namespace {

std::string now_utc() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

// Minimal RAII statement wrapper.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &st_, nullptr) != SQLITE_OK)
      throw FormatError(std::string("catalogue: SQL error: ") + sqlite3_errmsg(db) + " in: " + sql);
  }
  ~Stmt() { sqlite3_finalize(st_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  Stmt& bind(int k, double v) { return check(sqlite3_bind_double(st_, k, v)); }
  Stmt& bind(int k, long long v) { return check(sqlite3_bind_int64(st_, k, v)); }
  Stmt& bind(int k, const std::string& v) {
    return check(sqlite3_bind_text(st_, k, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  Stmt& bind_null(int k) { return check(sqlite3_bind_null(st_, k)); }
  bool step() {
    const int rc = sqlite3_step(st_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw IoError(std::string("catalogue: ") + sqlite3_errmsg(db_));
  }
  void reset() {
    sqlite3_reset(st_);
    sqlite3_clear_bindings(st_);
  }
  double d(int c) const { return sqlite3_column_double(st_, c); }
  long long i(int c) const { return sqlite3_column_int64(st_, c); }
  std::string s(int c) const {
    const auto* p = sqlite3_column_text(st_, c);
    return p ? reinterpret_cast<const char*>(p) : "";
  }
  bool null(int c) const { return sqlite3_column_type(st_, c) == SQLITE_NULL; }

 private:
  Stmt& check(int rc) {
    if (rc != SQLITE_OK) throw IoError(std::string("catalogue: bind failed: ") + sqlite3_errmsg(db_));
    return *this;
  }
  sqlite3* db_;
  sqlite3_stmt* st_ = nullptr;
};

void exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string m = err ? err : "unknown";
    sqlite3_free(err);
    throw IoError("catalogue: " + m);
  }
}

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
  record TEXT NOT NULL);       -- the jamfam.packing/1 JSON record (positions, forces, certificate)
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

const char* kFamilySchema = R"SQL(
CREATE TABLE IF NOT EXISTS families(
  family_id INTEGER PRIMARY KEY,
  network_key TEXT NOT NULL,
  start_packing_id INTEGER NOT NULL,
  gamma_min REAL NOT NULL, gamma_max REAL NOT NULL, phi_min REAL NOT NULL, phi_max REAL NOT NULL,
  end_low TEXT NOT NULL, end_high TEXT NOT NULL, detail_low TEXT, detail_high TEXT,
  fit_ok INTEGER NOT NULL, A REAL, gamma0 REAL, phi0 REAL, fit_rms REAL, fit_max_residual REAL,
  sigma_A REAL, sigma_gamma0 REAL, sigma_phi0 REAL,
  params TEXT NOT NULL, end_low_record TEXT, end_high_record TEXT);
CREATE INDEX IF NOT EXISTS families_by_key ON families(network_key);
CREATE TABLE IF NOT EXISTS family_points(
  family_id INTEGER NOT NULL, k INTEGER NOT NULL, gamma REAL NOT NULL, phi REAL NOT NULL,
  dphi_dgamma REAL, sxy_over_p REAL, tau_over_p REAL, min_force REAL, min_gap REAL,
  PRIMARY KEY(family_id, k));
CREATE TABLE IF NOT EXISTS family_links(
  family_id INTEGER NOT NULL, side TEXT NOT NULL, gamma REAL NOT NULL, network_key TEXT NOT NULL,
  direction INTEGER NOT NULL, is_self INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS family_members(packing_id INTEGER PRIMARY KEY, family_id INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS family_snapshots(family_id INTEGER NOT NULL, gamma REAL NOT NULL, snapshot TEXT NOT NULL);
)SQL";

// v1 -> v2: the family tables. Runs in one transaction.
void migrate_v1_to_v2(sqlite3* db) {
  exec(db, "BEGIN IMMEDIATE");
  try {
    exec(db, kFamilySchema);
    exec(db, "UPDATE meta SET value = '2' WHERE key = 'schema_version'");
    exec(db, "COMMIT");
  } catch (...) {
    sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

}  // namespace

struct Catalogue::Impl {
  sqlite3* db = nullptr;
  ~Impl() {
    if (db) sqlite3_close(db);
  }
};

Catalogue::Catalogue(std::unique_ptr<Impl> impl, std::string path, int dim, int N)
    : impl_(std::move(impl)), path_(std::move(path)), dim_(dim), N_(N) {}
Catalogue::Catalogue(Catalogue&&) noexcept = default;
Catalogue& Catalogue::operator=(Catalogue&&) noexcept = default;
Catalogue::~Catalogue() = default;

Catalogue Catalogue::open_read_only(const std::string& path) { return open_impl(path, 0, 0, false, true); }

Catalogue Catalogue::open(const std::string& path, int dim, int N, bool create) {
  return open_impl(path, dim, N, create, false);
}

Catalogue Catalogue::open_impl(const std::string& path, int dim, int N, bool create, bool read_only) {
  namespace fs = std::filesystem;
  const bool exists = fs::exists(path);
  if (!exists && !create) throw IoError("catalogue '" + path + "' does not exist");
  if (exists && fs::is_directory(path)) throw FormatError("catalogue '" + path + "' is a directory");
  auto impl = std::make_unique<Impl>();
  const int flags =
      (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | (exists ? 0 : SQLITE_OPEN_CREATE)) |
      SQLITE_OPEN_NOMUTEX;
  if (sqlite3_open_v2(path.c_str(), &impl->db, flags, nullptr) != SQLITE_OK)
    throw IoError("cannot open catalogue '" + path + "': " + sqlite3_errmsg(impl->db));
  sqlite3_busy_timeout(impl->db, 10000);
  sqlite3* db = impl->db;
  if (exists) {
    // Validate before touching anything: an SQLite file with our meta table and version.
    std::map<std::string, std::string> meta;
    try {
      Stmt q(db, "SELECT key, value FROM meta");
      while (q.step()) meta[q.s(0)] = q.s(1);
    } catch (const std::exception&) {
      throw FormatError("'" + path +
                        "' is not a jamfam catalogue (not an SQLite database, or no meta table)");
    }
    if (meta["format"] != "jamfam.catalogue")
      throw FormatError("'" + path + "' is not a jamfam catalogue (meta.format missing)");
    int version = std::atoi(meta["schema_version"].c_str());
    if (meta["schema_version"] != std::to_string(version)) version = -1;
    if (version > kCatalogueSchema)
      throw FormatError("catalogue '" + path + "' has schema version " + std::to_string(version) +
                        ", newer than this jamfam (" + std::to_string(kCatalogueSchema) +
                        "): upgrade jamfam");
    if (version != kCatalogueSchema && version != 1)
      throw FormatError("catalogue '" + path + "' has unknown schema version '" + meta["schema_version"] +
                        "'");
    const int fdim = std::atoi(meta["dim"].c_str()), fN = std::atoi(meta["N"].c_str());
    if (dim != 0 && fdim != dim)
      throw FormatError("catalogue '" + path + "' holds dim = " + std::to_string(fdim) +
                        " packings, not dim = " + std::to_string(dim));
    if (N != 0 && fN != N)
      throw FormatError("catalogue '" + path + "' was built for N = " + std::to_string(fN) +
                        ", not N = " + std::to_string(N));
    Catalogue c(std::move(impl), path, fdim, fN);
    if (read_only) return c;
    if (c.has_legacy_3d_keys())
      throw FormatError("catalogue '" + path +
                        "' holds 3D network keys of an older jamfam (k2: mirror images z -> -z kept "
                        "apart); enumerate into a new catalogue");
    exec(db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;");
    if (version == 1) migrate_v1_to_v2(db);
    return c;
  }
  if (dim != 2 && dim != 3) throw InvalidArgument("catalogue: dim must be 2 or 3 to create one");
  if (N < 2) throw InvalidArgument("catalogue: N must be >= 2 to create one");
  exec(db, "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;");
  exec(db, "BEGIN");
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
  exec(db, "COMMIT");
  return Catalogue(std::move(impl), path, dim, N);
}

long Catalogue::begin_run(const nlohmann::json& info) {
  Stmt s(impl_->db, "INSERT INTO runs(info, started) VALUES (?, ?)");
  s.bind(1, info.dump()).bind(2, now_utc());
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
  sqlite3* db = impl_->db;
  exec(db, "BEGIN IMMEDIATE");
  try {
    Stmt seen(db,
              "SELECT 1 FROM hits WHERE gamma = ?1 AND seed = ?2 UNION ALL "
              "SELECT 1 FROM failures WHERE gamma = ?1 AND seed = ?2");
    Stmt same_key(db, "SELECT packing_id, phi, first_seed FROM packings WHERE gamma = ? AND network_key = ?");
    Stmt add_packing(
        db,
        "INSERT INTO packings(gamma, network_key, phi, tau_over_p, sxy_over_p, first_seed, flagged, record) "
        "VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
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
            .bind(8, r.record.dump());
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
            .bind(5, r.record.dump());
        lower_seed.bind(6, static_cast<long long>(match));
        lower_seed.step();
        lower_seed.reset();
      }
      add_hit.bind(1, r.gamma).bind(2, seed).bind(3, static_cast<long long>(match));
      add_hit.step();
      add_hit.reset();
    }
    exec(db, "COMMIT");
  } catch (...) {
    sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

std::vector<double> Catalogue::gammas() const {
  std::vector<double> g;
  Stmt s(impl_->db, "SELECT gamma FROM hits UNION SELECT gamma FROM failures ORDER BY 1");
  while (s.step()) g.push_back(s.d(0));
  return g;
}

std::vector<PackingRow> Catalogue::packings(std::optional<double> gamma, const std::string& key) const {
  std::string sql =
      "SELECT p.packing_id, p.gamma, p.network_key, p.phi, p.tau_over_p, p.sxy_over_p, p.first_seed, "
      "(SELECT COUNT(*) FROM hits h WHERE h.packing_id = p.packing_id), p.flagged, p.record FROM packings p "
      "WHERE 1";
  if (gamma) sql += " AND p.gamma = ?1";
  if (!key.empty()) sql += " AND p.network_key = ?2";
  sql += " ORDER BY p.gamma, p.phi, p.network_key";
  Stmt s(impl_->db, sql.c_str());
  if (gamma) s.bind(1, *gamma);
  if (!key.empty()) s.bind(2, key);
  std::vector<PackingRow> out;
  while (s.step())
    out.push_back({static_cast<long>(s.i(0)), s.d(1), s.s(2), s.d(3), s.d(4), s.d(5),
                   static_cast<std::uint64_t>(s.i(6)), static_cast<long>(s.i(7)), s.i(8) != 0, s.s(9)});
  return out;
}

std::vector<HitRow> Catalogue::hits(std::optional<double> gamma) const {
  std::string sql = "SELECT gamma, seed, packing_id FROM hits";
  if (gamma) sql += " WHERE gamma = ?1";
  sql += " ORDER BY gamma, seed";
  Stmt s(impl_->db, sql.c_str());
  if (gamma) s.bind(1, *gamma);
  std::vector<HitRow> out;
  while (s.step()) out.push_back({s.d(0), static_cast<std::uint64_t>(s.i(1)), static_cast<long>(s.i(2))});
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
  while (s.step())
    out.push_back({{"run_id", s.i(0)},
                   {"info", nlohmann::json::parse(s.s(1))},
                   {"started", s.s(2)},
                   {"ended", s.null(3) ? nlohmann::json(nullptr) : nlohmann::json(s.s(3))},
                   {"summary", s.null(4) ? nlohmann::json(nullptr) : nlohmann::json::parse(s.s(4))}});
  return out;
}

bool Catalogue::has_legacy_3d_keys() const {
  if (dim_ != 3) return false;
  Stmt q(impl_->db, "SELECT 1 FROM packings WHERE network_key LIKE 'k2;d3;%' LIMIT 1");
  return q.step();
}

void Catalogue::merge_from(const Catalogue& other) {
  if (other.has_legacy_3d_keys())
    throw FormatError("merge: '" + other.path_ +
                      "' holds 3D network keys of an older jamfam (k2: mirror images z -> -z kept apart); "
                      "they would not deduplicate against current keys");
  if (other.dim_ != dim_ || other.N_ != N_)
    throw FormatError("merge: '" + other.path_ + "' holds dim = " + std::to_string(other.dim_) +
                      ", N = " + std::to_string(other.N_) + "; '" + path_ +
                      "' holds dim = " + std::to_string(dim_) + ", N = " + std::to_string(N_));
  // Each packing's first-seed hit carries its record; insert those first, then the rest.
  const auto rows = other.packings();
  std::map<long, const PackingRow*> by_id;
  for (const auto& p : rows) by_id[p.id] = &p;
  std::vector<SeedResult> first, rest;
  for (const auto& h : other.hits()) {
    const PackingRow& p = *by_id.at(h.packing_id);
    SeedResult r;
    r.gamma = h.gamma;
    r.seed = h.seed;
    r.certified = true;
    r.network_key = p.network_key;
    r.phi = p.phi;
    r.tau_over_p = p.tau_over_p;
    r.sxy_over_p = p.sxy_over_p;
    if (h.seed == p.first_seed) {
      r.record = nlohmann::json::parse(p.record);
      first.push_back(std::move(r));
    } else {
      rest.push_back(std::move(r));
    }
  }
  for (const auto& f : other.failures()) rest.push_back({f.gamma, f.seed, false, f.reason, "", 0, 0, 0, {}});
  insert(first);
  insert(rest);
  // Keep the shard's run history.
  for (const auto& run : other.runs()) {
    Stmt s(impl_->db, "INSERT INTO runs(info, started, ended, summary) VALUES (?, ?, ?, ?)");
    nlohmann::json info = run["info"];
    info["merged_from"] = other.path_;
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

long Catalogue::add_family(const FamilyRecord& f) {
  sqlite3* db = impl_->db;
  exec(db, "BEGIN IMMEDIATE");
  try {
    Stmt s(db,
           "INSERT INTO families(network_key, start_packing_id, gamma_min, gamma_max, phi_min, phi_max, "
           "end_low, "
           "end_high, detail_low, detail_high, fit_ok, A, gamma0, phi0, fit_rms, fit_max_residual, sigma_A, "
           "sigma_gamma0, sigma_phi0, params, end_low_record, end_high_record) "
           "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
    s.bind(1, f.network_key)
        .bind(2, static_cast<long long>(f.start_packing_id))
        .bind(3, f.gamma_min)
        .bind(4, f.gamma_max);
    s.bind(5, f.phi_min)
        .bind(6, f.phi_max)
        .bind(7, f.end_low)
        .bind(8, f.end_high)
        .bind(9, f.detail_low)
        .bind(10, f.detail_high);
    s.bind(11, static_cast<long long>(f.fit_ok ? 1 : 0));
    const double vals[8] = {f.A,       f.gamma0,       f.phi0,      f.fit_rms, f.fit_max_residual,
                            f.sigma_A, f.sigma_gamma0, f.sigma_phi0};
    for (int k = 0; k < 8; ++k) {
      if (std::isfinite(vals[k]))
        s.bind(12 + k, vals[k]);
      else
        s.bind_null(12 + k);
    }
    s.bind(20, f.params).bind(21, f.end_low_record).bind(22, f.end_high_record);
    s.step();
    const long id = static_cast<long>(sqlite3_last_insert_rowid(db));
    Stmt pt(db, "INSERT INTO family_points VALUES (?,?,?,?,?,?,?,?,?)");
    for (std::size_t k = 0; k < f.points.size(); ++k) {
      const auto& q = f.points[k];
      pt.bind(1, static_cast<long long>(id))
          .bind(2, static_cast<long long>(k))
          .bind(3, q.gamma)
          .bind(4, q.phi);
      pt.bind(5, q.dphi_dgamma)
          .bind(6, q.sxy_over_p)
          .bind(7, q.tau_over_p)
          .bind(8, q.min_force)
          .bind(9, q.min_gap);
      pt.step();
      pt.reset();
    }
    Stmt ln(db, "INSERT INTO family_links VALUES (?,?,?,?,?,?)");
    for (const auto& l : f.links) {
      ln.bind(1, static_cast<long long>(id)).bind(2, l.side).bind(3, l.gamma).bind(4, l.network_key);
      ln.bind(5, static_cast<long long>(l.direction)).bind(6, static_cast<long long>(l.is_self ? 1 : 0));
      ln.step();
      ln.reset();
    }
    Stmt sn(db, "INSERT INTO family_snapshots VALUES (?, ?, ?)");
    for (const auto& [g, js] : f.snapshots) {
      sn.bind(1, static_cast<long long>(id)).bind(2, g).bind(3, js);
      sn.step();
      sn.reset();
    }
    Stmt mb(db, "INSERT OR IGNORE INTO family_members VALUES (?, ?)");
    for (long m : f.members) {
      mb.bind(1, static_cast<long long>(m)).bind(2, static_cast<long long>(id));
      mb.step();
      mb.reset();
    }
    exec(db, "COMMIT");
    return id;
  } catch (...) {
    sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

std::vector<FamilyRecord> Catalogue::families(bool with_points) const {
  std::vector<FamilyRecord> out;
  Stmt s(
      impl_->db,
      "SELECT family_id, network_key, start_packing_id, gamma_min, gamma_max, phi_min, phi_max, end_low, "
      "end_high, detail_low, detail_high, fit_ok, A, gamma0, phi0, fit_rms, fit_max_residual, sigma_A, "
      "sigma_gamma0, sigma_phi0, params, end_low_record, end_high_record FROM families ORDER BY family_id");
  auto opt = [&](int c) { return s.null(c) ? NAN : s.d(c); };
  while (s.step()) {
    FamilyRecord f;
    f.id = static_cast<long>(s.i(0));
    f.network_key = s.s(1);
    f.start_packing_id = static_cast<long>(s.i(2));
    f.gamma_min = s.d(3), f.gamma_max = s.d(4), f.phi_min = s.d(5), f.phi_max = s.d(6);
    f.end_low = s.s(7), f.end_high = s.s(8), f.detail_low = s.s(9), f.detail_high = s.s(10);
    f.fit_ok = s.i(11) != 0;
    f.A = opt(12), f.gamma0 = opt(13), f.phi0 = opt(14), f.fit_rms = opt(15), f.fit_max_residual = opt(16);
    f.sigma_A = opt(17), f.sigma_gamma0 = opt(18), f.sigma_phi0 = opt(19);
    f.params = s.s(20), f.end_low_record = s.s(21), f.end_high_record = s.s(22);
    out.push_back(std::move(f));
  }
  if (with_points) {
    std::map<long, FamilyRecord*> by;
    for (auto& f : out) by[f.id] = &f;
    Stmt p(impl_->db,
           "SELECT family_id, gamma, phi, dphi_dgamma, sxy_over_p, tau_over_p, min_force, min_gap FROM "
           "family_points ORDER BY family_id, k");
    while (p.step())
      by[static_cast<long>(p.i(0))]->points.push_back(
          {p.d(1), p.d(2), p.d(3), p.d(4), p.d(5), p.d(6), p.d(7)});
    Stmt l(impl_->db,
           "SELECT family_id, side, gamma, network_key, direction, is_self FROM family_links ORDER BY rowid");
    while (l.step())
      by[static_cast<long>(l.i(0))]->links.push_back(
          {l.s(1), l.d(2), l.s(3), static_cast<int>(l.i(4)), l.i(5) != 0});
    Stmt sn(impl_->db, "SELECT family_id, gamma, snapshot FROM family_snapshots ORDER BY family_id, gamma");
    while (sn.step()) by[static_cast<long>(sn.i(0))]->snapshots.emplace_back(sn.d(1), sn.s(2));
    Stmt m(impl_->db, "SELECT packing_id, family_id FROM family_members ORDER BY packing_id");
    while (m.step()) by[static_cast<long>(m.i(1))]->members.push_back(static_cast<long>(m.i(0)));
  }
  return out;
}

std::vector<long> Catalogue::family_members() const {
  std::vector<long> out;
  Stmt s(impl_->db, "SELECT packing_id FROM family_members ORDER BY packing_id");
  while (s.step()) out.push_back(static_cast<long>(s.i(0)));
  return out;
}

std::string Catalogue::canonical_dump() const {
  std::ostringstream os;
  os.precision(17);
  std::map<long, std::string> key_of;
  for (const auto& p : packings()) {
    os << "P " << p.gamma << ' ' << p.network_key << ' ' << p.phi << ' ' << p.first_seed << ' ' << p.hits
       << ' ' << p.flagged << ' ' << p.record << '\n';
    std::ostringstream k;
    k.precision(17);
    k << p.network_key << " " << p.phi;
    key_of[p.id] = k.str();
  }
  for (const auto& h : hits()) os << "H " << h.gamma << ' ' << h.seed << ' ' << key_of[h.packing_id] << '\n';
  for (const auto& f : failures()) os << "F " << f.gamma << ' ' << f.seed << ' ' << f.reason << '\n';
  return os.str();
}

}  // namespace jamfam
