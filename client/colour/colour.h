// Colorimetry of a binned reflectance spectrum: CIE 1931 XYZ (2 degree observer) under the CIE
// D65 illuminant, CIELAB relative to the D65 perfect reflecting diffuser, and chroma C*ab.
// Formulas of CIE 015:2018 (Colorimetry, 4th ed.; also ISO/CIE 11664-1, -2, -4).
//
// The colour-matching functions and the D65 spectral power distribution are embedded tables at
// 5 nm over 360-830 nm (colour.cpp). They are CIE 015's tables; the same values are shipped by
// Debian's colord-data (/usr/share/colord/cmf/CIE1931-2deg-XYZ.cmf, .../illuminant/CIE-D65.sp),
// but that package is a desktop colour daemon's data and not a dependency of gonio, so the few
// kilobytes are carried here instead of being read at run time.
#ifndef GONIO_CLIENT_COLOUR_H_
#define GONIO_CLIENT_COLOUR_H_

#include <vector>

#include "absl/status/statusor.h"
#include "gonio/proto/plan.h"

namespace gonio::client {

struct Xyz {
  double x = 0, y = 0, z = 0;
};

struct Lab {
  double l = 0, a = 0, b = 0;
  double Chroma() const;  // C*ab = sqrt(a*^2 + b*^2)
};

// The standard observer: CIE 1931 (2 degrees, the default everywhere) or CIE 1964 (10 degrees,
// what multi-angle colour standards such as ASTM E2194 ask for).
enum class Observer { kTwoDegree, kTenDegree };

// The tables at one 5 nm node (linearly interpolated between nodes, zero outside 360-830 nm).
struct ColourMatch {
  double x_bar = 0, y_bar = 0, z_bar = 0;  // CIE 1931 2 degree observer
  double d65 = 0;                          // relative SPD, 100 at 560 nm
};
ColourMatch ColourMatchAt(double nm);
// The same with the chosen observer's colour-matching functions in x_bar, y_bar, z_bar.
ColourMatch ColourMatchAt(double nm, Observer observer);

// Tristimulus values of a spectrum given as one value per bin, the value holding over the whole
// bin [lo_nm, hi_nm] (a bin's value is an average: proto::WavelengthBins):
//   X = k sum_b R_b int_{bin b} S(l) x_bar(l) dl,  k = 100 / sum_b int_{bin b} S(l) y_bar(l) dl,
// S being D65. The integrals are exact for the piecewise-linear tables. k normalises over the
// same bins, so a perfect reflector (R = 1 in every bin) has Y = 100 exactly. Bins must not
// overlap and must lie in 360-830 nm. INVALID_ARGUMENT when the sizes differ, there are no bins,
// a bin is empty or outside the tables, or a value is not finite.
absl::StatusOr<Xyz> ReflectanceToXyz(const std::vector<proto::WavelengthBin>& bins,
                                     const std::vector<double>& reflectance);
absl::StatusOr<Xyz> ReflectanceToXyz(const std::vector<proto::WavelengthBin>& bins,
                                     const std::vector<double>& reflectance, Observer observer);

// CIELAB (CIE 015:2018, eq. 8.1-8.3) relative to `white` (its Y must be positive).
Lab XyzToLab(const Xyz& xyz, const Xyz& white);

// L*a*b* of a binned reflectance under D65, relative to the perfect reflector over the same bins
// (so R = 1 everywhere is L* = 100, a* = b* = 0, and a flat 0.18 is L* = 49.50, C* = 0).
absl::StatusOr<Lab> ReflectanceToLab(const std::vector<proto::WavelengthBin>& bins,
                                     const std::vector<double>& reflectance);
absl::StatusOr<Lab> ReflectanceToLab(const std::vector<proto::WavelengthBin>& bins,
                                     const std::vector<double>& reflectance, Observer observer);

// The CIEDE2000 colour difference (CIE 142-2001) as Sharma, Wu and Dalal give it ("The CIEDE2000
// color-difference formula: implementation notes, supplementary test data, and mathematical
// observations", Color Res. Appl. 30, 21-30, 2005), parametric factors kL = kC = kH = 1.
// Symmetric in its arguments.
double DeltaE2000(const Lab& lab1, const Lab& lab2);

// Chromaticity coordinates x = X / (X + Y + Z), y = Y / (X + Y + Z).
struct Chromaticity {
  double x = 0, y = 0;
};
Chromaticity ChromaticityOf(const Xyz& xyz);

// Linear sRGB (IEC 61966-2-1:1999; primaries of ITU-R BT.709, D65 white) of XYZ on the scale where
// the white's Y is 1 (divide ReflectanceToXyz's values by 100): D65 white gives (1, 1, 1) to about
// 1e-4, the rounding of the standard's 4-digit matrix. Out-of-gamut colours have components below
// 0 or above 1; no clipping here.
struct Rgb {
  double r = 0, g = 0, b = 0;
};
Rgb XyzToLinearSrgb(const Xyz& xyz);

// The sRGB transfer curve (IEC 61966-2-1, eq. for V'): linear [0, 1] to encoded [0, 1]; input
// clamped to [0, 1] first, NaN giving 0.
double SrgbEncode(double linear);

// Per-bin weights such that XYZ (white Y = 1) of a binned reflectance R under D65 is
// sum_b R_b * w[b] -- ReflectanceToXyz's integrals, computed once so that a renderer can turn
// a spectrum into a colour with three dot products. Errors as ReflectanceToXyz's.
absl::StatusOr<std::vector<Xyz>> XyzWeightsD65(const std::vector<proto::WavelengthBin>& bins);

// A displayable colour for monochromatic light of wavelength nm (for labelling plot curves): the
// chromaticity of the spectral locus taken to linear sRGB, desaturated towards white until it
// is inside the gamut (adding the least white), then scaled so its largest component is 1.
// Outside 360-830 nm: grey (0.5, 0.5, 0.5).
Rgb WavelengthDisplayColour(double nm);

}  // namespace gonio::client

#endif  // GONIO_CLIENT_COLOUR_H_
