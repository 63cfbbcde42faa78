// The renderer's service (BrdfService Evaluate, Sample, Pdf) over an in-process channel, on a
// finished job whose capture trees the test hands in as the worker: Evaluate, Sample and Pdf
// over gRPC equal storage::BrdfQuery on the downloaded file bit for bit; a chi-square test of
// the batched Sample against the local Pdf (paper 3.5); the query is loaded once per job; bad
// requests get a status naming the field or the job, and the coordinator keeps serving.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gonio/server/coordinator.h"
#include "gonio/service.grpc.pb.h"
#include "gonio/storage/capture_tree.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/storage/sphere.h"
#include "grpcpp/grpcpp.h"
#include "gtest/gtest.h"
#include "test_util.h"

namespace gonio::server {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

constexpr int kMaxBatch = 4096;

// A glossy BRDF with a diffuse floor, in 1/sr: a + b (mirror . out)^8 per bin, scaled by bin.
// Any positive function would do: the tests compare the service with the local query, and the
// local query's pdf with the service's samples; this one makes Sample's distribution lopsided
// in theta and phi, so a wrong incident direction or a garbled random number shows. Its albedo
// stays below 1 in every bin (about 0.8 at most): the coordinator refuses a tree whose energy
// ledger does not balance.
double Glossy(const Vec3& in, const Vec3& out, int bin) {
  const Vec3 mirror(-in.x, -in.y, in.z);
  const double c = std::max(0.0, Dot(mirror, out));
  return (0.04 + 0.6 * std::pow(c, 8)) * (1 + 0.2 * bin);
}

// What a worker would return for task `index`: one surface-frame record per level-3 cell of the
// upper hemisphere holding the ratio (eq. 9 inverted) of the glossy BRDF at the cell's centre.
proto::CaptureTree GlossyTree(const proto::SamplingPlan& plan_in, uint32_t index) {
  const proto::SamplingPlan plan = proto::WithDefaults(plan_in);
  const proto::Direction dir = proto::IncidentDirections(plan)[index];
  const Vec3 in = DirectionFromAngles(dir.theta_deg(), dir.phi_deg());
  proto::CaptureTree t;
  t.set_task_index(index);
  *t.mutable_incident() = dir;
  t.set_rays(plan.rays());
  for (const proto::WavelengthBin& b : proto::WavelengthBins(plan)) {
    t.add_wavelength_nm(b.center_nm);
  }
  std::vector<storage::CellKey> keys;
  for (int r = 0; r < 8; ++r) {
    std::vector<storage::CellKey> frontier = {storage::RootKey(r)};
    for (int l = 0; l < 3; ++l) {
      std::vector<storage::CellKey> next;
      for (storage::CellKey k : frontier) {
        for (int c = 0; c < 4; ++c) next.push_back(storage::ChildKey(k, c));
      }
      frontier = std::move(next);
    }
    for (storage::CellKey k : frontier) {
      if (storage::CellCenter(k).z > 0) keys.push_back(k);
    }
  }
  std::sort(keys.begin(), keys.end());
  for (storage::CellKey k : keys) {
    proto::CellRecord* r = t.add_records();
    r->set_key(k);
    r->set_ray_count(100);
    for (uint32_t b = 0; b < plan.wavelengths(); ++b) {
      r->add_ratio(Glossy(in, storage::CellCenter(k), int(b)) *
                   storage::CellProjectedSolidAngle(k));
      r->add_variance(0);
    }
  }
  testing::FillLedger(&t);
  return t;
}

proto::Direction Dir(double theta, double phi) {
  proto::Direction d;
  d.set_theta_deg(theta);
  d.set_phi_deg(phi);
  return d;
}

uint64_t Bits(double v) {
  uint64_t b;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

class BrdfServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    CoordinatorOptions o;
    o.data_dir = dir_.path();
    o.max_batch = kMaxBatch;
    o.query_cache_entries = 2;
    absl::StatusOr<std::unique_ptr<CoordinatorServer>> s = CoordinatorServer::Start(o);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = std::move(*s);
    channel_ = server_->InProcessChannel();
    jobs_ = proto::JobService::NewStub(channel_);
    workers_ = proto::WorkerService::NewStub(channel_);
    brdf_ = proto::BrdfService::NewStub(channel_);
  }

