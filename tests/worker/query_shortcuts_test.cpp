// SampleGeometry::Next's shortcuts against the plain method: float deciding the candidates far
// from the ray's origin and from grazing (FloatDecides), skipping the sphere a ray has just left
// outwards, and asking the rough height fields only for segments that reach their heights, no
// farther than the rest of the scene's hit. They only save work whose outcome is already known,
// so every task must trace to the same exits, energies and segment count, bit for bit, as with
// set_strict_queries(true).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "geometry.h"
#include "gonio/client/presets.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/plan.h"
#include "ray_tree.h"

namespace gonio::worker {
namespace {

ChunkResult Trace(const proto::Material& material, double theta_deg, uint64_t rays, bool strict) {
  absl::StatusOr<std::unique_ptr<SampleGeometry>> geometry = SampleGeometry::Build(material);
  EXPECT_TRUE(geometry.ok()) << geometry.status();
  if (!geometry.ok()) return {};
  (*geometry)->set_strict_queries(strict);
  proto::SamplingPlan plan;
  plan.add_theta_deg(theta_deg);
  plan.set_rays(rays);
  plan = proto::WithDefaults(plan);
  proto::Direction incident;
  incident.set_theta_deg(theta_deg);
  const Task task = MakeTask(geometry->get(), material, plan, 0, incident);
  ChunkResult out;
  out.Reset(task.bins);
  RayTreeTracer tracer(task, &out);
  for (uint64_t r = 0; r < rays; ++r) tracer.TraceIncident(r);
  EXPECT_TRUE((*geometry)->status().ok()) << (*geometry)->status();
  return out;
}

// Counts what differs; exact comparisons throughout (the shortcuts change no arithmetic).
int Differences(const ChunkResult& a, const ChunkResult& b) {
  int d = a.segments != b.segments;
  d += a.samples.size() != b.samples.size();
  d += a.samples.power != b.samples.power;
  d += a.samples.source != b.samples.source;
  d += a.samples.transmitted != b.samples.transmitted;
  for (size_t i = 0; i < std::min(a.samples.size(), b.samples.size()); ++i) {
    const Vec3 &u = a.samples.direction[i], &v = b.samples.direction[i];
    d += u.x != v.x || u.y != v.y || u.z != v.z;
  }
  d += a.reflected != b.reflected;
  d += a.transmitted != b.transmitted;
  d += a.absorbed != b.absorbed;
  d += a.cut_off != b.cut_off;
  d += a.lost != b.lost;
  return d;
}

TEST(QueryShortcuts, TraceEveryGeometryKindBitForBitLikeThePlainMethod) {
  // Spheres of 80 um (under a rough top) and of 10 um, platelets, a rough interface alone, an
  // absorbing flat stack: each at a moderate and a steep incidence.
  const std::vector<std::string> presets = {"paint-rough-3", "paint-particle-10", "pearl",
                                            "rough-interface-3", "sunglasses"};
  for (const std::string& name : presets) {
    absl::StatusOr<proto::Material> material = client::LoadPreset(name);
    ASSERT_TRUE(material.ok()) << material.status();
    for (double theta : {30.0, 75.0}) {
      const ChunkResult fast = Trace(*material, theta, 200, false);
      const ChunkResult plain = Trace(*material, theta, 200, true);
      ASSERT_GT(plain.segments, 200u) << name;
      EXPECT_EQ(Differences(fast, plain), 0)
          << name << " at " << theta << " deg: " << fast.segments << " segments against "
          << plain.segments << ", " << fast.samples.size() << " exits against "
          << plain.samples.size();
      std::printf("%s at %g deg: %llu segments, %zu exits, identical\n", name.c_str(), theta,
                  static_cast<unsigned long long>(plain.segments), plain.samples.size());
    }
  }
}

// What no preset has: two rough fields (a rough top over a rough boundary between two layers),
// spheres in both layers, platelets under a rough top, and a Lambertian backing. Each field is
// asked only by the media it bounds, and a segment may reach one field's heights and not the
// other's.
TEST(QueryShortcuts, TwoRoughFieldsOverSpheresAndPlateletsBitForBitLikeThePlainMethod) {
  const absl::StatusOr<proto::Material> material = proto::ParseMaterialText(
      R"pb(
        name: "two-rough-fields"
        tile_width_um: 300
        layers {
          index: 1.4
          thickness_um: 60
          top { gaussian { rms_height_um: 2 correlation_length_um: 15 seed: 7 } }
          spheres { diameter_um: 12 index: 2.0 volume_fraction: 0.1 seed: 3 }
          platelets {
            width_um: 15
            coating_optical_thickness_nm: 122
            coating_index: 2.3
            mica_index: 1.58
            mica_min_thickness_nm: 100
            mica_max_thickness_nm: 200
            tilt_sigma_deg: 10
            count: 40
            seed: 5
          }
        }
        layers {
          index: 1.6
          thickness_um: 40
          top { gaussian { rms_height_um: 1.5 correlation_length_um: 10 seed: 11 } }
          spheres {
            diameter_um: 8
            index: 1.3
            volume_fraction: 0.15
            seed: 13
            absorption { wavelength_nm: 380 wavelength_nm: 780 value: 0.02 value: 0.001 }
          }
        }
        backing {
          kind: LAMBERTIAN
          reflectance { wavelength_nm: 380 wavelength_nm: 780 value: 0.8 value: 0.4 }
        }
      )pb",
      "two-rough-fields");
  ASSERT_TRUE(material.ok()) << material.status();
  ASSERT_TRUE(proto::ValidateMaterial(*material).ok()) << proto::ValidateMaterial(*material);
  for (double theta : {0.0, 50.0, 80.0}) {
    const ChunkResult fast = Trace(*material, theta, 300, false);
    const ChunkResult plain = Trace(*material, theta, 300, true);
    ASSERT_GT(plain.segments, 3000u) << theta;
    EXPECT_EQ(Differences(fast, plain), 0)
        << theta << " deg: " << fast.segments << " segments against " << plain.segments << ", "
        << fast.samples.size() << " exits against " << plain.samples.size();
    std::printf("two rough fields at %g deg: %llu segments, %zu exits, identical\n", theta,
                static_cast<unsigned long long>(plain.segments), plain.samples.size());
  }
}

}  // namespace
}  // namespace gonio::worker
