#include "gonio/client/presets.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "embedded_presets.h"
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
  return absl::NotFoundError(absl::StrCat(
      "unknown material '", arg, "': not a file, and not a preset (known: ", KnownNames(), ")"));
}

}  // namespace gonio::client