  // Thetas 0, 30, 60 at phi 0 (isotropic), 4 bins; the test is the worker.
  static proto::SamplingPlan Plan(uint64_t rays) {
    proto::SamplingPlan p = testing::SmallPlan();
    p.set_rays(rays);
    return p;
  }

  // Submits the plan and completes every task with a glossy tree; returns the job id.
  std::string FinishedJob(uint64_t rays = 1000) {
    const proto::SamplingPlan plan = Plan(rays);
    proto::SubmitResponse submitted;
    {
      grpc::ClientContext ctx;
      proto::SubmitRequest req;
      // The film over a diffuse backing: a glossy lobe of reflectance ~0.5 is plausible for it
      // (on a black backing the film reflects at most 0.465, and the coordinator would refuse
      // the tree, issue 27).
      *req.mutable_material() = testing::FilmMaterial();
      proto::Backing* backing = req.mutable_material()->mutable_backing();
      backing->set_kind(proto::Backing::LAMBERTIAN);
      backing->mutable_reflectance()->add_wavelength_nm(550);
      backing->mutable_reflectance()->add_value(0.8);
      *req.mutable_plan() = plan;
      EXPECT_TRUE(jobs_->Submit(&ctx, req, &submitted).ok());
    }
    proto::RegisterResponse reg;
    {
      grpc::ClientContext ctx;
      EXPECT_TRUE(workers_->Register(&ctx, proto::RegisterRequest(), &reg).ok());
    }
    for (;;) {
      proto::LeaseResponse lease;
      {
        grpc::ClientContext ctx;
        proto::LeaseRequest req;
        req.set_worker_id(reg.worker_id());
        EXPECT_TRUE(workers_->Lease(&ctx, req, &lease).ok());
      }
      if (!lease.has_task()) break;
      grpc::ClientContext ctx;
      proto::CompleteRequest req;
      req.set_worker_id(reg.worker_id());
      req.set_lease_id(lease.task().lease_id());
      *req.mutable_tree() = GlossyTree(plan, lease.task().task_index());
      proto::CompleteResponse resp;
      EXPECT_TRUE(workers_->Complete(&ctx, req, &resp).ok());
      EXPECT_TRUE(resp.accepted());
    }
    grpc::ClientContext ctx;
    proto::GetJobRequest req;
    req.set_job_id(submitted.job_id());
    proto::JobStatus st;
    EXPECT_TRUE(jobs_->Get(&ctx, req, &st).ok());
    EXPECT_EQ(st.state(), proto::SUCCEEDED) << st.error();
    return submitted.job_id();
  }

  // The job's database, downloaded over gRPC into the scratch directory; its path.
  std::string Download(const std::string& id) {
    grpc::ClientContext ctx;
    proto::DownloadRequest req;
    req.set_job_id(id);
    auto reader = brdf_->Download(&ctx, req);
    std::string bytes;
    proto::DownloadChunk chunk;
    while (reader->Read(&chunk)) bytes += chunk.data();
    EXPECT_TRUE(reader->Finish().ok());
    const std::string path = dir_.path() + "/" + id + ".downloaded.db";
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
  }

  std::string JobFile(const std::string& id) const { return dir_.path() + "/jobs/" + id + ".db"; }

  std::shared_ptr<const storage::BrdfQuery> LocalQuery(const std::string& path) {
    absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(path);
    EXPECT_TRUE(db.ok()) << db.status();
    absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
        storage::BrdfQuery::Create(std::move(db->sphere));
    EXPECT_TRUE(q.ok()) << q.status();
    return *q;
  }

