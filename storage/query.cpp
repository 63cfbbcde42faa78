#include "gonio/storage/query.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <list>
#include <memory>
#include <mutex>

#include "absl/container/inlined_vector.h"
#include "absl/strings/str_cat.h"
#include "gonio/storage/cubature.h"
#include "gonio/storage/mueller.h"
#include "interpolation.h"
#include "query_index.h"

namespace gonio::storage {
namespace {

// Interpolation over incident direction (3.4), and what to do near the horizon.
//
// The query's outgoing direction is taken into each bracketing sample's capture frame by the
// query's own Tr or Tt (the paper's 3.4: the transforms line the samples' lobes up), and each
// sample contributes its own BRDF there -- f_k = ratio / projected solid angle in ITS OWN frame,
// made smooth over the cell (query_index.h) -- never a ratio spread over a projected solid
// angle of the query's frame. Near the horizon the transformed direction can fall below sample
// k's own horizon, where sample k has no data at all (not a zero: it never saw that
// direction). There sample k gives instead its own BRDF at the query's outgoing direction
// itself, in its own frame, without the line-up (the same direction over the surface, which
// it did see); over the last kHorizonTaper of its own cos theta the two are blended linearly,
// so the value stays continuous as a direction crosses a sample's horizon, and the bilinear
// weights stay whole. A Lambertian then gives rho / pi up to the horizon at every incident
// direction. A glossy lobe between samples keeps its forward-grazing tail: dropping the
// sample instead (as before) left the other sample's value alone there, which for
// rough-interface-3 sampled every 10 degrees halves the BRDF at theta_i 35, theta_o 85 (Walter
// at 30, 80 against 35, 85); with the fixed-frame value of the sample at 40 mixed in, Walter's
// values stand 23% above instead.
constexpr double kHorizonTaper = 0.05;
// Evaluate's mix of the bracketing samples: no sample's brightness counts below this fraction of
// their linear mean.
constexpr double kMixFloor = 0.1;
// AlbedoAt between samples: its quadrature runs down to triangles of this level of the sphere.
constexpr int kAlbedoLevel = 5;
// Energy between samples (Impl::Kappa): nodes per interval of sampled theta, the level of their
// quadrature, and the bounds of the factor.
constexpr int kKappaSteps = 4;
constexpr int kKappaLevel = 3;
constexpr double kKappaMin = 0.25, kKappaMax = 4.0;

Vec3 Flip(const Vec3& d) { return {d.x, d.y, -d.z}; }

}  // namespace

struct BrdfQuery::Impl {
  internal::IncidentGrid grid;
  int bins = 0;
  double n_ambient = 0, n_backing = 0;
  struct Sample {
    double theta = 0, phi = 0;
    bool specular = false;
    std::vector<double> sum[2];  // per bin sums of the ratios, reflected and transmitted
  };
  std::vector<Sample> samples;
  std::vector<internal::SampleIndex> index[2];  // [flag][incident]

  // Energy between sampled thetas (issue 26 item 3). The log mix of two samples' lobes holds
  // less light than either (a geometric mean), and their albedos' chord is not the albedo
  // between them either (R(theta) is convex towards grazing: for rough-interface-3 sampled every
  // 10 degrees the chord stands 4% above a direct trace at 65 and 75, the mix's integral 7%
  // below at 75). So per phi column, flag and bin the sampled albedos are interpolated in theta
  // by a monotone cubic (Fritsch and Carlson's PCHIP: no overshoot, 0.4-0.9% from a direct
  // trace there), and Evaluate between samples is the mix times kappa = that albedo / the mix's
  // own hemisphere integral. The integral is found at kKappaSteps - 1 nodes inside each
  // interval (at its ends it is the samples' sums) and taken linear between them, so kappa is
  // 1 at the samples and continuous in theta_i. Nodes are integrated on first use, a block
  // (interval, column, flag) at a time.
  struct KappaBlock {
    std::atomic<bool> ready{false};
    std::mutex mu;
    std::vector<double> k;  // the raw integral at the nodes: (kKappaSteps + 1) x bins
  };
  mutable std::vector<std::unique_ptr<KappaBlock>> kappa;  // [(t * phis + c) * intervals + i]
  std::vector<double> slope[2];  // PCHIP slopes per degree: [t][(c * thetas + a) * bins + b]

  void PrepareKappa();
  // kappa per bin at bracket q for flag t into k (bins).
  void Kappa(const internal::Bracket& q, bool t, double* k) const;
  // The albedo PCHIP gives on column c, flag t, at fraction u of theta interval i, per bin.
  void TargetAlbedo(bool t, int c, int i, double u, double* out) const;
  // f per bin at q for unit direction d (surface frame). raw: without kappa (the log mix).
  // mueller (16 per bin), when given, gets the Mueller BRDF beside the value (EvaluateMueller).
  void Evaluate(const internal::Bracket& q, const Vec3& d, double* value, bool raw,
                double* mueller = nullptr) const;
  // Adds the hemisphere integrals of f |cos theta_o| at q for the flags in `flags` (bit 0
  // reflected, bit 1 transmitted) into r and t (bins each), quadrature down to `level`.
  absl::Status Integrate(const internal::Bracket& q, int level, bool raw, int flags,
                         std::vector<double>* r, std::vector<double>* t) const;

