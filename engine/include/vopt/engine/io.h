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

// Converts count little-endian elements of type t to float. f64 values
// beyond float's range become +-inf (which the upload refuses): check them
// first with CheckFloatRange to name the value.
void ConvertToFloat(const void* src, DataType t, size_t count, float* dst);

// INVALID_ARGUMENT naming the first finite element (node (i,j,k) of an
// nx x ny x .. volume) whose magnitude exceeds float's range; OK for every
// type but f64.
Status CheckFloatRange(const void* src, DataType t, size_t count, int nx, int ny);

// For raw files, whose header lives on the command line.
struct RawVolumeSpec {
  int nx = 0, ny = 0, nz = 0;
  DataType dtype = DataType::kF32;
  float sx = 1.0f, sy = 1.0f, sz = 1.0f;
  bool big_endian = false;
};

// How ReadVolume picks what to read from a file.
struct VolumeReadOptions {
  // The point-data array to read, by its exact name (VTK XML .vti, legacy
  // VTK). Empty: the file's active scalars (a .vti's PointData Scalars=, a
  // legacy file's first SCALARS), else its first array (for a legacy file,
  // its first one-component point array). A name the file does
  // not have is refused (NOT_FOUND) listing the arrays it has; formats with
  // one unnamed array (NRRD, MetaImage) refuse any non-empty name.
  std::string array;
  // With `array` empty: refuse (INVALID_ARGUMENT, listing them) a file
  // where "its first array" would be a guess: several one-component point
  // arrays and none marked active (a .vti without PointData Scalars=, a
  // legacy file without SCALARS). The CLI sets it.
  bool refuse_ambiguous = false;
};

// Reads one 3-D scalar volume, the format chosen by the file's first bytes
// (never by its extension):
//  - NRRD (NRRD0001..NRRD0005): attached data or a detached header (.nhdr)
//    with "data file:" as one file, "LIST [subdim]" or the printf form
//    "fmt min max step [subdim]" (names relative to the header's folder);
//    encodings raw, gzip/gz, bzip2/bz2, ascii/text/txt; "line skip" and
//    "byte skip" (per data file; -1 = the data are the file's last bytes,
//    raw only); types (u)int8/16/32, float, double; either endian.
//    "kinds" other than domain/space refuse the file naming the axis; so
//    does dimension != 3, and, without kinds, spacings or space
//    directions, an axis 0 of 2 to 4 samples beside two axes of 16 or more
//    (an unlabelled RGB or vector image; add "kinds: domain domain domain"
//    if it is a volume).
//  - Legacy VTK STRUCTURED_POINTS, BINARY (big-endian) or ASCII: SCALARS
//    and FIELD arrays of (unsigned) char, (unsigned) short, int, float,
//    double; VECTORS, NORMALS, TENSORS, METADATA and lookup tables are read
//    past (an array of several components is refused if chosen).
//  - VTK XML ImageData (.vti): ascii, inline binary (base64), appended raw
//    or base64, each optionally vtkZLibDataCompressor blocks; UInt32 or
//    UInt64 headers; either byte order; one Piece.
//  - MetaImage (.mha with LOCAL data, .mhd with a data file beside it):
//    MET_(U)CHAR/SHORT/INT/FLOAT/DOUBLE, either byte order, raw or zlib
//    (CompressedData), HeaderSize (-1 = the file's last bytes), one channel.
// Axis orientation (NRRD space directions, VTI Direction, MetaImage
// TransformMatrix) is not applied: voxels keep their index order (x
// fastest), each spacing is its axis vector's length, and the origin is the
// world position of node (0,0,0) as the file states it (for a .vti,
// Origin + extent start * Spacing). Errors are one line naming the file (and
// for detached data the data file), the field, its value and what is
// accepted.
StatusOr<Volume> ReadVolume(const std::string& path, const VolumeReadOptions& options);
// ReadVolume(path, {}).
StatusOr<Volume> ReadVolume(const std::string& path);
StatusOr<Volume> ReadRawVolume(const std::string& path, const RawVolumeSpec& spec);

// Writers, for demo data, examples and tests. NRRD0004, little-endian
// float; "spacings" for a volume whose origin is (0,0,0), else "space
// dimension: 3", "space directions" and "space origin".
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
// PNG bytes in memory (EncodePng's, a RenderView reply's) to RGBA8; `what`
// names them in messages.
StatusOr<Image> DecodePng(const std::vector<uint8_t>& bytes, const std::string& what);

}  // namespace vopt::engine
