#include "metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "google/protobuf/descriptor.h"

namespace gonio::server {
namespace {

// Prometheus' float syntax: Go's ParseFloat reads %.17g, and +Inf, -Inf and NaN by name.
std::string Number(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  // The shortest of %.15g and %.17g that reads back as the same double ("0.005", not
  // "0.0050000000000000001").
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void Header(const std::string& name, const std::string& help, const char* type, std::string* out) {
  absl::StrAppend(out, "# HELP ", name, " ", help, "\n# TYPE ", name, " ", type, "\n");
}

std::string Escape(const std::string& v) {
  std::string out;
  out.reserve(v.size());
  for (char c : v) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

// Seconds: from a millisecond lease to a ten-minute merge.
const std::vector<double> kSecondsBounds = {0.001, 0.005, 0.01, 0.05, 0.1, 0.5, 1,
                                            2.5,   5,     10,   30,   60,  300, 600};

}  // namespace

std::string SeriesName(const std::string& name, const std::vector<std::string>& label_names,
                       const std::vector<std::string>& label_values) {
  if (label_names.empty()) return name;
  std::string out = name + "{";
  for (size_t i = 0; i < label_names.size(); ++i) {
    if (i > 0) out += ",";
    absl::StrAppend(&out, label_names[i], "=\"",
                    Escape(i < label_values.size() ? label_values[i] : ""), "\"");
  }
  return out + "}";
}

CounterFamily::CounterFamily(std::string name, std::string help,
                             std::vector<std::string> label_names)
    : name_(std::move(name)), help_(std::move(help)), label_names_(std::move(label_names)) {}

void CounterFamily::Inc(const std::vector<std::string>& label_values, double delta) {
  if (!(delta >= 0) || std::isinf(delta)) return;  // a counter never goes down
  std::lock_guard lock(mu_);
  values_[label_values] += delta;
}

double CounterFamily::Value(const std::vector<std::string>& label_values) const {
  std::lock_guard lock(mu_);
  auto it = values_.find(label_values);
  return it == values_.end() ? 0.0 : it->second;
}

void CounterFamily::Render(std::string* out) const {
  Header(name_, help_, "counter", out);
  std::lock_guard lock(mu_);
  // A family without labels shows 0 before its first increment, so it can be graphed at once.
  if (values_.empty() && label_names_.empty()) absl::StrAppend(out, name_, " 0\n");
  for (const auto& [labels, v] : values_) {
    absl::StrAppend(out, SeriesName(name_, label_names_, labels), " ", Number(v), "\n");
  }
}

HistogramFamily::HistogramFamily(std::string name, std::string help,
                                 std::vector<std::string> label_names, std::vector<double> bounds)
    : name_(std::move(name)),
      help_(std::move(help)),
      label_names_(std::move(label_names)),
      bounds_(std::move(bounds)) {}

void HistogramFamily::Observe(const std::vector<std::string>& label_values, double value) {
  if (std::isnan(value)) return;
  std::lock_guard lock(mu_);
  Series& s = series_[label_values];
  if (s.buckets.empty()) s.buckets.assign(bounds_.size(), 0);
  for (size_t i = 0; i < bounds_.size(); ++i) {
    if (value <= bounds_[i]) {
      ++s.buckets[i];
      break;
    }
  }
  ++s.count;
  s.sum += value;
}

void HistogramFamily::Render(std::string* out) const {
  Header(name_, help_, "histogram", out);
  std::lock_guard lock(mu_);
  std::vector<std::string> names = label_names_;
  names.push_back("le");
  for (const auto& [labels, s] : series_) {
    std::vector<std::string> values = labels;
    values.resize(label_names_.size());
    values.push_back("");
    uint64_t cumulative = 0;
    for (size_t i = 0; i < bounds_.size(); ++i) {
      cumulative += s.buckets[i];
      values.back() = Number(bounds_[i]);
      absl::StrAppend(out, SeriesName(name_ + "_bucket", names, values), " ", cumulative, "\n");
    }
    values.back() = "+Inf";
    absl::StrAppend(out, SeriesName(name_ + "_bucket", names, values), " ", s.count, "\n");
    absl::StrAppend(out, SeriesName(name_ + "_sum", label_names_, labels), " ", Number(s.sum),
                    "\n");
    absl::StrAppend(out, SeriesName(name_ + "_count", label_names_, labels), " ", s.count, "\n");
  }
}

void RenderGauge(const std::string& name, const std::string& help, const std::string& label_name,
                 const std::vector<std::pair<std::string, double>>& values, std::string* out) {
  Header(name, help, "gauge", out);
  for (const auto& [label, v] : values) {
    const std::string series = label_name.empty() ? name : SeriesName(name, {label_name}, {label});
    absl::StrAppend(out, series, " ", Number(v), "\n");
  }
}

Metrics::Metrics()
    : jobs_submitted_("gonio_jobs_submitted_total", "Jobs accepted by Submit.", {}),
      leases_("gonio_leases_total", "Tasks leased to workers (each lease is an attempt).", {}),
      lease_expiries_("gonio_lease_expiries_total",
                      "Leases that ran out without a heartbeat (the task was re-queued).", {}),
      attempts_("gonio_attempts_total",
                "Task attempts ended, by outcome (succeeded, failed, expired, refused, cancelled, "
                "released).",
                {"outcome"}),
      task_seconds_("gonio_task_seconds",
                    "Seconds from a task's lease to its accepted result, per succeeded attempt.",
                    {}, kSecondsBounds),
      merge_seconds_("gonio_merge_seconds",
                     "Seconds to merge a finished job's results and write its BRDF database.",
                     {"result"}, kSecondsBounds),
      rpc_seconds_("gonio_rpc_seconds",
                   "gRPC calls handled, by method and status code, and their seconds (the _count "
                   "is the number of calls).",
                   {"method", "code"}, kSecondsBounds) {}

void Metrics::AttemptEnded(const std::string& outcome, double seconds) {
  attempts_.Inc({outcome});
  if (outcome == "succeeded") task_seconds_.Observe({}, std::max(0.0, seconds));
}

void Metrics::RpcDone(const std::string& method, const std::string& code, double seconds) {
  rpc_seconds_.Observe({MethodLabel(method), code}, seconds);
}

std::string Metrics::MethodLabel(const std::string& path) {
  // Issue 27: a label per path a caller made up grew the page to 94 MB after 20,000 calls to
  // unknown methods. Only methods this server has get their own series; the rest share one.
  static constexpr const char* kOthers[] = {
      "/grpc.health.v1.Health/Check", "/grpc.health.v1.Health/Watch",
      "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo"};
  for (const char* known : kOthers) {
    if (path == known) return path.substr(1);
  }
  const size_t slash = path.rfind('/');
  if (!absl::StartsWith(path, "/gonio.proto.") || slash == std::string::npos || slash == 0) {
    return "other";
  }
  const std::string full =
      absl::StrCat(path.substr(1, slash - 1), ".", path.substr(slash + 1));  // pkg.Service.Method
  if (google::protobuf::DescriptorPool::generated_pool()->FindMethodByName(full) == nullptr) {
    return "other";
  }
  return path.substr(13);
}

std::string Metrics::Render(const StoreGauges& g) const {
  std::string out;
  std::vector<std::pair<std::string, double>> jobs;
  for (const char* state : {"QUEUED", "RUNNING", "SUCCEEDED", "FAILED", "CANCELLED"}) {
    auto it = g.jobs_by_state.find(state);
    jobs.emplace_back(state, it == g.jobs_by_state.end() ? 0.0 : double(it->second));
  }
  RenderGauge("gonio_jobs", "Jobs in the store, by state.", "state", jobs, &out);
  RenderGauge("gonio_queued_tasks",
              "Tasks of queued and running jobs waiting for a lease (the queue depth).", "",
              {{"", double(g.queued_tasks)}}, &out);
  RenderGauge("gonio_leased_tasks", "Tasks leased to workers now (live leases).", "",
              {{"", double(g.leased_tasks)}}, &out);
  jobs_submitted_.Render(&out);
  leases_.Render(&out);
  lease_expiries_.Render(&out);
  attempts_.Render(&out);
  task_seconds_.Render(&out);
  merge_seconds_.Render(&out);
  rpc_seconds_.Render(&out);
  return out;
}

}  // namespace gonio::server
