// A prepared SQLite statement with RAII and typed binds. Private to db/.
#pragma once

#include <sar/geo/error.hpp>

#include <sqlite3.h>

#include <cstdint>
#include <string>

namespace sar::db {

[[noreturn]] inline void sql_fail(sqlite3* db, const std::string& what) {
  throw RuntimeFault("sqlite: " + what + ": " + sqlite3_errmsg(db));
}

class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql) : db_(db) {
    if (sqlite3_prepare_v3(db, sql.c_str(), -1, SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr) != SQLITE_OK)
      sql_fail(db, "prepare '" + sql + "'");
  }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement() { sqlite3_finalize(stmt_); }

  Statement& reset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    next_ = 1;
    return *this;
  }
  Statement& bind(double v) { return check(sqlite3_bind_double(stmt_, next_++, v)); }
  Statement& bind(std::int64_t v) { return check(sqlite3_bind_int64(stmt_, next_++, v)); }
  Statement& bind(int v) { return check(sqlite3_bind_int(stmt_, next_++, v)); }
  Statement& bind(const std::string& v) {
    return check(sqlite3_bind_text(stmt_, next_++, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  }
  /// @return true while a row is available.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    sql_fail(db_, "step '" + std::string(sqlite3_sql(stmt_)) + "'");
  }
  void run() {
    while (step()) {
    }
    sqlite3_reset(stmt_);
  }
  int columns() const { return sqlite3_column_count(stmt_); }
  double d(int col) const { return sqlite3_column_double(stmt_, col); }
  std::int64_t i(int col) const { return sqlite3_column_int64(stmt_, col); }
  std::string s(int col) const {
    const auto* t = sqlite3_column_text(stmt_, col);
    return t ? reinterpret_cast<const char*>(t) : "";
  }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) sql_fail(db_, "bind");
    return *this;
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  int next_ = 1;
};

}  // namespace sar::db
