// Volume readers and writers: NRRD (attached header; raw, gzip and ascii
// encodings), VTK legacy STRUCTURED_POINTS (binary big-endian and ASCII) and
// headerless raw files described on the command line.
//
// Every header value is checked before anything is allocated from it: the
// voxel count must not overflow, must stay below an absurdity cap, and (for
// raw data) the file must hold the bytes the header declares. Compressed data
// is inflated in chunks, so a small corrupt file cannot make the reader
// allocate what it merely claims to contain.
#include <zlib.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "vopt/engine/io.h"

namespace vopt::engine {
namespace {

// More voxels than this is refused as absurd (64 GiB of floats).
constexpr uint64_t kMaxVoxels = uint64_t{1} << 34;
// A header longer than this is not a header.
constexpr size_t kMaxHeaderBytes = size_t{1} << 20;
// Read and inflate in chunks of this many bytes (a multiple of 8).
constexpr size_t kChunkBytes = size_t{1} << 20;

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string Upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

std::vector<std::string> SplitWords(std::string_view s) {
  std::vector<std::string> words;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    size_t j = i;
    while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j]))) ++j;
    if (j > i) words.emplace_back(s.substr(i, j - i));
    i = j;
  }
  return words;
}

// Collapses runs of whitespace and underscores to one space: "unsigned_short"
// and "unsigned  short" both become "unsigned short".
std::string NormaliseTypeName(std::string_view s) {
  std::string out;
  bool space = false;
  for (char c : Trim(s)) {
    if (c == '_' || std::isspace(static_cast<unsigned char>(c))) {
      space = true;
      continue;
    }
    if (space && !out.empty()) out.push_back(' ');
    space = false;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

// The whole (trimmed) field as one number; a leading '+' is allowed.
template <class T>
bool ParseNumber(std::string_view s, T* out) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

bool ParseU64(std::string_view s, uint64_t* out) { return ParseNumber(s, out); }
bool ParseI64(std::string_view s, int64_t* out) { return ParseNumber(s, out); }
bool ParseDouble(std::string_view s, double* out) { return ParseNumber(s, out); }

std::string FormatDouble(double v) {
  std::ostringstream os;
  os.precision(9);
  os << v;
  return os.str();
}

std::string DimsString(uint64_t nx, uint64_t ny, uint64_t nz) {
  return std::to_string(nx) + "x" + std::to_string(ny) + "x" + std::to_string(nz);
}

// Checks dimensions read from a header: each >= 2, the product fits size_t,
// is at most kMaxVoxels, and each fits an int. On success *voxels is the
// product.
Status CheckDims(const std::string& path, uint64_t nx, uint64_t ny, uint64_t nz,
                 size_t* voxels) {
  const std::string dims = DimsString(nx, ny, nz);
  if (nx < 2 || ny < 2 || nz < 2) {
    return InvalidArgument(path + ": volume dims " + dims +
                           " invalid: every dimension must be >= 2");
  }
  size_t a = 0, b = 0;
  if (nx > std::numeric_limits<size_t>::max() || ny > std::numeric_limits<size_t>::max() ||
      nz > std::numeric_limits<size_t>::max() ||
      __builtin_mul_overflow(static_cast<size_t>(nx), static_cast<size_t>(ny), &a) ||
      __builtin_mul_overflow(a, static_cast<size_t>(nz), &b)) {
    return InvalidArgument(path + ": volume dims " + dims +
                           " invalid: the voxel count overflows size_t");
  }
  if (b > kMaxVoxels) {
    return InvalidArgument(path + ": volume dims " + dims + " invalid: " + std::to_string(b) +
                           " voxels is absurd (the limit is 2^34)");
  }
  const uint64_t int_max = static_cast<uint64_t>(std::numeric_limits<int>::max());
  if (nx > int_max || ny > int_max || nz > int_max) {
    return InvalidArgument(path + ": volume dims " + dims +
                           " invalid: every dimension must fit a 32-bit int");
  }
  *voxels = b;
  return Status::Ok();
}

Status CheckSpacing(const std::string& path, const std::array<double, 3>& s) {
  for (double v : s) {
    if (!std::isfinite(v) || v <= 0.0 || v > std::numeric_limits<float>::max() ||
        static_cast<float>(v) <= 0.0f) {
      return InvalidArgument(path + ": spacing " + FormatDouble(s[0]) + "," +
                             FormatDouble(s[1]) + "," + FormatDouble(s[2]) +
                             " invalid: every spacing must be finite and > 0");
    }
  }
  return Status::Ok();
}

// How elements are stored: a DataType, or a signed 8-bit VTK "char", which
// has no DataType of its own.
struct ElementFormat {
  DataType type = DataType::kF32;
  bool signed_char = false;
  bool big_endian = false;

  size_t size() const { return signed_char ? 1 : DataTypeSize(type); }
  std::string name() const { return signed_char ? "i8" : DataTypeName(type); }
};

void SwapBytes(uint8_t* data, size_t elem_size, size_t count) {
  if (elem_size <= 1) return;
  for (size_t i = 0; i < count; ++i) std::reverse(data + i * elem_size, data + (i + 1) * elem_size);
}

// Converts count elements stored as fmt (byte order included) to float. May
// byte-swap src in place.
void ConvertElements(uint8_t* src, const ElementFormat& fmt, size_t count, float* dst) {
  if (fmt.signed_char) {
    for (size_t i = 0; i < count; ++i) dst[i] = static_cast<float>(static_cast<int8_t>(src[i]));
    return;
  }
  if (fmt.big_endian) SwapBytes(src, DataTypeSize(fmt.type), count);
  ConvertToFloat(src, fmt.type, count, dst);
}

std::string HumanBytes(uint64_t n) { return std::to_string(n) + " bytes"; }

// Raw data: the caller has checked that the stream holds count elements.
Status ReadRawElements(std::istream& in, const std::string& path, const ElementFormat& fmt,
                       size_t count, std::vector<float>* out) {
  const size_t esize = fmt.size();
  out->assign(count, 0.0f);
  std::vector<uint8_t> buf(kChunkBytes);
  const size_t per_chunk = kChunkBytes / esize;
  for (size_t done = 0; done < count;) {
    const size_t n = std::min(per_chunk, count - done);
    in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(n * esize));
    if (static_cast<size_t>(in.gcount()) != n * esize) {
      return DataLoss(path + ": data truncated: expected " + HumanBytes(uint64_t{count} * esize) +
                      " of " + fmt.name() + " data but the file ends after " +
                      HumanBytes(uint64_t{done} * esize + static_cast<uint64_t>(in.gcount())));
    }
    ConvertElements(buf.data(), fmt, n, out->data() + done);
    done += n;
  }
  return Status::Ok();
}

// gzip (or zlib) data, inflated a chunk at a time; the output grows only as
// real data arrives. The stream's checksum is checked; data past the
// declared size is ignored.
Status ReadGzipElements(std::istream& in, const std::string& path, const ElementFormat& fmt,
                        size_t count, std::vector<float>* out) {
  const size_t esize = fmt.size();
  const uint64_t expected = uint64_t{count} * esize;
  out->clear();
  out->reserve(std::min<size_t>(count, kChunkBytes));
  z_stream zs{};
  // 32 + MAX_WBITS: detect a gzip or zlib header automatically.
  if (inflateInit2(&zs, 32 + MAX_WBITS) != Z_OK) {
    return Internal(path + ": cannot initialise zlib inflate");
  }
  std::vector<uint8_t> inbuf(kChunkBytes);
  std::vector<uint8_t> outbuf(kChunkBytes);
  std::vector<float> converted(kChunkBytes);
  Status status;
  bool input_eof = false;
  size_t out_fill = 0;  // bytes in outbuf not yet converted
  uint64_t produced = 0;
  bool ended = false;  // inflate reached the stream's end (and checked its trailer)
  // Next chunk of compressed input once inflate has used the last one.
  auto Refill = [&] {
    if (zs.avail_in != 0 || input_eof) return;
    in.read(reinterpret_cast<char*>(inbuf.data()), static_cast<std::streamsize>(inbuf.size()));
    zs.next_in = inbuf.data();
    zs.avail_in = static_cast<uInt>(in.gcount());
    if (in.gcount() == 0) input_eof = true;
  };
  while (produced < expected) {
    Refill();
    if (zs.avail_in == 0 && input_eof) {
      status = DataLoss(path + ": gzip data truncated: expected " + HumanBytes(expected) +
                        " of " + fmt.name() + " data but the compressed stream is cut off after " +
                        HumanBytes(produced));
      break;
    }
    const uint64_t want = std::min<uint64_t>(outbuf.size() - out_fill, expected - produced);
    zs.next_out = outbuf.data() + out_fill;
    zs.avail_out = static_cast<uInt>(want);
    const int rc = inflate(&zs, Z_NO_FLUSH);
    const size_t got = static_cast<size_t>(want - zs.avail_out);
    out_fill += got;
    produced += got;
    if (rc != Z_OK && rc != Z_STREAM_END && rc != Z_BUF_ERROR) {
      status = DataLoss(path + ": gzip stream corrupt: " +
                        (zs.msg != nullptr ? std::string(zs.msg) : std::string("inflate failed")));
      break;
    }
    const bool stream_end = rc == Z_STREAM_END;
    ended = ended || stream_end;
    if (out_fill == outbuf.size() || produced >= expected || stream_end) {
      const size_t n = out_fill / esize;
      ConvertElements(outbuf.data(), fmt, n, converted.data());
      out->insert(out->end(), converted.begin(), converted.begin() + n);
      const size_t rest = out_fill - n * esize;
      std::memmove(outbuf.data(), outbuf.data() + n * esize, rest);
      out_fill = rest;
    }
    if (stream_end && produced < expected) {
      status = DataLoss(path + ": gzip data truncated: expected " + HumanBytes(expected) +
                        " of " + fmt.name() + " data but the stream ends after " +
                        HumanBytes(produced));
      break;
    }
  }
  // Read on to the stream's end so that zlib checks the trailer (gzip's
  // CRC-32 and length, zlib's Adler-32): a flipped bit in the data must not
  // load silently. More than a chunk past the declared size is ignored
  // unchecked, as the header says how much data there is.
  if (status.ok() && !ended) {
    uint8_t* scratch = outbuf.data();
    uint64_t beyond = 0;
    for (;;) {
      Refill();
      if (zs.avail_in == 0 && input_eof) {
        status = DataLoss(path + ": gzip data truncated: the compressed stream is cut off before its " +
                          "checksum trailer (all " + HumanBytes(expected) + " of data were read)");
        break;
      }
      zs.next_out = scratch;
      zs.avail_out = static_cast<uInt>(outbuf.size());
      const int rc = inflate(&zs, Z_NO_FLUSH);
      beyond += outbuf.size() - zs.avail_out;
      if (rc == Z_STREAM_END) break;
      if (rc != Z_OK && rc != Z_BUF_ERROR) {
        status = DataLoss(path + ": gzip stream corrupt: " +
                          (zs.msg != nullptr ? std::string(zs.msg) : std::string("inflate failed")));
        break;
      }
      if (beyond > kChunkBytes) break;
    }
  }
  inflateEnd(&zs);
  if (!status.ok()) {
    out->clear();
    out->shrink_to_fit();
  }
  return status;
}

// Whitespace-separated numbers; remaining is the number of bytes left in the
// file, so count can be checked before anything is allocated.
Status ReadAsciiElements(std::istream& in, const std::string& path, size_t count,
                         uint64_t remaining, std::vector<float>* out) {
  // n values need at least 2n - 1 characters.
  if (remaining < uint64_t{count} * 2 - 1) {
    return InvalidArgument(path + ": too few ascii values: the header declares " +
                           std::to_string(count) + " but only " + HumanBytes(remaining) +
                           " of data follow");
  }
  std::string text(static_cast<size_t>(remaining), '\0');
  in.read(text.data(), static_cast<std::streamsize>(remaining));
  text.resize(static_cast<size_t>(in.gcount()));
  out->assign(count, 0.0f);
  const char* p = text.data();
  const char* end = text.data() + text.size();
  for (size_t i = 0; i < count; ++i) {
    while (p < end && std::isspace(static_cast<unsigned char>(*p))) ++p;
    if (p == end) {
      out->clear();
      return InvalidArgument(path + ": too few ascii values: the header declares " +
                             std::to_string(count) + " but the file holds " + std::to_string(i));
    }
    if (*p == '+') ++p;
    double v = 0.0;
    auto [q, ec] = std::from_chars(p, end, v);
    if (ec == std::errc::result_out_of_range) {
      // Overflow to +-inf or underflow to 0, as strtod would.
      const char* t = p;
      while (t < end && !std::isspace(static_cast<unsigned char>(*t))) ++t;
      std::string token(p, t);
      v = std::strtod(token.c_str(), nullptr);
      q = t;
    } else if (ec != std::errc() ||
               (q < end && !std::isspace(static_cast<unsigned char>(*q)))) {
      const char* t = p;
      while (t < end && !std::isspace(static_cast<unsigned char>(*t)) && t - p < 32) ++t;
      out->clear();
      return InvalidArgument(path + ": ascii value " + std::to_string(i) + " '" +
                             std::string(p, t) + "' is not a number");
    }
    (*out)[i] = static_cast<float>(v);
    p = q;
  }
  return Status::Ok();
}

// Lines of a text header, read from a binary stream so that the data offset
// is exact.
class HeaderReader {
 public:
  HeaderReader(std::istream& in, const std::string& path) : in_(in), path_(path) {}

  // False at end of file. Strips "\n" and "\r\n".
  bool Next(std::string* line, Status* status) {
    line->clear();
    int c = in_.get();
    if (c == std::char_traits<char>::eof()) return false;
    while (c != std::char_traits<char>::eof() && c != '\n') {
      if (++consumed_ > kMaxHeaderBytes) {
        *status = InvalidArgument(path_ + ": header longer than " + HumanBytes(kMaxHeaderBytes) +
                                  " (is this a text header at all?)");
        return false;
      }
      line->push_back(static_cast<char>(c));
      c = in_.get();
    }
    if (c == std::char_traits<char>::eof()) in_.clear();  // keep tellg() working
    if (!line->empty() && line->back() == '\r') line->pop_back();
    ++line_number_;
    return true;
  }
  int line_number() const { return line_number_; }

 private:
  std::istream& in_;
  const std::string& path_;
  size_t consumed_ = 0;
  int line_number_ = 0;
};

uint64_t BytesLeft(std::istream& in, uint64_t file_size) {
  const std::streamoff pos = in.tellg();
  if (pos < 0 || static_cast<uint64_t>(pos) > file_size) return 0;
  return file_size - static_cast<uint64_t>(pos);
}

// ---------------------------------------------------------------- NRRD ----

// A volume of the header's shape and spacing, its data still to be read.
Volume EmptyVolume(const uint64_t (&dims)[3], const std::array<double, 3>& spacing) {
  Volume volume;
  volume.nx = static_cast<int>(dims[0]);
  volume.ny = static_cast<int>(dims[1]);
  volume.nz = static_cast<int>(dims[2]);
  volume.sx = static_cast<float>(spacing[0]);
  volume.sy = static_cast<float>(spacing[1]);
  volume.sz = static_cast<float>(spacing[2]);
  return volume;
}

StatusOr<Volume> ReadNrrd(std::ifstream& in, const std::string& path, uint64_t file_size) {
  HeaderReader header(in, path);
  std::string line;
  Status status;
  header.Next(&line, &status);  // the magic, already checked
  std::string type_name, encoding, endian, sizes_text, spacings_text, directions_text;
  bool have_dimension = false;
  int64_t byte_skip = 0;
  bool blank_seen = false;
  while (header.Next(&line, &status)) {
    const std::string_view l = Trim(line);
    if (l.empty()) {
      blank_seen = true;
      break;
    }
    if (l.front() == '#') continue;
    const std::string where = path + ": header line " + std::to_string(header.line_number());
    // "key:=value" pairs carry free-form metadata.
    const size_t kv = l.find(":=");
    size_t colon = l.find(": ");
    if (kv != std::string_view::npos && (colon == std::string_view::npos || kv < colon)) continue;
    if (colon == std::string_view::npos && l.back() == ':') colon = l.size() - 1;  // empty value
    if (colon == std::string_view::npos) {
      return InvalidArgument(where + " '" + std::string(l) +
                             "' malformed: expected 'field: value'");
    }
    const std::string field = Lower(Trim(l.substr(0, colon)));
    const std::string value(Trim(l.substr(std::min(l.size(), colon + 2))));
    if (field == "type") {
      type_name = value;
    } else if (field == "dimension") {
      int64_t d = 0;
      if (!ParseI64(value, &d)) {
        return InvalidArgument(where + ": dimension '" + value + "' is not a number");
      }
      if (d != 3) {
        return InvalidArgument(where + ": dimension " + value +
                               " unsupported: only 3-dimensional scalar volumes are read");
      }
      have_dimension = true;
    } else if (field == "sizes") {
      sizes_text = value;
    } else if (field == "spacings") {
      spacings_text = value;
    } else if (field == "space directions") {
      directions_text = value;
    } else if (field == "endian") {
      endian = Lower(value);
      if (endian != "little" && endian != "big") {
        return InvalidArgument(where + ": endian '" + value +
                               "' unknown: expected 'little' or 'big'");
      }
    } else if (field == "encoding") {
      encoding = Lower(value);
    } else if (field == "data file" || field == "datafile") {
      return Unimplemented(path + ": detached data file '" + value +
                           "' unsupported: only NRRD files with attached data are read");
    } else if (field == "byte skip" || field == "byteskip") {
      if (!ParseI64(value, &byte_skip) || byte_skip < -1) {
        return InvalidArgument(where + ": byte skip '" + value + "' invalid: expected -1 or >= 0");
      }
    } else if (field == "line skip" || field == "lineskip") {
      int64_t n = 0;
      if (!ParseI64(value, &n) || n != 0) {
        return Unimplemented(where + ": line skip '" + value + "' unsupported");
      }
    } else if (field == "block size" || field == "blocksize") {
      // Only used by type "block", which is rejected below.
    } else if (field == "space" || field == "space dimension" || field == "kinds" ||
               field == "content" || field == "min" || field == "max" || field == "old min" ||
               field == "oldmin" || field == "old max" || field == "oldmax" ||
               field == "number" || field == "sample units" || field == "sampleunits" ||
               field == "thicknesses" || field == "axis mins" || field == "axismins" ||
               field == "axis maxs" || field == "axismaxs" || field == "centers" ||
               field == "centerings" || field == "labels" || field == "units" ||
               field == "space units" || field == "space origin" ||
               field == "measurement frame") {
      // Known fields that do not change how the samples are read.
    } else {
      return InvalidArgument(where + ": unknown field '" + field + "'");
    }
  }
  if (!status.ok()) return status;
  if (!blank_seen) {
    return InvalidArgument(path + ": header never ends: expected a blank line before the data");
  }
  if (type_name.empty()) return InvalidArgument(path + ": required field 'type' missing");
  if (!have_dimension) return InvalidArgument(path + ": required field 'dimension' missing");
  if (sizes_text.empty()) return InvalidArgument(path + ": required field 'sizes' missing");
  if (encoding.empty()) return InvalidArgument(path + ": required field 'encoding' missing");

  StatusOr<DataType> type = ParseDataType(type_name);
  if (!type.ok()) {
    return InvalidArgument(path + ": type '" + type_name +
                           "' unsupported: expected uchar, ushort, short, int, float or double");
  }
  ElementFormat fmt;
  fmt.type = *type;

  const std::vector<std::string> sizes = SplitWords(sizes_text);
  if (sizes.size() != 3) {
    return InvalidArgument(path + ": sizes '" + sizes_text + "' invalid: expected 3 numbers");
  }
  uint64_t dims[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i) {
    if (!ParseU64(sizes[i], &dims[i])) {
      return InvalidArgument(path + ": sizes '" + sizes_text + "' invalid: '" + sizes[i] +
                             "' is not a non-negative integer");
    }
  }
  size_t voxels = 0;
  VOPT_RETURN_IF_ERROR(CheckDims(path, dims[0], dims[1], dims[2], &voxels));

  std::array<double, 3> spacing = {1.0, 1.0, 1.0};
  if (!spacings_text.empty()) {
    const std::vector<std::string> words = SplitWords(spacings_text);
    if (words.size() != 3) {
      return InvalidArgument(path + ": spacings '" + spacings_text +
                             "' invalid: expected 3 numbers");
    }
    for (int i = 0; i < 3; ++i) {
      if (!ParseDouble(words[i], &spacing[i])) {
        return InvalidArgument(path + ": spacings '" + spacings_text + "' invalid: '" + words[i] +
                               "' is not a number");
      }
    }
  } else if (!directions_text.empty()) {
    // "(a,b,c) (d,e,f) (g,h,i)": each axis' spacing is its vector's length.
    std::string_view rest = directions_text;
    for (int axis = 0; axis < 3; ++axis) {
      rest = Trim(rest);
      const std::string bad = path + ": space directions '" + directions_text + "' invalid: ";
      if (rest.substr(0, 4) == "none") {
        return InvalidArgument(bad + "axis " + std::to_string(axis) +
                               " is 'none' but all 3 axes of a volume are spatial");
      }
      if (rest.empty() || rest.front() != '(') {
        return InvalidArgument(bad + "expected 3 vectors like (1,0,0)");
      }
      const size_t close = rest.find(')');
      if (close == std::string_view::npos) return InvalidArgument(bad + "unbalanced '('");
      std::string_view inner = rest.substr(1, close - 1);
      rest.remove_prefix(close + 1);
      double sum = 0.0;
      int components = 0;
      while (true) {
        const size_t comma = inner.find(',');
        double v = 0.0;
        if (!ParseDouble(inner.substr(0, comma), &v)) {
          return InvalidArgument(bad + "component '" + std::string(Trim(inner.substr(0, comma))) +
                                 "' is not a number");
        }
        sum += v * v;
        ++components;
        if (comma == std::string_view::npos) break;
        inner.remove_prefix(comma + 1);
      }
      if (components < 1 || components > 3) {
        return InvalidArgument(bad + "vectors must have 1 to 3 components");
      }
      spacing[axis] = std::sqrt(sum);
    }
    if (!Trim(rest).empty()) {
      return InvalidArgument(path + ": space directions '" + directions_text +
                             "' invalid: expected exactly 3 vectors");
    }
  }
  VOPT_RETURN_IF_ERROR(CheckSpacing(path, spacing));

  const bool ascii = encoding == "ascii" || encoding == "text" || encoding == "txt";
  const bool gzip = encoding == "gzip" || encoding == "gz";
  if (!ascii && !gzip && encoding != "raw") {
    return Unimplemented(path + ": encoding '" + encoding +
                         "' unsupported: expected raw, gzip or ascii");
  }
  if (!ascii && DataTypeSize(fmt.type) > 1) {
    if (endian.empty()) {
      return InvalidArgument(path + ": required field 'endian' missing (type " + type_name +
                             " has more than one byte)");
    }
    fmt.big_endian = endian == "big";
  }

  Volume volume = EmptyVolume(dims, spacing);
  const uint64_t data_bytes = uint64_t{voxels} * fmt.size();
  if (ascii) {
    VOPT_RETURN_IF_ERROR(
        ReadAsciiElements(in, path, voxels, BytesLeft(in, file_size), &volume.data));
  } else if (gzip) {
    if (byte_skip != 0) {
      return Unimplemented(path + ": byte skip with gzip encoding unsupported");
    }
    VOPT_RETURN_IF_ERROR(ReadGzipElements(in, path, fmt, voxels, &volume.data));
  } else {
    if (byte_skip == -1) {
      if (file_size < data_bytes) {
        return DataLoss(path + ": data truncated: header declares " +
                        DimsString(dims[0], dims[1], dims[2]) + " " + type_name + " = " +
                        HumanBytes(data_bytes) + " but the file has only " +
                        HumanBytes(file_size));
      }
      in.seekg(static_cast<std::streamoff>(file_size - data_bytes));
    } else if (byte_skip > 0) {
      in.seekg(byte_skip, std::ios::cur);
    }
    const uint64_t left = BytesLeft(in, file_size);
    if (left < data_bytes) {
      return DataLoss(path + ": data truncated: header declares " +
                      DimsString(dims[0], dims[1], dims[2]) + " " + type_name + " = " +
                      HumanBytes(data_bytes) + " but only " + HumanBytes(left) +
                      " follow the header");
    }
    VOPT_RETURN_IF_ERROR(ReadRawElements(in, path, fmt, voxels, &volume.data));
  }
  return volume;
}

// ----------------------------------------------------------------- VTK ----

StatusOr<ElementFormat> ParseVtkType(const std::string& path, const std::string& name) {
  const std::string n = Lower(name);
  ElementFormat fmt;
  if (n == "unsigned_char") {
    fmt.type = DataType::kU8;
  } else if (n == "char" || n == "signed_char") {
    fmt.type = DataType::kU8;
    fmt.signed_char = true;
  } else if (n == "unsigned_short") {
    fmt.type = DataType::kU16;
  } else if (n == "short") {
    fmt.type = DataType::kI16;
  } else if (n == "int") {
    fmt.type = DataType::kI32;
  } else if (n == "float") {
    fmt.type = DataType::kF32;
  } else if (n == "double") {
    fmt.type = DataType::kF64;
  } else {
    return InvalidArgument(path + ": scalar type '" + name +
                           "' unsupported: expected unsigned_char, char, unsigned_short, short, "
                           "int, float or double");
  }
  fmt.big_endian = true;  // legacy VTK binary data is big-endian
  return fmt;
}

StatusOr<Volume> ReadVtk(std::ifstream& in, const std::string& path, uint64_t file_size) {
  HeaderReader header(in, path);
  std::string line;
  Status status;
  header.Next(&line, &status);  // "# vtk DataFile Version x.y", already checked
  if (!header.Next(&line, &status)) {
    return status.ok() ? InvalidArgument(path + ": vtk header ends before the title line")
                       : status;
  }
  // Non-blank lines from here on.
  auto next = [&](std::vector<std::string>* words) -> bool {
    while (header.Next(&line, &status)) {
      *words = SplitWords(line);
      if (!words->empty()) return true;
    }
    return false;
  };
  auto where = [&]() { return path + ": line " + std::to_string(header.line_number()); };
  auto ended = [&](const std::string& expected) -> Status {
    if (!status.ok()) return status;
    return InvalidArgument(path + ": vtk header ends early: expected " + expected);
  };
  std::vector<std::string> w;
  if (!next(&w)) return ended("ASCII or BINARY");
  const std::string mode = Upper(w[0]);
  if (w.size() != 1 || (mode != "ASCII" && mode != "BINARY")) {
    return InvalidArgument(where() + " '" + line + "' malformed: expected ASCII or BINARY");
  }
  const bool binary = mode == "BINARY";
  if (!next(&w)) return ended("DATASET STRUCTURED_POINTS");
  if (Upper(w[0]) != "DATASET" || w.size() != 2) {
    return InvalidArgument(where() + " '" + line + "' malformed: expected DATASET <type>");
  }
  if (Upper(w[1]) != "STRUCTURED_POINTS") {
    return InvalidArgument(where() + ": dataset type '" + w[1] +
                           "' unsupported: only STRUCTURED_POINTS is read");
  }
  uint64_t dims[3] = {0, 0, 0};
  bool have_dims = false;
  std::array<double, 3> spacing = {1.0, 1.0, 1.0};
  uint64_t point_count = 0;
  bool have_points = false;
  // Geometry lines, in any order, until POINT_DATA.
  while (!have_points) {
    if (!next(&w)) return ended("POINT_DATA");
    const std::string key = Upper(w[0]);
    if (key == "DIMENSIONS") {
      if (w.size() != 4) {
        return InvalidArgument(where() + " '" + line + "' malformed: expected DIMENSIONS nx ny nz");
      }
      for (int i = 0; i < 3; ++i) {
        if (!ParseU64(w[i + 1], &dims[i])) {
          return InvalidArgument(where() + ": dimension '" + w[i + 1] +
                                 "' is not a non-negative integer");
        }
      }
      have_dims = true;
    } else if (key == "SPACING" || key == "ASPECT_RATIO") {
      if (w.size() != 4) {
        return InvalidArgument(where() + " '" + line + "' malformed: expected " + key +
                               " sx sy sz");
      }
      for (int i = 0; i < 3; ++i) {
        if (!ParseDouble(w[i + 1], &spacing[i])) {
          return InvalidArgument(where() + ": spacing '" + w[i + 1] + "' is not a number");
        }
      }
    } else if (key == "ORIGIN") {
      if (w.size() != 4) {
        return InvalidArgument(where() + " '" + line + "' malformed: expected ORIGIN x y z");
      }
      for (int i = 0; i < 3; ++i) {
        double v = 0.0;
        if (!ParseDouble(w[i + 1], &v)) {
          return InvalidArgument(where() + ": origin '" + w[i + 1] + "' is not a number");
        }
      }
    } else if (key == "POINT_DATA") {
      if (w.size() != 2 || !ParseU64(w[1], &point_count)) {
        return InvalidArgument(where() + " '" + line + "' malformed: expected POINT_DATA n");
      }
      have_points = true;
    } else if (key == "CELL_DATA") {
      return InvalidArgument(where() + ": CELL_DATA unsupported: expected POINT_DATA scalars");
    } else {
      return InvalidArgument(where() + " '" + line + "' unknown: expected DIMENSIONS, SPACING, "
                             "ORIGIN or POINT_DATA");
    }
  }
  if (!have_dims) return InvalidArgument(path + ": required DIMENSIONS missing");
  size_t voxels = 0;
  VOPT_RETURN_IF_ERROR(CheckDims(path, dims[0], dims[1], dims[2], &voxels));
  VOPT_RETURN_IF_ERROR(CheckSpacing(path, spacing));
  if (point_count != voxels) {
    return InvalidArgument(path + ": POINT_DATA " + std::to_string(point_count) +
                           " does not match DIMENSIONS " + DimsString(dims[0], dims[1], dims[2]) +
                           " = " + std::to_string(voxels));
  }
  if (!next(&w)) return ended("SCALARS");
  if (Upper(w[0]) != "SCALARS") {
    return InvalidArgument(where() + " '" + line +
                           "' unsupported: expected SCALARS name type [components]");
  }
  if (w.size() < 3 || w.size() > 4) {
    return InvalidArgument(where() + " '" + line +
                           "' malformed: expected SCALARS name type [components]");
  }
  VOPT_ASSIGN_OR_RETURN(ElementFormat fmt, ParseVtkType(path, w[2]));
  if (w.size() == 4) {
    uint64_t ncomp = 0;
    if (!ParseU64(w[3], &ncomp)) {
      return InvalidArgument(where() + ": scalar components '" + w[3] + "' is not a number");
    }
    if (ncomp != 1) {
      return InvalidArgument(where() + ": scalars with " + w[3] +
                             " components unsupported: the volume must have 1 component");
    }
  }
  // LOOKUP_TABLE is optional here: without it the data starts at once.
  const std::string scalar_type = w[2];
  const std::streampos data_start = in.tellg();
  Status peek_status;
  std::vector<std::string> peek;
  while (header.Next(&line, &peek_status)) {
    peek = SplitWords(line);
    if (!peek.empty() || binary) break;
  }
  if (!peek.empty() && Upper(peek[0]) == "LOOKUP_TABLE") {
    if (peek.size() != 2) {
      return InvalidArgument(where() + " '" + line + "' malformed: expected LOOKUP_TABLE name");
    }
  } else {
    in.clear();
    in.seekg(data_start);
  }

  Volume volume = EmptyVolume(dims, spacing);
  const uint64_t left = BytesLeft(in, file_size);
  if (binary) {
    const uint64_t data_bytes = uint64_t{voxels} * fmt.size();
    if (left < data_bytes) {
      return DataLoss(path + ": data truncated: header declares " +
                      DimsString(dims[0], dims[1], dims[2]) + " " + scalar_type + " = " +
                      HumanBytes(data_bytes) + " but only " + HumanBytes(left) +
                      " follow the header");
    }
    VOPT_RETURN_IF_ERROR(ReadRawElements(in, path, fmt, voxels, &volume.data));
  } else {
    VOPT_RETURN_IF_ERROR(ReadAsciiElements(in, path, voxels, left, &volume.data));
  }
  return volume;
}

Status OpenForReading(const std::string& path, std::ifstream* in, uint64_t* file_size) {
  std::error_code ec;
  const std::filesystem::file_status st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) {
    return NotFound(path + ": no such file");
  }
  if (std::filesystem::is_directory(st)) {
    return InvalidArgument(path + ": is a directory, not a volume file");
  }
  in->open(path, std::ios::binary);
  if (!in->is_open()) {
    return NotFound(path + ": cannot open for reading: " + std::strerror(errno));
  }
  in->seekg(0, std::ios::end);
  const std::streamoff size = in->tellg();
  in->seekg(0, std::ios::beg);
  if (size < 0) return InvalidArgument(path + ": cannot determine the file size");
  *file_size = static_cast<uint64_t>(size);
  return Status::Ok();
}

}  // namespace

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
  return InvalidArgument("data type '" + name +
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
  switch (t) {
    case DataType::kU8: return 1;
    case DataType::kU16: return 2;
    case DataType::kI16: return 2;
    case DataType::kI32: return 4;
    case DataType::kF32: return 4;
    case DataType::kF64: return 8;
  }
  return 1;
}

