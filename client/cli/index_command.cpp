#include "index_command.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gonio/proto/optical_constants.h"
#include "gonio/proto/plan.h"
#include "json_writer.h"

namespace gonio::client::internal {
namespace {

struct IndexFlags {
  std::string name;
  std::vector<double> wavelengths_nm;  // empty: the default plan's bin centres
  bool list = false;
  bool json = false;
};

absl::Status RunList(const IndexFlags& f) {
  std::vector<std::string> entries;
  for (const std::string& name : proto::LibraryNames()) {
    const absl::StatusOr<proto::LibraryEntry> e = proto::LibraryIndex(name);
    if (!e.ok()) return e.status();
    if (f.json) {
      entries.push_back(JsonObject().String("name", name).String("source", e->source).str());
    } else {
      std::printf("%-16s  %s\n", name.c_str(), e->source.c_str());
    }
  }
  if (f.json) std::printf("%s\n", JsonArray(entries).c_str());
  return absl::OkStatus();
}

absl::Status RunIndex(const IndexFlags& f) {
  if (f.list) return RunList(f);
  if (f.name.empty()) {
    return absl::InvalidArgumentError("NAME: give a table's name, or --list for the names");
  }
  const absl::StatusOr<proto::LibraryEntry> e = proto::LibraryIndex(f.name);
  if (!e.ok()) return absl::InvalidArgumentError(std::string(e.status().message()));
  std::vector<double> nm = f.wavelengths_nm;
  if (nm.empty()) {
    for (const proto::WavelengthBin& b : proto::WavelengthBins(proto::WithDefaults({}))) {
      nm.push_back(b.center_nm);
    }
  }
  std::vector<double> n, k;
  for (size_t i = 0; i < nm.size(); ++i) {
    if (!std::isfinite(nm[i]) || nm[i] <= 0.0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--wavelengths-nm: entry ", i, " must be a positive wavelength, got ", nm[i]));
    }
    const proto::OpticalConstant c = proto::EvaluateIndex(e->index, nm[i]);
    n.push_back(c.n);
    k.push_back(c.k);
  }
  if (f.json) {
    std::printf("%s\n", JsonObject()
                            .String("name", e->name)
                            .String("source", e->source)
                            .Numbers("wavelengths_nm", nm)
                            .Numbers("n", n)
                            .Numbers("k", k)
                            .str()
                            .c_str());
    return absl::OkStatus();
  }
  std::printf("%s (%s)\n%10s  %10s  %12s\n", e->name.c_str(), e->source.c_str(), "lambda_nm", "n",
              "k");
  for (size_t i = 0; i < nm.size(); ++i) std::printf("%10.1f  %10.5f  %12.6g\n", nm[i], n[i], k[i]);
  return absl::OkStatus();
}

}  // namespace

void AddIndexCommand(CLI::App* app, const SelectCommand& select) {
  auto f = std::make_shared<IndexFlags>();
  CLI::App* cmd = app->add_subcommand(
      "index", "a shipped optical-constant table (n and k) for a material's refractive_index");
  cmd->add_option("NAME", f->name, "table name, as in `library: \"NAME\"` (see --list)");
  cmd->add_option("--wavelengths-nm", f->wavelengths_nm,
                  "wavelengths to evaluate at (default: the 20 bin centres over 380-780 nm)")
      ->delimiter(',')
      ->type_name("L1,L2,...");
  cmd->add_flag("--list", f->list, "list the tables' names and sources");
  cmd->add_flag("--json", f->json, "print JSON");
  cmd->footer(
      "Examples:\n"
      "  gonio index --list\n"
      "  gonio index Au --wavelengths-nm 450,550,650 --json\n"
      "  (in a material: layers { refractive_index { library: \"Au\" } thickness_um: 0.05 })");
  cmd->callback([f, select] { select([f] { return RunIndex(*f); }); });
}

}  // namespace gonio::client::internal
