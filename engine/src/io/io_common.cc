// What the volume readers share for their headers: text helpers, checks of
// header values (made before anything is allocated from them), files, header
// lines and the array refusals; see io_detail.h. data_io.cc has the data side.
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
  // The product in 128 bits, so that what is too large is named, not wrapped.
  unsigned __int128 a = 0, b = 0;
  const bool past128 = __builtin_mul_overflow(static_cast<unsigned __int128>(nx), ny, &a) ||
                       __builtin_mul_overflow(a, nz, &b);
  if (past128 || b > std::numeric_limits<size_t>::max()) {
    std::string count;
    for (unsigned __int128 x = b; x != 0; x /= 10) count.insert(count.begin(), char('0' + x % 10));
    return InvalidArgument(path + ": volume dims " + dims + " invalid: the voxel count " +
                           (past128 ? "(more than 2^128)" : count) +
                           " overflows 64 bits (the limit is 2^34 voxels)");
  }
  if (b > kMaxVoxels) {
    return InvalidArgument(path + ": volume dims " + dims + " invalid: " +
                           std::to_string(static_cast<uint64_t>(b)) +
                           " voxels is absurd (the limit is 2^34)");
  }
  const uint64_t int_max = static_cast<uint64_t>(std::numeric_limits<int>::max());
  if (nx > int_max || ny > int_max || nz > int_max) {
    return InvalidArgument(path + ": volume dims " + dims +
                           " invalid: every dimension must fit a 32-bit int");
  }
  *voxels = static_cast<size_t>(b);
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
