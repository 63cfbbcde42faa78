#include "test_util.h"

#include <fcntl.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "time_scale.h"

namespace gonio::testing {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buf;
  buf << in.rdbuf();
  return buf.str();
}

// fork + exec with stdout/stderr redirected to files; the child leads its own process group (so
// a kill reaches anything it starts) and gets SIGKILL if the test process dies first.
pid_t Spawn(const std::vector<std::string>& argv, const std::string& cwd,
            const std::string& out_path, const std::string& err_path) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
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
    if (out < 0 || err < 0 || null < 0 || ::chdir(cwd.c_str()) != 0) ::_exit(126);
    ::dup2(null, 0);
    ::dup2(out, 1);
    ::dup2(err, 2);
    ::execv(args[0], args.data());
    const char msg[] = "exec failed\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also from the parent, so a kill right away cannot miss the group
  return pid;
}

int DecodeWait(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return -1;
}

}  // namespace

std::string BinaryPath(const std::string& name) { return std::string(GONIO_BIN_DIR) + "/" + name; }

TempDir::TempDir() {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/gonio-test-XXXXXX";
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
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

std::string CommandResult::Describe() const {
  return "exit code " + std::to_string(exit_code) + "\n--- stdout ---\n" + out +
         "\n--- stderr ---\n" + err;
}

CommandResult RunCommand(const std::vector<std::string>& argv, const std::string& cwd,
                         double timeout_seconds) {
  // Output files live beside the caller's work, named uniquely per call.
  static int counter = 0;
  const std::string base =
      cwd + "/.cmd-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  const std::string out_path = base + ".out", err_path = base + ".err";
  const pid_t pid = Spawn(argv, cwd, out_path, err_path);
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(int64_t(test_common::Scaled(timeout_seconds) * 1000));
  int status = 0;
  CommandResult result;
  for (;;) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) {
      result.exit_code = DecodeWait(status);
      break;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      result.exit_code = -1;
      result.err =
          "(killed after " + std::to_string(test_common::Scaled(timeout_seconds)) + " s)\n";
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(-pid, SIGKILL);  // anything the command left running in its group
  result.out = ReadFile(out_path);
  result.err += ReadFile(err_path);
  std::remove(out_path.c_str());
  std::remove(err_path.c_str());
  return result;
}

CommandResult Gonio(const std::vector<std::string>& args, const std::string& cwd,
                    double timeout_seconds) {
  std::vector<std::string> argv = {BinaryPath("gonio")};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunCommand(argv, cwd, timeout_seconds);
}

BackgroundProcess::BackgroundProcess(const std::vector<std::string>& argv, const std::string& cwd,
                                     const std::string& log_prefix)
    : out_path_(log_prefix + ".out"), err_path_(log_prefix + ".err") {
  pid_ = Spawn(argv, cwd, out_path_, err_path_);
}

BackgroundProcess::~BackgroundProcess() { Kill(); }

bool BackgroundProcess::running() {
  if (pid_ < 0) return false;
  int status = 0;
  if (::waitpid(pid_, &status, WNOHANG) == pid_) {
    ::kill(-pid_, SIGKILL);
    pid_ = -1;
    return false;
  }
  return true;
}

void BackgroundProcess::Kill() {
  if (pid_ < 0) return;
  ::kill(-pid_, SIGTERM);
  int status = 0;
  const auto deadline =
      std::chrono::steady_clock::now() + test_common::Scaled(std::chrono::seconds(5));
  while (::waitpid(pid_, &status, WNOHANG) != pid_) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(-pid_, SIGKILL);
      ::waitpid(pid_, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(-pid_, SIGKILL);  // stragglers in the group
  pid_ = -1;
}

std::string BackgroundProcess::Stdout() const { return ReadFile(out_path_); }
std::string BackgroundProcess::Stderr() const { return ReadFile(err_path_); }

std::string BackgroundProcess::WaitForStdoutLine(const std::string& prefix,
                                                 double timeout_seconds) {
  const auto deadline =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(int64_t(test_common::Scaled(timeout_seconds) * 1000));
  for (;;) {
    std::istringstream lines(Stdout());
    std::string line;
    while (std::getline(lines, line)) {
      if (line.rfind(prefix, 0) == 0 && !lines.eof()) return line.substr(prefix.size());
    }
    if (!running() || std::chrono::steady_clock::now() > deadline) {
      throw std::runtime_error("no line starting with '" + prefix + "'; stdout:\n" + Stdout() +
                               "\nstderr:\n" + Stderr());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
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

// ---------------------------------------------------------------------------------------------
// JSON

const Json& Json::operator[](const std::string& key) const {
  if (type != kObject) throw std::runtime_error("not a JSON object (looking for " + key + ")");
  auto it = object.find(key);
  if (it == object.end()) throw std::runtime_error("JSON object has no key " + key);
  return it->second;
}

std::vector<double> Json::Numbers() const {
  if (type != kArray) throw std::runtime_error("not a JSON array");
  std::vector<double> out;
  for (const Json& v : array) {
    if (v.type != kNumber) throw std::runtime_error("JSON array holds a non-number");
    out.push_back(v.number);
  }
  return out;
}

namespace {

class Parser {
 public:
  explicit Parser(const std::string& text) : s_(text) {}
  Json ParseDocument() {
    Json v = Value();
    Space();
    if (i_ != s_.size()) Fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void Fail(const std::string& what) {
    throw std::runtime_error("JSON: " + what + " at offset " + std::to_string(i_) + " in: " + s_);
  }
  void Space() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool Consume(const char* word) {
    const size_t n = std::strlen(word);
    if (s_.compare(i_, n, word) != 0) return false;
    i_ += n;
    return true;
  }
  Json Value() {
    Space();
    if (i_ >= s_.size()) Fail("unexpected end");
    Json v;
    const char c = s_[i_];
    if (c == '{') {
      v.type = Json::kObject;
      ++i_;
      Space();
      if (i_ < s_.size() && s_[i_] == '}') {
        ++i_;
        return v;
      }
      for (;;) {
        Space();
        if (i_ >= s_.size() || s_[i_] != '"') Fail("expected a key");
        std::string key = String();
        Space();
        if (i_ >= s_.size() || s_[i_] != ':') Fail("expected ':'");
        ++i_;
        v.object[key] = Value();
        Space();
        if (i_ < s_.size() && s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (i_ < s_.size() && s_[i_] == '}') {
          ++i_;
          return v;
        }
        Fail("expected ',' or '}'");
      }
    }
    if (c == '[') {
      v.type = Json::kArray;
      ++i_;
      Space();
      if (i_ < s_.size() && s_[i_] == ']') {
        ++i_;
        return v;
      }
      for (;;) {
        v.array.push_back(Value());
        Space();
        if (i_ < s_.size() && s_[i_] == ',') {
          ++i_;
          continue;
        }
        if (i_ < s_.size() && s_[i_] == ']') {
          ++i_;
          return v;
        }
        Fail("expected ',' or ']'");
      }
    }
    if (c == '"') {
      v.type = Json::kString;
      v.string = String();
      return v;
    }
    if (Consume("true")) {
      v.type = Json::kBool;
      v.boolean = true;
      return v;
    }
    if (Consume("false")) {
      v.type = Json::kBool;
      return v;
    }
    if (Consume("null")) return v;
    // A number: strtod reads exactly what %.17g wrote, so values round-trip bit for bit.
    const char* begin = s_.c_str() + i_;
    char* end = nullptr;
    v.number = std::strtod(begin, &end);
    if (end == begin) Fail("unexpected character");
    v.type = Json::kNumber;
    i_ += static_cast<size_t>(end - begin);
    return v;
  }
  std::string String() {
    ++i_;  // opening quote
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (c != '\\') {
        out += c;
        continue;
      }
      if (i_ >= s_.size()) Fail("bad escape");
      c = s_[i_++];
      switch (c) {
        case 'n':
          out += '\n';
          break;
        case 't':
          out += '\t';
          break;
        case 'r':
          out += '\r';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'u': {
          if (i_ + 4 > s_.size()) Fail("bad \\u escape");
          const unsigned code = std::stoul(s_.substr(i_, 4), nullptr, 16);
          i_ += 4;
          if (code < 0x80) {
            out += static_cast<char>(code);
          } else if (code < 0x800) {
            out += static_cast<char>(0xC0 | (code >> 6));
            out += static_cast<char>(0x80 | (code & 0x3F));
          } else {
            out += static_cast<char>(0xE0 | (code >> 12));
            out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
            out += static_cast<char>(0x80 | (code & 0x3F));
          }
          break;
        }
        default:
          out += c;  // \" \\ \/
      }
    }
    if (i_ >= s_.size()) Fail("unterminated string");
    ++i_;
    return out;
  }

  const std::string& s_;
  size_t i_ = 0;
};

}  // namespace

Json ParseJson(const std::string& text) { return Parser(text).ParseDocument(); }

}  // namespace gonio::testing
