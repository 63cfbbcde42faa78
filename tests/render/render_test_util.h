// Test helpers for the renderer: synthetic BRDF spheres with closed-form BRDFs, and small
// statistics on rendered images.
#ifndef GONIO_TESTS_RENDER_RENDER_TEST_UTIL_H_
#define GONIO_TESTS_RENDER_RENDER_TEST_UTIL_H_

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "gonio/proto/plan.h"
#include "gonio/render/bsdf.h"
#include "gonio/render/renderer.h"
#include "gonio/render/scene.h"
#include "gonio/storage/query.h"
#include "gonio/storage/sphere.h"

namespace gonio::testing {

// An ideal Lambertian reflector of albedo rho as a gonio sphere (written as the tracer would
// record it: cell k holds the ratio rho P_k / pi, P_k its projected solid angle; storage's
// Brdf.LambertianSphereHasClosedFormAlbedoAndBrdf shows this evaluates to rho / pi exactly), at
// incident thetas `thetas`, all upper cells at `level`, `bins` bins over 380-780 nm.
inline proto::BrdfSphere LambertianSphere(double rho, int bins, int level,
                                          const std::vector<double>& thetas) {
  proto::SamplingPlan plan;
  plan.set_wavelengths(bins);
  plan = proto::WithDefaults(plan);
  proto::BrdfSphere s;
  for (const proto::WavelengthBin& b : proto::WavelengthBins(plan)) {
    s.add_wavelength_nm(b.center_nm);
  }
  s.set_min_nm(plan.min_nm());
  s.set_max_nm(plan.max_nm());
  std::vector<storage::CellKey> cells;
  for (int r = 0; r < 8; ++r) {
    std::vector<storage::CellKey> frontier = {storage::RootKey(r)};
    for (int l = 0; l < level; ++l) {
      std::vector<storage::CellKey> next;
      for (storage::CellKey k : frontier) {
        for (int c = 0; c < 4; ++c) next.push_back(storage::ChildKey(k, c));
      }
      frontier = next;
    }
    for (storage::CellKey k : frontier) {
      if (storage::CellCenter(k).z > 0) cells.push_back(k);
    }
  }
  for (double t : thetas) {
    proto::IncidentSample* inc = s.add_incident();
    inc->mutable_incident()->set_theta_deg(t);
    inc->mutable_incident()->set_phi_deg(0);
    inc->set_rays(1000000);
    inc->set_frame(proto::CELL_FRAME_SURFACE);
    for (storage::CellKey k : cells) {
      proto::CellRecord* r = inc->add_records();
      r->set_key(k);
      r->set_transmitted(false);
      r->set_ray_count(1000);
      r->set_frame(proto::CELL_FRAME_SURFACE);
      const double ratio = rho * storage::CellProjectedSolidAngle(k) / kPi;
      for (int b = 0; b < bins; ++b) {
        r->add_ratio(ratio);
        r->add_variance(0);
      }
    }
  }
  return s;
}

inline std::shared_ptr<const render::Bsdf> DatabaseMaterial(proto::BrdfSphere sphere) {
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> q =
      storage::BrdfQuery::Create(std::move(sphere));
  EXPECT_TRUE(q.ok()) << q.status();
  return std::make_shared<render::DatabaseBsdf>(*q);
}

// Mean Y over the pixels in [x0, x1) x [y0, y1) with `mask` set (empty: all), and its standard
// error from the pixels' own variances.
struct RegionMean {
  double mean = 0, se = 0;
  int pixels = 0;
};
inline RegionMean Region(const render::RenderedImage& img, int x0, int y0, int x1, int y1,
                         const std::vector<bool>& mask = {}) {
  RegionMean r;
  double var = 0;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const size_t p = size_t(y) * img.width + x;
      if (!mask.empty() && !mask[p]) continue;
      r.mean += img.xyz[3 * p + 1];
      var += img.y_variance[p];
      ++r.pixels;
    }
  }
  if (r.pixels > 0) {
    r.mean /= r.pixels;
    r.se = std::sqrt(var) / r.pixels;
  }
  return r;
}

}  // namespace gonio::testing

#endif  // GONIO_TESTS_RENDER_RENDER_TEST_UTIL_H_
