// How messages write a number.
#pragma once

#include <string>

namespace vopt::engine {

// 17 significant digits, as std::ostream prints them (the value round-trips:
// 0.1 is "0.10000000000000001"). Thread safe.
std::string NumberText(double v);

}  // namespace vopt::engine
