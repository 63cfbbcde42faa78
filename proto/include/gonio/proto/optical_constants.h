// Optical constants (issue 28): a RefractiveIndex (constant, n,k table, Sellmeier, Cauchy or a
// shipped library table) checked, resolved and evaluated to N = n - i k per wavelength. Here, in
// gonio_proto, because the coordinator refuses a bad one at submit and the worker and the client
// (`gonio index`) evaluate the same definition.
#ifndef GONIO_PROTO_OPTICAL_CONSTANTS_H_
#define GONIO_PROTO_OPTICAL_CONSTANTS_H_

#include <complex>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/material.pb.h"
#include "gonio/proto/plan.h"

namespace gonio::proto {

// N = n - i k at one wavelength (k >= 0 absorbs).
struct OpticalConstant {
  double n = 1.0;
  double k = 0.0;
  std::complex<double> complex() const { return {n, -k}; }
};

// Limits on what a RefractiveIndex may say (beyond any real material in the optical range).
inline constexpr double kMaxIndexN = 20.0;
inline constexpr double kMaxIndexK = 100.0;
inline constexpr int kMaxSellmeierTerms = 16;

// A shipped table: its name, where its numbers come from, and its definition (never `library`).
struct LibraryEntry {
  std::string name;
  std::string source;
  RefractiveIndex index;
};

// The shipped names, in the order `gonio index --list` prints them.
std::vector<std::string> LibraryNames();

// The entry called `name` (exact, case-sensitive). NOT_FOUND listing the known names otherwise.
absl::StatusOr<LibraryEntry> LibraryIndex(std::string_view name);

// Checks what can be checked without a spectrum. INVALID_ARGUMENT whose message starts with
// `field` and the part at fault, e.g. "layers[0].refractive_index.table: wavelengths not
// increasing at row 3 (500 nm after 550 nm)"; an unknown library name lists the known ones.
absl::Status ValidateRefractiveIndex(const RefractiveIndex& index, const std::string& field);

// The checks that need the job's spectrum [min_nm, max_nm]: a table of more than one row covers
// it (the message says which end it misses), no Sellmeier pole lies inside it, and n stays in
// (0, kMaxIndexN] over it. Call after ValidateRefractiveIndex.
absl::Status ValidateRefractiveIndexOver(const RefractiveIndex& index, const std::string& field,
                                         double min_nm, double max_nm);

// The definition with a library name replaced by its entry's (a copy otherwise). NOT_FOUND for
// an unknown name.
absl::StatusOr<RefractiveIndex> ResolveLibrary(const RefractiveIndex& index);

// n and k at `wavelength_nm` of a resolved, validated index (no library form): a table is
// linear between rows and held beyond its ends; Sellmeier and Cauchy have k = 0.
OpticalConstant EvaluateIndex(const RefractiveIndex& resolved, double wavelength_nm);

// True when the index is the same at every wavelength (a constant or a one-row table; a library
// name is resolved first).
bool IsConstantIndex(const RefractiveIndex& resolved);

// A slot's index at each bin's centre: `index` when given (resolved here), else the legacy real
// constant `legacy`. NOT_FOUND for an unknown library name.
absl::StatusOr<std::vector<OpticalConstant>> IndexPerBin(const RefractiveIndex* index,
                                                         double legacy,
                                                         const std::vector<WavelengthBin>& bins);

}  // namespace gonio::proto

#endif  // GONIO_PROTO_OPTICAL_CONSTANTS_H_
