// gonio::export against independent readers (readers.h) and storage::BrdfQuery (= gonio eval /
// gonio albedo). Databases are traced by the real `gonio run` with small ray counts.
#include "export.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <pugixml.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "cli_process.h"
#include "colour.h"
#include "export_util.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/transform.h"
#include "readers.h"

namespace gonio {
namespace {

using testing::Gonio;
using testing::TempDir;

struct Db {
  storage::BrdfDatabase db;
  std::shared_ptr<const storage::BrdfQuery> query;
};

Db Trace(const TempDir& dir, const std::string& material, const std::vector<std::string>& flags) {
  std::vector<std::string> args = {"run", material};
  args.insert(args.end(), flags.begin(), flags.end());
  const std::string out = dir.File(std::filesystem::path(material).stem().string() + ".db");
  args.insert(args.end(), {"--quiet", "-o", out});
  const testing::CommandResult r = Gonio(args, dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(out);
  EXPECT_TRUE(db.ok()) << db.status();
  auto q = storage::BrdfQuery::Create(db->sphere);
  EXPECT_TRUE(q.ok()) << q.status();
  return {*db, *q};
}

std::string Lambertian(const TempDir& dir) {
  return dir.Write("lambertian.textproto",
                   "name: \"lambertian-0.5\"\n"
                   "backing { kind: LAMBERTIAN reflectance { wavelength_nm: 550 value: 0.5 } }\n");
}

std::vector<double> SampledThetas(const proto::BrdfSphere& sphere) {
  std::vector<double> t;
  for (const proto::IncidentSample& s : sphere.incident()) {
    if (t.empty() || std::abs(t.back() - s.incident().theta_deg()) > 1e-9) {
      t.push_back(s.incident().theta_deg());
    }
  }
  return t;
}

std::array<double, 3> Arr(const Vec3& v) { return {v.x, v.y, v.z}; }

int CsvRoundTrip(const TempDir& dir, const Db& d, int* transmitted_rows);

// RGL round trip: f at 10,000 random pairs and the albedo at each sampled theta.
void RglRoundTrip(const std::string& name, const Db& d, const TempDir& dir) {
  const std::string path = dir.File(name + ".bsdf");
  ASSERT_TRUE(exports::Export(d.db, *d.query, exports::Format::kRgl, {}, path).ok());
  {
    // The fields as Mitsuba 3's `measured` reads them: one phi_i slice for this isotropic
    // database (issue 26: it was two identical ones), and no negative `spectra` (it had 1.2%).
    const std::map<std::string, testing::Tensor> t = testing::ReadTensorFile(path);
    ASSERT_EQ(t.at("phi_i").shape, std::vector<uint64_t>{1});
    const testing::Tensor& spectra = t.at("spectra");
    ASSERT_EQ(spectra.shape.size(), 5u);
    EXPECT_EQ(spectra.shape[0], 1u);
    EXPECT_EQ(t.at("vndf").shape[0], 1u);
    EXPECT_EQ(t.at("luminance").shape[0], 1u);
    size_t negative = 0;
    float lowest = 0;
    for (float v : spectra.f) {
      negative += v < 0;
      lowest = std::min(lowest, v);
    }
    std::printf("%s: RGL spectra %zu entries, %zu negative (min %g), phi_i slices %llu\n",
                name.c_str(), spectra.f.size(), negative, lowest,
                static_cast<unsigned long long>(t.at("phi_i").shape[0]));
    EXPECT_EQ(negative, 0u) << name << ": lowest " << lowest;
    EXPECT_FALSE(t.count("rgb")) << "the spectral file holds no rgb (Mitsuba picks by wavelengths)";
  }
  testing::RglReader rgl(path);
  ASSERT_TRUE(rgl.isotropic());
  ASSERT_TRUE(rgl.jacobian());
  ASSERT_EQ(rgl.bins(), d.query->bins());
  const int bins = rgl.bins();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  // Figures: f cos(theta_o) over all pairs (what the format stores and what Mitsuba's and
  // pbrt's readers return: S D / (4 sigma)), and f itself for theta_o below 70 and 85 degrees
  // (below 80 and over all pairs printed, not asserted): a reader's division by cos(theta_o)
  // magnifies whatever the warped grid's bilinear S leaves at the horizon, where the horizon
  // cuts the grid's cells, and a handful of pairs within 0.1 degree of it (cos < 2e-3) carry
  // nearly all of the all-pairs figure.
  double err2 = 0, val2 = 0, err2_f = 0, val2_f = 0, err2_80 = 0, val2_80 = 0, err2_85 = 0,
         val2_85 = 0, err2_all = 0, val2_all = 0;
  std::vector<double> fr(bins), fq(bins);
  std::vector<std::pair<double, double>> pairs;  // bin-mean f cos(theta_o): file, query
  const double tmax = d.query->max_theta_deg();
  for (int k = 0; k < 10000; ++k) {
    const Vec3 wi = DirectionFromAngles(u(rng) * tmax, 360 * u(rng));
    const double z = u(rng), p = 2 * kPi * u(rng), s = std::sqrt(1 - z * z);
    const Vec3 wo{s * std::cos(p), s * std::sin(p), z};
    ASSERT_TRUE(d.query->Evaluate(wi, wo, fq.data()).ok());
    if (!rgl.Eval(Arr(wi), Arr(wo), fr.data())) std::fill(fr.begin(), fr.end(), 0.0);
    double mr = 0, mq = 0;
    for (int b = 0; b < bins; ++b) mr += fr[b] * wo.z / bins, mq += fq[b] * wo.z / bins;
    pairs.push_back({mr, mq});
    for (int b = 0; b < bins; ++b) {
      const double e = fr[b] - fq[b];
      err2 += e * e * wo.z * wo.z;
      val2 += fq[b] * fq[b] * wo.z * wo.z;
      err2_all += e * e;
      val2_all += fq[b] * fq[b];
      if (wo.z > std::cos(Radians(70))) {
        err2_f += e * e;
        val2_f += fq[b] * fq[b];
      }
      if (wo.z > std::cos(Radians(80))) {
        err2_80 += e * e;
        val2_80 += fq[b] * fq[b];
      }
      if (wo.z > std::cos(Radians(85))) {
        err2_85 += e * e;
        val2_85 += fq[b] * fq[b];
      }
    }
  }
  const double rms = std::sqrt(err2 / val2), rms_f = std::sqrt(err2_f / val2_f),
               rms_85 = std::sqrt(err2_85 / val2_85);
  std::printf(
      "%s: RGL vs BrdfQuery::Evaluate at 10000 random pairs: RMS error of f cos(theta_o) "
      "%.2f%% of its RMS value; of f for theta_o < 70: %.2f%%, < 80: %.2f%%, < 85: %.2f%% (all: "
      "%.2f%%)\n",
      name.c_str(), 100 * rms, 100 * rms_f, 100 * std::sqrt(err2_80 / val2_80), 100 * rms_85,
      100 * std::sqrt(err2_all / val2_all));
  EXPECT_LT(rms, 0.05) << name;
  EXPECT_LT(rms_f, 0.05) << name;
  EXPECT_LT(rms_85, 0.05) << name;
  // Pair by pair (issue 26): the relative error of f cos(theta_o) where the query's value is
  // above 1% of the largest one, median and 90th percentile.
  {
    double top = 0;
    for (const auto& p : pairs) top = std::max(top, p.second);
    std::vector<double> rel;
    for (const auto& p : pairs) {
      if (p.second > 0.01 * top) rel.push_back(std::abs(p.first / p.second - 1));
    }
    std::sort(rel.begin(), rel.end());
    ASSERT_GT(rel.size(), 1000u);
    const double median = rel[rel.size() / 2], p90 = rel[rel.size() * 9 / 10];
    std::printf(
        "%s: f cos(theta_o) pair by pair, %zu pairs: median %.3f%%, 90th percentile %.2f%%\n",
        name.c_str(), rel.size(), 100 * median, 100 * p90);
    EXPECT_LE(median, 0.005) << name;
    EXPECT_LE(p90, 0.06) << name;
  }
  // Directional albedo at the sampled thetas by quadrature over the reader's f (equal steps in
  // sin^2 theta_o and phi_o: equal projected solid angle).
  const int nt = 64, np = 128;
  std::vector<double> thetas = SampledThetas(d.db.sphere);
  // And between them (issue 26: the white furnace within 2% of `gonio albedo` at unsampled
  // theta, now that AlbedoAt there is the integral of Evaluate).
  for (size_t k = 0; k + 1 < SampledThetas(d.db.sphere).size(); ++k) {
    thetas.push_back(0.5 * (SampledThetas(d.db.sphere)[k] + SampledThetas(d.db.sphere)[k + 1]));
  }
  for (const double theta : thetas) {
    const Vec3 wi = DirectionFromAngles(theta, 0);
    std::vector<double> albedo(bins, 0.0);
    for (int i = 0; i < nt; ++i) {
      const double s2 = (i + 0.5) / nt;
      for (int j = 0; j < np; ++j) {
        const double phi = 2 * kPi * (j + 0.5) / np, st = std::sqrt(s2);
        const Vec3 wo{st * std::cos(phi), st * std::sin(phi), std::sqrt(1 - s2)};
        if (!rgl.Eval(Arr(wi), Arr(wo), fr.data())) continue;
        for (int b = 0; b < bins; ++b) albedo[b] += fr[b] * kPi / (nt * np);
      }
    }
    proto::Direction in;
    in.set_theta_deg(theta);
    absl::StatusOr<storage::Albedo> a = d.query->AlbedoAt(in);
    ASSERT_TRUE(a.ok());
    double worst = 0;
    for (int b = 0; b < bins; ++b) {
      worst = std::max(worst, std::abs(albedo[b] - a->reflectance[b]) / a->reflectance[b]);
    }
    std::printf("%s: theta %g: RGL albedo %.4f vs gonio albedo %.4f (bin 0); worst bin %.2f%%\n",
                name.c_str(), theta, albedo[0], a->reflectance[0], 100 * worst);
    EXPECT_LT(worst, 0.02) << name << " theta " << theta;
  }
}

TEST(Export, RglRoundTripRoughInterfaceAndPaint) {
  TempDir dir;
  const std::vector<std::string> plan = {"--theta", "0,15,30,45,60", "--wavelengths", "4"};
  std::vector<std::string> rough = plan, paint = plan;
  rough.insert(rough.end(), {"--rays", "20000"});
  paint.insert(paint.end(), {"--rays", "40000"});  // its diffuse noise is what the grid sees
  RglRoundTrip("rough-interface-3", Trace(dir, "rough-interface-3", rough), dir);
  RglRoundTrip("paint-rough-3", Trace(dir, "paint-rough-3", paint), dir);
}

// MERL on a glossy, coloured BRDF (issue 26): paint-rough-3 (a blue body under a rough clear
// top) written as MERL and read back by the published indexing (readers.h) at random pairs
// inside the sampled range, against eval's spectrum taken to linear sRGB the way the format
// holds it. Per pair in the lobe and the body (green above 5% of its largest), each channel's
// error in units of the pair's largest channel: median within 3%, and each channel's sum within
// 3% of the largest channels' sum. A linear theta_h
// index instead of MERL's square root, or red and blue swapped, fails. Out-of-gamut channels
// are written as 0 (a negative entry reads as "no data": 92% of the pairs did before).
TEST(Export, MerlOfAGlossyColouredPaintReadsBackAsEval) {
  TempDir dir;
  const Db d = Trace(dir, "paint-rough-3",
                     {"--theta", "0,15,30,45,60", "--rays", "20000", "--wavelengths", "10"});
  const std::string merl = dir.File("p.binary");
  ASSERT_TRUE(exports::Export(d.db, *d.query, exports::Format::kMerl, {}, merl).ok());
  const std::string bytes = testing::ReadAll(merl);
  absl::StatusOr<std::vector<client::Xyz>> weights = exports::internal::XyzWeights(d.db.sphere);
  ASSERT_TRUE(weights.ok()) << weights.status();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<std::array<double, 3>> got, want;
  std::vector<double> f(d.query->bins());
  for (int k = 0; k < 6000; ++k) {
    const Vec3 wi = DirectionFromAngles(60 * u(rng), 360 * u(rng));
    const Vec3 wo = DirectionFromAngles(80 * u(rng), 360 * u(rng));
    double rgb[3];
    if (!testing::MerlLookup(bytes, Arr(wi), Arr(wo), rgb)) continue;
    ASSERT_TRUE(d.query->Evaluate(wi, wo, f.data()).ok());
    const client::Rgb e = client::XyzToLinearSrgb(exports::internal::ToXyz(*weights, f.data()));
    got.push_back({rgb[0], rgb[1], rgb[2]});
    want.push_back({std::max(0.0, e.r), std::max(0.0, e.g), std::max(0.0, e.b)});
  }
  ASSERT_GT(got.size(), 4000u);
  double top = 0;
  for (const auto& w : want) top = std::max(top, w[1]);
  // Errors in units of the pair's largest channel (a clipped, out-of-gamut red is near 0 alone).
  for (int c = 0; c < 3; ++c) {
    std::vector<double> rel;
    double sg = 0, sw = 0, green = 0;
    for (size_t k = 0; k < got.size(); ++k) {
      if (!(want[k][1] > 0.05 * top)) continue;
      const double unit = std::max({want[k][0], want[k][1], want[k][2]});
      rel.push_back(std::abs(got[k][size_t(c)] - want[k][size_t(c)]) / unit);
      sg += got[k][size_t(c)];
      sw += want[k][size_t(c)];
      green += unit;
    }
    ASSERT_GT(rel.size(), 1000u) << c;
    std::sort(rel.begin(), rel.end());
    const double median = rel[rel.size() / 2];
    std::printf(
        "MERL paint-rough-3 channel %d: %zu pairs, median |error| / largest %.2f%%, sums "
        "%.4f vs %.4f (%+.2f%% of the largest's)\n",
        c, rel.size(), 100 * median, sg, sw, 100 * (sg - sw) / green);
    EXPECT_LT(median, 0.03) << "channel " << c;
    EXPECT_LT(std::abs(sg - sw) / green, 0.03) << "channel " << c;
  }
}

TEST(Export, MerlKlemsAndCsvOfALambertian) {
  TempDir dir;
  const Db d =
      Trace(dir, Lambertian(dir),
            {"--theta", "0,30,60,80", "--phi", "30", "--rays", "100000", "--wavelengths", "4"});
  // (phi 30: at phi 0, Tr is symmetric and a CSV writer applying it the wrong way round would
  // go unseen.)
  // MERL: the size, then 0.5 / pi in every channel.
  const std::string merl = dir.File("l.binary");
  ASSERT_TRUE(exports::Export(d.db, *d.query, exports::Format::kMerl, {}, merl).ok());
  const std::string bytes = testing::ReadAll(merl);
  ASSERT_EQ(bytes.size(), 3u * 4 + 90u * 90 * 180 * 3 * 8);
  int32_t dims[3];
  std::memcpy(dims, bytes.data(), 12);
  EXPECT_EQ(dims[0], 90);
  EXPECT_EQ(dims[1], 90);
  EXPECT_EQ(dims[2], 180);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  double sum[3] = {0, 0, 0}, worst = 0;
  int n = 0;
  for (int k = 0; k < 4000; ++k) {
    const Vec3 wi = DirectionFromAngles(80 * u(rng), 360 * u(rng));
    const Vec3 wo = DirectionFromAngles(80 * u(rng), 360 * u(rng));
    double rgb[3];
    if (!testing::MerlLookup(bytes, Arr(wi), Arr(wo), rgb)) continue;
    for (int c = 0; c < 3; ++c) {
      sum[c] += rgb[c];
      worst = std::max(worst, std::abs(rgb[c] * kPi / 0.5 - 1));
    }
    ++n;
  }
  ASSERT_GT(n, 3000);
  for (int c = 0; c < 3; ++c) {
    const double mean = sum[c] / n;
    std::printf("MERL channel %d: mean %.5f over %d pairs, 0.5/pi = %.5f (%.2f%%)\n", c, mean, n,
                0.5 / kPi, 100 * (mean * kPi / 0.5 - 1));
    EXPECT_NEAR(mean * kPi / 0.5, 1.0, 0.01) << "channel " << c;
  }
  std::printf("MERL: largest single-entry deviation %.2f%% (Monte Carlo noise of the cells)\n",
              100 * worst);
  EXPECT_LT(worst, 0.35);  // a few cells of the 100000-ray trace; the means above are the check

  // Klems: the Visible reflection block sums to 0.5 for every incident patch.
  const std::string xml = dir.File("l.xml");
  ASSERT_TRUE(exports::Export(d.db, *d.query, exports::Format::kKlems, {}, xml).ok());
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_file(xml.c_str()));
  const pugi::xml_node layer = doc.child("WindowElement").child("Optical").child("Layer");
  std::vector<double> lambda;  // projected solid angles from the file's own basis
  for (pugi::xml_node b :
       layer.child("DataDefinition").child("AngleBasis").children("AngleBasisBlock")) {
    const double lo = b.child("ThetaBounds").child("LowerTheta").text().as_double();
    const double hi = b.child("ThetaBounds").child("UpperTheta").text().as_double();
    const int nphi = b.child("nPhis").text().as_int();
    for (int k = 0; k < nphi; ++k) {
      lambda.push_back(
          kPi * (std::pow(std::sin(Radians(hi)), 2) - std::pow(std::sin(Radians(lo)), 2)) / nphi);
    }
  }
  ASSERT_EQ(lambda.size(), 145u);
  int blocks = 0;
  for (pugi::xml_node wd : layer.children("WavelengthData")) {
    const pugi::xml_node wdb = wd.child("WavelengthDataBlock");
    std::stringstream ss(wdb.child("ScatteringData").text().get());
    std::vector<double> v;
    std::string tok;
    while (std::getline(ss, tok, ',')) {
      if (tok.find_first_not_of(" \n\t") != std::string::npos) v.push_back(std::stod(tok));
    }
    ASSERT_EQ(v.size(), 145u * 145u) << wd.child("Wavelength").text().get();
    ++blocks;
    if (std::string(wd.child("Wavelength").text().get()) != "Visible" ||
        std::string(wdb.child("WavelengthDataDirection").text().get()) != "Reflection Front") {
      continue;
    }
    double worst_sum = 0, worst_entry = 0, mean_entry = 0;
    for (int i = 0; i < 145; ++i) {
      double s = 0;
      for (int j = 0; j < 145; ++j) {
        s += v[j * 145 + i] * lambda[j];  // rows: outgoing
        worst_entry = std::max(worst_entry, std::abs(v[j * 145 + i] * kPi / 0.5 - 1));
        mean_entry += v[j * 145 + i] / (145.0 * 145.0);
      }
      worst_sum = std::max(worst_sum, std::abs(s / 0.5 - 1));
    }
    std::printf("Klems: hemispherical sums of the Y block within %.3f%% of 0.5 (145 patches)\n",
                100 * worst_sum);
    EXPECT_LT(worst_sum, 0.01);
    // The sums are made the query's albedo; how each row divides among the patches is the
    // writer's own estimate, and for a Lambertian every entry is 0.5/pi: this is what catches a
    // wrong patch geometry or projected solid angle.
    std::printf("Klems: entries' mean %.5f (0.5/pi = %.5f), largest deviation %.2f%%\n", mean_entry,
                0.5 / kPi, 100 * worst_entry);
    EXPECT_NEAR(mean_entry * kPi / 0.5, 1.0, 0.01);
    EXPECT_LT(worst_entry, 0.3);  // 14.9% seen: Monte Carlo noise of the draws per patch
  }
  // Solar, Visible, CIE-X, CIE-Z of an opaque reflector, each front and back.
  EXPECT_EQ(blocks, 8);

  // CSV of the same: every record above the horizon, each bin (CsvRoundTrip counts them). The
  // subdivision tests a uniform BRDF, so a Lambertian's cells stay large: at least a row per
  // sampled angle and bin, not the hundreds of small cells a flux-density test used to make.
  int transmitted = 0;
  EXPECT_GE(CsvRoundTrip(dir, d, &transmitted), 4 * 4);
  EXPECT_EQ(transmitted, 0);
}

TEST(Export, KlemsGlassPaneTransmitsStraightThrough) {
  TempDir dir;
  const Db d =
      Trace(dir, "glass-pane", {"--theta", "0,30,60", "--rays", "4000", "--wavelengths", "2"});
  const std::string xml = dir.File("g.xml");
  ASSERT_TRUE(exports::Export(d.db, *d.query, exports::Format::kKlems, {}, xml).ok());
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_file(xml.c_str()));
  const pugi::xml_node layer = doc.child("WindowElement").child("Optical").child("Layer");
  std::vector<double> lambda, theta_c;
  for (pugi::xml_node b :
       layer.child("DataDefinition").child("AngleBasis").children("AngleBasisBlock")) {
    const double lo = b.child("ThetaBounds").child("LowerTheta").text().as_double();
    const double hi = b.child("ThetaBounds").child("UpperTheta").text().as_double();
    const int nphi = b.child("nPhis").text().as_int();
    for (int k = 0; k < nphi; ++k) {
      lambda.push_back(
          kPi * (std::pow(std::sin(Radians(hi)), 2) - std::pow(std::sin(Radians(lo)), 2)) / nphi);
      theta_c.push_back(b.child("Theta").text().as_double());
    }
  }
  bool found = false;
  for (pugi::xml_node wd : layer.children("WavelengthData")) {
    const pugi::xml_node wdb = wd.child("WavelengthDataBlock");
    if (std::string(wd.child("Wavelength").text().get()) != "Visible" ||
        std::string(wdb.child("WavelengthDataDirection").text().get()) != "Transmission Front") {
      continue;
    }
    found = true;
    std::stringstream ss(wdb.child("ScatteringData").text().get());
    std::vector<double> v;
    std::string tok;
    while (std::getline(ss, tok, ',')) {
      if (tok.find_first_not_of(" \n\t") != std::string::npos) v.push_back(std::stod(tok));
    }
    ASSERT_EQ(v.size(), 145u * 145u);
    int checked = 0;
    for (int i = 0; i < 145; ++i) {
      if (theta_c[i] > 60) continue;  // inside the sampled range
      proto::Direction in;
      in.set_theta_deg(theta_c[i]);
      absl::StatusOr<storage::Albedo> a = d.query->AlbedoAt(in);
      ASSERT_TRUE(a.ok());
      const double tau = 0.5 * (a->transmittance[0] + a->transmittance[1]);  // flat in lambda
      double total = 0;
      for (int j = 0; j < 145; ++j) total += v[j * 145 + i] * lambda[j];
      const double diagonal = v[i * 145 + i] * lambda[i];
      EXPECT_NEAR(diagonal, tau, 0.01 * tau) << "patch " << i;
      EXPECT_GT(diagonal, 0.999 * total) << "patch " << i << ": transmission off the diagonal";
      ++checked;
    }
    std::printf("Klems glass pane: %d incident patches, transmission on the diagonal\n", checked);
    EXPECT_GT(checked, 100);
  }
  EXPECT_TRUE(found);
}

// Returns the rows read back (and the transmitted ones in *transmitted_rows).
int CsvRoundTrip(const TempDir& dir, const Db& d, int* transmitted_rows) {
  const std::string csv = dir.File("out.csv");
  EXPECT_TRUE(exports::Export(d.db, *d.query, exports::Format::kCsv, {}, csv).ok());
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("theta_i_deg,phi_i_deg,side,cell_key", 0), 0u);
  size_t records = 0;
  for (const proto::IncidentSample& s : d.db.sphere.incident()) records += s.records_size();
  int rows = 0, transmitted = 0;
  std::vector<double> f(d.query->bins());
  while (std::getline(in, line)) {
    std::vector<std::string> c;
    std::stringstream ss(line);
    std::string tok;
    while (std::getline(ss, tok, ',')) c.push_back(tok);
    EXPECT_EQ(c.size(), 12u) << line;
    if (c.size() != 12u) return 0;
    proto::Direction i;
    i.set_theta_deg(std::stod(c[0]));
    i.set_phi_deg(std::stod(c[1]));
    const Vec3 o = DirectionFromAngles(std::stod(c[5]), std::stod(c[6]));
    EXPECT_TRUE(d.query->Evaluate(i, o, f.data()).ok());
    int bin = 0;
    while (std::abs(d.query->wavelength_nm()[bin] - std::stod(c[7])) > 1e-6) ++bin;
    const double brdf = std::stod(c[8]);
    EXPECT_NEAR(brdf, f[bin], 1e-6 * std::max(1.0, std::abs(f[bin]))) << line;
    EXPECT_GE(std::stod(c[9]), 0) << line;
    // The direction is the record's cell's: Tr / Tt of its incident direction (paper 3.3) take
    // it back into the cell.
    const bool t = c[2] == "transmission";
    const storage::CaptureFrame frame = storage::CaptureFrameFor(d.db.material, i);
    const Vec3 captured = storage::ToCaptureFrame(frame.ExitTransform(t), o);
    EXPECT_TRUE(storage::CellContains(std::stoull(c[3]), captured)) << line;
    transmitted += c[2] == "transmission";
    ++rows;
  }
  // One row per bin of every record whose cell centre, taken back to the surface frame, lies on
  // its side of the horizon (csv.cpp), counted here independently.
  size_t shown = 0;
  for (const proto::IncidentSample& s : d.db.sphere.incident()) {
    const storage::CaptureFrame frame = storage::CaptureFrameFor(d.db.material, s.incident());
    for (const proto::CellRecord& r : s.records()) {
      const Vec3 c =
          frame.ExitTransform(r.transmitted()).ApplyInverse(storage::CellCenter(r.key()));
      shown += r.transmitted() ? c.z < 0 : c.z > 0;
    }
  }
  std::printf("CSV: %d rows for %zu records x %d bins (%d transmitted), %zu records shown\n", rows,
              records, d.query->bins(), transmitted, shown);
  EXPECT_GT(rows, 0);
  EXPECT_LE(size_t(rows), records * d.query->bins());
  EXPECT_EQ(size_t(rows), shown * d.query->bins());
  *transmitted_rows = transmitted;
  return rows;
}

