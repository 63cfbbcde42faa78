// Readers of the exported files, written for the tests from the formats' published descriptions
// (shared/formats.md, Dupuy & Jakob 2018, Matusik et al. 2003) and sharing no code with the
// writers in client/export.
#ifndef GONIO_TESTS_EXPORT_READERS_H_
#define GONIO_TESTS_EXPORT_READERS_H_

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <pugixml.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace gonio::testing {

inline std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// ---- RGL .bsdf (tensor_file) ----------------------------------------------------------------

struct Tensor {
  int dtype = 0;
  std::vector<uint64_t> shape;
  std::vector<float> f;  // Float32 fields
  std::string bytes;     // UInt8 and UInt16 fields (raw)
};

inline std::map<std::string, Tensor> ReadTensorFile(const std::string& path) {
  const std::string s = ReadAll(path);
  if (s.size() < 18 || std::memcmp(s.data(), "tensor_file\0", 12) != 0) {
    throw std::runtime_error("not a tensor_file");
  }
  if (s[12] != 1 || s[13] != 0) throw std::runtime_error("version is not 1.0");
  size_t p = 14;
  auto get = [&](auto* v) {
    std::memcpy(v, s.data() + p, sizeof(*v));
    p += sizeof(*v);
  };
  uint32_t count;
  get(&count);
  std::map<std::string, Tensor> fields;
  for (uint32_t i = 0; i < count; ++i) {
    uint16_t len;
    get(&len);
    std::string name = s.substr(p, len);
    p += len;
    uint16_t ndim;
    uint8_t dtype;
    uint64_t offset;
    get(&ndim);
    get(&dtype);
    get(&offset);
    Tensor t;
    t.dtype = dtype;
    uint64_t n = 1;
    for (int d = 0; d < ndim; ++d) {
      uint64_t e;
      get(&e);
      t.shape.push_back(e);
      n *= e;
    }
    if (offset % 8 != 0) throw std::runtime_error(name + ": data not 8-aligned");
    if (dtype == 10) {
      t.f.resize(n);
      std::memcpy(t.f.data(), s.data() + offset, n * 4);
    } else if (dtype == 1 || dtype == 3) {  // UInt8, UInt16
      t.bytes = s.substr(offset, n * (dtype == 3 ? 2 : 1));
    } else {
      throw std::runtime_error(name + ": unexpected dtype");
    }
    fields[name] = std::move(t);
  }
  return fields;
}

// f(wi, wo) from an isotropic RGL file (`spectra` per wavelength, or `rgb`: 3 channels, the RGB
// variant Mitsuba 3's RGB variants read), as the format defines it: u = sqrt(2 theta / pi),
// v = (phi + pi) / (2 pi); the half vector's sample-square point by inverting the VNDF's
// marginal (rows) and conditional (columns) CDFs of its bilinear density, the slices of the two
// bracketing theta_i blended linearly; S there bilinearly; f = S D(m) / (4 sigma(wi) cos theta_o).
class RglReader {
 public:
  explicit RglReader(const std::string& path) : t_(ReadTensorFile(path)) {
    values_ = t_.count("spectra") ? "spectra" : "rgb";
    const Tensor& spectra = t_.at(values_);
    nphi_ = int(spectra.shape[0]);
    ntheta_ = int(spectra.shape[1]);
    bins_ = int(spectra.shape[2]);
    h_ = int(spectra.shape[3]);
    w_ = int(spectra.shape[4]);
    theta_i_ = t_.at("theta_i").f;
    const Tensor& vndf = t_.at("vndf");
    // Per slice (phi 0 only: isotropic) normalised data and its CDFs.
    for (int t = 0; t < ntheta_; ++t) {
      Slice sl;
      sl.d.assign(vndf.f.begin() + size_t(t) * w_ * h_, vndf.f.begin() + size_t(t + 1) * w_ * h_);
      double integral = 0;
      for (int y = 0; y + 1 < h_; ++y)
        for (int x = 0; x + 1 < w_; ++x)
          integral +=
              0.25 * (D(sl, x, y) + D(sl, x + 1, y) + D(sl, x, y + 1) + D(sl, x + 1, y + 1));
      integral /= double(w_ - 1) * (h_ - 1);
      for (double& v : sl.d) v /= integral;
      sl.cond.assign(sl.d.size(), 0.0);
      sl.marg.assign(h_, 0.0);
      for (int y = 0; y < h_; ++y)
        for (int x = 1; x < w_; ++x)
          sl.cond[y * w_ + x] = sl.cond[y * w_ + x - 1] + 0.5 * (D(sl, x - 1, y) + D(sl, x, y));
      for (int y = 1; y < h_; ++y)
        sl.marg[y] =
            sl.marg[y - 1] + 0.5 * (sl.cond[(y - 1) * w_ + w_ - 1] + sl.cond[y * w_ + w_ - 1]);
      slices_.push_back(std::move(sl));
    }
  }
  int bins() const { return bins_; }
  bool isotropic() const { return nphi_ <= 2; }
  const std::vector<float>& theta_i() const { return theta_i_; }
  bool jacobian() const { return t_.at("jacobian").bytes == std::string(1, '\1'); }

  // f per bin into out (false: wi or wo below the surface).
  bool Eval(const std::array<double, 3>& wi, const std::array<double, 3>& wo, double* out) const {
    if (wi[2] <= 0 || wo[2] <= 0) return false;
    std::array<double, 3> m{wi[0] + wo[0], wi[1] + wo[1], wi[2] + wo[2]};
    const double len = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]);
    for (double& c : m) c /= len;
    const double theta_i = std::acos(std::min(1.0, wi[2])), phi_i = std::atan2(wi[1], wi[0]);
    const double theta_m = std::acos(std::min(1.0, m[2])), phi_m = std::atan2(m[1], m[0]);
    const double um = std::sqrt(theta_m / (M_PI / 2));
    double vm = (phi_m - phi_i + M_PI) / (2 * M_PI);
    vm -= std::floor(vm);
    // Bracketing theta_i slices.
    int t0 = 0;
    while (t0 + 2 < ntheta_ && theta_i > theta_i_[t0 + 1]) ++t0;
    double a = (theta_i - theta_i_[t0]) / (theta_i_[t0 + 1] - theta_i_[t0]);
    a = std::clamp(a, 0.0, 1.0);
    const Slice& s0 = slices_[t0];
    const Slice& s1 = slices_[t0 + 1];
    auto lerp = [a](double x, double y) { return (1 - a) * x + a * y; };
    // Invert the warp at (um, vm).
    const double fx_all = um * (w_ - 1), fy_all = vm * (h_ - 1);
    const int col = std::min(int(fx_all), w_ - 2), row = std::min(int(fy_all), h_ - 2);
    const double fx = fx_all - col, fy = fy_all - row;
    const double r0 = lerp(s0.cond[row * w_ + w_ - 1], s1.cond[row * w_ + w_ - 1]);
    const double r1 = lerp(s0.cond[(row + 1) * w_ + w_ - 1], s1.cond[(row + 1) * w_ + w_ - 1]);
    const double marg = lerp(s0.marg[row], s1.marg[row]) + r0 * fy + 0.5 * (r1 - r0) * fy * fy;
    const double sy = marg / lerp(s0.marg[h_ - 1], s1.marg[h_ - 1]);
    auto dd = [&](int x, int y) { return lerp(D(s0, x, y), D(s1, x, y)); };
    const double c0 = (1 - fy) * dd(col, row) + fy * dd(col, row + 1);
    const double c1 = (1 - fy) * dd(col + 1, row) + fy * dd(col + 1, row + 1);
    const double base = (1 - fy) * lerp(s0.cond[row * w_ + col], s1.cond[row * w_ + col]) +
                        fy * lerp(s0.cond[(row + 1) * w_ + col], s1.cond[(row + 1) * w_ + col]);
    const double sx = (base + c0 * fx + 0.5 * (c1 - c0) * fx * fx) / ((1 - fy) * r0 + fy * r1);
    // D(m) and sigma(wi) from their grids, bilinearly.
    const double ndf = Bilinear(t_.at("ndf"), um, vm);
    const double sigma =
        Bilinear(t_.at("sigma"), std::sqrt(theta_i / (M_PI / 2)), (phi_i + M_PI) / (2 * M_PI));
    const Tensor& spectra = t_.at(values_);
    for (int b = 0; b < bins_; ++b) {
      const double v0 = BilinearAt(spectra, (size_t(t0) * bins_ + b) * w_ * h_, sx, sy);
      const double v1 = BilinearAt(spectra, (size_t(t0 + 1) * bins_ + b) * w_ * h_, sx, sy);
      out[b] = lerp(v0, v1) * ndf / (4 * sigma * wo[2]);
    }
    return true;
  }

 private:
  struct Slice {
    std::vector<double> d, cond, marg;
  };
  double D(const Slice& s, int x, int y) const { return s.d[size_t(y) * w_ + x]; }
  static double Bilinear(const Tensor& t, double u, double v) {
    const int h = int(t.shape[0]), w = int(t.shape[1]);
    return Bilerp(t.f.data(), w, h, u, v);
  }
  double BilinearAt(const Tensor& t, size_t offset, double u, double v) const {
    return Bilerp(t.f.data() + offset, w_, h_, u, v);
  }
  static double Bilerp(const float* d, int w, int h, double u, double v) {
    const double fx = std::clamp(u, 0.0, 1.0) * (w - 1), fy = std::clamp(v, 0.0, 1.0) * (h - 1);
    const int x = std::min(int(fx), w - 2), y = std::min(int(fy), h - 2);
    const double tx = fx - x, ty = fy - y;
    return (1 - ty) * ((1 - tx) * d[y * w + x] + tx * d[y * w + x + 1]) +
           ty * ((1 - tx) * d[(y + 1) * w + x] + tx * d[(y + 1) * w + x + 1]);
  }

  std::map<std::string, Tensor> t_;
  std::string values_;
  int nphi_ = 0, ntheta_ = 0, bins_ = 0, h_ = 0, w_ = 0;
  std::vector<float> theta_i_;
  std::vector<Slice> slices_;
};