  // The rotation taking the query's outgoing directions (surface frame) into entry e's capture
  // frame; `tq` is the query's own Tr or Tt.
  Rotation Lookup(const internal::Bracket& q, const internal::BracketEntry& e, bool t,
                  const Rotation& tq) const {
    const Sample& s = samples[e.incident];
    if (!s.specular) return grid.isotropic() ? internal::AboutZ(s.phi - q.phi_deg) : Rotation();
    if (!e.normal_row) return tq;
    // A theta = 0 sample of a sphere with several phis: the query's tilt (T(0, phi_q)^-1 T_q,
    // a rotation in the surface frame) followed by the sample's own frame T(0, phi_k), so the
    // lookup tends to the sample's own frame as theta_q -> 0 whatever phi_q.
    return internal::Compose(
        Transform(0, s.phi, t),
        internal::Compose(internal::Transpose(Transform(0, q.phi_deg, t)), tq));
  }
  // The rotation taking the query's outgoing directions into entry e's capture frame without
  // lining the lobes up: the same direction over the surface (turned to the sample's azimuth
  // when the sphere is isotropic), as the sample saw it.
  Rotation Fixed(const internal::Bracket& q, const internal::BracketEntry& e, bool t) const {
    const Sample& s = samples[e.incident];
    const Rotation turn = grid.isotropic() ? internal::AboutZ(s.phi - q.phi_deg) : Rotation();
    if (!s.specular) return turn;
    return internal::Compose(Transform(s.theta, s.phi, t), turn);
  }
  // How far a sample's smooth light is turned to line its lobe up with the query's (1: the
  // paper's full line-up by Tr or Tt, 0: the same direction over the surface), per flag. The
  // mirror direction moves with theta_i, but a broad lobe's shape is tied to the surface (its
  // fall towards the horizon, its shadowing): against Walter's BRDF for Beckmann lobes sampled
  // every 10 degrees, the best fraction is about 0.8 at alpha 0.05, 0.6 at 0.1, 0.35 at 0.2 and
  // 0.1 at 0.3 (issue 26's study), which 1 - 3 alpha follows; alpha is read off the lobe's
  // core at the lowest sampled theta (SampleIndex::LobeCoreRadius / 2.2: a Beckmann D falls to
  // 0.3 of its peak at theta_h = 1.09 alpha). Delta cells are always lined up fully.
  double gamma[2] = {1.0, 1.0};
  // The lookup turned by the fraction gamma[t] of the way from the fixed lookup to the lined-up
  // one: Fixed's rotation at the sample's theta and phi moved towards the query's, theta_eff =
  // theta_k + gamma (theta_q - theta_k) (and phi so, on a grid of several phis). In an
  // isotropic sphere Tr(theta_q) Tr(theta_k)^T is a turn about y by theta_k - theta_q, so this
  // is that turn taken gamma of the way; gamma 1 gives Lookup's, 0 Fixed's. Specular samples.
  Rotation Partial(const internal::Bracket& q, const internal::BracketEntry& e, bool t) const {
    const Sample& s = samples[e.incident];
    const double g = gamma[t];
    const double theta = s.theta + g * (q.theta_deg - s.theta);
    if (grid.isotropic()) {
      return internal::Compose(Transform(theta, s.phi, t), internal::AboutZ(s.phi - q.phi_deg));
    }
    double dphi = std::remainder(q.phi_deg - s.phi, 360.0);
    return Transform(theta, s.phi + g * dphi, t);
  }
  Rotation Transform(double theta, double phi, bool t) const {
    return t ? TransmissionTransform(theta, phi, n_ambient, n_backing)
             : ReflectionTransform(theta, phi);
  }
  bool NeedsTransform(const internal::Bracket& q, bool t) const {
    for (const internal::BracketEntry& e : q.entries) {
      if (samples[e.incident].specular && !index[t][e.incident].empty()) return true;
    }
    return false;
  }
};

proto::Direction AnglesOf(const Vec3& d) {
  proto::Direction a;
  const double r = Length(d);
  a.set_theta_deg(Degrees(std::acos(std::clamp(d.z / r, -1.0, 1.0))));
  double phi = (d.x == 0 && d.y == 0) ? 0.0 : Degrees(std::atan2(d.y, d.x));
  if (phi < 0) phi += 360.0;
  if (phi >= 360.0) phi -= 360.0;
  a.set_phi_deg(phi);
  return a;
}

absl::StatusOr<std::shared_ptr<const BrdfQuery>> BrdfQuery::Create(proto::BrdfSphere sphere) {
  absl::StatusOr<internal::IncidentGrid> grid = internal::IncidentGrid::Create(sphere);
  if (!grid.ok()) return grid.status();
  auto impl = std::make_shared<Impl>();
  impl->grid = *std::move(grid);
  impl->bins = sphere.wavelength_nm_size();
  impl->n_ambient = sphere.ambient_index();
  impl->n_backing = sphere.backing_index();
  const bool indices = impl->n_ambient > 0 && impl->n_backing > 0;
  for (const proto::IncidentSample& s : sphere.incident()) {
    Impl::Sample& is = impl->samples.emplace_back();
    is.theta = s.incident().theta_deg();
    is.phi = s.incident().phi_deg();
    is.specular = s.frame() == proto::CELL_FRAME_SPECULAR;
    internal::RatioSums(s, size_t(impl->bins), &is.sum[0], &is.sum[1]);
    bool transmitted = false;
    for (const proto::CellRecord& r : s.records()) transmitted |= r.transmitted();
    if (is.specular && transmitted && !indices) {
      return absl::FailedPreconditionError(
          "sphere.ambient_index: unknown, and Tt of transmitted records needs it (merge with "
          "the material, or read the sphere from its database)");
    }
    for (bool t : {false, true}) {
      const Rotation own =
          !is.specular ? Rotation()
          : t          ? (transmitted ? impl->Transform(is.theta, is.phi, true) : Rotation())
                       : impl->Transform(is.theta, is.phi, false);
      impl->index[t].emplace_back(s, t, own, impl->bins);
    }
  }
  for (int t = 0; t < 2; ++t) {
    int lowest = -1;
    for (size_t k = 0; k < impl->samples.size(); ++k) {
      if (!(impl->index[t][k].flux() > 0)) continue;
      if (lowest < 0 || impl->samples[k].theta < impl->samples[size_t(lowest)].theta) {
        lowest = int(k);
      }
    }
    if (lowest >= 0) {
      const double alpha = impl->index[t][size_t(lowest)].LobeCoreRadius() / 2.2;
      impl->gamma[t] = std::clamp(1 - 3 * alpha, 0.0, 1.0);
    }
  }
  impl->PrepareKappa();
  std::shared_ptr<BrdfQuery> q(new BrdfQuery);
  q->min_theta_deg_ = impl->grid.min_theta_deg();
  q->max_theta_deg_ = impl->grid.max_theta_deg();
  q->wavelength_nm_.assign(sphere.wavelength_nm().begin(), sphere.wavelength_nm().end());
  bool polar = false, all = true;
  for (const proto::IncidentSample& s : sphere.incident()) {
    for (const proto::CellRecord& r : s.records()) {
      polar |= r.mueller_size() > 0;
      all &= r.mueller_size() == 16 * impl->bins;
    }
  }
  q->polarimetric_ = polar && all;
  q->sphere_ = std::move(sphere);
  q->impl_ = std::move(impl);
  return std::shared_ptr<const BrdfQuery>(std::move(q));
}

absl::Status BrdfQuery::CheckIncident(const Vec3& in) const {
  return impl_->grid.Locate(AnglesOf(in).theta_deg(), AnglesOf(in).phi_deg()).status();
}

Vec3 BrdfQuery::ClampIncident(const Vec3& in) const {
  proto::Direction a = AnglesOf(in);
  const double t = std::clamp(a.theta_deg(), min_theta_deg_, max_theta_deg_);
  return DirectionFromAngles(t, a.phi_deg());
}

absl::Status BrdfQuery::Evaluate(const Vec3& in, const Vec3& out, double* value) const {
  return Evaluate(AnglesOf(in), out, value);
}

absl::Status BrdfQuery::Evaluate(const proto::Direction& in, const Vec3& out, double* value) const {
  absl::StatusOr<internal::Bracket> q = impl_->grid.Locate(in.theta_deg(), in.phi_deg());
  if (!q.ok()) return q.status();
  const double n2 = Dot(out, out);
  if (!(n2 > 0) || !std::isfinite(n2)) return absl::InvalidArgumentError("out: not a direction");
  impl_->Evaluate(*q, out / std::sqrt(n2), value, false);
  return absl::OkStatus();
}

void BrdfQuery::Impl::Evaluate(const internal::Bracket& q, const Vec3& d, double* value, bool raw,
                               double* mueller) const {
  // Decided by the vector, so that the flag and the hemisphere agree.
  const bool t = d.z < 0;
  const Rotation tq = NeedsTransform(q, t) ? Transform(q.theta_deg, q.phi_deg, t) : Rotation();
  struct Hit {
    double w;
    int cell;
    const internal::SampleIndex* index;
    Vec3 v;
    Rotation r;  // the lookup that took d to v (for the Mueller path's frames)
  };
  absl::InlinedVector<Hit, 4> hits;
  double total = 0;
  for (const internal::BracketEntry& e : q.entries) {
    const internal::SampleIndex& idx = index[t][e.incident];
    const bool partial = gamma[t] < 1 && samples[e.incident].specular && !e.normal_row;
    // Lined up fully for a delta cell only: without deltas the lookup goes straight to Partial.
    Rotation lined = partial && !idx.HasDeltas() ? Partial(q, e, t) : Lookup(q, e, t, tq);
    Vec3 v = ToCaptureFrame(lined, d);
    double z = t ? -idx.OwnZ(v) : idx.OwnZ(v);
    total += e.weight;
    int cv = z > 0 ? idx.Find(v) : -1;
    if (partial && idx.HasDeltas() && !(cv >= 0 && idx.IsDelta(cv))) {
      lined = Partial(q, e, t);
      v = ToCaptureFrame(lined, d);
      z = t ? -idx.OwnZ(v) : idx.OwnZ(v);
      cv = z > 0 ? idx.Find(v) : -1;
    }
    const double s = std::isfinite(z) ? std::clamp(z / kHorizonTaper, 0.0, 1.0) : 0.0;
    // A delta cell (below) counts lined up only, with its whole weight wherever it is on its
    // own side: its light is where the line-up puts it, and the sample's own BRDF at d (the
    // fallback near its horizon) has no delta at d -- its own mirror spike lies elsewhere.
    const bool delta_v = cv >= 0 && idx.IsDelta(cv);
    if (delta_v) {
      hits.push_back({e.weight, cv, &idx, v, lined});
    } else if (s > 0) {
      hits.push_back({e.weight * s, cv, &idx, v, lined});
    }
    if (s < 1) {  // near or below its horizon the sample gives its own BRDF at d
      const Rotation fixed = Fixed(q, e, t);
      const Vec3 u = ToCaptureFrame(fixed, d);
      const int cu = idx.Find(u);
      if (cu < 0 || !idx.IsDelta(cu)) hits.push_back({e.weight * (1 - s), cu, &idx, u, fixed});
    }
  }
  std::fill(value, value + bins, 0.0);
  // The samples' values are mixed log-linearly in brightness (their bin means) and linearly in
  // spectral shape: value = c * sum_k w_k f_k with c = prod_k max(m_k, e L)^w_k / L, L =
  // sum_k w_k m_k and e = kMixFloor. A microfacet lobe falls off exponentially in the angle from
  // its peak (Beckmann's exp(-tan^2 theta_h / alpha^2)), so where the lined-up lobes of two
  // samples differ in width or height the geometric mean follows the lobe between them: for
  // rough-interface-3 sampled at 30 and 40 the linear mean stands 15% above Walter's BRDF at 35
  // at theta_o 60 and 39% at 80, the geometric one 5.6% and 8%. Equal values (a Lambertian) are
  // unchanged. The floor keeps the mix continuous where one sample's value tends to 0 (a lobe's
  // edge, or a noise hole: issue 26 saw the pure geometric mean fall x3.4 in a quarter degree
  // of theta_i onto one sample's hole, and switch to linear where it was exactly 0).
  //
  // A delta cell (a smooth top's mirror spike, an isolated record) holds a reflectance R_k
  // concentrated in it, f = R_k / (omega_k |cos theta_k|) in its own frame. Lined up, its cell
  // covers the same solid angle around the query's mirror direction, where |cos theta_o| is the
  // query's, not the sample's; so its value is taken times |cos theta_k| / |cos theta_o| (its
  // own z over the query's), which keeps its reflectance R_k. Its cells differ in size from
  // sample to sample, so it is mixed linearly, outside the log mix of the rest: a geometric
  // mean with the other sample's dark neighbour where only one spike reaches would lose light.
  // For gold-film sampled every 10 degrees, AlbedoAt at 82.5 was 36% below a direct trace and
  // 52% above it at 87 before.
  double* deltas = nullptr;
  absl::InlinedVector<double, 40> delta_acc;
  double linear = 0, smooth_w = 0;
  absl::InlinedVector<double, 4> means;
  absl::InlinedVector<char, 4> smooth;
  const double own_cos = std::max(std::abs(d.z), 1e-9);
  for (const Hit& h : hits) {
    const bool is_delta = h.cell >= 0 && h.index->IsDelta(h.cell);
    smooth.push_back(!is_delta);
    if (is_delta) {
      if (deltas == nullptr) {
        delta_acc.assign(size_t(bins), 0.0);
        deltas = delta_acc.data();
      }
      const double k = std::abs(h.index->OwnZ(h.v)) / own_cos;
      h.index->AddPointValue(h.cell, h.v, k * h.w / total, deltas);
      means.push_back(0.0);
      continue;
    }
    const double m = h.cell < 0 ? 0.0 : h.index->AddPointValue(h.cell, h.v, h.w / total, value);
    means.push_back(m);
    linear += h.w / total * m;
    smooth_w += h.w / total;
  }
  double mix = 1;  // the log mix's factor on the smooth hits (below), for the Mueller path
  if (hits.size() > 1 && linear > 0 && smooth_w > 0) {
    // Over the smooth hits alone, their weights renormalised: L' = linear / smooth_w.
    const double mean = linear / smooth_w;
    double log_mean = 0;
    for (size_t j = 0; j < hits.size(); ++j) {
      if (!smooth[j]) continue;
      log_mean += hits[j].w / total / smooth_w * std::log(std::max(means[j], kMixFloor * mean));
    }
    const double c = std::exp(log_mean) / mean;
    for (int b = 0; b < bins; ++b) value[b] *= c;
    mix = c;
  }
  if (deltas != nullptr) {
    for (int b = 0; b < bins; ++b) value[b] += deltas[b];
  }
  if (!raw && q.theta_t > 0 && !kappa.empty()) {
    absl::InlinedVector<double, 64> k(static_cast<size_t>(bins));
    Kappa(q, t, k.data());
    for (int b = 0; b < bins; ++b) value[b] *= k[size_t(b)];
  }
  if (mueller == nullptr) return;
  // The Mueller path (issue 32): each hit's normalised matrices at its point (continuous over
  // its sample's sphere, SampleIndex::MuellerAt), turned into the query's Stokes frames, weighted
  // by its share of the value in each bin (the same point values and weights as above: kappa and
  // the overall mix scale every share alike), times the value. A positive combination of
  // rotated stored matrices.
  const size_t nb = size_t(bins);
  std::vector<double> part(nb), wsum(nb, 0.0), acc(16 * nb, 0.0), at(16 * nb);
  const double phi_q = Radians(q.phi_deg);
  const Vec3 h_q(-std::cos(phi_q), -std::sin(phi_q), 0.0);
  Vec3 x_in, x_out, y;
  StokesFrame(-DirectionFromAngles(q.theta_deg, q.phi_deg), h_q, &x_in, &y);
  StokesFrame(d, h_q, &x_out, &y);
  for (size_t j = 0; j < hits.size(); ++j) {
    const Hit& h = hits[j];
    if (h.cell < 0 || !h.index->MuellerAt(h.cell, h.v, h.r, x_in, x_out, at.data())) continue;
    const double* m = at.data();
    std::fill(part.begin(), part.end(), 0.0);
    const double scale = smooth[j] ? mix : std::abs(h.index->OwnZ(h.v)) / own_cos;
    h.index->AddPointValue(h.cell, h.v, scale * h.w / total, part.data());
    for (size_t b = 0; b < nb; ++b) {
      wsum[b] += part[b];
      for (size_t k = 0; k < 16; ++k) acc[16 * b + k] += part[b] * m[16 * b + k];
    }
  }
  for (size_t b = 0; b < nb; ++b) {
    for (size_t k = 0; k < 16; ++k) {
      mueller[16 * b + k] = wsum[b] > 0 ? value[b] * acc[16 * b + k] / wsum[b] : 0.0;
    }
    mueller[16 * b] = value[b];
  }
}

absl::Status BrdfQuery::EvaluateMueller(const proto::Direction& in, const Vec3& out,
                                        double* mueller) const {
  if (!polarimetric_) {
    return absl::FailedPreconditionError(
        "the database holds no Mueller matrices (run its plan with --polarimetric)");
  }
  absl::StatusOr<internal::Bracket> q = impl_->grid.Locate(in.theta_deg(), in.phi_deg());
  if (!q.ok()) return q.status();
  const double n2 = Dot(out, out);
  if (!(n2 > 0) || !std::isfinite(n2)) return absl::InvalidArgumentError("out: not a direction");
  std::vector<double> value(size_t(impl_->bins));
  impl_->Evaluate(*q, out / std::sqrt(n2), value.data(), false, mueller);
  return absl::OkStatus();
}

absl::Status BrdfQuery::EvaluateMueller(const Vec3& in, const Vec3& out, const Vec3& x_in,
                                        const Vec3& x_out, double* mueller) const {
  const proto::Direction a = AnglesOf(in);
  absl::Status st = EvaluateMueller(a, out, mueller);
  if (!st.ok()) return st;
  const Vec3 k_in = -Normalize(in), k_out = Normalize(out);
  // The fallback horizontal of light along the normal: the incident light's azimuth.
  const double phi = Radians(a.phi_deg());
  const Vec3 h(-std::cos(phi), -std::sin(phi), 0.0);
  Vec3 xi, yi, xo, yo;
  StokesFrame(k_in, h, &xi, &yi);
  StokesFrame(k_out, h, &xo, &yo);
  const Vec3 ui = Normalize(x_in - k_in * Dot(x_in, k_in));
  const Vec3 uo = Normalize(x_out - k_out * Dot(x_out, k_out));
  for (int b = 0; b < bins(); ++b) {
    Mueller m;
    std::copy(mueller + 16 * b, mueller + 16 * b + 16, m.begin());
    m = RotateFrames(m, k_in, xi, ui, k_out, xo, uo);
    std::copy(m.begin(), m.end(), mueller + 16 * b);
  }
  return absl::OkStatus();
}

absl::StatusOr<double> BrdfQuery::Pdf(const Vec3& in, const Vec3& out) const {
  return Pdf(AnglesOf(in), out);
}

// Sampling (3.5): a mixture over the bracketing samples and both flags, component (k, flag)
// chosen with probability proportional to w_k times its flux; inside it a cell in proportion to
// its ratio and a direction uniformly over the cell clipped to its own hemisphere, taken to the
// query's frame by the inverse of the lookup rotation. A draw the rotation puts on the wrong
// side of the query's horizon is reflected back across it (a measure-preserving fold), so
// nothing is lost and the density stays exact: Pdf adds the density at the mirror image.
absl::StatusOr<double> BrdfQuery::Pdf(const proto::Direction& in, const Vec3& out) const {
  absl::StatusOr<internal::Bracket> q = impl_->grid.Locate(in.theta_deg(), in.phi_deg());
  if (!q.ok()) return q.status();
  const double n2 = Dot(out, out);
  if (!(n2 > 0) || !std::isfinite(n2)) return absl::InvalidArgumentError("out: not a direction");
  const bool t = out.z < 0;
  const Vec3 d = out / std::sqrt(n2);
  double total = 0;
  for (const internal::BracketEntry& e : q->entries) {
    total += e.weight * (impl_->index[0][e.incident].flux() + impl_->index[1][e.incident].flux());
  }
  if (!(total > 0)) return 0.0;
  const Rotation tq =
      impl_->NeedsTransform(*q, t) ? impl_->Transform(q->theta_deg, q->phi_deg, t) : Rotation();
  double pdf = 0;
  for (const internal::BracketEntry& e : q->entries) {
    const internal::SampleIndex& idx = impl_->index[t][e.incident];
    if (!(idx.flux() > 0)) continue;
    const Rotation r = impl_->Lookup(*q, e, t, tq);
    double p;
    if (impl_->gamma[t] < 1 && impl_->samples[e.incident].specular && !e.normal_row) {
      // Delta cells are drawn lined up fully, the rest turned by gamma (Evaluate).
      const Rotation g = impl_->Partial(*q, e, t);
      p = idx.Density(ToCaptureFrame(r, d), 1) + idx.Density(ToCaptureFrame(r, Flip(d)), 1) +
          idx.Density(ToCaptureFrame(g, d), 2) + idx.Density(ToCaptureFrame(g, Flip(d)), 2);
    } else {
      p = idx.Density(ToCaptureFrame(r, d)) + idx.Density(ToCaptureFrame(r, Flip(d)));
    }
    pdf += e.weight * idx.flux() / total * p;
  }
  return pdf;
}

absl::StatusOr<BrdfSample> BrdfQuery::Sample(const Vec3& in, double u0, double u1,
                                             double u2) const {
  return Sample(AnglesOf(in), u0, u1, u2);
}

absl::StatusOr<BrdfSample> BrdfQuery::Sample(const proto::Direction& in, double u0, double u1,
                                             double u2) const {
  absl::StatusOr<internal::Bracket> q = impl_->grid.Locate(in.theta_deg(), in.phi_deg());
  if (!q.ok()) return q.status();
  struct Component {
    const internal::BracketEntry* e;
    bool t;
    double p;
  };
  absl::InlinedVector<Component, 8> comps;
  double total = 0;
  for (const internal::BracketEntry& e : q->entries) {
    for (bool t : {false, true}) {
      const double p = e.weight * impl_->index[t][e.incident].flux();
      if (p > 0) comps.push_back({&e, t, p}), total += p;
    }
  }
  if (comps.empty()) return absl::NotFoundError("no light to sample for this incident direction");
  const double x = std::clamp(u0, 0.0, 1.0) * total;
  size_t c = 0;
  double lo = 0;
  while (c + 1 < comps.size() && x >= lo + comps[c].p) lo += comps[c++].p;
  const Component& comp = comps[c];
  const double v0 = std::clamp((x - lo) / comp.p, 0.0, std::nextafter(1.0, 0.0));
  const Rotation tq = impl_->NeedsTransform(*q, comp.t)
                          ? impl_->Transform(q->theta_deg, q->phi_deg, comp.t)
                          : Rotation();
  const Rotation r = impl_->Lookup(*q, *comp.e, comp.t, tq);
  bool delta = false;
  const Vec3 drawn = impl_->index[comp.t][comp.e->incident].Draw(v0, u1, u2, &delta);
  const bool partial = !delta && impl_->gamma[comp.t] < 1 &&
                       impl_->samples[comp.e->incident].specular && !comp.e->normal_row;
  Vec3 d = (partial ? impl_->Partial(*q, *comp.e, comp.t) : r).ApplyInverse(drawn);
  if (comp.t != (d.z < 0)) d = Flip(d);  // folded back across the horizon
  if (comp.t != (d.z < 0)) {
    return absl::NotFoundError("the sampled direction rounded onto the horizon");
  }
  BrdfSample s;
  s.direction = d;
  s.value.resize(impl_->bins);
  absl::Status st = Evaluate(in, d, s.value.data());
  if (!st.ok()) return st;
  absl::StatusOr<double> pdf = Pdf(in, d);
  if (!pdf.ok()) return pdf.status();
  if (!(*pdf > 0)) return absl::NotFoundError("the sampled direction rounded out of its cell");
  s.pdf = *pdf;
  return s;
}

absl::StatusOr<Albedo> BrdfQuery::AlbedoAt(const Vec3& in) const { return AlbedoAt(AnglesOf(in)); }

absl::StatusOr<Albedo> BrdfQuery::AlbedoAt(const proto::Direction& in) const {
  absl::StatusOr<internal::Bracket> q = impl_->grid.Locate(in.theta_deg(), in.phi_deg());
  if (!q.ok()) return q.status();
  Albedo a;
  a.wavelength_nm = wavelength_nm_;
  a.reflectance.assign(impl_->bins, 0.0);
  a.transmittance.assign(impl_->bins, 0.0);
  // At a sampled direction the albedo is that sample's sums of ratios, which Evaluate's point
  // values hold cell by cell.
  double top = 0;
  const internal::BracketEntry* main = nullptr;
  for (const internal::BracketEntry& e : q->entries) {
    if (e.weight > top) top = e.weight, main = &e;
  }
  if (main != nullptr && top >= 1 - 1e-12) {
    const Impl::Sample& s = impl_->samples[main->incident];
    a.reflectance = s.sum[0];
    a.transmittance = s.sum[1];
    a.reflectance.resize(impl_->bins, 0.0);
    a.transmittance.resize(impl_->bins, 0.0);
    return a;
  }
  // Between samples (issue 26 item 3) it is the integral of what Evaluate returns, f |cos
  // theta_o| over each hemisphere, so that albedo, eval, Sample's weights and the exports agree.
  if (absl::Status s =
          impl_->Integrate(*q, kAlbedoLevel, false, 3, &a.reflectance, &a.transmittance);
      !s.ok()) {
    return s;
  }
  return a;
}

// The partition is the capture's own: the leaves of the heaviest bracketing sample that has
// light on that side, taken to the query's frame by its lookup, clipped to the hemisphere; on
// each, Dunavant's rule on flat triangles of the leaf's barycentric coordinates with the exact
// solid angle, |det[a b c]| / |x|^3 (subdivided down to `level` of the sphere, and one level
// below every leaf, as Evaluate is smooth inside a leaf but not a polynomial there).
absl::Status BrdfQuery::Impl::Integrate(const internal::Bracket& q, int level, bool raw, int flags,
                                        std::vector<double>* r_out,
                                        std::vector<double>* t_out) const {
  std::vector<double> f(static_cast<size_t>(bins));
  for (bool t : {false, true}) {
    if (!(flags & (t ? 2 : 1))) continue;
    const internal::BracketEntry* best = nullptr;
    for (const internal::BracketEntry& e : q.entries) {
      if (index[t][e.incident].empty()) continue;
      if (best == nullptr || e.weight > best->weight) best = &e;
    }
    if (best == nullptr) continue;
    const Rotation tq = NeedsTransform(q, t) ? Transform(q.theta_deg, q.phi_deg, t) : Rotation();
    const Rotation r = Lookup(q, *best, t, tq);
    std::vector<double>& out = t ? *t_out : *r_out;
    index[t][best->incident].ForEachLeaf([&](const Triangle& leaf, int leaf_level) {
      const Triangle qt{r.ApplyInverse(leaf.a), r.ApplyInverse(leaf.b), r.ApplyInverse(leaf.c)};
      const SphericalPolygon p = ClipToHemisphere(qt, !t);
      if (p.n < 3) return;
      const double signed_det = Dot(qt.a, Cross(qt.b, qt.c));
      const double det = std::abs(signed_det);
      if (!(det > 0)) return;
      const std::array<Vec3, 3> inv = {Cross(qt.b, qt.c) / signed_det,
                                       Cross(qt.c, qt.a) / signed_det,
                                       Cross(qt.a, qt.b) / signed_det};
      using L = std::array<double, 3>;
      auto bary = [&](const Vec3& v) {
        const L l = {Dot(inv[0], v), Dot(inv[1], v), Dot(inv[2], v)};
        const double s = l[0] + l[1] + l[2];
        return L{l[0] / s, l[1] / s, l[2] / s};
      };
      const int levels = std::max(1, level - leaf_level);
      std::function<void(const L&, const L&, const L&, int)> rule = [&](const L& u, const L& v,
                                                                        const L& w, int depth) {
        if (depth < levels) {
          auto mid = [](const L& x, const L& y) {
            return L{0.5 * (x[0] + y[0]), 0.5 * (x[1] + y[1]), 0.5 * (x[2] + y[2])};
          };
          const L uv = mid(u, v), vw = mid(v, w), wu = mid(w, u);
          rule(u, uv, wu, depth + 1);
          rule(uv, v, vw, depth + 1);
          rule(wu, vw, w, depth + 1);
          rule(vw, wu, uv, depth + 1);
          return;
        }
        const double area =
            0.5 * std::abs(u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) +
                           u[2] * (v[0] * w[1] - v[1] * w[0]));
        for (const CubaturePoint& c : kDunavant8) {
          const Vec3 x = qt.a * (c.l[0] * u[0] + c.l[1] * v[0] + c.l[2] * w[0]) +
                         qt.b * (c.l[0] * u[1] + c.l[1] * v[1] + c.l[2] * w[1]) +
                         qt.c * (c.l[0] * u[2] + c.l[1] * v[2] + c.l[2] * w[2]);
          const double len = Length(x);
          const Vec3 d = x / len;
          if (t != (d.z < 0)) continue;  // on the horizon
          Evaluate(q, d, f.data(), raw);
          const double wgt = area * c.w * det * std::abs(d.z) / (len * len * len);
          for (size_t b = 0; b < f.size(); ++b) out[b] += wgt * f[b];
        }
      };
      const L p0 = bary(p.v[0]);
      for (int k = 1; k + 1 < p.n; ++k) rule(p0, bary(p.v[k]), bary(p.v[k + 1]), 0);
    });
  }
  return absl::OkStatus();
}

