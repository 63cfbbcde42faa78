// Scattering at a surface as the path tracer sees it: f(wo, wi) per wavelength bin, importance
// sampling and its density. Directions are unit vectors in the local shading frame (normal +z),
// both pointing away from the surface: `wo` back along the path (towards the camera), `wi` where
// light comes from; wi.z < 0 is transmission.
#ifndef GONIO_RENDER_BSDF_H_
#define GONIO_RENDER_BSDF_H_

#include <memory>
#include <optional>
#include <vector>

#include "gonio/storage/query.h"
#include "gonio/storage/vec3.h"

namespace gonio::render {

struct BsdfSample {
  Vec3 wi;
  double pdf = 0;  // solid angle
};

// Thread-safe and immutable after construction.
class Bsdf {
 public:
  virtual ~Bsdf() = default;
  virtual int bins() const = 0;
  // Whether any light goes through (wi.z < 0 can have f > 0); light sampling of the
  // environment covers the lower hemisphere only then.
  virtual bool transmits() const = 0;
  // f(wo, wi) per bin (1/sr) into f[0 .. bins()).
  virtual void Evaluate(const Vec3& wo, const Vec3& wi, double* f) const = 0;
  virtual double Pdf(const Vec3& wo, const Vec3& wi) const = 0;
  // A direction from three uniform numbers, f(wo, wi) written into f; empty when none exists.
  virtual std::optional<BsdfSample> Sample(const Vec3& wo, double u0, double u1, double u2,
                                           double* f) const = 0;

  // Polarization (issue 32). Whether Mueller can differ from an ideal depolarizer.
  virtual bool polarizing() const { return false; }
  // The Mueller BSDF per bin, 16 per bin (bin-major, row-major), 1/sr, into m[0 .. 16 bins()):
  // it maps the Stokes vector of the light arriving along -wi, in the frame whose x axis is x_i
  // (unit, normal to wi; y = -wi cross x_i), to that of the light leaving along wo, in the frame
  // of x axis x_o (unit, normal to wo; y = wo cross x_o): the frames of storage/mueller.h, each
  // right-handed with its direction of propagation. `f` is Evaluate(wo, wi) (or Sample's value),
  // which element 00 of each bin equals exactly. The default is an ideal depolarizer,
  // diag(f, 0, 0, 0), what a material without polarimetric records is.
  virtual void Mueller(const Vec3& wo, const Vec3& wi, const Vec3& x_o, const Vec3& x_i,
                       const double* f, double* m) const;
};

// A measured BRDF/BTDF from a gonio database, through storage::BrdfQuery. By reciprocity (3.5,
// eq. 11) the view direction is the query's `in` and the light directions are its `out`; the
// cells are importance-sampled by their flux ratios. Views beyond the sampled incident thetas
// use the nearest sampled range (BrdfQuery::ClampIncident): a database sampled up to 80 degrees
// shows its 80-degree behaviour at grazing views.
class DatabaseBsdf final : public Bsdf {
 public:
  explicit DatabaseBsdf(std::shared_ptr<const storage::BrdfQuery> query);
  int bins() const override { return query_->bins(); }
  bool transmits() const override { return transmits_; }
  void Evaluate(const Vec3& wo, const Vec3& wi, double* f) const override;
  double Pdf(const Vec3& wo, const Vec3& wi) const override;
  std::optional<BsdfSample> Sample(const Vec3& wo, double u0, double u1, double u2,
                                   double* f) const override;
  // A database with Mueller records (SamplingPlan.polarimetric) polarizes; one without is a
  // depolarizer. The query's matrix is the reciprocal path's (view as `in`, as Evaluate): the
  // light's path is the reverse, M = Q M_query^T Q, Q = diag(1, 1, -1, 1), in the same x axes.
  bool polarizing() const override { return query_->polarimetric(); }
  void Mueller(const Vec3& wo, const Vec3& wi, const Vec3& x_o, const Vec3& x_i, const double* f,
               double* m) const override;
  const storage::BrdfQuery& query() const { return *query_; }

 private:
  std::shared_ptr<const storage::BrdfQuery> query_;
  bool transmits_ = false;
};

// An ideal diffuse reflector rho / pi with cosine-weighted sampling (for ground planes).
class LambertianBsdf final : public Bsdf {
 public:
  explicit LambertianBsdf(std::vector<double> rho) : rho_(std::move(rho)) {}
  int bins() const override { return int(rho_.size()); }
  bool transmits() const override { return false; }
  void Evaluate(const Vec3& wo, const Vec3& wi, double* f) const override;
  double Pdf(const Vec3& wo, const Vec3& wi) const override;
  std::optional<BsdfSample> Sample(const Vec3& wo, double u0, double u1, double u2,
                                   double* f) const override;

 private:
  std::vector<double> rho_;
};

}  // namespace gonio::render

#endif  // GONIO_RENDER_BSDF_H_