TEST(Export, CsvMatchesTheQueryAtItsDirections) {
  TempDir dir;
  int transmitted = 0;
  // Transmitted rows (the Lambertian's many reflected cells are checked in its own test).
  const Db g =
      Trace(dir, "glass-pane", {"--theta", "0,40", "--rays", "2000", "--wavelengths", "3"});
  EXPECT_GT(CsvRoundTrip(dir, g, &transmitted), 0);
  EXPECT_GT(transmitted, 0);
}

// ---- Klems XML: colour, Solar, Back blocks, thickness (issue 26) ---------------------------

// The database's bins (equal bins over [min_nm, max_nm], DESIGN.md).
std::vector<proto::WavelengthBin> BinsOf(const proto::BrdfSphere& sphere) {
  const int n = sphere.wavelength_nm_size();
  const double w = (sphere.max_nm() - sphere.min_nm()) / n;
  std::vector<proto::WavelengthBin> bins(n);
  for (int b = 0; b < n; ++b) {
    bins[b].lo_nm = sphere.min_nm() + b * w;
    bins[b].hi_nm = bins[b].lo_nm + w;
    bins[b].center_nm = bins[b].lo_nm + 0.5 * w;
  }
  return bins;
}

// int_lo^hi g(l) dl for g a product of the CIE tables (piecewise linear between their 5 nm
// nodes, so g is piecewise quadratic): Simpson's rule between the nodes is exact.
template <typename G>
double IntegrateTables(double lo, double hi, const G& g) {
  std::vector<double> x = {lo};
  for (double nm = 5 * std::floor(lo / 5) + 5; nm < hi; nm += 5) x.push_back(nm);
  x.push_back(hi);
  double s = 0;
  for (size_t k = 0; k + 1 < x.size(); ++k) {
    const double a = x[k], b = x[k + 1];
    s += (b - a) / 6 * (g(a) + 4 * g(0.5 * (a + b)) + g(b));
  }
  return s;
}