// ---- Radiance / WINDOW6 BSDF XML (Klems full basis) -----------------------------------------

// The file's blocks by (Wavelength, WavelengthDataDirection): 145 x 145 values, [out * 145 + in]
// (IncidentDataStructure Columns: one line per outgoing patch); the patches' projected solid
// angles Lambda = pi (sin^2 hi - sin^2 lo) / nPhis, their centre thetas and first-patch-relative
// phi indices, from the file's own AngleBasis; the blocks' ScatteringDataType; the material's
// Thickness (metres, 0 when absent).
struct KlemsFile {
  std::map<std::pair<std::string, std::string>, std::vector<double>> blocks;
  std::map<std::pair<std::string, std::string>, std::string> data_type;
  std::vector<double> lambda, theta_c;
  std::vector<int> band, band_first, band_size;
  double thickness_m = 0;
  std::string thickness_unit;
  std::string error;  // non-empty when the file did not parse

  bool Has(const std::string& wavelength, const std::string& direction) const {
    return blocks.count({wavelength, direction}) > 0;
  }
  const std::vector<double>& At(const std::string& wavelength, const std::string& direction) const {
    return blocks.at({wavelength, direction});
  }
  // sum_j f(i, j) Lambda_j: the hemispherical reflectance or transmittance of incident patch i.
  double HemisphericalSum(const std::vector<double>& block, int in) const {
    double s = 0;
    for (size_t j = 0; j < lambda.size(); ++j) s += block[j * lambda.size() + in] * lambda[j];
    return s;
  }
  // The patch turned by 180 degrees in azimuth (same band).
  int Rotated180(int patch) const {
    const int b = band[patch], n = band_size[b];
    return band_first[b] + (patch - band_first[b] + n / 2) % n;
  }
};

