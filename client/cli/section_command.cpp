#include "section_command.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "gonio/client/presets.h"
#include "section.h"

namespace gonio::client::internal {
namespace {

struct SectionFlags {
  std::string material, out;
  section::Options options;
  bool quiet = false;
};

absl::Status RunSection(const SectionFlags& f) {
  absl::StatusOr<proto::Material> m = ResolveMaterial(f.material);
  if (!m.ok()) return m.status();
  if (absl::Status s = section::Draw(*m, f.options, f.out); !s.ok()) return s;
  if (!f.quiet) std::fprintf(stderr, "wrote %s\n", f.out.c_str());
  return absl::OkStatus();
}

}  // namespace

void AddSectionCommand(CLI::App* app, const SelectCommand& select) {
  auto f = std::make_shared<SectionFlags>();
  CLI::App* cmd = app->add_subcommand(
      "section",
      "a to-scale cross-section of a material's tile: layers, spheres, platelets, flakes");
  cmd->add_option("MATERIAL", f->material, "a material file or a preset name")->required();
  cmd->add_option("-o,--out", f->out, "picture to write: FILE.png or FILE.svg")->required();
  cmd->add_option("--y-um", f->options.cut_y_um,
                  "the cutting plane y = Y, um (default: the middle of the tile)")
      ->type_name("Y");
  cmd->add_option("--x-um", f->options.x0_um, "left edge of the window, um (default 0)")
      ->type_name("X");
  cmd->add_option("--span-um", f->options.span_um,
                  "window width, um (default: 4 times the stack's depth, at most the tile)")
      ->type_name("S");
  cmd->add_option("--depth-um", f->options.depth_um,
                  "show the top D um of the stack only (default: all of it)")
      ->type_name("D");
  cmd->add_option("--width", f->options.width_px,
                  "the section's width in pixels (default 1000; labels add 470)")
      ->type_name("PX");
  cmd->add_flag("--quiet", f->quiet, "print nothing on success");
  cmd->footer(
      "Examples:\n"
      "  gonio section pearl -o pearl.png                 (the paper's Fig. 11)\n"
      "  gonio section metallic-silver --span-um 300 -o silver.svg\n"
      "  gonio section paint-rough-3 --span-um 200 --depth-um 100 -o rough.png");
  cmd->callback([f, select] { select([f] { return RunSection(*f); }); });
}

}  // namespace gonio::client::internal
