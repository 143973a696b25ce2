// Volume files: dispatch by magic bytes to the readers (nrrd_io.cc,
// vtk_legacy_io.cc, vti_io.cc, metaimage_io.cc), headerless raw files
// described on the command line, data type names, and the NRRD writer.
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "io/io_detail.h"
#include "vopt/engine/number_text.h"
#include "vopt/engine/io.h"

namespace vopt::engine {

using namespace io_detail;

StatusOr<DataType> ParseDataType(const std::string& name) {
  const std::string n = NormaliseTypeName(name);
  if (n == "u8" || n == "uchar" || n == "unsigned char" || n == "uint8" || n == "uint8 t") {
    return DataType::kU8;
  }
  if (n == "u16" || n == "ushort" || n == "unsigned short" || n == "unsigned short int" ||
      n == "uint16" || n == "uint16 t") {
    return DataType::kU16;
  }
  if (n == "i16" || n == "short" || n == "short int" || n == "signed short" ||
      n == "signed short int" || n == "int16" || n == "int16 t") {
    return DataType::kI16;
  }
  if (n == "i32" || n == "int" || n == "signed int" || n == "int32" || n == "int32 t") {
    return DataType::kI32;
  }
  if (n == "f32" || n == "float" || n == "float32") return DataType::kF32;
  if (n == "f64" || n == "double" || n == "float64") return DataType::kF64;
  return InvalidArgument("data type '" + Printable(name) +
                         "' unknown: expected u8, u16, i16, i32, f32 or f64");
}

const char* DataTypeName(DataType t) {
  switch (t) {
    case DataType::kU8: return "u8";
    case DataType::kU16: return "u16";
    case DataType::kI16: return "i16";
    case DataType::kI32: return "i32";
    case DataType::kF32: return "f32";
    case DataType::kF64: return "f64";
  }
  return "unknown";
}

size_t DataTypeSize(DataType t) {
  ElementFormat fmt;
  fmt.type = ElemOf(t);
  return fmt.size();
}

void ConvertToFloat(const void* src, DataType t, size_t count, float* dst) {
  ElementFormat fmt;
  fmt.type = ElemOf(t);
  const size_t esize = fmt.size();
  const auto* s = static_cast<const uint8_t*>(src);
  std::vector<uint8_t> buf(std::min(count * esize, kChunkBytes));
  const size_t per_chunk = kChunkBytes / esize;
  for (size_t done = 0; done < count;) {
    const size_t n = std::min(per_chunk, count - done);
    std::memcpy(buf.data(), s + done * esize, n * esize);  // swapped in place if needed
    ConvertElements(buf.data(), fmt, n, dst + done);
    done += n;
  }
}

Status CheckFloatRange(const void* src, DataType t, size_t count, int nx, int ny) {
  if (t != DataType::kF64) return Status::Ok();
  constexpr double kMax = std::numeric_limits<float>::max();
  const auto* s = static_cast<const uint8_t*>(src);
  for (size_t idx = 0; idx < count; ++idx) {
    double x;
    std::memcpy(&x, s + idx * sizeof(double), sizeof(double));
    if (std::isfinite(x) && std::fabs(x) > kMax) {
      const size_t i = idx % nx, j = (idx / nx) % ny, k = idx / (static_cast<size_t>(nx) * ny);
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "volume value at node (%zu,%zu,%zu) is %.17g: exceeds float's range (magnitude at most %.9g)",
                    i, j, k, x, kMax);
      return InvalidArgument(buf);
    }
  }
  return Status::Ok();
}

namespace {

// MetaImage headers start with one of these keys.
bool LooksLikeMetaImage(std::string_view head) {
  const size_t eol = head.find('\n');
  std::string_view first = Trim(head.substr(0, eol));
  const size_t eq = first.find('=');
  if (eq == std::string_view::npos) return false;
  const std::string key = Lower(Trim(first.substr(0, eq)));
  return key == "objecttype" || key == "objectsubtype" || key == "ndims" || key == "comment" ||
         key == "dimsize";
}

}  // namespace

StatusOr<Volume> ReadVolume(const std::string& path) { return ReadVolume(path, {}); }