inline KlemsFile ReadKlems(const std::string& path) {
  KlemsFile k;
  pugi::xml_document doc;
  if (!doc.load_file(path.c_str())) {
    k.error = "not XML";
    return k;
  }
  const pugi::xml_node layer = doc.child("WindowElement").child("Optical").child("Layer");
  const pugi::xml_node thickness = layer.child("Material").child("Thickness");
  if (thickness) {
    k.thickness_m = thickness.text().as_double();
    k.thickness_unit = thickness.attribute("unit").value();
  }
  for (pugi::xml_node b :
       layer.child("DataDefinition").child("AngleBasis").children("AngleBasisBlock")) {
    const double lo = b.child("ThetaBounds").child("LowerTheta").text().as_double();
    const double hi = b.child("ThetaBounds").child("UpperTheta").text().as_double();
    const int nphi = b.child("nPhis").text().as_int();
    const int band = int(k.band_size.size());
    k.band_first.push_back(int(k.lambda.size()));
    k.band_size.push_back(nphi);
    for (int i = 0; i < nphi; ++i) {
      const double s2 =
          std::pow(std::sin(hi * M_PI / 180), 2) - std::pow(std::sin(lo * M_PI / 180), 2);
      k.lambda.push_back(M_PI * s2 / nphi);
      k.theta_c.push_back(b.child("Theta").text().as_double());
      k.band.push_back(band);
    }
  }
  const size_t n = k.lambda.size();
  for (pugi::xml_node wd : layer.children("WavelengthData")) {
    const pugi::xml_node wdb = wd.child("WavelengthDataBlock");
    const std::pair<std::string, std::string> key = {
        wd.child("Wavelength").text().get(), wdb.child("WavelengthDataDirection").text().get()};
    std::vector<double> v;
    std::string text = wdb.child("ScatteringData").text().get();
    std::replace(text.begin(), text.end(), ',', ' ');
    std::stringstream ss(text);
    double x;
    while (ss >> x) v.push_back(x);
    if (v.size() != n * n) {
      k.error = key.first + " " + key.second + ": " + std::to_string(v.size()) + " values";
    }
    k.data_type[key] = wdb.child("ScatteringDataType").text().get();
    k.blocks[key] = std::move(v);
  }
  return k;
}

