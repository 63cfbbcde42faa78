// Issue 27, abuse: each attack a probe found on a shared coordinator, reproduced against a real
// gonio-coordinator process on 127.0.0.1 with tokens, and shown refused or harmless while the
// coordinator keeps serving another client.
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gonio/proto/material_io.h"
#include "gonio/service.grpc.pb.h"
#include "google/protobuf/unknown_field_set.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "process.h"

namespace gonio {
namespace {

using test_common::BackgroundProcess;
using test_common::BinaryPath;
using test_common::CommandResult;
using test_common::RunCommand;
using test_common::TempDir;
using ::testing::HasSubstr;

constexpr char kAlice[] = "alice-token-0123456789abcdef";
constexpr char kMallory[] = "mallory-token-0123456789abcdef";
constexpr char kRoot[] = "root-token-0123456789abcdef";
constexpr char kWorker[] = "worker-token-0123456789abcdef";

class AbuseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::make_unique<TempDir>("gonio-abuse");
    test_common::WriteFile(dir_->File("tokens"), std::string(kAlice) + " client alice\n" +
                                                     kMallory + " client mallory\n" + kRoot +
                                                     " admin root\n" + kWorker + " worker w1\n");
    ::chmod(dir_->File("tokens").c_str(), 0600);
  }

  void StartCoordinator(std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {BinaryPath("gonio-coordinator"),
                                     "--listen",
                                     "127.0.0.1:0",
                                     "--data-dir",
                                     dir_->File("data"),
                                     "--tokens",
                                     dir_->File("tokens")};
    argv.insert(argv.end(), extra.begin(), extra.end());
    coordinator_ = std::make_unique<BackgroundProcess>(argv, dir_->File("coordinator"));
    address_ = coordinator_->WaitForStdoutLine("listening on ", 60);
    channel_ = grpc::CreateChannel(address_, grpc::experimental::LocalCredentials(LOCAL_TCP));
  }

  static void As(grpc::ClientContext& ctx, const char* token) {
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    ctx.AddMetadata("authorization", std::string("Bearer ") + token);
  }

  static proto::SubmitRequest SmallJob() {
    proto::SubmitRequest req;
    absl::StatusOr<proto::Material> m = proto::ParseMaterialText(
        "name: 'pane' layers { index: 1.5 thickness_um: 10 top { flat {} } } "
        "backing { kind: TRANSPARENT index: 1 }",
        "test");
    EXPECT_TRUE(m.ok()) << m.status();
    *req.mutable_material() = *m;
    req.mutable_plan()->add_theta_deg(0);
    req.mutable_plan()->set_rays(16);
    return req;
  }

  grpc::Status Submit(const proto::SubmitRequest& req, const char* token, std::string* id) {
    auto jobs = proto::JobService::NewStub(channel_);
    grpc::ClientContext ctx;
    As(ctx, token);
    proto::SubmitResponse resp;
    grpc::Status s = jobs->Submit(&ctx, req, &resp);
    if (id != nullptr) *id = resp.job_id();
    return s;
  }

  // Alice, the bystander, can still submit and read her job.
  void ExpectServing() {
    std::string id;
    const grpc::Status s = Submit(SmallJob(), kAlice, &id);
    ASSERT_TRUE(s.ok()) << s.error_message() << coordinator_->Stderr();
    auto jobs = proto::JobService::NewStub(channel_);
    grpc::ClientContext ctx;
    As(ctx, kAlice);
    proto::GetJobRequest q;
    q.set_job_id(id);
    proto::JobStatus st;
    ASSERT_TRUE(jobs->Get(&ctx, q, &st).ok());
    EXPECT_EQ(st.state(), proto::QUEUED);
  }

  uintmax_t StoreBytes() const {
    uintmax_t n = 0;
    for (const char* f : {"jobs.sqlite", "jobs.sqlite-wal"}) {
      std::error_code ec;
      const uintmax_t b = std::filesystem::file_size(dir_->File(std::string("data/") + f), ec);
      if (!ec) n += b;
    }
    return n;
  }

  std::unique_ptr<TempDir> dir_;
  std::unique_ptr<BackgroundProcess> coordinator_;
  std::string address_;
  std::shared_ptr<grpc::Channel> channel_;
};

// The probe's 52 MB Submit: a plan padded with a field this build does not know was stored
// (jobs.sqlite grew 105 MB) and sent with every lease. Now refused naming the field; an
// oversized plan and oversized names are refused too, and the store does not grow.
TEST_F(AbuseTest, PaddedPlansAndHugeNamesAreRefused) {
  StartCoordinator();
  const uintmax_t before = StoreBytes();

  proto::SubmitRequest padded = SmallJob();
  padded.mutable_plan()
      ->GetReflection()
      ->MutableUnknownFields(padded.mutable_plan())
      ->AddLengthDelimited(1000, std::string(8 << 20, 'x'));
  grpc::Status s = Submit(padded, kMallory, nullptr);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("plan: unknown field 1000 (8388608 bytes)"));
  std::printf("padded plan: %s\n", s.error_message().c_str());

  proto::SubmitRequest deep = SmallJob();
  proto::Layer* layer = deep.mutable_material()->mutable_layers(0);
  layer->GetReflection()->MutableUnknownFields(layer)->AddVarint(77, 1);
  s = Submit(deep, kMallory, nullptr);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("material.layers[0]: unknown field 77"));

  proto::SubmitRequest long_plan = SmallJob();
  for (int i = 0; i < 40000; ++i) long_plan.mutable_plan()->add_phi_deg(i * 1e-3);
  s = Submit(long_plan, kMallory, nullptr);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("--max-plan-bytes"));
  std::printf("long plan: %s\n", s.error_message().c_str());

  proto::SubmitRequest named = SmallJob();
  named.mutable_material()->set_name(std::string(1'040'000, 'n'));
  s = Submit(named, kMallory, nullptr);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("material.name: at most 256 bytes, got 1040000"));
  std::printf("huge name: %s\n", s.error_message().c_str());
  proto::SubmitRequest described = SmallJob();
  described.mutable_material()->set_description(std::string(5000, 'd'));
  s = Submit(described, kMallory, nullptr);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("material.description: at most 4096 bytes"));

  ExpectServing();
  EXPECT_LT(StoreBytes(), before + (1 << 20)) << "the refused submits reached the store";
}

}  // namespace
}  // namespace gonio