namespace {
template <typename T>
void ConvertTyped(const uint8_t* src, size_t count, float* dst) {
  for (size_t i = 0; i < count; ++i) {
    uint8_t bytes[sizeof(T)];
    std::memcpy(bytes, src + i * sizeof(T), sizeof(T));
    if constexpr (std::endian::native == std::endian::big) {
      std::reverse(bytes, bytes + sizeof(T));
    }
    T v;
    std::memcpy(&v, bytes, sizeof(T));
    dst[i] = static_cast<float>(v);
  }
}
}  // namespace

void ConvertToFloat(const void* src, DataType t, size_t count, float* dst) {
  const auto* s = static_cast<const uint8_t*>(src);
  switch (t) {
    case DataType::kU8: ConvertTyped<uint8_t>(s, count, dst); break;
    case DataType::kU16: ConvertTyped<uint16_t>(s, count, dst); break;
    case DataType::kI16: ConvertTyped<int16_t>(s, count, dst); break;
    case DataType::kI32: ConvertTyped<int32_t>(s, count, dst); break;
    case DataType::kF32: ConvertTyped<float>(s, count, dst); break;
    case DataType::kF64: ConvertTyped<double>(s, count, dst); break;
  }
}

StatusOr<Volume> ReadVolume(const std::string& path) {
  std::ifstream in;
  uint64_t file_size = 0;
  VOPT_RETURN_IF_ERROR(OpenForReading(path, &in, &file_size));
  char magic[16] = {};
  in.read(magic, sizeof(magic));
  const std::string_view head(magic, static_cast<size_t>(in.gcount()));
  in.clear();
  in.seekg(0);
  if (head.substr(0, 7) == "NRRD000") return ReadNrrd(in, path, file_size);
  if (head.substr(0, 14) == "# vtk DataFile") return ReadVtk(in, path, file_size);
  if (file_size == 0) return InvalidArgument(path + ": file is empty");
  return InvalidArgument(path + ": unrecognised file format (bad magic): expected a NRRD "
                         "('NRRD000x') or legacy VTK ('# vtk DataFile') header; use raw input "
                         "with explicit dims for headerless files");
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
  fmt.type = spec.dtype;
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
  Volume volume;
  volume.nx = spec.nx;
  volume.ny = spec.ny;
  volume.nz = spec.nz;
  volume.sx = spec.sx;
  volume.sy = spec.sy;
  volume.sz = spec.sz;
  VOPT_RETURN_IF_ERROR(ReadRawElements(in, path, fmt, voxels, &volume.data));
  return volume;
}

