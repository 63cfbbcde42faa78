#include "gonio/server/http_guard.h"

#include <arpa/inet.h>
#include <dirent.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "spdlog/spdlog.h"

namespace gonio::server {
namespace {

using Clock = std::chrono::steady_clock;
constexpr size_t kPeekBytes = 64 << 10;
constexpr int kTickMs = 50;

struct Key {
  int fd;
  ino_t ino;
  bool operator<(const Key& o) const { return fd != o.fd ? fd < o.fd : ino < o.ino; }
};

struct Conn {
  std::string peer;
  std::function<void()> task;
  Clock::time_point deadline;
  bool running = false;
  bool closing = false;  // shut down by the guard (slow, or evicted); its task is closing it
  size_t peeked = 0;     // bytes seen waiting at the last look
};

// The connection a pool thread is running, for RequestRead.
thread_local Key current_key{-1, 0};

std::string PeerOf(int fd) {
  sockaddr_storage a{};
  socklen_t n = sizeof a;
  if (::getpeername(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0) return "";
  char buf[INET6_ADDRSTRLEN] = {};
  if (a.ss_family == AF_INET) {
    ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(&a)->sin_addr, buf, sizeof buf);
  } else if (a.ss_family == AF_INET6) {
    ::inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(&a)->sin6_addr, buf, sizeof buf);
  }
  return buf;
}

int LocalPort(int fd) {
  sockaddr_storage a{};
  socklen_t n = sizeof a;
  if (::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) != 0) return -1;
  if (a.ss_family == AF_INET) return ntohs(reinterpret_cast<sockaddr_in*>(&a)->sin_port);
  if (a.ss_family == AF_INET6) return ntohs(reinterpret_cast<sockaddr_in6*>(&a)->sin6_port);
  return -1;
}

ino_t InodeOf(int fd) {
  struct stat st {};
  return ::fstat(fd, &st) == 0 && S_ISSOCK(st.st_mode) ? st.st_ino : 0;
}

// Whether a plain-HTTP request has arrived whole: its header, and its body up to what fits the
// peek window. EOF and errors count as arrived (the task then closes the connection).
bool Arrived(int fd, bool tls, size_t* peeked) {
  static thread_local std::string buf(kPeekBytes, '\0');
  const ssize_t n = ::recv(fd, buf.data(), buf.size(), MSG_PEEK | MSG_DONTWAIT);
  if (n < 0) return errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR;
  if (n == 0) return true;
  *peeked = size_t(n);
  if (tls) return true;  // encrypted: the pool's request deadline bounds the rest
  const absl::string_view got(buf.data(), size_t(n));
  const size_t end = got.find("\r\n\r\n");
  if (end == absl::string_view::npos) return size_t(n) == buf.size();
  size_t length = 0;
  for (absl::string_view line : absl::StrSplit(got.substr(0, end), "\r\n")) {
    const size_t colon = line.find(':');
    if (colon == absl::string_view::npos) continue;
    if (absl::EqualsIgnoreCase(absl::StripAsciiWhitespace(line.substr(0, colon)),
                               "content-length")) {
      uint64_t v = 0;
      if (absl::SimpleAtoi(absl::StripAsciiWhitespace(line.substr(colon + 1)), &v)) {
        length = size_t(std::min<uint64_t>(v, kPeekBytes));
      }
    }
  }
  return size_t(n) >= std::min(buf.size(), end + 4 + length);
}

class GuardImpl;

// cpp-httplib's task queue: what its listen loop hands each accepted connection to.
class GuardedQueue final : public httplib::TaskQueue {
 public:
  explicit GuardedQueue(std::shared_ptr<GuardImpl> guard);
  void enqueue(std::function<void()> fn) override;
  void shutdown() override;

 private:
  std::shared_ptr<GuardImpl> guard_;
};

class GuardImpl final : public HttpGuard, public std::enable_shared_from_this<GuardImpl> {
 public:
  GuardImpl(const HttpGuardOptions& o, bool tls) : o_(o), tls_(tls) {}
  ~GuardImpl() override {
    Stop();
    // The poller holds a reference: if it held the last, this runs on its own thread.
    if (poller_.joinable()) poller_.detach();
  }

  void set_port(int port) override {
    port_ = port;
    // cpp-httplib listens with a backlog of 5: a burst of connections (an attack, or many
    // browsers) overflows it and the kernel drops SYNs, which clients retry only after 1, 3, 7 s.
    // Listening again on the same socket raises the backlog.
    if (const int fd = listen_fd_; fd >= 0) ::listen(fd, SOMAXCONN);
  }
  // The listening socket, as cpp-httplib creates it (set_socket_options).
  void set_listen_fd(int fd) { listen_fd_ = fd; }
  long slow_closed() const override { return slow_closed_; }
  long refused() const override { return refused_; }

