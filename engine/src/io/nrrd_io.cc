// NRRD (NRRD0001..NRRD0005): attached data or a detached header ("data
// file:" as one file, LIST or the printf form), raw, gzip, bzip2 and ascii
// encodings, line skip and byte skip, kinds.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "io/io_detail.h"

namespace vopt::engine::io_detail {
namespace {

// At most this many detached data files.
constexpr uint64_t kMaxDataFiles = 1 << 20;

struct NrrdFields {
  std::string type_name, encoding, endian, sizes_text, spacings_text, directions_text;
  std::string kinds_text, origin_text, data_file_text, space_text, space_dimension_text;
  std::string dimension_text;
  int64_t dimension = -1;
  int64_t byte_skip = 0;
  int64_t line_skip = 0;
  bool detached = false;
  bool list = false;
  std::vector<std::string> list_files;  // after "data file: LIST"
};

StatusOr<ElementFormat> ParseNrrdType(const std::string& path, const std::string& name) {
  ElementFormat fmt;
  StatusOr<DataType> t = ParseDataType(name);
  const std::string n = NormaliseTypeName(name);
  if (t.ok()) {
    fmt.type = ElemOf(*t);
  } else if (n == "signed char" || n == "int8" || n == "int8 t") {
    fmt.type = Elem::kI8;
  } else if (n == "uint" || n == "unsigned int" || n == "uint32" || n == "uint32 t") {
    fmt.type = Elem::kU32;
  } else {
    return InvalidArgument(path + ": type '" + Printable(name) +
                           "' unsupported: expected signed char, uchar, short, ushort, int, "
                           "uint, float or double");
  }
  return fmt;
}

// "(a,b,c)" at the front of *rest, consumed; exactly 3 components (a volume's
// three axes span 3-D space).
Status ParseVector(const std::string& bad, std::string_view* rest, std::vector<double>* v) {
  *rest = Trim(*rest);
  if (rest->empty() || rest->front() != '(') {
    return InvalidArgument(bad + "expected vectors like (1,0,0)");
  }
  const size_t close = rest->find(')');
  if (close == std::string_view::npos) return InvalidArgument(bad + "unbalanced '('");
  const std::string_view vector = rest->substr(0, close + 1);
  std::string_view inner = rest->substr(1, close - 1);
  rest->remove_prefix(close + 1);
  v->clear();
  while (true) {
    const size_t comma = inner.find(',');
    double x = 0.0;
    if (!ParseDouble(inner.substr(0, comma), &x)) {
      return InvalidArgument(bad + "component '" +
                             Printable(Trim(inner.substr(0, comma))) + "' is not a number");
    }
    v->push_back(x);
    if (comma == std::string_view::npos) break;
    inner.remove_prefix(comma + 1);
  }
  if (v->size() != 3) {
    return InvalidArgument(bad + "vector '" + Printable(vector, 40) + "' has " +
                           std::to_string(v->size()) + (v->size() == 1 ? " component" : " components") +
                           ": expected 3 (3-D space)");
  }
  return Status::Ok();
}

// The printf form's pattern with one integer conversion (%d, %i, %u with
// flags and width) and %% escapes; anything else is refused.
StatusOr<std::vector<std::string>> ExpandPattern(const std::string& path, const std::string& text,
                                                 const std::vector<std::string>& w) {
  const std::string bad = path + ": data file '" + Printable(text) + "' invalid: ";
  const std::string& pattern = w[0];
  std::string prefix, suffix, spec;
  int conversions = 0;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      (conversions == 0 ? prefix : suffix).push_back(pattern[i]);
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      (conversions == 0 ? prefix : suffix).push_back('%');
      ++i;
      continue;
    }
    size_t j = i + 1;
    while (j < pattern.size() && std::string_view("0-+ ").find(pattern[j]) != std::string_view::npos) ++j;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j]))) ++j;
    if (j >= pattern.size() || (pattern[j] != 'd' && pattern[j] != 'i' && pattern[j] != 'u') ||
        j - i > 8) {
      return InvalidArgument(bad + "the pattern needs one integer conversion like %03d");
    }
    spec = pattern.substr(i, j - i) + "d";
    ++conversions;
    i = j;
  }
  if (conversions != 1) {
    return InvalidArgument(bad + "expected 'format min max step [subdim]' with one integer "
                           "conversion like %03d, or LIST, or one file name");
  }
  int64_t lo = 0, hi = 0, step = 0;
  if (!ParseI64(w[1], &lo) || !ParseI64(w[2], &hi) || !ParseI64(w[3], &step)) {
    return InvalidArgument(bad + "min, max and step must be integers");
  }
  if (step == 0 || (step > 0 && hi < lo) || (step < 0 && hi > lo)) {
    return InvalidArgument(bad + "step " + w[3] + " never goes from " + w[1] + " to " + w[2]);
  }
  const uint64_t n = static_cast<uint64_t>((hi - lo) / step) + 1;
  if (n > kMaxDataFiles) return InvalidArgument(bad + std::to_string(n) + " files is absurd");
  std::vector<std::string> names;
  for (uint64_t k = 0; k < n; ++k) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), spec.c_str(), static_cast<int>(lo + static_cast<int64_t>(k) * step));
    names.push_back(prefix + buf + suffix);
  }
  return names;
}

