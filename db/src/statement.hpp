// A prepared SQLite statement with RAII and typed binds. Private to db/.
#pragma once

#include <sar/geo/error.hpp>

#include <sqlite3.h>

#include <cmath>
#include <cstdint>
#include <string>

namespace sar::db {

// The map file a connection has open, for messages ("" for a memory database).
inline std::string file_of(sqlite3* db) {
  const char* f = sqlite3_db_filename(db, "main");
  return f && *f ? f : "(memory)";
}

// A failed SQLite call, named by the map's file: a corrupted or tampered map is the user's
// input, so SQLITE_CORRUPT and SQLITE_NOTADB are bad input; the rest is a runtime fault.
[[noreturn]] inline void sql_fail(sqlite3* db, const std::string& what) {
  const int code = sqlite3_errcode(db) & 0xff;
  const std::string text = file_of(db) + ": " + sqlite3_errmsg(db) + " (sqlite: " + what + ")";
  if (code == SQLITE_CORRUPT || code == SQLITE_NOTADB || code == SQLITE_MISMATCH) throw InputError(text);
  throw RuntimeFault(text);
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
  bool null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
  std::string file() const { return file_of(db_); }
  /// A number column; a tampered map's text or blob there is refused, naming the file and column.
  double d(int col) const {
    const int type = sqlite3_column_type(stmt_, col);
    if (type != SQLITE_FLOAT && type != SQLITE_INTEGER) refuse(col, "a finite number");
    const double v = sqlite3_column_double(stmt_, col);
    if (!std::isfinite(v)) refuse(col, "a finite number");
    return v;
  }
  std::int64_t i(int col) const {
    if (sqlite3_column_type(stmt_, col) != SQLITE_INTEGER) refuse(col, "a whole number");
    return sqlite3_column_int64(stmt_, col);
  }
  /// A 0/1 column.
  bool flag(int col) const {
    const std::int64_t v = i(col);
    if (v != 0 && v != 1) refuse(col, "0 or 1");
    return v == 1;
  }
  std::string s(int col) const {
    const auto* t = sqlite3_column_text(stmt_, col);
    return t ? reinterpret_cast<const char*>(t) : "";
  }

 private:
  [[noreturn]] void refuse(int col, const char* wanted) const {
    const std::string held = null(col) ? "NULL" : "'" + s(col).substr(0, 40) + "'";
    throw InputError(file_of(db_) + ": column " + sqlite3_column_name(stmt_, col) + " holds " + held + ", not " + wanted +
                     " (a damaged or tampered map)");
  }
  Statement& check(int rc) {
    if (rc != SQLITE_OK) sql_fail(db_, "bind");
    return *this;
  }
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  int next_ = 1;
};

}  // namespace sar::db
