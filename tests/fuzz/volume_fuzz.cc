// libFuzzer harness for one volume reader (VOPT_FUZZ_READER: 1 NRRD,
// 2 legacy VTK, 3 VTK XML .vti, 4 MetaImage). The input is written to a
// scratch file (the readers take a path; detached headers may name the
// scratch folder's data.raw / data.raw.gz) and given to that reader
// directly, past the magic-byte dispatch. Any result is fine; a crash,
// sanitizer report, hang or huge allocation is a bug. A volume read must be
// self-consistent (its data as many floats as its dims say); a refusal's
// message has no raw control bytes.
#include <cstdlib>
#include <fstream>

#include "fuzz_util.h"
#include "io/io_detail.h"
#include "vopt/engine/io.h"

namespace io = vopt::engine::io_detail;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  vopt::engine::VolumeReadOptions options;
  // Sometimes ask for an array by name (legacy VTK, .vti; the others refuse it).
  if (size % 5 == 4) options.array = "density";
#if VOPT_FUZZ_READER == 1
  const std::string& path = vopt::fuzz::Scratch::Get().Write(data, size, ".nhdr");
#elif VOPT_FUZZ_READER == 2
  const std::string& path = vopt::fuzz::Scratch::Get().Write(data, size, ".vtk");
#elif VOPT_FUZZ_READER == 3
  const std::string& path = vopt::fuzz::Scratch::Get().Write(data, size, ".vti");
#elif VOPT_FUZZ_READER == 4
  const std::string& path = vopt::fuzz::Scratch::Get().Write(data, size, ".mhd");
#else
#error "VOPT_FUZZ_READER must be 1..4"
#endif
  vopt::engine::StatusOr<vopt::engine::Volume> v = vopt::engine::InvalidArgument("unset");
#if VOPT_FUZZ_READER == 3
  v = io::ReadVti(path, options);
#else
  std::ifstream in;
  uint64_t file_size = 0;
  if (!io::OpenForReading(path, &in, &file_size).ok()) std::abort();
#if VOPT_FUZZ_READER == 1
  v = io::ReadNrrd(in, path, file_size, options);
#elif VOPT_FUZZ_READER == 2
  v = io::ReadVtkLegacy(in, path, file_size, options);
#else
  v = io::ReadMetaImage(in, path, file_size, options);
#endif
#endif
  if (v.ok()) {
    const vopt::engine::Volume& vol = v.value();
    if (vol.nx < 2 || vol.ny < 2 || vol.nz < 2 || vol.data.size() != vol.voxel_count()) std::abort();
  } else if (v.status().message().empty() || vopt::fuzz::HasControlBytes(v.status().message())) {
    std::abort();  // every refusal says why, with the file's bytes escaped
  }
  return 0;
}
