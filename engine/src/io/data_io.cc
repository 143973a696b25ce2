// What the volume readers share for their data: element formats and their
// conversion to float, and the sources that feed them (raw reads, gzip/zlib/
// bzip2 streams, ascii text, base64); see io_detail.h.
//
// Compressed data is inflated in chunks, so a small corrupt file cannot make a
// reader allocate what it merely claims to contain.
#include <bzlib.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <limits>
#include <system_error>
#include <type_traits>

#include "io/io_detail.h"

namespace vopt::engine::io_detail {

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
// Returns the index of the first finite value beyond float's range, or count.
template <typename T>
size_t ConvertTyped(const uint8_t* src, size_t count, float* dst) {
  size_t first = count;
  for (size_t i = 0; i < count; ++i) {
    T v;
    std::memcpy(&v, src + i * sizeof(T), sizeof(T));
    if constexpr (std::is_same_v<T, double>) {
      // Out of float's range the cast is undefined: +-inf, and the index kept.
      constexpr double kMax = std::numeric_limits<float>::max();
      if (v > kMax || v < -kMax) {
        dst[i] = v > 0 ? std::numeric_limits<float>::infinity()
                       : -std::numeric_limits<float>::infinity();
        if (std::isfinite(v) && first == count) first = i;
        continue;
      }
    }
    dst[i] = static_cast<float>(v);
  }
  return first;
}
}  // namespace

size_t ConvertElements(uint8_t* src, const ElementFormat& fmt, size_t count, float* dst) {
  // Stored order to the host's.
  const bool stored_big = fmt.big_endian;
  if (stored_big != (std::endian::native == std::endian::big)) SwapBytes(src, fmt.size(), count);
  switch (fmt.type) {
    case Elem::kI8: return ConvertTyped<int8_t>(src, count, dst);
    case Elem::kU8: return ConvertTyped<uint8_t>(src, count, dst);
    case Elem::kI16: return ConvertTyped<int16_t>(src, count, dst);
    case Elem::kU16: return ConvertTyped<uint16_t>(src, count, dst);
    case Elem::kI32: return ConvertTyped<int32_t>(src, count, dst);
    case Elem::kU32: return ConvertTyped<uint32_t>(src, count, dst);
    case Elem::kF32: return ConvertTyped<float>(src, count, dst);
    case Elem::kF64: return ConvertTyped<double>(src, count, dst);
  }
  return count;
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
      if (ConvertElements(tmp, fmt_, 1, &f) == 0) NoteOutOfRange(out_->size(), tmp);
      out_->push_back(f);
      partial_fill_ = 0;
    }
  }
  const size_t whole = n / esize;
  if (whole > 0) {
    std::vector<uint8_t> copy(data, data + whole * esize);  // converted in place
    const size_t at = out_->size();
    out_->resize(at + whole);
    const size_t bad = ConvertElements(copy.data(), fmt_, whole, out_->data() + at);
    if (bad < whole) NoteOutOfRange(at + bad, copy.data() + bad * esize);
  }
  for (size_t i = whole * esize; i < n; ++i) partial_[partial_fill_++] = data[i];
}

void ElementSink::NoteOutOfRange(uint64_t index, const uint8_t* host_order) {
  if (out_of_range_) return;
  out_of_range_ = true;
  out_of_range_index_ = index;
  std::memcpy(&out_of_range_value_, host_order, sizeof(double));
}

Status ElementSink::RangeStatus(const std::string& where) const {
  if (!out_of_range_) return Status::Ok();
  char value[64], limit[64];
  std::snprintf(value, sizeof value, "%.17g", out_of_range_value_);
  std::snprintf(limit, sizeof limit, "%.9g", static_cast<double>(std::numeric_limits<float>::max()));
  return InvalidArgument(where + ": " + fmt_.name() + " value " + value + " at element " +
                         std::to_string(out_of_range_index_) +
                         " exceeds float's range (magnitude at most " + limit + ")");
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
  return sink->RangeStatus(where);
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
  // load silently. Data past the declared size is refused, counted up to
  // kMaxBeyond (inflated a chunk at a time, nothing kept).
  constexpr uint64_t kMaxBeyond = uint64_t{64} * kChunkBytes;
  uint64_t beyond = 0;
  while (!ended && beyond <= kMaxBeyond) {
    refill();
    if (avail_in == 0 && input_eof) {
      if (beyond > 0) break;  // refused below as too long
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
  if (beyond > 0) {
    const uint64_t found = produced + beyond;
    return InvalidArgument(where + ": " + word + " data longer than declared: expected " +
                           HumanBytes(expected + skip) + " of " + sink->format().name() +
                           " data but the stream holds " + (ended ? "" : "more than ") +
                           HumanBytes(found));
  }
  // Nothing may follow the stream (a second gzip member is not read).
  uint64_t trailing = avail_in;
  if (!input_eof) {
    in.clear();
    const std::streamoff pos = in.tellg();
    in.seekg(0, std::ios::end);
    const std::streamoff end = in.tellg();
    if (pos >= 0 && end > pos) trailing += static_cast<uint64_t>(end - pos);
  }
  if (trailing > 0) {
    return InvalidArgument(where + ": " + HumanBytes(trailing) + " follow the end of the " + word +
                           " stream (" + HumanBytes(expected + skip) + " of " +
                           sink->format().name() + " data, as declared): only one " + word +
                           " stream is read");
  }
  return sink->RangeStatus(where);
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
      v = std::strtod(token.c_str(), nullptr);  // +-HUGE_VAL or about 0, as strtod would
    } else if (ec != std::errc() || q != end) {
      out->clear();
      return InvalidArgument(where + ": ascii value " + std::to_string(i) + " '" +
                             Printable(token, 32) + "' is not a number");
    }
    constexpr double kMax = std::numeric_limits<float>::max();
    if (v > kMax || v < -kMax) {
      if (std::isfinite(v) || ec == std::errc::result_out_of_range) {
        out->clear();
        char limit[64];
        std::snprintf(limit, sizeof limit, "%.9g", kMax);
        return InvalidArgument(where + ": ascii value " + std::to_string(i) + " '" +
                               Printable(token, 32) +
                               "' exceeds float's range (magnitude at most " + limit + ")");
      }
      (*out)[i] = v > 0 ? std::numeric_limits<float>::infinity()
                        : -std::numeric_limits<float>::infinity();  // "inf" as written
      continue;
    }
    (*out)[i] = static_cast<float>(v);
  }
  return Status::Ok();
}

Status ExpectAsciiEnd(std::istream& in, const std::string& where, size_t count) {
  std::string token;
  if (!NextToken(in.rdbuf(), &token)) return Status::Ok();
  return InvalidArgument(where + ": more ascii values than declared: the header declares " +
                         std::to_string(count) + " but '" + Printable(token, 32) +
                         "' follows the last of them");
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

}  // namespace vopt::engine::io_detail
