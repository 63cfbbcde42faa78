#include "export_command.h"

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "export.h"
#include "gonio/storage/database.h"
#include "gonio/storage/query.h"

namespace gonio::client::internal {
namespace {

struct ExportFlags {
  std::string db, format, side, out;
};

absl::Status RunExport(const ExportFlags& f) {
  // Flags first, so a bad request fails before the database is read.
  absl::StatusOr<exports::Format> format = exports::ParseFormat(f.format);
  if (!format.ok()) return format.status();
  exports::Options options;
  if (!f.side.empty()) {
    absl::StatusOr<exports::Side> side = exports::ParseSide(f.side);
    if (!side.ok()) return side.status();
    options.side = *side;
  }
  if (!std::filesystem::exists(f.db))
    return absl::NotFoundError(absl::StrCat(f.db, ": no such file"));
  absl::StatusOr<storage::BrdfDatabase> db = storage::ReadBrdfDatabase(f.db);
  if (!db.ok()) return db.status();
  absl::StatusOr<std::shared_ptr<const storage::BrdfQuery>> query =
      storage::BrdfQuery::Create(db->sphere);
  if (!query.ok()) return query.status();
  if (absl::Status s = exports::Export(*db, **query, *format, options, f.out); !s.ok()) return s;
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(f.out, ec);
  std::printf("wrote %s (%s, %llu bytes)\n", f.out.c_str(), exports::FormatName(*format).c_str(),
              static_cast<unsigned long long>(ec ? 0 : bytes));
  return absl::OkStatus();
}

}  // namespace

void AddExportCommand(CLI::App* app, const SelectCommand& select) {
  auto f = std::make_shared<ExportFlags>();
  std::string help = "What each format keeps and loses:\n";
  for (exports::Format fmt :
       {exports::Format::kRgl, exports::Format::kRglRgb, exports::Format::kMerl,
        exports::Format::kKlems, exports::Format::kCsv, exports::Format::kPbsdf}) {
    help += "  " + exports::FormatSummary(fmt) + "\n";
  }
  help +=
      "RGL (both), MERL, Klems and pbsdf need at least 2 sampled incident thetas, CSV 1; pbsdf "
      "a database traced with --polarimetric.\n";
  help +=
      "Examples:\n"
      "  gonio export paint.db --format rgl -o paint.bsdf      # Mitsuba 3's measured plugin\n"
      "  gonio export glass.db --format klems --side both -o glass.xml\n"
      "  gonio export paint-p.db --format pbsdf -o paint.pbsdf  # Mitsuba 3's measured_polarized";
  CLI::App* cmd = app->add_subcommand(
      "export",
      "a file other tools open: RGL .bsdf, MERL binary, Radiance/WINDOW6 Klems XML, CSV or "
      "Mitsuba's polarized .pbsdf");
  cmd->footer(help);
  cmd->add_option("DB", f->db, "BRDF database file")->required();
  cmd->add_option("--format", f->format, "rgl, rgl-rgb, merl, klems, csv or pbsdf")->required();
  cmd->add_option(
      "--side", f->side,
      "reflection, transmission or both (default: reflection for rgl, rgl-rgb, merl and pbsdf, "
      "which "
      "hold nothing else; both for klems and csv)");
  cmd->add_option("-o,--out", f->out, "file to write")->required();
  cmd->callback([f, select] { select([f] { return RunExport(*f); }); });
}

}  // namespace gonio::client::internal
