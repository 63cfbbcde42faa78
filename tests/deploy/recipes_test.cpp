// deploy/'s recipes against the code (issue 14): the systemd units pass `systemd-analyze
// verify`, and the Kubernetes manifests, the units and the Slurm script use only flags, ports,
// probes and environment variables the binaries have (tests/deploy/check_recipes.py).
#include <filesystem>
#include <string>

#include "gtest/gtest.h"
#include "process.h"

namespace gonio {
namespace {

namespace fs = std::filesystem;
using test_common::BinaryPath;
using test_common::FindProgram;
using test_common::RunCommand;
using test_common::SourcePath;
using test_common::TempDir;

TEST(RecipesTest, ManifestsUnitsAndScriptUseOnlyWhatTheBinariesHave) {
  const std::string python = FindProgram("python3");
  ASSERT_FALSE(python.empty()) << "python3 is missing (deploy/install-deps.sh installs it)";
  // Debian's python3 and python3-yaml, not whatever python3 comes first on PATH.
  const std::string interpreter = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : python;
  test_common::CommandResult r = RunCommand(
      {interpreter, SourcePath("tests/deploy/check_recipes.py"), SourcePath(""), BinaryPath("")},
      60);
  std::cout << r.out;
  EXPECT_EQ(r.exit_code, 0) << r.Describe();
  EXPECT_NE(r.out.find(" 0 problems"), std::string::npos) << r.Describe();
}

TEST(RecipesTest, SystemdUnitsPassSystemdAnalyzeVerify) {
  const std::string analyze = FindProgram("systemd-analyze");
  ASSERT_FALSE(analyze.empty()) << "systemd-analyze is missing (Debian package systemd)";
  // verify loads the units into an offline manager. It checks that ExecStart's binary exists
  // and that the units' dependencies (sysinit.target, network-online.target, ...) are known, so
  // it runs against a root of its own: the distribution's units, our two units in
  // /etc/systemd/system, and /usr/local/bin/gonio-* that exec the binaries of this build.
  TempDir root("gonio-systemd");
  const fs::path r = root.path();
  fs::create_directories(r / "etc/systemd/system");
  fs::create_directories(r / "usr/local/bin");
  fs::create_directories(r / "usr/lib/systemd");
  fs::copy("/usr/lib/systemd/system", r / "usr/lib/systemd/system",
           fs::copy_options::recursive | fs::copy_options::copy_symlinks);
  for (const char* bin : {"gonio-coordinator", "gonio-worker"}) {
    const fs::path p = r / "usr/local/bin" / bin;
    test_common::WriteFile(p.string(), "#!/bin/sh\nexec " + BinaryPath(bin) + " \"$@\"\n");
    fs::permissions(p, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec);
  }
  // ExecReload's kill (issue 27: `systemctl reload` re-reads the tokens file) as on the host.
  fs::create_directories(r / "usr/bin");
  test_common::WriteFile((r / "usr/bin/kill").string(), "#!/bin/sh\nexec /usr/bin/kill \"$@\"\n");
  fs::permissions(r / "usr/bin/kill",
                  fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec);
  for (const char* unit : {"gonio-coordinator.service", "gonio-worker@.service"}) {
    fs::copy_file(SourcePath(std::string("deploy/systemd/") + unit),
                  r / "etc/systemd/system" / unit);
  }
  // The template is verified through an instance, as systemctl would start it.
  fs::copy_file(r / "etc/systemd/system/gonio-worker@.service",
                r / "etc/systemd/system/gonio-worker@1.service");
  test_common::CommandResult v =
      RunCommand({analyze, "verify", "--man=no", "--root=" + root.path(),
                  (r / "etc/systemd/system/gonio-coordinator.service").string(),
                  (r / "etc/systemd/system/gonio-worker@1.service").string()},
                 120, {"SYSTEMD_LOG_LEVEL=notice"});
  EXPECT_EQ(v.exit_code, 0) << v.Describe();
  // Unknown keys and bad values are warnings with exit code 0: any message is a failure.
  EXPECT_EQ(v.out + v.err, "") << v.Describe();
}

}  // namespace
}  // namespace gonio