// Fritsch and Carlson's monotone slopes (as scipy's PchipInterpolator), per phi column, flag and
// bin, of the sampled albedos over the sampled thetas.
void BrdfQuery::Impl::PrepareKappa() {
  const std::vector<double>& th = grid.thetas();
  const size_t nt = th.size(), np = grid.phis().size(), nb = size_t(bins);
  if (nt < 2 || nb == 0) return;
  for (int t = 0; t < 2; ++t) {
    slope[t].assign(np * nt * nb, 0.0);
    for (size_t c = 0; c < np; ++c) {
      for (size_t b = 0; b < nb; ++b) {
        auto y = [&](size_t a) {
          const Sample& s = samples[size_t(grid.incident(a, c))];
          return b < s.sum[t].size() ? s.sum[t][b] : 0.0;
        };
        std::vector<double> h(nt - 1), del(nt - 1);
        for (size_t a = 0; a + 1 < nt; ++a) {
          h[a] = th[a + 1] - th[a];
          del[a] = (y(a + 1) - y(a)) / h[a];
        }
        auto m = [&](size_t a) -> double& { return slope[t][(c * nt + a) * nb + b]; };
        if (nt == 2) {
          m(0) = m(1) = del[0];
          continue;
        }
        for (size_t a = 1; a + 1 < nt; ++a) {
          if (del[a - 1] * del[a] <= 0) continue;
          const double w1 = 2 * h[a] + h[a - 1], w2 = h[a] + 2 * h[a - 1];
          m(a) = (w1 + w2) / (w1 / del[a - 1] + w2 / del[a]);
        }
        auto end = [](double h0, double h1, double d0, double d1) {
          double e = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
          if (e * d0 <= 0) return 0.0;
          if (d0 * d1 <= 0 && std::abs(e) > 3 * std::abs(d0)) return 3 * d0;
          return e;
        };
        m(0) = end(h[0], h[1], del[0], del[1]);
        m(nt - 1) = end(h[nt - 2], h[nt - 3], del[nt - 2], del[nt - 3]);
      }
    }
  }
  kappa.clear();
  for (size_t i = 0; i < 2 * np * (nt - 1); ++i) kappa.push_back(std::make_unique<KappaBlock>());
}

