// The catalogue's SQLite access, small and public so that the tables another layer owns
// (the families: families/family_store.cpp) are read and written on a catalogue's database
// (Catalogue::sql()) the way the catalogue does its own: a prepared statement, plain
// execution, and a write transaction. The schema of every table, its version and its
// migration stay the catalogue's (catalogue.cpp, docs/catalogue.md); sqlite3.h is not needed
// to use this header.
#pragma once
#include <functional>
#include <string>

struct sqlite3;
struct sqlite3_stmt;

namespace jamfam {

// "catalogue 'PATH'", for messages.
std::string sql_where(sqlite3* db);
// Throws the typed error for SQLite result code rc on db, naming the file and SQLite's reason:
// a damaged file (SQLITE_CORRUPT) is an IoError, a file that is not a database (SQLITE_NOTADB)
// a FormatError; an SQL or schema error (SQLITE_ERROR) when preparing a FormatError; anything
// else (busy, locked, disk full, read-only, ...) an IoError.
[[noreturn]] void sql_fail(sqlite3* db, int rc, bool prepare);

// A prepared statement: bind (parameters from 1), step (true: a row is ready), reset (and
// clear the bindings); the getters read the current row (columns from 0). An SQL error when
// preparing is a FormatError, a failed step or bind an IoError (sql_fail).
class SqlStatement {
 public:
  SqlStatement(sqlite3* db, const char* sql);
  ~SqlStatement();
  SqlStatement(const SqlStatement&) = delete;
  SqlStatement& operator=(const SqlStatement&) = delete;
  SqlStatement& bind(int k, double v);
  SqlStatement& bind(int k, long long v);
  SqlStatement& bind(int k, const std::string& v);
  SqlStatement& bind_null(int k);
  bool step();
  void reset();
  double d(int c) const;
  long long i(int c) const;
  std::string s(int c) const;  // "" for NULL
  bool null(int c) const;

 private:
  SqlStatement& check(int rc);
  sqlite3* db_;
  sqlite3_stmt* st_ = nullptr;
};

// Runs sql (one or more statements, no results); IoError on failure.
void sql_exec(sqlite3* db, const char* sql);
// body() between BEGIN IMMEDIATE and COMMIT; any exception rolls back and is rethrown.
// Inside an open transaction (an SqlBatch) body() runs in it: the batch's commit covers it.
void sql_transaction(sqlite3* db, const std::function<void()>& body);

// Group commit: one write transaction held over several sql_transaction calls. tick() before
// each unit's writes opens the group and, once it holds `every` units, commits it first; also
// committed by commit() and by the destructor; rolled back instead if the
// destructor runs during an exception (a failed write). A kill loses at most the group in
// progress, never a committed one. Why: each family's own commit rewrote its B-tree pages to
// the WAL, 0.6 ms per family and 16% of an explore (N = 10, one thread), all of it on the
// thread that stores in order.
class SqlBatch {
 public:
  SqlBatch(sqlite3* db, int every);
  SqlBatch(const SqlBatch&) = delete;
  SqlBatch& operator=(const SqlBatch&) = delete;
  ~SqlBatch();
  void tick();    // a unit's writes follow: commits a full group, opens one
  void commit();  // commits the open group (nothing if none)

 private:
  void begin();
  sqlite3* db_;
  int every_, n_ = 0;
  bool open_ = false;
  int uncaught_;
};
// The rowid of the last INSERT on db.
long long sql_last_insert_rowid(sqlite3* db);

}  // namespace jamfam
