// Physics: rough interfaces (paper 4.1, Figure 6). Traced with the real tracer (worker::TraceTask)
// and read back through storage's public readers (EvaluateBrdf, IncidentBrdf's cells in the
// surface frame), so the tests do not depend on the frame the capture keeps its cells in (Tr/Tt,
// paper 3.3).
//
// The rough-interface presets are a Gaussian top over a clear matrix of index 1.3 whose black
// undercoat has the matrix's index: light that enters the matrix runs down to the undercoat and is
// absorbed there, and it could only come back by meeting the top again from below, which refracted
// rays from facets of these slopes essentially never do. The reflected light is the single
// scattering of the top surface (double reflection costs a second Fresnel factor of ~2%), so the
// BRDF is the microfacet one of Walter et al. 2007 with the Beckmann distribution of the surface's
// slopes (alpha = 2 rms / l, DESIGN.md) and Smith shadowing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "gonio/storage/brdf.h"
#include "gonio/storage/incident_brdf.h"
#include "gonio/storage/sphere.h"
#include "gonio/storage/vec3.h"
#include "paint_util.h"
#include "walter.h"

namespace gonio::paints {
namespace {

constexpr double kMatrixIndex = 1.3;
constexpr double kCorrelationUm = 20.0;
constexpr double kThetaIn = 30.0;

// Walter et al. 2007 eq. 20 for the top (tests/storage/walter.h).
double WalterBrdf(const Vec3& i, const Vec3& o, double alpha) {
  return testing::WalterBrdf(i, o, alpha, kMatrixIndex);
}

proto::Direction Angles(const Vec3& d) {
  proto::Direction a;
  a.set_theta_deg(Degrees(std::acos(std::clamp(d.z, -1.0, 1.0))));
  double phi = Degrees(std::atan2(d.y, d.x));
  a.set_phi_deg(phi < 0 ? phi + 360.0 : phi);
  return a;
}

// The captured BRDF at `o`, averaged over the wavelength bins (a clear interface reflects the
// same rays in every bin).
double CapturedBrdf(const proto::BrdfSphere& sphere, const proto::Direction& in, const Vec3& o) {
  absl::StatusOr<std::vector<double>> v = storage::EvaluateBrdf(sphere, in, Angles(o));
  EXPECT_TRUE(v.ok()) << v.status();
  if (!v.ok() || v->empty()) return 0.0;
  double sum = 0;
  for (double x : *v) sum += x;
  return sum / v->size();
}

struct Traced {
  proto::SamplingPlan plan;
  proto::BrdfSphere sphere;
  proto::Direction in;
};

Traced TraceRough(const std::string& name, uint64_t rays) {
  Traced t;
  absl::StatusOr<proto::Material> m = Preset(name);
  EXPECT_TRUE(m.ok()) << name << ": " << m.status();
  if (!m.ok()) return t;
  t.plan = OnePlan(kThetaIn, rays, 1);
  t.in = proto::IncidentDirections(t.plan).at(0);
  const double start = Now();
  absl::StatusOr<proto::CaptureTree> tree = Trace(*m, t.plan);
  EXPECT_TRUE(tree.ok()) << name << ": " << tree.status();
  if (!tree.ok()) return t;
  std::printf("%s: %llu rays at theta %.0f in %.1f s, %d records, reflected %.5f\n", name.c_str(),
              static_cast<unsigned long long>(rays), kThetaIn, SecondsSince(start),
              tree->records_size(), tree->energy().reflected(0));
  absl::StatusOr<proto::BrdfSphere> sphere = SphereOf(*m, t.plan, *tree);
  EXPECT_TRUE(sphere.ok()) << sphere.status();
  if (sphere.ok()) t.sphere = *sphere;
  return t;
}

// Angular second moment of the reflected lobe about the mirror direction,
//   <psi^2> = int f cos(theta) psi^2 dw / int f cos(theta) dw
// over the upper hemisphere, on a 1 x 2 degree (theta, phi) midpoint grid.
double LobeSecondMoment(const Traced& t) {
  const Vec3 mirror = DirectionFromAngles(kThetaIn, 180.0);
  double num = 0, den = 0;
  for (int it = 0; it < 90; ++it) {
    const double theta = it + 0.5;
    for (int ip = 0; ip < 180; ++ip) {
      const Vec3 o = DirectionFromAngles(theta, 2.0 * ip + 1.0);
      const double w = CapturedBrdf(t.sphere, t.in, o) * o.z * std::sin(Radians(theta));
      const double psi = std::acos(std::clamp(Dot(o, mirror), -1.0, 1.0));
      num += w * psi * psi;
      den += w;
    }
  }
  return den > 0 ? num / den : 0.0;
}

double WalterCellAverage(const storage::SphericalPolygon& p, const Vec3& i, double alpha);

// The lobe's angular second moment about the mirror direction over the capture's own cells,
//   <psi^2> = sum_k f_k P_k psi_k^2 / sum_k f_k P_k
// (psi_k the angle of cell k's centre from the mirror, P_k its projected solid angle), for the
// captured BRDF and for Walter's averaged over each cell as eq. 9 averages the capture, so that
// the two differ only by what the cells hold.
struct CellMoments {
  double captured = 0, walter = 0;
};
CellMoments LobeCellMoments(const Traced& t, double alpha) {
  CellMoments out;
  absl::StatusOr<storage::IncidentBrdf> brdf = storage::IncidentBrdf::Create(t.sphere, t.in);
  EXPECT_TRUE(brdf.ok()) << brdf.status();
  if (!brdf.ok()) return out;
  const Vec3 i = DirectionFromAngles(kThetaIn, 0.0), mirror = DirectionFromAngles(kThetaIn, 180.0);
  double num[2] = {0, 0}, den[2] = {0, 0};
  for (const storage::IncidentBrdf::Cell& cell : brdf->common_cells()) {
    if (cell.transmitted) continue;
    Vec3 c;
    for (int k = 0; k < cell.polygon.n; ++k) c += cell.polygon.v[k];
    const double psi = std::acos(std::clamp(Dot(Normalize(c), mirror), -1.0, 1.0));
    double captured = 0;
    for (double v : cell.value) captured += v / cell.value.size();
    const double f[2] = {captured, WalterCellAverage(cell.polygon, i, alpha)};
    for (int k = 0; k < 2; ++k) {
      num[k] += f[k] * cell.projected * psi * psi;
      den[k] += f[k] * cell.projected;
    }
  }
  out.captured = den[0] > 0 ? num[0] / den[0] : 0.0;
  out.walter = den[1] > 0 ? num[1] / den[1] : 0.0;
  return out;
}

// The specular lobe widens with the RMS height: for alpha = 0.15, 0.3, 0.6 the rms angle about
// the mirror comes out at about 16, 32 and 49 degrees (the capture's cells included; the widest
// clipped by the horizon). The test asks for steps of 30% and 20%, far above the noise of the
// moment with 4 * 10^4 rays (four seeds agree within 0.4%); and (issue 10 item 6: an ordering
// alone passes a lobe growing as sqrt(RMS)) each rms angle within 5% of Walter's over the same
// cells (alpha = 2 rms / l).
TEST(Roughness, SpecularLobeWidensMonotonicallyWithRmsHeight) {
  std::vector<double> rms_angle;
  for (const auto& [name, rms] : std::vector<std::pair<std::string, double>>{
           {"rough-interface-1.5", 1.5}, {"rough-interface-3", 3.0}, {"rough-interface-6", 6.0}}) {
    const Traced t = TraceRough(name, 40000);
    const double m2 = LobeSecondMoment(t);
    rms_angle.push_back(Degrees(std::sqrt(m2)));
    const CellMoments cm = LobeCellMoments(t, 2.0 * rms / kCorrelationUm);
    const double captured = Degrees(std::sqrt(cm.captured)), walter = Degrees(std::sqrt(cm.walter));
    std::printf(
        "%s: rms angle about the mirror %.2f deg; over the cells %.2f deg, Walter alpha %.2f "
        "%.2f deg (%+.2f%%)\n",
        name.c_str(), rms_angle.back(), captured, 2.0 * rms / kCorrelationUm, walter,
        100.0 * (captured / walter - 1.0));
    EXPECT_NEAR(captured, walter, 0.05 * walter) << name;
  }
  ASSERT_EQ(rms_angle.size(), 3u);
  EXPECT_GT(rms_angle[1], 1.3 * rms_angle[0]);
  EXPECT_GT(rms_angle[2], 1.2 * rms_angle[1]);
}

// The analytic BRDF averaged over a captured cell as eq. 9 averages the capture,
//   int_cell f cos dw / int_cell cos dw,
// by midpoint quadrature over the cell's fan triangles subdivided kQuadratureLevels times.
constexpr int kQuadratureLevels = 5;  // 4^5 = 1024 triangles per fan triangle

double WalterCellAverage(const storage::SphericalPolygon& p, const Vec3& i, double alpha) {
  return testing::WalterCellAverage(p, i, alpha, kMatrixIndex, kQuadratureLevels);
}

// Issue 4: on rough-interface-3 at theta_i = 30 the reflected lobe agrees with Walter et al.'s
// Beckmann microfacet BRDF (alpha = 2 * 3 / 20 = 0.3) within 15% wherever that BRDF is above 10%
// of its peak. The capture's cells are storage::IncidentBrdf's common cells, taken back to the
// surface frame and clipped to the hemisphere (so the test does not depend on the frame the
// capture keeps its cells in); over each, the analytic BRDF is averaged as eq. 9 averages the
// capture. Cells whose analytic average is above 10% of the peak are compared in groups (by where
// their centres lie about the mirror direction: rings kRing wide, kSectors sectors), as the
// flux-weighted mean over whole cells, sum f_k P_k / sum P_k (P_k projected solid angles). Each
// group holds at least ~1000 of the 1.6 * 10^6 exits (printed as n; checked against 1000): its
// relative standard error is at most 1/sqrt(1000) = 3.2%, so 15% is ~5 sigma.
//
// Near the horizon the capture's cells are large and few (the forward band beyond kGrazingDeg
// from the normal holds ~10), and the rings about the mirror would cut them into groups of one or
// two cells with too few exits, so that band is one group of its own, with the same 15% bound;
// its cells are printed one by one. It is where the model is weakest: Walter's BRDF is single
// scattering, and light that one facet sends towards the horizon and another masks (1 - G1 = 36%
// at 85 degrees) is dropped, while the traced surface reflects it again at grazing incidence
// (Fresnel 20-50%), so the capture tends to be brighter there (the band by ~6%; single cells
// differ from the model by -4% to +23%).
constexpr double kGrazingDeg = 80.0;
constexpr double kRing = 10.0;  // degrees
constexpr int kSectors = 8;

struct Group {
  double captured = 0, walter = 0, projected = 0, n = 0;
  int cells = 0;
};

TEST(Roughness, RoughInterfaceLobeMatchesWalterBeckmann) {
  const double alpha = 2.0 * 3.0 / kCorrelationUm;
  const uint64_t rays = 1600000;
  const Traced t = TraceRough("rough-interface-3", rays);
  ASSERT_GT(t.sphere.incident_size(), 0);
  absl::StatusOr<storage::IncidentBrdf> brdf = storage::IncidentBrdf::Create(t.sphere, t.in);
  ASSERT_TRUE(brdf.ok()) << brdf.status();

  // The peak of the analytic BRDF: in the plane of incidence, on the mirror side.
  const Vec3 i = DirectionFromAngles(kThetaIn, 0.0);
  double peak = 0, peak_theta = 0;
  for (int a = 0; a < 8999; ++a) {
    const double f = WalterBrdf(i, DirectionFromAngles(0.01 * (a + 0.5), 180.0), alpha);
    if (f > peak) peak = f, peak_theta = 0.01 * (a + 0.5);
  }
  std::printf("Walter/Beckmann alpha %.2f: peak %.5f /sr at theta_o %.1f (mirror %.5f)\n", alpha,
              peak, peak_theta, WalterBrdf(i, DirectionFromAngles(kThetaIn, 180.0), alpha));

  const Vec3 m = DirectionFromAngles(kThetaIn, 180.0);
  const Vec3 e1 = Normalize(Cross(Vec3(0, 0, 1), m));  // horizontal, across the plane of incidence
  const Vec3 e2 = Cross(m, e1);                        // in the plane, towards the normal
  double walter_flux = 0, captured_flux = 0;
  std::vector<Group> groups(static_cast<size_t>(180.0 / kRing) * kSectors);
  Group grazing;
  for (const storage::IncidentBrdf::Cell& cell : brdf->common_cells()) {
    if (cell.transmitted) continue;
    const double walter = WalterCellAverage(cell.polygon, i, alpha);
    double captured = 0;
    for (double v : cell.value) captured += v / cell.value.size();
    walter_flux += walter * cell.projected;
    captured_flux += captured * cell.projected;
    if (walter < 0.1 * peak) continue;
    Vec3 c;
    for (int k = 0; k < cell.polygon.n; ++k) c += cell.polygon.v[k];
    c = Normalize(c);
    const double psi = Degrees(std::acos(std::clamp(Dot(c, m), -1.0, 1.0)));
    double chi = Degrees(std::atan2(Dot(c, e2), Dot(c, e1)));
    if (chi < 0) chi += 360.0;
    const int ring = static_cast<int>(psi / kRing);
    const int sector = ring == 0 ? 0 : static_cast<int>(chi / (360.0 / kSectors)) % kSectors;
    Group& g = Degrees(std::acos(c.z)) > kGrazingDeg ? grazing : groups[ring * kSectors + sector];
    g.captured += captured * cell.projected;
    g.walter += walter * cell.projected;
    g.projected += cell.projected;
    ++g.cells;
  }
  std::printf("reflected flux over the hemisphere: captured %.5f, Walter %.5f\n", captured_flux,
              walter_flux);
  int compared = 0;
  double worst = 0;
  std::printf("  psi_deg  chi_deg  cells  walter   captured  rel_err  n_exits\n");
  for (size_t k = 0; k < groups.size(); ++k) {
    const Group& g = groups[k];
    if (g.cells == 0) continue;
    ++compared;
    const double walter = g.walter / g.projected, captured = g.captured / g.projected;
    const double rel = captured / walter - 1.0;
    // Exits expected in the group: its share of the reflected flux times the rays (each incident
    // ray leaves one reflected exit of nearly equal power).
    const double n = rays * g.walter / walter_flux;
    worst = std::max(worst, std::abs(rel));
    const int ring = static_cast<int>(k) / kSectors, sector = static_cast<int>(k) % kSectors;
    std::printf("  %3.0f-%-3.0f  %3.0f-%-3.0f  %4d   %.5f  %.5f  %+6.3f  %7.0f\n", ring * kRing,
                (ring + 1) * kRing, ring == 0 ? 0.0 : sector * 360.0 / kSectors,
                ring == 0 ? 360.0 : (sector + 1) * 360.0 / kSectors, g.cells, walter, captured, rel,
                n);
    EXPECT_NEAR(captured, walter, 0.15 * walter)
        << "group psi " << ring * kRing << ", chi " << sector * 360.0 / kSectors;
    EXPECT_GT(n, 1000.0) << "too few exits for the stated margin";
  }
  std::printf("compared %d groups of cells above 10%% of the peak; max relative error %.3f\n",
              compared, worst);
  EXPECT_GT(compared, 20);
  ASSERT_GT(grazing.cells, 0);
  const double walter = grazing.walter / grazing.projected;
  const double captured = grazing.captured / grazing.projected;
  const double n = rays * grazing.walter / walter_flux;
  std::printf(
      "grazing band (theta_o > %.0f, %d cells): walter %.5f captured %.5f rel %+6.3f "
      "n %.0f\n",
      kGrazingDeg, grazing.cells, walter, captured, captured / walter - 1.0, n);
  for (const storage::IncidentBrdf::Cell& cell : brdf->common_cells()) {
    if (cell.transmitted) continue;
    Vec3 c;
    for (int k = 0; k < cell.polygon.n; ++k) c += cell.polygon.v[k];
    const proto::Direction d = Angles(Normalize(c));
    const double w = WalterCellAverage(cell.polygon, i, alpha);
    if (d.theta_deg() <= kGrazingDeg || w < 0.1 * peak) continue;
    double f = 0;
    for (double v : cell.value) f += v / cell.value.size();
    std::printf("    cell at theta %.1f phi %.1f: walter %.5f captured %.5f rel %+6.3f n %.0f\n",
                d.theta_deg(), d.phi_deg(), w, f, f / w - 1.0,
                rays * w * cell.projected / walter_flux);
  }
  EXPECT_NEAR(captured, walter, 0.15 * walter) << "grazing band";
  EXPECT_GT(n, 1000.0) << "too few exits for the stated margin";
}

}  // namespace
}  // namespace gonio::paints