// ---- MERL binary -----------------------------------------------------------------------------

// RGB of a MERL table at (wi, wo), by the published indexing; false below the horizon or where
// the table has no data (negative).
inline bool MerlLookup(const std::string& file, const std::array<double, 3>& wi,
                       const std::array<double, 3>& wo, double rgb[3]) {
  std::array<double, 3> h{wi[0] + wo[0], wi[1] + wo[1], wi[2] + wo[2]};
  const double len = std::sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
  for (double& c : h) c /= len;
  const double theta_h = std::acos(std::min(1.0, h[2])), phi_h = std::atan2(h[1], h[0]);
  // d = Ry(-theta_h) Rz(-phi_h) wi.
  const double cz = std::cos(-phi_h), sz = std::sin(-phi_h);
  const double x1 = cz * wi[0] - sz * wi[1], y1 = sz * wi[0] + cz * wi[1], z1 = wi[2];
  const double cy = std::cos(-theta_h), sy = std::sin(-theta_h);
  const double dx = cy * x1 + sy * z1, dy = y1, dz = -sy * x1 + cy * z1;
  const double theta_d = std::acos(std::clamp(dz, -1.0, 1.0));
  double phi_d = std::atan2(dy, dx);
  if (phi_d < 0) phi_d += M_PI;
  const int ih = std::clamp(int(std::sqrt(theta_h / (M_PI / 2)) * 90), 0, 89);
  const int id = std::clamp(int(theta_d / (M_PI / 2) * 90), 0, 89);
  const int ip = std::clamp(int(phi_d / M_PI * 180), 0, 179);
  const size_t idx = ip + 180 * id + 180 * 90 * size_t(ih);
  const size_t plane = 90 * 90 * 180;
  const double scale[3] = {1.0 / 1500, 1.15 / 1500, 1.66 / 1500};
  for (int c = 0; c < 3; ++c) {
    double v;
    std::memcpy(&v, file.data() + 12 + (c * plane + idx) * 8, 8);
    if (v < 0) return false;
    rgb[c] = v * scale[c];
  }
  return true;
}