// A spectrum's value through the Klems file's definitions: `Visible` CIE Y under D65 (Y white 1,
// client::ReflectanceToXyz); CIE-X, CIE-Z the D65 x_bar / z_bar averages, each over its own
// white (so neutral is X = Y = Z); Solar the D65-weighted mean (the source wrapBSDF names).
struct KlemsChannels {
  double x, y, z, solar;
};
KlemsChannels ChannelsOf(const std::vector<proto::WavelengthBin>& bins,
                         const std::vector<double>& r) {
  double num[3] = {0, 0, 0}, den[3] = {0, 0, 0};
  for (size_t b = 0; b < bins.size(); ++b) {
    const double lo = bins[b].lo_nm, hi = bins[b].hi_nm;
    const double wx = IntegrateTables(lo, hi, [](double l) {
      const client::ColourMatch m = client::ColourMatchAt(l);
      return m.d65 * m.x_bar;
    });
    const double wz = IntegrateTables(lo, hi, [](double l) {
      const client::ColourMatch m = client::ColourMatchAt(l);
      return m.d65 * m.z_bar;
    });
    const double ws =
        IntegrateTables(lo, hi, [](double l) { return client::ColourMatchAt(l).d65; });
    num[0] += wx * r[b];
    den[0] += wx;
    num[1] += wz * r[b];
    den[1] += wz;
    num[2] += ws * r[b];
    den[2] += ws;
  }
  absl::StatusOr<client::Xyz> xyz = client::ReflectanceToXyz(bins, r);
  EXPECT_TRUE(xyz.ok()) << xyz.status();
  return {num[0] / den[0], xyz->y / 100, num[1] / den[1], num[2] / den[2]};
}

