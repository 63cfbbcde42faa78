// Polarization across rotating planes of incidence (issue 10 item 8), through the worker's own
// optics (SplitAtInterface on its lab-frame fields, fields.h): natural light reflected at
// Brewster's angle is purely s-polarized; a second Brewster reflection whose plane of incidence
// contains that field (crossed planes) extinguishes it, while parallel planes keep R_s^2; and at
// any rotation psi of the second plane the reflected power follows R_s cos^2 psi + R_p sin^2 psi.
// Swapping s and p, or a wrong basis rotation between non-coplanar surfaces, fails these.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "fields.h"
#include "inclusions.h"
#include "platelet_optics.h"
#include "platelet_stack.h"

namespace gonio::worker {
namespace {

struct RsRp {
  double s, p;
};
RsRp FresnelR(double n1, double n2, double theta) {
  const double ci = std::cos(theta), st = n1 / n2 * std::sin(theta);
  const double ct = std::sqrt(1 - st * st);
  const double rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
  const double rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
  return {rs * rs, rp * rp};
}

// The first reflection: natural light along `d0` (in the xz plane) off a surface of normal +z
// at angle theta; returns the reflected split.
InterfaceSplit FirstReflection(double n1, double n2, double theta, Vec3* d0) {
  *d0 = Vec3(std::sin(theta), 0.0, -std::cos(theta));
  Vec3 b1, b2;
  TransverseBasis(*d0, &b1, &b2);
  InterfaceSplit s;
  SplitAtInterface(*d0, Vec3(0, 0, 1), n1, n2, Scaled(b1, Complex(1, 0)), Scaled(b2, Complex(1, 0)),
                   &s);
  return s;
}

// A second surface met by the reflected ray `d1` at angle theta, its plane of incidence rotated
// by psi about d1 from the first plane (psi = 0: the same plane; 90 degrees: crossed, so that
// the first reflection's s direction lies in the second plane of incidence).
double SecondReflectionPower(const InterfaceSplit& first, double n1, double n2, double theta,
                             double psi) {
  const Vec3 d1 = first.r_dir;
  const Vec3 y(0, 1, 0);                          // the first reflection's s direction
  const Vec3 in_plane = Normalize(Cross(y, d1));  // in the first plane, normal to d1
  const Vec3 t = in_plane * std::cos(psi) + y * std::sin(psi);
  const Vec3 normal = Normalize(d1 * -std::cos(theta) + t * std::sin(theta));
  InterfaceSplit s;
  SplitAtInterface(d1, normal, n1, n2, first.r1, first.r2, &s);
  EXPECT_NEAR(-Dot(d1, normal), std::cos(theta), 1e-14);
  return FieldPower(s.r1, s.r2);
}

TEST(PolarizationTest, CrossedBrewsterReflectionsExtinguishParallelOnesKeepRsSquared) {
  const double n1 = 1.0, n2 = 1.5, brewster = std::atan(n2 / n1);
  Vec3 d0;
  const InterfaceSplit first = FirstReflection(n1, n2, brewster, &d0);
  const double p1 = FieldPower(first.r1, first.r2);
  const RsRp r = FresnelR(n1, n2, brewster);
  EXPECT_NEAR(p1, 0.5 * r.s, 1e-15);  // only s survives: half of natural light times R_s
  EXPECT_LT(r.p, 1e-30);
  // In the lab frame, the surviving field is along the first plane's s = d0 x z (here y): no
  // component in the plane of incidence (an s/p swap of the reflection would put it all there).
  const Vec3 y(0, 1, 0);
  const double along_y = std::norm(Project(first.r1, y)) + std::norm(Project(first.r2, y));
  EXPECT_NEAR(along_y / (Norm2(first.r1) + Norm2(first.r2)), 1.0, 1e-15);
  const double crossed = SecondReflectionPower(first, n1, n2, brewster, kPi / 2);
  const double parallel = SecondReflectionPower(first, n1, n2, brewster, 0.0);
  std::printf(
      "Brewster %.4f deg: first reflection %.6g; crossed planes %.3g of it, parallel "
      "%.10f (R_s %.10f)\n",
      brewster * 180 / kPi, p1, crossed / p1, parallel / p1, r.s);
  EXPECT_LE(crossed, 1e-12 * p1);
  EXPECT_NEAR(parallel, 0.5 * r.s * r.s, 1e-15);
}

TEST(PolarizationTest, RotatedPlaneOfIncidenceMixesSAndPAsMalus) {
  const double n1 = 1.0, n2 = 1.5, brewster = std::atan(n2 / n1);
  Vec3 d0;
  const InterfaceSplit first = FirstReflection(n1, n2, brewster, &d0);
  const double p1 = FieldPower(first.r1, first.r2);
  double worst = 0.0;
  for (double theta_deg : {20.0, 50.0, 75.0}) {
    const RsRp r = FresnelR(n1, n2, theta_deg * kPi / 180);
    for (double psi_deg : {15.0, 30.0, 60.0, 80.0}) {
      const double psi = psi_deg * kPi / 180;
      const double got = SecondReflectionPower(first, n1, n2, theta_deg * kPi / 180, psi) / p1;
      // The field is s at the first surface; at the second, its s share is cos^2 psi.
      const double expected =
          r.s * std::cos(psi) * std::cos(psi) + r.p * std::sin(psi) * std::sin(psi);
      EXPECT_NEAR(got, expected, 1e-13) << theta_deg << " deg, psi " << psi_deg;
      worst = std::max(worst, std::abs(got - expected));
    }
  }
  std::printf("rotated planes: max |R - (R_s cos^2 psi + R_p sin^2 psi)| = %.2g\n", worst);
}

// A tilted facet then a flat exit: a slab whose entry face is tilted about the x axis (plane of
// incidence yz) and whose exit face is flat (normal z), the ray entering along the facet's plane
// of incidence. With the exit's plane of incidence rotated against the entry's, the s and p
// powers transmitted by the entry mix at the exit exactly as the rotation of the s/p bases says:
// T = sum over entry polarizations of T_entry,e (T_s,exit cos^2 chi_e + T_p,exit sin^2 chi_e),
// chi the angle between the entry's s and the exit's s about the ray. Lossless: R + T = 1 at each
// face, per field.
TEST(PolarizationTest, TiltedFacetThenFlatExitConservesPowerPerField) {
  const double n1 = 1.0, n2 = 1.5, tilt = 25.0 * kPi / 180;
  const Vec3 facet(0.0, std::sin(tilt), std::cos(tilt));  // tilted about x
  const Vec3 d0 = Normalize(Vec3(0.3, -0.2, -1.0));       // not in the facet's plane
  Vec3 b1, b2;
  TransverseBasis(d0, &b1, &b2);
  const CVec3 e1 = Scaled(b1, Complex(1, 0)), e2 = Scaled(b2, Complex(1, 0));
  InterfaceSplit in;
  SplitAtInterface(d0, facet, n1, n2, e1, e2, &in);
  ASSERT_FALSE(in.tir);
  // Per field, power is conserved at the facet.
  EXPECT_NEAR(Norm2(in.r1) + Norm2(in.t1), 1.0, 1e-14);
  EXPECT_NEAR(Norm2(in.r2) + Norm2(in.t2), 1.0, 1e-14);
  InterfaceSplit out;
  SplitAtInterface(in.t_dir, Vec3(0, 0, 1), n2, n1, in.t1, in.t2, &out);
  ASSERT_FALSE(out.tir);
  EXPECT_NEAR(Norm2(out.r1) + Norm2(out.t1), Norm2(in.t1), 1e-14);
  EXPECT_NEAR(Norm2(out.r2) + Norm2(out.t2), Norm2(in.t2), 1e-14);
  // Closed form: natural light's s and p powers at the facet, rotated into the exit's basis.
  const double ci = -Dot(d0, facet);
  const double theta_i = std::acos(ci);
  const RsRp rf = FresnelR(n1, n2, theta_i);
  const Vec3 d1 = in.t_dir;
  const Vec3 s_in = Normalize(Cross(d1, facet));            // the entry's s, shared by d1
  const Vec3 s_out = Normalize(Cross(d1, Vec3(0, 0, -1)));  // the exit's s
  const double c2 = Dot(s_in, s_out) * Dot(s_in, s_out);
  const double theta_e = std::acos(std::abs(d1.z));
  const RsRp re = FresnelR(n2, n1, theta_e);
  const double ts_in = 1 - rf.s, tp_in = 1 - rf.p, ts_out = 1 - re.s, tp_out = 1 - re.p;
  const double expected =
      0.5 * (ts_in * (ts_out * c2 + tp_out * (1 - c2)) + tp_in * (tp_out * c2 + ts_out * (1 - c2)));
  const double got = FieldPower(out.t1, out.t2);
  std::printf("tilted facet then flat exit: T %.12f, closed form %.12f (cos^2 chi %.4f)\n", got,
              expected, c2);
  EXPECT_GT(1 - c2, 1e-3);  // the planes of incidence really differ
  EXPECT_NEAR(got, expected, 1e-13);
}

// A tilted platelet then a flat exit, through the worker's own platelet optics (PlateletTracer,
// paper 4.2) and SplitAtInterface. A platelet's faces are parallel, so its stack does not couple
// s and p (of its own plane of incidence): light that arrives purely s-polarized must be
// reflected with the stack's R_s and transmitted with T_s = 1 - R_s, and leave still purely s;
// likewise for p, with R_p. The platelet's normal is tilted out of the plane of the ray and the
// exit's normal (+z), so at the flat exit (matrix to air) the planes of incidence differ by an
// angle chi and the platelet's s light leaves with T_s,plt (T_s,exit cos^2 chi + T_p,exit
// sin^2 chi), its p light with T_p,plt (T_p,exit cos^2 chi + T_s,exit sin^2 chi). Swapping s and
// p, or a wrong rotation between the platelet's frame and the world, fails these.
TEST(PolarizationTest, TiltedPlateletPassesSAndPSeparatelyThenFlatExitMixesThem) {
  const double n0 = 1.3, nc = 2.3, nmica = 1.58, dc_nm = 310.0 / 2.3, dm_nm = 200.0;
  PlateletInclusion plt;
  plt.center = Vec3(0, 0, 0);
  plt.n = Normalize(Vec3(std::tan(Radians(15.0)), std::tan(Radians(-20.0)), 1.0));
  plt.u = Normalize(Cross(plt.n, Vec3(1, 0, 0)));
  plt.v = Cross(plt.n, plt.u);
  plt.half_width = 50.0;
  const double t_um = (2 * dc_nm + dm_nm) / 1000.0;
  plt.z[0] = -0.5 * t_um;
  plt.z[1] = plt.z[0] + dc_nm / 1000.0;
  plt.z[2] = plt.z[1] + dm_nm / 1000.0;
  plt.z[3] = 0.5 * t_um;
  const PlateletIndices indices{n0, nc, nmica};
  std::vector<SigmaBin> bins;
  for (int b = 0; b < 20; ++b) bins.push_back({1.0 / (400.0 + 20 * b), 1.0 / (380.0 + 20 * b)});
  const std::vector<char> active(bins.size(), 1);
  const Vec3 d = Normalize(Vec3(0.5, 0.1, -1.0));  // in the matrix, downwards
  const Vec3 entry = plt.center + plt.n * plt.z[3];
  const double cos_i = -Dot(d, plt.n), theta = std::acos(cos_i);
  const Vec3 s_plt = Normalize(Cross(d, plt.n));  // the platelet's s (shared by every beam)
  const Vec3 p_plt = Cross(s_plt, d);             // its incident p
  // The flat exit, normal +z, matrix to air, met along d (the platelet's faces are parallel).
  const Vec3 up(0, 0, 1);
  const Vec3 s_exit = Normalize(Cross(d, up));
  const double c2 = Dot(s_plt, s_exit) * Dot(s_plt, s_exit);  // cos^2 chi
  ASSERT_GT(1 - c2, 0.05);  // the two planes of incidence really differ
  const RsRp exit = FresnelR(n0, 1.0, std::acos(-Dot(d, up)));
  double worst_r = 0, worst_sum = 0, worst_mix = 0, worst_exit = 0;
  for (bool p_pol : {false, true}) {
    const Vec3 e = p_pol ? p_plt : s_plt;
    PlateletTracer tracer(bins, 1e-14);
    Rng rng(1);
    std::vector<PlateletBeam> beams;
    const double cut = tracer.Trace(plt, indices, entry, d, Scaled(e, Complex(1, 0)),
                                    Scaled(e, Complex(1, 0)), 2, 1, active, rng, &beams);
    ASSERT_EQ(beams.size(), 2u) << "one reflected and one transmitted beam";
    const PlateletBeam& r = Dot(beams[0].dir, plt.n) > 0 ? beams[0] : beams[1];
    const PlateletBeam& t = Dot(beams[0].dir, plt.n) > 0 ? beams[1] : beams[0];
    EXPECT_NEAR(Length(t.dir - d), 0.0, 1e-12);
    EXPECT_LT(cut, 1e-9);
    // The transmitted beam stays in the polarization it came in: no share in the other one.
    const Vec3 other = p_pol ? s_plt : Cross(s_plt, t.dir);
    const Vec3 same = p_pol ? Cross(s_plt, t.dir) : s_plt;
    const double mix = (std::norm(Project(t.e1, other)) + std::norm(Project(t.e2, other))) /
                       (Norm2(t.e1) + Norm2(t.e2));
    EXPECT_LT(mix, 1e-24) << (p_pol ? "p" : "s");
    worst_mix = std::max(worst_mix, mix);
    EXPECT_NEAR(std::norm(Project(t.e1, same)) + std::norm(Project(t.e2, same)), 2.0, 1e-12);
    for (size_t b = 0; b < bins.size(); ++b) {
      // The stack's R for this polarization, averaged over the bin in wavenumber (Simpson).
      const double expected = testing::PlateletStackBinR(n0, theta, p_pol, nc, dc_nm, nmica, dm_nm,
                                                         bins[b].lo, bins[b].hi);
      // The tracer's closed form refines its nodes until a bin's average settles within 1e-8
      // (platelet_optics.cpp): 6e-10 achieved against 2000 here; R_s and R_p differ by
      // 0.02-0.4 at this angle.
      EXPECT_NEAR(r.power[b], expected, 3e-9) << (p_pol ? "p" : "s") << " bin " << b;
      worst_r = std::max(worst_r, std::abs(r.power[b] - expected));
      // Lossless, per polarization, at every node (1e-15 achieved).
      EXPECT_NEAR(r.power[b] + t.power[b] + cut, 1.0, 1e-12) << (p_pol ? "p" : "s") << " bin " << b;
      worst_sum = std::max(worst_sum, std::abs(r.power[b] + t.power[b] + cut - 1.0));
      // The flat exit: the transmitted beam's fields, scaled to its power in this bin.
      const double a = std::sqrt(t.power[b]);
      InterfaceSplit out;
      SplitAtInterface(t.dir, up, n0, 1.0, t.e1 * a, t.e2 * a, &out);
      ASSERT_FALSE(out.tir);
      const double ts = 1 - exit.s, tp = 1 - exit.p;
      const double want = t.power[b] * (p_pol ? tp * c2 + ts * (1 - c2) : ts * c2 + tp * (1 - c2));
      EXPECT_NEAR(FieldPower(out.t1, out.t2), want, 1e-13) << (p_pol ? "p" : "s") << " bin " << b;
      worst_exit = std::max(worst_exit, std::abs(FieldPower(out.t1, out.t2) - want));
    }
    std::printf("tilted platelet, %s in at %.2f deg: R(bin 0) %.5f R(bin 19) %.5f, cut %.2g\n",
                p_pol ? "p" : "s", Degrees(theta), r.power[0], r.power[19], cut);
  }
  std::printf(
      "tilted platelet then flat exit (cos^2 chi %.4f): max |R - stack R_s/R_p| %.2g, max |R + T "
      "+ cut - 1| %.2g, max other-polarization share %.2g, max |T exit - closed form| %.2g\n",
      c2, worst_r, worst_sum, worst_mix, worst_exit);
}

}  // namespace
}  // namespace gonio::worker