// One "field: value" line of the header into *f; where names the line.
Status SetField(const std::string& where, const std::string& field, const std::string& value,
                NrrdFields* f) {
  if (field == "type") {
    f->type_name = value;
  } else if (field == "dimension") {
    if (!ParseI64(value, &f->dimension) || f->dimension < 1) {
      return InvalidArgument(where + ": dimension '" + Printable(value) +
                             "' is not a positive number");
    }
    f->dimension_text = value;
  } else if (field == "sizes") {
    f->sizes_text = value;
  } else if (field == "spacings") {
    f->spacings_text = value;
  } else if (field == "space directions") {
    f->directions_text = value;
  } else if (field == "space origin") {
    f->origin_text = value;
  } else if (field == "space") {
    f->space_text = value;
  } else if (field == "space dimension") {
    f->space_dimension_text = value;
  } else if (field == "kinds") {
    f->kinds_text = value;
  } else if (field == "endian") {
    f->endian = Lower(value);
    if (f->endian != "little" && f->endian != "big") {
      return InvalidArgument(where + ": endian '" + Printable(value) +
                             "' unknown: expected 'little' or 'big'");
    }
  } else if (field == "encoding") {
    f->encoding = Lower(value);
  } else if (field == "data file" || field == "datafile") {
    f->detached = true;
    f->data_file_text = value;
    const std::vector<std::string> w = SplitWords(value);
    f->list = !w.empty() && w[0] == "LIST";
  } else if (field == "byte skip" || field == "byteskip") {
    if (!ParseI64(value, &f->byte_skip) || f->byte_skip < -1) {
      return InvalidArgument(where + ": byte skip '" + Printable(value) +
                             "' invalid: expected -1 or >= 0");
    }
  } else if (field == "line skip" || field == "lineskip") {
    if (!ParseI64(value, &f->line_skip) || f->line_skip < 0) {
      return InvalidArgument(where + ": line skip '" + Printable(value) +
                             "' invalid: expected >= 0");
    }
  } else if (field == "block size" || field == "blocksize") {
    // Only used by type "block", which is refused.
  } else if (field == "content" ||
             field == "min" || field == "max" || field == "old min" || field == "oldmin" ||
             field == "old max" || field == "oldmax" || field == "number" ||
             field == "sample units" || field == "sampleunits" || field == "thicknesses" ||
             field == "axis mins" || field == "axismins" || field == "axis maxs" ||
             field == "axismaxs" || field == "centers" || field == "centerings" ||
             field == "labels" || field == "units" || field == "space units" ||
             field == "measurement frame") {
    // Known fields that do not change how the samples are read.
  } else {
    return InvalidArgument(where + ": unknown field '" + Printable(field) + "'");
  }
  return Status::Ok();
}

