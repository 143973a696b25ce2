// What the volume readers share (not on the public include path): text
// helpers, header checks, element formats and their conversion to float, raw,
// compressed (gzip/zlib/bzip2), ascii and base64 data, and the readers' entry
// points, which volume_io.cc dispatches to by magic bytes.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <istream>
#include <streambuf>
#include <string>
#include <string_view>
#include <vector>

#include "vopt/engine/io.h"
#include "vopt/engine/number_text.h"

namespace vopt::engine::io_detail {

// More voxels than this is refused as absurd (64 GiB of floats).
inline constexpr uint64_t kMaxVoxels = uint64_t{1} << 34;
// A header longer than this is not a header.
inline constexpr size_t kMaxHeaderBytes = size_t{1} << 20;
// Read and inflate in chunks of this many bytes (a multiple of 8).
inline constexpr size_t kChunkBytes = size_t{1} << 20;

// ------------------------------------------------------------- text ----

std::string Lower(std::string_view s);
std::string Upper(std::string_view s);
std::string_view Trim(std::string_view s);
std::vector<std::string> SplitWords(std::string_view s);
// Collapses runs of whitespace and underscores to one space, lowercase:
// "unsigned_short" and "unsigned  short" both become "unsigned short".
std::string NormaliseTypeName(std::string_view s);
// The whole (trimmed) field as one number; a leading '+' is allowed.
bool ParseU64(std::string_view s, uint64_t* out);
bool ParseI64(std::string_view s, int64_t* out);
bool ParseDouble(std::string_view s, double* out);
std::string FormatDouble(double v);  // 9 significant digits
std::string DimsString(uint64_t nx, uint64_t ny, uint64_t nz);
std::string HumanBytes(uint64_t n);
// Text from a file made safe for a one-line message: engine::Printable
// (vopt/engine/number_text.h).
using engine::Printable;
// "'a', 'b', 'c'" (names escaped with Printable), or "none".
std::string QuotedList(const std::vector<std::string>& names);

// ----------------------------------------------------------- checks ----

// Each dimension >= 2, the product fits size_t, is at most kMaxVoxels, and
// each fits an int. On success *voxels is the product.
Status CheckDims(const std::string& path, uint64_t nx, uint64_t ny, uint64_t nz,
                 size_t* voxels);
Status CheckSpacing(const std::string& path, const std::array<double, 3>& s);
Status CheckOrigin(const std::string& path, const std::array<double, 3>& o);

// A volume of the header's shape, spacing and origin, its data still to read.
Volume EmptyVolume(const uint64_t (&dims)[3], const std::array<double, 3>& spacing,
                   const std::array<double, 3>& origin);

// --------------------------------------------------------- elements ----

// Every element type a reader can meet (DataType covers only some).
enum class Elem { kI8, kU8, kI16, kU16, kI32, kU32, kF32, kF64 };

struct ElementFormat {
  Elem type = Elem::kF32;
  bool big_endian = false;

  size_t size() const;
  const char* name() const;  // "i8", "u8", ..., "f64"
};

Elem ElemOf(DataType t);

// Converts count elements stored as fmt (byte order included) to float. May
// byte-swap src in place. An f64 beyond float's range becomes +-inf; the
// index of the first such finite value is returned (count if none).
size_t ConvertElements(uint8_t* src, const ElementFormat& fmt, size_t count, float* dst);
void SwapBytes(uint8_t* data, size_t elem_size, size_t count);

// Collects bytes of a known number of elements from any source (raw reads,
// inflated chunks, decoded base64) and converts whole elements as they
// complete. Bytes beyond the expected count are refused by Add's caller
// through remaining().
class ElementSink {
 public:
  ElementSink(const ElementFormat& fmt, size_t count, std::vector<float>* out);
  // Adds n bytes (at most remaining()).
  void Add(const uint8_t* data, size_t n);
  uint64_t remaining() const { return expected_ - received_; }
  uint64_t received() const { return received_; }
  bool full() const { return received_ == expected_; }
  const ElementFormat& format() const { return fmt_; }
  // INVALID_ARGUMENT naming the first finite f64 beyond float's range that
  // was added (its value and element index), else OK.
  Status RangeStatus(const std::string& where) const;

 private:
  void NoteOutOfRange(uint64_t index, const uint8_t* host_order);

