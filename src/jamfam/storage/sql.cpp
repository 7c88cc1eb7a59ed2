#include "jamfam/storage/sql.hpp"

#include <sqlite3.h>

#include <exception>

#include "jamfam/base/errors.hpp"

namespace jamfam {

std::string sql_where(sqlite3* db) {
  const char* f = sqlite3_db_filename(db, "main");
  return std::string("catalogue '") + (f ? f : "?") + "'";
}

void sql_fail(sqlite3* db, int rc, bool prepare) {
  const std::string why = sqlite3_errmsg(db);
  switch (rc & 0xff) {  // the primary result code
    case SQLITE_CORRUPT:
      throw CorruptError(sql_where(db) + " is damaged: " + why + " (restore it from a copy, or re-run)");
    case SQLITE_NOTADB:
      throw FormatError(sql_where(db) + " is not a jamfam catalogue: " + why);
    case SQLITE_ERROR:  // an SQL or schema error (no such table, ...): what the file holds
      if (prepare) throw FormatError(sql_where(db) + ": " + why);
      throw IoError(sql_where(db) + ": " + why);
    default:  // busy, locked, I/O, read-only, out of memory, ...
      throw IoError(sql_where(db) + ": " + why);
  }
}

SqlStatement::SqlStatement(sqlite3* db, const char* sql) : db_(db) {
  if (const int rc = sqlite3_prepare_v2(db, sql, -1, &st_, nullptr); rc != SQLITE_OK) sql_fail(db, rc, true);
}
SqlStatement::~SqlStatement() { sqlite3_finalize(st_); }
SqlStatement& SqlStatement::bind(int k, double v) { return check(sqlite3_bind_double(st_, k, v)); }
SqlStatement& SqlStatement::bind(int k, long long v) { return check(sqlite3_bind_int64(st_, k, v)); }
SqlStatement& SqlStatement::bind(int k, const std::string& v) {
  return check(sqlite3_bind_text(st_, k, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
}
SqlStatement& SqlStatement::bind_null(int k) { return check(sqlite3_bind_null(st_, k)); }
bool SqlStatement::step() {
  const int rc = sqlite3_step(st_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  sql_fail(db_, rc, false);
}
void SqlStatement::reset() {
  sqlite3_reset(st_);
  sqlite3_clear_bindings(st_);
}
double SqlStatement::d(int c) const { return sqlite3_column_double(st_, c); }
long long SqlStatement::i(int c) const { return sqlite3_column_int64(st_, c); }
std::string SqlStatement::s(int c) const {
  const auto* p = sqlite3_column_text(st_, c);
  return p ? reinterpret_cast<const char*>(p) : "";
}
bool SqlStatement::null(int c) const { return sqlite3_column_type(st_, c) == SQLITE_NULL; }
SqlStatement& SqlStatement::check(int rc) {
  if (rc != SQLITE_OK) sql_fail(db_, rc, false);
  return *this;
}

void sql_exec(sqlite3* db, const char* sql) {
  if (const int rc = sqlite3_exec(db, sql, nullptr, nullptr, nullptr); rc != SQLITE_OK)
    sql_fail(db, rc, false);
}

void sql_transaction(sqlite3* db, const std::function<void()>& body) {
  if (!sqlite3_get_autocommit(db)) {  // an SqlBatch's transaction is open
    body();
    return;
  }
  sql_exec(db, "BEGIN IMMEDIATE");
  try {
    body();
    sql_exec(db, "COMMIT");
  } catch (...) {
    sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

SqlBatch::SqlBatch(sqlite3* db, int every) : db_(db), every_(every), uncaught_(std::uncaught_exceptions()) {
  if (every < 1) throw InvalidArgument("SqlBatch: every must be >= 1");
}
void SqlBatch::begin() {
  if (!open_) sql_exec(db_, "BEGIN IMMEDIATE"), open_ = true, n_ = 0;
}
void SqlBatch::tick() {
  if (open_ && n_ >= every_) commit();
  begin();
  ++n_;
}
void SqlBatch::commit() {
  if (!open_) return;
  open_ = false;
  sql_exec(db_, "COMMIT");
}
SqlBatch::~SqlBatch() {
  if (!open_) return;
  if (std::uncaught_exceptions() > uncaught_) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    return;
  }
  // A commit failing here cannot throw out of a destructor: roll back (the group is lost,
  // as if killed) rather than leave the transaction open.
  if (sqlite3_exec(db_, "COMMIT", nullptr, nullptr, nullptr) != SQLITE_OK)
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

long long sql_last_insert_rowid(sqlite3* db) { return sqlite3_last_insert_rowid(db); }

}  // namespace jamfam
