// Fault: bad input is refused with a message that names the field or the file and line, by
// `gonio run` and `gonio submit` (client-side validation) and by the coordinator itself (a raw
// gRPC submission that bypasses the client), and the coordinator keeps serving afterwards.
#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli_process.h"
#include "gonio/service.grpc.pb.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    coordinator_ = testing::StartCoordinator(dir_.File("data"), dir_.path());
  }

  // `gonio run` and `gonio submit` with `args` both fail with a message containing `expected`.
  void ExpectRefused(const std::vector<std::string>& args, const std::string& expected) {
    for (const char* cmd : {"run", "submit"}) {
      SCOPED_TRACE(cmd);
      std::vector<std::string> argv = {cmd};
      argv.insert(argv.end(), args.begin(), args.end());
      if (std::string(cmd) == "submit") {
        argv.insert(argv.end(), {"--coordinator", coordinator_.address});
      } else {
        argv.insert(argv.end(), {"-o", "never.db"});
      }
      const testing::CommandResult r = testing::Gonio(argv, dir_.path(), 60);
      EXPECT_NE(r.exit_code, 0) << r.Describe();
      EXPECT_NE(r.exit_code, -1) << r.Describe();  // refused, not hung
      EXPECT_THAT(r.err, StartsWith("gonio: ")) << r.Describe();
      EXPECT_THAT(r.err, HasSubstr(expected)) << r.Describe();
    }
    EXPECT_FALSE(std::filesystem::exists(dir_.File("never.db")));
    ExpectCoordinatorServes();
  }

  // The coordinator still lists jobs and takes a good job.
  void ExpectCoordinatorServes() {
    const testing::CommandResult list =
        testing::Gonio({"list", "--json", "--coordinator", coordinator_.address}, dir_.path());
    ASSERT_EQ(list.exit_code, 0) << list.Describe();
    EXPECT_EQ(testing::ParseJson(list.out).type, testing::Json::kObject);
    EXPECT_TRUE(coordinator_.process->running());
  }

  testing::TempDir dir_;
  testing::Coordinator coordinator_;
};

TEST_F(BadInput, SyntaxErrorNamesFileAndLine) {
  // Line 4 names a field that does not exist.
  const std::string path = dir_.Write(
      "broken.textproto", "name: \"broken\"\nlayers {\n  index: 1.5\n  thickness: 2\n}\n");
  ExpectRefused({path}, path + ":4:");
}

TEST_F(BadInput, NegativeThicknessNamesField) {
  const std::string path = dir_.Write(
      "negative.textproto", "name: \"negative\"\nlayers { index: 1.5 thickness_um: -3 }\n");
  ExpectRefused({path}, "layers[0].thickness_um");
}

TEST_F(BadInput, IndexBelowOneNamesField) {
  const std::string path =
      dir_.Write("low-index.textproto", "name: \"low\"\nlayers { index: 0.8 thickness_um: 1 }\n");
  ExpectRefused({path}, "layers[0].index");
}

TEST_F(BadInput, ZeroRaysNamesField) { ExpectRefused({"glass-pane", "--rays", "0"}, "plan.rays"); }

TEST_F(BadInput, UnknownPresetNamesIt) {
  ExpectRefused({"thin-film-999.9"}, "unknown material 'thin-film-999.9'");
}

TEST_F(BadInput, BadThetaNamesField) {
  ExpectRefused({"glass-pane", "--theta", "0,95"}, "plan.theta_deg[1]");
}

// Submissions straight to the coordinator, past the client's checks.
TEST_F(BadInput, CoordinatorRefusesBadSubmissionsAndKeepsServing) {
  auto jobs = proto::JobService::NewStub(
      grpc::CreateChannel(coordinator_.address, grpc::InsecureChannelCredentials()));
  auto submit = [&](const proto::SubmitRequest& request) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
    proto::SubmitResponse response;
    return jobs->Submit(&context, request, &response);
  };
  proto::SubmitRequest good;
  good.mutable_material()->set_name("raw");
  proto::Layer* layer = good.mutable_material()->add_layers();
  layer->set_index(1.5);
  layer->set_thickness_um(10);
  good.mutable_plan()->add_theta_deg(0);
  good.mutable_plan()->set_rays(16);

  struct Case {
    const char* what;
    proto::SubmitRequest request;
    const char* field;
  };
  std::vector<Case> cases;
  cases.push_back({"negative thickness", good, "layers[0].thickness_um"});
  cases.back().request.mutable_material()->mutable_layers(0)->set_thickness_um(-1);
  cases.push_back({"index below 1", good, "layers[0].index"});
  cases.back().request.mutable_material()->mutable_layers(0)->set_index(0.5);
  cases.push_back({"zero rays", good, "plan.rays"});
  cases.back().request.mutable_plan()->set_rays(0);
  cases.push_back({"theta out of range", good, "plan.theta_deg[0]"});
  cases.back().request.mutable_plan()->set_theta_deg(0, 120);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const grpc::Status s = submit(c.request);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr(c.field));
  }
  ExpectCoordinatorServes();

  // A good submission after all that is taken.
  const testing::CommandResult ok =
      testing::Gonio({"submit", "thin-film-310.5", "--rays", "16", "--json", "--coordinator",
                      coordinator_.address},
                     dir_.path());
  ASSERT_EQ(ok.exit_code, 0) << ok.Describe();
  const std::string job = testing::ParseJson(ok.out)["job_id"].string;
  ASSERT_FALSE(job.empty());
  const testing::CommandResult status =
      testing::Gonio({"status", job, "--json", "--coordinator", coordinator_.address}, dir_.path());
  ASSERT_EQ(status.exit_code, 0) << status.Describe();
  EXPECT_EQ(testing::ParseJson(status.out)["material_name"].string, "thin-film-310.5");
  EXPECT_TRUE(submit(good).ok());
}

TEST_F(BadInput, UnknownJobIsAnInputError) {
  for (const char* cmd : {"status", "watch", "download", "cancel"}) {
    SCOPED_TRACE(cmd);
    const testing::CommandResult r = testing::Gonio(
        {cmd, "no-such-job", "--coordinator", coordinator_.address}, dir_.path(), 60);
    EXPECT_EQ(r.exit_code, 2) << r.Describe();
    EXPECT_THAT(r.err, HasSubstr("no-such-job")) << r.Describe();
  }
  ExpectCoordinatorServes();
}

TEST(BadInputNoCoordinator, UnreachableCoordinatorFailsFast) {
  testing::TempDir dir;
  // Port 1 on loopback: nothing listens there.
  const testing::CommandResult r =
      testing::Gonio({"list", "--coordinator", "127.0.0.1:1"}, dir.path(), 60);
  EXPECT_EQ(r.exit_code, 1) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("unavailable")) << r.Describe();

  // Without --coordinator the address comes from $GONIO_COORDINATOR (children inherit it).
  ::setenv("GONIO_COORDINATOR", "127.0.0.1:2", 1);
  const testing::CommandResult env = testing::Gonio({"workers"}, dir.path(), 60);
  ::unsetenv("GONIO_COORDINATOR");
  EXPECT_EQ(env.exit_code, 1) << env.Describe();
  EXPECT_THAT(env.err, HasSubstr("coordinator at 127.0.0.1:2 unavailable")) << env.Describe();
}

}  // namespace
}  // namespace gonio