  grpc::Status Evaluate(const proto::EvaluateRequest& req, proto::EvaluateResponse* resp) {
    grpc::ClientContext ctx;
    return brdf_->Evaluate(&ctx, req, resp);
  }
  grpc::Status Sample(const proto::SampleRequest& req, proto::SampleResponse* resp) {
    grpc::ClientContext ctx;
    return brdf_->Sample(&ctx, req, resp);
  }
  grpc::Status Pdf(const proto::PdfRequest& req, proto::PdfResponse* resp) {
    grpc::ClientContext ctx;
    return brdf_->Pdf(&ctx, req, resp);
  }

  // A good Evaluate of `id` answers: the coordinator kept serving.
  void ExpectServes(const std::string& id) {
    proto::EvaluateRequest req;
    req.set_job_id(id);
    *req.add_incoming() = Dir(30, 0);
    *req.add_outgoing() = Dir(30, 180);
    proto::EvaluateResponse resp;
    const grpc::Status s = Evaluate(req, &resp);
    ASSERT_TRUE(s.ok()) << s.error_message();
    ASSERT_EQ(resp.value_size(), 1);
    EXPECT_GT(resp.value(0).value(0), 0.0);
  }

  testing::ScratchDir dir_;
  std::unique_ptr<CoordinatorServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<proto::JobService::Stub> jobs_;
  std::unique_ptr<proto::WorkerService::Stub> workers_;
  std::unique_ptr<proto::BrdfService::Stub> brdf_;
};

