#include "progress.h"

#include <unistd.h>

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace gonio::client::internal {
namespace {

std::string Duration(double seconds) {
  const int64_t s = static_cast<int64_t>(std::llround(seconds));
  if (s >= 3600) return absl::StrFormat("%d:%02d:%02d", s / 3600, (s / 60) % 60, s % 60);
  return absl::StrFormat("%d:%02d", s / 60, s % 60);
}

}  // namespace

std::string ProgressLine(const proto::JobStatus& status, double elapsed_seconds, int width) {
  const uint32_t total = status.tasks_total(), done = std::min(status.tasks_done(), total);
  const double fraction = total ? double(done) / total : 0.0;
  const int filled = static_cast<int>(fraction * width);
  std::string bar = "[" + std::string(filled, '#') + std::string(width - filled, '.') + "]";
  std::string eta;
  if (status.state() == proto::SUCCEEDED) {
    // The job's own time, from its submission to its last change, when the coordinator gives
    // them: a watch started late (or restarted) has seen only part of the run.
    const bool stamped =
        status.created_unix_ms() > 0 && status.updated_unix_ms() >= status.created_unix_ms();
    const double job_seconds =
        stamped ? 1e-3 * double(status.updated_unix_ms() - status.created_unix_ms())
                : elapsed_seconds;
    eta = absl::StrCat("done in ", Duration(job_seconds));
  } else if (status.eta_seconds() >= 0 && status.state() == proto::RUNNING) {
    eta = absl::StrCat("ETA ", Duration(status.eta_seconds()));
  } else if (done > 0 && done < total) {
    eta = absl::StrCat("ETA ", Duration(elapsed_seconds * (total - done) / done));
  } else {
    eta = "ETA ?";
  }
  return absl::StrFormat("%s %s %3d/%d tasks %3.0f%%  %s", proto::JobState_Name(status.state()),
                         bar, done, total, 100.0 * fraction, eta);
}

ProgressBar::ProgressBar(std::FILE* out)
    : out_(out), tty_(::isatty(::fileno(out)) == 1), start_(std::chrono::steady_clock::now()) {}

void ProgressBar::Update(const proto::JobStatus& status) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const std::string line = ProgressLine(status, elapsed);
  if (tty_) {
    std::fprintf(out_, "\r%s\x1b[K", line.c_str());
  } else {
    // Without a terminal, only a change of state or of tasks done is worth a line.
    const std::string key = absl::StrCat(status.state(), "/", status.tasks_done());
    if (key == last_key_) return;
    last_key_ = key;
    std::fprintf(out_, "%s\n", line.c_str());
  }
  drawn_ = true;
  std::fflush(out_);
}

void ProgressBar::Finish() {
  if (tty_ && drawn_) std::fputc('\n', out_);
  drawn_ = false;
  std::fflush(out_);
}

}  // namespace gonio::client::internal
