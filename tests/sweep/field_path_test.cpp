// FIELD paths into a material by protobuf reflection (client/sweep/field_path.h).
#include "gonio/sweep/field_path.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gonio/proto/material_io.h"
#include "google/protobuf/text_format.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

proto::Material Paint() {
  proto::Material m;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(
      R"pb(name: "p"
           layers {
             index: 1.5
             thickness_um: 30
             top { flat {} }
             spheres { diameter_um: 1 }
           }
           layers {
             index: 1.4
             optical_thickness_nm: 300
             top { flat {} }
           }
           backing { kind: BLACK })pb",
      &m));
  return m;
}

TEST(SetField, SetsNestedAndIndexedFields) {
  proto::Material m = Paint();
  ASSERT_TRUE(sweep::SetField(&m, "layers[1].optical_thickness_nm", "250").ok());
  EXPECT_EQ(m.layers(1).optical_thickness_nm(), 250);
  ASSERT_TRUE(sweep::SetField(&m, "layers[0].spheres.diameter_um", " 2.5 ").ok());
  EXPECT_EQ(m.layers(0).spheres().diameter_um(), 2.5);
  // A oneof member is selected: the flat top becomes a Gaussian one.
  ASSERT_TRUE(sweep::SetField(&m, "layers[0].top.gaussian.rms_height_um", "3").ok());
  EXPECT_TRUE(m.layers(0).top().has_gaussian());
  EXPECT_EQ(m.layers(0).top().gaussian().rms_height_um(), 3);
  ASSERT_TRUE(sweep::SetField(&m, "backing.kind", "LAMBERTIAN").ok());
  EXPECT_EQ(m.backing().kind(), proto::Backing::LAMBERTIAN);
  ASSERT_TRUE(sweep::SetField(&m, "name", "variant").ok());
  EXPECT_EQ(m.name(), "variant");
  EXPECT_EQ(*sweep::GetNumber(m, "layers[1].optical_thickness_nm"), 250);
}

TEST(SetField, UnknownFieldListsTheNearest) {
  proto::Material m = Paint();
  const absl::Status s = sweep::SetField(&m, "layers[0].optical_thicknes_nm", "1");
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("no field 'optical_thicknes_nm' in Layer"));
  EXPECT_THAT(s.message(), HasSubstr("nearest: layers[0].optical_thickness_nm"));
  EXPECT_THAT(sweep::SetField(&m, "layer[0].index", "1").message(),
              HasSubstr("nearest: layers[0]"));
}

TEST(SetField, WrongTypeAndStructureAreErrors) {
  proto::Material m = Paint();
  EXPECT_THAT(sweep::SetField(&m, "layers[0].index", "abc").message(),
              HasSubstr("layers[0].index: 'abc' is not a number (double)"));
  EXPECT_THAT(sweep::SetField(&m, "backing.kind", "GREY").message(),
              HasSubstr("'GREY' is not one of BLACK, LAMBERTIAN, TRANSPARENT"));
  EXPECT_THAT(sweep::SetField(&m, "layers[2].index", "1").message(),
              HasSubstr("layers[2]: the material has 2 layers"));
  EXPECT_THAT(sweep::SetField(&m, "layers.index", "1").message(), HasSubstr("give an index"));
  EXPECT_THAT(sweep::SetField(&m, "layers[0].top", "1").message(), HasSubstr("is a message"));
  EXPECT_THAT(sweep::SetField(&m, "name.x", "1").message(), HasSubstr("not a message"));
  EXPECT_THAT(sweep::SetField(&m, "layers[x].index", "1").message(),
              HasSubstr("is not NAME or NAME[INDEX]"));
}

}  // namespace
}  // namespace gonio
