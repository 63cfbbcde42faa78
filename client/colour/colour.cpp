// CIE colorimetry of binned spectra (colour.h). The data tables are CIE 015:2018's: Table 1 (the
// CIE 1931 standard colorimetric observer, 5 nm) and the CIE standard illuminant D65 (5 nm), over
// 360-830 nm; identical to Debian colord-data's CIE1931-2deg-XYZ.cmf and CIE-D65.sp.
#include "colour.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"

namespace gonio::client {
namespace {

struct ColourRow {
  int nm;
  double x_bar, y_bar, z_bar, d65;
};

// clang-format off
constexpr ColourRow kTable[] = {
    {360, 0.0001299, 0.000003917, 0.0006061, 46.6383},
    {365, 0.0002321, 0.000006965, 0.001086, 49.3637},
    {370, 0.0004149, 0.00001239, 0.001946, 52.0891},
    {375, 0.0007416, 0.00002202, 0.003486, 51.0323},
    {380, 0.001368, 0.000039, 0.006450001, 49.9755},
    {385, 0.002236, 0.000064, 0.01054999, 52.3118},
    {390, 0.004243, 0.00012, 0.02005001, 54.6482},
    {395, 0.00765, 0.000217, 0.03621, 68.7015},
    {400, 0.01431, 0.000396, 0.06785001, 82.7549},
    {405, 0.02319, 0.00064, 0.1102, 87.1204},
    {410, 0.04351, 0.00121, 0.2074, 91.486},
    {415, 0.07763, 0.00218, 0.3713, 92.4589},
    {420, 0.13438, 0.004, 0.6456, 93.4318},
    {425, 0.21477, 0.0073, 1.0390501, 90.057},
    {430, 0.2839, 0.0116, 1.3856, 86.6823},
    {435, 0.3285, 0.01684, 1.62296, 95.7736},
    {440, 0.34828, 0.023, 1.74706, 104.865},
    {445, 0.34806, 0.0298, 1.7826, 110.936},
    {450, 0.3362, 0.038, 1.77211, 117.008},
    {455, 0.3187, 0.048, 1.7441, 117.41},
    {460, 0.2908, 0.06, 1.6692, 117.812},
    {465, 0.2511, 0.0739, 1.5281, 116.336},
    {470, 0.19536, 0.09098, 1.28764, 114.861},
    {475, 0.1421, 0.1126, 1.0419, 115.392},
    {480, 0.09564, 0.13902, 0.8129501, 115.923},
    {485, 0.05795001, 0.1693, 0.6162, 112.367},
    {490, 0.03201, 0.20802, 0.46518, 108.811},
    {495, 0.0147, 0.2586, 0.3533, 109.082},
    {500, 0.0049, 0.323, 0.272, 109.354},
    {505, 0.0024, 0.4073, 0.2123, 108.578},
    {510, 0.0093, 0.503, 0.1582, 107.802},
    {515, 0.0291, 0.6082, 0.1117, 106.296},
    {520, 0.06327, 0.71, 0.07824999, 104.79},
    {525, 0.1096, 0.7932, 0.05725001, 106.239},
    {530, 0.1655, 0.862, 0.04216, 107.689},
    {535, 0.2257499, 0.9148501, 0.02984, 106.047},
    {540, 0.2904, 0.954, 0.0203, 104.405},
    {545, 0.3597, 0.9803, 0.0134, 104.225},
    {550, 0.4334499, 0.9949501, 0.008749999, 104.046},
    {555, 0.5120501, 1.0, 0.005749999, 102.023},
    {560, 0.5945, 0.995, 0.0039, 100.0},
    {565, 0.6784, 0.9786, 0.002749999, 98.1671},
    {570, 0.7621, 0.952, 0.0021, 96.3342},
    {575, 0.8425, 0.9154, 0.0018, 96.0611},
    {580, 0.9163, 0.87, 0.001650001, 95.788},
    {585, 0.9786, 0.8163, 0.0014, 92.2368},
    {590, 1.0263, 0.757, 0.0011, 88.6856},
    {595, 1.0567, 0.6949, 0.001, 89.3459},
    {600, 1.0622, 0.631, 0.0008, 90.0062},
    {605, 1.0456, 0.5668, 0.0006, 89.8026},
    {610, 1.0026, 0.503, 0.00034, 89.5991},
    {615, 0.9384, 0.4412, 0.00024, 88.6489},
    {620, 0.8544499, 0.381, 0.00019, 87.6987},
    {625, 0.7514, 0.321, 0.0001, 85.4936},
    {630, 0.6424, 0.265, 0.00004999999, 83.2886},
    {635, 0.5419, 0.217, 0.00003, 83.4939},
    {640, 0.4479, 0.175, 0.00002, 83.6992},
    {645, 0.3608, 0.1382, 0.00001, 81.863},
    {650, 0.2835, 0.107, 0.0, 80.0268},
    {655, 0.2187, 0.0816, 0.0, 80.1207},
    {660, 0.1649, 0.061, 0.0, 80.2146},
    {665, 0.1212, 0.04458, 0.0, 81.2462},
    {670, 0.0874, 0.032, 0.0, 82.2778},
    {675, 0.0636, 0.0232, 0.0, 80.281},
    {680, 0.04677, 0.017, 0.0, 78.2842},
    {685, 0.0329, 0.01192, 0.0, 74.0027},
    {690, 0.0227, 0.00821, 0.0, 69.7213},
    {695, 0.01584, 0.005723, 0.0, 70.6652},
    {700, 0.01135916, 0.004102, 0.0, 71.6091},
    {705, 0.008110916, 0.002929, 0.0, 72.979},
    {710, 0.005790346, 0.002091, 0.0, 74.349},
    {715, 0.004109457, 0.001484, 0.0, 67.9765},
    {720, 0.002899327, 0.001047, 0.0, 61.604},
    {725, 0.00204919, 0.00074, 0.0, 65.7448},
    {730, 0.001439971, 0.00052, 0.0, 69.8856},
    {735, 0.0009999493, 0.0003611, 0.0, 72.4863},
    {740, 0.0006900786, 0.0002492, 0.0, 75.087},
    {745, 0.0004760213, 0.0001719, 0.0, 69.3398},
    {750, 0.0003323011, 0.00012, 0.0, 63.5927},
    {755, 0.0002348261, 0.0000848, 0.0, 55.0054},
    {760, 0.0001661505, 0.00006, 0.0, 46.4182},
    {765, 0.000117413, 0.0000424, 0.0, 56.6118},
    {770, 0.00008307527, 0.00003, 0.0, 66.8054},
    {775, 0.00005870652, 0.0000212, 0.0, 65.0941},
    {780, 0.00004150994, 0.00001499, 0.0, 63.3828},
    {785, 0.00002935326, 0.0000106, 0.0, 63.8434},
    {790, 0.00002067383, 0.0000074657, 0.0, 64.304},
    {795, 0.00001455977, 0.0000052578, 0.0, 61.8779},
    {800, 0.00001025398, 0.0000037029, 0.0, 59.4519},
    {805, 0.000007221456, 0.0000026078, 0.0, 55.7054},
    {810, 0.000005085868, 0.0000018366, 0.0, 51.959},
    {815, 0.000003581652, 0.0000012934, 0.0, 54.6998},
    {820, 0.000002522525, 0.00000091093, 0.0, 57.4406},
    {825, 0.000001776509, 0.00000064153, 0.0, 58.8765},
    {830, 0.000001251141, 0.00000045181, 0.0, 60.3125},
};

// The CIE 1964 standard colorimetric observer (10 degrees), 5 nm over 360-830 nm: CIE 015:2018
// Table 2 (ISO/CIE 11664-1), as distributed by the CIE (and by CVRL's cie1964 tables); the nodes
// are kTable's. Used for the multi-angle colour readings of `gonio measure` (ASTM E2194 asks for
// the 10 degree observer).
struct Observer10Row {
  int nm;
  double x_bar, y_bar, z_bar;
};
constexpr Observer10Row kTable10[] = {
    {360, 1.222e-07, 1.3398e-08, 5.35027e-07},
    {365, 9.1927e-07, 1.0065e-07, 4.0283e-06},
    {370, 5.9586e-06, 6.511e-07, 2.61437e-05},
    {375, 3.3266e-05, 3.625e-06, 0.00014622},
    {380, 0.000159952, 1.7364e-05, 0.000704776},
    {385, 0.00066244, 7.156e-05, 0.0029278},
    {390, 0.0023616, 0.0002534, 0.0104822},
    {395, 0.0072423, 0.0007685, 0.032344},
    {400, 0.0191097, 0.0020044, 0.0860109},
    {405, 0.0434, 0.004509, 0.19712},
    {410, 0.084736, 0.008756, 0.389366},
    {415, 0.140638, 0.014456, 0.65676},
    {420, 0.204492, 0.021391, 0.972542},
    {425, 0.264737, 0.029497, 1.2825},
    {430, 0.314679, 0.038676, 1.55348},
    {435, 0.357719, 0.049602, 1.7985},
    {440, 0.383734, 0.062077, 1.96728},
    {445, 0.386726, 0.074704, 2.0273},
    {450, 0.370702, 0.089456, 1.9948},
    {455, 0.342957, 0.106256, 1.9007},
    {460, 0.302273, 0.128201, 1.74537},
    {465, 0.254085, 0.152761, 1.5549},
    {470, 0.195618, 0.18519, 1.31756},
    {475, 0.132349, 0.21994, 1.0302},
    {480, 0.080507, 0.253589, 0.772125},
    {485, 0.041072, 0.297665, 0.57006},
    {490, 0.016172, 0.339133, 0.415254},
    {495, 0.005132, 0.395379, 0.302356},
    {500, 0.003816, 0.460777, 0.218502},
    {505, 0.015444, 0.53136, 0.159249},
    {510, 0.037465, 0.606741, 0.112044},
    {515, 0.071358, 0.68566, 0.082248},
    {520, 0.117749, 0.761757, 0.060709},
    {525, 0.172953, 0.82333, 0.04305},
    {530, 0.236491, 0.875211, 0.030451},
    {535, 0.304213, 0.92381, 0.020584},
    {540, 0.376772, 0.961988, 0.013676},
    {545, 0.451584, 0.9822, 0.007918},
    {550, 0.529826, 0.991761, 0.003988},
    {555, 0.616053, 0.99911, 0.001091},
    {560, 0.705224, 0.99734, 0.0},
    {565, 0.793832, 0.98238, 0.0},
    {570, 0.878655, 0.955552, 0.0},
    {575, 0.951162, 0.915175, 0.0},
    {580, 1.01416, 0.868934, 0.0},
    {585, 1.0743, 0.825623, 0.0},
    {590, 1.11852, 0.777405, 0.0},
    {595, 1.1343, 0.720353, 0.0},
    {600, 1.12399, 0.658341, 0.0},
    {605, 1.0891, 0.593878, 0.0},
    {610, 1.03048, 0.527963, 0.0},
    {615, 0.95074, 0.461834, 0.0},
    {620, 0.856297, 0.398057, 0.0},
    {625, 0.75493, 0.339554, 0.0},
    {630, 0.647467, 0.283493, 0.0},
    {635, 0.53511, 0.228254, 0.0},
    {640, 0.431567, 0.179828, 0.0},
    {645, 0.34369, 0.140211, 0.0},
    {650, 0.268329, 0.107633, 0.0},
    {655, 0.2043, 0.081187, 0.0},
    {660, 0.152568, 0.060281, 0.0},
    {665, 0.11221, 0.044096, 0.0},
    {670, 0.0812606, 0.0318004, 0.0},
    {675, 0.05793, 0.0226017, 0.0},
    {680, 0.0408508, 0.0159051, 0.0},
    {685, 0.028623, 0.0111303, 0.0},
    {690, 0.0199413, 0.0077488, 0.0},
    {695, 0.013842, 0.0053751, 0.0},
    {700, 0.00957688, 0.00371774, 0.0},
    {705, 0.0066052, 0.00256456, 0.0},
    {710, 0.00455263, 0.00176847, 0.0},
    {715, 0.0031447, 0.00122239, 0.0},
    {720, 0.00217496, 0.00084619, 0.0},
    {725, 0.0015057, 0.00058644, 0.0},
    {730, 0.00104476, 0.00040741, 0.0},
    {735, 0.00072745, 0.000284041, 0.0},
    {740, 0.000508258, 0.00019873, 0.0},
    {745, 0.00035638, 0.00013955, 0.0},
    {750, 0.000250969, 9.8428e-05, 0.0},
    {755, 0.00017773, 6.9819e-05, 0.0},
    {760, 0.00012639, 4.9737e-05, 0.0},
    {765, 9.0151e-05, 3.55405e-05, 0.0},
    {770, 6.45258e-05, 2.5486e-05, 0.0},
    {775, 4.6339e-05, 1.83384e-05, 0.0},
    {780, 3.34117e-05, 1.3249e-05, 0.0},
    {785, 2.4209e-05, 9.6196e-06, 0.0},
    {790, 1.76115e-05, 7.0128e-06, 0.0},
    {795, 1.2855e-05, 5.1298e-06, 0.0},
    {800, 9.41363e-06, 3.76473e-06, 0.0},
    {805, 6.913e-06, 2.77081e-06, 0.0},
    {810, 5.09347e-06, 2.04613e-06, 0.0},
    {815, 3.7671e-06, 1.51677e-06, 0.0},
    {820, 2.79531e-06, 1.12809e-06, 0.0},
    {825, 2.082e-06, 8.4216e-07, 0.0},
    {830, 1.55314e-06, 6.297e-07, 0.0},
};
// clang-format on

constexpr int kRows = sizeof(kTable) / sizeof(kTable[0]);
constexpr double kFirstNm = 360.0, kStepNm = 5.0, kLastNm = kFirstNm + kStepNm * (kRows - 1);
static_assert(kTable[0].nm == 360 && kTable[kRows - 1].nm == 830);
static_assert(sizeof(kTable10) / sizeof(kTable10[0]) == kRows && kTable10[kRows - 1].nm == 830);

// D65 times one colour-matching function, the weight of eq. 7.1 of CIE 015.
struct Weights {
  double x = 0, y = 0, z = 0;
};

Weights WeightsAt(double nm, Observer observer) {
  const ColourMatch m = ColourMatchAt(nm, observer);
  return {m.d65 * m.x_bar, m.d65 * m.y_bar, m.d65 * m.z_bar};
}

// The integral of S * (x_bar, y_bar, z_bar) over [lo, hi]. Between two table nodes both factors
// are linear, so their product is a quadratic and Simpson's rule on each piece is exact.
Weights Integrate(double lo, double hi, Observer observer) {
  Weights sum;
  double a = lo;
  while (a < hi) {
    const double next_node = kFirstNm + kStepNm * (std::floor((a - kFirstNm) / kStepNm) + 1.0);
    const double b = std::min(hi, next_node);
    const Weights fa = WeightsAt(a, observer), fm = WeightsAt(0.5 * (a + b), observer),
                  fb = WeightsAt(b, observer);
    const double h = (b - a) / 6.0;
    sum.x += h * (fa.x + 4.0 * fm.x + fb.x);
    sum.y += h * (fa.y + 4.0 * fm.y + fb.y);
    sum.z += h * (fa.z + 4.0 * fm.z + fb.z);
    a = b;
  }
  return sum;
}

// CIE 015:2018 eq. 8.3: the cube root, with a linear segment near black.
double LabF(double t) {
  constexpr double kDelta = 6.0 / 29.0;
  if (t > kDelta * kDelta * kDelta) return std::cbrt(t);
  return t / (3.0 * kDelta * kDelta) + 4.0 / 29.0;
}

absl::Status Invalid(const std::string& what) { return absl::InvalidArgumentError(what); }

}  // namespace

double Lab::Chroma() const { return std::hypot(a, b); }

ColourMatch ColourMatchAt(double nm) { return ColourMatchAt(nm, Observer::kTwoDegree); }

ColourMatch ColourMatchAt(double nm, Observer observer) {
  if (!(nm >= kFirstNm && nm <= kLastNm)) return {};
  const double u = (nm - kFirstNm) / kStepNm;
  const int i = std::min(static_cast<int>(u), kRows - 2);
  const double f = u - i;
  const ColourRow& p = kTable[i];
  const ColourRow& q = kTable[i + 1];
  auto mix = [f](double v0, double v1) { return v0 + f * (v1 - v0); };
  if (observer == Observer::kTenDegree) {
    const Observer10Row& p10 = kTable10[i];
    const Observer10Row& q10 = kTable10[i + 1];
    return {mix(p10.x_bar, q10.x_bar), mix(p10.y_bar, q10.y_bar), mix(p10.z_bar, q10.z_bar),
            mix(p.d65, q.d65)};
  }
  return {mix(p.x_bar, q.x_bar), mix(p.y_bar, q.y_bar), mix(p.z_bar, q.z_bar), mix(p.d65, q.d65)};
}

absl::StatusOr<Xyz> ReflectanceToXyz(const std::vector<proto::WavelengthBin>& bins,
                                     const std::vector<double>& reflectance) {
  return ReflectanceToXyz(bins, reflectance, Observer::kTwoDegree);
}

absl::StatusOr<Xyz> ReflectanceToXyz(const std::vector<proto::WavelengthBin>& bins,
                                     const std::vector<double>& reflectance, Observer observer) {
  if (bins.empty()) return Invalid("bins: no wavelength bins");
  if (bins.size() != reflectance.size()) {
    return Invalid(
        absl::StrCat("reflectance: ", reflectance.size(), " values for ", bins.size(), " bins"));
  }
  Xyz xyz;
  double white_y = 0.0;
  for (size_t b = 0; b < bins.size(); ++b) {
    const proto::WavelengthBin& bin = bins[b];
    const std::string f = absl::StrCat("bins[", b, "]");
    if (!(bin.lo_nm < bin.hi_nm)) {
      return Invalid(absl::StrCat(f, ": empty bin [", bin.lo_nm, ", ", bin.hi_nm, "] nm"));
    }
    if (bin.lo_nm < kFirstNm || bin.hi_nm > kLastNm) {
      return Invalid(absl::StrCat(f, ": [", bin.lo_nm, ", ", bin.hi_nm,
                                  "] nm is outside the CIE tables (360-830 nm)"));
    }
    if (b > 0 && bin.lo_nm < bins[b - 1].hi_nm) {
      return Invalid(absl::StrCat(f, ": overlaps the previous bin or is out of order"));
    }
    if (!std::isfinite(reflectance[b])) {
      return Invalid(absl::StrCat("reflectance[", b, "]: not finite"));
    }
    const Weights w = Integrate(bin.lo_nm, bin.hi_nm, observer);
    xyz.x += reflectance[b] * w.x;
    xyz.y += reflectance[b] * w.y;
    xyz.z += reflectance[b] * w.z;
    white_y += w.y;
  }
  if (!(white_y > 0.0)) return Invalid("bins: the observer sees nothing in these bins");
  const double k = 100.0 / white_y;
  return Xyz{k * xyz.x, k * xyz.y, k * xyz.z};
}

Lab XyzToLab(const Xyz& xyz, const Xyz& white) {
  const double fx = LabF(xyz.x / white.x), fy = LabF(xyz.y / white.y), fz = LabF(xyz.z / white.z);
  return {116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)};
}

