// The dashboard's static files (server/dashboard/static/ and Debian's three.js), embedded in the
// binary at build time by cmake/embed_assets.cmake: nothing is read from disk at run time.
#ifndef GONIO_DASHBOARD_ASSETS_H_
#define GONIO_DASHBOARD_ASSETS_H_

#include <cstddef>
#include <string>

namespace gonio::dashboard {

struct Asset {
  const char* name;  // file name, e.g. "app.js"
  const char* data;
  size_t size;
  const char* mime;
};

// The asset called `name`, or null.
const Asset* FindAsset(const std::string& name);

}  // namespace gonio::dashboard

#endif  // GONIO_DASHBOARD_ASSETS_H_
