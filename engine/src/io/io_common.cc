// What the volume readers share: see io_detail.h.
//
// Every header value is checked before anything is allocated from it.
// Compressed data is inflated in chunks, so a small corrupt file cannot make a
// reader allocate what it merely claims to contain.
#include <bzlib.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <sstream>
#include <system_error>

#include "io/io_detail.h"

namespace vopt::engine::io_detail {

// ------------------------------------------------------------- text ----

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

namespace {
template <class T>
bool ParseNumber(std::string_view s, T* out) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && ptr == s.data() + s.size();
}
}  // namespace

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

std::string HumanBytes(uint64_t n) { return std::to_string(n) + " bytes"; }

std::string Printable(std::string_view s, size_t max_chars) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (out.size() >= max_chars) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c >= 0x7f) {
      static const char* kHex = "0123456789abcdef";
      out += "\\x";
      out.push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 15]);
    } else {
      out.push_back(static_cast<char>(c));
    }
  }
  return out;
}

std::string QuotedList(const std::vector<std::string>& names) {
  if (names.empty()) return "none";
  std::string out;
  for (const std::string& n : names) {
    if (!out.empty()) out += ", ";
    out.push_back('\'');
    out.append(Printable(n, 40));
    out.push_back('\'');
  }
  return out;
}

// ----------------------------------------------------------- checks ----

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

Status CheckOrigin(const std::string& path, const std::array<double, 3>& o) {
  for (double v : o) {
    if (!std::isfinite(v)) {
      return InvalidArgument(path + ": origin " + FormatDouble(o[0]) + "," + FormatDouble(o[1]) +
                             "," + FormatDouble(o[2]) +
                             " invalid: every component must be finite");
    }
  }
  return Status::Ok();
}

Volume EmptyVolume(const uint64_t (&dims)[3], const std::array<double, 3>& spacing,
                   const std::array<double, 3>& origin) {
  Volume volume;
  volume.nx = static_cast<int>(dims[0]);
  volume.ny = static_cast<int>(dims[1]);
  volume.nz = static_cast<int>(dims[2]);
  volume.sx = static_cast<float>(spacing[0]);
  volume.sy = static_cast<float>(spacing[1]);
  volume.sz = static_cast<float>(spacing[2]);
  volume.ox = origin[0];
  volume.oy = origin[1];
  volume.oz = origin[2];
  return volume;
}

// --------------------------------------------------------- elements ----

size_t ElementFormat::size() const {
  switch (type) {
    case Elem::kI8:
    case Elem::kU8: return 1;
    case Elem::kI16:
    case Elem::kU16: return 2;
    case Elem::kI32:
    case Elem::kU32:
    case Elem::kF32: return 4;
    case Elem::kF64: return 8;
  }
  return 1;
}

const char* ElementFormat::name() const {
  switch (type) {
    case Elem::kI8: return "i8";
    case Elem::kU8: return "u8";
    case Elem::kI16: return "i16";
    case Elem::kU16: return "u16";
    case Elem::kI32: return "i32";
    case Elem::kU32: return "u32";
    case Elem::kF32: return "f32";
    case Elem::kF64: return "f64";
  }
  return "unknown";
}

Elem ElemOf(DataType t) {
  switch (t) {
    case DataType::kU8: return Elem::kU8;
    case DataType::kU16: return Elem::kU16;
    case DataType::kI16: return Elem::kI16;
    case DataType::kI32: return Elem::kI32;
    case DataType::kF32: return Elem::kF32;
    case DataType::kF64: return Elem::kF64;
  }
  return Elem::kF32;
}

void SwapBytes(uint8_t* data, size_t elem_size, size_t count) {
  if (elem_size <= 1) return;
  for (size_t i = 0; i < count; ++i) std::reverse(data + i * elem_size, data + (i + 1) * elem_size);
}

namespace {
template <typename T>
void ConvertTyped(const uint8_t* src, size_t count, float* dst) {
  for (size_t i = 0; i < count; ++i) {
    T v;
    std::memcpy(&v, src + i * sizeof(T), sizeof(T));
    dst[i] = static_cast<float>(v);
  }
}
}  // namespace

