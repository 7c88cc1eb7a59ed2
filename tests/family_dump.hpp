// Test helpers for comparing catalogues that must hold the same families (trace shards merged,
// explore across nodes): every row of the family tables as text, and a scratch directory.
#pragma once
#include <sqlite3.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "jamfam/storage/catalogue.hpp"

namespace jamfam::testing {

// A scratch directory <tmp>/<name><pid>, emptied when made and removed with the object.
struct Dir {
  std::filesystem::path path;
  explicit Dir(const char* name)
      : path(std::filesystem::temp_directory_path() / (std::string(name) + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~Dir() { std::filesystem::remove_all(path); }
  std::string operator/(const std::string& f) const { return (path / f).string(); }
};
// Every row of every family table, in rowid order (the order rows were written), each value in
// full: reals to 17 digits (they round-trip), NULL apart from "". Two catalogues traced alike
// give the same text; a family stored in another order, with another id, member, point or end
// record does not.
// extra: more tables to dump (e.g. explored_vertices).
inline std::string family_tables_dump(const Catalogue& cat, const std::vector<std::string>& extra = {}) {
  std::string out;
  std::vector<std::string> tables{"families",     "family_keys",    "family_points",
                                  "family_links", "family_members", "family_snapshots"};
  tables.insert(tables.end(), extra.begin(), extra.end());
  for (const auto& table : tables) {
    const std::string sql = std::string("SELECT * FROM ") + table + " ORDER BY rowid";
    sqlite3_stmt* st = nullptr;
    REQUIRE(sqlite3_prepare_v2(cat.sql(), sql.c_str(), -1, &st, nullptr) == SQLITE_OK);
    out += table;
    out += '\n';
    while (sqlite3_step(st) == SQLITE_ROW) {
      for (int c = 0; c < sqlite3_column_count(st); ++c) {
        char buf[64];
        switch (sqlite3_column_type(st, c)) {
          case SQLITE_NULL:
            out += "NULL";
            break;
          case SQLITE_INTEGER:
            std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(sqlite3_column_int64(st, c)));
            out += buf;
            break;
          case SQLITE_FLOAT:
            std::snprintf(buf, sizeof buf, "%.17g", sqlite3_column_double(st, c));
            out += buf;
            break;
          default:
            out += reinterpret_cast<const char*>(sqlite3_column_text(st, c));
        }
        out += '|';
      }
      out += '\n';
    }
    sqlite3_finalize(st);
  }
  return out;
}

}  // namespace jamfam::testing
