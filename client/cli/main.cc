// vopt: the command-line interface (docs/interface.md "Programs").
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "local_commands.h"
#include "vopt/engine/engine.h"
#ifdef VOPT_WITH_REMOTE
#include "remote_commands.h"
#endif

namespace {

constexpr const char* kUsage = R"(usage: vopt COMMAND [options]

Local mode (a volume file, engine in-process):
  vopt eval FILE --theta RAD --phi RAD
  vopt best FILE [--starts K] [--coarse N] [--max-evals N] [--tol DEG] [--minimize] [--from T,P] [--png OUT]
       [--reference [--reference-views 2000] [--reference-starts 3]]  (regret against a dense scan)
  vopt map FILE [--grid 36x36 | --fibonacci N] [--png OUT]
  vopt render FILE --theta RAD --phi RAD --png OUT
  vopt report FILE [FILE...] --out DIR [--grid 36x36 | --fibonacci N]  (markdown page: map, views, MI over time)
Remote mode (--server ADDR, default $VOPT_SERVER, and --scene NAME in place of FILE):
  vopt push FILE --server ADDR --scene NAME [--step N]
  vopt scenes --server ADDR
  vopt watch --server ADDR --scene NAME
  vopt eval|best|map|render --server ADDR --scene NAME ...

Scene options (docs/spec.md defaults): --tf FILE.json --width W --height H --fov DEG
  --distance D --step F --bins B --levels L --estimator plugin|miller-madow
  --count visible|all --colour composite|sample --ert A --range LO:HI
  --nan reject|empty --engine auto|cpu|cuda --sampling exact|fast --no-skip
  --preset fast|balanced|accurate (applied first; explicit options override it)
Raw volumes: --dims NXxNYxNZ --dtype u8|u16|i16|i32|f32|f64 [--spacing SX,SY,SZ]
Every command takes --json (one JSON object on stdout) and --quiet.
)";

bool HasOption(const std::vector<std::string>& argv, const std::string& name) {
  for (const auto& a : argv) {
    if (a == "--" + name || a.rfind("--" + name + "=", 0) == 0) return true;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << kUsage;
    return 2;
  }
  const std::string command = argv[1];
  const std::vector<std::string> rest(argv + 2, argv + argc);
  if (command == "--help" || command == "-h" || command == "help") {
    std::cout << kUsage;
    return 0;
  }
  if (command == "--version" || command == "version") {
    std::cout << "vopt 0.1.0 (cuda engine " << (vopt::engine::CudaCompiledIn() ? "built in" : "not built")
              << ")\n";
    return 0;
  }
  const bool remote_only = command == "push" || command == "scenes" || command == "watch";
  const bool local_command = command == "eval" || command == "best" || command == "map" || command == "render" ||
                             command == "report";
  if (!remote_only && !local_command) {
    return vopt::cli::Fail("unknown command '" + command + "' (see vopt --help)");
  }
  // Remote when a scene or server is named; a FILE argument means local.
  const bool remote = remote_only || HasOption(rest, "scene") || HasOption(rest, "server");
  if (remote) {
#ifdef VOPT_WITH_REMOTE
    return vopt::cli::RunRemote(command, rest);
#else
    return vopt::cli::Fail("remote mode not built: this vopt was built without gRPC (VOPT_BUILD_SERVICE=OFF)");
#endif
  }
  return vopt::cli::RunLocal(command, rest);
}
