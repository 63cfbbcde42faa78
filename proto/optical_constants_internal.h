// The shipped optical-constant tables (optical_constants_library.cpp). Private to gonio_proto.
#ifndef GONIO_PROTO_OPTICAL_CONSTANTS_INTERNAL_H_
#define GONIO_PROTO_OPTICAL_CONSTANTS_INTERNAL_H_

#include <vector>

#include "gonio/proto/optical_constants.h"

namespace gonio::proto::internal {

// Every entry, built once (thread-safe), in `gonio index --list` order.
const std::vector<LibraryEntry>& Library();

}  // namespace gonio::proto::internal

#endif  // GONIO_PROTO_OPTICAL_CONSTANTS_INTERNAL_H_
