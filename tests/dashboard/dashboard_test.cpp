// The coordinator's web dashboard (issue 15), end to end: a gonio-coordinator process with tokens
// and --http-listen on 127.0.0.1, a worker, and Debian's chromium driven headless by
// puppeteer-core (tests/dashboard/e2e.js). Also the JSON API's bad-input answers against the gRPC
// services' own, and 50 pollers' worth of plain HTTP clients during a job.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gonio/service.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "httplib.h"
#include "nlohmann/json.hpp"
#include "process.h"
#include "time_scale.h"

namespace gonio {
namespace {

using json = nlohmann::json;
using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::RunCommand;
using test_common::TempDir;
using ::testing::HasSubstr;

constexpr char kAlice[] = "alice-token-0123456789abcdef";
constexpr char kBob[] = "bob-token-0123456789abcdef";
constexpr char kRoot[] = "root-token-0123456789abcdef";
constexpr char kWorker[] = "worker-token-0123456789abcdef";

// The material and plan of the job the browser watches: a glossy lobe, a few seconds of work.
const std::vector<std::string> kPlan = {"--theta", "0,30,60", "--rays", "20000"};
constexpr char kMaterial[] = "paint-rough-3";

class DashboardTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<TempDir>("gonio-dashboard");
    test_common::WriteFile(dir_->File("tokens"), TokensFile());
    ::chmod(dir_->File("tokens").c_str(), 0600);
    test_common::WriteFile(dir_->File("worker.token"), std::string(kWorker) + "\n");
    coordinator_ = std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-coordinator"), "--listen", "127.0.0.1:0",
                                 "--http-listen", "127.0.0.1:0", "--data-dir", dir_->File("data"),
                                 "--tokens", dir_->File("tokens"), "--max-batch", "4096",
                                 "--http-max-grid", "4096", "--lease-seconds", "20"},
        dir_->File("coordinator"));
    address_ = coordinator_->WaitForStdoutLine("listening on ", 60);
    const std::string web = coordinator_->WaitForStdoutLine("dashboard on ", 60);
    web_port_ = std::stoi(web.substr(web.rfind(':') + 1));
    url_ = "http://127.0.0.1:" + std::to_string(web_port_) + "/";
    shots_ = std::string(GONIO_DASHBOARD_SHOTS_DIR);
    std::filesystem::create_directories(shots_);
  }

  static std::string TokensFile() {
    return std::string("# token role name\n") + kAlice + " client alice\n" + kBob +
           " client bob\n" + kRoot + " admin root\n" + kWorker + " worker w1\n";
  }

  std::string Log() const { return "\ncoordinator stderr:\n" + coordinator_->Stderr(); }

  void StartWorker() {
    worker_ = std::make_unique<BackgroundProcess>(
        std::vector<std::string>{BinaryPath("gonio-worker"), "--coordinator", address_, "--threads",
                                 "1", "--name", "w1", "--token-file", dir_->File("worker.token")},
        dir_->File("worker"));
  }

  CommandResult Gonio(std::vector<std::string> args, const char* token = kAlice) {
    args.insert(args.begin(), BinaryPath("gonio"));
    args.push_back("--coordinator");
    args.push_back(address_);
    return RunCommand(args, 300, {"GONIO_TOKEN=" + std::string(token)});
  }

  std::string Submit() {
    std::vector<std::string> args = {"submit", kMaterial, "--json"};
    args.insert(args.end(), kPlan.begin(), kPlan.end());
    const CommandResult r = Gonio(args);
    EXPECT_EQ(r.exit_code, 0) << r.Describe() << Log();
    return json::parse(r.out).at("job_id").get<std::string>();
  }

  httplib::Result Get(const std::string& path, const char* token = kAlice) {
    httplib::Client c("127.0.0.1", web_port_);
    c.set_read_timeout(120);
    httplib::Headers h;
    if (token != nullptr) h.emplace("Authorization", std::string("Bearer ") + token);
    return c.Get(path.c_str(), h);
  }

  httplib::Result Post(const std::string& path, const std::string& body,
                       const char* token = kAlice) {
    httplib::Client c("127.0.0.1", web_port_);
    c.set_read_timeout(120);
    httplib::Headers h;
    if (token != nullptr) h.emplace("Authorization", std::string("Bearer ") + token);
    return c.Post(path.c_str(), h, body, "application/json");
  }

  // The gRPC answer to compare with: a stub on the coordinator's port with `token`.
  template <typename Call>
  grpc::Status Grpc(const char* token, Call call) {
    auto channel = grpc::CreateChannel(address_, grpc::experimental::LocalCredentials(LOCAL_TCP));
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    ctx.AddMetadata("authorization", std::string("Bearer ") + token);
    return call(channel, ctx);
  }

  std::vector<std::string> NodeArgv(const std::vector<std::string>& args) {
    std::vector<std::string> argv = {test_common::FindProgram("node"),
                                     std::string(GONIO_DASHBOARD_E2E)};
    argv.insert(argv.end(), args.begin(), args.end());
    return argv;
  }
  std::vector<std::string> NodeEnv() {
    return {"NODE_PATH=" + std::string(GONIO_DASHBOARD_NODE_MODULES), "HOME=" + dir_->path()};
  }
  static json ResultOf(const std::string& out) {
    const size_t at = out.find("RESULT ");
    if (at == std::string::npos) return json();
    return json::parse(out.substr(at + 7, out.find('\n', at) - at - 7));
  }

  // node e2e.js MODE ARGS...: the RESULT line's JSON.
  json Browser(const std::vector<std::string>& args) {
    const std::vector<std::string> argv = NodeArgv(args);
    const CommandResult r = RunCommand(argv, 900, NodeEnv());
    const json j = ResultOf(r.out);
    if (r.exit_code != 0 || !j.is_object()) {
      ADD_FAILURE() << "e2e.js failed: " << r.Describe() << Log();
    }
    return j;
  }

  std::unique_ptr<TempDir> dir_;
  std::unique_ptr<BackgroundProcess> coordinator_, worker_;
  std::string address_, url_, shots_;
  int web_port_ = 0;
};