StatusOr<Volume> ReadVolume(const std::string& path, const VolumeReadOptions& options) {
  std::ifstream in;
  uint64_t file_size = 0;
  VOPT_RETURN_IF_ERROR(OpenForReading(path, &in, &file_size));
  char magic[256] = {};
  in.read(magic, sizeof(magic));
  const std::string_view head(magic, static_cast<size_t>(in.gcount()));
  in.clear();
  in.seekg(0);
  if (head.substr(0, 4) == "NRRD") return ReadNrrd(in, path, file_size, options);
  if (head.substr(0, 14) == "# vtk DataFile") return ReadVtkLegacy(in, path, file_size, options);
  std::string_view xml = head;
  if (xml.substr(0, 3) == "\xef\xbb\xbf") xml.remove_prefix(3);  // a UTF-8 byte order mark
  xml = Trim(xml);
  if (xml.substr(0, 5) == "<?xml" || xml.substr(0, 8) == "<VTKFile") {
    in.close();
    return ReadVti(path, options);
  }
  if (LooksLikeMetaImage(head)) return ReadMetaImage(in, path, file_size, options);
  if (file_size == 0) return InvalidArgument(path + ": file is empty");
  return InvalidArgument(path + ": unrecognised file format (bad magic): expected a NRRD "
                         "('NRRD000x'), legacy VTK ('# vtk DataFile'), VTK XML ('<?xml' or "
                         "'<VTKFile') or MetaImage ('ObjectType = Image' or 'NDims = 3') "
                         "header; use raw input with explicit dims for headerless files");
}

StatusOr<Volume> ReadRawVolume(const std::string& path, const RawVolumeSpec& spec) {
  if (spec.nx < 0 || spec.ny < 0 || spec.nz < 0) {
    return InvalidArgument(path + ": volume dims " + std::to_string(spec.nx) + "x" +
                           std::to_string(spec.ny) + "x" + std::to_string(spec.nz) +
                           " invalid: every dimension must be >= 2");
  }
  size_t voxels = 0;
  VOPT_RETURN_IF_ERROR(CheckDims(path, static_cast<uint64_t>(spec.nx),
                                 static_cast<uint64_t>(spec.ny), static_cast<uint64_t>(spec.nz),
                                 &voxels));
  VOPT_RETURN_IF_ERROR(CheckSpacing(path, {spec.sx, spec.sy, spec.sz}));
  std::ifstream in;
  uint64_t file_size = 0;
  VOPT_RETURN_IF_ERROR(OpenForReading(path, &in, &file_size));
  ElementFormat fmt;
  fmt.type = ElemOf(spec.dtype);
  fmt.big_endian = spec.big_endian;
  const uint64_t data_bytes = uint64_t{voxels} * fmt.size();
  const std::string what = std::to_string(spec.nx) + "x" + std::to_string(spec.ny) + "x" +
                           std::to_string(spec.nz) + " " + DataTypeName(spec.dtype) + " = " +
                           HumanBytes(data_bytes);
  if (file_size < data_bytes) {
    return DataLoss(path + ": data truncated: raw " + what + " but the file has only " +
                    HumanBytes(file_size));
  }
  if (file_size > data_bytes) {
    return InvalidArgument(path + ": file size mismatch: raw " + what + " but the file has " +
                           HumanBytes(file_size) + " (check the dims and dtype)");
  }
  const uint64_t dims[3] = {static_cast<uint64_t>(spec.nx), static_cast<uint64_t>(spec.ny),
                            static_cast<uint64_t>(spec.nz)};
  Volume volume = EmptyVolume(dims, {spec.sx, spec.sy, spec.sz}, {0.0, 0.0, 0.0});
  ElementSink sink(fmt, voxels, &volume.data);
  VOPT_RETURN_IF_ERROR(ReadRaw(in, path, &sink));
  return volume;
}

namespace {

// Shortest text that reads back as the same double.
std::string ExactDouble(double v) {
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  return ec == std::errc() ? std::string(buf, end) : FormatDouble(v);
}

}  // namespace

