#include "gonio/sweep/grid.h"

#include <set>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "gonio/proto/material_io.h"
#include "gonio/sweep/field_path.h"

namespace gonio::sweep {

absl::StatusOr<Parameter> ParseSet(const std::string& spec) {
  auto bad = [&spec](absl::string_view what) {
    return absl::InvalidArgumentError(absl::StrCat("--set '", spec, "': ", what));
  };
  const size_t eq = spec.find('=');
  if (eq == std::string::npos) return bad("expected FIELD=V1,V2,...");
  Parameter p;
  p.field = std::string(absl::StripAsciiWhitespace(spec.substr(0, eq)));
  if (p.field.empty()) return bad("no FIELD before '='");
  const std::string list = std::string(absl::StripAsciiWhitespace(spec.substr(eq + 1)));
  if (list.empty()) return bad("no values (an empty range)");
  for (absl::string_view item : absl::StrSplit(list, ',')) {
    item = absl::StripAsciiWhitespace(item);
    if (item.empty()) return bad("an empty value in the list");
    p.values.emplace_back(item);
  }
  return p;
}

absl::StatusOr<std::vector<Variant>> ExpandGrid(const proto::Material& base,
                                                const std::vector<Parameter>& parameters,
                                                double min_nm, double max_nm, size_t max_variants) {
  if (parameters.empty()) return absl::InvalidArgumentError("--set: give at least one FIELD=V,...");
  std::set<std::string> seen;
  size_t count = 1;
  for (const Parameter& p : parameters) {
    if (!seen.insert(p.field).second) {
      return absl::InvalidArgumentError(absl::StrCat("--set: ", p.field, " is given twice"));
    }
    if (p.values.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("--set ", p.field, ": no values"));
    }
    count *= p.values.size();
    if (count > max_variants) {
      return absl::InvalidArgumentError(
          absl::StrCat("--set: the grid has more than ", max_variants, " variants"));
    }
  }
  std::vector<Variant> out;
  std::vector<size_t> at(parameters.size(), 0);
  for (size_t n = 0; n < count; ++n) {
    Variant v;
    v.material = base;
    for (size_t k = 0; k < parameters.size(); ++k) {
      const std::string& value = parameters[k].values[at[k]];
      v.values.push_back(value);
      if (absl::Status s = SetField(&v.material, parameters[k].field, value); !s.ok()) return s;
    }
    absl::Status s = proto::ValidateMaterial(v.material);
    if (s.ok()) s = proto::ValidateMaterialOver(v.material, min_nm, max_nm);
    if (!s.ok()) {
      std::vector<std::string> assigned;
      for (size_t k = 0; k < parameters.size(); ++k) {
        assigned.push_back(absl::StrCat(parameters[k].field, "=", v.values[k]));
      }
      return absl::InvalidArgumentError(
          absl::StrCat("variant ", absl::StrJoin(assigned, " "), ": ", s.message()));
    }
    out.push_back(std::move(v));
    for (size_t k = parameters.size(); k-- > 0;) {  // the last parameter fastest
      if (++at[k] < parameters[k].values.size()) break;
      at[k] = 0;
    }
  }
  return out;
}

}  // namespace gonio::sweep