// Evaluate, Pdf and Sample over gRPC against the local BrdfQuery on the downloaded file, for
// incident directions at and between the sampled thetas, reflected and transmitted outgoing
// directions: every double identical.
TEST_F(BrdfServiceTest, EvaluateSampleAndPdfEqualTheLocalQueryBitForBit) {
  const std::string id = FinishedJob();
  const std::shared_ptr<const storage::BrdfQuery> local = LocalQuery(Download(id));
  ASSERT_NE(local, nullptr);

  proto::EvaluateRequest ereq;
  proto::PdfRequest preq;
  ereq.set_job_id(id);
  preq.set_job_id(id);
  for (double ti : {0.0, 12.5, 30.0, 47.0, 60.0}) {
    for (double to : {0.0, 20.0, 41.0, 75.0, 89.5, 130.0}) {
      for (double po : {0.0, 95.0, 180.0, 333.0}) {
        *ereq.add_incoming() = Dir(ti, 10);
        *ereq.add_outgoing() = Dir(to, po);
      }
    }
  }
  *preq.mutable_incoming() = ereq.incoming();
  *preq.mutable_outgoing() = ereq.outgoing();
  proto::EvaluateResponse eresp;
  grpc::Status s = Evaluate(ereq, &eresp);
  ASSERT_TRUE(s.ok()) << s.error_message();
  proto::PdfResponse presp;
  s = Pdf(preq, &presp);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(eresp.value_size(), ereq.incoming_size());
  ASSERT_EQ(presp.pdf_size(), ereq.incoming_size());
  ASSERT_EQ(eresp.wavelength_nm_size(), local->bins());
  for (int b = 0; b < local->bins(); ++b) {
    EXPECT_EQ(Bits(eresp.wavelength_nm(b)), Bits(local->wavelength_nm()[b]));
  }
  std::vector<double> f(local->bins());
  int nonzero = 0;
  for (int i = 0; i < ereq.incoming_size(); ++i) {
    const Vec3 in = DirectionFromAngles(ereq.incoming(i).theta_deg(), ereq.incoming(i).phi_deg());
    const Vec3 out = DirectionFromAngles(ereq.outgoing(i).theta_deg(), ereq.outgoing(i).phi_deg());
    ASSERT_TRUE(local->Evaluate(in, out, f.data()).ok());
    ASSERT_EQ(eresp.value(i).value_size(), local->bins());
    for (int b = 0; b < local->bins(); ++b) {
      ASSERT_EQ(Bits(eresp.value(i).value(b)), Bits(f[b])) << "pair " << i << " bin " << b;
    }
    nonzero += f[0] > 0;
    absl::StatusOr<double> p = local->Pdf(in, out);
    ASSERT_TRUE(p.ok()) << p.status();
    ASSERT_EQ(Bits(presp.pdf(i)), Bits(*p)) << "pair " << i;
  }
  EXPECT_GT(nonzero, ereq.incoming_size() / 2);  // not a comparison of zeros

  proto::SampleRequest sreq;
  sreq.set_job_id(id);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 200; ++i) {
    *sreq.add_incoming() = Dir(60.0 * u(rng), 360.0 * u(rng));
    for (int k = 0; k < 3; ++k) sreq.add_u(u(rng));
  }
  proto::SampleResponse sresp;
  s = Sample(sreq, &sresp);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(sresp.sample_size(), sreq.incoming_size());
  int found = 0;
  for (int i = 0; i < sreq.incoming_size(); ++i) {
    const Vec3 in = DirectionFromAngles(sreq.incoming(i).theta_deg(), sreq.incoming(i).phi_deg());
    absl::StatusOr<storage::BrdfSample> want =
        local->Sample(in, sreq.u(3 * i), sreq.u(3 * i + 1), sreq.u(3 * i + 2));
    const proto::SampleResult& got = sresp.sample(i);
    ASSERT_EQ(got.found(), want.ok()) << i << ": " << want.status();
    if (!want.ok()) continue;
    ++found;
    EXPECT_EQ(Bits(got.x()), Bits(want->direction.x)) << i;
    EXPECT_EQ(Bits(got.y()), Bits(want->direction.y)) << i;
    EXPECT_EQ(Bits(got.z()), Bits(want->direction.z)) << i;
    const proto::Direction angles = storage::AnglesOf(want->direction);
    EXPECT_EQ(Bits(got.direction().theta_deg()), Bits(angles.theta_deg())) << i;
    EXPECT_EQ(Bits(got.direction().phi_deg()), Bits(angles.phi_deg())) << i;
    EXPECT_EQ(Bits(got.pdf()), Bits(want->pdf)) << i;
    ASSERT_EQ(got.value_size(), local->bins());
    for (int b = 0; b < local->bins(); ++b) {
      EXPECT_EQ(Bits(got.value(b)), Bits(want->value[b])) << i;
    }
  }
  EXPECT_GE(found, 198);
}