void ConvertElements(uint8_t* src, const ElementFormat& fmt, size_t count, float* dst) {
  // Stored order to the host's.
  const bool stored_big = fmt.big_endian;
  if (stored_big != (std::endian::native == std::endian::big)) SwapBytes(src, fmt.size(), count);
  switch (fmt.type) {
    case Elem::kI8: ConvertTyped<int8_t>(src, count, dst); break;
    case Elem::kU8: ConvertTyped<uint8_t>(src, count, dst); break;
    case Elem::kI16: ConvertTyped<int16_t>(src, count, dst); break;
    case Elem::kU16: ConvertTyped<uint16_t>(src, count, dst); break;
    case Elem::kI32: ConvertTyped<int32_t>(src, count, dst); break;
    case Elem::kU32: ConvertTyped<uint32_t>(src, count, dst); break;
    case Elem::kF32: ConvertTyped<float>(src, count, dst); break;
    case Elem::kF64: ConvertTyped<double>(src, count, dst); break;
  }
}

ElementSink::ElementSink(const ElementFormat& fmt, size_t count, std::vector<float>* out)
    : fmt_(fmt), expected_(uint64_t{count} * fmt.size()), out_(out) {
  out_->clear();
  out_->reserve(std::min<size_t>(count, kChunkBytes));
}

void ElementSink::Add(const uint8_t* data, size_t n) {
  n = static_cast<size_t>(std::min<uint64_t>(n, remaining()));
  received_ += n;
  const size_t esize = fmt_.size();
  uint8_t tmp[8];
  float f = 0.0f;
  // Complete a partial element first.
  while (partial_fill_ > 0 && n > 0) {
    partial_[partial_fill_++] = *data++;
    --n;
    if (partial_fill_ == esize) {
      std::memcpy(tmp, partial_.data(), esize);
      ConvertElements(tmp, fmt_, 1, &f);
      out_->push_back(f);
      partial_fill_ = 0;
    }
  }
  const size_t whole = n / esize;
  if (whole > 0) {
    std::vector<uint8_t> copy(data, data + whole * esize);  // converted in place
    const size_t at = out_->size();
    out_->resize(at + whole);
    ConvertElements(copy.data(), fmt_, whole, out_->data() + at);
  }
  for (size_t i = whole * esize; i < n; ++i) partial_[partial_fill_++] = data[i];
}

// --------------------------------------------------------- sources ----

Status ReadRaw(std::istream& in, const std::string& where, ElementSink* sink) {
  const uint64_t total = sink->remaining();
  std::vector<uint8_t> buf(kChunkBytes);
  while (!sink->full()) {
    const size_t n = static_cast<size_t>(std::min<uint64_t>(buf.size(), sink->remaining()));
    in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(n));
    const auto got = static_cast<size_t>(in.gcount());
    if (got != n) {
      return DataLoss(where + ": data truncated: expected " + HumanBytes(total) + " of " +
                      sink->format().name() + " data but the file ends after " +
                      HumanBytes(total - sink->remaining() + got));
    }
    sink->Add(buf.data(), n);
  }
  return Status::Ok();
}

const char* CodecName(Codec c, bool gzip_word) {
  if (c == Codec::kBzip2) return "bzip2";
  return gzip_word ? "gzip" : "zlib";
}

namespace {

// One decompression step over zlib or libbz2.
class Decoder {
 public:
  enum Result { kProgress, kEnd, kError };
  virtual ~Decoder() = default;
  virtual bool Init() = 0;
  // Consumes from *in / *in_n, produces into out (*out_n: room in, bytes out).
  virtual Result Step(const uint8_t** in, size_t* in_n, uint8_t* out, size_t* out_n,
                      std::string* error) = 0;
};

class ZlibDecoder : public Decoder {
 public:
  ~ZlibDecoder() override {
    if (ok_) inflateEnd(&zs_);
  }
  bool Init() override {
    ok_ = inflateInit2(&zs_, 32 + MAX_WBITS) == Z_OK;  // gzip or zlib header
    return ok_;
  }
  Result Step(const uint8_t** in, size_t* in_n, uint8_t* out, size_t* out_n,
              std::string* error) override {
    zs_.next_in = const_cast<Bytef*>(*in);
    zs_.avail_in = static_cast<uInt>(*in_n);
    zs_.next_out = out;
    zs_.avail_out = static_cast<uInt>(*out_n);
    const int rc = inflate(&zs_, Z_NO_FLUSH);
    *out_n -= zs_.avail_out;
    *in += *in_n - zs_.avail_in;
    *in_n = zs_.avail_in;
    if (rc == Z_STREAM_END) return kEnd;
    if (rc == Z_OK || rc == Z_BUF_ERROR) return kProgress;
    *error = zs_.msg != nullptr ? zs_.msg : "inflate failed";
    return kError;
  }

