// The variants of a sweep: one --set 'FIELD=V1,V2,...' per parameter, their Cartesian product.
#ifndef GONIO_SWEEP_GRID_H_
#define GONIO_SWEEP_GRID_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "gonio/material.pb.h"

namespace gonio::sweep {

struct Parameter {
  std::string field;                // a FIELD path (field_path.h)
  std::vector<std::string> values;  // as given, in order
};

// Parses "FIELD=V1,V2,..." (spaces around items ignored). INVALID_ARGUMENT "--set '...': ..."
// for a missing '=', an empty FIELD, no values (an empty range), or an empty item.
absl::StatusOr<Parameter> ParseSet(const std::string& spec);

struct Variant {
  std::vector<std::string> values;  // one per parameter, in parameter order
  proto::Material material;         // the base with every value set, validated
};

// Every combination, the last parameter varying fastest, each applied to a copy of `base` with
// SetField and checked with proto::ValidateMaterial and, over [min_nm, max_nm],
// ValidateMaterialOver. The first failure is returned (INVALID_ARGUMENT naming the field and the
// value) and no variant is returned, so a bad value stops the sweep before anything runs.
// INVALID_ARGUMENT too for no parameters, one field given twice, or more than `max_variants`.
absl::StatusOr<std::vector<Variant>> ExpandGrid(const proto::Material& base,
                                                const std::vector<Parameter>& parameters,
                                                double min_nm, double max_nm,
                                                size_t max_variants = 1000);

}  // namespace gonio::sweep

#endif  // GONIO_SWEEP_GRID_H_
