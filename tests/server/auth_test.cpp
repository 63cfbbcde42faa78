// Integration (issue 13): TLS, bearer tokens and roles on a real gonio-coordinator process.
// Every test makes its own CA, certificates and tokens with the openssl CLI (the commands the
// README shows) in a temporary directory and talks only to 127.0.0.1, or to 0.0.0.0 inside a
// network namespace of its own.
//
// Shown: no token (or an unknown one) is UNAUTHENTICATED; a worker token cannot submit or cancel;
// a client token cannot lease, complete or cancel another client's job; an admin can; TLS with a
// wrong CA does not connect; mutual TLS needs a client certificate; the tokens file is re-read
// when it changes and on SIGHUP; a job over TLS with tokens (coordinator + worker + CLI) gives a
// database byte-identical to the embedded run; a non-loopback listen address without TLS and
// tokens refuses to start unless --insecure.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "gonio/proto/channel.h"
#include "gonio/proto/material_io.h"
#include "gonio/service.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "process.h"

namespace gonio {
namespace {

using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::RunCommand;
using test_common::TempDir;
using test_common::WaitUntil;
using ::testing::HasSubstr;

constexpr char kAlice[] = "a11ce0000000000000000000000000000000000000000000000000000000c11e";
constexpr char kBob[] = "b0b0000000000000000000000000000000000000000000000000000000000c11e";
constexpr char kWorker[] = "w0000000000000000000000000000000000000000000000000000000000w0rk";
constexpr char kAdmin[] = "ad000000000000000000000000000000000000000000000000000000000ad111";

// `openssl ARGS...` in `dir`; the test fails when it does.
void OpenSsl(const TempDir& dir, std::vector<std::string> args) {
  args.insert(args.begin(), test_common::FindProgram("openssl"));
  // openssl reads and writes relative to the working directory; RunCommand keeps ours, so give
  // it paths under dir.
  const CommandResult r = RunCommand(args, 60);
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
}

// A CA (ca.pem, ca.key) and a certificate it signs for `name` with `ext` (an extfile line).
void MakeCa(const TempDir& d, const std::string& ca) {
  OpenSsl(d, {"req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
              "-keyout", d.File(ca + ".key"), "-out", d.File(ca + ".pem"), "-days", "2", "-subj",
              "/CN=gonio test " + ca, "-addext", "basicConstraints=critical,CA:TRUE", "-addext",
              "keyUsage=critical,keyCertSign,cRLSign"});
}
void MakeCert(const TempDir& d, const std::string& ca, const std::string& name,
              const std::string& ext) {
  test_common::WriteFile(d.File(name + ".ext"), ext + "\n");
  OpenSsl(d,
          {"req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes", "-keyout",
           d.File(name + ".key"), "-out", d.File(name + ".csr"), "-subj", "/CN=" + name});
  OpenSsl(d, {"x509", "-req", "-in", d.File(name + ".csr"), "-CA", d.File(ca + ".pem"), "-CAkey",
              d.File(ca + ".key"), "-CAcreateserial", "-out", d.File(name + ".pem"), "-days", "2",
              "-extfile", d.File(name + ".ext")});
}

class AuthTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<TempDir>("gonio-auth");
    const TempDir& d = *dir_;
    MakeCa(d, "ca");
    MakeCa(d, "wrong-ca");
    MakeCert(d, "ca", "server",
             "subjectAltName=DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth");
    MakeCert(d, "ca", "client", "extendedKeyUsage=clientAuth");
    if (HasFailure()) return;
    test_common::WriteFile(d.File("tokens"), std::string("# token role name\n") + kAlice +
                                                 " client alice\n" + kBob + " client bob\n" +
                                                 kWorker + " worker w1\n\n" + kAdmin +
                                                 "   admin  root\n");
    ::chmod(d.File("tokens").c_str(), 0600);
    for (const auto& [name, token] : std::vector<std::pair<std::string, std::string>>{
             {"alice", kAlice}, {"bob", kBob}, {"w1", kWorker}, {"root", kAdmin}}) {
      test_common::WriteFile(d.File(name + ".token"), token + "\n");
    }
  }