  void RequestRead() override {
    std::lock_guard lock(mu_);
    auto it = conns_.find(current_key);
    if (it != conns_.end()) it->second.deadline = Clock::now() + Seconds(o_.request_seconds);
  }

  void Start() {
    std::lock_guard lock(mu_);
    if (pool_ != nullptr) return;
    pool_ = std::make_unique<httplib::ThreadPool>(size_t(std::max(1, o_.threads)));
    if (::pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) wake_[0] = wake_[1] = -1;
    stop_ = false;
    poller_ = std::thread([self = shared_from_this()] { self->Poll(); });
  }

  // Closes what still waits (its task runs, sees EOF and closes the socket), then drains the pool.
  void Stop() {
    {
      std::lock_guard lock(mu_);
      if (pool_ == nullptr || stop_) return;
      stop_ = true;
    }
    Wake();
    if (poller_.joinable() && poller_.get_id() != std::this_thread::get_id()) poller_.join();
    std::unique_ptr<httplib::ThreadPool> pool;
    {
      std::lock_guard lock(mu_);
      for (auto& [key, c] : conns_) {
        if (c.running) continue;
        ::shutdown(key.fd, SHUT_RDWR);
        Dispatch(key, c);
      }
      pool = std::move(pool_);
    }
    pool->shutdown();
    for (int& fd : wake_) {
      if (fd >= 0) ::close(fd);
      fd = -1;
    }
  }

  void Enqueue(std::function<void()> fn) {
    const Key key = NewConnection();
    std::lock_guard lock(mu_);
    if (key.fd < 0 || stop_) {  // not found (or stopping): run it unguarded rather than drop it
      pool_->enqueue(std::move(fn));
      return;
    }
    Conn c;
    c.peer = PeerOf(key.fd);
    c.task = std::move(fn);
    c.deadline = Clock::now() + Seconds(o_.header_seconds);
    int from_peer = 0;
    for (const auto& [k, other] : conns_) from_peer += !other.closing && other.peer == c.peer;
    // Full: the longest-waiting connection whose request has not arrived makes room (a client
    // that sends its request promptly is never that one); with none waiting, the new one goes.
    if (int(conns_.size()) >= o_.max_connections) {
      auto oldest = conns_.end();
      for (auto it = conns_.begin(); it != conns_.end(); ++it) {
        if (!it->second.running &&
            (oldest == conns_.end() || it->second.deadline < oldest->second.deadline)) {
          oldest = it;
        }
      }
      if (oldest != conns_.end()) {
        ::shutdown(oldest->first.fd, SHUT_RDWR);
        oldest->second.closing = true;
        ++slow_closed_;
        Dispatch(oldest->first, oldest->second);
      }
    }
    const int open = int(std::count_if(conns_.begin(), conns_.end(),
                                       [](const auto& kv) { return !kv.second.closing; }));
    if (open >= o_.max_connections || (o_.max_per_peer > 0 && from_peer >= o_.max_per_peer)) {
      ++refused_;
      if (refused_ % 100 == 1) {
        spdlog::warn(
            "http :{}: refusing connections from {} ({} open, {} from it; limits {} and "
            "{}), {} so far",
            int(port_), c.peer, conns_.size(), from_peer, o_.max_connections, o_.max_per_peer,
            long(refused_));
      }
      ::shutdown(key.fd, SHUT_RDWR);
      others_.insert(key);  // known, so the next connection is told apart from it
      pool_->enqueue(std::move(c.task));
      return;
    }
    conns_.emplace(key, std::move(c));
    Wake();
  }

 private:
  static std::chrono::nanoseconds Seconds(double s) {
    return std::chrono::nanoseconds(int64_t(s * 1e9));
  }

  void Wake() {
    if (wake_[1] >= 0) {
      const char b = 0;
      [[maybe_unused]] ssize_t n = ::write(wake_[1], &b, 1);
    }
  }

