// How messages write a number and quote what they were given.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace vopt::engine {

// `digits` significant digits, as std::ostream prints them; the default 17
// round-trips the value (0.1 is "0.10000000000000001"). Thread safe.
std::string NumberText(double v, int digits = 17);

// Input (file bytes, names, option and field values) made safe to quote in a
// one-line message: every byte below 0x20 (tab, CR and LF included), DEL and
// every byte that is not ASCII as \xNN; at most max_chars characters, then
// "...". Every layer quotes input through it, so an error message never
// carries a terminal's control sequence.
std::string Printable(std::string_view s, size_t max_chars = 80);

// A whole message made safe for a terminal or a log line, at the edge
// (what the server sends, what the command line prints): bytes below 0x20
// and DEL as \xNN, the rest (UTF-8 included) kept, nothing cut. A no-op on
// a message whose quotes went through Printable.
std::string WithoutControlBytes(std::string_view s);

}  // namespace vopt::engine