// Polls like a browser tab: the job list and one job's detail, one after the other.
struct Pollers {
  std::atomic<bool> stop{false};
  std::atomic<int> errors{0};
  std::mutex mu;
  std::vector<double> ms;
  std::vector<std::string> first_errors;
  std::vector<std::thread> threads;

  void Start(int n, int port, const std::string& job) {
    for (int i = 0; i < n; ++i) {
      threads.emplace_back([this, port, job] {
        httplib::Client c("127.0.0.1", port);
        c.set_keep_alive(true);
        c.set_read_timeout(120);
        c.set_connection_timeout(60);
        const httplib::Headers h = {{"Authorization", std::string("Bearer ") + kAlice}};
        int rounds = 0;
        while (!stop.load() || rounds < 2) {
          for (const std::string& path : {std::string("/api/jobs"), "/api/jobs/" + job}) {
            const auto t0 = std::chrono::steady_clock::now();
            httplib::Result r = c.Get(path.c_str(), h);
            const double dt =
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count();
            std::lock_guard lock(mu);
            ms.push_back(dt);
            if (!r || r->status != 200) {
              ++errors;
              if (first_errors.size() < 5) {
                first_errors.push_back(r ? std::to_string(r->status) + " " + r->body
                                         : "transport error " + httplib::to_string(r.error()));
              }
            }
          }
          ++rounds;
          std::this_thread::sleep_for(std::chrono::milliseconds(500));
        }
      });
    }
  }
  void Stop() {
    stop = true;
    for (std::thread& t : threads) t.join();
  }
  double Percentile(double p) {
    std::vector<double> v = ms;
    std::sort(v.begin(), v.end());
    if (v.empty()) return 0;
    return v[std::min(v.size() - 1, size_t(std::ceil(p * double(v.size()))) - 1)];
  }
};

