#include "process.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "time_scale.h"

extern char** environ;

namespace gonio::test_common {
namespace {

using Clock = std::chrono::steady_clock;

// A deadline `seconds` from now, scaled by GONIO_TEST_TIME_SCALE (time_scale.h): every wait of
// these helpers goes through it.
Clock::time_point After(double seconds) {
  return Clock::now() + std::chrono::milliseconds(int64_t(Scaled(seconds) * 1000));
}

// fork + exec with stdout/stderr redirected to files; the child leads its own process group (so
// a kill reaches anything it starts) and gets SIGKILL if the test process dies first. The
// environment is built before the fork: after it, only async-signal-safe calls.
pid_t Spawn(const std::vector<std::string>& argv, const std::string& out_path,
            const std::string& err_path, const std::vector<std::string>& extra_env,
            const std::string& cwd) {
  std::string program = argv.at(0);
  if (program.find('/') == std::string::npos) {
    const std::string found = FindProgram(program);
    if (!found.empty()) program = found;
  }
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) env_strings.emplace_back(*e);
  for (const std::string& kv : extra_env) env_strings.push_back(kv);
  std::vector<char*> env;
  for (std::string& kv : env_strings) env.push_back(kv.data());
  env.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);  // the parent died before prctl
    const int out = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int null = ::open("/dev/null", O_RDONLY);
    if (out < 0 || err < 0 || null < 0) ::_exit(126);
    if (!cwd.empty() && ::chdir(cwd.c_str()) != 0) ::_exit(126);
    ::dup2(null, 0);
    ::dup2(out, 1);
    ::dup2(err, 2);
    ::execve(program.c_str(), args.data(), env.data());
    const char msg[] = "exec failed\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also from the parent, so a kill right away cannot miss the group
  return pid;
}

int Decode(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

}  // namespace

std::string BinaryPath(const std::string& name) { return std::string(GONIO_BIN_DIR) + "/" + name; }
std::string SourcePath(const std::string& relative) {
  return std::string(GONIO_SOURCE_DIR) + "/" + relative;
}

std::string FindProgram(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string dirs = std::string(path ? path : "") + ":/usr/sbin:/sbin:/usr/bin:/bin";
  std::stringstream ss(dirs);
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    const std::string candidate = dir + "/" + name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return "";
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buf;
  buf << in.rdbuf();
  return buf.str();
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path);
}

TempDir::TempDir(const std::string& prefix) {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/" + prefix + "-XXXXXX";
  std::vector<char> buf(pattern.begin(), pattern.end());
  buf.push_back('\0');
  if (::mkdtemp(buf.data()) == nullptr) {
    throw std::runtime_error(std::string("mkdtemp: ") + std::strerror(errno));
  }
  path_ = buf.data();
}

TempDir::~TempDir() {
  if (std::getenv("GONIO_KEEP_TEST_DIRS") != nullptr) return;
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string TempDir::Write(const std::string& name, const std::string& text) const {
  const std::string path = File(name);
  WriteFile(path, text);
  return path;
}

std::string CommandResult::Describe() const {
  return "exit code " + std::to_string(exit_code) + "\n--- stdout ---\n" + out +
         "\n--- stderr ---\n" + err;
}

CommandResult RunCommand(const std::vector<std::string>& argv, double timeout_seconds,
                         const std::vector<std::string>& extra_env, const std::string& cwd) {
  TempDir dir("gonio-cmd");
  const std::string out_path = dir.File("out"), err_path = dir.File("err");
  const pid_t pid = Spawn(argv, out_path, err_path, extra_env, cwd);
  const auto deadline = After(timeout_seconds);
  int status = 0;
  CommandResult result;
  for (;;) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) {
      result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      break;
    }
    if (Clock::now() > deadline) {
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      result.err = "(killed after " + std::to_string(Scaled(timeout_seconds)) + " s)\n";
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(-pid, SIGKILL);  // anything the command left running in its group
  result.out = ReadFile(out_path);
  result.err += ReadFile(err_path);
  return result;
}

BackgroundProcess::BackgroundProcess(const std::vector<std::string>& argv,
                                     const std::string& log_prefix,
                                     const std::vector<std::string>& extra_env,
                                     const std::string& cwd)
    : out_path_(log_prefix + ".out"), err_path_(log_prefix + ".err") {
  pid_ = Spawn(argv, out_path_, err_path_, extra_env, cwd);
}

BackgroundProcess::~BackgroundProcess() { Kill(); }

bool BackgroundProcess::running() {
  if (pid_ < 0 || exit_code_) return false;
  int status = 0;
  if (::waitpid(pid_, &status, WNOHANG) == pid_) {
    exit_code_ = Decode(status);
    ::kill(-pid_, SIGKILL);
    return false;
  }
  return true;
}

void BackgroundProcess::Signal(int sig) {
  if (running()) ::kill(pid_, sig);
}

std::optional<int> BackgroundProcess::WaitExit(double timeout_seconds) {
  const auto deadline = After(timeout_seconds);
  while (running()) {
    if (Clock::now() > deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return exit_code_;
}

void BackgroundProcess::Kill() {
  if (pid_ < 0) return;
  if (running()) {
    ::kill(-pid_, SIGTERM);
    if (!WaitExit(5)) {
      ::kill(-pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
      exit_code_ = Decode(status);
    }
  }
  ::kill(-pid_, SIGKILL);  // stragglers in the group
  pid_ = -1;
}

std::string BackgroundProcess::Stdout() const { return ReadFile(out_path_); }
std::string BackgroundProcess::Stderr() const { return ReadFile(err_path_); }

std::string BackgroundProcess::WaitForStdoutLine(const std::string& prefix,
                                                 double timeout_seconds) {
  const auto deadline = After(timeout_seconds);
  for (;;) {
    std::istringstream lines(Stdout());
    std::string line;
    while (std::getline(lines, line)) {
      if (line.rfind(prefix, 0) == 0 && !lines.eof()) return line.substr(prefix.size());
    }
    if (!running() || Clock::now() > deadline) {
      throw std::runtime_error("no line starting with '" + prefix + "'; stdout:\n" + Stdout() +
                               "\nstderr:\n" + Stderr());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

bool BackgroundProcess::WaitForStderr(const std::string& text, double timeout_seconds) {
  return WaitUntil([&] { return Stderr().find(text) != std::string::npos; }, timeout_seconds);
}

bool WaitUntil(const std::function<bool()>& done, double timeout_seconds) {
  const auto deadline = After(timeout_seconds);
  for (;;) {
    if (done()) return true;
    if (Clock::now() > deadline) return done();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::runtime_error("socket");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    ::close(fd);
    throw std::runtime_error("bind 127.0.0.1:0");
  }
  const int port = ntohs(a.sin_port);
  ::close(fd);
  return port;
}

}  // namespace gonio::test_common
