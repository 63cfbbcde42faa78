// What the fuzz targets share: an invariant check that aborts with a message (libFuzzer then
// saves the input as a crash), and the small valid material and plans they build around.
#ifndef GONIO_TESTS_FUZZ_FUZZ_CHECK_H_
#define GONIO_TESTS_FUZZ_FUZZ_CHECK_H_

#include <cstdio>
#include <cstdlib>
#include <string>

#include "gonio/material.pb.h"
#include "gonio/sampling.pb.h"

// A property of gonio's code that must hold for every input; a violation is a bug found.
#define GONIO_FUZZ_CHECK(cond, what)                                                              \
  do {                                                                                            \
    if (!(cond)) {                                                                                \
      std::fprintf(stderr, "%s:%d: fuzz invariant violated: %s: %s\n", __FILE__, __LINE__, #cond, \
                   std::string(what).c_str());                                                    \
      std::abort();                                                                               \
    }                                                                                             \
  } while (0)

namespace gonio::fuzz {

// The 310.5 nm film of the paper's Figure 9 (client/presets/thin-film-310.5.textproto).
inline proto::Material FilmMaterial() {
  proto::Material m;
  m.set_name("fuzz-film");
  proto::Layer* l = m.add_layers();
  l->set_index(2.3);
  l->set_optical_thickness_nm(310.5);
  return m;
}

// The plans a capture tree is checked against: the fuzz input's first byte picks one.
inline proto::SamplingPlan FuzzPlan(unsigned which) {
  proto::SamplingPlan p;
  switch (which % 3) {
    case 0:  // three thetas, 4 bins (the server tests' SmallPlan)
      p.add_theta_deg(0);
      p.add_theta_deg(30);
      p.add_theta_deg(60);
      p.set_rays(100);
      p.set_wavelengths(4);
      break;
    case 1:  // the defaults: theta 0, 10,000 rays, 20 bins over 380-780 nm
      break;
    default:  // a theta x phi grid with a narrow band
      p.add_theta_deg(10);
      p.add_theta_deg(45);
      p.add_phi_deg(0);
      p.add_phi_deg(90);
      p.set_rays(1000);
      p.set_wavelengths(2);
      p.set_min_nm(500);
      p.set_max_nm(600);
      break;
  }
  return p;
}

}  // namespace gonio::fuzz

#endif  // GONIO_TESTS_FUZZ_FUZZ_CHECK_H_