void BrdfQuery::Impl::TargetAlbedo(bool t, int c, int i, double u, double* out) const {
  const std::vector<double>& th = grid.thetas();
  const size_t nt = th.size(), nb = size_t(bins);
  const Sample& s0 = samples[size_t(grid.incident(size_t(i), size_t(c)))];
  const Sample& s1 = samples[size_t(grid.incident(size_t(i) + 1, size_t(c)))];
  const double h = th[size_t(i) + 1] - th[size_t(i)];
  // Cubic Hermite basis.
  const double h00 = (1 + 2 * u) * (1 - u) * (1 - u), h10 = u * (1 - u) * (1 - u);
  const double h01 = u * u * (3 - 2 * u), h11 = u * u * (u - 1);
  const double* m0 = &slope[t][(size_t(c) * nt + size_t(i)) * nb];
  const double* m1 = &slope[t][(size_t(c) * nt + size_t(i) + 1) * nb];
  for (size_t b = 0; b < nb; ++b) {
    const double y0 = b < s0.sum[t].size() ? s0.sum[t][b] : 0.0;
    const double y1 = b < s1.sum[t].size() ? s1.sum[t][b] : 0.0;
    out[b] = h00 * y0 + h10 * h * m0[b] + h01 * y1 + h11 * h * m1[b];
  }
}

