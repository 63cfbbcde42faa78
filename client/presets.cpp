#include "gonio/client/presets.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embedded_presets.h"
#include "gonio/proto/edit_distance.h"
#include "gonio/proto/material_io.h"

namespace gonio::client {
namespace {

const internal::EmbeddedPreset* FindPreset(const std::string& name) {
  for (const internal::EmbeddedPreset& p : internal::EmbeddedPresets()) {
    if (name == p.name) return &p;
  }
  return nullptr;
}

std::string KnownNames() { return absl::StrJoin(ListPresets(), ", "); }

absl::Status UnknownPreset(const std::string& name) {
  return absl::NotFoundError(
      absl::StrCat("unknown preset '", name, "' (known: ", KnownNames(), ")"));
}

}  // namespace

std::vector<std::string> ListPresets() {
  std::vector<std::string> names;
  for (const internal::EmbeddedPreset& p : internal::EmbeddedPresets()) names.push_back(p.name);
  // By name: the files' order puts "pearl-3coat.textproto" before "pearl.textproto".
  std::sort(names.begin(), names.end());
  return names;
}

absl::StatusOr<std::string> PresetText(const std::string& name) {
  const internal::EmbeddedPreset* p = FindPreset(name);
  if (p == nullptr) {
    return UnknownPreset(name);
  }
  return std::string(p->text);
}

absl::StatusOr<proto::Material> LoadPreset(const std::string& name) {
  const internal::EmbeddedPreset* p = FindPreset(name);
  if (p == nullptr) {
    return UnknownPreset(name);
  }
  // The preset's name is the source of its parse errors, as a file's path would be.
  return proto::ParseMaterialText(p->text, name);
}

absl::StatusOr<proto::Material> ResolveMaterial(const std::string& arg) {
  std::error_code ec;
  // A file wins over a preset of the same name, so a user's own file is never shadowed.
  if (std::filesystem::is_regular_file(arg, ec)) return proto::LoadMaterialFile(arg);
  if (FindPreset(arg) != nullptr) return LoadPreset(arg);
  // What looks like a path (a folder in it, or a material file's extension) was meant as one.
  const std::string ext = std::filesystem::path(arg).extension().string();
  if (arg.find('/') != std::string::npos || ext == ".textproto" || ext == ".txtpb" ||
      ext == ".pbtxt" || ext == ".txt") {
    if (std::filesystem::exists(arg, ec)) {
      return absl::InvalidArgumentError(absl::StrCat(arg, ": not a regular file"));
    }
    return absl::NotFoundError(absl::StrCat(arg, ": no such file"));
  }
  const std::string near = NearestPreset(arg);
  return absl::NotFoundError(
      absl::StrCat("unknown material '", arg, "': not a file, and not a preset",
                   near.empty() ? "" : absl::StrCat("; did you mean '", near, "'?"),
                   " (known: ", KnownNames(), ")"));
}

std::string NearestPreset(const std::string& name) {
  std::string best;
  size_t best_d = std::max<size_t>(2, name.size() / 3) + 1;  // close enough to be a typo
  for (const std::string& p : ListPresets()) {
    const size_t d = proto::EditDistance(name, p, /*ignore_case=*/true);
    if (d < best_d) best_d = d, best = p;
  }
  return best;
}

}  // namespace gonio::client