TEST_F(DashboardTest, BrowserWatchesAJobToTheEndAndShowsItsLobeWithGonioEvalValues) {
  const std::string job = Submit();  // QUEUED until the browser watches
  ASSERT_FALSE(job.empty());
  Pollers pollers;
  pollers.Start(50, web_port_, job);
  const std::string go = dir_->File("go");
  BackgroundProcess browser(NodeArgv({"watch", url_, kAlice, job, shots_, go}), dir_->File("node"),
                            NodeEnv());
  std::string before;
  try {
    before = browser.WaitForStdoutLine("WATCHING ", 600);
  } catch (const std::exception& e) {
    pollers.Stop();
    FAIL() << e.what() << Log();
  }
  StartWorker();
  // The viewer is timed on an idle coordinator: the load stops once the job has finished.
  try {
    browser.WaitForStdoutLine("FINISHED", 900);
  } catch (const std::exception& e) {
    ADD_FAILURE() << e.what();
  }
  pollers.Stop();
  test_common::WriteFile(go, "go\n");
  const std::optional<int> exit = browser.WaitExit(900);
  const json r = ResultOf(browser.Stdout());
  ASSERT_TRUE(exit.has_value() && *exit == 0 && r.is_object())
      << "e2e.js: " << browser.Stdout() << browser.Stderr() << Log();
  EXPECT_EQ(before, "0") << "the bar before the worker started";
  std::printf("dashboard load: 50 pollers, %zu requests, %d errors, p50 %.1f ms, p99 %.1f ms\n",
              pollers.ms.size(), pollers.errors.load(), pollers.Percentile(0.5),
              pollers.Percentile(0.99));
  EXPECT_EQ(pollers.errors.load(), 0) << ::testing::PrintToString(pollers.first_errors);
  EXPECT_GT(pollers.ms.size(), 100u);
  std::printf("browser: %s\n", r.dump().c_str());

  // The bar was seen below 100 and reached it without a reload (e2e.js checks the document).
  ASSERT_FALSE(r["seen"].empty());
  EXPECT_LT(r["seen"].front().get<int>(), 100);
  EXPECT_EQ(r["seen"].back().get<int>(), 100);
  EXPECT_TRUE(r["errors"].empty()) << r["errors"].dump();
  // The lobe canvas is drawn: a good share of its screenshot is not the background, in colour.
  const double total = r["pixels"]["total"].get<double>();
  EXPECT_GT(r["pixels"]["drawn"].get<double>(), 0.02 * total) << r["pixels"].dump();
  EXPECT_GT(r["pixels"]["coloured"].get<double>(), 0.01 * total) << r["pixels"].dump();
  EXPECT_EQ(r["wavelength_after_key"].get<std::string>(), "390 nm");
  // Ready (the lobe drawn) within 3 s of the viewer's start on the idle job (issue 30: 17-27 s,
  // most of it cpp-httplib compressing the 1 MB grid and three.js with Brotli at quality 11).
  // (A sanitizer build may take GONIO_TEST_TIME_SCALE times longer.)
  EXPECT_LE(r["timings"]["ready_ms"].get<double>(), 1000 * test_common::Scaled(3.0))
      << r["timings"].dump();
  // Lit shading: the lobe alone in one plain grey shows more than 100 distinct grey levels lit,
  // and fewer flat. A flat lobe has one level plus its antialiased rim (39 levels of 8 pixels or
  // more, measured); the lit one spans its curvature (208). 100 sits a factor 2 from each.
  EXPECT_GT(r["shading"]["lit"]["levels"].get<int>(), 100) << r["shading"].dump();
  EXPECT_LT(r["shading"]["flat"]["levels"].get<int>(), 100) << r["shading"].dump();
  EXPECT_GT(r["shading"]["lit"]["pixels"].get<int>(), 5000) << r["shading"].dump();
  // The job page's task table lists each task's attempts from the attempt log.
  EXPECT_THAT(r["attempts"].get<std::string>(), testing::HasSubstr("#1 ")) << r["attempts"];
  EXPECT_THAT(r["attempts"].get<std::string>(), testing::HasSubstr("succeeded")) << r["attempts"];
  EXPECT_LE(r["narrow"]["scroll"].get<int>(), r["narrow"]["width"].get<int>() + 1)
      << "the page scrolls sideways at 420 px";

  // The value under the cursor at the lobe's brightest visible point is `gonio eval`'s there:
  // remote (the same BrdfService.Evaluate) exactly, and the downloaded database's to rounding.
  // Hovering lands on it (the view ray meets no other part of the lobe first), and it is a real
  // part of the lobe: paint-rough-3's peak lies at grazing forward scatter, edge-on to the camera
  // and often hidden behind the lobe's body, whose brightest visible point is still within a
  // factor two of it.
  const json& probe = r["probe"];
  const double theta = probe["theta"], phi = probe["phi"];
  EXPECT_NEAR(theta, r["peak"]["theta"].get<double>(), 5.0) << probe.dump();
  EXPECT_GT(r["peak"]["value"].get<double>(), 0.5 * r["top"]["value"].get<double>())
      << r["peak"].dump() << " against the peak " << r["top"].dump();
  char in[64], out[64];
  std::snprintf(in, sizeof in, "%.17g,%.17g", probe["incident_theta"].get<double>(),
                probe["incident_phi"].get<double>());
  std::snprintf(out, sizeof out, "%.17g,%.17g", theta, phi);
  const CommandResult remote = Gonio({"eval", "--job", job, "--in", in, "--out", out, "--json"});
  ASSERT_EQ(remote.exit_code, 0) << remote.Describe();
  const std::vector<double> shown = probe["value"].get<std::vector<double>>();
  const std::vector<double> want = json::parse(remote.out)["value"].get<std::vector<double>>();
  ASSERT_EQ(shown.size(), want.size());
  EXPECT_EQ(shown, want) << "dashboard " << probe.dump() << "\ngonio eval " << remote.out;
  double peak = 0;
  for (double v : shown) peak = std::max(peak, v);
  EXPECT_GT(peak, 0) << "the probe at the lobe's peak shows no light";

  ASSERT_EQ(Gonio({"download", job, "-o", dir_->File("job.db")}).exit_code, 0);
  const CommandResult local = RunCommand(
      {BinaryPath("gonio"), "eval", dir_->File("job.db"), "--in", in, "--out", out, "--json"});
  ASSERT_EQ(local.exit_code, 0) << local.Describe();
  const std::vector<double> db = json::parse(local.out)["value"].get<std::vector<double>>();
  ASSERT_EQ(db.size(), shown.size());
  for (size_t b = 0; b < db.size(); ++b) {
    EXPECT_NEAR(shown[b], db[b], 1e-9 * std::max(1.0, std::abs(db[b]))) << "bin " << b;
  }

  // A browser's Accept-Encoding gets gzip, not Brotli (cpp-httplib's took 6 s for this grid), and
  // the same bytes once decompressed.
  httplib::Client c("127.0.0.1", web_port_);
  c.set_read_timeout(120);
  const httplib::Headers plain = {{"Authorization", std::string("Bearer ") + kAlice},
                                  {"Accept-Encoding", "identity"}};
  const httplib::Headers browser_like = {{"Authorization", std::string("Bearer ") + kAlice},
                                         {"Accept-Encoding", "gzip, deflate, br"}};
  for (const std::string& path :
       {"/api/jobs/" + job + "/grid?theta_i=30&phi_i=0&n_theta=30&n_phi=72",
        std::string("/static/three.min.js")}) {
    httplib::Result a = c.Get(path.c_str(), plain);
    c.set_decompress(false);
    httplib::Result z = c.Get(path.c_str(), browser_like);
    c.set_decompress(true);
    httplib::Result b = c.Get(path.c_str(), browser_like);
    ASSERT_TRUE(a && z && b && a->status == 200 && z->status == 200 && b->status == 200) << path;
    EXPECT_EQ(z->get_header_value("Content-Encoding"), "gzip") << path;
    EXPECT_LT(z->body.size(), a->body.size() / 2) << path;
    EXPECT_EQ(b->body, a->body) << path;
  }
}

