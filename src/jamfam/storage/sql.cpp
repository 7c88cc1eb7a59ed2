#include "jamfam/storage/sql.hpp"

#include <sqlite3.h>

#include "jamfam/base/errors.hpp"

namespace jamfam {

SqlStatement::SqlStatement(sqlite3* db, const char* sql) : db_(db) {
  if (sqlite3_prepare_v2(db, sql, -1, &st_, nullptr) != SQLITE_OK)
    throw FormatError(std::string("catalogue: SQL error: ") + sqlite3_errmsg(db) + " in: " + sql);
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
  throw IoError(std::string("catalogue: ") + sqlite3_errmsg(db_));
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
  if (rc != SQLITE_OK) throw IoError(std::string("catalogue: bind failed: ") + sqlite3_errmsg(db_));
  return *this;
}

void sql_exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string m = err ? err : "unknown";
    sqlite3_free(err);
    throw IoError("catalogue: " + m);
  }
}

void sql_transaction(sqlite3* db, const std::function<void()>& body) {
  sql_exec(db, "BEGIN IMMEDIATE");
  try {
    body();
    sql_exec(db, "COMMIT");
  } catch (...) {
    sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
}

long long sql_last_insert_rowid(sqlite3* db) { return sqlite3_last_insert_rowid(db); }

}  // namespace jamfam