  // gonio-coordinator on 127.0.0.1 with TLS and the tokens, plus `extra` flags.
  void StartCoordinator(std::vector<std::string> extra = {}) {
    const TempDir& d = *dir_;
    std::vector<std::string> argv = {BinaryPath("gonio-coordinator"),
                                     "--listen",
                                     "127.0.0.1:0",
                                     "--data-dir",
                                     d.File("data"),
                                     "--tls-cert",
                                     d.File("server.pem"),
                                     "--tls-key",
                                     d.File("server.key"),
                                     "--tokens",
                                     d.File("tokens")};
    argv.insert(argv.end(), extra.begin(), extra.end());
    coordinator_ = std::make_unique<BackgroundProcess>(argv, d.File("coord"));
    address_ = coordinator_->WaitForStdoutLine("listening on ");
  }

  // A channel as `who` (a token file name; empty: no token) trusting `ca`.
  std::shared_ptr<grpc::Channel> Channel(const std::string& who, const std::string& ca = "ca",
                                         bool client_cert = false) {
    proto::ChannelSecurity s;
    s.tls = true;
    s.tls_ca = dir_->File(ca + ".pem");
    if (client_cert) {
      s.tls_cert = dir_->File("client.pem");
      s.tls_key = dir_->File("client.key");
    }
    if (!who.empty()) s.token_file = dir_->File(who + ".token");
    absl::StatusOr<std::shared_ptr<grpc::Channel>> c =
        proto::MakeCoordinatorChannel(address_, s, grpc::ChannelArguments());
    EXPECT_TRUE(c.ok()) << c.status();
    return c.ok() ? *c : nullptr;
  }
  // A channel sending exactly this authorization header (or none), over TLS.
  std::shared_ptr<grpc::Channel> RawChannel() {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = test_common::ReadFile(dir_->File("ca.pem"));
    return grpc::CreateChannel(address_, grpc::SslCredentials(ssl));
  }

  static void Deadline(grpc::ClientContext& ctx) {
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  }

  static proto::SubmitRequest SmallJob() {
    proto::SubmitRequest req;
    absl::StatusOr<proto::Material> m = proto::ParseMaterialText(
        "name: 'pane' ambient_index: 1 layers { index: 1.5 thickness_um: 10 top { flat {} } } "
        "backing { kind: TRANSPARENT index: 1 }",
        "test");
    EXPECT_TRUE(m.ok()) << m.status();
    *req.mutable_material() = *m;
    req.mutable_plan()->add_theta_deg(0);
    req.mutable_plan()->set_rays(16);
    return req;
  }

  grpc::Status Submit(const std::shared_ptr<grpc::Channel>& ch, std::string* id) {
    auto jobs = proto::JobService::NewStub(ch);
    grpc::ClientContext ctx;
    Deadline(ctx);
    proto::SubmitResponse resp;
    grpc::Status s = jobs->Submit(&ctx, SmallJob(), &resp);
    if (id != nullptr) *id = resp.job_id();
    return s;
  }
  grpc::Status Cancel(const std::shared_ptr<grpc::Channel>& ch, const std::string& id,
                      proto::JobStatus* out = nullptr) {
    auto jobs = proto::JobService::NewStub(ch);
    grpc::ClientContext ctx;
    Deadline(ctx);
    proto::CancelJobRequest req;
    req.set_job_id(id);
    proto::JobStatus st;
    grpc::Status s = jobs->Cancel(&ctx, req, &st);
    if (out != nullptr) *out = st;
    return s;
  }
  grpc::Status Get(const std::shared_ptr<grpc::Channel>& ch, const std::string& id,
                   proto::JobStatus* out) {
    auto jobs = proto::JobService::NewStub(ch);
    grpc::ClientContext ctx;
    Deadline(ctx);
    proto::GetJobRequest req;
    req.set_job_id(id);
    return jobs->Get(&ctx, req, out);
  }
  grpc::Status List(const std::shared_ptr<grpc::Channel>& ch,
                    proto::ListJobsResponse* out = nullptr) {
    auto jobs = proto::JobService::NewStub(ch);
    grpc::ClientContext ctx;
    Deadline(ctx);
    proto::ListJobsResponse resp;
    grpc::Status s = jobs->List(&ctx, proto::ListJobsRequest(), &resp);
    if (out != nullptr) *out = resp;
    return s;
  }
  grpc::Status Register(const std::shared_ptr<grpc::Channel>& ch, std::string* worker_id) {
    auto workers = proto::WorkerService::NewStub(ch);
    grpc::ClientContext ctx;
    Deadline(ctx);
    proto::RegisterRequest req;
    req.set_name("test");
    req.set_threads(1);
    proto::RegisterResponse resp;
    grpc::Status s = workers->Register(&ctx, req, &resp);
    if (worker_id != nullptr) *worker_id = resp.worker_id();
    return s;
  }
  grpc::Status Lease(const std::shared_ptr<grpc::Channel>& ch, const std::string& worker_id,
                     proto::LeaseResponse* out = nullptr) {
    auto workers = proto::WorkerService::NewStub(ch);
    grpc::ClientContext ctx;
    Deadline(ctx);
    proto::LeaseRequest req;
    req.set_worker_id(worker_id);
    proto::LeaseResponse resp;
    grpc::Status s = workers->Lease(&ctx, req, &resp);
    if (out != nullptr) *out = resp;
    return s;
  }
  grpc::Status Complete(const std::shared_ptr<grpc::Channel>& ch, const std::string& worker_id,
                        const std::string& lease_id) {
    auto workers = proto::WorkerService::NewStub(ch);
    grpc::ClientContext ctx;
    Deadline(ctx);
    proto::CompleteRequest req;
    req.set_worker_id(worker_id);
    req.set_lease_id(lease_id);
    proto::CompleteResponse resp;
    return workers->Complete(&ctx, req, &resp);
  }
  proto::JobState StateOf(const std::string& id) {
    proto::JobStatus st;
    const grpc::Status s = Get(Channel("root"), id, &st);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return st.state();
  }