// The magic line, then fields to the blank line (attached data) or the end
// of the file (a detached header; after "data file: LIST" the lines left are
// the file names).
Status ParseHeader(std::ifstream& in, const std::string& path, NrrdFields* f) {
  HeaderReader header(in, path);
  std::string line;
  Status status;
  header.Next(&line, &status);
  const std::string magic(Trim(line));
  if (magic.size() != 8 || magic.substr(0, 7) != "NRRD000" || magic[7] < '1' || magic[7] > '5') {
    return InvalidArgument(path + ": magic '" + Printable(magic, 16) +
                           "' unsupported: expected NRRD0001 to NRRD0005");
  }
  bool blank_seen = false;
  while (header.Next(&line, &status)) {
    const std::string_view l = Trim(line);
    if (f->list) {  // file names, one a line, to the end of the header file
      if (!l.empty()) f->list_files.emplace_back(l);
      continue;
    }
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
      return InvalidArgument(where + " '" + Printable(l) + "' malformed: expected 'field: value'");
    }
    const std::string field = Lower(Trim(l.substr(0, colon)));
    const std::string value(Trim(l.substr(std::min(l.size(), colon + 2))));
    VOPT_RETURN_IF_ERROR(SetField(where, field, value, f));
  }
  if (!status.ok()) return status;
  if (!blank_seen && !f->detached) {
    return InvalidArgument(path + ": header never ends: expected a blank line before the data");
  }
  return Status::Ok();
}

// "space" and "space dimension", where given, must name 3-D space (the
// vectors of "space directions" and "space origin" have 3 components).
Status CheckSpace(const std::string& path, const NrrdFields& f) {
  if (!f.space_dimension_text.empty()) {
    int64_t n = 0;
    if (!ParseI64(f.space_dimension_text, &n) || n < 1) {
      return InvalidArgument(path + ": space dimension '" + Printable(f.space_dimension_text) +
                             "' is not a positive number");
    }
    if (n != 3) {
      return InvalidArgument(path + ": space dimension " + std::to_string(n) +
                             " unsupported: only volumes in 3-D space are read");
    }
  }
  if (!f.space_text.empty()) {
    static const char* const k3d[] = {"right-anterior-superior", "ras", "left-anterior-superior",
                                      "las", "left-posterior-superior", "lps", "scanner-xyz",
                                      "3d-right-handed", "3d-left-handed"};
    const std::string space = Lower(f.space_text);
    if (std::find(std::begin(k3d), std::end(k3d), space) == std::end(k3d)) {
      return InvalidArgument(path + ": space '" + Printable(f.space_text) +
                             "' unsupported: expected a 3-D space (right-anterior-superior, "
                             "left-anterior-superior, left-posterior-superior, scanner-xyz, "
                             "3D-right-handed, 3D-left-handed or RAS, LAS, LPS)");
    }
  }
  return Status::Ok();
}

