// Text from the coordinator made safe to print on a terminal (issue 27): job, material and
// worker names and task messages come from other people, and an ESC or BEL in them would be
// obeyed by the terminal (recolour, retitle, rewrite the screen, beep) rather than shown.
#ifndef GONIO_CLIENT_TERMINAL_TEXT_H_
#define GONIO_CLIENT_TERMINAL_TEXT_H_

#include <string>
#include <string_view>

namespace gonio::client::internal {

// `text` with every control character (C0, DEL and the C1 controls U+0080 to U+009F, which some
// terminals obey too) and every byte that is not part of valid UTF-8 written as a visible escape:
// \e for ESC, \a, \n, \r, \t, else \xNN (a byte) or \u00NN (a C1 control). Printable UTF-8
// passes unchanged.
std::string TerminalSafe(std::string_view text);

}  // namespace gonio::client::internal

#endif  // GONIO_CLIENT_TERMINAL_TEXT_H_
