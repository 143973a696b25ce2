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

// Transfer function files (docs/interface.md "Files"), either
//  - the project's JSON ({"table_size", "density", "points": [{"x", "rgba"}]}),
//    validated: every x and component in [0, 1], table_size in [2, 65536],
//    density > 0; or
//  - ParaView colour-map presets: a whole ColorMaps.json (an array of preset
//    objects, as ParaView ships it: trailing commas and // or /* */ comments
//    are tolerated, as ParaView's reader does) or a single preset (an object,
//    or an array of one). RGBPoints / Points are over data values and are
//    rescaled from the preset's own x span (both lists together) to [0, 1].
//
// Preset choice: preset_name empty picks the first preset; otherwise the
// first preset whose Name equals it exactly, else the first whose Name
// equals it ignoring case. An unknown name is INVALID_ARGUMENT listing up to
// five close matches. A preset_name with a file in the project's format is
// INVALID_ARGUMENT (that format holds one function and no names).
//
// ColorSpace (RGB when absent): RGB presets keep their control points
// (linear between them, as ParaView). HSV (hue taken the short way round
// only with "HSVWrap": true, ParaView's preset default being false), Lab
// (also CIELAB), Diverging (Moreland's Msh) and Step are interpolated as
// vtkColorTransferFunction does and emitted as one control point at each
// table position x_m = m / (T - 1), T = table_size (256 for presets), so the
// built table holds ParaView's colours at those positions. (A table_size
// changed afterwards gets a linear resampling of those colours.) Opacity
// comes from Points (midpoint and sharpness ignored: exact for ParaView's
// 0.5 and 0), or is a ramp from 0 to 1 when Points is absent.
//
// Other preset keys (NanColor, Creator, DefaultMap, Source, License, ...)
// are ignored: the engine has no NaN colour.
//
// Refused: categorical presets (IndexedColors, or Annotations without
// RGBPoints: "categorical presets are not supported for volume rendering"),
// ColorSpace "Lab/CIEDE2000" and unknown ones.
struct LoadedTransferFunction {
  TransferFunctionSpec spec;
  std::string preset_name;   // the chosen preset's Name; "" for the project's
                             // format or a preset without a Name
  std::string colour_space;  // "RGB", "HSV", "Lab", "Diverging" or "Step"
  size_t preset_count = 0;   // presets in the file; 0 for the project's format
};

StatusOr<LoadedTransferFunction> LoadTransferFunction(const std::string& path,
                                                      const std::string& preset_name = "");
StatusOr<LoadedTransferFunction> LoadTransferFunctionJson(const std::string& text,
                                                          const std::string& source_name,
                                                          const std::string& preset_name = "");

// The same, the spec only.
StatusOr<TransferFunctionSpec> ReadTransferFunction(const std::string& path,
                                                    const std::string& preset_name = "");
StatusOr<TransferFunctionSpec> ParseTransferFunctionJson(const std::string& text,
                                                         const std::string& source_name,
                                                         const std::string& preset_name = "");

// The Name of every preset in a ParaView preset file, in file order ("" for
// one without a Name), categorical ones included; empty for a file in the
// project's format.
StatusOr<std::vector<std::string>> ListTransferFunctionPresets(const std::string& path);

// PNG (RGBA8) through libpng.
StatusOr<std::vector<uint8_t>> EncodePng(const Image& image);
Status WritePng(const std::string& path, const Image& image);
StatusOr<Image> ReadPng(const std::string& path);

}  // namespace vopt::engine