// Refuses axes that are not spatial (see io.h).
Status CheckAxes(const std::string& path, const NrrdFields& f,
                 const std::vector<uint64_t>& sizes) {
  std::vector<std::string> kinds;
  if (!f.kinds_text.empty()) {
    kinds = SplitWords(f.kinds_text);
    if (kinds.size() != sizes.size()) {
      return InvalidArgument(path + ": kinds '" + Printable(f.kinds_text) + "' invalid: expected " +
                             std::to_string(sizes.size()) + " kinds, one per axis");
    }
    for (size_t a = 0; a < kinds.size(); ++a) {
      const std::string k = Lower(kinds[a]);
      if (k == "domain" || k == "space" || k == "???" || k == "none") continue;
      return InvalidArgument(path + ": kinds '" + Printable(f.kinds_text) + "' unsupported: axis " +
                             std::to_string(a) + " (size " + std::to_string(sizes[a]) +
                             ") is '" + Printable(kinds[a]) +
                             "': only 'domain' or 'space' axes are read (a scalar volume)");
    }
  }
  auto known = [&](size_t a) {
    return a < kinds.size() && (Lower(kinds[a]) == "domain" || Lower(kinds[a]) == "space");
  };
  if (sizes.size() != 3) {
    // Name the smallest unlabelled axis: most likely the channel one.
    size_t axis = 0;
    for (size_t a = 1; a < sizes.size(); ++a) {
      if (!known(a) && (known(axis) || sizes[a] < sizes[axis])) axis = a;
    }
    return InvalidArgument(path + ": dimension " + f.dimension_text + " unsupported (sizes '" +
                           Printable(f.sizes_text) + "'): only 3-dimensional scalar volumes are "
                           "read" + (sizes.size() > 3 ? "; axis " + std::to_string(axis) +
                                     " (size " + std::to_string(sizes[axis]) +
                                     ") is not a space axis" : std::string()));
  }
  if (!known(0) && f.spacings_text.empty() && f.directions_text.empty() && sizes[0] >= 2 &&
      sizes[0] <= 4 && sizes[1] >= 16 && sizes[2] >= 16) {
    return InvalidArgument(path + ": kinds missing and sizes '" + Printable(f.sizes_text) +
                           "' ambiguous: axis 0 of " + std::to_string(sizes[0]) +
                           " samples looks like the channels of an RGB or vector image; only "
                           "scalar volumes are read: add 'kinds: domain domain domain' if it "
                           "is one");
  }
  return Status::Ok();
}

// One data file (or the header's own attached data from the current
// position): line skip, byte skip, then count elements.
Status ReadDataFile(std::ifstream& in, uint64_t file_size, const std::string& where,
                    const NrrdFields& f, const ElementFormat& fmt, size_t count,
                    std::vector<float>* out) {
  for (int64_t i = 0; i < f.line_skip; ++i) {
    std::string skipped;
    if (!std::getline(in, skipped)) {
      return DataLoss(where + ": line skip " + std::to_string(f.line_skip) +
                      " invalid: the file has only " + std::to_string(i) + " lines");
    }
  }
  in.clear();
  const uint64_t data_bytes = uint64_t{count} * fmt.size();
  const bool ascii = f.encoding == "ascii" || f.encoding == "text" || f.encoding == "txt";
  const bool gzip = f.encoding == "gzip" || f.encoding == "gz";
  const bool bzip2 = f.encoding == "bzip2" || f.encoding == "bz2";
  if (gzip || bzip2) {
    ElementSink sink(fmt, count, out);
    return ReadCompressed(in, where, gzip ? Codec::kZlib : Codec::kBzip2, gzip ? "gzip" : "bzip2",
                          static_cast<uint64_t>(f.byte_skip), sink.remaining(), &sink);
  }
  if (f.byte_skip == -1) {
    if (file_size < data_bytes) {
      return DataLoss(where + ": data truncated: header declares " + std::to_string(count) +
                      " " + fmt.name() + " = " + HumanBytes(data_bytes) +
                      " at the end of the file (byte skip -1) but the file has only " +
                      HumanBytes(file_size));
    }
    in.seekg(static_cast<std::streamoff>(file_size - data_bytes));
  } else if (f.byte_skip > 0) {
    if (BytesLeft(in, file_size) < static_cast<uint64_t>(f.byte_skip)) {
      return DataLoss(where + ": byte skip " + std::to_string(f.byte_skip) +
                      " invalid: only " + HumanBytes(BytesLeft(in, file_size)) + " follow");
    }
    in.seekg(f.byte_skip, std::ios::cur);
  }
  const uint64_t left = BytesLeft(in, file_size);
  if (ascii) {
    VOPT_RETURN_IF_ERROR(ReadAscii(in, where, count, left, out));
    return ExpectAsciiEnd(in, where, count);
  }
  if (left < data_bytes) {
    return DataLoss(where + ": data truncated: header declares " + std::to_string(count) + " " +
                    fmt.name() + " = " + HumanBytes(data_bytes) + " but only " +
                    HumanBytes(left) + " follow the header and skips");
  }
  if (left > data_bytes) {
    return InvalidArgument(where + ": data longer than declared: header declares " +
                           std::to_string(count) + " " + fmt.name() + " = " +
                           HumanBytes(data_bytes) + " but " + HumanBytes(left) +
                           " follow the header and skips (check sizes and type)");
  }
  ElementSink sink(fmt, count, out);
  return ReadRaw(in, where, &sink);
}

