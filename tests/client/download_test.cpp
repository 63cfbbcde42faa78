// Fault: DownloadDatabase against a fake BrdfService that corrupts the stream. A bad checksum, a
// gap, a short file or a server error must leave no file behind (neither the target nor the
// temporary beside it) and keep an existing target untouched; a good stream lands intact.
#include <gmock/gmock.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli_process.h"
#include "gonio/client/remote.h"
#include "gonio/service.grpc.pb.h"
#include "gonio/storage/database.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

enum class Fault { kNone, kBadChecksum, kGap, kShort, kServerError };

class FakeBrdf final : public proto::BrdfService::Service {
 public:
  FakeBrdf(std::string data, std::string sha256)
      : data_(std::move(data)), sha_(std::move(sha256)) {}
  Fault fault = Fault::kNone;

  grpc::Status Download(grpc::ServerContext*, const proto::DownloadRequest* request,
                        grpc::ServerWriter<proto::DownloadChunk>* writer) override {
    if (fault == Fault::kServerError) return grpc::Status(grpc::StatusCode::NOT_FOUND, "no job");
    constexpr size_t kChunk = 1000;  // several chunks, so offsets matter
    for (size_t off = 0; off < data_.size(); off += kChunk) {
      if (fault == Fault::kShort && off + kChunk >= data_.size()) break;
      proto::DownloadChunk c;
      c.set_offset(fault == Fault::kGap && off > 0 ? off + 1 : off);
      c.set_data(data_.substr(off, kChunk));
      c.set_total_bytes(data_.size());
      c.set_sha256(fault == Fault::kBadChecksum ? std::string(64, '0') : sha_);
      writer->Write(c);
    }
    return grpc::Status::OK;
  }

 private:
  std::string data_, sha_;
};

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class DownloadFault : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int i = 0; i < 5500; ++i) data_ += static_cast<char>((i * 7919) % 251);
    const std::string src = dir_.Write("source.bin", data_);
    absl::StatusOr<std::string> sha = storage::FileSha256(src);
    ASSERT_TRUE(sha.ok()) << sha.status();
    fake_ = std::make_unique<FakeBrdf>(data_, *sha);
    grpc::ServerBuilder builder;
    builder.RegisterService(fake_.get());
    server_ = builder.BuildAndStart();
    stub_ = proto::BrdfService::NewStub(server_->InProcessChannel(grpc::ChannelArguments()));
  }
  void TearDown() override { server_->Shutdown(); }

  // Only the files the test put there.
  std::vector<std::string> Files() const {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir_.path())) {
      names.push_back(e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  }

  testing::TempDir dir_;
  std::string data_;
  std::unique_ptr<FakeBrdf> fake_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<proto::BrdfService::Stub> stub_;
};

TEST_F(DownloadFault, GoodStreamIsWrittenIntact) {
  const std::string out = dir_.File("out.db");
  absl::StatusOr<client::DownloadResult> r = client::DownloadDatabase(*stub_, "j", out);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->bytes, data_.size());
  EXPECT_EQ(ReadAll(out), data_);
  EXPECT_EQ(Files(), (std::vector<std::string>{"out.db", "source.bin"}));
}

TEST_F(DownloadFault, CorruptStreamsLeaveNothingBehind) {
  const std::string out = dir_.File("out.db");
  std::ofstream(out) << "previous contents";
  for (Fault f : {Fault::kBadChecksum, Fault::kGap, Fault::kShort, Fault::kServerError}) {
    SCOPED_TRACE(static_cast<int>(f));
    fake_->fault = f;
    absl::StatusOr<client::DownloadResult> r = client::DownloadDatabase(*stub_, "j", out);
    ASSERT_FALSE(r.ok());
    if (f == Fault::kServerError) {
      EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound);
    } else {
      EXPECT_EQ(r.status().code(), absl::StatusCode::kDataLoss) << r.status();
    }
    EXPECT_EQ(ReadAll(out), "previous contents");
    EXPECT_EQ(Files(), (std::vector<std::string>{"out.db", "source.bin"}));
  }
  fake_->fault = Fault::kBadChecksum;
  absl::StatusOr<client::DownloadResult> r = client::DownloadDatabase(*stub_, "j", out);
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("checksum mismatch"));
}

}  // namespace
}  // namespace gonio