// A `gonio sweep` on the coordinator (issue 29): its variants are jobs of one sweep, which the
// job list shows as one line with one bar over all their tasks, moving to 100% and SUCCEEDED
// while the page stays; each job's row names the sweep; the sweep downloads every database.
TEST_F(DashboardTest, BrowserWatchesASweepsOneBarToTheEnd) {
  const std::string out = dir_->File("sweep");
  BackgroundProcess sweep({BinaryPath("gonio"), "sweep", "thin-film-310.5", "--set",
                           "layers[0].optical_thickness_nm=250,310.5,370", "--theta", "0,30,60",
                           "--rays", "2000", "--coordinator", address_, "-o", out, "--json"},
                          dir_->File("gonio-sweep"), {"GONIO_TOKEN=" + std::string(kAlice)});
  // Every variant is submitted before the worker starts, so the bar starts at 0.
  ASSERT_TRUE(test_common::WaitUntil(
      [&] {
        const std::string e = sweep.Stderr();
        size_t n = 0;
        for (size_t at = e.find(": submitted "); at != std::string::npos;
             at = e.find(": submitted ", at + 1)) {
          ++n;
        }
        return n == 3;
      },
      120))
      << sweep.Stderr() << Log();
  const std::string err = sweep.Stderr();
  const size_t at = err.find("sweep ") + 6;
  const std::string id = err.substr(at, err.find(':', at) - at);
  ASSERT_EQ(id.rfind("s-", 0), 0u) << err;
  BackgroundProcess browser(NodeArgv({"sweep", url_, kAlice, id, "3", shots_}),
                            dir_->File("node-sweep"), NodeEnv());
  std::string before;
  try {
    before = browser.WaitForStdoutLine("WATCHING ", 600);
  } catch (const std::exception& e) {
    FAIL() << e.what() << Log();
  }
  StartWorker();
  const std::optional<int> exit = browser.WaitExit(900);
  const json r = ResultOf(browser.Stdout());
  ASSERT_TRUE(exit.has_value() && *exit == 0 && r.is_object())
      << "e2e.js: " << browser.Stdout() << browser.Stderr() << Log();
  std::printf("browser: %s\n", r.dump().c_str());
  EXPECT_EQ(before, "0") << "the sweep's bar before the worker started";
  ASSERT_FALSE(r["seen"].empty());
  EXPECT_EQ(r["seen"].front().get<int>(), 0);
  EXPECT_EQ(r["seen"].back().get<int>(), 100);
  // Three jobs of three incident angles: 9 tasks under one bar; each job's row names the sweep.
  EXPECT_THAT(r["line"].get<std::string>(), HasSubstr("sweep " + id + ": 3 jobs"));
  EXPECT_THAT(r["label"].get<std::string>(), HasSubstr("(9/9)"));
  EXPECT_EQ(r["rows"].get<int>(), 3);
  EXPECT_TRUE(r["errors"].empty()) << r["errors"].dump();
  const std::optional<int> done = sweep.WaitExit(300);
  ASSERT_TRUE(done.has_value() && *done == 0) << sweep.Stderr() << Log();
  const json s = json::parse(sweep.Stdout());
  EXPECT_EQ(s.at("sweep_id").get<std::string>(), id);
  ASSERT_EQ(s.at("runs").size(), 3u);
  for (const json& run : s.at("runs")) {
    EXPECT_TRUE(std::filesystem::exists(run.at("database").get<std::string>())) << run.dump();
  }
}