// No array name, and the fields every header needs.
Status CheckRequired(const std::string& path, const NrrdFields& f,
                     const VolumeReadOptions& options) {
  if (!options.array.empty()) {
    return InvalidArgument(path + ": array '" + Printable(options.array, 40) +
                           "' not found: a NRRD file has one unnamed array (give no array name)");
  }
  if (f.type_name.empty()) return InvalidArgument(path + ": required field 'type' missing");
  if (f.dimension < 0) return InvalidArgument(path + ": required field 'dimension' missing");
  if (f.sizes_text.empty()) return InvalidArgument(path + ": required field 'sizes' missing");
  if (f.encoding.empty()) return InvalidArgument(path + ": required field 'encoding' missing");
  return Status::Ok();
}

// "sizes": one non-negative integer per axis of "dimension".
StatusOr<std::vector<uint64_t>> ParseSizes(const std::string& path, const NrrdFields& f) {
  const std::vector<std::string> words = SplitWords(f.sizes_text);
  std::vector<uint64_t> sizes;
  for (const std::string& w : words) {
    uint64_t v = 0;
    if (!ParseU64(w, &v)) {
      return InvalidArgument(path + ": sizes '" + Printable(f.sizes_text) + "' invalid: '" +
                             Printable(w) + "' is not a non-negative integer");
    }
    sizes.push_back(v);
  }
  if (sizes.size() != static_cast<size_t>(f.dimension)) {
    return InvalidArgument(path + ": sizes '" + Printable(f.sizes_text) + "' invalid: expected " +
                           std::to_string(f.dimension) + " numbers (dimension " +
                           f.dimension_text + ")");
  }
  return sizes;
}

// "space directions" "(a,b,c) (d,e,f) (g,h,i)": each axis' spacing is its
// vector's length.
Status SpacingOfDirections(const std::string& path, const NrrdFields& f,
                           std::array<double, 3>* spacing) {
  std::string_view rest = f.directions_text;
  const std::string bad =
      path + ": space directions '" + Printable(f.directions_text) + "' invalid: ";
  for (int axis = 0; axis < 3; ++axis) {
    rest = Trim(rest);
    if (rest.substr(0, 4) == "none") {
      return InvalidArgument(bad + "axis " + std::to_string(axis) +
                             " is 'none' but all 3 axes of a volume are spatial");
    }
    std::vector<double> v;
    VOPT_RETURN_IF_ERROR(ParseVector(bad, &rest, &v));
    double sum = 0.0;
    for (double x : v) sum += x * x;
    (*spacing)[axis] = std::sqrt(sum);
  }
  if (!Trim(rest).empty()) return InvalidArgument(bad + "expected exactly 3 vectors");
  return Status::Ok();
}

// The spacing from "spacings" or "space directions" (not both), else 1 1 1.
StatusOr<std::array<double, 3>> ParseSpacing(const std::string& path, const NrrdFields& f) {
  std::array<double, 3> spacing = {1.0, 1.0, 1.0};
  if (!f.spacings_text.empty() && !f.directions_text.empty()) {
    return InvalidArgument(path + ": spacings '" + Printable(f.spacings_text) +
                           "' and space directions '" + Printable(f.directions_text) +
                           "' both given: give one (each axis' spacing is its direction's "
                           "length)");
  }
  if (!f.spacings_text.empty()) {
    const std::vector<std::string> w = SplitWords(f.spacings_text);
    if (w.size() != 3) {
      return InvalidArgument(path + ": spacings '" + Printable(f.spacings_text) +
                             "' invalid: expected 3 numbers");
    }
    for (int i = 0; i < 3; ++i) {
      if (!ParseDouble(w[i], &spacing[i])) {
        return InvalidArgument(path + ": spacings '" + Printable(f.spacings_text) +
                               "' invalid: '" + Printable(w[i]) + "' is not a number");
      }
    }
  } else if (!f.directions_text.empty()) {
    VOPT_RETURN_IF_ERROR(SpacingOfDirections(path, f, &spacing));
  }
  VOPT_RETURN_IF_ERROR(CheckSpacing(path, spacing));
  return spacing;
}

