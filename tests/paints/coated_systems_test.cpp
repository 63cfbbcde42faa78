// Physics of coated systems (issue 25): a clear coat or a thin film over, or under, something
// that scatters. A stack of flat coherent layers is one optical element whoever meets it
// (worker/stack_optics.h): these tests hold the tracer to closed forms written here from the
// films' Fresnel coefficients (tests/common/thin_stack.h, Rouard's recursion) and to the energy
// ledger.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "gonio/proto/plan.h"
#include "paint_util.h"
#include "thin_stack.h"

namespace gonio::paints {
namespace {

using testing::Film;
using testing::SimpsonMean;
using testing::ThinStackRT;

constexpr double kPi = 3.14159265358979323846;
constexpr double kFilmIndex = 2.3, kFilmOpticalNm = 310.5;  // the paper's Fig. 9 blue film
const Film kFilm{kFilmIndex, kFilmOpticalNm / kFilmIndex};

double Radians(double deg) { return deg * kPi / 180.0; }

proto::Layer* AddLayer(proto::Material* m, double index, double thickness_um) {
  proto::Layer* l = m->add_layers();
  l->set_index(index);
  l->set_thickness_um(thickness_um);
  l->mutable_top()->mutable_flat();
  return l;
}

void Lambertian(proto::Material* m, double rho) {
  m->mutable_backing()->set_kind(proto::Backing::LAMBERTIAN);
  m->mutable_backing()->mutable_reflectance()->add_wavelength_nm(380);
  m->mutable_backing()->mutable_reflectance()->add_value(rho);
}

// The film-on-spacer case: [the 310.5 nm film,] a 100 um spacer of n 1.5 (or, without
// the film, a 20 um clear coat of n 1.5), a Lambertian of reflectance rho.
proto::Material OverLambertian(bool film, double rho = 0.5) {
  proto::Material m;
  if (film) AddLayer(&m, kFilm.index, kFilm.thickness_nm / 1000.0);
  AddLayer(&m, 1.5, film ? 100.0 : 20.0);
  Lambertian(&m, rho);
  return m;
}

// The rough-coat case: a Gaussian top (rms, l 20 um) over 50 um of n 1.5, the film, a
// black backing of index `below` (1.5: index-matched).
proto::Material FilmUnderRoughCoat(double rms_um, double below = 1.5) {
  proto::Material m;
  m.set_tile_width_um(1000);
  proto::Layer* coat = AddLayer(&m, 1.5, 50.0);
  coat->mutable_top()->mutable_gaussian()->set_rms_height_um(rms_um);
  coat->mutable_top()->mutable_gaussian()->set_correlation_length_um(20);
  coat->mutable_top()->mutable_gaussian()->set_seed(25);
  AddLayer(&m, kFilm.index, kFilm.thickness_nm / 1000.0);
  m.mutable_backing()->set_kind(proto::Backing::BLACK);
  m.mutable_backing()->set_index(below);
  return m;
}

struct Traced {
  proto::CaptureTree tree;
  std::vector<double> r, err;   // reflectance per bin and its stated Monte Carlo error
  std::vector<double> t, terr;  // the same for transmittance
};

// ReflectanceError's count for the transmitted records.
std::vector<double> TransmittanceError(const proto::CaptureTree& t) {
  std::vector<double> var(t.wavelength_nm_size(), 0.0);
  for (const proto::CellRecord& r : t.records()) {
    if (!r.transmitted()) continue;
    for (int b = 0; b < r.variance_size(); ++b) var[b] += r.variance(b);
  }
  for (double& v : var) v = std::sqrt(v);
  return var;
}

Traced Trace(const proto::Material& m, double theta, uint64_t rays, bool split = false,
             uint32_t task = 0) {
  proto::SamplingPlan plan = OnePlan(theta, rays, 20);
  if (split) {  // `gonio run --branching split`
    plan.set_scatter_splits(8);
    plan.set_surface_splits(false);
    plan.set_platelet_splits(1);
  }
  Traced out;
  absl::StatusOr<proto::CaptureTree> t = paints::Trace(m, plan, 2, task);
  EXPECT_TRUE(t.ok()) << t.status();
  if (!t.ok()) return out;
  out.tree = *std::move(t);
  out.r.assign(out.tree.energy().reflected().begin(), out.tree.energy().reflected().end());
  out.err = ReflectanceError(out.tree);
  out.t.assign(out.tree.energy().transmitted().begin(), out.tree.energy().transmitted().end());
  out.terr = TransmittanceError(out.tree);
  return out;
}

std::vector<proto::WavelengthBin> Bins() { return proto::WavelengthBins(OnePlan(0, 1, 20)); }

// Per bin, the sigma-average of the closed form of `films` on a spacer of index ns over a
// Lambertian of reflectance rho, met at theta (deg) from air:
//   R = R_f + T_f rho (1 - r_i) / (1 - rho r_i),  r_i = 1 - 2 int T_up(t) cos t sin t dt,
// R_f, T_f from air into the spacer, T_up from the spacer into air (zero past the critical
// angle), all for natural light: the Lambertian depolarizes, and the spacer is too thick for its
// passes to interfere.
std::vector<double> OverLambertianClosedForm(const std::vector<Film>& films, double ns, double rho,
                                             double theta) {
  std::vector<Film> up(films.rbegin(), films.rend());
  std::vector<double> out;
  for (const proto::WavelengthBin& bin : Bins()) {
    out.push_back(SimpsonMean(1.0 / bin.hi_nm, 1.0 / bin.lo_nm, 16, [&](double sigma) {
      const testing::StackRT f = ThinStackRT(1.0, ns, Radians(theta), films, sigma);
      // int_0^{pi/2} T_up cos sin dt = 1/2 int_0^{uc} T_up du, u = sin^2 t, uc = 1 / ns^2.
      const double uc = 1.0 / (ns * ns);
      const double escape =
          SimpsonMean(
              0.0, uc, 2000,
              [&](double u) {
                return ThinStackRT(ns, 1.0, std::asin(std::sqrt(std::min(u, uc))), up, sigma).T();
              }) *
          uc;
      const double ri = 1.0 - escape;
      return f.R() + f.T() * rho * (1.0 - ri) / (1.0 - rho * ri);
    }));
  }
  return out;
}

// Per bin, the flat closed form of FilmUnderRoughCoat(rms, below): the top's Fresnel (air to 1.5)
// and the film seen from the coat at the refracted angle, their passes added in power per
// polarization (the coat is 150 um of optical path deep):
//   R = sum_pol 1/2 [R_t + T_t^2 R_f / (1 - R_t R_f)].
std::vector<double> UnderCoatClosedForm(double theta, double below = 1.5) {
  const double tt = std::asin(std::sin(Radians(theta)) / 1.5);
  const testing::StackRT top = ThinStackRT(1.0, 1.5, Radians(theta), {}, 0.0);
  std::vector<double> out;
  for (const proto::WavelengthBin& bin : Bins()) {
    double f[2];
    for (int pol = 0; pol < 2; ++pol) {
      f[pol] = SimpsonMean(1.0 / bin.hi_nm, 1.0 / bin.lo_nm, 64, [&](double sigma) {
        const testing::StackRT r = ThinStackRT(1.5, below, tt, {kFilm}, sigma);
        return pol == 0 ? r.rs : r.rp;
      });
    }
    out.push_back(0.5 * (top.rs + top.ts * top.ts * f[0] / (1.0 - top.rs * f[0])) +
                  0.5 * (top.rp + top.tp * top.tp * f[1] / (1.0 - top.rp * f[1])));
  }
  return out;
}

// The film on a spacer over a Lambertian, at 0, 30 and 60 degrees, 2 x 10^5 rays: per bin within
// 3 stated standard errors of the closed form and within 5e-3. Before issue 25 the job failed
// ("the ledger sums to 1.10682"); tracing the film's members one by one into the Lambertian
// fails this test.
TEST(CoatedSystems, FilmOnASpacerOverALambertianMatchesTheClosedForm) {
  const proto::Material m = OverLambertian(true);
  for (double theta : {0.0, 30.0, 60.0}) {
    const double start = Now();
    const Traced run = Trace(m, theta, 200000);
    ASSERT_EQ(run.r.size(), 20u);
    const std::vector<double> want = OverLambertianClosedForm({kFilm}, 1.5, 0.5, theta);
    double worst = 0, worst_sigmas = 0;
    for (size_t b = 0; b < want.size(); ++b) {
      const double d = std::abs(run.r[b] - want[b]);
      EXPECT_LE(d, 3.0 * run.err[b]) << "theta " << theta << " bin " << b;
      EXPECT_LE(d, 5e-3) << "theta " << theta << " bin " << b;
      worst = std::max(worst, d);
      worst_sigmas = std::max(worst_sigmas, d / run.err[b]);
    }
    std::printf(
        "film on a spacer over a Lambertian, theta %2.0f: %.1f s; R(390) %.4f (closed form "
        "%.4f), R(550) %.4f (%.4f), R(770) %.4f (%.4f); max |diff| %.2e, max %.2f standard "
        "errors (error ~%.1e)\n",
        theta, SecondsSince(start), run.r[0], want[0], run.r[8], want[8], run.r[19], want[19],
        worst, worst_sigmas, run.err[8]);
  }
}

// A 20 um clear coat of n 1.5 straight on a Lambertian: the same closed form with no film, within
// 1e-3 (and 3 standard errors) at 2 x 10^5 rays.
TEST(CoatedSystems, ClearCoatOverALambertianMatchesTheClosedForm) {
  const proto::Material m = OverLambertian(false);
  for (double theta : {0.0, 30.0, 60.0}) {
    const Traced run = Trace(m, theta, 200000);
    ASSERT_EQ(run.r.size(), 20u);
    const std::vector<double> want = OverLambertianClosedForm({}, 1.5, 0.5, theta);
    double worst = 0;
    for (size_t b = 0; b < want.size(); ++b) {
      const double d = std::abs(run.r[b] - want[b]);
      EXPECT_LE(d, 1e-3) << "theta " << theta << " bin " << b;
      EXPECT_LE(d, 3.0 * run.err[b]) << "theta " << theta << " bin " << b;
      worst = std::max(worst, d);
    }
    std::printf(
        "clear coat over a Lambertian, theta %2.0f: R(550) %.4f, closed form %.4f, "
        "max |diff| %.2e (error ~%.1e)\n",
        theta, run.r[8], want[8], worst, run.err[8]);
  }
}

// The film under a rough coat keeps its colour: with a nearly flat top (RMS 0.05 um) R per bin
// is the flat closed form within 3e-3; under the alpha 0.1 top (RMS 1 um, l 20 um) the
// spectrum keeps the film's modulation, max / min >= 2 over the bins (the film summed in power
// gave 1.0: the same R in every bin).
TEST(CoatedSystems, AFilmUnderARoughCoatKeepsItsColour) {
  const proto::Material flat = FilmUnderRoughCoat(0.05);
  for (double theta : {0.0, 30.0}) {
    const Traced run = Trace(flat, theta, 100000);
    ASSERT_EQ(run.r.size(), 20u);
    const std::vector<double> want = UnderCoatClosedForm(theta);
    double worst = 0;
    for (size_t b = 0; b < want.size(); ++b) {
      const double d = std::abs(run.r[b] - want[b]);
      EXPECT_LE(d, 3e-3) << "theta " << theta << " bin " << b;
      EXPECT_LE(d, 3.0 * run.err[b]) << "theta " << theta << " bin " << b;
      worst = std::max(worst, d);
    }
    std::printf(
        "film under a nearly flat coat, theta %2.0f: R(410) %.4f (flat %.4f), R(610) "
        "%.4f (%.4f); max |diff| %.2e (error ~%.1e)\n",
        theta, run.r[1], want[1], run.r[11], want[11], worst, run.err[1]);
  }
  const Traced rough = Trace(FilmUnderRoughCoat(1.0), 0.0, 50000);
  ASSERT_EQ(rough.r.size(), 20u);
  const double hi = *std::max_element(rough.r.begin(), rough.r.end());
  const double lo = *std::min_element(rough.r.begin(), rough.r.end());
  std::printf("film under the alpha 0.1 coat, theta 0: R(410) %.4f, R(610) %.4f, max/min %.2f\n",
              rough.r[1], rough.r[11], hi / lo);
  EXPECT_GE(hi / lo, 2.0);
}

// Per-bin polarization (issue 25 item 2): at 75 degrees the top passes s and p very differently
// (T_s 0.60, T_p 0.89 each way), and with air below the film its lower face is past Brewster's
// angle for p (24.8 degrees in the film against 23.5), so the film's s and p reflections swing in
// antiphase with the interference: the s share of what it returns runs from 0.72 to 0.98 across
// the bins, and the top must see each bin's own. The traced R is the per-polarization closed form
// within 3 stated standard errors in every bin; one spectral-mean polarization for every bin (the
// platelets' beams before issue 25) fails it.
TEST(CoatedSystems, TheFilmsLightCarriesEachBinsPolarization) {
  const double theta = 75.0;
  const Traced run = Trace(FilmUnderRoughCoat(0.05, 1.0), theta, 100000);
  ASSERT_EQ(run.r.size(), 20u);
  const std::vector<double> want = UnderCoatClosedForm(theta, 1.0);
  double worst = 0, bound = 0;
  for (size_t b = 0; b < want.size(); ++b) {
    const double d = std::abs(run.r[b] - want[b]);
    EXPECT_LE(d, 3.0 * run.err[b]) << "bin " << b;
    EXPECT_LE(d, 1.5e-3) << "bin " << b;
    worst = std::max(worst, d);
    bound = std::max(bound, 3.0 * run.err[b]);
  }
  std::printf(
      "film (air below) under a nearly flat coat at 75 deg: R(390) %.4f R(550) %.4f, max "
      "|R - per-polarization closed form| %.2e (3 standard errors: up to %.2e)\n",
      run.r[0], run.r[8], worst, bound);
}

// The other combinations and the new presets: every bin's ledger closes within 1e-6,
// with |cut_off| <= 1e-3, at 0, 45 and 75 degrees.
TEST(CoatedSystems, EveryCombinationClosesItsLedger) {
  std::vector<std::pair<std::string, proto::Material>> cases;
  cases.push_back({"film on a spacer over a Lambertian", OverLambertian(true)});
  cases.push_back({"clear coat over a Lambertian", OverLambertian(false)});
  {
    proto::Material m;  // the clear coat over an n 1.3 base and a Lambertian
    AddLayer(&m, 1.5, 20.0);
    AddLayer(&m, 1.3, 100.0);
    Lambertian(&m, 0.5);
    cases.push_back({"clear coat over an n 1.3 base over a Lambertian", m});
  }
  {
    proto::Material m;  // a 5 um film over the spacer
    AddLayer(&m, 2.3, 5.0);
    AddLayer(&m, 1.5, 100.0);
    Lambertian(&m, 0.5);
    cases.push_back({"5 um film on a spacer over a Lambertian", m});
  }
  for (const char* paint : {"paint-particle-80"}) {  // the Fig. 7 paint under the film, a coat
    absl::StatusOr<proto::Material> base = Preset(paint);
    ASSERT_TRUE(base.ok()) << base.status();
    for (bool film : {true, false}) {
      proto::Material m = *base;
      m.clear_layers();
      proto::Layer* top = m.add_layers();
      top->set_index(film ? kFilm.index : 1.5);
      top->set_thickness_um(film ? kFilm.thickness_nm / 1000.0 : 20.0);
      top->mutable_top()->mutable_flat();
      for (const proto::Layer& l : base->layers()) *m.add_layers() = l;
      m.mutable_layers(1)->mutable_top()->mutable_flat();
      cases.push_back(
          {film ? "film over the Fig. 7 paint" : "20 um coat over the Fig. 7 paint", m});
    }
  }
  cases.push_back({"film under the alpha 0.1 coat", FilmUnderRoughCoat(1.0)});
  for (const char* name :
       {"film-on-lambertian", "clearcoat-paint", "pearl-3coat", "ar-coated-matte"}) {
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status();
    cases.push_back({name, *m});
  }
  for (const auto& [name, m] : cases) {
    for (double theta : {0.0, 45.0, 75.0}) {
      const Traced run = Trace(m, theta, 2000);
      const proto::EnergyBalance& e = run.tree.energy();
      ASSERT_EQ(e.reflected_size(), 20) << name;
      double worst = 0, worst_cut = 0;
      for (double r : EnergyResidual(e)) worst = std::max(worst, std::abs(r));
      for (double c : e.cut_off()) worst_cut = std::max(worst_cut, std::abs(c));
      EXPECT_LE(worst, 1e-6) << name << " at " << theta;
      EXPECT_LE(worst_cut, 1e-3) << name << " at " << theta;
      std::printf(
          "%s, theta %2.0f: R(550) %.4f T(550) %.4f A(550) %.4f; max |sum - 1| %.1e, "
          "max |cut| %.1e\n",
          name.c_str(), theta, e.reflected(8), e.transmitted(8), e.absorbed(8), worst, worst_cut);
    }
  }
}

// Split and roulette trees estimate the same reflectance and transmittance on every new preset:
// per bin within 4 combined standard errors.
TEST(CoatedSystems, SplitAndRouletteAgreeOnTheNewPresets) {
  for (const char* name :
       {"film-on-lambertian", "clearcoat-paint", "pearl-3coat", "ar-coated-matte"}) {
    absl::StatusOr<proto::Material> m = Preset(name);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status();
    const double theta = 30.0;
    const Traced roulette = Trace(*m, theta, 10000, false, 0);
    const Traced split = Trace(*m, theta, 4000, true, 1);
    ASSERT_EQ(roulette.r.size(), 20u);
    ASSERT_EQ(split.r.size(), 20u);
    double worst = 0;
    for (size_t b = 0; b < 20; ++b) {
      const double se = std::hypot(roulette.err[b], split.err[b]);
      const double d = std::abs(roulette.r[b] - split.r[b]);
      EXPECT_LE(d, 4.0 * se) << name << " bin " << b;
      worst = std::max(worst, d / se);
      const double tse = std::hypot(roulette.terr[b], split.terr[b]);
      EXPECT_LE(std::abs(roulette.t[b] - split.t[b]), 4.0 * tse + 1e-12) << name << " bin " << b;
    }
    std::printf(
        "%s at %2.0f: R(550) roulette %.4f split %.4f (error %.1e); max %.2f combined "
        "standard errors\n",
        name, theta, roulette.r[8], split.r[8], std::hypot(roulette.err[8], split.err[8]), worst);
  }
}

}  // namespace
}  // namespace gonio::paints