absl::StatusOr<Lab> ReflectanceToLab(const std::vector<proto::WavelengthBin>& bins,
                                     const std::vector<double>& reflectance) {
  return ReflectanceToLab(bins, reflectance, Observer::kTwoDegree);
}

absl::StatusOr<Lab> ReflectanceToLab(const std::vector<proto::WavelengthBin>& bins,
                                     const std::vector<double>& reflectance, Observer observer) {
  absl::StatusOr<Xyz> xyz = ReflectanceToXyz(bins, reflectance, observer);
  if (!xyz.ok()) return xyz.status();
  absl::StatusOr<Xyz> white =
      ReflectanceToXyz(bins, std::vector<double>(bins.size(), 1.0), observer);
  if (!white.ok()) return white.status();
  return XyzToLab(*xyz, *white);
}

Chromaticity ChromaticityOf(const Xyz& xyz) {
  const double sum = xyz.x + xyz.y + xyz.z;
  return {xyz.x / sum, xyz.y / sum};
}

Rgb XyzToLinearSrgb(const Xyz& c) {
  // IEC 61966-2-1:1999, section 5.2 (XYZ to linear RGB for D65).
  return {3.2406 * c.x - 1.5372 * c.y - 0.4986 * c.z, -0.9689 * c.x + 1.8758 * c.y + 0.0415 * c.z,
          0.0557 * c.x - 0.2040 * c.y + 1.0570 * c.z};
}

