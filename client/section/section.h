// `gonio section` (issue 30, item 4; the gallery's Fig. 11): a to-scale cross-section of a
// material's tile as a PNG or SVG (cairo) -- the ambient above, each layer with its (rough) top,
// the pigment spheres, coated mica platelets and metal flakes the plane cuts, the backing below,
// each labelled with its name, indices and sizes.
//
// Every position comes from the worker's own placement (gonio/worker/microstructure.h, which is
// SampleGeometry::Build's): the picture shows the sample the tracer traces, not a look-alike.
//
// The section is the plane y = cut_y_um, seen from -y (x to the right, z up), over the window
// [x0_um, x0_um + span_um] of the tile. One scale in x and z: a platelet 20 um wide and 0.2 um
// thick is drawn that size, except that platelets, flakes and boundaries get a stroke of at
// least kMinStrokePx so the thinnest stay visible (the picture's notes say so).
#ifndef GONIO_CLIENT_SECTION_SECTION_H_
#define GONIO_CLIENT_SECTION_SECTION_H_

#include <limits>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/material.pb.h"

namespace gonio::client::section {

struct Options {
  // The cutting plane y = cut_y_um; NaN: the middle of the tile.
  double cut_y_um = std::numeric_limits<double>::quiet_NaN();
  double x0_um = 0;     // left edge of the window, in [0, tile)
  double span_um = 0;   // window width; 0: min(tile, 4 x the depth shown, at least 10 um)
  double depth_um = 0;  // show the top depth_um of the stack only; 0: all of it
  int width_px = 1000;  // the section's width in pixels (PNG) or points (SVG)
};

// Encoded sRGB in [0, 1].
struct Colour {
  double r = 0, g = 0, b = 0;
};
inline constexpr Colour kPlateletColour{0.93, 0.62, 0.10};  // coated mica
inline constexpr Colour kFlakeColour{0.30, 0.32, 0.38};     // metal
inline constexpr Colour kAmbientColour{1.0, 1.0, 1.0};
inline constexpr double kMinStrokePx = 1.5;

// The fill of layer k's matrix: a pale blue-grey, deeper for a higher index.
Colour LayerColour(const proto::Material& material, int k);

// Where the section is drawn. A point (x, z) of the sample (um) is at picture pixel
//   px = section_x + (x - x0_um) * scale,  py = section_y + (z_top_um - z) * scale
// (y downwards), for x in [x0_um, x0_um + span_um] and z in [z_bottom_um, z_top_um].
struct Layout {
  int width = 0, height = 0;  // the whole picture
  double section_x = 0, section_y = 0, section_w = 0, section_h = 0;
  double scale = 1;  // pixels per um, the same in x and z
  double x0_um = 0, span_um = 0, cut_y_um = 0;
  double z_top_um = 0, z_bottom_um = 0;
  double tile_um = 0;
  bool cut_below = false;  // depth_um cut the stack: it continues below z_bottom_um
};

// The layout for `material` and `options`: builds the material's geometry (as Draw does) for the
// heights of its boundaries. INVALID_ARGUMENT naming the field or option when the material is
// invalid, the cut lies outside the tile, or the window does not fit in it.
absl::StatusOr<Layout> ComputeLayout(const proto::Material& material, const Options& options);

// Draws the section into `path` (.png or .svg, by extension). The errors of ComputeLayout,
// INVALID_ARGUMENT for an unknown extension or a width outside [100, 8192], INTERNAL when cairo
// cannot write the file (naming it).
absl::Status Draw(const proto::Material& material, const Options& options, const std::string& path);

}  // namespace gonio::client::section

#endif  // GONIO_CLIENT_SECTION_SECTION_H_