  ElementFormat fmt_;
  uint64_t expected_;
  uint64_t received_ = 0;
  std::vector<float>* out_;
  std::array<uint8_t, 8> partial_{};
  size_t partial_fill_ = 0;
  bool out_of_range_ = false;
  uint64_t out_of_range_index_ = 0;
  double out_of_range_value_ = 0.0;
};

// --------------------------------------------------------- sources ----

// Raw data: reads sink->remaining() bytes from in (refusing a short file and
// f64 values beyond float's range, naming where).
Status ReadRaw(std::istream& in, const std::string& where, ElementSink* sink);

enum class Codec { kZlib /* gzip or zlib, detected */, kBzip2 };
const char* CodecName(Codec c, bool gzip_word);

// Decompresses from in: discards the first skip bytes of the decompressed
// data, then gives the sink the next length bytes (at most what it lacks).
// The stream's checksum is checked; a stream holding more than skip + length
// bytes, or input left after the stream's end, is refused (INVALID_ARGUMENT,
// naming both sizes). A codec word ("gzip", "zlib", "bzip2") starts the
// messages.
Status ReadCompressed(std::istream& in, const std::string& where, Codec codec,
                      const std::string& codec_word, uint64_t skip, uint64_t length,
                      ElementSink* sink);

// Whitespace-separated numbers into out (count values). remaining bounds the
// bytes available, so that count is checked before anything is allocated;
// the stream is left just past the last value.
Status ReadAscii(std::istream& in, const std::string& where, size_t count, uint64_t remaining,
                 std::vector<float>* out);
// Refuses a value after the count read (whitespace may follow).
Status ExpectAsciiEnd(std::istream& in, const std::string& where, size_t count);
// Skips count whitespace-separated tokens.
Status SkipAscii(std::istream& in, const std::string& where, uint64_t count);

// Base64 (whitespace ignored; each padded quantum ends a chunk, so chunks
// encoded one after another, as VTK writes them, decode as one).
Status DecodeBase64(std::string_view text, const std::string& where, std::vector<uint8_t>* out);

// An istream over bytes that outlive it.
class MemoryStream : public std::istream {
 public:
  MemoryStream(const void* data, size_t size);

 private:
  struct Buf : std::streambuf {
    Buf(char* b, size_t n) { setg(b, b, b + n); }
    pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override;
    pos_type seekpos(pos_type pos, std::ios_base::openmode mode) override;
  };
  Buf buf_;
};

// ----------------------------------------------------------- files ----

Status OpenForReading(const std::string& path, std::ifstream* in, uint64_t* file_size);
uint64_t BytesLeft(std::istream& in, uint64_t file_size);
// The whole file.
Status ReadWholeFile(const std::string& path, std::string* out);
// name relative to the directory of header_path (absolute names as they are).
std::string SiblingPath(const std::string& header_path, const std::string& name);

// Lines of a text header, read from a binary stream so that the data offset
// is exact.
class HeaderReader {
 public:
  HeaderReader(std::istream& in, const std::string& path) : in_(in), path_(path) {}
  // False at end of file (or on error, with *status set). Strips "\n", "\r\n".
  bool Next(std::string* line, Status* status);
  int line_number() const { return line_number_; }

 private:
  std::istream& in_;
  const std::string& path_;
  size_t consumed_ = 0;
  int line_number_ = 0;
};

// --------------------------------------------------------- readers ----

StatusOr<Volume> ReadNrrd(std::ifstream& in, const std::string& path, uint64_t file_size,
                          const VolumeReadOptions& options);
StatusOr<Volume> ReadVtkLegacy(std::ifstream& in, const std::string& path, uint64_t file_size,
                               const VolumeReadOptions& options);
StatusOr<Volume> ReadVti(const std::string& path, const VolumeReadOptions& options);
StatusOr<Volume> ReadMetaImage(std::ifstream& in, const std::string& path, uint64_t file_size,
                               const VolumeReadOptions& options);

// The refusals shared by the multi-array readers.
Status UnknownArray(const std::string& path, const std::string& name,
                    const std::vector<std::string>& arrays);
Status NotScalarArray(const std::string& path, const std::string& name, uint64_t components);

}  // namespace vopt::engine::io_detail
