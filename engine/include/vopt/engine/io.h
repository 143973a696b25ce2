// File formats (docs/interface.md "Files"): volumes, transfer functions, PNG.
// Every error names the file and what was wrong with it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::engine {

enum class DataType { kU8, kU16, kI16, kI32, kF32, kF64 };

// "u8|u16|i16|i32|f32|f64" (also NRRD/VTK spellings such as "uchar",
// "unsigned_short", "float", "double").
StatusOr<DataType> ParseDataType(const std::string& name);
const char* DataTypeName(DataType t);  // "u8", ...
size_t DataTypeSize(DataType t);

// Converts count little-endian elements of type t to float.
void ConvertToFloat(const void* src, DataType t, size_t count, float* dst);

// For raw files, whose header lives on the command line.
struct RawVolumeSpec {
  int nx = 0, ny = 0, nz = 0;
  DataType dtype = DataType::kF32;
  float sx = 1.0f, sy = 1.0f, sz = 1.0f;
  bool big_endian = false;
};

// NRRD (raw and gzip; uchar, ushort, short, int, float, double; spacings or
// space directions), VTK legacy structured points (binary big-endian and
// ASCII). Chosen by magic bytes, not by extension.
StatusOr<Volume> ReadVolume(const std::string& path);
StatusOr<Volume> ReadRawVolume(const std::string& path, const RawVolumeSpec& spec);

// Writers, for demo data, examples and tests.
Status WriteNrrd(const std::string& path, const Volume& volume, bool gzip);

// The project's JSON ({"table_size", "density", "points": [{"x", "rgba"}]})
// or a ParaView colour-map preset (RGBPoints / Points over data values,
// rescaled from the preset's own x span to [0, 1]). Validated: every x and
// component in [0, 1], table_size >= 2, density > 0.
StatusOr<TransferFunctionSpec> ReadTransferFunction(const std::string& path);
StatusOr<TransferFunctionSpec> ParseTransferFunctionJson(const std::string& text,
                                                         const std::string& source_name);

// PNG (RGBA8) through libpng.
StatusOr<std::vector<uint8_t>> EncodePng(const Image& image);
Status WritePng(const std::string& path, const Image& image);
StatusOr<Image> ReadPng(const std::string& path);

}  // namespace vopt::engine