// "space origin": one vector, else 0 0 0.
StatusOr<std::array<double, 3>> ParseOrigin(const std::string& path, const NrrdFields& f) {
  std::array<double, 3> origin = {0.0, 0.0, 0.0};
  if (!f.origin_text.empty()) {
    std::string_view rest = f.origin_text;
    std::vector<double> v;
    const std::string bad = path + ": space origin '" + Printable(f.origin_text) + "' invalid: ";
    VOPT_RETURN_IF_ERROR(ParseVector(bad, &rest, &v));
    if (!Trim(rest).empty()) return InvalidArgument(bad + "expected one vector like (0,0,0)");
    for (size_t i = 0; i < v.size(); ++i) origin[i] = v[i];
    VOPT_RETURN_IF_ERROR(CheckOrigin(path, origin));
  }
  return origin;
}

// The encoding, byte skip -1 only with raw, and the byte order into *fmt
// (needed for elements of more than one byte, except in ascii).
Status CheckEncoding(const std::string& path, const NrrdFields& f, ElementFormat* fmt) {
  const bool ascii = f.encoding == "ascii" || f.encoding == "text" || f.encoding == "txt";
  const bool compressed =
      f.encoding == "gzip" || f.encoding == "gz" || f.encoding == "bzip2" || f.encoding == "bz2";
  if (!ascii && !compressed && f.encoding != "raw") {
    return Unimplemented(path + ": encoding '" + Printable(f.encoding) +
                         "' unsupported: expected raw, gzip, bzip2 or ascii");
  }
  if (f.byte_skip == -1 && f.encoding != "raw") {
    return InvalidArgument(path + ": byte skip -1 with encoding '" + Printable(f.encoding) +
                           "' unsupported: -1 (the data end the file) needs raw encoding");
  }
  if (!ascii && fmt->size() > 1) {
    if (f.endian.empty()) {
      return InvalidArgument(path + ": required field 'endian' missing (type " +
                             Printable(f.type_name) + " has more than one byte)");
    }
    fmt->big_endian = f.endian == "big";
  }
  return Status::Ok();
}

// A detached header's data files ("data file": one name, LIST or the printf
// form) and how many axes each holds (*subdim).
Status DataFileNames(const std::string& path, const NrrdFields& f,
                     std::vector<std::string>* names, int64_t* subdim) {
  const std::vector<std::string> w = SplitWords(f.data_file_text);
  *subdim = f.dimension;
  const std::string bad = path + ": data file '" + Printable(f.data_file_text) + "' invalid: ";
  auto parse_subdim = [&](const std::string& s) -> Status {
    if (!ParseI64(s, subdim) || *subdim < 1 || *subdim > f.dimension) {
      return InvalidArgument(bad + "subdim '" + Printable(s) + "' must be 1 to " +
                             std::to_string(f.dimension));
    }
    return Status::Ok();
  };
  if (f.list) {
    *subdim = f.dimension - 1;
    if (w.size() > 2) return InvalidArgument(bad + "expected 'LIST [subdim]'");
    if (w.size() == 2) VOPT_RETURN_IF_ERROR(parse_subdim(w[1]));
    *names = f.list_files;
    if (names->size() > kMaxDataFiles) return InvalidArgument(bad + "too many files listed");
  } else if (w.size() >= 4) {
    *subdim = f.dimension - 1;
    if (w.size() > 5) return InvalidArgument(bad + "expected 'format min max step [subdim]'");
    if (w.size() == 5) VOPT_RETURN_IF_ERROR(parse_subdim(w[4]));
    VOPT_ASSIGN_OR_RETURN(*names, ExpandPattern(path, f.data_file_text, w));
  } else if (w.size() == 1) {
    names->push_back(std::string(Trim(f.data_file_text)));
  } else if (w.empty()) {
    return InvalidArgument(bad + "empty: expected a file name, LIST or 'format min max step'");
  } else {
    // A name with spaces is one file.
    names->push_back(std::string(Trim(f.data_file_text)));
  }
  return Status::Ok();
}