void BrdfQuery::Impl::Kappa(const internal::Bracket& q, bool t, double* k) const {
  const size_t nt = grid.thetas().size(), np = grid.phis().size(), nb = size_t(bins);
  std::fill(k, k + nb, 0.0);
  const int i = q.theta_index;
  const double x = q.theta_t * kKappaSteps;
  const int j = std::min(int(x), kKappaSteps - 1);
  const double fr = x - j;
  const int cols[2] = {q.phi_a, q.phi_b};
  const double wc[2] = {1 - q.phi_t, q.phi_t};
  absl::InlinedVector<double, 64> target(nb);
  for (int n = 0; n < 2; ++n) {
    if (!(wc[n] > 0)) continue;
    const int c = cols[n];
    KappaBlock& blk = *kappa[(size_t(t) * np + size_t(c)) * (nt - 1) + size_t(i)];
    // The log mix's own integral at the nodes: at the ends the samples' sums (what their point
    // values integrate to), inside by quadrature.
    // Built once (double-checked: std::call_once cost ~0.5 us a call here).
    if (!blk.ready.load(std::memory_order_acquire)) {
      std::lock_guard<std::mutex> lock(blk.mu);
      if (!blk.ready.load(std::memory_order_relaxed)) {
        blk.k.assign(size_t(kKappaSteps + 1) * nb, 0.0);
        const Sample& s0 = samples[size_t(grid.incident(size_t(i), size_t(c)))];
        const Sample& s1 = samples[size_t(grid.incident(size_t(i) + 1, size_t(c)))];
        for (size_t b = 0; b < nb && b < s0.sum[t].size(); ++b) blk.k[b] = s0.sum[t][b];
        for (size_t b = 0; b < nb && b < s1.sum[t].size(); ++b) {
          blk.k[size_t(kKappaSteps) * nb + b] = s1.sum[t][b];
        }
        std::vector<double> r(nb), tr(nb);
        for (int node = 1; node < kKappaSteps; ++node) {
          const double u = double(node) / kKappaSteps;
          const double theta =
              grid.thetas()[size_t(i)] * (1 - u) + grid.thetas()[size_t(i) + 1] * u;
          absl::StatusOr<internal::Bracket> at = grid.Locate(theta, grid.phis()[size_t(c)]);
          if (!at.ok()) continue;
          std::fill(r.begin(), r.end(), 0.0);
          std::fill(tr.begin(), tr.end(), 0.0);
          if (!Integrate(*at, kKappaLevel, true, t ? 2 : 1, &r, &tr).ok()) continue;
          std::copy_n((t ? tr : r).begin(), nb, blk.k.begin() + long(size_t(node) * nb));
        }
        blk.ready.store(true, std::memory_order_release);
      }
    }
    // kappa = the interpolated albedo at the query over the mix's integral there, the latter
    // linear between nodes (for deltas, mixed linearly, it is exactly linear in theta).
    TargetAlbedo(t, c, i, q.theta_t, target.data());
    for (size_t b = 0; b < nb; ++b) {
      const double got = (1 - fr) * blk.k[size_t(j) * nb + b] + fr * blk.k[size_t(j + 1) * nb + b];
      const double kb =
          got > 1e-12 && target[b] > 0 ? std::clamp(target[b] / got, kKappaMin, kKappaMax) : 1.0;
      k[b] += wc[n] * kb;
    }
  }
}