 private:
  z_stream zs_{};
  bool ok_ = false;
};

class Bzip2Decoder : public Decoder {
 public:
  ~Bzip2Decoder() override {
    if (ok_) BZ2_bzDecompressEnd(&bs_);
  }
  bool Init() override {
    ok_ = BZ2_bzDecompressInit(&bs_, 0, 0) == BZ_OK;
    return ok_;
  }
  Result Step(const uint8_t** in, size_t* in_n, uint8_t* out, size_t* out_n,
              std::string* error) override {
    bs_.next_in = reinterpret_cast<char*>(const_cast<uint8_t*>(*in));
    bs_.avail_in = static_cast<unsigned>(*in_n);
    bs_.next_out = reinterpret_cast<char*>(out);
    bs_.avail_out = static_cast<unsigned>(*out_n);
    const int rc = BZ2_bzDecompress(&bs_);
    *out_n -= bs_.avail_out;
    *in += *in_n - bs_.avail_in;
    *in_n = bs_.avail_in;
    if (rc == BZ_STREAM_END) return kEnd;
    if (rc == BZ_OK) return kProgress;
    *error = rc == BZ_DATA_ERROR_MAGIC ? "not a bzip2 stream (bad magic)"
             : rc == BZ_DATA_ERROR     ? "data integrity error (crc mismatch or bad block)"
             : rc == BZ_MEM_ERROR      ? "out of memory"
                                       : "decompress failed (code " + std::to_string(rc) + ")";
    return kError;
  }

 private:
  bz_stream bs_{};
  bool ok_ = false;
};

}  // namespace

Status ReadCompressed(std::istream& in, const std::string& where, Codec codec,
                      const std::string& word, uint64_t skip, uint64_t length,
                      ElementSink* sink) {
  std::unique_ptr<Decoder> dec;
  if (codec == Codec::kBzip2) {
    dec = std::make_unique<Bzip2Decoder>();
  } else {
    dec = std::make_unique<ZlibDecoder>();
  }
  if (!dec->Init()) return Internal(where + ": cannot initialise " + word + " decompression");
  const uint64_t expected = std::min(length, sink->remaining());
  uint64_t delivered = 0;
  std::vector<uint8_t> inbuf(kChunkBytes);
  std::vector<uint8_t> outbuf(kChunkBytes);
  const uint8_t* next_in = inbuf.data();
  size_t avail_in = 0;
  bool input_eof = false;
  auto refill = [&] {
    if (avail_in != 0 || input_eof) return;
    in.read(reinterpret_cast<char*>(inbuf.data()), static_cast<std::streamsize>(inbuf.size()));
    next_in = inbuf.data();
    avail_in = static_cast<size_t>(in.gcount());
    if (avail_in == 0) input_eof = true;
  };
  uint64_t to_skip = skip;
  uint64_t produced = 0;
  bool ended = false;
  std::string error;
  while (delivered < expected) {
    refill();
    if (avail_in == 0 && input_eof) {
      return DataLoss(where + ": " + word + " data truncated: expected " +
                      HumanBytes(expected + skip) + " of " + sink->format().name() +
                      " data but the compressed stream is cut off after " + HumanBytes(produced));
    }
    size_t out_n = static_cast<size_t>(
        std::min<uint64_t>(outbuf.size(), to_skip + expected - delivered));
    const Decoder::Result r = dec->Step(&next_in, &avail_in, outbuf.data(), &out_n, &error);
    produced += out_n;
    const size_t skipped = static_cast<size_t>(std::min<uint64_t>(to_skip, out_n));
    to_skip -= skipped;
    sink->Add(outbuf.data() + skipped, out_n - skipped);
    delivered += out_n - skipped;
    if (r == Decoder::kError) return DataLoss(where + ": " + word + " stream corrupt: " + error);
    if (r == Decoder::kEnd) {
      ended = true;
      if (delivered < expected) {
        return DataLoss(where + ": " + word + " data truncated: expected " +
                        HumanBytes(expected + skip) + " of " + sink->format().name() +
                        " data but the stream ends after " + HumanBytes(produced));
      }
    }
  }
  // Read on to the stream's end so that its checksum is checked (gzip's
  // CRC-32, zlib's Adler-32, bzip2's CRCs): a flipped bit in the data must not
  // load silently. More than a chunk past the declared size is ignored.
  uint64_t beyond = 0;
  while (!ended && beyond <= kChunkBytes) {
    refill();
    if (avail_in == 0 && input_eof) {
      return DataLoss(where + ": " + word +
                      " data truncated: the compressed stream is cut off before its checksum "
                      "trailer (all " + HumanBytes(expected) + " of data were read)");
    }
    size_t out_n = outbuf.size();
    const Decoder::Result r = dec->Step(&next_in, &avail_in, outbuf.data(), &out_n, &error);
    beyond += out_n;
    if (r == Decoder::kError) return DataLoss(where + ": " + word + " stream corrupt: " + error);
    ended = r == Decoder::kEnd;
  }
  return Status::Ok();
}