std::string SlopedLambertian(const TempDir& dir) {
  return dir.Write("sloped.textproto",
                   "name: \"lambertian-sloped\"\n"
                   "backing { kind: LAMBERTIAN reflectance { wavelength_nm: 400 wavelength_nm: 700 "
                   "value: 0.1 value: 0.8 } }\n");
}

TEST(Export, KlemsFlatSpectrumIsNeutralAndEveryBandSumsToTheAlbedo) {
  TempDir dir;
  const std::vector<std::string> plan = {"--theta", "0,30,60,80",    "--rays",
                                         "20000",   "--wavelengths", "8"};
  // 1. A flat spectrum: X = Y = Z = Solar in every entry of every block.
  const Db flat = Trace(dir, Lambertian(dir), plan);
  {
    proto::Direction in;
    in.set_theta_deg(30);
    absl::StatusOr<storage::Albedo> a = flat.query->AlbedoAt(in);
    ASSERT_TRUE(a.ok());
    for (double r : a->reflectance) {
      ASSERT_NEAR(r, a->reflectance[0], 1e-12) << "the Lambertian's spectrum is not flat";
    }
  }
  const std::string xml = dir.File("flat.xml");
  ASSERT_TRUE(exports::Export(flat.db, *flat.query, exports::Format::kKlems, {}, xml).ok());
  const testing::KlemsFile k = testing::ReadKlems(xml);
  ASSERT_TRUE(k.error.empty()) << k.error;
  ASSERT_EQ(k.lambda.size(), 145u);
  double worst_x = 0, worst_z = 0, worst_solar = 0;
  int blocks = 0;
  for (const char* dir_label : {"Reflection Front", "Reflection Back"}) {
    for (const char* w : {"Visible", "CIE-X", "CIE-Z", "Solar"}) {
      ASSERT_TRUE(k.Has(w, dir_label)) << w << " " << dir_label;
      EXPECT_EQ(k.data_type.at({w, dir_label}), "BTDF") << "wrapBSDF's label for every block";
      ++blocks;
    }
    const std::vector<double>& y = k.At("Visible", dir_label);
    const std::vector<double>& x = k.At("CIE-X", dir_label);
    const std::vector<double>& z = k.At("CIE-Z", dir_label);
    const std::vector<double>& solar = k.At("Solar", dir_label);
    for (size_t e = 0; e < y.size(); ++e) {
      const double scale = std::max(y[e], 1e-12);
      worst_x = std::max(worst_x, std::abs(x[e] - y[e]) / scale);
      worst_z = std::max(worst_z, std::abs(z[e] - y[e]) / scale);
      worst_solar = std::max(worst_solar, std::abs(solar[e] - y[e]) / scale);
    }
  }
  EXPECT_EQ(blocks, 8);
  EXPECT_FALSE(k.Has("Visible", "Transmission Front")) << "an opaque reflector transmits nothing";
  std::printf(
      "Klems flat spectrum: largest |X - Y| / Y %.2e, |Z - Y| / Y %.2e, |Solar - Y| / Y %.2e "
      "(145 x 145 entries, front and back)\n",
      worst_x, worst_z, worst_solar);
  EXPECT_LT(worst_x, 1e-6);
  EXPECT_LT(worst_z, 1e-6);
  EXPECT_LT(worst_solar, 1e-6);

  // 2. A sloped spectrum (0.1 at 400 nm to 0.8 at 700): each band's hemispherical sum per
  // incident patch is that band's value of the query's albedo spectrum at the patch centre.
  const Db sloped = Trace(dir, SlopedLambertian(dir), plan);
  const std::string xml2 = dir.File("sloped.xml");
  ASSERT_TRUE(exports::Export(sloped.db, *sloped.query, exports::Format::kKlems, {}, xml2).ok());
  const testing::KlemsFile s = testing::ReadKlems(xml2);
  ASSERT_TRUE(s.error.empty()) << s.error;
  const std::vector<proto::WavelengthBin> bins = BinsOf(sloped.db.sphere);
  double worst[4] = {0, 0, 0, 0};
  int checked = 0;
  for (int i = 0; i < 145; ++i) {
    if (s.theta_c[i] > 80) continue;  // inside the sampled range
    const int b = s.band[i];
    proto::Direction in;
    in.set_theta_deg(s.theta_c[i]);
    in.set_phi_deg((i - s.band_first[b]) * 360.0 / s.band_size[b]);
    absl::StatusOr<storage::Albedo> a = sloped.query->AlbedoAt(in);
    ASSERT_TRUE(a.ok());
    const KlemsChannels want = ChannelsOf(bins, a->reflectance);
    const double got[4] = {s.HemisphericalSum(s.At("CIE-X", "Reflection Front"), i),
                           s.HemisphericalSum(s.At("Visible", "Reflection Front"), i),
                           s.HemisphericalSum(s.At("CIE-Z", "Reflection Front"), i),
                           s.HemisphericalSum(s.At("Solar", "Reflection Front"), i)};
    const double expect[4] = {want.x, want.y, want.z, want.solar};
    for (int c = 0; c < 4; ++c) {
      worst[c] = std::max(worst[c], std::abs(got[c] / expect[c] - 1));
    }
    if (i == 0) {
      std::printf(
          "Klems sloped spectrum, normal incidence: X %.5f Y %.5f Z %.5f Solar %.5f (albedo "
          "through the bands' definitions: %.5f %.5f %.5f %.5f)\n",
          got[0], got[1], got[2], got[3], want.x, want.y, want.z, want.solar);
    }
    ++checked;
  }
  std::printf(
      "Klems sloped spectrum: %d incident patches, hemispherical sums vs the albedo, largest "
      "relative error X %.2e Y %.2e Z %.2e Solar %.2e\n",
      checked, worst[0], worst[1], worst[2], worst[3]);
  EXPECT_GT(checked, 130);
  // 4e-9 seen: the file's 8 printed digits.
  for (int c = 0; c < 4; ++c) EXPECT_LT(worst[c], 2e-8) << "channel " << c;
  // The colour is not neutral, and Solar (D65 mean) is not Y.
  EXPECT_GT(std::abs(s.HemisphericalSum(s.At("CIE-Z", "Reflection Front"), 0) /
                         s.HemisphericalSum(s.At("Visible", "Reflection Front"), 0) -
                     1),
            0.1);
  // Reflection Back: the front block (the documented assumption for a front-only database).
  EXPECT_EQ(s.At("Visible", "Reflection Back"), s.At("Visible", "Reflection Front"));
  EXPECT_EQ(s.thickness_m, 0.0) << "a bare backing has no layers, so no thickness";
}

