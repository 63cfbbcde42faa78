// Unit tests of the client: CLI smoke (--help, --version, usage errors) and preset resolution.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "cli_process.h"
#include "gonio/client/presets.h"
#include "gonio/proto/material_io.h"

namespace gonio {
namespace {

using testing::Gonio;
using ::testing::HasSubstr;
using testing::ParseJson;
using ::testing::StartsWith;
using testing::TempDir;

TEST(CliSmoke, HelpExitsZeroAndListsCommands) {
  TempDir dir;
  const testing::CommandResult r = Gonio({"--help"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  for (const char* cmd : {"run", "submit", "status", "list", "workers", "watch", "cancel",
                          "download", "info", "albedo", "eval"}) {
    EXPECT_THAT(r.out, HasSubstr(cmd)) << cmd;
  }
  const testing::CommandResult sub = Gonio({"run", "--help"}, dir.path());
  ASSERT_EQ(sub.exit_code, 0) << sub.Describe();
  for (const char* flag : {"--theta", "--phi", "--rays", "--wavelengths", "--seed", "--out"}) {
    EXPECT_THAT(sub.out, HasSubstr(flag)) << flag;
  }
}

// Issue 30: every command shows examples of itself in its --help (the list is read from
// `gonio --help`, so a new command without them fails here).
TEST(CliSmoke, HelpShowsExamples) {
  TempDir dir;
  const testing::CommandResult top = Gonio({"--help"}, dir.path());
  ASSERT_EQ(top.exit_code, 0) << top.Describe();
  std::vector<std::string> commands;
  const size_t at = top.out.find("Subcommands:\n");
  ASSERT_NE(at, std::string::npos) << top.out;
  std::istringstream lines(top.out.substr(at + 13));
  for (std::string line; std::getline(lines, line);) {
    if (line.size() > 2 && line[0] == ' ' && line[1] == ' ' && line[2] != ' ') {
      commands.push_back(line.substr(2, line.find(' ', 2) - 2));
    }
  }
  EXPECT_GE(commands.size(), 24u) << top.out;
  for (const std::string& cmd : commands) {
    const testing::CommandResult r = Gonio({cmd, "--help"}, dir.path());
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
    EXPECT_THAT(r.out, HasSubstr("Example")) << cmd;
    EXPECT_THAT(r.out, HasSubstr("gonio " + cmd + " ")) << cmd;
  }
}

TEST(CliSmoke, VersionExitsZero) {
  TempDir dir;
  const testing::CommandResult r = Gonio({"--version"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, StartsWith(std::string("gonio ") + GONIO_VERSION));
}

TEST(CliSmoke, UsageErrorsExitTwoWithMessage) {
  TempDir dir;
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {}, {"run"}, {"frobnicate"}, {"run", "glass-pane", "--rays", "many"}}) {
    const testing::CommandResult r = Gonio(args, dir.path());
    EXPECT_EQ(r.exit_code, 2) << r.Describe();
    EXPECT_THAT(r.err, StartsWith("gonio: ")) << r.Describe();
  }
  const testing::CommandResult r = Gonio({"run", "glass-pane", "--theta", "0,x"}, dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--theta: 'x' is not a number"));
}

TEST(CliSmoke, PresetsJsonListsEveryPreset) {
  TempDir dir;
  const testing::CommandResult r = Gonio({"presets", "--json"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = ParseJson(r.out);
  ASSERT_EQ(j.type, testing::Json::kArray);
  ASSERT_EQ(j.array.size(), client::ListPresets().size());
  for (size_t i = 0; i < j.array.size(); ++i) {
    EXPECT_EQ(j.array[i]["name"].string, client::ListPresets()[i]);
    EXPECT_FALSE(j.array[i]["description"].string.empty());
  }
}

TEST(CliSmoke, RunWritesMaterialNameDbByDefault) {
  TempDir dir;
  const testing::CommandResult r =
      Gonio({"run", "thin-film-218.5", "--rays", "16", "--wavelengths", "4"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_TRUE(std::filesystem::exists(dir.File("thin-film-218.5.db")));
  EXPECT_THAT(r.out, HasSubstr("wrote thin-film-218.5.db ("));
  EXPECT_THAT(r.out, HasSubstr("reflectance at theta 0, phi 0"));
  const testing::CommandResult info = Gonio({"info", "thin-film-218.5.db", "--json"}, dir.path());
  ASSERT_EQ(info.exit_code, 0) << info.Describe();
  const testing::Json j = ParseJson(info.out);
  EXPECT_EQ(j["wavelengths_nm"].Numbers(), (std::vector<double>{430, 530, 630, 730}));
  EXPECT_EQ(j["incident"].array.at(0)["rays"].number, 16.0);
  EXPECT_EQ(j["bytes"].number,
            static_cast<double>(std::filesystem::file_size(dir.File("thin-film-218.5.db"))));
}

// Issue 25: `gonio info` says how each layer was traced -- a thin film over something that
// scatters as a coherent stack in closed form, a layer too thick for a bin's phase to mean
// anything in power (with its fringe count), one against a diffuse backing by rays -- and a flat
// stack alone as one exact ray tree.
TEST(CliSmoke, InfoSaysWhichLayersWereTracedCoherently) {
  TempDir dir;
  const std::string material = dir.File("coated.textproto");
  {
    std::FILE* f = std::fopen(material.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs(
        "name: \"coated\"\n"
        "layers { name: \"film\" index: 2.3 optical_thickness_nm: 310.5 }\n"
        "layers { name: \"pane\" index: 1.5 thickness_um: 200 }\n"
        "layers { name: \"spacer\" index: 1.3 thickness_um: 20 }\n"
        "backing { kind: LAMBERTIAN reflectance { wavelength_nm: 380 value: 0.5 } }\n",
        f);
    std::fclose(f);
  }
  testing::CommandResult r =
      Gonio({"run", material, "--theta", "0", "--rays", "100", "-o", "coated.db"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  r = Gonio({"info", "coated.db", "--json"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = ParseJson(r.out);
  const auto& layers = j["layers"].array;
  ASSERT_EQ(layers.size(), 3u) << r.out;
  EXPECT_EQ(layers[0]["name"].string, "film");
  EXPECT_EQ(layers[0]["trace"].string, "coherent_stack");
  EXPECT_LT(layers[0]["fringes"].number, 0.1);  // 2 x 310.5 nm x (1/760 - 1/780) nm^-1
  EXPECT_EQ(layers[1]["trace"].string, "incoherent");
  EXPECT_NEAR(layers[1]["fringes"].number, 2 * 1.5 * 200e3 * (1 / 760.0 - 1 / 780.0), 1e-9);
  EXPECT_THAT(layers[1]["note"].string, HasSubstr("meaningless"));
  EXPECT_EQ(layers[2]["trace"].string, "incoherent");
  EXPECT_THAT(layers[2]["note"].string, HasSubstr("diffuse"));
  r = Gonio({"info", "coated.db"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_THAT(r.out, HasSubstr("layers[0] film: coherent flat stack"));
  EXPECT_THAT(r.out, HasSubstr("layers[1] pane: incoherent: its round trip spans 20.2 fringes"));

  r = Gonio({"run", "thin-film-310.5", "--rays", "1", "-o", "film.db"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  r = Gonio({"info", "film.db", "--json"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_EQ(ParseJson(r.out)["layers"].array.at(0)["trace"].string, "exact_tree");
}

// `gonio run PRESET --theta 30 --rays RAYS --wavelengths 1 -o NAME EXTRA...` in `dir`, then the
// --json of `gonio eval NAME --in 30,0 --out 25,200`.
std::string RunThenEval(const TempDir& dir, const std::string& preset, const std::string& rays,
                        const std::vector<std::string>& extra, const std::string& name) {
  std::vector<std::string> args = {"run", preset,          "--theta", "30", "--rays",
                                   rays,  "--wavelengths", "1",       "-o", name};
  args.insert(args.end(), extra.begin(), extra.end());
  const testing::CommandResult run = Gonio(args, dir.path());
  EXPECT_EQ(run.exit_code, 0) << run.Describe();
  const testing::CommandResult e =
      Gonio({"eval", name, "--in", "30,0", "--out", "25,200", "--json"}, dir.path());
  EXPECT_EQ(e.exit_code, 0) << e.Describe();
  return e.out;
}

// --target-error (issue 31 item 2): rounds of doubled rays per direction until the capture's own
// error is at most E; `gonio info` reports the rays taken and the error reached, and a target
// out of range is refused naming the plan field.
TEST(CliSmoke, TargetErrorTracesInRoundsAndInfoReportsTheErrorReached) {
  TempDir dir;
  const testing::CommandResult run = Gonio({"run", "paint-rough-3", "--theta", "30", "--rays",
                                            "500", "--target-error", "0.06", "-o", "target.db"},
                                           dir.path());
  ASSERT_EQ(run.exit_code, 0) << run.Describe();
  const testing::CommandResult r = Gonio({"info", "target.db", "--json"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const auto j = ParseJson(r.out);
  const auto& in = j["incident"].array.at(0);
  EXPECT_GT(in["rays"].number, 1024.0);  // more than the first round
  EXPECT_LE(in["error"].number, 0.06);
  EXPECT_GT(in["error"].number, 0.0);
  const testing::CommandResult text = Gonio({"info", "target.db"}, dir.path());
  EXPECT_THAT(text.out, HasSubstr("target error 0.06"));
  const testing::CommandResult bad =
      Gonio({"run", "paint-rough-3", "--target-error", "2", "-o", "bad.db"}, dir.path());
  EXPECT_EQ(bad.exit_code, 2) << bad.Describe();
  EXPECT_THAT(bad.err, HasSubstr("target_error"));
}

// --orientation: a plan averages the sample over its orientations by default, whatever its
// azimuth list (SamplingPlan.azimuth_average, issue 26 item 4); "fixed" traces the tile as placed,
// "averaged" says the default aloud, and anything else is a usage error naming the flag. The
// database records which (gonio info), and a fixed one's single azimuth is not turned as if
// isotropic: another incident azimuth is out of range (normal incidence excepted).
TEST(CliSmoke, OrientationFlagChoosesAveragedOrFixedTiles) {
  TempDir dir;
  auto eval = [&](const std::vector<std::string>& extra, const std::string& name) {
    return RunThenEval(dir, "rough-interface-3", "3000", extra, name);
  };
  const std::string by_default = eval({}, "default.db");
  EXPECT_EQ(eval({"--orientation", "averaged"}, "averaged.db"), by_default);
  const std::string fixed = eval({"--orientation", "fixed"}, "fixed.db");
  EXPECT_NE(fixed, by_default);
  // Several azimuths average too: the (30, 0) task of a --phi 0,90 plan is the one-azimuth
  // plan's task 0, traced alike; with --orientation fixed it is the tile as placed.
  EXPECT_EQ(eval({"--phi", "0,90"}, "two.db"), by_default);
  EXPECT_EQ(eval({"--phi", "0,90", "--orientation", "fixed"}, "two-fixed.db"), fixed);
  // gonio info states it: averaged, fixed, or a flat stack's never turned.
  auto info = [&](const std::string& db) {
    const testing::CommandResult r = Gonio({"info", db, "--json"}, dir.path());
    EXPECT_EQ(r.exit_code, 0) << r.Describe();
    return ParseJson(r.out);
  };
  for (const char* db : {"default.db", "averaged.db", "two.db"}) {
    EXPECT_EQ(info(db)["orientation"].string, "averaged") << db;
    EXPECT_TRUE(info(db)["isotropic"].boolean) << db;
    EXPECT_TRUE(info(db)["orientation_recorded"].boolean) << db;
  }
  for (const char* db : {"fixed.db", "two-fixed.db"}) {
    EXPECT_EQ(info(db)["orientation"].string, "fixed") << db;
    EXPECT_FALSE(info(db)["isotropic"].boolean) << db;
  }
  const testing::CommandResult text = Gonio({"info", "fixed.db"}, dir.path());
  EXPECT_THAT(text.out,
              HasSubstr("orientation  fixed: the tile as placed (one realisation, not assumed "
                        "isotropic); one incident azimuth: queries at any other are out of range"));
  EXPECT_THAT(Gonio({"info", "default.db"}, dir.path()).out,
              HasSubstr("orientation  averaged: isotropic, each ray met the tile turned"));
  // The fixed database answers at its azimuth and at normal incidence only.
  const testing::CommandResult turned =
      Gonio({"eval", "fixed.db", "--in", "30,90", "--out", "25,290", "--json"}, dir.path());
  EXPECT_NE(turned.exit_code, 0) << turned.Describe();
  EXPECT_THAT(turned.err, HasSubstr("one azimuth of a fixed-orientation sphere"));
  EXPECT_EQ(Gonio({"eval", "default.db", "--in", "30,90", "--out", "25,290", "--json"}, dir.path())
                .exit_code,
            0);
  ASSERT_EQ(Gonio({"run", "thin-film-310.5", "--rays", "1", "-o", "flat.db"}, dir.path()).exit_code,
            0);
  EXPECT_EQ(info("flat.db")["orientation"].string, "flat");
  EXPECT_TRUE(info("flat.db")["isotropic"].boolean);
  const testing::CommandResult bad =
      Gonio({"run", "rough-interface-3", "--orientation", "sideways"}, dir.path());
  EXPECT_EQ(bad.exit_code, 2) << bad.Describe();
  EXPECT_THAT(bad.err, HasSubstr("--orientation: 'sideways' is neither averaged nor fixed"));
}

// --branching roulette is the default tree (time_to_accuracy_bench's new one), split the tree
// before issue 9: another estimate of the same BRDF (its own noise); a bad value is named.
TEST(CliSmoke, BranchingFlagChoosesSplitOrRouletteTrees) {
  TempDir dir;
  auto eval = [&](const std::vector<std::string>& extra, const std::string& name) {
    return RunThenEval(dir, "paint-rough-3", "400", extra, name);
  };
  const std::string by_default = eval({}, "default.db");
  EXPECT_EQ(eval({"--branching", "roulette"}, "roulette.db"), by_default);
  EXPECT_NE(eval({"--branching", "split"}, "split.db"), by_default);
  const testing::CommandResult bad =
      Gonio({"run", "paint-rough-3", "--branching", "sometimes"}, dir.path());
  EXPECT_EQ(bad.exit_code, 2) << bad.Describe();
  EXPECT_THAT(bad.err, HasSubstr("--branching: 'sometimes' is neither split nor roulette"));
}

const std::vector<double> kFigure9OpticalThicknessNm = {218.5, 264.5, 310.5, 345.0,
                                                        448.5, 517.5, 586.5, 667.0};
const std::vector<std::string> kFigure9Names = {
    "thin-film-218.5", "thin-film-264.5", "thin-film-310.5", "thin-film-345.0",
    "thin-film-448.5", "thin-film-517.5", "thin-film-586.5", "thin-film-667.0"};

TEST(Presets, NamesAreTheEightFilmsTheGlassPaneTheSection4PaintsAndTheCoatedSystems) {
  std::vector<std::string> expected = {"glass-pane"};
  expected.insert(expected.end(), kFigure9Names.begin(), kFigure9Names.end());
  // Issue 4's presets (paper section 4); tests/paints checks what they contain.
  for (const char* name :
       {"iridescent-blue", "paint-particle-10", "paint-particle-20", "paint-particle-40",
        "paint-particle-80", "paint-rough-0", "paint-rough-1.5", "paint-rough-3", "paint-rough-6",
        "pearl", "rough-interface-1.5", "rough-interface-3", "rough-interface-6", "sunglasses",
        // Issue 25's coated systems.
        "clearcoat-paint", "pearl-3coat", "ar-coated-matte", "film-on-lambertian",
        // Issue 28's presets with real optical constants.
        "metallic-silver", "gold-film", "chrome", "pearl-rutile"}) {
    expected.push_back(name);
  }
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(client::ListPresets(), expected);
}

TEST(Presets, EveryPresetParsesAndCarriesItsOwnName) {
  for (const std::string& name : client::ListPresets()) {
    absl::StatusOr<proto::Material> m = client::LoadPreset(name);
    ASSERT_TRUE(m.ok()) << name << ": " << m.status();
    EXPECT_EQ(m->name(), name);
    EXPECT_TRUE(proto::ValidateMaterial(*m).ok());
  }
}

TEST(Presets, ThinFilmsAreThoseOfFigure9) {
  for (size_t i = 0; i < kFigure9Names.size(); ++i) {
    absl::StatusOr<proto::Material> m = client::ResolveMaterial(kFigure9Names[i]);
    ASSERT_TRUE(m.ok()) << m.status();
    EXPECT_EQ(proto::AmbientIndex(*m), 1.0);
    ASSERT_EQ(m->layers_size(), 1);
    EXPECT_EQ(m->layers(0).index(), 2.3);
    EXPECT_EQ(m->layers(0).optical_thickness_nm(), kFigure9OpticalThicknessNm[i]);
    EXPECT_NEAR(proto::LayerThicknessUm(m->layers(0)), kFigure9OpticalThicknessNm[i] / 2300.0,
                1e-15);
    EXPECT_EQ(m->backing().kind(), proto::Backing::BLACK);
    EXPECT_EQ(proto::BackingIndex(*m), 1.0);
  }
}

TEST(Presets, GlassPaneIsThreeMillimetresOfClearGlass) {
  absl::StatusOr<proto::Material> m = client::ResolveMaterial("glass-pane");
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->layers_size(), 1);
  EXPECT_EQ(m->layers(0).index(), 1.5);
  EXPECT_EQ(proto::LayerThicknessUm(m->layers(0)), 3000.0);
  EXPECT_EQ(m->layers(0).absorption().value_size(), 0);
  EXPECT_EQ(m->backing().kind(), proto::Backing::TRANSPARENT);
  EXPECT_EQ(proto::BackingIndex(*m), 1.0);
}

TEST(Presets, PresetTextIsTheShippedFile) {
  absl::StatusOr<std::string> text = client::PresetText("thin-film-310.5");
  ASSERT_TRUE(text.ok());
  EXPECT_THAT(*text, HasSubstr("optical_thickness_nm: 310.5"));
  EXPECT_THAT(*text, HasSubstr("# "));  // comments survive: presets document the format
}

TEST(Presets, UnknownNameIsNotFoundAndListsKnownNames) {
  absl::StatusOr<proto::Material> m = client::ResolveMaterial("thin-film-345");
  ASSERT_EQ(m.status().code(), absl::StatusCode::kNotFound);
  const std::string msg(m.status().message());
  EXPECT_THAT(msg, HasSubstr("unknown material 'thin-film-345'"));
  EXPECT_THAT(msg, HasSubstr("not a file, and not a preset"));
  for (const std::string& name : client::ListPresets()) EXPECT_THAT(msg, HasSubstr(name));
}

// Issue 30, first-day friction: a typo gets a suggestion, a missing file is "no such file", a
// path that is a folder is not a regular file.
TEST(Presets, ATypoIsAskedAboutAndAMissingFileIsNoSuchFile) {
  absl::StatusOr<proto::Material> m = client::ResolveMaterial("paint-rouhg-3");
  ASSERT_EQ(m.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(m.status().message()), HasSubstr("did you mean 'paint-rough-3'?"));
  m = client::ResolveMaterial("Pearl");  // case does not count
  EXPECT_THAT(std::string(m.status().message()), HasSubstr("did you mean 'pearl'?"));
  m = client::ResolveMaterial("velvet");  // nothing near: no guess
  EXPECT_THAT(std::string(m.status().message()), ::testing::Not(HasSubstr("did you mean")));
  EXPECT_EQ(client::NearestPreset("thin-film-310"), "thin-film-310.5");
  EXPECT_EQ(client::NearestPreset("zzzzzzzz"), "");
  m = client::ResolveMaterial("mine.textproto");
  ASSERT_EQ(m.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(m.status().message(), "mine.textproto: no such file");
  m = client::ResolveMaterial("no/such/dir/paint");
  EXPECT_EQ(m.status().message(), "no/such/dir/paint: no such file");
  TempDir dir;
  m = client::ResolveMaterial(dir.path() + "/");
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(m.status().message()), HasSubstr("not a regular file"));
}

// --rays takes a whole number in scientific notation (what one types for many rays), and still
// refuses a fraction with the flag named.
TEST(CliSmoke, RaysTakeScientificNotation) {
  TempDir dir;
  testing::CommandResult r =
      Gonio({"run", "thin-film-310.5", "--theta", "0", "--rays", "2e1", "-o", "f.db"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  r = Gonio({"info", "f.db", "--json"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_EQ(ParseJson(r.out)["incident"].array.at(0)["rays"].number, 20.0);
  r = Gonio({"run", "thin-film-310.5", "--rays", "2.5e0", "-o", "g.db"}, dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("--rays: '2.5e0' is not a non-negative whole number"));
}

TEST(Presets, AFileIsParsedAndWinsOverAPresetName) {
  TempDir dir;
  dir.Write("glass-pane", R"(name: "my-own" layers { index: 1.7 thickness_um: 2 })");
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  absl::StatusOr<proto::Material> m = client::ResolveMaterial("glass-pane");
  std::filesystem::current_path(cwd);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->name(), "my-own");
  EXPECT_EQ(m->layers(0).index(), 1.7);
}

TEST(Presets, FileErrorsNameFileAndLineOrField) {
  TempDir dir;
  const std::string bad =
      dir.Write("bad.textproto", "name: \"x\"\nlayers { index: 1.5 thickness_um: }\n");
  absl::StatusOr<proto::Material> m = client::ResolveMaterial(bad);
  ASSERT_FALSE(m.ok());
  EXPECT_THAT(std::string(m.status().message()), StartsWith(bad + ":2:"));
  const std::string neg = dir.Write("neg.textproto", "layers { index: 1.5 thickness_um: -1 }\n");
  m = client::ResolveMaterial(neg);
  ASSERT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(m.status().message()), HasSubstr("layers[0].thickness_um"));
}

// Issue 28: `gonio index` prints a shipped table's n and k as the tracer evaluates them.
TEST(CliSmoke, IndexPrintsAShippedTableAsJsonAndListsTheNames) {
  TempDir dir;
  const testing::CommandResult r =
      Gonio({"index", "Al", "--wavelengths-nm", "550", "--json"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.Describe();
  const testing::Json j = ParseJson(r.out);
  ASSERT_EQ(j["wavelengths_nm"].Numbers(), std::vector<double>{550.0});
  ASSERT_EQ(j["n"].Numbers().size(), 1u);
  EXPECT_NEAR(j["n"].Numbers()[0], 0.96, 1e-12);  // Rakic 1995
  EXPECT_NEAR(j["k"].Numbers()[0], 6.69, 1e-12);
  const testing::CommandResult two =
      Gonio({"index", "TiO2-rutile", "--wavelengths-nm", "450,650", "--json"}, dir.path());
  ASSERT_EQ(two.exit_code, 0) << two.Describe();
  const std::vector<double> n = ParseJson(two.out)["n"].Numbers();
  ASSERT_EQ(n.size(), 2u);
  EXPECT_GT(n[0] - n[1], 0.15);
  const testing::CommandResult list = Gonio({"index", "--list"}, dir.path());
  ASSERT_EQ(list.exit_code, 0) << list.Describe();
  for (const char* name : {"Al", "Ag", "Au", "Cu", "Cr", "TiO2-rutile", "TiO2-anatase",
                           "mica-muscovite", "fused-silica", "BK7", "water", "MgF2", "clearcoat"}) {
    EXPECT_THAT(list.out, HasSubstr(name));
  }
  const testing::CommandResult bad = Gonio({"index", "Alu"}, dir.path());
  EXPECT_EQ(bad.exit_code, 2) << bad.Describe();
  EXPECT_THAT(bad.err, HasSubstr("unknown optical-constant table 'Alu'; known: Al, Ag"));
}

// Issue 28: what needs the job's spectrum is refused at submit, naming the field and the end.
TEST(CliSmoke, AnIndexTableShortOfTheSpectrumIsRefusedAtSubmit) {
  TempDir dir;
  const std::string file = dir.Write(
      "short.textproto",
      "layers { thickness_um: 0.1 refractive_index { table { wavelength_nm: [400, 780] n: [2, 2] "
      "k: [0, 0] } } }\nbacking { kind: TRANSPARENT index: 1.5 }\n");
  const testing::CommandResult r = Gonio({"run", file, "--rays", "10", "-q"}, dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.Describe();
  EXPECT_THAT(r.err, HasSubstr("layers[0].refractive_index.table: covers 400-780 nm"));
  EXPECT_THAT(r.err, HasSubstr("starts at 380 nm (its short end is not covered)"));
}

}  // namespace
}  // namespace gonio