  std::string Log() const {
    return coordinator_ ? "\ncoordinator:\n" + coordinator_->Stderr() : "";
  }

  std::unique_ptr<TempDir> dir_;
  std::unique_ptr<BackgroundProcess> coordinator_;
  std::string address_;
};

#define EXPECT_CODE(status, code) \
  EXPECT_EQ((status).error_code(), grpc::StatusCode::code) << (status).error_message() << Log()

TEST_F(AuthTest, NoTokenOrAnUnknownOneIsUnauthenticated) {
  StartCoordinator();
  for (const std::shared_ptr<grpc::Channel>& ch : {Channel(""), RawChannel()}) {
    EXPECT_CODE(List(ch), UNAUTHENTICATED);
    EXPECT_CODE(Submit(ch, nullptr), UNAUTHENTICATED);
    EXPECT_CODE(Register(ch, nullptr), UNAUTHENTICATED);
    EXPECT_CODE(Cancel(ch, "j-000000000000"), UNAUTHENTICATED);
    auto brdf = proto::BrdfService::NewStub(ch);
    grpc::ClientContext ctx;
    Deadline(ctx);
    proto::DescribeRequest req;
    req.set_job_id("j-000000000000");
    proto::DescribeResponse resp;
    EXPECT_CODE(brdf->Describe(&ctx, req, &resp), UNAUTHENTICATED);
  }
  for (const std::string& header :
       {std::string("Bearer nottherightoneatallnotatall"), std::string("Basic ") + kAdmin,
        std::string("Bearer"), std::string(kAdmin)}) {
    SCOPED_TRACE(header);
    auto jobs = proto::JobService::NewStub(RawChannel());
    grpc::ClientContext ctx;
    Deadline(ctx);
    ctx.AddMetadata("authorization", header);
    proto::ListJobsResponse resp;
    const grpc::Status s = jobs->List(&ctx, proto::ListJobsRequest(), &resp);
    EXPECT_CODE(s, UNAUTHENTICATED);
  }
  // What the Python binding sends is accepted.
  {
    auto jobs = proto::JobService::NewStub(RawChannel());
    grpc::ClientContext ctx;
    Deadline(ctx);
    ctx.AddMetadata("authorization", std::string("Bearer ") + kAlice);
    proto::ListJobsResponse resp;
    const grpc::Status s = jobs->List(&ctx, proto::ListJobsRequest(), &resp);
    EXPECT_TRUE(s.ok()) << s.error_message() << Log();
  }
  // Health probes need no token.
  auto health = grpc::health::v1::Health::NewStub(RawChannel());
  grpc::ClientContext ctx;
  Deadline(ctx);
  grpc::health::v1::HealthCheckResponse resp;
  const grpc::Status s = health->Check(&ctx, grpc::health::v1::HealthCheckRequest(), &resp);
  EXPECT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
}

