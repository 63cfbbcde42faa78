// Private to storage/: the child test of ChildContaining with its three plane normals computed
// once, so BuildCaptureRecords can partition many directions by exactly the same arithmetic.
#ifndef GONIO_STORAGE_SPHERE_SPLIT_H_
#define GONIO_STORAGE_SPHERE_SPLIT_H_

#include "gonio/storage/sphere.h"
#include "gonio/storage/vec3.h"

namespace gonio::storage::internal {

// With children (a, ab, ca), (ab, b, bc), (ca, bc, c), (bc, ca, ab): child 0 is the part of the
// parent strictly on a's side of the great circle through ab and ca, and so on for 1 and 2;
// what is left, the middle triangle and all three inner arcs, is child 3.
struct ChildSplitter {
  Vec3 n0, n1, n2;
  explicit ChildSplitter(const std::array<Triangle, 4>& children)
      : n0(Cross(children[3].c, children[3].b)),   // ab x ca
        n1(Cross(children[3].a, children[3].c)),   // bc x ab
        n2(Cross(children[3].b, children[3].a)) {  // ca x bc
  }
  int operator()(const Vec3& d) const {
    if (Dot(d, n0) > 0) return 0;
    if (Dot(d, n1) > 0) return 1;
    if (Dot(d, n2) > 0) return 2;
    return 3;
  }
};

}  // namespace gonio::storage::internal

#endif  // GONIO_STORAGE_SPHERE_SPLIT_H_
