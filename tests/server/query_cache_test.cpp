// server/query_cache.h: one load per key however many threads miss at once, failures not kept,
// least recently used out first.
#include "query_cache.h"

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "gtest/gtest.h"

namespace gonio::server {
namespace {

using Cache = LoadingCache<int>;

TEST(LoadingCache, ConcurrentMissesLoadOnce) {
  Cache cache(4);
  std::atomic<int> calls{0};
  std::vector<std::thread> threads;
  std::vector<int> got(8, 0);
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      absl::StatusOr<Cache::Value> v = cache.Get("job", [&]() -> absl::StatusOr<Cache::Value> {
        ++calls;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));  // all threads miss
        return std::make_shared<const int>(42);
      });
      got[t] = v.ok() ? **v : -1;
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(calls.load(), 1);
  EXPECT_EQ(cache.loads(), 1u);
  for (int g : got) EXPECT_EQ(g, 42);
}

TEST(LoadingCache, AFailedLoadIsReturnedButNotKept) {
  Cache cache(4);
  int calls = 0;
  auto failing = [&]() -> absl::StatusOr<Cache::Value> {
    ++calls;
    return absl::DataLossError("bad file");
  };
  EXPECT_EQ(cache.Get("job", failing).status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(cache.size(), 0u);
  absl::StatusOr<Cache::Value> v = cache.Get(
      "job", [&]() -> absl::StatusOr<Cache::Value> { return std::make_shared<const int>(7); });
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(**v, 7);
  EXPECT_EQ(calls, 1);
}

TEST(LoadingCache, EvictsTheLeastRecentlyUsed) {
  Cache cache(2);
  int calls = 0;
  auto load = [&](int x) {
    return [&calls, x]() -> absl::StatusOr<Cache::Value> {
      ++calls;
      return std::make_shared<const int>(x);
    };
  };
  ASSERT_TRUE(cache.Get("a", load(1)).ok());
  ASSERT_TRUE(cache.Get("b", load(2)).ok());
  ASSERT_TRUE(cache.Get("a", load(1)).ok());  // a is now the most recent
  ASSERT_TRUE(cache.Get("c", load(3)).ok());  // evicts b
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_EQ(**cache.Get("a", load(-1)), 1);  // still cached
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(**cache.Get("b", load(2)), 2);  // loaded again
  EXPECT_EQ(calls, 4);
}

}  // namespace
}  // namespace gonio::server