TEST_F(AuthTest, AWorkerTokenCannotSubmitOrCancel) {
  StartCoordinator();
  std::string job;
  ASSERT_TRUE(Submit(Channel("alice"), &job).ok()) << Log();
  const std::shared_ptr<grpc::Channel> worker = Channel("w1");
  EXPECT_CODE(Submit(worker, nullptr), PERMISSION_DENIED);
  const grpc::Status cancel = Cancel(worker, job);
  EXPECT_CODE(cancel, PERMISSION_DENIED);
  EXPECT_THAT(cancel.error_message(), HasSubstr("role worker"));
  EXPECT_CODE(List(worker), PERMISSION_DENIED);
  EXPECT_EQ(StateOf(job), proto::QUEUED);
  // What a worker is for, it may do.
  std::string worker_id;
  ASSERT_TRUE(Register(worker, &worker_id).ok()) << Log();
  proto::LeaseResponse lease;
  ASSERT_TRUE(Lease(worker, worker_id, &lease).ok()) << Log();
  EXPECT_EQ(lease.task().job_id(), job);
}

TEST_F(AuthTest, AClientTokenCannotLeaseCompleteOrCancelAnotherClientsJob) {
  StartCoordinator();
  const std::shared_ptr<grpc::Channel> alice = Channel("alice"), bob = Channel("bob");
  std::string job;
  ASSERT_TRUE(Submit(alice, &job).ok()) << Log();
  proto::JobStatus st;
  // Issue 27: another client may not even read it; its owner may.
  EXPECT_CODE(Get(bob, job, &st), PERMISSION_DENIED);
  ASSERT_TRUE(Get(alice, job, &st).ok()) << Log();
  EXPECT_EQ(st.owner(), "alice");

  EXPECT_CODE(Register(bob, nullptr), PERMISSION_DENIED);
  // Lease and complete with a real worker's id and lease: the role decides, not the ids.
  std::string worker_id;
  ASSERT_TRUE(Register(Channel("w1"), &worker_id).ok()) << Log();
  EXPECT_CODE(Lease(bob, worker_id), PERMISSION_DENIED);
  EXPECT_EQ(StateOf(job), proto::QUEUED);  // the denied lease took nothing
  proto::LeaseResponse lease;
  ASSERT_TRUE(Lease(Channel("w1"), worker_id, &lease).ok()) << Log();
  ASSERT_FALSE(lease.task().lease_id().empty());
  EXPECT_CODE(Complete(bob, worker_id, lease.task().lease_id()), PERMISSION_DENIED);

  const grpc::Status cancel = Cancel(bob, job);
  EXPECT_CODE(cancel, PERMISSION_DENIED);
  EXPECT_THAT(cancel.error_message(), HasSubstr("of alice"));
  EXPECT_EQ(StateOf(job), proto::RUNNING);
  // Its owner may.
  proto::JobStatus cancelled;
  const grpc::Status own = Cancel(alice, job, &cancelled);
  EXPECT_TRUE(own.ok()) << own.error_message() << Log();
  EXPECT_EQ(cancelled.state(), proto::CANCELLED);
}

TEST_F(AuthTest, AnAdminCanDoEverything) {
  StartCoordinator();
  const std::shared_ptr<grpc::Channel> admin = Channel("root");
  std::string job;
  ASSERT_TRUE(Submit(Channel("bob"), &job).ok()) << Log();
  std::string worker_id;
  ASSERT_TRUE(Register(admin, &worker_id).ok()) << Log();
  proto::LeaseResponse lease;
  ASSERT_TRUE(Lease(admin, worker_id, &lease).ok()) << Log();
  EXPECT_EQ(lease.task().job_id(), job);
  proto::JobStatus st;
  const grpc::Status cancel = Cancel(admin, job, &st);
  EXPECT_TRUE(cancel.ok()) << cancel.error_message() << Log();
  EXPECT_EQ(st.state(), proto::CANCELLED);
  std::string own;
  ASSERT_TRUE(Submit(admin, &own).ok()) << Log();
  ASSERT_TRUE(Get(admin, own, &st).ok());
  EXPECT_EQ(st.owner(), "root");
  proto::ListJobsResponse list;
  ASSERT_TRUE(List(admin, &list).ok());
  ASSERT_EQ(list.jobs_size(), 2);
  EXPECT_EQ(list.jobs(0).owner(), "bob");
  EXPECT_EQ(list.jobs(1).owner(), "root");
}