namespace internal {

absl::StatusOr<std::vector<QueryAccess::Lookup>> QueryAccess::Lookups(const BrdfQuery& query,
                                                                      const proto::Direction& in) {
  const BrdfQuery::Impl& impl = *query.impl_;
  absl::StatusOr<Bracket> q = impl.grid.Locate(in.theta_deg(), in.phi_deg());
  if (!q.ok()) return q.status();
  std::vector<Lookup> out;
  for (bool t : {false, true}) {
    const Rotation tq =
        impl.NeedsTransform(*q, t) ? impl.Transform(q->theta_deg, q->phi_deg, t) : Rotation();
    for (const BracketEntry& e : q->entries) {
      out.push_back({e.incident, t, e.weight, impl.Lookup(*q, e, t, tq)});
    }
  }
  return out;
}

// A few recently used indexes, keyed by the sphere's address and a fingerprint of its contents
// (the incident directions, frames, every record's key, flag and first and last ratio), so a
// sphere changed in place at the same address is not served a stale index.
absl::StatusOr<std::shared_ptr<const BrdfQuery>> CachedQuery(const proto::BrdfSphere& sphere) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&h](uint64_t x) {  // one multiply-xorshift round per word: cheap per record
    h = (h ^ x) * 0x9E3779B97F4A7C15ull;
    h ^= h >> 29;
  };
  auto mixd = [&mix](double x) {
    uint64_t u;
    std::memcpy(&u, &x, 8);
    mix(u);
  };
  mix(reinterpret_cast<uintptr_t>(&sphere));
  mix(uint64_t(sphere.incident_size()));
  mix(uint64_t(sphere.wavelength_nm_size()));
  mixd(sphere.ambient_index());
  mixd(sphere.backing_index());
  for (const proto::IncidentSample& s : sphere.incident()) {
    mixd(s.incident().theta_deg());
    mixd(s.incident().phi_deg());
    mix(uint64_t(s.frame()));
    mix(uint64_t(s.records_size()));
    for (const proto::CellRecord& r : s.records()) {
      mix(r.key() ^ (r.transmitted() ? 1ull << 60 : 0));
      if (r.ratio_size()) {
        mixd(r.ratio(0));
        mixd(r.ratio(r.ratio_size() - 1));
      }
    }
  }
  struct Entry {
    uint64_t fingerprint;
    std::shared_ptr<const BrdfQuery> query;
  };
  static std::mutex mu;
  static std::list<Entry> cache;
  {
    std::lock_guard<std::mutex> lock(mu);
    for (auto it = cache.begin(); it != cache.end(); ++it) {
      if (it->fingerprint == h) {
        cache.splice(cache.begin(), cache, it);
        return cache.front().query;
      }
    }
  }
  absl::StatusOr<std::shared_ptr<const BrdfQuery>> q = BrdfQuery::Create(sphere);
  if (!q.ok()) return q.status();
  std::lock_guard<std::mutex> lock(mu);
  cache.push_front({h, *q});
  if (cache.size() > 4) cache.pop_back();
  return *q;
}

}  // namespace internal
}  // namespace gonio::storage
