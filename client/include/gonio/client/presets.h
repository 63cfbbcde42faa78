// Shipped material presets, and turning a MATERIAL argument (a file or a preset name) into a
// validated material.
#ifndef GONIO_CLIENT_PRESETS_H_
#define GONIO_CLIENT_PRESETS_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/material.pb.h"

namespace gonio::client {

// Names of the shipped presets, sorted: "glass-pane", "thin-film-218.5", ... The eight thin films
// are those of the paper's Figure 9. The preset sources are client/presets/NAME.textproto.
std::vector<std::string> ListPresets();

// The protobuf text of a preset (as shipped, comments included); NOT_FOUND when there is none.
absl::StatusOr<std::string> PresetText(const std::string& name);

// A preset parsed and validated; NOT_FOUND listing the known names when there is none.
absl::StatusOr<proto::Material> LoadPreset(const std::string& name);

// MATERIAL as the CLI takes it: a path to an existing file is parsed as a text-format material
// (errors read "FILE:LINE:COLUMN: ..." or "FILE: field: ..."); otherwise `arg` must name a preset
// exactly. What looks like a path (a '/' in it, or a .textproto/.txtpb/.pbtxt/.txt extension)
// and does not exist: NOT_FOUND "FILE: no such file". Else NOT_FOUND "unknown material 'x': not
// a file, and not a preset; did you mean 'y'? (known: ...)", the suggestion when a preset is
// within a few edits.
absl::StatusOr<proto::Material> ResolveMaterial(const std::string& arg);

// The preset nearest to `name` in edit distance (case-insensitive) if within max(2, length / 3)
// edits, else "".
std::string NearestPreset(const std::string& name);

}  // namespace gonio::client

#endif  // GONIO_CLIENT_PRESETS_H_
