// A bounded, thread-safe cache of loaded objects by key, least recently used out first, that
// loads each key once however many callers miss on it at the same time. The BRDF service keeps
// one storage::BrdfQuery per finished job in it, so a renderer's requests do not re-read and
// re-index the database file each time.
#ifndef GONIO_SERVER_QUERY_CACHE_H_
#define GONIO_SERVER_QUERY_CACHE_H_

#include <cstddef>
#include <cstdint>
#include <functional>
#include <future>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <utility>

#include "absl/status/statusor.h"

namespace gonio::server {

template <class T>
class LoadingCache {
 public:
  using Value = std::shared_ptr<const T>;
  using Loader = std::function<absl::StatusOr<Value>()>;

  // Keeps at most `capacity` (>= 1) loaded values.
  explicit LoadingCache(size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}
  LoadingCache(const LoadingCache&) = delete;
  LoadingCache& operator=(const LoadingCache&) = delete;

  // The value for `key`, running `load` (outside the lock) when it is not cached. Callers that
  // miss on a key while it loads wait for that one load. A failed load is returned to everyone
  // who waited for it and not kept, so the next call tries again. An evicted value lives on as
  // long as a caller holds it.
  absl::StatusOr<Value> Get(const std::string& key, const Loader& load) {
    std::shared_future<absl::StatusOr<Value>> future;
    std::promise<absl::StatusOr<Value>> promise;
    bool loader = false;
    uint64_t id = 0;
    {
      std::lock_guard lock(mu_);
      auto it = index_.find(key);
      if (it != index_.end()) {
        lru_.splice(lru_.begin(), lru_, it->second);
        future = it->second->future;
      } else {
        loader = true;
        future = promise.get_future().share();
        id = ++loads_;
        lru_.push_front(Entry{key, id, future});
        index_[key] = lru_.begin();
        while (lru_.size() > capacity_) {
          index_.erase(lru_.back().key);
          lru_.pop_back();
        }
      }
    }
    if (loader) {
      absl::StatusOr<Value> v = load();
      if (v.ok() && *v == nullptr) v = absl::InternalError("loader returned no value");
      promise.set_value(v);
      if (!v.ok()) Forget(key, id);
      return v;
    }
    return future.get();
  }

  // How many loads have started (for tests and logs).
  size_t loads() const {
    std::lock_guard lock(mu_);
    return loads_;
  }
  size_t size() const {
    std::lock_guard lock(mu_);
    return lru_.size();
  }

 private:
  struct Entry {
    std::string key;
    uint64_t id;  // which load filled it
    std::shared_future<absl::StatusOr<Value>> future;
  };

  // Drops `key` if it still holds load `id` (it may have been evicted and loaded anew).
  void Forget(const std::string& key, uint64_t id) {
    std::lock_guard lock(mu_);
    auto it = index_.find(key);
    if (it != index_.end() && it->second->id == id) {
      lru_.erase(it->second);
      index_.erase(it);
    }
  }

  const size_t capacity_;
  mutable std::mutex mu_;
  std::list<Entry> lru_;  // most recently used first
  std::unordered_map<std::string, typename std::list<Entry>::iterator> index_;
  uint64_t loads_ = 0;
};

}  // namespace gonio::server

#endif  // GONIO_SERVER_QUERY_CACHE_H_
