// The coordinator's Prometheus metrics (issue 13), rendered in the text exposition format 0.0.4
// (https://prometheus.io/docs/instrumenting/exposition_formats/). Private to gonio_server.
//
// Written by hand: prometheus-cpp, the library to reach for, is not packaged in Debian 12, and the
// text format of a few counters, gauges and histograms is small and fixed. Every value here lives
// in memory, so counters start at 0 with the process (Prometheus' rate() handles the reset);
// counters only ever grow (a negative increment is ignored) and every call is thread-safe.
//
// What is exported (no job ids or names in labels: the set of series stays small and the page
// tells nothing about anyone's data):
//   gonio_jobs{state}                      gauge: jobs in each state (from the store at scrape)
//   gonio_queued_tasks                     gauge: tasks waiting for a lease (the queue depth)
//   gonio_leased_tasks                     gauge: live leases
//   gonio_jobs_submitted_total             counter
//   gonio_leases_total                     counter: tasks handed to workers
//   gonio_lease_expiries_total             counter
//   gonio_attempts_total{outcome}          counter: ended attempts (succeeded, failed, expired,
//                                          refused, cancelled, released; see service.proto)
//   gonio_task_seconds                     histogram: lease to accepted result, per task
//   gonio_merge_seconds{result}            histogram: a finished job's merge and write (ok, error)
//   gonio_rpc_seconds{method,code}         histogram: every gRPC call the server handled (its
//                                          _count is the number of calls), e.g.
//                                          method="JobService/Submit", code="OK"
#ifndef GONIO_SERVER_METRICS_H_
#define GONIO_SERVER_METRICS_H_

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace gonio::server {

// One counter family: a value per combination of label values.
class CounterFamily {
 public:
  CounterFamily(std::string name, std::string help, std::vector<std::string> label_names);
  // Adds `delta` (>= 0; anything else is ignored) to the series of `label_values`.
  void Inc(const std::vector<std::string>& label_values, double delta = 1.0);
  double Value(const std::vector<std::string>& label_values) const;
  void Render(std::string* out) const;

 private:
  const std::string name_, help_;
  const std::vector<std::string> label_names_;
  mutable std::mutex mu_;
  std::map<std::vector<std::string>, double> values_;  // guarded by mu_
};

// One histogram family with fixed upper bounds (seconds), cumulative as Prometheus wants them.
class HistogramFamily {
 public:
  HistogramFamily(std::string name, std::string help, std::vector<std::string> label_names,
                  std::vector<double> bounds);
  void Observe(const std::vector<std::string>& label_values, double value);
  void Render(std::string* out) const;

 private:
  struct Series {
    std::vector<uint64_t> buckets;  // per bound, not yet cumulative
    uint64_t count = 0;
    double sum = 0;
  };
  const std::string name_, help_;
  const std::vector<std::string> label_names_;
  const std::vector<double> bounds_;
  mutable std::mutex mu_;
  std::map<std::vector<std::string>, Series> series_;  // guarded by mu_
};

// A gauge family whose values are read at scrape time.
void RenderGauge(const std::string& name, const std::string& help, const std::string& label_name,
                 const std::vector<std::pair<std::string, double>>& values, std::string* out);

// `name{a="x",b="y"}`, label values escaped as the format requires (\\, \", \n).
std::string SeriesName(const std::string& name, const std::vector<std::string>& label_names,
                       const std::vector<std::string>& label_values);

// What the store knows at scrape time.
struct StoreGauges {
  std::map<std::string, int64_t> jobs_by_state;  // QUEUED, RUNNING, SUCCEEDED, FAILED, CANCELLED
  int64_t queued_tasks = 0;
  int64_t leased_tasks = 0;
};

// The coordinator's metrics (see the file comment).
class Metrics {
 public:
  Metrics();

  void JobSubmitted() { jobs_submitted_.Inc({}); }
  void TaskLeased() { leases_.Inc({}); }
  void LeaseExpired() { lease_expiries_.Inc({}); }
  // An attempt ended with `outcome` ("succeeded", ...) after `seconds` of lease; a succeeded one
  // also goes into gonio_task_seconds.
  void AttemptEnded(const std::string& outcome, double seconds);
  void MergeDone(double seconds, bool ok) {
    merge_seconds_.Observe({ok ? "ok" : "error"}, seconds);
  }
  // `method` as gRPC names it ("/gonio.proto.JobService/Submit"), `code` a grpc::StatusCode name.
  void RpcDone(const std::string& method, const std::string& code, double seconds);
  // The `method` label of a path: "JobService/Submit" for gonio's services, the path without its
  // slash for health and reflection, and "other" for every path this server does not serve, so
  // callers cannot add series (issue 27).
  static std::string MethodLabel(const std::string& path);

  double Attempts(const std::string& outcome) const { return attempts_.Value({outcome}); }

  // The whole page: the store's gauges, then every family.
  std::string Render(const StoreGauges& gauges) const;

 private:
  CounterFamily jobs_submitted_, leases_, lease_expiries_, attempts_;
  HistogramFamily task_seconds_, merge_seconds_, rpc_seconds_;
};

}  // namespace gonio::server

#endif  // GONIO_SERVER_METRICS_H_