TEST_F(DashboardTest, AClientCannotCancelAnotherClientsJobAnAdminCanAndNoTokenGetsTheLogin) {
  const std::string job = Submit();  // no worker: it stays QUEUED
  const json r = Browser({"roles", url_, kBob, kRoot, job, shots_});
  ASSERT_TRUE(r.is_object());
  std::printf("browser: %s\n", r.dump().c_str());
  EXPECT_TRUE(r["no_token_has_login_form"].get<bool>());
  EXPECT_FALSE(r["no_token_has_jobs"].get<bool>());
  EXPECT_EQ(r["no_token_api"]["status"].get<int>(), 401);
  EXPECT_EQ(r["no_token_api"]["body"]["code"].get<std::string>(), "UNAUTHENTICATED");
  EXPECT_FALSE(r["client_lists_job"].get<bool>());
  EXPECT_THAT(r["client_job_page"].get<std::string>(),
              HasSubstr("bob may not see job " + job + " of alice"));
  EXPECT_TRUE(r["client_cancel_disabled"].get<bool>());
  EXPECT_EQ(r["client_api_cancel"]["status"].get<int>(), 403);
  EXPECT_EQ(r["client_api_cancel"]["body"]["code"].get<std::string>(), "PERMISSION_DENIED");
  EXPECT_EQ(r["client_api_cancel"]["body"]["message"].get<std::string>(),
            "bob may not cancel job " + job + " of alice: a client may cancel only its own jobs");
  EXPECT_EQ(r.value("state_after_client", ""), "QUEUED");
  EXPECT_EQ(r.value("state_after_admin", ""), "CANCELLED");
  EXPECT_EQ(r.value("state_after_retry", ""), "QUEUED");
  const CommandResult status = Gonio({"status", job, "--json"});
  EXPECT_THAT(status.out, HasSubstr("QUEUED")) << status.Describe();
}