namespace {

// The next whitespace-separated token (at most 256 characters kept); false
// at end of input.
bool NextToken(std::streambuf* sb, std::string* token) {
  using Traits = std::char_traits<char>;
  int c = sb->sgetc();
  while (c != Traits::eof() && std::isspace(c)) c = sb->snextc();
  if (c == Traits::eof()) return false;
  token->clear();
  while (c != Traits::eof() && !std::isspace(c)) {
    if (token->size() < 256) token->push_back(static_cast<char>(c));
    c = sb->snextc();
  }
  return true;
}

}  // namespace

Status ReadAscii(std::istream& in, const std::string& where, size_t count, uint64_t remaining,
                 std::vector<float>* out) {
  // n values need at least 2n - 1 characters.
  if (remaining < uint64_t{count} * 2 - 1) {
    return InvalidArgument(where + ": too few ascii values: the header declares " +
                           std::to_string(count) + " but only " + HumanBytes(remaining) +
                           " of data follow");
  }
  out->assign(count, 0.0f);
  std::streambuf* sb = in.rdbuf();
  std::string token;
  for (size_t i = 0; i < count; ++i) {
    if (!NextToken(sb, &token)) {
      out->clear();
      return InvalidArgument(where + ": too few ascii values: the header declares " +
                             std::to_string(count) + " but the file holds " + std::to_string(i));
    }
    const char* p = token.data();
    const char* end = p + token.size();
    if (*p == '+') ++p;
    double v = 0.0;
    auto [q, ec] = std::from_chars(p, end, v);
    if (ec == std::errc::result_out_of_range) {
      v = std::strtod(token.c_str(), nullptr);  // +-inf or 0, as strtod would
    } else if (ec != std::errc() || q != end) {
      out->clear();
      return InvalidArgument(where + ": ascii value " + std::to_string(i) + " '" +
                             Printable(token, 32) + "' is not a number");
    }
    (*out)[i] = static_cast<float>(v);
  }
  return Status::Ok();
}

Status SkipAscii(std::istream& in, const std::string& where, uint64_t count) {
  std::string token;
  for (uint64_t i = 0; i < count; ++i) {
    if (!NextToken(in.rdbuf(), &token)) {
      return InvalidArgument(where + ": too few ascii values: expected " + std::to_string(count) +
                             " but the file holds " + std::to_string(i));
    }
  }
  return Status::Ok();
}