// Pearson's chi-square of many gRPC Sample draws for one incident direction (between two
// sampled thetas), binned on a fixed (theta, phi) grid of the outgoing hemisphere, against the
// expected counts from integrating the local Pdf over each bin (a midpoint rule in (cos theta,
// phi), whose cells are an exact partition of solid angle); bins expecting fewer than 5 pooled.
// Passes at the 1% level, and the local pdf integrates to 1 over the hemisphere.
TEST_F(BrdfServiceTest, BatchedSampleMatchesTheLocalPdfByChiSquare) {
  const std::string id = FinishedJob();
  const std::shared_ptr<const storage::BrdfQuery> local = LocalQuery(Download(id));
  ASSERT_NE(local, nullptr);
  const proto::Direction in_angles = Dir(42, 25);
  const Vec3 in = DirectionFromAngles(in_angles.theta_deg(), in_angles.phi_deg());

  constexpr int kTheta = 9, kPhi = 12, kSub = 6;  // bins of 10 x 30 degrees, 6 x 6 points each
  auto bin_of = [&](const Vec3& d) {
    const proto::Direction a = storage::AnglesOf(d);
    const int t = std::min(kTheta - 1, int(a.theta_deg() / (90.0 / kTheta)));
    const int p = std::min(kPhi - 1, int(a.phi_deg() / (360.0 / kPhi)));
    return t * kPhi + p;
  };
  std::vector<double> expected(kTheta * kPhi, 0.0);
  double integral = 0;
  for (int t = 0; t < kTheta; ++t) {
    const double mu_hi = std::cos(Radians(t * 90.0 / kTheta));
    const double mu_lo = std::cos(Radians((t + 1) * 90.0 / kTheta));
    const double dmu = (mu_hi - mu_lo) / kSub;
    for (int p = 0; p < kPhi; ++p) {
      const double dphi = Radians(360.0 / kPhi) / kSub;
      double sum = 0;
      for (int i = 0; i < kSub; ++i) {
        const double mu = mu_lo + (i + 0.5) * dmu;
        const double sin_theta = std::sqrt(1 - mu * mu);
        for (int j = 0; j < kSub; ++j) {
          const double phi = Radians(p * 360.0 / kPhi) + (j + 0.5) * dphi;
          const Vec3 out(sin_theta * std::cos(phi), sin_theta * std::sin(phi), mu);
          absl::StatusOr<double> pdf = local->Pdf(in, out);
          ASSERT_TRUE(pdf.ok()) << pdf.status();
          sum += *pdf * dmu * dphi;
        }
      }
      expected[t * kPhi + p] = sum;
      integral += sum;
    }
  }
  // The midpoint rule blurs the pdf's steps at cell edges; the total is close to 1 regardless.
  EXPECT_NEAR(integral, 1.0, 5e-3);

  constexpr int kSamples = 24000, kPerCall = 4000;
  std::vector<double> observed(expected.size(), 0.0);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0, 1);
  int empty = 0;
  for (int call = 0; call < kSamples / kPerCall; ++call) {
    proto::SampleRequest req;
    req.set_job_id(id);
    for (int i = 0; i < kPerCall; ++i) {
      *req.add_incoming() = in_angles;
      for (int k = 0; k < 3; ++k) req.add_u(u(rng));
    }
    proto::SampleResponse resp;
    const grpc::Status s = Sample(req, &resp);
    ASSERT_TRUE(s.ok()) << s.error_message();
    ASSERT_EQ(resp.sample_size(), kPerCall);
    for (const proto::SampleResult& r : resp.sample()) {
      if (!r.found()) {
        ++empty;
        continue;
      }
      ASSERT_GT(r.z(), 0) << "a reflector's sample below the horizon";
      observed[bin_of(Vec3(r.x(), r.y(), r.z()))] += 1;
    }
  }
  EXPECT_LE(empty, kSamples / 1000);
  const int drawn = kSamples - empty;
  double x2 = 0, pooled_e = 0, pooled_o = 0;
  int dof = -1;
  for (size_t b = 0; b < expected.size(); ++b) {
    const double e = expected[b] / integral * drawn;
    if (e < 5) {
      pooled_e += e;
      pooled_o += observed[b];
      continue;
    }
    x2 += (observed[b] - e) * (observed[b] - e) / e;
    ++dof;
  }
  if (pooled_e >= 5) {
    x2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
    ++dof;
  }
  const double p = storage::ChiSquareSurvival(dof, x2);
  std::printf(
      "gRPC Sample vs local Pdf at (%g, %g): %d draws (%d empty), pdf integral %.5f, "
      "chi-square %.1f with %d dof, p = %.3f\n",
      in_angles.theta_deg(), in_angles.phi_deg(), drawn, empty, integral, x2, dof, p);
  EXPECT_GT(dof, 60);
  EXPECT_GT(p, 0.01);
}

