// Helpers for the tests that drive gonio's binaries as a user does: `gonio ARGS` in a directory,
// a coordinator and workers on loopback, and the JSON the CLI prints. Built on process.h (one
// helper library for processes, tests/common); the names the client tests have always used live
// in gonio::testing.
#ifndef GONIO_TESTS_COMMON_CLI_PROCESS_H_
#define GONIO_TESTS_COMMON_CLI_PROCESS_H_

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "json.h"
#include "process.h"

namespace gonio::testing {

using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::TempDir;

// Runs argv[0] (a path) with argv in `cwd`, stdout and stderr captured, killed after
// `timeout_seconds` (scaled by GONIO_TEST_TIME_SCALE).
CommandResult RunCommand(const std::vector<std::string>& argv, const std::string& cwd,
                         double timeout_seconds = 300);

// `gonio ARGS...` from GONIO_BIN_DIR.
CommandResult Gonio(const std::vector<std::string>& args, const std::string& cwd,
                    double timeout_seconds = 300);

// test_common's background process, started in `cwd`.
class BackgroundProcess : public test_common::BackgroundProcess {
 public:
  BackgroundProcess(const std::vector<std::string>& argv, const std::string& cwd,
                    const std::string& log_prefix)
      : test_common::BackgroundProcess(argv, log_prefix, {}, cwd) {}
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

}  // namespace gonio::testing

#endif  // GONIO_TESTS_COMMON_CLI_PROCESS_H_
