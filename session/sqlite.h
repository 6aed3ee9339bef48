// A thin RAII layer over SQLite: a connection, prepared statements that reset themselves,
// and transactions that roll back unless committed. Every failing call throws
// SqliteError with the database file, the SQL and SQLite's own message.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace artiface::session {

class SqliteError : public std::runtime_error {
 public:
  SqliteError(const std::string& what, int code) : std::runtime_error(what), code_(code) {}
  int code() const { return code_; }  ///< SQLite's extended result code
  bool disk_full() const;
  bool corrupt() const;

 private:
  int code_;
};

class Database;

/// A prepared statement. Bind parameters are 1-based, columns 0-based. Step() returns true
/// while a row is available; the statement is reset when it is destroyed or re-used.
class Statement {
 public:
  Statement(Database& db, sqlite3_stmt* stmt, std::string sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& Bind(int index, std::int64_t v);
  Statement& Bind(int index, int v) { return Bind(index, static_cast<std::int64_t>(v)); }
  Statement& Bind(int index, double v);
  Statement& Bind(int index, std::string_view v);
  Statement& Bind(int index, const char* v) { return Bind(index, std::string_view(v)); }
  Statement& BindBlob(int index, const void* data, size_t size);
  Statement& BindNull(int index);
  template <typename T>
  Statement& Bind(int index, const std::optional<T>& v) {
    return v ? Bind(index, *v) : BindNull(index);
  }

  /// Advances to the next row; false when done. Throws SqliteError on failure.
  bool Step();
  /// Runs a statement that returns no row, then resets it.
  void Run();
  void Reset();

  bool IsNull(int col) const;
  std::int64_t Int(int col) const;
  double Double(int col) const;
  std::string Text(int col) const;
  std::vector<unsigned char> Blob(int col) const;

 private:
  Database& db_;
  sqlite3_stmt* stmt_;
  std::string sql_;
};

/// One connection. Opens with WAL, foreign keys on and synchronous=NORMAL (a crash loses
/// at most the last transactions, never the database's consistency); ":memory:" works.
class Database {
 public:
  /// Opens (or creates, if `create`) the database. Throws SqliteError, naming the file,
  /// if it cannot be opened or is not a database.
  explicit Database(const std::string& path, bool create = true);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  /// Runs SQL with no result (several statements allowed).
  void Exec(const std::string& sql);
  /// A statement prepared once per connection and cached by its SQL text.
  Statement& Prepare(const std::string& sql);
  std::int64_t LastInsertId() const;
  int Changes() const;
  int UserVersion();
  void SetUserVersion(int v);

  const std::string& path() const { return path_; }
  sqlite3* handle() const { return db_; }
  [[noreturn]] void Fail(int code, const std::string& what) const;

 private:
  std::string path_;
  sqlite3* db_ = nullptr;
  std::unordered_map<std::string, std::unique_ptr<Statement>> cache_;
};

/// BEGIN IMMEDIATE on construction; ROLLBACK on destruction unless Commit() was called.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void Commit();

 private:
  Database& db_;
  bool done_ = false;
};

}  // namespace artiface::session
