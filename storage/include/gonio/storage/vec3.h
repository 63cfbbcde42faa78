// Double-precision 3-vectors for directions and positions (DESIGN.md: phase needs double).
#ifndef GONIO_STORAGE_VEC3_H_
#define GONIO_STORAGE_VEC3_H_

#include <cmath>

namespace gonio {

struct Vec3 {
  double x = 0, y = 0, z = 0;
  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}
  constexpr Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3 operator-() const { return {-x, -y, -z}; }
  constexpr Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3 operator/(double s) const { return {x / s, y / s, z / s}; }
  Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
  constexpr bool operator==(const Vec3&) const = default;
};
constexpr Vec3 operator*(double s, const Vec3& v) { return v * s; }
constexpr double Dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
constexpr Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double Length(const Vec3& v) { return std::sqrt(Dot(v, v)); }
inline Vec3 Normalize(const Vec3& v) { return v / Length(v); }

constexpr double kPi = 3.14159265358979323846;
constexpr double Radians(double deg) { return deg * (kPi / 180.0); }
constexpr double Degrees(double rad) { return rad * (180.0 / kPi); }

// BRDF convention (DESIGN.md): a direction points away from the surface, theta from the normal
// +z, phi from +x towards +y. theta > 90 is below the surface (BTDF).
inline Vec3 DirectionFromAngles(double theta_deg, double phi_deg) {
  const double t = Radians(theta_deg), p = Radians(phi_deg);
  return {std::sin(t) * std::cos(p), std::sin(t) * std::sin(p), std::cos(t)};
}

}  // namespace gonio

#endif  // GONIO_STORAGE_VEC3_H_