TEST_F(AuthTest, TlsWithAWrongCaFailsToConnect) {
  StartCoordinator();
  EXPECT_CODE(List(Channel("alice", "wrong-ca")), UNAVAILABLE);
  // Plaintext to a TLS port does not get through either.
  auto plain = grpc::CreateChannel(address_, grpc::InsecureChannelCredentials());
  EXPECT_CODE(List(plain), UNAVAILABLE);
  EXPECT_TRUE(List(Channel("alice", "ca")).ok()) << Log();
  // The CLI: the right CA and token work, a wrong CA fails with the coordinator named.
  const std::vector<std::string> env = {"GONIO_TOKEN=" + std::string(kAlice)};
  CommandResult ok = RunCommand(
      {BinaryPath("gonio"), "list", "--coordinator", address_, "--tls-ca", dir_->File("ca.pem")},
      60, env);
  EXPECT_EQ(ok.exit_code, 0) << ok.Describe();
  CommandResult wrong = RunCommand({BinaryPath("gonio"), "list", "--coordinator", address_,
                                    "--tls-ca", dir_->File("wrong-ca.pem")},
                                   60, env);
  EXPECT_EQ(wrong.exit_code, 1) << wrong.Describe();
  EXPECT_THAT(wrong.err, HasSubstr("unavailable")) << wrong.Describe();
  CommandResult none = RunCommand(
      {BinaryPath("gonio"), "list", "--coordinator", address_, "--tls-ca", dir_->File("ca.pem")},
      60);
  EXPECT_NE(none.exit_code, 0) << none.Describe();
  EXPECT_THAT(none.err, HasSubstr("no token")) << none.Describe();
  // A token is never sent in clear off this machine: refused before any connection is made
  // (so nothing goes to this TEST-NET-1 address).
  CommandResult clear =
      RunCommand({BinaryPath("gonio"), "list", "--coordinator", "192.0.2.1:50051"}, 60, env);
  EXPECT_EQ(clear.exit_code, 2) << clear.Describe();
  EXPECT_THAT(clear.err, HasSubstr("refusing to send a token in clear")) << clear.Describe();
}

