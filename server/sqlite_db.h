// A thin RAII layer over the SQLite C API for the job store: one connection, prepared
// statements with positional binding, errors as absl::Status. Not thread-safe; the owner locks.
#ifndef GONIO_SERVER_SQLITE_DB_H_
#define GONIO_SERVER_SQLITE_DB_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

struct sqlite3;
struct sqlite3_stmt;

namespace gonio::server {

class Database;

class Statement {
 public:
  // `cache`, when set, takes the statement back (reset, bindings cleared) on destruction instead
  // of finalizing it; the Database must outlive the Statement.
  Statement(sqlite3* db, sqlite3_stmt* stmt, Database* cache = nullptr)
      : db_(db), stmt_(stmt), cache_(cache) {}
  Statement(Statement&& other) noexcept : db_(other.db_), stmt_(other.stmt_), cache_(other.cache_) {
    other.stmt_ = nullptr;
  }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  // Binding, 1-based like SQLite. Blobs and text are copied (SQLITE_TRANSIENT).
  Statement& Bind(int i, int64_t v);
  Statement& Bind(int i, double v);
  Statement& Bind(int i, std::string_view text);
  Statement& Bind(int i, const char* text) { return Bind(i, std::string_view(text)); }
  Statement& BindBlob(int i, std::string_view bytes);
  Statement& BindNull(int i);

  // Resets to run again; bindings are cleared.
  void Reset();
  // Steps once: true when a row is available, false when done; errors as INTERNAL.
  absl::StatusOr<bool> Step();
  // Steps to completion, for statements without rows.
  absl::Status Run();

  int64_t Int(int col) const;
  double Double(int col) const;
  std::string Text(int col) const;  // "" for NULL
  std::string Blob(int col) const;
  bool IsNull(int col) const;

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_;
  Database* cache_;
};

class Database {
 public:
  // Opens or creates `path`, sets WAL mode, a busy timeout and foreign keys.
  static absl::StatusOr<std::unique_ptr<Database>> Open(const std::string& path);
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;
  ~Database();

  absl::Status Exec(const std::string& sql);  // one or more statements, no results
  // A statement for `sql`. Prepared statements are kept (issue 27: re-preparing each of a lease's
  // statements was a large part of its cost): a Statement handed back on destruction is reused by
  // the next Prepare of the same text. Two live Statements of one text are two statements. Every
  // Statement must be destroyed before the Database.
  absl::StatusOr<Statement> Prepare(std::string_view sql);
  int64_t Changes() const;  // rows changed by the last statement

  // Group commit (issue 27): Transaction::BeginBatched puts many callers' transactions into one
  // SQLite transaction, the batch, committed by FlushBatch (one WAL append for the pages they
  // share, one sync with synchronous=FULL). Batches are numbered from 1; a statement run outside
  // a Transaction while a batch is open joins the batch.
  uint64_t open_batch() const { return open_batch_; }  // 0: none open
  int batch_size() const { return batch_size_; }       // transactions in the open batch
  // Commits the open batch, if any (rolled back when the commit fails); `on_batch_end` hears of
  // the batch's number and outcome either way.
  absl::Status FlushBatch();
  void set_on_batch_end(std::function<void(uint64_t, const absl::Status&)> f) {
    on_batch_end_ = std::move(f);
  }

 private:
  friend class Statement;
  friend class Transaction;
  explicit Database(sqlite3* db) : db_(db) {}
  void Release(sqlite3_stmt* stmt);  // from ~Statement: keep it, or finalize past the cap
  sqlite3* db_;
  uint64_t open_batch_ = 0, last_batch_ = 0;
  int batch_size_ = 0;
  std::function<void(uint64_t, const absl::Status&)> on_batch_end_;
  // Idle prepared statements by their SQL text, at most kMaxCached (dynamic SQL stays bounded).
  std::unordered_multimap<std::string, sqlite3_stmt*> idle_;
  static constexpr size_t kMaxCached = 512;
};

// A write transaction; rolled back on destruction unless committed.
class Transaction {
 public:
  // A transaction of its own (BEGIN IMMEDIATE), after flushing an open batch; Commit commits it.
  static absl::StatusOr<std::unique_ptr<Transaction>> Begin(Database* db);
  // A transaction inside the open batch (a SAVEPOINT), opening one if none is (or flushing the
  // open one first once it holds max_batch transactions). Commit makes its changes part of the
  // batch: durable once batch() is flushed. Rolled back on its own (ROLLBACK TO) otherwise.
  static absl::StatusOr<std::unique_ptr<Transaction>> BeginBatched(Database* db, int max_batch);
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();
  absl::Status Commit();
  uint64_t batch() const { return batch_; }  // 0 for a transaction of its own

 private:
  Transaction(Database* db, uint64_t batch) : db_(db), batch_(batch) {}
  Database* db_;
  uint64_t batch_;
  bool done_ = false;
};

}  // namespace gonio::server

#endif  // GONIO_SERVER_SQLITE_DB_H_
