// A child process for CLI tests: argv, stdout captured through a pipe, signals, exit status.
#ifndef GONIO_TESTS_SERVER_SUBPROCESS_H_
#define GONIO_TESTS_SERVER_SUBPROCESS_H_

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "time_scale.h"

namespace gonio::testing {

class Subprocess {
 public:
  // Starts argv[0] (a path) with the given arguments; stdout is readable with ReadLine/ReadAll,
  // stderr is inherited so logs show in the test output.
  explicit Subprocess(const std::vector<std::string>& argv) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) return;
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    // posix_spawn, not fork: the test process has gRPC threads, and a forked child may only
    // call async-signal-safe functions.
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    pid_t pid = -1;
    if (::posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ) == 0) pid_ = pid;
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    out_ = fds[0];
  }
  ~Subprocess() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      Wait();
    }
    if (out_ >= 0) ::close(out_);
  }
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;

  bool started() const { return pid_ > 0; }
  void Signal(int sig) { ::kill(pid_, sig); }

  // The next line of stdout (without the newline), or nothing on EOF or timeout.
  std::optional<std::string> ReadLine(double timeout_seconds) {
    const auto end =
        std::chrono::steady_clock::now() +
        std::chrono::milliseconds(int64_t(test_common::Scaled(timeout_seconds) * 1000));
    for (;;) {
      if (size_t nl = buffer_.find('\n'); nl != std::string::npos) {
        std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now());
      if (left.count() <= 0 || !Fill(int(left.count()))) return std::nullopt;
    }
  }
  std::string ReadAll() {
    while (Fill(30000)) {
    }
    std::string all;
    all.swap(buffer_);
    return all;
  }

  // Exit code (128 + signal when killed), waiting up to timeout; nothing on timeout.
  std::optional<int> Wait(double timeout_seconds = 30) {
    const auto end =
        std::chrono::steady_clock::now() +
        std::chrono::milliseconds(int64_t(test_common::Scaled(timeout_seconds) * 1000));
    for (;;) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      if (r < 0 || std::chrono::steady_clock::now() >= end) return std::nullopt;
      ::usleep(20000);
    }
  }

 private:
  bool Fill(int timeout_ms) {
    pollfd p{out_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return false;
    char buf[4096];
    const ssize_t n = ::read(out_, buf, sizeof(buf));
    if (n <= 0) return false;
    buffer_.append(buf, size_t(n));
    return true;
  }

  pid_t pid_ = -1;
  int out_ = -1;
  bool exited_ = false;
  std::string buffer_;
};

}  // namespace gonio::testing

#endif  // GONIO_TESTS_SERVER_SUBPROCESS_H_
