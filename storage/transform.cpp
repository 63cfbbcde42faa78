#include "gonio/storage/transform.h"

#include <algorithm>
#include <cmath>

#include "gonio/proto/material_io.h"

namespace gonio::storage {
namespace {

// cos and sin of b = phi + 180 degrees, as -cos(phi) and -sin(phi): exact for phi = 0, where
// sin(pi) in double would be 1.2e-16 rather than 0.
void MirrorAzimuth(double phi_deg, double* cos_b, double* sin_b) {
  const double p = Radians(phi_deg);
  *cos_b = -std::cos(p);
  *sin_b = -std::sin(p);
}

}  // namespace

Rotation ReflectionTransform(double theta_deg, double phi_deg) {
  double cb, sb;
  MirrorAzimuth(phi_deg, &cb, &sb);
  const double t = Radians(theta_deg);
  const double ct = std::cos(t), st = std::sin(t);
  Rotation r;
  r.r0 = {ct * cb, ct * sb, -st};
  r.r1 = {-sb, cb, 0};
  r.r2 = {st * cb, st * sb, ct};
  return r;
}

double IdealTransmissionThetaDeg(double theta_deg, double n_ambient, double n_backing) {
  if (n_ambient == n_backing) return theta_deg;
  const double s = n_ambient / n_backing * std::sin(Radians(theta_deg));
  if (s >= 1) return 90.0;  // total internal reflection: no transmitted direction
  return Degrees(std::asin(s));
}

Rotation TransmissionTransform(double theta_deg, double phi_deg, double n_ambient,
                               double n_backing) {
  double cb, sb;
  MirrorAzimuth(phi_deg, &cb, &sb);
  const double u = Radians(IdealTransmissionThetaDeg(theta_deg, n_ambient, n_backing));
  const double cu = std::cos(u), su = std::sin(u);
  Rotation r;
  r.r0 = {-cu * cb, -cu * sb, -su};
  r.r1 = {-sb, cb, 0};
  r.r2 = {su * cb, su * sb, -cu};
  return r;
}

Rotation CaptureFrame::ExitTransform(bool transmitted) const {
  if (!specular) return Rotation();
  if (transmitted) return TransmissionTransform(theta_deg, phi_deg, n_ambient, n_backing);
  return ReflectionTransform(theta_deg, phi_deg);
}

CaptureFrame CaptureFrameFor(const proto::Material& m, const proto::Direction& incident) {
  CaptureFrame f;
  f.theta_deg = incident.theta_deg();
  f.phi_deg = incident.phi_deg();
  f.n_ambient = proto::AmbientIndex(m);
  f.n_backing =
      m.backing().kind() == proto::Backing::TRANSPARENT ? proto::BackingIndex(m) : f.n_ambient;
  return f;
}

}  // namespace gonio::storage