double SrgbEncode(double v) {
  if (!(v > 0)) return 0.0;
  if (v >= 1) return 1.0;
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

absl::StatusOr<std::vector<Xyz>> XyzWeightsD65(const std::vector<proto::WavelengthBin>& bins) {
  std::vector<Xyz> w(bins.size());
  std::vector<double> unit(bins.size(), 0.0);
  for (size_t b = 0; b < bins.size(); ++b) {
    unit.assign(bins.size(), 0.0);
    unit[b] = 1.0;
    absl::StatusOr<Xyz> x = ReflectanceToXyz(bins, unit);
    if (!x.ok()) return x.status();
    w[b] = {x->x / 100.0, x->y / 100.0, x->z / 100.0};
  }
  if (bins.empty()) return Invalid("bins: no wavelength bins");
  return w;
}

Rgb WavelengthDisplayColour(double nm) {
  if (!(nm >= kFirstNm && nm <= kLastNm)) return {0.5, 0.5, 0.5};
  const ColourMatch m = ColourMatchAt(nm);
  const double sum = m.x_bar + m.y_bar + m.z_bar;
  if (!(sum > 0)) return {0.5, 0.5, 0.5};
  // The locus chromaticity (scale is irrelevant: normalised below), then the least D65 white
  // (equal linear components) that brings every component to >= 0.
  Rgb c = XyzToLinearSrgb({m.x_bar / sum, m.y_bar / sum, m.z_bar / sum});
  const double low = std::min({c.r, c.g, c.b});
  if (low < 0) c = {c.r - low, c.g - low, c.b - low};
  const double high = std::max({c.r, c.g, c.b});
  if (!(high > 0)) return {0.5, 0.5, 0.5};
  return {c.r / high, c.g / high, c.b / high};
}

double DeltaE2000(const Lab& lab1, const Lab& lab2) {
  // Sharma, Wu and Dalal (2005), eqs. 1-22, with kL = kC = kH = 1; the hue angles and their
  // mean and difference follow the paper's conventions at C' = 0 and across 0/360 degrees.
  constexpr double kPi = 3.14159265358979323846;
  const auto deg = [](double rad) { return rad * 180.0 / kPi; };
  const auto rad = [](double d) { return d * kPi / 180.0; };
  const double c1 = std::hypot(lab1.a, lab1.b), c2 = std::hypot(lab2.a, lab2.b);
  const double c_mean7 = std::pow(0.5 * (c1 + c2), 7.0);
  const double g = 0.5 * (1.0 - std::sqrt(c_mean7 / (c_mean7 + std::pow(25.0, 7.0))));
  const double a1 = (1.0 + g) * lab1.a, a2 = (1.0 + g) * lab2.a;
  const double cp1 = std::hypot(a1, lab1.b), cp2 = std::hypot(a2, lab2.b);
  auto hue = [&](double a, double b) {
    if (a == 0.0 && b == 0.0) return 0.0;
    double h = deg(std::atan2(b, a));
    return h < 0.0 ? h + 360.0 : h;
  };
  const double h1 = hue(a1, lab1.b), h2 = hue(a2, lab2.b);
  const double dl = lab2.l - lab1.l, dc = cp2 - cp1;
  double dh = 0.0;
  if (cp1 * cp2 != 0.0) {
    dh = h2 - h1;
    if (dh > 180.0) dh -= 360.0;
    if (dh < -180.0) dh += 360.0;
  }
  const double dH = 2.0 * std::sqrt(cp1 * cp2) * std::sin(rad(dh / 2.0));
  const double l_mean = 0.5 * (lab1.l + lab2.l), cp_mean = 0.5 * (cp1 + cp2);
  double h_mean = h1 + h2;
  if (cp1 * cp2 != 0.0) {
    if (std::abs(h1 - h2) <= 180.0) {
      h_mean = 0.5 * (h1 + h2);
    } else {
      h_mean = (h1 + h2 < 360.0) ? 0.5 * (h1 + h2 + 360.0) : 0.5 * (h1 + h2 - 360.0);
    }
  }
  const double t = 1.0 - 0.17 * std::cos(rad(h_mean - 30.0)) + 0.24 * std::cos(rad(2.0 * h_mean)) +
                   0.32 * std::cos(rad(3.0 * h_mean + 6.0)) -
                   0.20 * std::cos(rad(4.0 * h_mean - 63.0));
  const double d_theta = 30.0 * std::exp(-std::pow((h_mean - 275.0) / 25.0, 2.0));
  const double cp_mean7 = std::pow(cp_mean, 7.0);
  const double rc = 2.0 * std::sqrt(cp_mean7 / (cp_mean7 + std::pow(25.0, 7.0)));
  const double l50 = (l_mean - 50.0) * (l_mean - 50.0);
  const double sl = 1.0 + 0.015 * l50 / std::sqrt(20.0 + l50);
  const double sc = 1.0 + 0.045 * cp_mean;
  const double sh = 1.0 + 0.015 * cp_mean * t;
  const double rt = -std::sin(rad(2.0 * d_theta)) * rc;
  const double x = dl / sl, y = dc / sc, z = dH / sh;
  return std::sqrt(x * x + y * y + z * z + rt * y * z);
}

}  // namespace gonio::client
