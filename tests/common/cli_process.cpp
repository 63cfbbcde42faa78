#include "cli_process.h"

#include <cctype>

namespace gonio::testing {

CommandResult RunCommand(const std::vector<std::string>& argv, const std::string& cwd,
                         double timeout_seconds) {
  return test_common::RunCommand(argv, timeout_seconds, {}, cwd);
}

CommandResult Gonio(const std::vector<std::string>& args, const std::string& cwd,
                    double timeout_seconds) {
  std::vector<std::string> argv = {BinaryPath("gonio")};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunCommand(argv, cwd, timeout_seconds);
}

Coordinator StartCoordinator(const std::string& data_dir, const std::string& log_dir) {
  Coordinator c;
  c.process = std::make_unique<BackgroundProcess>(
      std::vector<std::string>{BinaryPath("gonio-coordinator"), "--listen", "127.0.0.1:0",
                               "--data-dir", data_dir},
      log_dir, log_dir + "/coordinator");
  std::string where = c.process->WaitForStdoutLine("listening on ");
  while (!where.empty() && std::isspace(static_cast<unsigned char>(where.back()))) where.pop_back();
  // Port 0 was asked for, so the line holds the real one; talk to it over loopback.
  const size_t colon = where.rfind(':');
  if (colon == std::string::npos) throw std::runtime_error("bad listening line: " + where);
  c.address = "127.0.0.1:" + where.substr(colon + 1);
  return c;
}

std::vector<std::unique_ptr<BackgroundProcess>> StartWorkers(const Coordinator& c, int n,
                                                             const TempDir& dir) {
  std::vector<std::unique_ptr<BackgroundProcess>> workers;
  for (int i = 1; i <= n; ++i) {
    const std::string name = "w" + std::to_string(i);
    workers.push_back(std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-worker"), "--coordinator", c.address,
                                 "--threads", "1", "--name", name},
        dir.path(), dir.File(name)));
  }
  return workers;
}

}  // namespace gonio::testing
