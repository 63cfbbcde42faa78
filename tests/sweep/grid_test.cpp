// --set parsing and the grid of variants (client/sweep/grid.h).
#include "gonio/sweep/grid.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "google/protobuf/text_format.h"

namespace gonio {
namespace {

using ::testing::HasSubstr;

proto::Material Film() {
  proto::Material m;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(
      R"pb(name: "f"
           layers {
             index: 2.3
             optical_thickness_nm: 310.5
             top { flat {} }
           }
           backing { kind: BLACK index: 1 })pb",
      &m));
  return m;
}

TEST(ParseSet, SplitsFieldAndValues) {
  absl::StatusOr<sweep::Parameter> p = sweep::ParseSet("layers[0].index = 1.5, 2 ,2.5");
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->field, "layers[0].index");
  EXPECT_EQ(p->values, (std::vector<std::string>{"1.5", "2", "2.5"}));
  EXPECT_THAT(sweep::ParseSet("layers[0].index").status().message(), HasSubstr("FIELD=V1"));
  EXPECT_THAT(sweep::ParseSet("layers[0].index=").status().message(), HasSubstr("empty range"));
  EXPECT_THAT(sweep::ParseSet("layers[0].index=1,,2").status().message(), HasSubstr("empty value"));
  EXPECT_THAT(sweep::ParseSet("=1").status().message(), HasSubstr("no FIELD"));
}

TEST(ExpandGrid, IsTheProductWithTheLastFastest) {
  const std::vector<sweep::Parameter> params = {{"layers[0].optical_thickness_nm", {"250", "370"}},
                                                {"layers[0].index", {"1.5", "2", "2.3"}}};
  absl::StatusOr<std::vector<sweep::Variant>> v = sweep::ExpandGrid(Film(), params, 380, 780);
  ASSERT_TRUE(v.ok()) << v.status();
  ASSERT_EQ(v->size(), 6u);
  EXPECT_EQ((*v)[1].values, (std::vector<std::string>{"250", "2"}));
  EXPECT_EQ((*v)[1].material.layers(0).index(), 2);
  EXPECT_EQ((*v)[5].material.layers(0).optical_thickness_nm(), 370);
  EXPECT_EQ((*v)[5].material.layers(0).index(), 2.3);
}

TEST(ExpandGrid, AnInvalidVariantStopsTheWholeGrid) {
  absl::StatusOr<std::vector<sweep::Variant>> v =
      sweep::ExpandGrid(Film(), {{"layers[0].index", {"1.5", "-2"}}}, 380, 780);
  EXPECT_EQ(v.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(v.status().message(), HasSubstr("variant layers[0].index=-2: layers[0].index"));
  EXPECT_FALSE(sweep::ExpandGrid(Film(), {}, 380, 780).ok());
  EXPECT_THAT(
      sweep::ExpandGrid(Film(), {{"name", {"a"}}, {"name", {"b"}}}, 380, 780).status().message(),
      HasSubstr("given twice"));
}

}  // namespace
}  // namespace gonio