// The JSON error of an HTTP answer: {code, message}, and the HTTP status.
struct HttpError {
  int status = 0;
  std::string code, message;
};
HttpError ErrorOf(const httplib::Result& r) {
  HttpError e;
  if (!r) return e;
  e.status = r->status;
  const json j = json::parse(r->body, nullptr, false);
  if (j.is_object()) {
    e.code = j.value("code", "");
    e.message = j.value("message", "");
  }
  return e;
}
const char* GrpcCode(grpc::StatusCode c) {
  switch (c) {
    case grpc::StatusCode::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::StatusCode::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::StatusCode::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    case grpc::StatusCode::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    default:
      return "OTHER";
  }
}

TEST_F(DashboardTest, BadInputGetsJsonErrorsWithTheGrpcCodesAndMessagesAndServingGoesOn) {
  const std::string unknown = "j-000000000000";
  // Unknown job id: the API's answer is JobService.Detail's and BrdfService.Describe's.
  {
    const HttpError e = ErrorOf(Get("/api/jobs/" + unknown));
    proto::JobDetailRequest q;
    q.set_job_id(unknown);
    proto::JobDetail d;
    const grpc::Status g = Grpc(kAlice, [&](auto channel, grpc::ClientContext& ctx) {
      return proto::JobService::NewStub(channel)->Detail(&ctx, q, &d);
    });
    EXPECT_EQ(e.status, 404);
    EXPECT_EQ(e.code, GrpcCode(g.error_code()));
    EXPECT_EQ(e.code, "NOT_FOUND");
    EXPECT_EQ(e.message, g.error_message());
    EXPECT_THAT(e.message, HasSubstr(unknown));
  }
  for (const std::string& path :
       {"/api/jobs/" + unknown + "/describe", "/api/jobs/" + unknown + "/albedo?theta=0",
        "/api/jobs/" + unknown + "/grid?theta_i=0"}) {
    const HttpError e = ErrorOf(Get(path));
    proto::DescribeRequest q;
    q.set_job_id(unknown);
    proto::DescribeResponse d;
    const grpc::Status g = Grpc(kAlice, [&](auto channel, grpc::ClientContext& ctx) {
      return proto::BrdfService::NewStub(channel)->Describe(&ctx, q, &d);
    });
    EXPECT_EQ(e.status, 404) << path;
    EXPECT_EQ(e.code, "NOT_FOUND") << path;
    EXPECT_EQ(e.message, g.error_message()) << path;
  }
  // Cancel of an unknown job, as an admin: NOT_FOUND from JobService.Cancel.
  {
    const HttpError e = ErrorOf(Post("/api/jobs/" + unknown + "/cancel", "", kRoot));
    proto::CancelJobRequest q;
    q.set_job_id(unknown);
    proto::JobStatus st;
    const grpc::Status g = Grpc(kRoot, [&](auto channel, grpc::ClientContext& ctx) {
      return proto::JobService::NewStub(channel)->Cancel(&ctx, q, &st);
    });
    EXPECT_EQ(e.code, GrpcCode(g.error_code()));
    EXPECT_EQ(e.message, g.error_message());
  }
  // Malformed grid requests: INVALID_ARGUMENT naming the parameter.
  const std::string grid = "/api/jobs/" + unknown + "/grid";
  for (const auto& [query, field] : std::vector<std::pair<std::string, std::string>>{
           {"?theta_i=abc", "theta_i: not a finite number: 'abc'"},
           {"", "theta_i: must be set"},
           {"?theta_i=10&n_theta=x", "n_theta: not an integer: 'x'"},
           {"?theta_i=10&n_phi=0", "n_phi: must be in [1, 1048576], got 0"},
           {"?theta_i=10&side=up", "side: must be reflect or transmit, got 'up'"},
           {"?theta_i=nan", "theta_i: not a finite number: 'nan'"},
       }) {
    const HttpError e = ErrorOf(Get(grid + query));
    EXPECT_EQ(e.status, 400) << query;
    EXPECT_EQ(e.code, "INVALID_ARGUMENT") << query;
    EXPECT_EQ(e.message, field) << query;
  }
  // Oversized: a grid past --http-max-grid, an Evaluate past --max-batch (the service's own
  // message), a body past the dashboard's limit.
  {
    const HttpError e = ErrorOf(Get(grid + "?theta_i=10&n_theta=100&n_phi=100"));
    EXPECT_EQ(e.code, "INVALID_ARGUMENT");
    EXPECT_EQ(e.message,
              "n_theta x n_phi: at most 4096 directions per grid, got 10000; ask for fewer");
  }
  {
    proto::EvaluateRequest q;
    q.set_job_id(unknown);
    std::string body = "{\"incoming\": [";
    std::string outgoing = "], \"outgoing\": [";
    for (int i = 0; i < 5000; ++i) {
      proto::Direction* d = q.add_incoming();
      d->set_theta_deg(10);
      *q.add_outgoing() = *d;
      body += std::string(i ? "," : "") + "{\"theta_deg\": 10}";
      outgoing += std::string(i ? "," : "") + "{\"theta_deg\": 10}";
    }
    body += outgoing + "]}";
    const HttpError e = ErrorOf(Post("/api/jobs/" + unknown + "/evaluate", body));
    proto::EvaluateResponse resp;
    const grpc::Status g = Grpc(kAlice, [&](auto channel, grpc::ClientContext& ctx) {
      return proto::BrdfService::NewStub(channel)->Evaluate(&ctx, q, &resp);
    });
    EXPECT_EQ(g.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << g.error_message();
    EXPECT_EQ(e.code, "INVALID_ARGUMENT");
    EXPECT_EQ(e.message, g.error_message());
    EXPECT_THAT(e.message, HasSubstr("at most 4096 directions per call"));
  }
  {
    const HttpError e = ErrorOf(Post("/api/jobs/" + unknown + "/evaluate", "{\"incoming\": ["));
    EXPECT_EQ(e.status, 400);
    EXPECT_EQ(e.code, "INVALID_ARGUMENT");
    EXPECT_THAT(e.message, HasSubstr("body: not an EvaluateRequest in JSON"));
  }
  {
    const HttpError e =
        ErrorOf(Post("/api/jobs/" + unknown + "/evaluate", std::string(3 << 20, ' ')));
    EXPECT_EQ(e.status, 413);
    EXPECT_EQ(e.code, "RESOURCE_EXHAUSTED");
  }
  // Tokens: none, unknown, and a worker's (whose role may not call JobService), as gRPC says.
  {
    const HttpError none = ErrorOf(Get("/api/jobs", nullptr));
    EXPECT_EQ(none.status, 401);
    EXPECT_EQ(none.code, "UNAUTHENTICATED");
    const HttpError wrong = ErrorOf(Get("/api/jobs", "not-a-token-0123456789"));
    EXPECT_EQ(wrong.code, "UNAUTHENTICATED");
    EXPECT_EQ(wrong.message, "unknown token");
    const HttpError worker = ErrorOf(Get("/api/jobs", kWorker));
    proto::ListJobsResponse l;
    const grpc::Status g = Grpc(kWorker, [&](auto channel, grpc::ClientContext& ctx) {
      return proto::JobService::NewStub(channel)->List(&ctx, proto::ListJobsRequest(), &l);
    });
    EXPECT_EQ(worker.status, 403);
    EXPECT_EQ(worker.code, GrpcCode(g.error_code()));
    EXPECT_EQ(worker.message, g.error_message());
    httplib::Result page = Get("/", nullptr);
    ASSERT_TRUE(page);
    EXPECT_THAT(page->body, HasSubstr("action=\"/login\""));
    httplib::Result in = Get("/", kAlice);
    ASSERT_TRUE(in);
    EXPECT_THAT(in->body, HasSubstr("/static/three.min.js"));
  }
  // Still serving, over HTTP and gRPC.
  EXPECT_TRUE(coordinator_->running()) << Log();
  httplib::Result list = Get("/api/jobs");
  ASSERT_TRUE(list);
  EXPECT_EQ(list->status, 200) << list->body;
  httplib::Result three = Get("/static/three.min.js", nullptr);
  ASSERT_TRUE(three);
  EXPECT_EQ(three->status, 200);
  EXPECT_GT(three->body.size(), 100000u);
  const CommandResult glist = Gonio({"list", "--json"});
  EXPECT_EQ(glist.exit_code, 0) << glist.Describe();
}

}  // namespace
}  // namespace gonio
