// The CLI's remote mode: the same subcommands against a vopt-server scene
// (--server ADDR, default $VOPT_SERVER; --scene NAME), plus push, scenes and
// watch.
#pragma once

#include <string>
#include <vector>

namespace vopt::cli {

// push | scenes | watch | eval | best | map | render; argv after the
// subcommand. Returns the process exit code.
int RunRemote(const std::string& command, const std::vector<std::string>& argv);

}  // namespace vopt::cli