TEST(Export, KlemsGlassPaneBackBlocksAndThickness) {
  TempDir dir;
  const Db d =
      Trace(dir, "glass-pane", {"--theta", "0,30,60", "--rays", "4000", "--wavelengths", "2"});
  const std::string xml = dir.File("g.xml");
  ASSERT_TRUE(exports::Export(d.db, *d.query, exports::Format::kKlems, {}, xml).ok());
  const testing::KlemsFile k = testing::ReadKlems(xml);
  ASSERT_TRUE(k.error.empty()) << k.error;
  EXPECT_EQ(k.thickness_unit, "meter");
  EXPECT_NEAR(k.thickness_m, 0.003, 1e-12) << "the preset's 3000 um layer";
  for (const char* w : {"Solar", "Visible", "CIE-X", "CIE-Z"}) {
    for (const char* dir_label :
         {"Transmission Front", "Transmission Back", "Reflection Front", "Reflection Back"}) {
      ASSERT_TRUE(k.Has(w, dir_label)) << w << " " << dir_label;
      EXPECT_EQ(k.data_type.at({w, dir_label}), "BTDF");
    }
    // Transmission Back by reciprocity: T_back(in a, out b) = T_front(in rot b, out rot a),
    // where the front's incident patch rot b is inside the sampled range (0 to 60 here); 0 (no
    // data) where it is beyond.
    const std::vector<double>& tf = k.At(w, "Transmission Front");
    const std::vector<double>& tb = k.At(w, "Transmission Back");
    for (int a = 0; a < 145; ++a) {
      for (int b = 0; b < 145; ++b) {
        const double want = k.theta_c[k.Rotated180(b)] > 60
                                ? 0.0
                                : tf[size_t(k.Rotated180(a)) * 145 + k.Rotated180(b)];
        ASSERT_EQ(tb[size_t(b) * 145 + a], want) << w << " in " << a << " out " << b;
      }
    }
  }
  // A clear pane seen from the back also transmits straight through: the diagonal holds it.
  const std::vector<double>& tb = k.At("Visible", "Transmission Back");
  int checked = 0;
  for (int a = 0; a < 145; ++a) {
    EXPECT_LE(k.HemisphericalSum(tb, a), 1.0) << "back transmittance of patch " << a;
    if (k.theta_c[a] > 60) continue;
    proto::Direction in;
    in.set_theta_deg(k.theta_c[a]);
    absl::StatusOr<storage::Albedo> al = d.query->AlbedoAt(in);
    ASSERT_TRUE(al.ok());
    const double tau = 0.5 * (al->transmittance[0] + al->transmittance[1]);
    EXPECT_NEAR(tb[size_t(a) * 145 + a] * k.lambda[a], tau, 0.01 * tau) << "patch " << a;
    EXPECT_GT(tb[size_t(a) * 145 + a] * k.lambda[a], 0.999 * k.HemisphericalSum(tb, a));
    ++checked;
  }
  EXPECT_GT(checked, 100);
  std::printf(
      "Klems glass pane: Back blocks by reciprocity, %d patches straight through, "
      "thickness %g m\n",
      checked, k.thickness_m);
}