Status WriteNrrd(const std::string& path, const Volume& volume, bool gzip) {
  if (volume.nx < 2 || volume.ny < 2 || volume.nz < 2) {
    return InvalidArgument(path + ": volume dims " + std::to_string(volume.nx) + "x" +
                           std::to_string(volume.ny) + "x" + std::to_string(volume.nz) +
                           " invalid: every dimension must be >= 2");
  }
  if (volume.data.size() != volume.voxel_count()) {
    return InvalidArgument(path + ": volume has " + std::to_string(volume.data.size()) +
                           " samples but its dims need " + std::to_string(volume.voxel_count()));
  }
  VOPT_RETURN_IF_ERROR(CheckSpacing(path, {volume.sx, volume.sy, volume.sz}));
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out.is_open()) {
    return NotFound(path + ": cannot open for writing: " + std::strerror(errno));
  }
  std::ostringstream header;
  header << "NRRD0004\n"
         << "# written by vopt\n"
         << "type: float\n"
         << "dimension: 3\n"
         << "sizes: " << volume.nx << " " << volume.ny << " " << volume.nz << "\n"
         << "spacings: " << FormatDouble(volume.sx) << " " << FormatDouble(volume.sy) << " "
         << FormatDouble(volume.sz) << "\n"
         << "endian: little\n"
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
