#include "sqlite_db.h"

#include <sqlite3.h>

#include "absl/strings/str_cat.h"

namespace gonio::server {
namespace {
absl::Status SqliteError(sqlite3* db, std::string_view what) {
  return absl::InternalError(absl::StrCat("sqlite: ", std::string(what), ": ", sqlite3_errmsg(db)));
}
}  // namespace

Statement::~Statement() {
  if (stmt_ == nullptr) return;
  if (cache_ != nullptr) {
    cache_->Release(stmt_);
  } else {
    sqlite3_finalize(stmt_);
  }
}

Statement& Statement::Bind(int i, int64_t v) {
  sqlite3_bind_int64(stmt_, i, v);
  return *this;
}
Statement& Statement::Bind(int i, double v) {
  sqlite3_bind_double(stmt_, i, v);
  return *this;
}
Statement& Statement::Bind(int i, std::string_view text) {
  sqlite3_bind_text(stmt_, i, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  return *this;
}
Statement& Statement::BindBlob(int i, std::string_view bytes) {
  // A zero-length blob with a null pointer would bind NULL; keep it a blob.
  static const char kEmpty = 0;
  sqlite3_bind_blob(stmt_, i, bytes.empty() ? &kEmpty : bytes.data(),
                    static_cast<int>(bytes.size()), SQLITE_TRANSIENT);
  return *this;
}
Statement& Statement::BindNull(int i) {
  sqlite3_bind_null(stmt_, i);
  return *this;
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

absl::StatusOr<bool> Statement::Step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return SqliteError(db_, sqlite3_sql(stmt_));
}

absl::Status Statement::Run() {
  for (;;) {
    absl::StatusOr<bool> row = Step();
    if (!row.ok()) return row.status();
    if (!*row) return absl::OkStatus();
  }
}

int64_t Statement::Int(int col) const { return sqlite3_column_int64(stmt_, col); }
double Statement::Double(int col) const { return sqlite3_column_double(stmt_, col); }
std::string Statement::Text(int col) const {
  const unsigned char* p = sqlite3_column_text(stmt_, col);
  if (p == nullptr) return "";
  return std::string(reinterpret_cast<const char*>(p), sqlite3_column_bytes(stmt_, col));
}
std::string Statement::Blob(int col) const {
  const void* p = sqlite3_column_blob(stmt_, col);
  if (p == nullptr) return "";
  return std::string(static_cast<const char*>(p), sqlite3_column_bytes(stmt_, col));
}
bool Statement::IsNull(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }

absl::StatusOr<std::unique_ptr<Database>> Database::Open(const std::string& path) {
  sqlite3* db = nullptr;
  const int rc =
      sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    sqlite3_close(db);
    return absl::UnavailableError(absl::StrCat(path, ": cannot open job store: ", msg));
  }
  std::unique_ptr<Database> out(new Database(db));
  // Another process (sqlite3 shell, a second coordinator by mistake) may hold the lock briefly.
  sqlite3_busy_timeout(db, 5000);
  absl::Status s =
      out->Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;");
  if (!s.ok()) return absl::UnavailableError(absl::StrCat(path, ": ", std::string(s.message())));
  return out;
}

Database::~Database() {
  for (auto& [sql, stmt] : idle_) sqlite3_finalize(stmt);
  sqlite3_close_v2(db_);
}

void Database::Release(sqlite3_stmt* stmt) {
  sqlite3_reset(stmt);
  sqlite3_clear_bindings(stmt);
  if (idle_.size() >= kMaxCached) {
    sqlite3_finalize(stmt);
    return;
  }
  idle_.emplace(sqlite3_sql(stmt), stmt);
}

absl::Status Database::Exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    return absl::InternalError(absl::StrCat("sqlite: ", msg));
  }
  return absl::OkStatus();
}

absl::StatusOr<Statement> Database::Prepare(std::string_view sql) {
  // sqlite3_sql gives back the text as prepared, which is `sql` up to its first statement's end;
  // the job store prepares one statement per call, so the texts match.
  if (auto it = idle_.find(std::string(sql)); it != idle_.end()) {
    sqlite3_stmt* stmt = it->second;
    idle_.erase(it);
    return Statement(db_, stmt, this);
  }
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v3(db_, sql.data(), static_cast<int>(sql.size()), SQLITE_PREPARE_PERSISTENT,
                         &stmt, nullptr) != SQLITE_OK) {
    return SqliteError(db_, sql);
  }
  return Statement(db_, stmt, this);
}

int64_t Database::Changes() const { return sqlite3_changes64(db_); }

absl::Status Database::FlushBatch() {
  if (open_batch_ == 0) return absl::OkStatus();
  const uint64_t batch = open_batch_;
  open_batch_ = 0;
  batch_size_ = 0;
  absl::Status s = Exec("COMMIT");
  if (!s.ok()) Exec("ROLLBACK").IgnoreError();
  if (on_batch_end_) on_batch_end_(batch, s);
  return s;
}

absl::StatusOr<std::unique_ptr<Transaction>> Transaction::Begin(Database* db) {
  // Its own commit must not carry the batch's changes, nor wait for them: flush them first.
  if (absl::Status s = db->FlushBatch(); !s.ok()) return s;
  if (absl::Status s = db->Exec("BEGIN IMMEDIATE"); !s.ok()) return s;
  return std::unique_ptr<Transaction>(new Transaction(db, 0));
}

absl::StatusOr<std::unique_ptr<Transaction>> Transaction::BeginBatched(Database* db,
                                                                       int max_batch) {
  // A batch SQLite rolled back on its own (a full disk can) is over: its commit reports that.
  if (db->open_batch_ != 0 &&
      (db->batch_size_ >= max_batch || sqlite3_get_autocommit(db->db_) != 0)) {
    db->FlushBatch().IgnoreError();  // its callers hear of a failure through on_batch_end
  }
  if (db->open_batch_ == 0) {
    if (absl::Status s = db->Exec("BEGIN IMMEDIATE"); !s.ok()) return s;
    db->open_batch_ = ++db->last_batch_;
  }
  // Prepared once and kept (Exec would parse it at every call).
  absl::StatusOr<Statement> savepoint = db->Prepare("SAVEPOINT batched");
  if (!savepoint.ok()) return savepoint.status();
  if (absl::Status s = savepoint->Run(); !s.ok()) return s;
  ++db->batch_size_;
  return std::unique_ptr<Transaction>(new Transaction(db, db->open_batch_));
}

Transaction::~Transaction() {
  if (done_) return;
  if (batch_ != 0) {
    db_->Exec("ROLLBACK TO batched; RELEASE batched").IgnoreError();
  } else {
    db_->Exec("ROLLBACK").IgnoreError();
  }
}

absl::Status Transaction::Commit() {
  done_ = true;
  if (batch_ != 0) {
    absl::StatusOr<Statement> release = db_->Prepare("RELEASE batched");
    absl::Status s = release.ok() ? release->Run() : release.status();
    if (!s.ok()) db_->Exec("ROLLBACK TO batched; RELEASE batched").IgnoreError();
    return s;
  }
  absl::Status s = db_->Exec("COMMIT");
  if (!s.ok()) db_->Exec("ROLLBACK").IgnoreError();
  return s;
}

}  // namespace gonio::server