// ---- RGL, RGB variant (issue 26) ------------------------------------------------------------

TEST(Export, RglRgbVariantIsTheLinearSrgbOfTheSpectra) {
  TempDir dir;
  const std::vector<std::string> plan = {"--theta", "0,30,60,80",    "--rays",
                                         "20000",   "--wavelengths", "8"};
  for (const bool flat : {true, false}) {
    const Db d = Trace(dir, flat ? Lambertian(dir) : SlopedLambertian(dir), plan);
    const std::string spectral = dir.File(flat ? "f.bsdf" : "s.bsdf");
    const std::string rgb_path = dir.File(flat ? "f_rgb.bsdf" : "s_rgb.bsdf");
    ASSERT_TRUE(exports::Export(d.db, *d.query, exports::Format::kRgl, {}, spectral).ok());
    ASSERT_TRUE(exports::Export(d.db, *d.query, exports::Format::kRglRgb, {}, rgb_path).ok());
    const std::map<std::string, testing::Tensor> ts = testing::ReadTensorFile(spectral);
    const std::map<std::string, testing::Tensor> tr = testing::ReadTensorFile(rgb_path);
    // What Mitsuba 3's RGB variants look for: `rgb` [phi_i, theta_i, 3, H, W], and no
    // `wavelengths` (whose presence makes it a spectral-variant file).
    ASSERT_TRUE(tr.count("rgb"));
    EXPECT_FALSE(tr.count("wavelengths"));
    EXPECT_FALSE(tr.count("spectra"));
    const testing::Tensor& rgb = tr.at("rgb");
    const testing::Tensor& spectra = ts.at("spectra");
    ASSERT_EQ(rgb.dtype, 10);
    ASSERT_EQ(rgb.shape.size(), 5u);
    EXPECT_EQ(rgb.shape[0], 1u);
    EXPECT_EQ(rgb.shape[1], tr.at("theta_i").shape[0]);
    EXPECT_EQ(rgb.shape[2], 3u);
    EXPECT_EQ(rgb.shape[3], spectra.shape[3]);
    EXPECT_EQ(rgb.shape[4], spectra.shape[4]);
    for (const char* f : {"vndf", "luminance", "ndf", "sigma", "theta_i", "phi_i"}) {
      EXPECT_EQ(tr.at(f).f, ts.at(f).f) << f << ": the same parameterisation as the spectral file";
    }
    // rgb entry by entry against the linear sRGB of the spectral file's entry, through the
    // colour library's CIE tables and the sRGB matrix, white-balanced so the bins' flat 1 is
    // (1, 1, 1).
    const std::vector<proto::WavelengthBin> bins = BinsOf(d.db.sphere);
    const size_t nb = spectra.shape[2], cells = spectra.shape[3] * spectra.shape[4];
    const size_t slices = spectra.shape[0] * spectra.shape[1];
    absl::StatusOr<client::Xyz> white_xyz =
        client::ReflectanceToXyz(bins, std::vector<double>(nb, 1.0));
    ASSERT_TRUE(white_xyz.ok());
    const client::Rgb white =
        client::XyzToLinearSrgb({white_xyz->x / 100, white_xyz->y / 100, white_xyz->z / 100});
    double worst = 0, worst_grey = 0, peak = 0;
    std::vector<double> r(nb);
    for (size_t sl = 0; sl < slices; ++sl) {
      for (size_t c = 0; c < cells; c += 7) {  // a sample of the entries
        for (size_t b = 0; b < nb; ++b) r[b] = spectra.f[(sl * nb + b) * cells + c];
        absl::StatusOr<client::Xyz> xyz = client::ReflectanceToXyz(bins, r);
        ASSERT_TRUE(xyz.ok());
        const client::Rgb want =
            client::XyzToLinearSrgb({xyz->x / 100, xyz->y / 100, xyz->z / 100});
        const double w[3] = {want.r / white.r, want.g / white.g, want.b / white.b};
        const float* got = &rgb.f[sl * 3 * cells + c];
        for (int ch = 0; ch < 3; ++ch) {
          EXPECT_GE(got[ch * cells], 0.0f);
          peak = std::max(peak, std::abs(w[ch]));
          worst = std::max(worst, std::abs(got[ch * cells] - std::max(0.0, w[ch])));
        }
        worst_grey = std::max({worst_grey, std::abs(double(got[0]) - got[cells]),
                               std::abs(double(got[2 * cells]) - got[cells])});
      }
    }
    std::printf(
        "RGL rgb (%s): largest |rgb - sRGB(spectra)| %.2e of peak %.4f; largest |r - g|, |b - g| "
        "%.2e\n",
        flat ? "flat" : "sloped", worst, peak, worst_grey);
    EXPECT_LT(worst, 5e-7 * peak);  // 8e-8 of the peak seen: float storage
    if (flat) {
      EXPECT_LT(worst_grey, 1e-6 * peak) << "a flat spectrum is grey: r = g = b";
    } else {
      EXPECT_GT(worst_grey, 0.1 * peak) << "a sloped spectrum is coloured";
    }
    // And the reader, which takes `rgb` as three bins, returns f in each channel: a Lambertian's
    // rho / pi (0.5 / pi when flat).
    testing::RglReader reader(rgb_path);
    ASSERT_EQ(reader.bins(), 3);
    double f[3];
    ASSERT_TRUE(reader.Eval(Arr(DirectionFromAngles(30, 0)), Arr(DirectionFromAngles(40, 120)), f));
    std::printf("RGL rgb (%s): f at (30, 0) -> (40, 120): %.5f %.5f %.5f /sr\n",
                flat ? "flat" : "sloped", f[0], f[1], f[2]);
    if (flat) {
      for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(f[ch] * kPi / 0.5, 1.0, 0.05) << ch;
    } else {
      EXPECT_GT(f[0], f[1]);
      EXPECT_GT(f[1], f[2]);
    }
  }
}

}  // namespace
}  // namespace gonio