// ---- Mitsuba 3 measured_polarized .pbsdf (tensor_file) -----------------------------------------
//
// As the plugin (mitsuba3 src/bsdfs/measured_polarized.cpp) reads it: theta_h, theta_d, phi_d
// (Float32, (1, N)), wvls (UInt16, (5)), M (Float32, [phi_d][theta_d][theta_h][wvls][4][4]),
// interpolated multilinearly over (phi_d, theta_d, theta_h, wavelength) with clamped weights
// (Marginal2D), any NaN among the corners making the value zero. Its eval, with l the direction
// to the light and v the viewer's (both away from the surface): turn both about z by -phi(v);
// Rusinkiewicz angles h = normalize(l + v), b = normalize(n x h), t = normalize(b x h),
// theta_h = acos(n.h), theta_d = acos(h.l), phi_d = atan2(b.l', t.l') (l' = normalize(l - (l.h)h));
// Stokes frames in the plane of reflection: incident light (along -l) x = y x (-l),
// y = normalize(t_i x (-l)), t_i = normalize((l - v) x (-l)); exiting light (along v) x = y x v,
// y = normalize(t_o x v), t_o = normalize((v - l) x v); each frame (x, y, k) right-handed; turned
// back about z by phi(v). Eval returns that matrix (1/sr, M[4 i + j], not times cos) and its
// frames' x axes; ToFrames turns it into other frames with Mitsuba's mueller::rotator.
class PbsdfReader {
 public:
  using V = std::array<double, 3>;
  explicit PbsdfReader(const std::string& path) : t_(ReadTensorFile(path)) {
    for (const char* f : {"theta_h", "theta_d", "phi_d"}) {
      const Tensor& x = t_.at(f);
      if (x.dtype != 10 || x.shape.size() != 2 || x.shape[0] != 1)
        throw std::runtime_error(std::string(f) + ": not Float32 (1, N)");
    }
    const Tensor& w = t_.at("wvls");
    if (w.dtype != 3 || w.shape.size() != 1) throw std::runtime_error("wvls: not UInt16 (N)");
    for (size_t k = 0; k < w.shape[0]; ++k) {
      uint16_t u;
      std::memcpy(&u, w.bytes.data() + 2 * k, 2);
      wvls_.push_back(u);
    }
    const Tensor& m = t_.at("M");
    if (m.dtype != 10 || m.shape.size() != 6 || m.shape[0] != t_.at("phi_d").shape[1] ||
        m.shape[1] != t_.at("theta_d").shape[1] || m.shape[2] != t_.at("theta_h").shape[1] ||
        m.shape[3] != wvls_.size() || m.shape[4] != 4 || m.shape[5] != 4)
      throw std::runtime_error("M: not [phi_d][theta_d][theta_h][wvls][4][4]");
  }
  const std::vector<double>& wavelengths() const { return wvls_; }

