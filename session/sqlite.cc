#include "session/sqlite.h"

#include <sqlite3.h>

#include "util/error.h"

namespace artiface::session {

bool SqliteError::disk_full() const { return (code_ & 0xff) == SQLITE_FULL; }
bool SqliteError::corrupt() const { return (code_ & 0xff) == SQLITE_CORRUPT || (code_ & 0xff) == SQLITE_NOTADB; }

void Database::Fail(int code, const std::string& what) const {
  const char* msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(code);
  throw SqliteError(path_ + ": " + what + ": " + msg, db_ ? sqlite3_extended_errcode(db_) : code);
}

Database::Database(const std::string& path, bool create) : path_(path) {
  const int flags = SQLITE_OPEN_READWRITE | (create ? SQLITE_OPEN_CREATE : 0) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw SqliteError(path + ": cannot open the session database: " + msg, rc);
  }
  sqlite3_extended_result_codes(db_, 1);
  sqlite3_busy_timeout(db_, 5000);
  // A file that is not a database fails here, on its first read.
  Exec("PRAGMA foreign_keys = ON");
  if (path != ":memory:") Exec("PRAGMA journal_mode = WAL");
  Exec("PRAGMA synchronous = NORMAL");
}

Database::~Database() {
  cache_.clear();
  if (db_) sqlite3_close(db_);
}

void Database::Exec(const std::string& sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw SqliteError(path_ + ": " + msg + " (in: " + sql.substr(0, 120) + ")", sqlite3_extended_errcode(db_));
  }
}

Statement& Database::Prepare(const std::string& sql) {
  auto it = cache_.find(sql);
  if (it != cache_.end()) {
    it->second->Reset();
    return *it->second;
  }
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v3(db_, sql.c_str(), static_cast<int>(sql.size()), SQLITE_PREPARE_PERSISTENT, &stmt, nullptr);
  if (rc != SQLITE_OK) Fail(rc, "cannot prepare '" + sql.substr(0, 120) + "'");
  auto [pos, _] = cache_.emplace(sql, std::make_unique<Statement>(*this, stmt, sql));
  return *pos->second;
}

std::int64_t Database::LastInsertId() const { return sqlite3_last_insert_rowid(db_); }
int Database::Changes() const { return sqlite3_changes(db_); }

int Database::UserVersion() {
  Statement& s = Prepare("PRAGMA user_version");
  s.Step();
  const int v = static_cast<int>(s.Int(0));
  s.Reset();
  return v;
}

void Database::SetUserVersion(int v) { Exec("PRAGMA user_version = " + std::to_string(v)); }

Statement::Statement(Database& db, sqlite3_stmt* stmt, std::string sql) : db_(db), stmt_(stmt), sql_(std::move(sql)) {}
Statement::~Statement() { sqlite3_finalize(stmt_); }

namespace {
void Check(Database& db, int rc, const std::string& sql) {
  if (rc != SQLITE_OK) db.Fail(rc, "cannot bind a value of '" + sql.substr(0, 80) + "'");
}
}  // namespace

Statement& Statement::Bind(int i, std::int64_t v) {
  Check(db_, sqlite3_bind_int64(stmt_, i, v), sql_);
  return *this;
}
Statement& Statement::Bind(int i, double v) {
  Check(db_, sqlite3_bind_double(stmt_, i, v), sql_);
  return *this;
}
Statement& Statement::Bind(int i, std::string_view v) {
  Check(db_, sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT), sql_);
  return *this;
}
Statement& Statement::BindBlob(int i, const void* data, size_t size) {
  // An empty blob with a null pointer would bind NULL: bind a zero-length blob instead.
  if (size == 0 || data == nullptr) {
    Check(db_, sqlite3_bind_zeroblob(stmt_, i, 0), sql_);
    return *this;
  }
  Check(db_, sqlite3_bind_blob(stmt_, i, data, static_cast<int>(size), SQLITE_TRANSIENT), sql_);
  return *this;
}
Statement& Statement::BindNull(int i) {
  Check(db_, sqlite3_bind_null(stmt_, i), sql_);
  return *this;
}

bool Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  sqlite3_reset(stmt_);
  db_.Fail(rc, "'" + sql_.substr(0, 120) + "' failed");
}

void Statement::Run() {
  while (Step()) {
  }
  Reset();
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

bool Statement::IsNull(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
std::int64_t Statement::Int(int c) const { return sqlite3_column_int64(stmt_, c); }
double Statement::Double(int c) const { return sqlite3_column_double(stmt_, c); }
std::string Statement::Text(int c) const {
  const unsigned char* t = sqlite3_column_text(stmt_, c);
  return t ? std::string(reinterpret_cast<const char*>(t), static_cast<size_t>(sqlite3_column_bytes(stmt_, c))) : std::string();
}
std::vector<unsigned char> Statement::Blob(int c) const {
  const auto* p = static_cast<const unsigned char*>(sqlite3_column_blob(stmt_, c));
  const int n = sqlite3_column_bytes(stmt_, c);
  return p ? std::vector<unsigned char>(p, p + n) : std::vector<unsigned char>();
}

Transaction::Transaction(Database& db) : db_(db) { db_.Exec("BEGIN IMMEDIATE"); }
Transaction::~Transaction() {
  if (!done_) {
    try {
      db_.Exec("ROLLBACK");
    } catch (...) {
      // A failed rollback leaves SQLite to roll back on close; never throw from here.
    }
  }
}
void Transaction::Commit() {
  db_.Exec("COMMIT");
  done_ = true;
}

}  // namespace artiface::session
