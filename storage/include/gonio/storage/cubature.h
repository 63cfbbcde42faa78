// Cubature on a triangle, in barycentric coordinates.
#ifndef GONIO_STORAGE_CUBATURE_H_
#define GONIO_STORAGE_CUBATURE_H_

#include <array>

namespace gonio::storage {

struct CubaturePoint {
  std::array<double, 3> l;  // barycentric coordinates, summing to 1
  double w;                 // weight; the weights sum to 1 (times the triangle's area)
};

// Dunavant's degree-8 rule, 16 points (D. A. Dunavant, "High degree efficient symmetrical
// Gaussian quadrature rules for the triangle", Int. J. Numer. Meth. Eng. 21, 1129-1148, 1985,
// table I, p = 8): exact for every polynomial of degree 8 (tests/storage/cubature_test.cpp checks
// each monomial); exp of a function that spans 2 over the triangle to ~2e-9. Written out here
// because no Debian package carries triangle cubature for C++.
namespace dunavant8 {
inline constexpr double kA1 = 0.081414823414554, kB1 = 0.459292588292723, kW1 = 0.095091634267285;
inline constexpr double kA2 = 0.658861384496480, kB2 = 0.170569307751760, kW2 = 0.103217370534718;
inline constexpr double kA3 = 0.898905543365938, kB3 = 0.050547228317031, kW3 = 0.032458497623198;
inline constexpr double kA4 = 0.008394777409958, kB4 = 0.263112829634638, kC4 = 0.728492392955404;
inline constexpr double kW4 = 0.027230314174435;
}  // namespace dunavant8

inline constexpr std::array<CubaturePoint, 16> kDunavant8 = {{
    {{1.0 / 3, 1.0 / 3, 1.0 / 3}, 0.144315607677787},
    {{dunavant8::kA1, dunavant8::kB1, dunavant8::kB1}, dunavant8::kW1},
    {{dunavant8::kB1, dunavant8::kA1, dunavant8::kB1}, dunavant8::kW1},
    {{dunavant8::kB1, dunavant8::kB1, dunavant8::kA1}, dunavant8::kW1},
    {{dunavant8::kA2, dunavant8::kB2, dunavant8::kB2}, dunavant8::kW2},
    {{dunavant8::kB2, dunavant8::kA2, dunavant8::kB2}, dunavant8::kW2},
    {{dunavant8::kB2, dunavant8::kB2, dunavant8::kA2}, dunavant8::kW2},
    {{dunavant8::kA3, dunavant8::kB3, dunavant8::kB3}, dunavant8::kW3},
    {{dunavant8::kB3, dunavant8::kA3, dunavant8::kB3}, dunavant8::kW3},
    {{dunavant8::kB3, dunavant8::kB3, dunavant8::kA3}, dunavant8::kW3},
    {{dunavant8::kA4, dunavant8::kB4, dunavant8::kC4}, dunavant8::kW4},
    {{dunavant8::kA4, dunavant8::kC4, dunavant8::kB4}, dunavant8::kW4},
    {{dunavant8::kB4, dunavant8::kA4, dunavant8::kC4}, dunavant8::kW4},
    {{dunavant8::kB4, dunavant8::kC4, dunavant8::kA4}, dunavant8::kW4},
    {{dunavant8::kC4, dunavant8::kA4, dunavant8::kB4}, dunavant8::kW4},
    {{dunavant8::kC4, dunavant8::kB4, dunavant8::kA4}, dunavant8::kW4},
}};

}  // namespace gonio::storage

#endif  // GONIO_STORAGE_CUBATURE_H_
