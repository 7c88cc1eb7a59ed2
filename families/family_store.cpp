#include "family_store.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>

#include "jamfam/base/errors.hpp"
#include "jamfam/storage/sql.hpp"

namespace jamfam {

namespace {
// The locks this process holds: lock file -> (descriptor, holders).
std::mutex g_locks_mutex;
std::map<std::string, std::pair<int, int>>& held_locks() {
  static std::map<std::string, std::pair<int, int>> m;
  return m;
}
}  // namespace

FamilyWriterLock::FamilyWriterLock(const Catalogue& cat, const std::string& what) {
  std::error_code ec;
  const auto canon = std::filesystem::weakly_canonical(cat.path(), ec);
  key_ = (ec ? std::filesystem::path(cat.path()) : canon).string() + ".lock";
  const std::lock_guard<std::mutex> g(g_locks_mutex);
  auto& held = held_locks();
  if (const auto it = held.find(key_); it != held.end()) {
    ++it->second.second;
    return;
  }
  const int fd = ::open(key_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    throw IoError(what + ": cannot open the writer lock '" + key_ + "' of catalogue '" + cat.path() +
                  "': " + std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd);
    if (err == EWOULDBLOCK)
      throw IoError(what + ": catalogue '" + cat.path() +
                    "' is in use by another writer of its families (a trace, explore or paths run holds '" +
                    key_ + "'); run this when it has ended (it resumes where that one stopped)");
    throw IoError(what + ": cannot lock '" + key_ + "': " + std::strerror(err));
  }
  held.emplace(key_, std::make_pair(fd, 1));
}

FamilyWriterLock::~FamilyWriterLock() {
  const std::lock_guard<std::mutex> g(g_locks_mutex);
  auto& held = held_locks();
  const auto it = held.find(key_);
  if (it == held.end() || --it->second.second > 0) return;
  ::close(it->second.first);  // releases the flock
  held.erase(it);
}

namespace {
void insert_links(sqlite3* db, long id, const std::vector<FamilyLinkRow>& links) {
  SqlStatement ln(
      db,
      "INSERT INTO family_links(family_id, side, gamma, network_key, direction, is_self, continues) "
      "VALUES (?,?,?,?,?,?,?)");
  for (const auto& l : links) {
    ln.bind(1, static_cast<long long>(id)).bind(2, l.side).bind(3, l.gamma).bind(4, l.network_key);
    ln.bind(5, static_cast<long long>(l.direction)).bind(6, static_cast<long long>(l.is_self ? 1 : 0));
    ln.bind(7, static_cast<long long>(l.continues ? 1 : 0));
    ln.step();
    ln.reset();
  }
}
}  // namespace

long add_family(Catalogue& cat, const FamilyRecord& f) {
  sqlite3* db = cat.sql();
  long id = 0;
  sql_transaction(db, [&] {
    SqlStatement s(
        db,
        "INSERT INTO families(network_key, start_packing_id, gamma_min, gamma_max, phi_min, phi_max, "
        "end_low, "
        "end_high, detail_low, detail_high, fit_ok, A, gamma0, phi0, fit_rms, fit_max_residual, "
        "sigma_A, "
        "sigma_gamma0, sigma_phi0, params, end_low_record, end_high_record, probe_gamma, probe_phi, "
        "mirror_key, mirror_family_id, origin_family_id, origin_side) "
        "VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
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
    if (std::isfinite(f.probe_gamma))
      s.bind(23, f.probe_gamma).bind(24, f.probe_phi);
    else
      s.bind_null(23).bind_null(24);
    s.bind(25, f.mirror_key);
    if (f.mirror_family_id != 0)
      s.bind(26, static_cast<long long>(f.mirror_family_id));
    else
      s.bind_null(26);
    if (f.origin_family_id != 0)
      s.bind(27, static_cast<long long>(f.origin_family_id)).bind(28, f.origin_side);
    else
      s.bind_null(27).bind_null(28);
    s.step();
    id = static_cast<long>(sql_last_insert_rowid(db));
    SqlStatement wk(db, "INSERT INTO family_keys(family_id, k, network_key) VALUES (?,?,?)");
    for (const auto& w : f.window_keys) {
      wk.bind(1, static_cast<long long>(id)).bind(2, static_cast<long long>(w.k)).bind(3, w.network_key);
      wk.step();
      wk.reset();
    }
    SqlStatement pt(db, "INSERT INTO family_points VALUES (?,?,?,?,?,?,?,?,?)");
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
    insert_links(db, id, f.links);
    SqlStatement sn(db, "INSERT INTO family_snapshots VALUES (?, ?, ?)");
    for (const auto& [g, js] : f.snapshots) {
      sn.bind(1, static_cast<long long>(id)).bind(2, g).bind(3, js);
      sn.step();
      sn.reset();
    }
    SqlStatement mb(db, "INSERT OR IGNORE INTO family_members VALUES (?, ?)");
    for (long m : f.members) {
      mb.bind(1, static_cast<long long>(m)).bind(2, static_cast<long long>(id));
      mb.step();
      mb.reset();
    }
  });
  return id;
}

namespace {
enum class Read { rows, curves, full };
// ids: only these families (nullptr: all), read through the tables' family_id keys (and the
// indexes add_lookup_indexes makes for links and snapshots).
std::vector<FamilyRecord> read_impl(const Catalogue& cat, Read what, const std::vector<long>* ids = nullptr) {
  std::string only;  // "" or " WHERE family_id IN (...)"
  if (ids) {
    only = " WHERE family_id IN (";
    for (std::size_t k = 0; k < ids->size(); ++k) only += (k ? "," : "") + std::to_string((*ids)[k]);
    only += ")";
  }
  const bool with_points = what != Read::rows, records = what != Read::curves;
  sqlite3* db = cat.sql();
  {
    // A file opened read-only is not migrated: families of schema 2 (keyed by the start
    // window only, so period images were stored twice) cannot be read as families.
    SqlStatement v(db, "SELECT value FROM meta WHERE key = 'schema_version'");
    if (v.step() && std::atoi(v.s(0).c_str()) < 3)
      throw FormatError("catalogue '" + cat.path() + "' has schema version " + v.s(0) +
                        ": its families predate family identity modulo the period; run `jamfam trace " +
                        cat.path() + "` (it migrates the file and traces them again)");
  }
  std::vector<FamilyRecord> out;
  std::string sql =
      "SELECT family_id, network_key, start_packing_id, gamma_min, gamma_max, phi_min, phi_max, end_low, "
      "end_high, detail_low, detail_high, fit_ok, A, gamma0, phi0, fit_rms, fit_max_residual, sigma_A, "
      "sigma_gamma0, sigma_phi0, ";
  // The end records (two packing records a family) are most of a row: read when asked for.
  sql += records ? "params, end_low_record, end_high_record, " : "params, NULL, NULL, ";
  sql +=
      "probe_gamma, probe_phi, "
      "mirror_key, mirror_family_id, ";
  // A version-3 file read as it is has no origin columns: every family was seeded.
  SqlStatement has_origin(db, "SELECT 1 FROM pragma_table_info('families') WHERE name = 'origin_family_id'");
  sql += has_origin.step() ? "origin_family_id, origin_side" : "NULL, NULL";
  sql += " FROM families" + only + " ORDER BY family_id";
  SqlStatement s(db, sql.c_str());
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
    f.probe_gamma = opt(23), f.probe_phi = opt(24), f.mirror_key = s.s(25);
    f.mirror_family_id = s.null(26) ? 0 : static_cast<long>(s.i(26));
    f.origin_family_id = s.null(27) ? 0 : static_cast<long>(s.i(27));
    f.origin_side = s.null(28) ? std::string() : s.s(28);
    out.push_back(std::move(f));
  }
  std::map<long, FamilyRecord*> by;
  for (auto& f : out) by[f.id] = &f;
  // The family a child row names: a row of a family that is not stored (an edited or damaged
  // file) is refused by name, never dereferenced.
  auto owner = [&](long long id, const char* table) -> FamilyRecord& {
    const auto it = by.find(static_cast<long>(id));
    if (it == by.end())
      throw CorruptError("catalogue '" + cat.path() + "': table " + table + " has rows of family " +
                         std::to_string(id) +
                         ", which is not in table families (the family tables are "
                         "damaged; `jamfam check " +
                         cat.path() + "` lists what is wrong)");
    return *it->second;
  };
  {
    // Window keys are needed for membership, so they are read even without the points.
    SqlStatement w(
        db, ("SELECT family_id, k, network_key FROM family_keys" + only + " ORDER BY family_id, k").c_str());
    while (w.step()) owner(w.i(0), "family_keys").window_keys.push_back({static_cast<long>(w.i(1)), w.s(2)});
  }
  if (with_points) {
    SqlStatement p(
        db, ("SELECT family_id, gamma, phi, dphi_dgamma, sxy_over_p, tau_over_p, min_force, min_gap FROM "
             "family_points" +
             only + " ORDER BY family_id, k")
                .c_str());
    while (p.step())
      owner(p.i(0), "family_points")
          .points.push_back({p.d(1), p.d(2), p.d(3), p.d(4), p.d(5), p.d(6), p.d(7)});
  }
  // A curve has at least two points; only a failed trace ("trace-error") is stored without.
  if (with_points)
    for (const auto& f : out)
      if (f.end_low != "trace-error" && f.points.size() < 2)
        throw CorruptError("catalogue '" + cat.path() + "': family " + std::to_string(f.id) + " has " +
                           std::to_string(f.points.size()) +
                           " points in table family_points (a curve has at "
                           "least 2; the family tables are damaged: `jamfam check " +
                           cat.path() + "` lists what is wrong)");
  if (what == Read::full) {
    SqlStatement has_cont(db, "SELECT 1 FROM pragma_table_info('family_links') WHERE name = 'continues'");
    const std::string q = std::string("SELECT family_id, side, gamma, network_key, direction, is_self, ") +
                          (has_cont.step() ? "continues" : "1") + " FROM family_links" + only +
                          " ORDER BY rowid";
    SqlStatement l(db, q.c_str());
    while (l.step())
      owner(l.i(0), "family_links")
          .links.push_back({l.s(1), l.d(2), l.s(3), static_cast<int>(l.i(4)), l.i(5) != 0, l.i(6) != 0});
    SqlStatement sn(
        db, ("SELECT family_id, gamma, snapshot FROM family_snapshots" + only + " ORDER BY family_id, gamma")
                .c_str());
    while (sn.step()) owner(sn.i(0), "family_snapshots").snapshots.emplace_back(sn.d(1), sn.s(2));
    SqlStatement m(
        db, ("SELECT packing_id, family_id FROM family_members" + only + " ORDER BY packing_id").c_str());
    while (m.step()) owner(m.i(1), "family_members").members.push_back(static_cast<long>(m.i(0)));
  }
  return out;
}
}  // namespace

std::vector<FamilyRecord> read_families(const Catalogue& cat, bool with_points) {
  return read_impl(cat, with_points ? Read::full : Read::rows);
}

std::vector<FamilyRecord> read_family_curves(const Catalogue& cat) { return read_impl(cat, Read::curves); }

std::vector<FamilyRecord> read_families_by_id(const Catalogue& cat, const std::vector<long>& ids) {
  if (ids.empty()) return {};
  return read_impl(cat, Read::full, &ids);
}

void add_lookup_indexes(Catalogue& cat) {
  sql_exec(cat.sql(),
           "CREATE INDEX IF NOT EXISTS family_links_by_family ON family_links(family_id); "
           "CREATE INDEX IF NOT EXISTS family_snapshots_by_family ON family_snapshots(family_id);");
}

void trim_to_curve(FamilyRecord& f) {
  for (auto* s : {&f.end_low_record, &f.end_high_record}) std::string().swap(*s);
  std::vector<FamilyLinkRow>().swap(f.links);
  std::vector<long>().swap(f.members);
  std::vector<std::pair<double, std::string>>().swap(f.snapshots);
}

void add_members(Catalogue& cat, const std::vector<std::pair<long, long>>& family_packing) {
  if (family_packing.empty()) return;
  sqlite3* db = cat.sql();
  sql_transaction(db, [&] {
    SqlStatement s(db, "INSERT OR IGNORE INTO family_members(packing_id, family_id) VALUES (?, ?)");
    for (const auto& [fam, pk] : family_packing) {
      s.bind(1, static_cast<long long>(pk)).bind(2, static_cast<long long>(fam));
      s.step();
      s.reset();
    }
  });
}

void set_vertex_links(Catalogue& cat, long family_id, const std::string& side,
                      const std::vector<std::string>& not_continuing,
                      const std::vector<FamilyLinkRow>& added) {
  sqlite3* db = cat.sql();
  sql_transaction(db, [&] {
    SqlStatement u(
        db,
        "UPDATE family_links SET continues = 0 WHERE family_id = ? AND side = ? AND network_key = ? "
        "AND is_self = 0");
    for (const auto& key : not_continuing) {
      u.bind(1, static_cast<long long>(family_id)).bind(2, side).bind(3, key);
      u.step();
      u.reset();
    }
    insert_links(db, family_id, added);
  });
}

void set_mirrors(Catalogue& cat, const std::vector<std::pair<long, long>>& pairs) {
  if (pairs.empty()) return;
  sqlite3* db = cat.sql();
  sql_transaction(db, [&] {
    SqlStatement s(db, "UPDATE families SET mirror_family_id = ? WHERE family_id = ?");
    for (const auto& [a, b] : pairs)
      for (const auto& [x, y] : {std::pair{a, b}, std::pair{b, a}}) {
        s.bind(1, static_cast<long long>(y)).bind(2, static_cast<long long>(x));
        s.step();
        s.reset();
      }
  });
}

long remove_duplicate_families(Catalogue& cat) {
  sqlite3* db = cat.sql();
  struct Row {
    long id;
    double lo, hi;
  };
  std::map<std::string, std::vector<Row>> by_key;
  {
    SqlStatement s(db,
                   "SELECT family_id, network_key, gamma_min, gamma_max FROM families WHERE end_low != "
                   "'trace-error' ORDER BY family_id");
    while (s.step()) by_key[s.s(1)].push_back({static_cast<long>(s.i(0)), s.d(2), s.d(3)});
  }
  constexpr double kSameRange = 1e-9;  // ends located to event_tol = 1e-12 agree far better
  std::map<long, long> dup;            // removed id -> the id kept
  for (const auto& [key, v] : by_key)
    for (std::size_t b = 1; b < v.size(); ++b)
      for (std::size_t a = 0; a < b; ++a)
        if (!dup.count(v[a].id) && std::abs(v[a].lo - v[b].lo) <= kSameRange &&
            std::abs(v[a].hi - v[b].hi) <= kSameRange) {
          dup[v[b].id] = v[a].id;
          break;
        }
  if (dup.empty()) return 0;
  sql_transaction(db, [&] {
    const char* moves[] = {"UPDATE OR IGNORE family_members SET family_id = ?1 WHERE family_id = ?2",
                           "UPDATE families SET mirror_family_id = ?1 WHERE mirror_family_id = ?2",
                           "UPDATE families SET origin_family_id = ?1 WHERE origin_family_id = ?2",
                           "DELETE FROM family_points WHERE family_id = ?2 AND ?1 = ?1",
                           "DELETE FROM family_keys WHERE family_id = ?2 AND ?1 = ?1",
                           "DELETE FROM family_links WHERE family_id = ?2 AND ?1 = ?1",
                           "DELETE FROM family_snapshots WHERE family_id = ?2 AND ?1 = ?1",
                           "DELETE FROM families WHERE family_id = ?2 AND ?1 = ?1"};
    for (const char* sql : moves) {
      SqlStatement s(db, sql);
      for (const auto& [gone, kept] : dup) {
        s.bind(1, static_cast<long long>(kept)).bind(2, static_cast<long long>(gone));
        s.step();
        s.reset();
      }
    }
  });
  return static_cast<long>(dup.size());
}

std::set<std::string> explored_vertices(const Catalogue& cat) {
  std::set<std::string> out;
  SqlStatement t(cat.sql(),
                 "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'explored_vertices'");
  if (!t.step() || t.i(0) == 0) return out;
  SqlStatement s(cat.sql(), "SELECT vertex FROM explored_vertices");
  while (s.step()) out.insert(s.s(0));
  return out;
}

void mark_explored(Catalogue& cat, const std::vector<std::string>& vertices) {
  if (vertices.empty()) return;
  sqlite3* db = cat.sql();
  sql_transaction(db, [&] {
    sql_exec(db, "CREATE TABLE IF NOT EXISTS explored_vertices(vertex TEXT PRIMARY KEY)");
    SqlStatement s(db, "INSERT OR IGNORE INTO explored_vertices(vertex) VALUES (?)");
    for (const auto& v : vertices) {
      s.bind(1, v);
      s.step();
      s.reset();
    }
  });
}

std::vector<long> family_members(const Catalogue& cat) {
  std::vector<long> out;
  SqlStatement s(cat.sql(), "SELECT packing_id FROM family_members ORDER BY packing_id");
  while (s.step()) out.push_back(static_cast<long>(s.i(0)));
  return out;
}

}  // namespace jamfam
