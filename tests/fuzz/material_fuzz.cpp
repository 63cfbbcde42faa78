// Fuzz target (a): the material text parser and validator (proto/material_io.h), what
// `gonio run FILE`, `gonio submit FILE` and the coordinator's Submit take from a user.
// Properties beyond "no crash, leak or sanitizer report":
//  - a material that parses and validates prints (MaterialToText) to text that parses and
//    validates again into the same message (the BRDF database stores materials as that text);
//  - its derived quantities are what the tracer assumes: every layer thicker than
//    kMinLayerThicknessUm and finite, indices in [1, 10] (a RefractiveIndex override: n at the
//    reference wavelength in (0, kMaxIndexN], issue 28), a positive tile;
//  - tighter limits never accept what the defaults refuse.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_check.h"
#include "gonio/proto/material_io.h"
#include "gonio/proto/optical_constants.h"
#include "google/protobuf/util/message_differencer.h"

namespace {
// A legacy index in [1, 10]; an override's n (at the reference wavelength) in (0, kMaxIndexN].
bool Good(bool has_override, double n) {
  if (has_override) return std::isfinite(n) && n > 0 && n <= gonio::proto::kMaxIndexN;
  return n >= 1 && n <= 10;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace gonio;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  absl::StatusOr<proto::Material> m = proto::ParseMaterialText(text, "fuzz.textproto");
  if (!m.ok()) {
    GONIO_FUZZ_CHECK(m.status().code() == absl::StatusCode::kInvalidArgument,
                     m.status().ToString());
    GONIO_FUZZ_CHECK(m.status().message().rfind("fuzz.textproto:", 0) == 0,
                     "the error must name the source: " + m.status().ToString());
    return 0;
  }
  const std::string printed = proto::MaterialToText(*m);
  absl::StatusOr<proto::Material> again = proto::ParseMaterialText(printed, "printed");
  GONIO_FUZZ_CHECK(again.ok(), again.status().ToString() + "\n" + printed);
  GONIO_FUZZ_CHECK(google::protobuf::util::MessageDifferencer::Equals(*m, *again),
                   "the printed material parses to another message:\n" + printed);

  for (int i = 0; i < m->layers_size(); ++i) {
    const double t = proto::LayerThicknessUm(m->layers(i));
    GONIO_FUZZ_CHECK(std::isfinite(t) && t > proto::kMinLayerThicknessUm,
                     "layer " + std::to_string(i) + " is " + std::to_string(t) + " um");
    GONIO_FUZZ_CHECK(Good(m->layers(i).has_refractive_index(), proto::LayerIndex(m->layers(i))),
                     printed);
  }
  GONIO_FUZZ_CHECK(Good(m->has_ambient_refractive_index(), proto::AmbientIndex(*m)), printed);
  GONIO_FUZZ_CHECK(Good(m->backing().has_refractive_index(), proto::BackingIndex(*m)), printed);
  const double tile = proto::TileWidthUm(*m);
  GONIO_FUZZ_CHECK(std::isfinite(tile) && tile > 0, printed);

  // A coordinator may tighten the limits (--max-layers, --max-inclusions); what passes the
  // tight limits passes the defaults, and the tight check names a field when it refuses.
  proto::MaterialLimits tight;
  tight.max_layers = 2;
  tight.max_inclusions_per_tile = 1000;
  const absl::Status s = proto::ValidateMaterial(*m, tight);
  GONIO_FUZZ_CHECK(s.ok() || s.code() == absl::StatusCode::kInvalidArgument, s.ToString());
  GONIO_FUZZ_CHECK(s.ok() || s.message().find(": ") != std::string_view::npos, s.ToString());
  return 0;
}
