// gonio.measure, gonio.sweep and gonio.design (issue 29 item 4): the `gonio measure`, `sweep` and
// `design` commands run in this process through client::RunCommandForJson, their --json document
// returned as text for the Python half (gonio/__init__.py) to load: the same dictionaries as the
// CLI's, by construction.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "bindings.h"
#include "gonio/client/commands.h"

namespace gonio::python {

void BindTools(py::module_& m) {
  m.def(
      "_command_json",
      [](const std::vector<std::string>& args) {
        absl::StatusOr<std::string> json;
        {
          py::gil_scoped_release release;
          json = client::RunCommandForJson(args);
        }
        if (!json.ok()) ThrowStatus(json.status());
        return *json;
      },
      py::arg("args"),
      "runs one gonio command line (without 'gonio', with --json) in this process; its JSON");
}

}  // namespace gonio::python
