// The shipped optical constants (`library: "NAME"`, `gonio index --list`). Each entry names its
// source; tables are the published values at the source's own sample points (photon energies
// converted with lambda[nm] = 1239.84 / E[eV]) over at least 370-800 nm, rounded as printed, and
// were checked against the refractiveindex.info database's copies of the same sources.
// Metals' tables are those of evaporated films. A data table: exempt from the length rule.
#include <string>
#include <vector>

#include "optical_constants_internal.h"

namespace gonio::proto::internal {
namespace {

struct Row {
  double nm, n, k;
};

LibraryEntry Table(std::string name, std::string source, const std::vector<Row>& rows) {
  LibraryEntry e{std::move(name), std::move(source), {}};
  NkTable* t = e.index.mutable_table();
  for (const Row& r : rows) {
    t->add_wavelength_nm(r.nm);
    t->add_n(r.n);
    t->add_k(r.k);
  }
  return e;
}

LibraryEntry SellmeierEntry(std::string name, std::string source, const std::vector<double>& b,
                            const std::vector<double>& c_um2) {
  LibraryEntry e{std::move(name), std::move(source), {}};
  Sellmeier* s = e.index.mutable_sellmeier();
  for (double v : b) s->add_b(v);
  for (double v : c_um2) s->add_c_um2(v);
  return e;
}

LibraryEntry CauchyEntry(std::string name, std::string source, double a, double b, double c) {
  LibraryEntry e{std::move(name), std::move(source), {}};
  e.index.mutable_cauchy()->set_a(a);
  e.index.mutable_cauchy()->set_b_um2(b);
  e.index.mutable_cauchy()->set_c_um4(c);
  return e;
}

std::vector<LibraryEntry> Build() {
  std::vector<LibraryEntry> v;
  // A. D. Rakic, "Algorithm for the determination of intrinsic optical constants of metal films:
  // application to aluminum", Appl. Opt. 34, 4755 (1995): n 0.96, k 6.69 at 550 nm (R = 0.92).
  v.push_back(Table("Al", "Rakic, Appl. Opt. 34, 4755 (1995)",
                    {{360, 0.40, 4.40},
                     {400, 0.49, 4.86},
                     {450, 0.62, 5.47},
                     {500, 0.77, 6.08},
                     {550, 0.96, 6.69},
                     {600, 1.20, 7.26},
                     {633, 1.37, 7.62},
                     {650, 1.47, 7.79},
                     {700, 1.83, 8.31},
                     {750, 2.40, 8.62},
                     {800, 2.80, 8.45}}));
  // P. B. Johnson and R. W. Christy, "Optical constants of the noble metals", Phys. Rev. B 6,
  // 4370 (1972), Table I, at its photon energies 3.37 ... 1.51 eV.
  v.push_back(Table("Ag", "Johnson and Christy, Phys. Rev. B 6, 4370 (1972)",
                    {{367.9, 0.07, 1.657},
                     {381.5, 0.05, 1.864},
                     {397.4, 0.05, 2.070},
                     {413.3, 0.05, 2.275},
                     {430.5, 0.04, 2.462},
                     {450.9, 0.04, 2.657},
                     {471.4, 0.05, 2.869},
                     {495.9, 0.05, 3.093},
                     {520.9, 0.05, 3.324},
                     {548.6, 0.06, 3.586},
                     {582.1, 0.05, 3.858},
                     {616.8, 0.06, 4.152},
                     {659.5, 0.05, 4.483},
                     {704.5, 0.04, 4.838},
                     {756.0, 0.03, 5.242},
                     {821.1, 0.04, 5.727}}));
  v.push_back(Table("Au", "Johnson and Christy, Phys. Rev. B 6, 4370 (1972)",
                    {{367.9, 1.48, 1.895},
                     {381.5, 1.46, 1.933},
                     {397.4, 1.47, 1.952},
                     {413.3, 1.46, 1.958},
                     {430.5, 1.45, 1.948},
                     {450.9, 1.38, 1.914},
                     {471.4, 1.31, 1.849},
                     {495.9, 1.04, 1.833},
                     {520.9, 0.62, 2.081},
                     {548.6, 0.43, 2.455},
                     {582.1, 0.29, 2.863},
                     {616.8, 0.21, 3.272},
                     {659.5, 0.14, 3.697},
                     {704.5, 0.13, 4.103},
                     {756.0, 0.14, 4.542},
                     {821.1, 0.16, 5.083}}));
  v.push_back(Table("Cu", "Johnson and Christy, Phys. Rev. B 6, 4370 (1972)",
                    {{354.2, 1.37, 1.916},
                     {367.9, 1.36, 1.975},
                     {381.5, 1.33, 2.045},
                     {397.4, 1.32, 2.116},
                     {413.3, 1.28, 2.207},
                     {430.5, 1.25, 2.305},
                     {450.9, 1.24, 2.397},
                     {471.4, 1.25, 2.483},
                     {495.9, 1.22, 2.564},
                     {520.9, 1.18, 2.608},
                     {548.6, 1.02, 2.577},
                     {582.1, 0.70, 2.704},
                     {616.8, 0.30, 3.205},
                     {659.5, 0.22, 3.747},
                     {704.5, 0.21, 4.205},
                     {756.0, 0.24, 4.665},
                     {821.1, 0.26, 5.180}}));
  // P. B. Johnson and R. W. Christy, "Optical constants of transition metals: Ti, V, Cr, Mn, Fe,
  // Co, Ni, and Pd", Phys. Rev. B 9, 5056 (1974), chromium, at its photon energies.
  v.push_back(Table("Cr", "Johnson and Christy, Phys. Rev. B 9, 5056 (1974)",
                    {{354, 1.84, 2.64},
                     {368, 1.87, 2.69},
                     {381, 1.92, 2.74},
                     {397, 2.00, 2.83},
                     {413, 2.08, 2.93},
                     {431, 2.19, 3.04},
                     {451, 2.33, 3.14},
                     {471, 2.51, 3.24},
                     {496, 2.75, 3.30},
                     {521, 2.94, 3.33},
                     {549, 3.18, 3.33},
                     {582, 3.22, 3.30},
                     {617, 3.17, 3.30},
                     {659, 3.09, 3.34},
                     {704, 3.05, 3.39},
                     {756, 3.08, 3.42},
                     {821, 3.20, 3.48}}));
  // J. R. DeVore, "Refractive indices of rutile and sphalerite", J. Opt. Soc. Am. 41, 416
  // (1951), ordinary ray: n^2 = 5.913 + 0.2441 / (lambda^2 - 0.0803). In Sellmeier form
  // B / (l^2 - C) = (B / C) (l^2 / (l^2 - C) - 1), and a constant term is a c = 0 term.
  v.push_back(SellmeierEntry("TiO2-rutile", "DeVore, J. Opt. Soc. Am. 41, 416 (1951), ordinary ray",
                             {5.913 - 1.0 - 0.2441 / 0.0803, 0.2441 / 0.0803}, {0.0, 0.0803}));
  // Anatase: A. Jolivet et al., "Structural, optical, and electrical properties of TiO2 thin films
  // deposited by ALD", Appl. Surf. Sci. 608, 155214 (2023), a film grown at 300 C (the
  // refractiveindex.info table), at ten of its rows; k is 0 above its 368 nm band edge.
  v.push_back(Table("TiO2-anatase", "Jolivet et al., Appl. Surf. Sci. 608, 155214 (2023), ALD film",
                    {{369.0, 2.955, 0.0},
                     {401.2, 2.768, 0.0},
                     {450.9, 2.634, 0.0},
                     {499.9, 2.562, 0.0},
                     {551.0, 2.516, 0.0},
                     {601.9, 2.485, 0.0},
                     {652.6, 2.462, 0.0},
                     {700.5, 2.447, 0.0},
                     {751.4, 2.434, 0.0},
                     {805.1, 2.423, 0.0}}));
  // Muscovite mica, the mean (beta) index 1.59 at 589 nm of Deer, Howie and Zussman, Rock-Forming
  // Minerals, with a silicate's dispersion: n = 1.578 + 0.0042 / lambda^2.
  v.push_back(CauchyEntry("mica-muscovite",
                          "Deer, Howie and Zussman, Rock-Forming Minerals (beta index)", 1.578,
                          0.0042, 0.0));
  // I. H. Malitson, "Interspecimen comparison of the refractive index of fused silica",
  // J. Opt. Soc. Am. 55, 1205 (1965): n(587.6 nm) = 1.4585.
  v.push_back(SellmeierEntry("fused-silica", "Malitson, J. Opt. Soc. Am. 55, 1205 (1965)",
                             {0.6961663, 0.4079426, 0.8974794},
                             {0.0684043 * 0.0684043, 0.1162414 * 0.1162414, 9.896161 * 9.896161}));
  // Schott N-BK7 data sheet: n_d(587.6 nm) = 1.5168.
  v.push_back(SellmeierEntry("BK7", "Schott optical glass data sheet, N-BK7",
                             {1.03961212, 0.231792344, 1.01046945},
                             {0.00600069867, 0.0200179144, 103.560653}));
  // G. M. Hale and M. R. Querry, "Optical constants of water in the 200-nm to 200-um wavelength
  // region", Appl. Opt. 12, 555 (1973), 25 C.
  v.push_back(Table("water", "Hale and Querry, Appl. Opt. 12, 555 (1973)",
                    {{350, 1.343, 2.3e-9},
                     {400, 1.339, 1.86e-9},
                     {450, 1.337, 1.02e-9},
                     {500, 1.335, 1.00e-9},
                     {550, 1.333, 1.96e-9},
                     {600, 1.332, 1.09e-8},
                     {650, 1.331, 1.64e-8},
                     {700, 1.331, 3.35e-8},
                     {750, 1.330, 1.56e-7},
                     {800, 1.329, 1.25e-7}}));
  // M. J. Dodge, "Refractive properties of magnesium fluoride", Appl. Opt. 23, 1980 (1984),
  // ordinary ray.
  v.push_back(
      SellmeierEntry("MgF2", "Dodge, Appl. Opt. 23, 1980 (1984), ordinary ray",
                     {0.48755108, 0.39875031, 2.3120353},
                     {0.04338408 * 0.04338408, 0.09461442 * 0.09461442, 23.793604 * 23.793604}));
  // A typical acrylic clear coat: PMMA, N. Sultanova, S. Kasarova and I. Nikolov, "Dispersion
  // properties of optical polymers", Acta Phys. Pol. A 116, 585 (2009), in the one-term Sellmeier
  // form n^2 - 1 = 1.1819 l^2 / (l^2 - 0.011313) fitted to their data by refractiveindex.info
  // (n 1.4905 at 589 nm).
  v.push_back(SellmeierEntry("clearcoat",
                             "PMMA, Sultanova et al., Acta Phys. Pol. A 116, 585 (2009)", {1.1819},
                             {0.011313}));
  return v;
}

}  // namespace

const std::vector<LibraryEntry>& Library() {
  static const std::vector<LibraryEntry>* library = new std::vector<LibraryEntry>(Build());
  return *library;
}

}  // namespace gonio::proto::internal