Status WriteNrrd(const std::string& path, const Volume& volume, bool gzip) {
  if (volume.nx < 2 || volume.ny < 2 || volume.nz < 2) {
    return InvalidArgument(path + ": volume dims " + std::to_string(volume.nx) + "x" +
                           std::to_string(volume.ny) + "x" + std::to_string(volume.nz) +
                           " invalid: every dimension must be >= 2");
  }
  size_t voxels = 0;
  VOPT_RETURN_IF_ERROR(CheckDims(path, static_cast<uint64_t>(volume.nx),
                                 static_cast<uint64_t>(volume.ny), static_cast<uint64_t>(volume.nz),
                                 &voxels));
  if (volume.data.size() != voxels) {
    return InvalidArgument(path + ": volume has " + std::to_string(volume.data.size()) +
                           " samples but its dims need " + std::to_string(voxels));
  }
  VOPT_RETURN_IF_ERROR(CheckSpacing(path, {volume.sx, volume.sy, volume.sz}));
  VOPT_RETURN_IF_ERROR(CheckOrigin(path, {volume.ox, volume.oy, volume.oz}));
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out.is_open()) {
    return NotFound(path + ": cannot open for writing: " + std::strerror(errno));
  }
  std::ostringstream header;
  header << "NRRD0004\n"
         << "# written by vopt\n"
         << "type: float\n"
         << "dimension: 3\n"
         << "sizes: " << volume.nx << " " << volume.ny << " " << volume.nz << "\n";
  if (volume.ox == 0.0 && volume.oy == 0.0 && volume.oz == 0.0) {
    header << "spacings: " << FormatDouble(volume.sx) << " " << FormatDouble(volume.sy) << " "
           << FormatDouble(volume.sz) << "\n";
  } else {
    // NRRD allows a space origin only with a space and space directions.
    header << "space dimension: 3\n"
           << "space directions: (" << FormatDouble(volume.sx) << ",0,0) (0,"
           << FormatDouble(volume.sy) << ",0) (0,0," << FormatDouble(volume.sz) << ")\n"
           << "space origin: (" << ExactDouble(volume.ox) << "," << ExactDouble(volume.oy) << ","
           << ExactDouble(volume.oz) << ")\n";
  }
  header << "endian: little\n"
         << "encoding: " << (gzip ? "gzip" : "raw") << "\n\n";
  out << header.str();

  // Little-endian float bytes, a chunk at a time.
  const size_t per_chunk = kChunkBytes / sizeof(float);
  std::vector<uint8_t> bytes(kChunkBytes);
  std::vector<uint8_t> zbuf;
  z_stream zs{};
  if (gzip) {
    // 16 + MAX_WBITS: a gzip header and trailer.
    if (deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 16 + MAX_WBITS, 8,
                     Z_DEFAULT_STRATEGY) != Z_OK) {
      return Internal(path + ": cannot initialise zlib deflate");
    }
    zbuf.resize(kChunkBytes);
  }
  Status status;
  const size_t count = volume.data.size();
  for (size_t done = 0; done < count || gzip;) {
    const size_t n = std::min(per_chunk, count - done);
    std::memcpy(bytes.data(), volume.data.data() + done, n * sizeof(float));
    if constexpr (std::endian::native == std::endian::big) SwapBytes(bytes.data(), 4, n);
    done += n;
    if (!gzip) {
      out.write(reinterpret_cast<const char*>(bytes.data()),
                static_cast<std::streamsize>(n * sizeof(float)));
      continue;
    }
    const bool last = done == count;
    zs.next_in = bytes.data();
    zs.avail_in = static_cast<uInt>(n * sizeof(float));
    int rc = Z_OK;
    do {
      zs.next_out = zbuf.data();
      zs.avail_out = static_cast<uInt>(zbuf.size());
      rc = deflate(&zs, last ? Z_FINISH : Z_NO_FLUSH);
      if (rc == Z_STREAM_ERROR) break;
      out.write(reinterpret_cast<const char*>(zbuf.data()),
                static_cast<std::streamsize>(zbuf.size() - zs.avail_out));
    } while (zs.avail_out == 0);
    if (rc == Z_STREAM_ERROR) {
      status = Internal(path + ": zlib deflate failed");
      break;
    }
    if (last) break;
  }
  if (gzip) deflateEnd(&zs);
  VOPT_RETURN_IF_ERROR(status);
  out.close();
  if (!out) return DataLoss(path + ": write failed: " + std::strerror(errno));
  return Status::Ok();
}

}  // namespace vopt::engine
