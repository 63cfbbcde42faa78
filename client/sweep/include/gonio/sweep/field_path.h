// FIELD paths into a material as its text format names them: `layers[0].optical_thickness_nm`,
// `layers[1].spheres.diameter_um`, `layers[0].top.gaussian.rms_height_um`, `backing.index`.
#ifndef GONIO_SWEEP_FIELD_PATH_H_
#define GONIO_SWEEP_FIELD_PATH_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "gonio/material.pb.h"

namespace gonio::sweep {

// Sets the field `path` of `material` from `value` (text: a number, true/false, an enum value's
// name, or a string), creating the messages on the way (a oneof member such as top.gaussian is
// selected). A repeated message needs an index within its size (layers[2] of a two-layer
// material is an error: variants change values, not structure). INVALID_ARGUMENT naming the path:
//   unknown field: "layers[0].optical_thicknes_nm: no field optical_thicknes_nm in Layer; nearest:
//   layers[0].optical_thickness_nm, layers[0].thickness_um, ..." (by edit distance);
//   a value of the wrong type: "layers[0].index: 'abc' is not a number (double)".
// On error `material` may be partly changed (callers set fields on a copy).
absl::Status SetField(proto::Material* material, absl::string_view path, absl::string_view value);

// The value of a numeric or boolean field at `path` as a double, for the sweep table; NOT_FOUND
// or INVALID_ARGUMENT as SetField's.
absl::StatusOr<double> GetNumber(const proto::Material& material, absl::string_view path);

}  // namespace gonio::sweep

#endif  // GONIO_SWEEP_FIELD_PATH_H_