// The job's query is loaded once: after the first call the file on disk can go bad and the
// service still answers the same bits from memory.
TEST_F(BrdfServiceTest, TheQueryIsLoadedOncePerJob) {
  const std::string id = FinishedJob();
  proto::EvaluateRequest req;
  req.set_job_id(id);
  *req.add_incoming() = Dir(45, 0);
  *req.add_outgoing() = Dir(40, 170);
  proto::EvaluateResponse first, second;
  ASSERT_TRUE(Evaluate(req, &first).ok());
  // The store keeps a finished job's database as jobs/ID.db in its data directory.
  const std::string file = JobFile(id);
  ASSERT_TRUE(std::filesystem::exists(file));
  std::ofstream(file, std::ios::binary | std::ios::trunc) << "not a database any more";
  ASSERT_TRUE(Evaluate(req, &second).ok());
  ASSERT_EQ(second.value_size(), 1);
  EXPECT_EQ(second.value(0).SerializeAsString(), first.value(0).SerializeAsString());
}

// Every kind of bad request gets its code and a message naming the field or the job; a good
// request right after each one is answered.
TEST_F(BrdfServiceTest, BadRequestsNameTheProblemAndTheServiceKeepsServing) {
  const std::string id = FinishedJob();
  ExpectServes(id);

  // An unknown job, on every call that takes one.
  const std::string unknown = "j-nosuchjob0000";
  {
    grpc::ClientContext ctx;
    proto::DescribeRequest req;
    req.set_job_id(unknown);
    proto::DescribeResponse resp;
    const grpc::Status s = brdf_->Describe(&ctx, req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_THAT(s.error_message(), HasSubstr(unknown));
  }
  ExpectServes(id);
  {
    grpc::ClientContext ctx;
    proto::DownloadRequest req;
    req.set_job_id(unknown);
    auto reader = brdf_->Download(&ctx, req);
    proto::DownloadChunk chunk;
    EXPECT_FALSE(reader->Read(&chunk));
    const grpc::Status s = reader->Finish();
    EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_THAT(s.error_message(), HasSubstr(unknown));
  }
  ExpectServes(id);

  struct Case {
    const char* what;
    proto::EvaluateRequest evaluate;  // also sent as a Pdf request and, its incoming, a Sample
    grpc::StatusCode code;
    const char* message;
  };
  proto::EvaluateRequest good;
  good.set_job_id(id);
  for (int i = 0; i < 5; ++i) {
    *good.add_incoming() = Dir(10 * i, 0);
    *good.add_outgoing() = Dir(35, 180);
  }
  std::vector<Case> cases;
  cases.push_back({"unknown job", good, grpc::StatusCode::NOT_FOUND, "j-nosuchjob0000"});
  cases.back().evaluate.set_job_id(unknown);
  cases.push_back({"no job id", good, grpc::StatusCode::INVALID_ARGUMENT, "job_id: "});
  cases.back().evaluate.clear_job_id();
  cases.push_back({"above the sampled thetas", good, grpc::StatusCode::INVALID_ARGUMENT,
                   "incoming[3].theta_deg: "});
  cases.back().evaluate.mutable_incoming(3)->set_theta_deg(75);
  cases.push_back(
      {"below the horizon", good, grpc::StatusCode::INVALID_ARGUMENT, "incoming[2].theta_deg: "});
  cases.back().evaluate.mutable_incoming(2)->set_theta_deg(120);
  cases.push_back({"not a number", good, grpc::StatusCode::INVALID_ARGUMENT,
                   "incoming[1].theta_deg: must be in [0, 180]"});
  cases.back().evaluate.mutable_incoming(1)->set_theta_deg(std::nan(""));
  cases.push_back({"infinite phi", good, grpc::StatusCode::INVALID_ARGUMENT,
                   "incoming[4].phi_deg: must be finite"});
  cases.back().evaluate.mutable_incoming(4)->set_phi_deg(INFINITY);
  cases.push_back({"too many", good, grpc::StatusCode::INVALID_ARGUMENT,
                   "incoming: at most 4096 directions per call, got 4097"});
  while (cases.back().evaluate.incoming_size() <= kMaxBatch) {
    *cases.back().evaluate.add_incoming() = Dir(30, 0);
    *cases.back().evaluate.add_outgoing() = Dir(30, 180);
  }

  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    {
      proto::EvaluateResponse resp;
      const grpc::Status s = Evaluate(c.evaluate, &resp);
      EXPECT_EQ(s.error_code(), c.code) << s.error_message();
      EXPECT_THAT(s.error_message(), HasSubstr(c.message));
    }
    ExpectServes(id);
    {
      proto::PdfRequest req;
      req.set_job_id(c.evaluate.job_id());
      *req.mutable_incoming() = c.evaluate.incoming();
      *req.mutable_outgoing() = c.evaluate.outgoing();
      proto::PdfResponse resp;
      const grpc::Status s = Pdf(req, &resp);
      EXPECT_EQ(s.error_code(), c.code) << s.error_message();
      EXPECT_THAT(s.error_message(), HasSubstr(c.message));
    }
    ExpectServes(id);
    {
      proto::SampleRequest req;
      req.set_job_id(c.evaluate.job_id());
      *req.mutable_incoming() = c.evaluate.incoming();
      for (int i = 0; i < 3 * req.incoming_size(); ++i) req.add_u(0.5);
      proto::SampleResponse resp;
      const grpc::Status s = Sample(req, &resp);
      EXPECT_EQ(s.error_code(), c.code) << s.error_message();
      EXPECT_THAT(s.error_message(), HasSubstr(c.message));
    }
    ExpectServes(id);
  }

  // Lists that do not pair up.
  {
    proto::EvaluateRequest req = good;
    req.mutable_outgoing()->RemoveLast();
    proto::EvaluateResponse resp;
    const grpc::Status s = Evaluate(req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), StartsWith("outgoing: 4 directions for 5 incoming"));
  }
  ExpectServes(id);
  {
    proto::EvaluateRequest req = good;
    req.mutable_outgoing(2)->set_theta_deg(-1);
    proto::EvaluateResponse resp;
    const grpc::Status s = Evaluate(req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), StartsWith("outgoing[2].theta_deg: "));
  }
  ExpectServes(id);
  proto::SampleRequest sample;
  sample.set_job_id(id);
  *sample.mutable_incoming() = good.incoming();
  for (int i = 0; i < 15; ++i) sample.add_u(0.25);
  {
    proto::SampleRequest req = sample;
    req.mutable_u()->RemoveLast();
    proto::SampleResponse resp;
    const grpc::Status s = Sample(req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(),
                StartsWith("u: 14 numbers for 5 incoming directions; three per direction"));
  }
  ExpectServes(id);
  for (double bad : {1.0, -0.1, double(NAN)}) {
    proto::SampleRequest req = sample;
    req.set_u(7, bad);
    proto::SampleResponse resp;
    const grpc::Status s = Sample(req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(s.error_message(), StartsWith("u[7]: must be in [0, 1)"));
    ExpectServes(id);
  }
  {
    proto::SampleResponse resp;
    const grpc::Status s = Sample(sample, &resp);
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(resp.sample_size(), 5);
  }

  // A finished job whose database went bad before anyone asked: DATA_LOSS naming the job, and
  // the other job is still served.
  const std::string second = FinishedJob(/*rays=*/999);  // other bytes than the first job's
  ASSERT_TRUE(std::filesystem::exists(JobFile(second)));
  std::filesystem::resize_file(JobFile(second), std::filesystem::file_size(JobFile(second)) / 2);
  {
    proto::EvaluateRequest req = good;
    req.set_job_id(second);
    proto::EvaluateResponse resp;
    const grpc::Status s = Evaluate(req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::DATA_LOSS) << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr(second));
    EXPECT_THAT(s.error_message(), HasSubstr("truncated"));
  }
  ExpectServes(id);
}

}  // namespace
}  // namespace gonio::server
