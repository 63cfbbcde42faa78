// Reading and poking the coordinator's store (jobs.sqlite) from a test: the fault tests check
// what the store says, and corrupt it on purpose, behind the coordinator's back.
#ifndef GONIO_TESTS_SERVER_SQL_UTIL_H_
#define GONIO_TESTS_SERVER_SQL_UTIL_H_

#include <sqlite3.h>

#include <cstdint>
#include <string>

namespace gonio::testing {

// The first column of the first row of `sql`, read-only; -1 when the file, the query or the row
// is missing (a test compares it with what it expects, so -1 fails it with the value shown).
inline int64_t SqlInt(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_stmt* st = nullptr;
  int64_t v = -1;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK &&
      sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK &&
      sqlite3_step(st) == SQLITE_ROW) {
    v = sqlite3_column_int64(st, 0);
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return v;
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_SERVER_SQL_UTIL_H_