// Detached data: as many files as the axes beyond subdim need, each read in
// turn into data.
Status ReadDetached(const std::string& path, const NrrdFields& f, const ElementFormat& fmt,
                    const std::vector<uint64_t>& sizes, size_t voxels, std::vector<float>* data) {
  std::vector<std::string> names;
  int64_t subdim = 0;
  VOPT_RETURN_IF_ERROR(DataFileNames(path, f, &names, &subdim));
  const std::string bad = path + ": data file '" + Printable(f.data_file_text) + "' invalid: ";
  uint64_t per_file = 1, files_needed = 1;
  for (int64_t a = 0; a < f.dimension; ++a) (a < subdim ? per_file : files_needed) *= sizes[a];
  if (names.size() != files_needed) {
    return InvalidArgument(bad + std::to_string(names.size()) + " file(s) given but sizes '" +
                           Printable(f.sizes_text) + "' with subdim " + std::to_string(subdim) +
                           " need " + std::to_string(files_needed));
  }
  data->clear();
  data->reserve(std::min<size_t>(voxels, kChunkBytes));
  std::vector<float> part;
  for (const std::string& name : names) {
    const std::string full = SiblingPath(path, name);
    const std::string where = path + ": data file '" + Printable(full, 200) + "'";
    std::ifstream file;
    uint64_t file_size = 0;
    const Status open = OpenForReading(full, &file, &file_size);
    if (!open.ok()) {
      return Status(open.code(), where + (open.code() == StatusCode::kNotFound
                                              ? ": no such file (named by 'data file: " +
                                                    Printable(f.data_file_text) + "')"
                                              : ": cannot be read"));
    }
    VOPT_RETURN_IF_ERROR(
        ReadDataFile(file, file_size, where, f, fmt, static_cast<size_t>(per_file), &part));
    if (names.size() == 1) {
      data->swap(part);
    } else {
      data->insert(data->end(), part.begin(), part.end());
    }
  }
  return Status::Ok();
}

}  // namespace

StatusOr<Volume> ReadNrrd(std::ifstream& in, const std::string& path, uint64_t file_size,
                          const VolumeReadOptions& options) {
  NrrdFields f;
  VOPT_RETURN_IF_ERROR(ParseHeader(in, path, &f));
  VOPT_RETURN_IF_ERROR(CheckRequired(path, f, options));
  VOPT_ASSIGN_OR_RETURN(ElementFormat fmt, ParseNrrdType(path, f.type_name));
  VOPT_ASSIGN_OR_RETURN(const std::vector<uint64_t> sizes, ParseSizes(path, f));
  VOPT_RETURN_IF_ERROR(CheckAxes(path, f, sizes));
  const uint64_t dims[3] = {sizes[0], sizes[1], sizes[2]};
  size_t voxels = 0;
  VOPT_RETURN_IF_ERROR(CheckDims(path, dims[0], dims[1], dims[2], &voxels));
  VOPT_RETURN_IF_ERROR(CheckSpace(path, f));
  std::array<double, 3> spacing, origin;
  VOPT_ASSIGN_OR_RETURN(spacing, ParseSpacing(path, f));
  VOPT_ASSIGN_OR_RETURN(origin, ParseOrigin(path, f));
  VOPT_RETURN_IF_ERROR(CheckEncoding(path, f, &fmt));

  Volume volume = EmptyVolume(dims, spacing, origin);
  if (f.detached) {
    VOPT_RETURN_IF_ERROR(ReadDetached(path, f, fmt, sizes, voxels, &volume.data));
  } else {
    VOPT_RETURN_IF_ERROR(ReadDataFile(in, file_size, path, f, fmt, voxels, &volume.data));
  }
  return volume;
}

}  // namespace vopt::engine::io_detail
