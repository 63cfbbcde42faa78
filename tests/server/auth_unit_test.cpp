// Unit: the pieces of server/auth.h and proto/channel.h that decide who may call what: the tokens
// file's syntax, the method → role table, bearer headers and which listen addresses are loopback.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "auth.h"
#include "gonio/proto/channel.h"

namespace gonio::server {
namespace {

using ::testing::HasSubstr;

constexpr char kT1[] = "0123456789abcdef0123";
constexpr char kT2[] = "fedcba9876543210fedc";

TEST(ParseTokens, ReadsLinesCommentsAndBlanks) {
  absl::StatusOr<std::map<std::string, Caller>> t = ParseTokens(
      std::string("# a comment\n\n  ") + kT1 + "\tclient  alice  \n" + kT2 + " admin root", "f");
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->size(), 2u);
  int admins = 0, clients = 0;
  for (const auto& [hash, c] : *t) {
    EXPECT_EQ(hash.size(), 32u);  // keyed by SHA-256, not by the token
    EXPECT_NE(hash, kT1);
    if (c.role == Role::kAdmin) {
      ++admins;
      EXPECT_EQ(c.name, "root");
    }
    if (c.role == Role::kClient) {
      ++clients;
      EXPECT_EQ(c.name, "alice");
    }
  }
  EXPECT_EQ(admins, 1);
  EXPECT_EQ(clients, 1);
}

TEST(ParseTokens, NamesTheFileAndLineOfABadEntry) {
  struct Case {
    std::string text, says;
  };
  for (const Case& c :
       std::vector<Case>{{std::string(kT1) + " client", "tokens.txt:1: expected `TOKEN ROLE NAME"},
                         {"\n" + std::string(kT1) + " root alice", "tokens.txt:2: role 'root'"},
                         {"short client alice", "tokens.txt:1: token shorter than 16"},
                         {std::string(kT1) + " client a\n" + kT1 + " worker b",
                          "tokens.txt:2: token given twice"},
                         {std::string(kT1) + " client a b c", "expected `TOKEN ROLE NAME"}}) {
    absl::StatusOr<std::map<std::string, Caller>> t = ParseTokens(c.text, "tokens.txt");
    ASSERT_FALSE(t.ok()) << c.text;
    EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(t.status().message()), HasSubstr(c.says));
  }
}

// Issue 27: an optional fourth field names the caller's groups, comma-separated.
TEST(ParseTokens, AFourthFieldNamesGroups) {
  absl::StatusOr<std::map<std::string, Caller>> t =
      ParseTokens(std::string(kT1) + " client alice optics,lab", "tokens.txt");
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->size(), 1u);
  EXPECT_EQ(t->begin()->second.name, "alice");
  EXPECT_THAT(t->begin()->second.groups, ::testing::ElementsAre("optics", "lab"));
}

TEST(MethodAllowed, EachRoleReachesItsServicesOnly) {
  const char* kJob = "/gonio.proto.JobService/Submit";
  const char* kCancel = "/gonio.proto.JobService/Cancel";
  const char* kBrdf = "/gonio.proto.BrdfService/Evaluate";
  const char* kDownload = "/gonio.proto.BrdfService/Download";
  const char* kLease = "/gonio.proto.WorkerService/Lease";
  const char* kComplete = "/gonio.proto.WorkerService/Complete";
  for (const char* m : {kJob, kCancel, kBrdf, kDownload}) {
    EXPECT_TRUE(MethodAllowed(m, Role::kClient)) << m;
    EXPECT_FALSE(MethodAllowed(m, Role::kWorker)) << m;
    EXPECT_TRUE(MethodAllowed(m, Role::kAdmin)) << m;
  }
  for (const char* m : {kLease, kComplete, "/gonio.proto.WorkerService/Register"}) {
    EXPECT_FALSE(MethodAllowed(m, Role::kClient)) << m;
    EXPECT_TRUE(MethodAllowed(m, Role::kWorker)) << m;
    EXPECT_TRUE(MethodAllowed(m, Role::kAdmin)) << m;
  }
  // Unknown methods and look-alike names are admin only.
  for (const char* m : {"/gonio.proto.Other/X", "/gonio.proto.JobServiceX/Submit", "", "/"}) {
    EXPECT_FALSE(MethodAllowed(m, Role::kClient)) << m;
    EXPECT_FALSE(MethodAllowed(m, Role::kWorker)) << m;
    EXPECT_TRUE(MethodAllowed(m, Role::kAdmin)) << m;
  }
  EXPECT_TRUE(MethodAllowed("/grpc.health.v1.Health/Check", Role::kWorker));
}

TEST(BearerToken, TakesOnlyTheBearerScheme) {
  EXPECT_EQ(BearerToken("Bearer abc"), "abc");
  EXPECT_EQ(BearerToken("bearer   abc "), "abc");
  EXPECT_EQ(BearerToken("Basic abc"), "");
  EXPECT_EQ(BearerToken("Bearer"), "");
  EXPECT_EQ(BearerToken("abc"), "");
  EXPECT_EQ(BearerToken(""), "");
}

TEST(IsLoopbackAddress, KnowsLoopbackFromTheRest) {
  for (const char* a : {"localhost:50051", "LOCALHOST:1", "127.0.0.1:0", "127.1.2.3:9", "[::1]:5",
                        "unix:/run/gonio.sock", "dns:///localhost:50051", "ipv4:127.0.0.1:80",
                        "[::ffff:127.0.0.1]:5"}) {
    EXPECT_TRUE(proto::IsLoopbackAddress(a)) << a;
  }
  for (const char* a : {"0.0.0.0:50051", "[::]:50051", "10.0.0.1:50051", "example.com:50051",
                        "128.0.0.1:1", "[::2]:1", "localhost.example.com:1", "[::1"}) {
    EXPECT_FALSE(proto::IsLoopbackAddress(a)) << a;
  }
}

TEST(MakeCoordinatorChannel, NeverSendsATokenInClearOffThisMachine) {
  proto::ChannelSecurity s;
  setenv(proto::kTokenEnv, kT1, 1);
  absl::StatusOr<std::shared_ptr<grpc::Channel>> c =
      proto::MakeCoordinatorChannel("10.1.2.3:50051", s, grpc::ChannelArguments());
  EXPECT_EQ(c.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(c.status().message()), HasSubstr("refusing to send a token in clear"));
  EXPECT_TRUE(proto::MakeCoordinatorChannel("127.0.0.1:1", s, grpc::ChannelArguments()).ok());
  s.tls = true;  // TLS: fine anywhere
  EXPECT_TRUE(proto::MakeCoordinatorChannel("10.1.2.3:50051", s, grpc::ChannelArguments()).ok());
  unsetenv(proto::kTokenEnv);
  s.tls = false;  // no token: plaintext anywhere (the coordinator decides)
  EXPECT_TRUE(proto::MakeCoordinatorChannel("10.1.2.3:50051", s, grpc::ChannelArguments()).ok());
  s.tls_ca = "/nonexistent/ca.pem";
  c = proto::MakeCoordinatorChannel("10.1.2.3:50051", s, grpc::ChannelArguments());
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(c.status().message()), HasSubstr("--tls-ca /nonexistent/ca.pem"));
}

}  // namespace
}  // namespace gonio::server
