// The direction transforms Tr and Tt of the paper's section 3.3. Before capture, every reflected
// exit is rotated by Tr and every transmitted exit by Tt of its incident direction, so that the
// mirror direction and the ideal transmission direction both land at the pole +z of the capture
// sphere; a smooth pane then needs only the (at most four) cells around the pole for every
// incident angle. Evaluation applies the inverse to the cells. Both are proper rotations, so
// cells stay spherical triangles with the same solid angle.
#ifndef GONIO_STORAGE_TRANSFORM_H_
#define GONIO_STORAGE_TRANSFORM_H_

#include "gonio/capture.pb.h"
#include "gonio/material.pb.h"
#include "gonio/storage/vec3.h"

namespace gonio::storage {

// An orthonormal matrix given by its rows: Apply is M v, ApplyInverse is M^T v.
struct Rotation {
  Vec3 r0{1, 0, 0}, r1{0, 1, 0}, r2{0, 0, 1};
  Vec3 Apply(const Vec3& v) const { return {Dot(r0, v), Dot(r1, v), Dot(r2, v)}; }
  Vec3 ApplyInverse(const Vec3& v) const { return r0 * v.x + r1 * v.y + r2 * v.z; }
};

// r applied to d, with results within 1e-12 of +z or -z put exactly on the axis. Tr and Tt
// leave the mirror and ideal transmission directions some 1e-16 off the pole, which is a vertex
// of four cells; without this, rounding would share one delta among them, and a query at the
// mirror direction could miss the cells its rays went to.
inline Vec3 ToCaptureFrame(const Rotation& r, const Vec3& d) {
  Vec3 v = r.Apply(d);
  if (v.x * v.x + v.y * v.y < 1e-24) v = {0, 0, v.z < 0 ? -1.0 : 1.0};
  return v;
}

// Tr of incident direction (theta, phi) in degrees: a rotation of -(phi + 180) about the normal,
// then of -theta about y. It takes the mirror direction (theta, phi + 180) to +z. Rows:
//   ( cos t cos b,  cos t sin b, -sin t)
//   (-sin b,        cos b,        0    )      b = phi + 180 degrees, t = theta
//   ( sin t cos b,  sin t sin b,  cos t)
Rotation ReflectionTransform(double theta_deg, double phi_deg);

// The polar angle (degrees, from -z) of the ideal transmission direction below a stack of flat
// layers between media of index n_ambient (above) and n_backing (below): Snell's law, n sin is
// conserved through every layer. Past the critical angle there is no transmitted direction and
// the grazing one (90) is used, so the frame moves continuously with theta across it.
double IdealTransmissionThetaDeg(double theta_deg, double n_ambient, double n_backing);

// Tt: a rotation of -(phi + 180) about the normal, then of -(180 - theta_t) about y, taking the
// ideal transmission direction (180 - theta_t, phi + 180) to +z. Rows:
//   (-cos u cos b, -cos u sin b, -sin u)
//   (-sin b,        cos b,        0    )      u = theta_t
//   ( sin u cos b,  sin u sin b, -cos u)
Rotation TransmissionTransform(double theta_deg, double phi_deg, double n_ambient,
                               double n_backing);

// What one incident direction's capture needs: the direction as planned (degrees) and the two
// indices of Tt. `specular` false is the surface frame: no rotation, records CELL_FRAME_SURFACE.
struct CaptureFrame {
  double theta_deg = 0, phi_deg = 0;
  double n_ambient = 1, n_backing = 1;
  bool specular = true;

  proto::CellFrame cell_frame() const {
    return specular ? proto::CELL_FRAME_SPECULAR : proto::CELL_FRAME_SURFACE;
  }
  // Tr for reflected exits, Tt for transmitted ones; the identity in the surface frame.
  Rotation ExitTransform(bool transmitted) const;
};

// The specular frame of `incident` for material m: AmbientIndex(m), and BackingIndex(m) for a
// TRANSPARENT backing. An opaque backing (BLACK, LAMBERTIAN) transmits nothing; should a
// transmitted exit occur anyway its Tt is the straight-through one (n_backing = n_ambient).
CaptureFrame CaptureFrameFor(const proto::Material& m, const proto::Direction& incident);

// The identity frame (records in CELL_FRAME_SURFACE), for hand-made or legacy trees.
inline CaptureFrame SurfaceFrame() {
  CaptureFrame f;
  f.specular = false;
  return f;
}

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_TRANSFORM_H_
