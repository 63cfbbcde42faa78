// `gonio render` and `gonio gallery` (issue 8): their flags and what they do. commands.cpp only
// registers them.
#ifndef GONIO_CLIENT_RENDER_COMMAND_H_
#define GONIO_CLIENT_RENDER_COMMAND_H_

#include <functional>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "gonio/render/renderer.h"

namespace gonio::client::internal {

// Called with the command to run when the subcommand is chosen on the command line.
using SelectCommand = std::function<void(std::function<absl::Status()>)>;

void AddRenderCommand(CLI::App* app, const SelectCommand& select);
void AddGalleryCommand(CLI::App* app, const SelectCommand& select);

// A render's progress on stderr: a bar with rows done and an ETA, redrawn in place on a
// terminal, a line every 10% otherwise. Thread-safe through Renderer's serialised callback.
std::function<void(int, int)> RenderProgress(const std::string& label);

// A finished job's database, fetched from the coordinator into `cache_dir` as SHA256.db (the
// download's checksum verified; a cached file is reused when its own SHA-256 still matches).
// FAILED_PRECONDITION naming the state when the job has not succeeded.
absl::StatusOr<std::string> FetchJobDatabase(const std::string& coordinator,
                                             const std::string& job_id,
                                             const std::string& cache_dir);

// The default cache: $GONIO_CACHE_DIR, else $XDG_CACHE_HOME/gonio, else $HOME/.cache/gonio.
std::string DefaultCacheDir();

// "WxH" with both at least 1: INVALID_ARGUMENT naming --size otherwise.
absl::Status ParseSize(const std::string& text, int* width, int* height);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_RENDER_COMMAND_H_
