// Helpers for the client tests, which drive the real binaries: temporary directories, running a
// command to completion, background processes that are always killed, and a tiny JSON parser
// (enough for the CLI's --json output; no dependency to install).
#ifndef GONIO_TESTS_CLIENT_TEST_UTIL_H_
#define GONIO_TESTS_CLIENT_TEST_UTIL_H_

#include <sys/types.h>

#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace gonio::testing {

// A binary built by this tree: GONIO_BIN_DIR/name.
std::string BinaryPath(const std::string& name);

// A fresh directory under $TMPDIR (or /tmp), removed with its contents on destruction
// (kept when $GONIO_KEEP_TEST_DIRS is set, for debugging).
class TempDir {
 public:
  TempDir();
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

// Runs argv[0] (a path) with argv in `cwd`, stdout and stderr captured, killed after
// `timeout_seconds`. The child dies with the test process (PR_SET_PDEATHSIG).
CommandResult RunCommand(const std::vector<std::string>& argv, const std::string& cwd,
                         double timeout_seconds = 300);

// `gonio ARGS...` from GONIO_BIN_DIR.
CommandResult Gonio(const std::vector<std::string>& args, const std::string& cwd,
                    double timeout_seconds = 300);

// A process running in the background with stdout and stderr in files. Destruction kills its
// whole process group (SIGTERM, then SIGKILL) and reaps it, so no test leaves one behind.
class BackgroundProcess {
 public:
  BackgroundProcess(const std::vector<std::string>& argv, const std::string& cwd,
                    const std::string& log_prefix);
  ~BackgroundProcess();
  BackgroundProcess(const BackgroundProcess&) = delete;
  BackgroundProcess& operator=(const BackgroundProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool running();
  std::string Stdout() const;
  std::string Stderr() const;
  // Waits until a line of stdout starts with `prefix`; returns the rest of that line, or
  // throws std::runtime_error (with the logs) after `timeout_seconds` or if the process exits.
  std::string WaitForStdoutLine(const std::string& prefix, double timeout_seconds = 30);
  void Kill();

 private:
  pid_t pid_ = -1;
  std::string out_path_, err_path_;
};

// Starts gonio-coordinator --listen 127.0.0.1:0 --data-dir DIR and returns it with its address
// (read from its "listening on HOST:PORT" line).
struct Coordinator {
  std::unique_ptr<BackgroundProcess> process;
  std::string address;
};
Coordinator StartCoordinator(const std::string& data_dir, const std::string& log_dir);
// `n` gonio-worker processes of one thread each on `c`, named w1 ... wn, logs in `dir`.
std::vector<std::unique_ptr<BackgroundProcess>> StartWorkers(const Coordinator& c, int n,
                                                             const TempDir& dir);

// A parsed JSON value.
struct Json {
  enum Type { kNull, kBool, kNumber, kString, kArray, kObject } type = kNull;
  bool boolean = false;
  double number = 0;
  std::string string;
  std::vector<Json> array;
  std::map<std::string, Json> object;

  bool Has(const std::string& key) const { return type == kObject && object.count(key) > 0; }
  // Throws std::runtime_error when not an object or the key is missing.
  const Json& operator[](const std::string& key) const;
  std::vector<double> Numbers() const;  // an array of numbers
};
// Throws std::runtime_error with the offset on malformed input or trailing garbage.
Json ParseJson(const std::string& text);

}  // namespace gonio::testing

#endif  // GONIO_TESTS_CLIENT_TEST_UTIL_H_