Status DecodeBase64(std::string_view text, const std::string& where, std::vector<uint8_t>* out) {
  static const auto kTable = [] {
    std::array<int8_t, 256> t{};
    t.fill(-1);
    const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    for (int i = 0; i < 64; ++i) t[static_cast<unsigned char>(a[i])] = static_cast<int8_t>(i);
    return t;
  }();
  out->clear();
  out->reserve(text.size() / 4 * 3);
  uint32_t quantum[4];
  int fill = 0, pads = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (std::isspace(c)) continue;
    if (c == '=') {
      if (fill < 2) {
        return InvalidArgument(where + ": base64 data malformed: '=' at character " +
                               std::to_string(i) + " inside a quantum");
      }
      ++pads;
      quantum[fill++] = 0;
    } else {
      if (kTable[c] < 0) {
        return InvalidArgument(where + ": base64 data malformed: character '" +
                               Printable(text.substr(i, 1)) + "' at " + std::to_string(i) +
                               " is not base64");
      }
      if (pads > 0) {
        return InvalidArgument(where + ": base64 data malformed: data after '=' padding at " +
                               std::to_string(i));
      }
      quantum[fill++] = static_cast<uint32_t>(kTable[c]);
    }
    if (fill == 4) {
      const uint32_t v = quantum[0] << 18 | quantum[1] << 12 | quantum[2] << 6 | quantum[3];
      out->push_back(static_cast<uint8_t>(v >> 16));
      if (pads < 2) out->push_back(static_cast<uint8_t>(v >> 8));
      if (pads < 1) out->push_back(static_cast<uint8_t>(v));
      fill = 0;
      pads = 0;  // a padded quantum ends one chunk; another may follow
    }
  }
  if (fill != 0) {
    return InvalidArgument(where + ": base64 data malformed: " + std::to_string(fill) +
                           " characters left over (the length must be a multiple of 4)");
  }
  return Status::Ok();
}

MemoryStream::MemoryStream(const void* data, size_t size)
    : std::istream(nullptr), buf_(static_cast<char*>(const_cast<void*>(data)), size) {
  rdbuf(&buf_);
}

std::streambuf::pos_type MemoryStream::Buf::seekoff(off_type off, std::ios_base::seekdir dir,
                                                    std::ios_base::openmode) {
  char* target = dir == std::ios_base::beg   ? eback() + off
                 : dir == std::ios_base::cur ? gptr() + off
                                             : egptr() + off;
  if (target < eback() || target > egptr()) return pos_type(off_type(-1));
  setg(eback(), target, egptr());
  return pos_type(target - eback());
}

std::streambuf::pos_type MemoryStream::Buf::seekpos(pos_type pos, std::ios_base::openmode mode) {
  return seekoff(off_type(pos), std::ios_base::beg, mode);
}

// ----------------------------------------------------------- files ----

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

uint64_t BytesLeft(std::istream& in, uint64_t file_size) {
  const std::streamoff pos = in.tellg();
  if (pos < 0 || static_cast<uint64_t>(pos) > file_size) return 0;
  return file_size - static_cast<uint64_t>(pos);
}

Status ReadWholeFile(const std::string& path, std::string* out) {
  std::ifstream in;
  uint64_t size = 0;
  VOPT_RETURN_IF_ERROR(OpenForReading(path, &in, &size));
  out->resize(static_cast<size_t>(size));
  in.read(out->data(), static_cast<std::streamsize>(size));
  if (static_cast<uint64_t>(in.gcount()) != size) {
    return DataLoss(path + ": read failed after " + HumanBytes(static_cast<uint64_t>(in.gcount())));
  }
  return Status::Ok();
}

std::string SiblingPath(const std::string& header_path, const std::string& name) {
  const std::filesystem::path p(name);
  if (p.is_absolute()) return name;
  return (std::filesystem::path(header_path).parent_path() / p).string();
}

bool HeaderReader::Next(std::string* line, Status* status) {
  line->clear();
  int c = in_.get();
  if (c == std::char_traits<char>::eof()) {
    in_.clear();  // keep tellg() working
    return false;
  }
  while (c != std::char_traits<char>::eof() && c != '\n') {
    if (++consumed_ > kMaxHeaderBytes) {
      *status = InvalidArgument(path_ + ": header longer than " + HumanBytes(kMaxHeaderBytes) +
                                " (is this a text header at all?)");
      return false;
    }
    line->push_back(static_cast<char>(c));
    c = in_.get();
  }
  if (c == std::char_traits<char>::eof()) in_.clear();
  if (!line->empty() && line->back() == '\r') line->pop_back();
  ++line_number_;
  return true;
}

Status UnknownArray(const std::string& path, const std::string& name,
                    const std::vector<std::string>& arrays) {
  return NotFound(path + ": array '" + Printable(name, 40) + "' not found: the file has " +
                  QuotedList(arrays));
}

Status NotScalarArray(const std::string& path, const std::string& name, uint64_t components) {
  return InvalidArgument(path + ": array '" + Printable(name, 40) + "' has " +
                         std::to_string(components) +
                         " components: only scalar arrays (1 component) are read");
}

}  // namespace vopt::engine::io_detail
