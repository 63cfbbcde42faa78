// Levenshtein distance between two short names, for "did you mean" in error messages (a preset's
// name, a material field path). Written by hand: a dozen lines, and no Debian library offers it.
#ifndef GONIO_PROTO_EDIT_DISTANCE_H_
#define GONIO_PROTO_EDIT_DISTANCE_H_

#include <algorithm>
#include <cctype>
#include <cstddef>
#include <string_view>
#include <vector>

namespace gonio::proto {

// Insertions, deletions and substitutions turning a into b; letters compared case-insensitively
// when ignore_case.
inline size_t EditDistance(std::string_view a, std::string_view b, bool ignore_case = false) {
  auto same = [&](char x, char y) {
    if (!ignore_case) return x == y;
    return std::tolower(static_cast<unsigned char>(x)) ==
           std::tolower(static_cast<unsigned char>(y));
  };
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (same(a[i - 1], b[j - 1]) ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace gonio::proto

#endif  // GONIO_PROTO_EDIT_DISTANCE_H_