  // The socket cpp-httplib just accepted (the listen thread calls enqueue right after accept):
  // the one connected to our port that is not known yet. {-1, 0} when there is not exactly one.
  Key NewConnection() {
    const int port = port_;
    if (port <= 0) return {-1, 0};
    std::vector<Key> found;
    DIR* d = ::opendir("/proc/self/fd");
    if (d == nullptr) return {-1, 0};
    while (dirent* e = ::readdir(d)) {
      int fd = -1;
      if (!absl::SimpleAtoi(e->d_name, &fd) || fd == ::dirfd(d)) continue;
      const ino_t ino = InodeOf(fd);
      if (ino == 0 || LocalPort(fd) != port || PeerOf(fd).empty()) continue;
      found.push_back({fd, ino});
    }
    ::closedir(d);
    std::lock_guard lock(mu_);
    const std::set<Key> open(found.begin(), found.end());
    for (auto it = others_.begin(); it != others_.end();) {
      it = open.count(*it) != 0 ? std::next(it) : others_.erase(it);  // gone since
    }
    // One is expected (every accept is followed by its enqueue); should there be more, the
    // newest socket (the highest inode) is this one, and the others are remembered as known.
    Key out{-1, 0};
    for (const Key& k : found) {
      if (conns_.count(k) != 0 || others_.count(k) != 0) continue;
      if (out.fd >= 0) others_.insert(k.ino > out.ino ? out : k);
      if (out.fd < 0 || k.ino > out.ino) out = k;
    }
    return out;
  }

  // Hands a connection to the pool; called with mu_ held.
  void Dispatch(const Key& key, Conn& c) {
    c.running = true;
    std::function<void()> task = std::move(c.task);
    pool_->enqueue([self = shared_from_this(), key, task = std::move(task)] {
      current_key = key;
      task();
      current_key = Key{-1, 0};
      std::lock_guard lock(self->mu_);
      self->conns_.erase(key);
    });
  }

  void Poll() {
    std::vector<pollfd> fds;
    std::vector<Key> keys;
    for (;;) {
      fds.clear();
      keys.clear();
      fds.push_back({wake_[0], POLLIN, 0});
      {
        std::lock_guard lock(mu_);
        if (stop_) return;
        for (const auto& [key, c] : conns_) {
          // One with some bytes waiting would wake poll at once for ever: look at it each tick.
          if (!c.running && c.peeked == 0) {
            fds.push_back({key.fd, POLLIN, 0});
            keys.push_back(key);
          }
        }
      }
      ::poll(fds.data(), fds.size(), kTickMs);
      if (fds[0].revents & POLLIN) {
        char drain[64];
        while (::read(wake_[0], drain, sizeof drain) > 0) {
        }
      }
      const Clock::time_point now = Clock::now();
      std::lock_guard lock(mu_);
      if (stop_) return;
      for (auto it = conns_.begin(); it != conns_.end(); ++it) {
        const Key& key = it->first;
        Conn& c = it->second;
        if (c.running) {
          // Past its request deadline: shut the socket (if it is still this connection's) so
          // the pool thread's read or write fails and cpp-httplib closes it.
          if (now > c.deadline && InodeOf(key.fd) == key.ino) {
            ::shutdown(key.fd, SHUT_RDWR);
            c.deadline = Clock::time_point::max();
            c.closing = true;
            ++slow_closed_;
          }
          continue;
        }
        if (Arrived(key.fd, tls_, &c.peeked)) {
          c.deadline = now + Seconds(o_.header_seconds);  // for a TLS handshake and header
          Dispatch(key, c);
        } else if (now > c.deadline) {
          ::shutdown(key.fd, SHUT_RDWR);
          c.closing = true;
          ++slow_closed_;
          Dispatch(key, c);
        }
      }
    }
  }

  const HttpGuardOptions o_;
  const bool tls_;
  std::atomic<int> port_{0};
  std::atomic<int> listen_fd_{-1};
  std::atomic<long> slow_closed_{0}, refused_{0};
  std::mutex mu_;
  std::map<Key, Conn> conns_;                  // guarded by mu_: waiting and running
  std::set<Key> others_;                       // guarded by mu_: open, refused or untracked
  std::unique_ptr<httplib::ThreadPool> pool_;  // guarded by mu_
  bool stop_ = false;                          // guarded by mu_
  int wake_[2] = {-1, -1};
  std::thread poller_;
};

GuardedQueue::GuardedQueue(std::shared_ptr<GuardImpl> guard) : guard_(std::move(guard)) {
  guard_->Start();
}
void GuardedQueue::enqueue(std::function<void()> fn) { guard_->Enqueue(std::move(fn)); }
void GuardedQueue::shutdown() { guard_->Stop(); }

}  // namespace

std::shared_ptr<HttpGuard> HttpGuard::Install(httplib::Server* server,
                                              const HttpGuardOptions& options, bool tls) {
  auto guard = std::make_shared<GuardImpl>(options, tls);
  server->new_task_queue = [guard] { return new GuardedQueue(guard); };
  // cpp-httplib's own options, and the socket's number for set_port.
  server->set_socket_options([guard](socket_t fd) {
    httplib::default_socket_options(fd);
    guard->set_listen_fd(int(fd));
  });
  server->set_keep_alive_max_count(1);
  return guard;
}

}  // namespace gonio::server
