// gonio.colour's C++ half: client/colour (CIE 1931 observer, D65, CIELAB, sRGB) over binned
// spectra, the same tables and bin integrals as the CLI's plots and the renderer.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <array>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "bindings.h"
#include "colour.h"
#include "gonio/proto/plan.h"

namespace gonio::python {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// Equal bins over [min_nm, max_nm], as a sampling plan defines them (proto::WavelengthBins).
std::vector<proto::WavelengthBin> Bins(size_t n, double min_nm, double max_nm) {
  proto::SamplingPlan plan;
  plan.set_wavelengths(uint32_t(n));
  plan.set_min_nm(min_nm);
  plan.set_max_nm(max_nm);
  return proto::WavelengthBins(plan);
}

// Applies `f` (bins, one spectrum) -> 3 numbers to each row of a (bins,) or (N, bins) array.
template <typename F>
py::array_t<double> PerSpectrum(const py::handle& obj, double min_nm, double max_nm, const F& f) {
  Array a = Array::ensure(obj);
  if (!a || (a.ndim() != 1 && a.ndim() != 2) || a.shape(a.ndim() - 1) == 0) {
    PyErr_Clear();
    throw py::value_error("spectrum: expected shape (bins,) or (N, bins) with bins > 0");
  }
  if (!(min_nm < max_nm)) throw py::value_error("min_nm must be below max_nm");
  const size_t bins = size_t(a.shape(a.ndim() - 1));
  const size_t n = a.ndim() == 1 ? 1 : size_t(a.shape(0));
  const std::vector<proto::WavelengthBin> b = Bins(bins, min_nm, max_nm);
  py::array_t<double> out = a.ndim() == 1 ? py::array_t<double>(3)
                                          : py::array_t<double>({py::ssize_t(n), py::ssize_t(3)});
  double* o = out.mutable_data();
  for (size_t i = 0; i < n; ++i) {
    const std::vector<double> spectrum(a.data() + i * bins, a.data() + (i + 1) * bins);
    absl::StatusOr<std::array<double, 3>> r = f(b, spectrum);
    if (!r.ok()) ThrowStatus(r.status());
    std::copy(r->begin(), r->end(), o + 3 * i);
  }
  return out;
}

}  // namespace

void BindColour(py::module_& m) {
  m.def(
      "_xyz",
      [](const py::handle& s, double lo, double hi) {
        return PerSpectrum(
            s, lo, hi,
            [](const auto& b,
               const std::vector<double>& r) -> absl::StatusOr<std::array<double, 3>> {
              absl::StatusOr<client::Xyz> xyz = client::ReflectanceToXyz(b, r);
              if (!xyz.ok()) return xyz.status();
              return std::array<double, 3>{xyz->x, xyz->y, xyz->z};
            });
      },
      py::arg("spectrum"), py::arg("min_nm") = 380.0, py::arg("max_nm") = 780.0);
  m.def(
      "_lab",
      [](const py::handle& s, double lo, double hi) {
        return PerSpectrum(
            s, lo, hi,
            [](const auto& b,
               const std::vector<double>& r) -> absl::StatusOr<std::array<double, 3>> {
              absl::StatusOr<client::Lab> lab = client::ReflectanceToLab(b, r);
              if (!lab.ok()) return lab.status();
              return std::array<double, 3>{lab->l, lab->a, lab->b};
            });
      },
      py::arg("spectrum"), py::arg("min_nm") = 380.0, py::arg("max_nm") = 780.0);
  m.def(
      "_srgb",
      [](const py::handle& s, double lo, double hi, bool encode) {
        return PerSpectrum(
            s, lo, hi,
            [encode](const auto& b,
                     const std::vector<double>& r) -> absl::StatusOr<std::array<double, 3>> {
              absl::StatusOr<client::Xyz> xyz = client::ReflectanceToXyz(b, r);
              if (!xyz.ok()) return xyz.status();
              // ReflectanceToXyz puts the white at Y = 100; sRGB wants it at 1.
              const client::Rgb rgb =
                  client::XyzToLinearSrgb({xyz->x / 100.0, xyz->y / 100.0, xyz->z / 100.0});
              if (!encode) return std::array<double, 3>{rgb.r, rgb.g, rgb.b};
              return std::array<double, 3>{client::SrgbEncode(rgb.r), client::SrgbEncode(rgb.g),
                                           client::SrgbEncode(rgb.b)};
            });
      },
      py::arg("spectrum"), py::arg("min_nm") = 380.0, py::arg("max_nm") = 780.0,
      py::arg("encode") = true);
  m.def(
      "_wavelength_colour",
      [](double nm) {
        const client::Rgb c = client::WavelengthDisplayColour(nm);
        return py::make_tuple(c.r, c.g, c.b);
      },
      py::arg("nm"));
}

}  // namespace gonio::python
