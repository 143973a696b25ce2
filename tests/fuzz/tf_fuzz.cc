// libFuzzer harness for the transfer-function parsers: the project's JSON
// and ParaView colour-map presets (engine/src/io/transfer_function_io.cc,
// paraview_preset_io.cc, colour_space.cc), through the in-memory entry
// point. An input whose first line is "#preset NAME" asks for that preset
// (the rest is the file). A spec that parses must build into a table; a
// refusal's message has no raw control bytes.
#include <cstdlib>
#include <string>

#include "fuzz_util.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"
#include "vopt/engine/types.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string text(reinterpret_cast<const char*>(data), size);
  std::string preset;
  if (text.rfind("#preset ", 0) == 0) {
    const size_t eol = text.find('\n');
    preset = text.substr(8, eol == std::string::npos ? std::string::npos : eol - 8);
    text = eol == std::string::npos ? std::string() : text.substr(eol + 1);
  }
  auto loaded = vopt::engine::LoadTransferFunctionJson(text, "fuzz.json", preset);
  if (!loaded.ok()) {
    if (loaded.status().message().empty() || vopt::fuzz::HasControlBytes(loaded.status().message())) std::abort();
    return 0;
  }
  // The parser validated it: it must build.
  auto tf = vopt::engine::BuildTransferFunction(loaded.value().spec);
  if (!tf.ok()) std::abort();
  // The file path entry point and the preset listing read the same bytes.
  if (size < 4096) {
    const std::string& path = vopt::fuzz::Scratch::Get().Write(
        reinterpret_cast<const uint8_t*>(text.data()), text.size(), ".json");
    auto names = vopt::engine::ListTransferFunctionPresets(path);
    if (names.ok() && loaded.value().preset_count != names.value().size()) std::abort();
  }
  return 0;
}