  static V Cross(const V& a, const V& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  }
  static double Dot(const V& a, const V& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  static V Norm(const V& a) {
    const double l = std::sqrt(Dot(a, a));
    return {a[0] / l, a[1] / l, a[2] / l};
  }
  static V Sub(const V& a, const V& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
  static V Neg(const V& a) { return {-a[0], -a[1], -a[2]}; }
  static V RotZ(const V& a, double ang) {
    const double c = std::cos(ang), s = std::sin(ang);
    return {c * a[0] - s * a[1], s * a[0] + c * a[1], a[2]};
  }

  // The matrix at (l, v) and wavelength nm into m; false where the plugin gives zero (below the
  // horizon or a NaN corner). x_in / x_out: the x axes of its incident / exiting frames.
  bool Eval(const V& l, const V& v, double nm, double* m, V* x_in, V* x_out) const {
    if (l[2] <= 0 || v[2] <= 0) return false;
    double phi_v = std::atan2(v[1], v[0]);
    if (phi_v < 0) phi_v += 2 * M_PI;
    const V ls = RotZ(l, -phi_v), vs = RotZ(v, -phi_v);
    const V h = Norm({ls[0] + vs[0], ls[1] + vs[1], ls[2] + vs[2]});
    const V n{0, 0, 1};
    const V b = Norm(Cross(n, h)), t = Norm(Cross(b, h));
    const double td = std::acos(std::clamp(Dot(h, ls), -1.0, 1.0));
    const double th = std::acos(std::clamp(Dot(n, h), -1.0, 1.0));
    const double lh = Dot(ls, h);
    const V lp = Norm({ls[0] - lh * h[0], ls[1] - lh * h[1], ls[2] - lh * h[2]});
    const double pd =
        std::atan2(std::clamp(Dot(b, lp), -1.0, 1.0), std::clamp(Dot(t, lp), -1.0, 1.0));
    const double params[4] = {pd, td, th, nm};
    const std::vector<double> axes[4] = {Axis("phi_d"), Axis("theta_d"), Axis("theta_h"), wvls_};
    int idx[4];
    double wt[4];
    for (int d = 0; d < 4; ++d) {
      const std::vector<double>& a = axes[d];
      int i = 0;
      while (i + 2 < int(a.size()) && a[i + 1] <= params[d]) ++i;
      idx[d] = i;
      wt[d] = std::clamp((params[d] - a[i]) / (a[i + 1] - a[i]), 0.0, 1.0);
    }
    const Tensor& mt = t_.at("M");
    const uint64_t s3 = 16, s2 = s3 * mt.shape[3], s1 = s2 * mt.shape[2], s0 = s1 * mt.shape[1];
    for (int e = 0; e < 16; ++e) m[e] = 0;
    for (int c = 0; c < 16; ++c) {
      double w = 1;
      uint64_t off = 0;
      const uint64_t strides[4] = {s0, s1, s2, s3};
      for (int d = 0; d < 4; ++d) {
        const int hi = (c >> d) & 1;
        w *= hi ? wt[d] : 1 - wt[d];
        off += strides[d] * uint64_t(idx[d] + hi);
      }
      for (int e = 0; e < 16; ++e) {
        const float x = mt.f[off + e];
        if (std::isnan(x)) return false;
        m[e] += w * x;
      }
    }
    const V zo = Neg(ls), to = Norm(Cross(Sub(ls, vs), zo)), yo = Norm(Cross(to, zo));
    const V zi = vs, ti = Norm(Cross(Sub(vs, ls), zi)), yi = Norm(Cross(ti, zi));
    *x_in = RotZ(Cross(yo, zo), phi_v);
    *x_out = RotZ(Cross(yi, zi), phi_v);
    return true;
  }

  // Mitsuba's rotator(theta): the Stokes vector in a frame whose x is turned by theta about k.
  static std::array<double, 16> Rotator(double theta) {
    const double c = std::cos(2 * theta), s = std::sin(2 * theta);
    return {1, 0, 0, 0, 0, c, s, 0, 0, -s, c, 0, 0, 0, 0, 1};
  }
  static double Angle(const V& from, const V& to, const V& k) {
    return std::atan2(Dot(Cross(from, to), k), Dot(from, to));
  }
  // m (frames x_in about k_in = -l, x_out about k_out = v) in frames with x axes y_in, y_out:
  // R(out) m R(-in), as mueller::rotate_mueller_basis.
  static void ToFrames(const double* m, const V& k_in, const V& x_in, const V& y_in, const V& k_out,
                       const V& x_out, const V& y_out, double* r) {
    const std::array<double, 16> ro = Rotator(Angle(x_out, y_out, k_out));
    const std::array<double, 16> ri = Rotator(-Angle(x_in, y_in, k_in));
    double tmp[16];
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        double s = 0;
        for (int k = 0; k < 4; ++k) s += m[4 * i + k] * ri[4 * k + j];
        tmp[4 * i + j] = s;
      }
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        double s = 0;
        for (int k = 0; k < 4; ++k) s += ro[4 * i + k] * tmp[4 * k + j];
        r[4 * i + j] = s;
      }
  }

 private:
  std::vector<double> Axis(const char* name) const {
    const std::vector<float>& f = t_.at(name).f;
    return std::vector<double>(f.begin(), f.end());
  }
  std::map<std::string, Tensor> t_;
  std::vector<double> wvls_;
};

}  // namespace gonio::testing

#endif  // GONIO_TESTS_EXPORT_READERS_H_
