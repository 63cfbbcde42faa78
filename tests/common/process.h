// Process helpers shared by the tests that drive real binaries and daemons (tests/deploy and
// later ones): temporary directories, running a command to completion, background processes in
// their own process group that are always stopped and reaped, and finding free ports.
#ifndef GONIO_TESTS_COMMON_PROCESS_H_
#define GONIO_TESTS_COMMON_PROCESS_H_

#include <sys/types.h>

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace gonio::test_common {

// A binary built by this tree: GONIO_BIN_DIR/name.
std::string BinaryPath(const std::string& name);
// A file of the source tree: GONIO_SOURCE_DIR/relative.
std::string SourcePath(const std::string& relative);
// The first of `names` found on $PATH (or in /usr/sbin, /sbin), as a path; empty when none.
std::string FindProgram(const std::string& name);

std::string ReadFile(const std::string& path);
void WriteFile(const std::string& path, const std::string& text);

// A fresh directory under $TMPDIR (or /tmp), removed with its contents on destruction (kept when
// $GONIO_KEEP_TEST_DIRS is set, for debugging).
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "gonio-test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }
  // Writes `text` to File(name) and returns that path.
  std::string Write(const std::string& name, const std::string& text) const;

 private:
  std::string path_;
};

struct CommandResult {
  int exit_code = -1;  // -1: killed (timeout or signal)
  std::string out, err;
  std::string Describe() const;  // for failure messages
};

// Runs argv[0] (a path, or a name looked up on $PATH) with stdout and stderr captured, killed
// with its process group after timeout_seconds. The child dies with the test (PR_SET_PDEATHSIG).
// It runs in `cwd` when given, else in the test's own.
CommandResult RunCommand(const std::vector<std::string>& argv, double timeout_seconds = 60,
                         const std::vector<std::string>& extra_env = {},
                         const std::string& cwd = "");

// A process in the background, leading its own process group, stdout and stderr in files
// (log_prefix.out, .err), in `cwd` when given. Destruction sends SIGTERM to the group, then
// SIGKILL after 5 s, and reaps it.
class BackgroundProcess {
 public:
  BackgroundProcess(const std::vector<std::string>& argv, const std::string& log_prefix,
                    const std::vector<std::string>& extra_env = {}, const std::string& cwd = "");
  ~BackgroundProcess();
  BackgroundProcess(const BackgroundProcess&) = delete;
  BackgroundProcess& operator=(const BackgroundProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool running();
  void Signal(int sig);  // to the process only, not its group
  // Exit code once it exits (128 + signal when killed by one); nothing on timeout.
  std::optional<int> WaitExit(double timeout_seconds);
  std::string Stdout() const;
  std::string Stderr() const;
  // Waits until a line of stdout starts with `prefix`; returns the rest of that line, or
  // throws std::runtime_error (with the logs) after timeout_seconds or if the process exits.
  std::string WaitForStdoutLine(const std::string& prefix, double timeout_seconds = 30);
  // Waits until stderr contains `text`; false on timeout.
  bool WaitForStderr(const std::string& text, double timeout_seconds);
  void Kill();

 private:
  pid_t pid_ = -1;
  std::optional<int> exit_code_;
  std::string out_path_, err_path_;
};

// Polls `done` every 50 ms until it returns true or timeout_seconds pass; returns its last value.
bool WaitUntil(const std::function<bool()>& done, double timeout_seconds);

// A TCP port on 127.0.0.1 that was free a moment ago (bind to port 0, read it, close).
int FreePort();

}  // namespace gonio::test_common

#endif  // GONIO_TESTS_COMMON_PROCESS_H_
