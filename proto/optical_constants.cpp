#include "gonio/proto/optical_constants.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "gonio/proto/material_io.h"
#include "optical_constants_internal.h"

namespace gonio::proto {
namespace {

absl::Status Invalid(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat(field, ": ", what));
}

bool GoodN(double n) { return std::isfinite(n) && n > 0.0 && n <= kMaxIndexN; }

std::string KnownNames() { return absl::StrJoin(LibraryNames(), ", "); }

// Points at which a formula's n is checked over a spectrum (its ends included).
constexpr int kFormulaChecks = 256;

double SellmeierN2(const Sellmeier& s, double nm) {
  const double l2 = (nm * 1e-3) * (nm * 1e-3);
  double n2 = 1.0;
  for (int i = 0; i < s.b_size(); ++i) n2 += s.b(i) * l2 / (l2 - s.c_um2(i));
  return n2;
}

double CauchyN(const Cauchy& c, double nm) {
  const double l2 = (nm * 1e-3) * (nm * 1e-3);
  return c.a() + c.b_um2() / l2 + c.c_um4() / (l2 * l2);
}

// Where one real value stands for a varying index (an optical thickness, a medium's optical path;
// proto/material_io.h), it is n at the reference wavelength, so a formula must give one there.
constexpr double kReferenceNm = 550.0;  // proto::kReferenceWavelengthNm
absl::Status ValidateAtReference(double n, bool real, const std::string& f) {
  if (!real || !GoodN(n)) {
    return Invalid(f, absl::StrCat("n at ", kReferenceNm,
                                   " nm (the reference wavelength of an optical thickness) must "
                                   "be in (0, ",
                                   kMaxIndexN, "], got ", real ? n : NAN));
  }
  return absl::OkStatus();
}

absl::Status ValidateTable(const NkTable& t, const std::string& f) {
  const int rows = t.wavelength_nm_size();
  if (rows < 1) return Invalid(f, "a table needs at least one row (wavelength_nm, n, k)");
  if (rows > kMaxSpectrumSamples) {
    return Invalid(f, absl::StrCat("at most ", kMaxSpectrumSamples, " rows, got ", rows));
  }
  if (t.n_size() != rows) {
    return Invalid(f, absl::StrCat("wavelength_nm has ", rows, " rows but n has ", t.n_size()));
  }
  if (t.k_size() != rows && t.k_size() != 0) {
    return Invalid(f, absl::StrCat("wavelength_nm has ", rows, " rows but k has ", t.k_size(),
                                   " (give one k per row, or none for k = 0)"));
  }
  for (int i = 0; i < rows; ++i) {
    const double w = t.wavelength_nm(i);
    if (!std::isfinite(w) || w <= 0.0) {
      return Invalid(f, absl::StrCat("wavelength_nm at row ", i, " must be positive, got ", w));
    }
    if (i > 0 && !(w > t.wavelength_nm(i - 1))) {
      return Invalid(f, absl::StrCat("wavelengths not increasing at row ", i, " (", w, " nm after ",
                                     t.wavelength_nm(i - 1), " nm)"));
    }
    if (!GoodN(t.n(i))) {
      return Invalid(
          f, absl::StrCat("n at row ", i, " must be in (0, ", kMaxIndexN, "], got ", t.n(i)));
    }
    if (t.k_size() > 0) {
      const double k = t.k(i);
      if (!std::isfinite(k) || k < 0.0 || k > kMaxIndexK) {
        return Invalid(f, absl::StrCat("k at row ", i, " must be in [0, ", kMaxIndexK,
                                       "] (k >= 0 absorbs; k < 0 would amplify), got ", k));
      }
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateSellmeier(const Sellmeier& s, const std::string& f) {
  if (s.b_size() < 1 || s.b_size() > kMaxSellmeierTerms) {
    return Invalid(f, absl::StrCat("needs 1 to ", kMaxSellmeierTerms, " terms, got ", s.b_size()));
  }
  if (s.c_um2_size() != s.b_size()) {
    return Invalid(f, absl::StrCat("b has ", s.b_size(), " terms but c_um2 has ", s.c_um2_size()));
  }
  for (int i = 0; i < s.b_size(); ++i) {
    if (!std::isfinite(s.b(i)) || std::abs(s.b(i)) > 1e6) {
      return Invalid(f, absl::StrCat("b[", i, "] must be finite, got ", s.b(i)));
    }
    if (!std::isfinite(s.c_um2(i)) || s.c_um2(i) < 0.0 || s.c_um2(i) > 1e8) {
      return Invalid(f, absl::StrCat("c_um2[", i,
                                     "] (a resonance wavelength squared, um^2) must "
                                     "be in [0, 1e8], got ",
                                     s.c_um2(i)));
    }
  }
  const double n2 = SellmeierN2(s, kReferenceNm);
  return ValidateAtReference(std::sqrt(std::max(0.0, n2)), n2 > 0.0, f);
}

absl::Status ValidateCauchy(const Cauchy& c, const std::string& f) {
  if (!GoodN(c.a())) {
    return Invalid(f, absl::StrCat("a must be in (0, ", kMaxIndexN, "], got ", c.a()));
  }
  if (!std::isfinite(c.b_um2()) || !std::isfinite(c.c_um4())) {
    return Invalid(f, "b_um2 and c_um4 must be finite");
  }
  return ValidateAtReference(CauchyN(c, kReferenceNm), true, f);
}

// A resolved index's checks over [min_nm, max_nm]; `f` names the form (".table", ...).
absl::Status ValidateOver(const RefractiveIndex& r, const std::string& f, double min_nm,
                          double max_nm) {
  switch (r.form_case()) {
    case RefractiveIndex::kTable: {
      const NkTable& t = r.table();
      const int rows = t.wavelength_nm_size();
      if (rows <= 1) return absl::OkStatus();  // one row: the same everywhere
      const double lo = t.wavelength_nm(0), hi = t.wavelength_nm(rows - 1);
      if (lo > min_nm) {
        return Invalid(
            f, absl::StrCat("covers ", lo, "-", hi, " nm but the job's spectrum starts at ", min_nm,
                            " nm (its short end is not covered)"));
      }
      if (hi < max_nm) {
        return Invalid(
            f, absl::StrCat("covers ", lo, "-", hi, " nm but the job's spectrum ends at ", max_nm,
                            " nm (its long end is not covered)"));
      }
      return absl::OkStatus();
    }
    case RefractiveIndex::kSellmeier: {
      const Sellmeier& s = r.sellmeier();
      for (int i = 0; i < s.c_um2_size(); ++i) {
        const double pole_nm = 1e3 * std::sqrt(s.c_um2(i));
        if (pole_nm >= min_nm && pole_nm <= max_nm) {
          return Invalid(
              f, absl::StrCat("the pole of term ", i, " (lambda^2 = c_um2[", i, "], at ", pole_nm,
                              " nm) lies inside the job's spectrum ", min_nm, "-", max_nm, " nm"));
        }
      }
      for (int q = 0; q <= kFormulaChecks; ++q) {
        const double nm = min_nm + (max_nm - min_nm) * q / kFormulaChecks;
        const double n2 = SellmeierN2(s, nm);
        if (!(n2 > 0.0) || !GoodN(std::sqrt(n2))) {
          return Invalid(f, absl::StrCat("n^2 = ", n2, " at ", nm, " nm; n must be in (0, ",
                                         kMaxIndexN, "] over the job's spectrum"));
        }
      }
      return absl::OkStatus();
    }
    case RefractiveIndex::kCauchy:
      for (int q = 0; q <= kFormulaChecks; ++q) {
        const double nm = min_nm + (max_nm - min_nm) * q / kFormulaChecks;
        if (const double n = CauchyN(r.cauchy(), nm); !GoodN(n)) {
          return Invalid(f, absl::StrCat("n = ", n, " at ", nm, " nm; n must be in (0, ",
                                         kMaxIndexN, "] over the job's spectrum"));
        }
      }
      return absl::OkStatus();
    default:
      return absl::OkStatus();
  }
}

std::string FormName(const RefractiveIndex& r) {
  switch (r.form_case()) {
    case RefractiveIndex::kConstant:
      return ".constant";
    case RefractiveIndex::kTable:
      return ".table";
    case RefractiveIndex::kSellmeier:
      return ".sellmeier";
    case RefractiveIndex::kCauchy:
      return ".cauchy";
    case RefractiveIndex::kLibrary:
      return ".library";
    default:
      return "";
  }
}

}  // namespace

std::vector<std::string> LibraryNames() {
  std::vector<std::string> names;
  for (const LibraryEntry& e : internal::Library()) names.push_back(e.name);
  return names;
}

absl::StatusOr<LibraryEntry> LibraryIndex(std::string_view name) {
  for (const LibraryEntry& e : internal::Library()) {
    if (e.name == name) return e;
  }
  return absl::NotFoundError(absl::StrCat("unknown optical-constant table '", std::string(name),
                                          "'; known: ", KnownNames()));
}

absl::Status ValidateRefractiveIndex(const RefractiveIndex& r, const std::string& field) {
  switch (r.form_case()) {
    case RefractiveIndex::kConstant:
      if (!GoodN(r.constant())) {
        return Invalid(field + ".constant",
                       absl::StrCat("n must be in (0, ", kMaxIndexN, "], got ", r.constant()));
      }
      return absl::OkStatus();
    case RefractiveIndex::kTable:
      return ValidateTable(r.table(), field + ".table");
    case RefractiveIndex::kSellmeier:
      return ValidateSellmeier(r.sellmeier(), field + ".sellmeier");
    case RefractiveIndex::kCauchy:
      return ValidateCauchy(r.cauchy(), field + ".cauchy");
    case RefractiveIndex::kLibrary:
      if (!LibraryIndex(r.library()).ok()) {
        return Invalid(field + ".library",
                       absl::StrCat("unknown name '", r.library(), "'; known: ", KnownNames()));
      }
      return absl::OkStatus();
    default:
      return Invalid(field, "needs one of constant, table, sellmeier, cauchy or library");
  }
}

absl::Status ValidateRefractiveIndexOver(const RefractiveIndex& r, const std::string& field,
                                         double min_nm, double max_nm) {
  const std::string f = field + FormName(r);
  if (r.form_case() == RefractiveIndex::kLibrary) {
    absl::StatusOr<LibraryEntry> e = LibraryIndex(r.library());
    if (!e.ok()) return Invalid(f, std::string(e.status().message()));
    return ValidateOver(e->index, absl::StrCat(f, " '", r.library(), "'"), min_nm, max_nm);
  }
  return ValidateOver(r, f, min_nm, max_nm);
}

absl::StatusOr<RefractiveIndex> ResolveLibrary(const RefractiveIndex& r) {
  if (r.form_case() != RefractiveIndex::kLibrary) return r;
  absl::StatusOr<LibraryEntry> e = LibraryIndex(r.library());
  if (!e.ok()) return e.status();
  return e->index;
}

OpticalConstant EvaluateIndex(const RefractiveIndex& r, double nm) {
  switch (r.form_case()) {
    case RefractiveIndex::kConstant:
      return {r.constant(), 0.0};
    case RefractiveIndex::kTable: {
      const NkTable& t = r.table();
      const int rows = t.wavelength_nm_size();
      auto k_at = [&t](int i) { return t.k_size() > 0 ? t.k(i) : 0.0; };
      if (rows == 0) return {};
      if (rows == 1 || nm <= t.wavelength_nm(0)) return {t.n(0), k_at(0)};
      if (nm >= t.wavelength_nm(rows - 1)) return {t.n(rows - 1), k_at(rows - 1)};
      const int hi = static_cast<int>(
          std::upper_bound(t.wavelength_nm().begin(), t.wavelength_nm().end(), nm) -
          t.wavelength_nm().begin());
      const int lo = hi - 1;
      const double u = (nm - t.wavelength_nm(lo)) / (t.wavelength_nm(hi) - t.wavelength_nm(lo));
      return {t.n(lo) + u * (t.n(hi) - t.n(lo)), k_at(lo) + u * (k_at(hi) - k_at(lo))};
    }
    case RefractiveIndex::kSellmeier:
      return {std::sqrt(std::max(0.0, SellmeierN2(r.sellmeier(), nm))), 0.0};
    case RefractiveIndex::kCauchy:
      return {CauchyN(r.cauchy(), nm), 0.0};
    case RefractiveIndex::kLibrary: {
      absl::StatusOr<LibraryEntry> e = LibraryIndex(r.library());
      return e.ok() ? EvaluateIndex(e->index, nm) : OpticalConstant{};
    }
    default:
      return {};
  }
}

bool IsConstantIndex(const RefractiveIndex& r) {
  if (r.form_case() == RefractiveIndex::kLibrary) {
    absl::StatusOr<LibraryEntry> e = LibraryIndex(r.library());
    return e.ok() && IsConstantIndex(e->index);
  }
  return r.form_case() == RefractiveIndex::kConstant ||
         (r.form_case() == RefractiveIndex::kTable && r.table().wavelength_nm_size() == 1);
}

absl::StatusOr<std::vector<OpticalConstant>> IndexPerBin(const RefractiveIndex* index,
                                                         double legacy,
                                                         const std::vector<WavelengthBin>& bins) {
  std::vector<OpticalConstant> out(bins.size(), OpticalConstant{legacy, 0.0});
  if (index == nullptr) return out;
  absl::StatusOr<RefractiveIndex> r = ResolveLibrary(*index);
  if (!r.ok()) return r.status();
  for (size_t i = 0; i < bins.size(); ++i) out[i] = EvaluateIndex(*r, bins[i].center_nm);
  return out;
}

}  // namespace gonio::proto