TEST_F(AuthTest, MutualTlsNeedsAClientCertificateFromTheCa) {
  StartCoordinator({"--tls-ca", dir_->File("ca.pem")});
  EXPECT_CODE(List(Channel("alice", "ca", /*client_cert=*/false)), UNAVAILABLE);
  const grpc::Status s = List(Channel("alice", "ca", /*client_cert=*/true));
  EXPECT_TRUE(s.ok()) << s.error_message() << Log();
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST_F(AuthTest, TokensAreReReadWhenTheFileChangesAndOnSighup) {
  StartCoordinator();
  const std::string carol = "ca401000000000000000000000000000000000000000000000000000000ca401";
  test_common::WriteFile(dir_->File("carol.token"), carol);
  EXPECT_CODE(List(Channel("carol")), UNAUTHENTICATED);
  // A new version of the file: carol in, bob out. Seen within the once-a-second check.
  test_common::WriteFile(dir_->File("tokens"), std::string(kAlice) + " client alice\n" + carol +
                                                   " client carol\n" + kAdmin + " admin root\n");
  EXPECT_TRUE(WaitUntil([&] { return List(Channel("carol")).ok(); }, 10)) << Log();
  EXPECT_CODE(List(Channel("bob")), UNAUTHENTICATED);
  // A file that no longer parses keeps the tokens there were.
  test_common::WriteFile(dir_->File("tokens"), "short client x\n");
  EXPECT_TRUE(WaitUntil(
      [&] {
        List(Channel("carol"));  // a call makes the coordinator look at the file
        return coordinator_->Stderr().find("keeping the previous tokens") != std::string::npos;
      },
      10))
      << Log();
  EXPECT_TRUE(List(Channel("carol")).ok()) << Log();

  // SIGHUP: the same size in place with the old modification time, which the change check cannot
  // see; only the signal reads it.
  const std::string dave = "da4e0000000000000000000000000000000000000000000000000000000da4e0";
  test_common::WriteFile(dir_->File("dave.token"), dave);
  // Good again; carol was kept, so wait for the coordinator to say it read this version.
  const size_t reloads = Count(coordinator_->Stderr(), "reloaded");
  test_common::WriteFile(dir_->File("tokens"), std::string(kAlice) + " client alice\n" + carol +
                                                   " client carol\n" + kAdmin + " admin root\n");
  EXPECT_TRUE(WaitUntil(
      [&] {
        List(Channel("carol"));
        return Count(coordinator_->Stderr(), "reloaded") > reloads;
      },
      10))
      << Log();
  struct stat before {};
  ASSERT_EQ(::stat(dir_->File("tokens").c_str(), &before), 0);
  {
    // Rewrite in place (same inode, same size): carol's line becomes dave's.
    FILE* f = std::fopen(dir_->File("tokens").c_str(), "r+");
    ASSERT_NE(f, nullptr);
    const std::string text = std::string(kAlice) + " client alice\n" + dave + " client dave0\n" +
                             kAdmin + " admin root\n";
    std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
    const timespec times[2] = {before.st_atim, before.st_mtim};
    ASSERT_EQ(::utimensat(AT_FDCWD, dir_->File("tokens").c_str(), times, 0), 0);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // past a change check
  EXPECT_CODE(List(Channel("dave")), UNAUTHENTICATED);           // unnoticed without the signal
  coordinator_->Signal(SIGHUP);
  EXPECT_TRUE(WaitUntil([&] { return List(Channel("dave")).ok(); }, 10)) << Log();
  EXPECT_CODE(List(Channel("carol")), UNAUTHENTICATED);
  EXPECT_TRUE(coordinator_->running()) << Log();
}

TEST_F(AuthTest, AJobOverTlsWithTokensMatchesTheEmbeddedRunBitForBit) {
  StartCoordinator();
  const TempDir& d = *dir_;
  BackgroundProcess worker(
      {BinaryPath("gonio-worker"), "--coordinator", address_, "--threads", "1", "--name", "w1",
       "--tls-ca", d.File("ca.pem"), "--token-file", d.File("w1.token")},
      d.File("worker"));
  const std::vector<std::string> plan = {"--theta", "0,40", "--rays", "2000"};
  const std::vector<std::string> env = {"GONIO_TOKEN=" + std::string(kAlice)};
  auto gonio = [&](std::vector<std::string> args) {
    args.insert(args.begin(), BinaryPath("gonio"));
    for (const std::string& a :
         {std::string("--coordinator"), address_, std::string("--tls-ca"), d.File("ca.pem")}) {
      args.push_back(a);
    }
    return RunCommand(args, 300, env);
  };
  std::vector<std::string> submit_args = {"submit", "thin-film-310.5", "--json"};
  submit_args.insert(submit_args.end(), plan.begin(), plan.end());
  const CommandResult submit = gonio(submit_args);
  ASSERT_EQ(submit.exit_code, 0) << submit.Describe() << Log();
  const size_t at = submit.out.find("\"j-");
  ASSERT_NE(at, std::string::npos) << submit.out;
  const std::string job = submit.out.substr(at + 1, 14);

  const CommandResult watch = gonio({"watch", job});
  ASSERT_EQ(watch.exit_code, 0) << watch.Describe() << Log() << "\nworker:\n" << worker.Stderr();
  const CommandResult status = gonio({"status", job, "--json"});
  ASSERT_EQ(status.exit_code, 0) << status.Describe();
  EXPECT_THAT(status.out, ::testing::ContainsRegex("\"owner\": *\"alice\"")) << status.out;
  const CommandResult download = gonio({"download", job, "-o", d.File("job.db")});
  ASSERT_EQ(download.exit_code, 0) << download.Describe();

  std::vector<std::string> run = {BinaryPath("gonio"),  "run", "thin-film-310.5", "-q", "-o",
                                  d.File("embedded.db")};
  run.insert(run.end(), plan.begin(), plan.end());
  const CommandResult embedded = RunCommand(run, 300);  // no coordinator, no token, no TLS
  ASSERT_EQ(embedded.exit_code, 0) << embedded.Describe();
  const std::string a = test_common::ReadFile(d.File("job.db"));
  EXPECT_GT(a.size(), 0u);
  EXPECT_TRUE(a == test_common::ReadFile(d.File("embedded.db")))
      << "the database made over TLS differs from the embedded run's";
}

// `unshare --net` when it works here (root, or unprivileged user namespaces): argv in a network
// namespace of its own with only its loopback up, so 0.0.0.0 reaches nothing outside.
std::vector<std::string> InOwnNetns(const std::vector<std::string>& argv) {
  std::string cmd = "ip link set lo up && exec";
  for (const std::string& a : argv) cmd += " '" + a + "'";
  const std::string unshare = test_common::FindProgram("unshare");
  const bool root = ::geteuid() == 0;
  std::vector<std::string> out = {unshare, root ? "--net" : "-rn", "sh", "-c", cmd};
  return out;
}

TEST_F(AuthTest, ANonLoopbackListenWithoutTlsAndTokensRefusesToStartUnlessInsecure) {
  const TempDir& d = *dir_;
  const std::string tls_cert = d.File("server.pem"), tls_key = d.File("server.key");
  auto coordinator = [&](const std::string& data, std::vector<std::string> extra) {
    std::vector<std::string> argv = {BinaryPath("gonio-coordinator"), "--listen", "0.0.0.0:0",
                                     "--data-dir", d.File(data)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  };
  // Refused before anything listens (the check comes before the port is bound); still run in a
  // namespace where there is one, so a regression does not open a port on this machine.
  const bool netns = RunCommand(InOwnNetns({"true"}), 30).exit_code == 0;
  auto maybe_netns = [&](const std::vector<std::string>& argv) {
    return netns ? InOwnNetns(argv) : argv;
  };
  struct Refusal {
    std::vector<std::string> flags;
    std::string says;
  };
  for (const Refusal& r : std::vector<Refusal>{
           {{}, "--insecure"},
           {{"--tokens", d.File("tokens")}, "tokens would travel in clear"},
           {{"--tokens", d.File("tokens"), "--insecure"}, "tokens would travel in clear"},
           {{"--tls-cert", tls_cert, "--tls-key", tls_key}, "no --tokens"}}) {
    SCOPED_TRACE(::testing::PrintToString(r.flags));
    const CommandResult c = RunCommand(maybe_netns(coordinator("refused", r.flags)), 10);
    EXPECT_EQ(c.exit_code, 1) << c.Describe();
    EXPECT_THAT(c.err, HasSubstr("0.0.0.0:0 is not loopback")) << c.Describe();
    EXPECT_THAT(c.err, HasSubstr(r.says)) << c.Describe();
    EXPECT_THAT(c.out, ::testing::Not(HasSubstr("listening on"))) << c.Describe();
  }
  // Accepted: --insecure, TLS with tokens, TLS with client certificates. Inside a namespace.
  if (!netns) GTEST_SKIP() << "no network namespace here (unshare --net failed)";
  int n = 0;
  for (const std::vector<std::string>& flags : std::vector<std::vector<std::string>>{
           {"--insecure"},
           {"--tls-cert", tls_cert, "--tls-key", tls_key, "--tokens", d.File("tokens")},
           {"--tls-cert", tls_cert, "--tls-key", tls_key, "--tls-ca", d.File("ca.pem")}}) {
    SCOPED_TRACE(::testing::PrintToString(flags));
    const int k = n++;  // one index for both names: argument order is unspecified
    BackgroundProcess p(InOwnNetns(coordinator("ok" + std::to_string(k), flags)),
                        d.File("netns" + std::to_string(k)));
    EXPECT_NO_THROW(p.WaitForStdoutLine("listening on 0.0.0.0:", 30)) << p.Stderr();
  }
  // And loopback stays the plain default.
  BackgroundProcess plain(
      {BinaryPath("gonio-coordinator"), "--listen", "127.0.0.1:0", "--data-dir", d.File("plain")},
      d.File("plain"));
  const std::string addr = plain.WaitForStdoutLine("listening on ");
  const CommandResult list = RunCommand({BinaryPath("gonio"), "list", "--coordinator", addr}, 60);
  EXPECT_EQ(list.exit_code, 0) << list.Describe();
}

}  // namespace
}  // namespace gonio
