// VTK XML ImageData (.vti): one Piece; point-data DataArrays in ascii,
// inline binary (base64) or appended (raw or base64) form, each optionally
// compressed in vtkZLibDataCompressor blocks; UInt32 or UInt64 headers;
// either byte order. A small tokenizer reads the elements' attributes: no
// XML library.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "io/io_detail.h"

namespace vopt::engine::io_detail {
namespace {

struct Tag {
  std::string name;
  std::map<std::string, std::string> attrs;
  bool closing = false;       // </name>
  bool self_closing = false;  // <name/>
  size_t end = 0;             // just past '>'

  const std::string* Attr(const std::string& key) const {
    auto it = attrs.find(key);
    return it == attrs.end() ? nullptr : &it->second;
  }
};

std::string DecodeEntities(std::string_view s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '&') {
      out.push_back(s[i]);
      continue;
    }
    const size_t semi = s.find(';', i);
    if (semi == std::string_view::npos || semi - i > 8) {
      out.push_back('&');
      continue;
    }
    const std::string_view e = s.substr(i + 1, semi - i - 1);
    if (e == "lt") out.push_back('<');
    else if (e == "gt") out.push_back('>');
    else if (e == "amp") out.push_back('&');
    else if (e == "quot") out.push_back('"');
    else if (e == "apos") out.push_back('\'');
    else if (!e.empty() && e[0] == '#') {
      uint64_t code = 0;
      const bool hex = e.size() > 1 && (e[1] == 'x' || e[1] == 'X');
      for (char c : e.substr(hex ? 2 : 1)) {
        const int d = std::isdigit(static_cast<unsigned char>(c)) ? c - '0'
                      : hex && std::isxdigit(static_cast<unsigned char>(c))
                          ? std::tolower(static_cast<unsigned char>(c)) - 'a' + 10
                          : -1;
        if (d < 0) break;
        code = code * (hex ? 16 : 10) + static_cast<uint64_t>(d);
      }
      out.push_back(code < 128 ? static_cast<char>(code) : '?');
    } else {
      out.append(s.substr(i, semi - i + 1));
    }
    i = semi;
  }
  return out;
}

// The next element tag at or after *pos (comments, declarations and
// processing instructions skipped). False at the end of the text.
bool NextTag(std::string_view text, size_t* pos, Tag* tag, const std::string& path,
             Status* status) {
  for (;;) {
    const size_t lt = text.find('<', *pos);
    if (lt == std::string_view::npos) return false;
    if (text.substr(lt, 4) == "<!--") {
      const size_t e = text.find("-->", lt);
      if (e == std::string_view::npos) return false;
      *pos = e + 3;
      continue;
    }
    if (text.substr(lt, 2) == "<?" || text.substr(lt, 2) == "<!") {
      const size_t e = text.find('>', lt);
      if (e == std::string_view::npos) return false;
      *pos = e + 1;
      continue;
    }
    size_t i = lt + 1;
    *tag = Tag();
    if (i < text.size() && text[i] == '/') {
      tag->closing = true;
      ++i;
    }
    const size_t name_start = i;
    while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i])) &&
           text[i] != '>' && text[i] != '/') {
      ++i;
    }
    tag->name = std::string(text.substr(name_start, i - name_start));
    for (;;) {
      while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
      if (i >= text.size()) {
        *status = InvalidArgument(path + ": xml element <" + Printable(tag->name, 40) +
                                  "> never closes: the file is truncated");
        return false;
      }
      if (text[i] == '>') {
        tag->end = i + 1;
        break;
      }
      if (text[i] == '/' && i + 1 < text.size() && text[i + 1] == '>') {
        tag->self_closing = true;
        tag->end = i + 2;
        break;
      }
      const size_t key_start = i;
      while (i < text.size() && text[i] != '=' && text[i] != '>' &&
             !std::isspace(static_cast<unsigned char>(text[i]))) {
        ++i;
      }
      const std::string key(text.substr(key_start, i - key_start));
      while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
      if (i >= text.size() || text[i] != '=' || i + 1 >= text.size() ||
          (text[i + 1] != '"' && text[i + 1] != '\'')) {
        *status = InvalidArgument(path + ": xml element <" + Printable(tag->name, 40) +
                                  "> attribute '" + Printable(key, 40) +
                                  "' malformed: expected name=\"value\"");
        return false;
      }
      const char quote = text[i + 1];
      const size_t close = text.find(quote, i + 2);
      if (close == std::string_view::npos) {
        *status = InvalidArgument(path + ": xml attribute '" + Printable(key, 40) +
                                  "' never closes its quote");
        return false;
      }
      tag->attrs[key] = DecodeEntities(text.substr(i + 2, close - i - 2));
      i = close + 1;
    }
    *pos = tag->end;
    return true;
  }
}

struct ArrayRef {
  std::string name, type, format;
  uint64_t components = 1;
  uint64_t offset = 0;           // appended
  std::string_view inline_text;  // ascii, binary
};

// Parses n numbers from an attribute (integers if ints).
Status Numbers(const std::string& path, const std::string& element, const std::string& key,
               const std::string& value, size_t n, std::vector<double>* out) {
  const std::vector<std::string> w = SplitWords(value);
  out->assign(n, 0.0);
  bool ok = w.size() == n;
  for (size_t i = 0; ok && i < n; ++i) ok = ParseDouble(w[i], &(*out)[i]);
  if (!ok) {
    return InvalidArgument(path + ": " + element + " " + key + " \"" + Printable(value) +
                           "\" invalid: expected " + std::to_string(n) + " numbers");
  }
  return Status::Ok();
}

bool ParseXmlType(const std::string& t, Elem* e) {
  static const std::pair<const char*, Elem> kTypes[] = {
      {"Int8", Elem::kI8},   {"UInt8", Elem::kU8},   {"Int16", Elem::kI16},
      {"UInt16", Elem::kU16}, {"Int32", Elem::kI32},  {"UInt32", Elem::kU32},
      {"Float32", Elem::kF32}, {"Float64", Elem::kF64}};
  for (const auto& [name, elem] : kTypes) {
    if (t == name) {
      *e = elem;
      return true;
    }
  }
  return false;
}

uint64_t Word(const uint8_t* p, size_t size, bool big_endian) {
  uint64_t v = 0;
  for (size_t i = 0; i < size; ++i) {
    const uint8_t b = big_endian ? p[i] : p[size - 1 - i];
    v = v << 8 | b;
  }
  return v;
}

// The VTKFile element's form of the data.
struct FileForm {
  bool big_endian = false;
  size_t word = 4;  // header words: UInt32 or UInt64
  bool zlib = false;
};

// Finds <VTKFile> (from *pos) and reads its attributes.
Status ReadVtkFileTag(std::string_view text, const std::string& path, size_t* pos, FileForm* form) {
  Tag tag;
  Status status;
  bool found = false;
  while (!found && NextTag(text, pos, &tag, path, &status)) found = tag.name == "VTKFile";
  VOPT_RETURN_IF_ERROR(status);
  if (!found) return InvalidArgument(path + ": xml without a <VTKFile> element: not a VTK file");
  const std::string* type = tag.Attr("type");
  if (type == nullptr || *type != "ImageData") {
    return InvalidArgument(path + ": VTKFile type \"" + (type ? Printable(*type) : "") +
                           "\" not supported (ImageData)");
  }
  if (const std::string* bo = tag.Attr("byte_order")) {
    if (*bo != "LittleEndian" && *bo != "BigEndian") {
      return InvalidArgument(path + ": VTKFile byte_order \"" + Printable(*bo) +
                             "\" not supported (LittleEndian, BigEndian)");
    }
    form->big_endian = *bo == "BigEndian";
  }
  if (const std::string* ht = tag.Attr("header_type")) {
    if (*ht != "UInt32" && *ht != "UInt64") {
      return InvalidArgument(path + ": VTKFile header_type \"" + Printable(*ht) +
                             "\" not supported (UInt32, UInt64)");
    }
    form->word = *ht == "UInt64" ? 8 : 4;
  }
  if (const std::string* c = tag.Attr("compressor")) {
    if (!c->empty() && *c != "vtkZLibDataCompressor") {
      return InvalidArgument(path + ": VTKFile compressor \"" + Printable(*c) +
                             "\" not supported (vtkZLibDataCompressor)");
    }
    form->zlib = !c->empty();
  }
  return Status::Ok();
}

// What the elements after <VTKFile> give: the image's geometry, the point
// data's arrays, and where the appended data start.
struct Layout {
  std::vector<double> extent, origin = {0, 0, 0}, spacing = {1, 1, 1};
  bool have_image = false;
  int pieces = 0;
  std::string active;  // PointData Scalars=
  std::vector<ArrayRef> arrays;
  std::string appended_encoding;
  size_t appended_start = std::string_view::npos;  // just past '_'
};

Status ReadImageData(const Tag& tag, const std::string& path, Layout* l) {
  l->have_image = true;
  const std::string* we = tag.Attr("WholeExtent");
  if (we == nullptr) return InvalidArgument(path + ": ImageData WholeExtent missing");
  VOPT_RETURN_IF_ERROR(Numbers(path, "ImageData", "WholeExtent", *we, 6, &l->extent));
  if (const std::string* o = tag.Attr("Origin")) {
    VOPT_RETURN_IF_ERROR(Numbers(path, "ImageData", "Origin", *o, 3, &l->origin));
  }
  if (const std::string* s = tag.Attr("Spacing")) {
    VOPT_RETURN_IF_ERROR(Numbers(path, "ImageData", "Spacing", *s, 3, &l->spacing));
  }
  if (const std::string* d = tag.Attr("Direction")) {
    std::vector<double> dir;  // checked, then ignored (see io.h)
    VOPT_RETURN_IF_ERROR(Numbers(path, "ImageData", "Direction", *d, 9, &dir));
  }
  return Status::Ok();
}

Status ReadPiece(const Tag& tag, const std::string& path, Layout* l) {
  if (++l->pieces > 1) {
    return Unimplemented(path +
                         ": ImageData with several Pieces not supported (one Piece; "
                         "merge them with vtkXMLImageDataWriter)");
  }
  const std::string* pe = tag.Attr("Extent");
  std::vector<double> piece;
  if (pe != nullptr) VOPT_RETURN_IF_ERROR(Numbers(path, "Piece", "Extent", *pe, 6, &piece));
  if (pe != nullptr && piece != l->extent) {
    return Unimplemented(path + ": Piece Extent \"" + Printable(*pe) +
                         "\" not supported: only a Piece covering the WholeExtent is read");
  }
  return Status::Ok();
}

StatusOr<ArrayRef> ReadDataArray(const Tag& tag, std::string_view text, const std::string& path) {
  ArrayRef a;
  if (const std::string* v = tag.Attr("Name")) a.name = *v;
  if (const std::string* v = tag.Attr("type")) a.type = *v;
  a.format = tag.Attr("format") ? *tag.Attr("format") : "ascii";
  if (const std::string* v = tag.Attr("NumberOfComponents")) {
    if (!ParseU64(*v, &a.components) || a.components == 0) {
      return InvalidArgument(path + ": DataArray '" + Printable(a.name, 40) +
                             "' NumberOfComponents \"" + Printable(*v) +
                             "\" invalid (a positive integer)");
    }
  }
  if (a.format == "appended") {
    const std::string* off = tag.Attr("offset");
    if (off == nullptr || !ParseU64(*off, &a.offset)) {
      return InvalidArgument(path + ": DataArray '" + Printable(a.name, 40) + "' offset \"" +
                             (off ? Printable(*off) : "") +
                             "\" invalid (a byte offset into AppendedData)");
    }
  } else if (a.format == "ascii" || a.format == "binary") {
    if (!tag.self_closing) {
      const size_t lt = text.find('<', tag.end);
      a.inline_text =
          text.substr(tag.end, (lt == std::string_view::npos ? text.size() : lt) - tag.end);
    }
  } else {
    return InvalidArgument(path + ": DataArray '" + Printable(a.name, 40) + "' format \"" +
                           Printable(a.format) + "\" not supported (ascii, binary, appended)");
  }
  return a;
}

Status ReadAppendedData(const Tag& tag, std::string_view text, const std::string& path, Layout* l) {
  l->appended_encoding = tag.Attr("encoding") ? *tag.Attr("encoding") : "raw";
  if (l->appended_encoding != "raw" && l->appended_encoding != "base64") {
    return InvalidArgument(path + ": AppendedData encoding \"" + Printable(l->appended_encoding) +
                           "\" not supported (raw, base64)");
  }
  size_t i = tag.end;
  while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
  if (i >= text.size() || text[i] != '_') {
    return InvalidArgument(path + ": AppendedData malformed: expected '_' before the data");
  }
  l->appended_start = i + 1;
  return Status::Ok();
}

// The elements from *pos to AppendedData (raw bytes follow it: no more
// tags) or the end.
Status ReadElements(std::string_view text, size_t pos, const std::string& path, Layout* l) {
  Tag tag;
  Status status;
  bool in_point_data = false;
  while (NextTag(text, &pos, &tag, path, &status)) {
    if (tag.closing) {
      if (tag.name == "PointData") in_point_data = false;
      continue;
    }
    if (tag.name == "ImageData") {
      VOPT_RETURN_IF_ERROR(ReadImageData(tag, path, l));
    } else if (tag.name == "Piece") {
      VOPT_RETURN_IF_ERROR(ReadPiece(tag, path, l));
    } else if (tag.name == "PointData") {
      in_point_data = !tag.self_closing;
      if (const std::string* s = tag.Attr("Scalars")) l->active = *s;
    } else if (tag.name == "DataArray" && in_point_data) {
      VOPT_ASSIGN_OR_RETURN(ArrayRef a, ReadDataArray(tag, text, path));
      l->arrays.push_back(a);
    } else if (tag.name == "AppendedData") {
      VOPT_RETURN_IF_ERROR(ReadAppendedData(tag, text, path, l));
      break;
    }
  }
  VOPT_RETURN_IF_ERROR(status);
  if (!l->have_image) return InvalidArgument(path + ": VTKFile without an ImageData element");
  return Status::Ok();
}

// The extent, spacing and origin, checked.
struct Grid {
  uint64_t dims[3];
  size_t voxels = 0;
  std::array<double, 3> spacing, origin;
};

StatusOr<Grid> GridOf(const Layout& l, const std::string& path) {
  Grid g;
  int64_t lo[3];
  for (int a = 0; a < 3; ++a) {
    const double e0 = l.extent[2 * a], e1 = l.extent[2 * a + 1];
    // VTK's extents are ints: a value outside int's range (or not finite) is
    // refused before any conversion.
    constexpr double kExtentLimit = 2147483647.0;
    const auto is_int = [](double e) { return std::fabs(e) <= kExtentLimit && e == std::trunc(e); };
    if (!is_int(e0) || !is_int(e1) || e1 < e0) {
      return InvalidArgument(path + ": ImageData WholeExtent invalid on axis " + "xyz"[a] + " (" +
                             NumberText(e0) + " " + NumberText(e1) +
                             "): expected integers x0 x1 y0 y1 z0 z1 within int's range, each end "
                             ">= its start");
    }
    lo[a] = static_cast<int64_t>(e0);
    g.dims[a] = static_cast<uint64_t>(static_cast<int64_t>(e1) - lo[a]) + 1;
  }
  VOPT_RETURN_IF_ERROR(CheckDims(path, g.dims[0], g.dims[1], g.dims[2], &g.voxels));
  g.spacing = {l.spacing[0], l.spacing[1], l.spacing[2]};
  VOPT_RETURN_IF_ERROR(CheckSpacing(path, g.spacing));
  for (int a = 0; a < 3; ++a) g.origin[a] = l.origin[a] + static_cast<double>(lo[a]) * l.spacing[a];
  VOPT_RETURN_IF_ERROR(CheckOrigin(path, g.origin));
  return g;
}

// The array to read: options.array, else the active scalars, else the first.
StatusOr<const ArrayRef*> ChooseArray(const Layout& l, const VolumeReadOptions& options,
                                      const std::string& path) {
  std::vector<std::string> names;
  for (const ArrayRef& a : l.arrays) names.push_back(a.name);
  const std::string& want = !options.array.empty() ? options.array : l.active;
  for (const ArrayRef& a : l.arrays) {
    if (a.name == want) return &a;
  }
  if (!options.array.empty()) return UnknownArray(path, options.array, names);
  if (!l.active.empty()) {
    return InvalidArgument(path + ": PointData Scalars \"" + Printable(l.active, 40) +
                           "\" names no DataArray: the file has " + QuotedList(names));
  }
  if (l.arrays.empty()) return InvalidArgument(path + ": no PointData DataArray to read");
  std::vector<std::string> scalars;
  for (const ArrayRef& a : l.arrays) {
    if (a.components == 1) scalars.push_back(a.name);
  }
  if (options.refuse_ambiguous && scalars.size() > 1) {
    return InvalidArgument(path + ": " + std::to_string(scalars.size()) + " scalar point arrays and none marked "
                           "active (no PointData Scalars=): " + QuotedList(scalars) + "; choose one by name (--array NAME)");
  }
  return &l.arrays.front();
}

// A binary array's bytes, [header][data]: inline (base64) or in the
// appended section (raw or base64). Base64 is decoded into *decoded.
StatusOr<std::string_view> ArrayBytes(const ArrayRef& a, const Layout& l, std::string_view text,
                                      const std::string& what, std::vector<uint8_t>* decoded) {
  auto as_view = [&] {
    return std::string_view(reinterpret_cast<const char*>(decoded->data()), decoded->size());
  };
  if (a.format == "binary") {
    VOPT_RETURN_IF_ERROR(DecodeBase64(a.inline_text, what, decoded));
    return as_view();
  }
  if (l.appended_start == std::string_view::npos) {
    return InvalidArgument(what + " format \"appended\" but the file has no AppendedData");
  }
  size_t end = text.size();
  if (l.appended_encoding == "raw") {
    const size_t close = text.rfind("</AppendedData>");
    if (close != std::string_view::npos && close >= l.appended_start) end = close;
  } else {
    end = std::min(end, text.find('<', l.appended_start));
  }
  const std::string_view section = text.substr(l.appended_start, end - l.appended_start);
  if (a.offset > section.size()) {
    return DataLoss(what + " offset " + std::to_string(a.offset) +
                    " truncated: AppendedData holds only " + HumanBytes(section.size()));
  }
  if (l.appended_encoding == "raw") return section.substr(a.offset);
  uint64_t stop = section.size();  // the next array's offset
  for (const ArrayRef& b : l.arrays) {
    if (b.format == "appended" && b.offset > a.offset) stop = std::min(stop, b.offset);
  }
  VOPT_RETURN_IF_ERROR(DecodeBase64(section.substr(a.offset, stop - a.offset), what, decoded));
  return as_view();
}

// A binary array's bytes and what they must hold.
struct Payload {
  std::string_view bytes;
  const std::string& what;  // "<path>: DataArray '<name>'", for messages
  const std::string& type;  // the array's type name
  const Grid& grid;
  uint64_t expected;  // the data's size
  size_t word;
  bool big_endian;

  const uint8_t* data() const { return reinterpret_cast<const uint8_t*>(bytes.data()); }
  uint64_t WordAt(uint64_t offset) const { return Word(data() + offset, word, big_endian); }
  std::string Dims() const { return DimsString(grid.dims[0], grid.dims[1], grid.dims[2]); }
  Status Need(uint64_t n, const std::string& part) const {
    if (bytes.size() < n) {
      return DataLoss(what + " truncated: its " + part + " needs " + HumanBytes(n) + " but only " +
                      HumanBytes(bytes.size()) + " are there");
    }
    return Status::Ok();
  }
};

// [byte count][data].
Status ReadUncompressed(const Payload& p, ElementSink* sink) {
  const std::string word_name = p.word == 8 ? "UInt64" : "UInt32";
  VOPT_RETURN_IF_ERROR(p.Need(p.word, word_name + " byte count header"));
  const uint64_t n = p.WordAt(0);
  if (n != p.expected) {
    return InvalidArgument(p.what + " byte count " + std::to_string(n) + " invalid: WholeExtent " +
                           p.Dims() + " of " + p.type + " needs " + std::to_string(p.expected));
  }
  VOPT_RETURN_IF_ERROR(p.Need(p.word + n, "data"));
  sink->Add(p.data() + p.word, static_cast<size_t>(n));
  return sink->RangeStatus(p.what);
}

// [blocks][block size][last block size][compressed size of each block][blocks].
Status ReadZlibBlocks(const Payload& p, ElementSink* sink) {
  const size_t word = p.word;
  VOPT_RETURN_IF_ERROR(p.Need(3 * word, "compression header"));
  const uint64_t blocks = p.WordAt(0);
  const uint64_t block_size = p.WordAt(word);
  const uint64_t last_size = p.WordAt(2 * word);
  const uint64_t total =
      blocks == 0 ? 0 : (blocks - 1) * block_size + (last_size == 0 ? block_size : last_size);
  if (blocks > p.bytes.size() || block_size == 0 || total != p.expected ||
      (last_size > block_size)) {
    return InvalidArgument(p.what + " compression header invalid: " + std::to_string(blocks) +
                           " blocks of " + std::to_string(block_size) + " (last " +
                           std::to_string(last_size) + ") but WholeExtent " + p.Dims() + " of " +
                           p.type + " needs " + HumanBytes(p.expected));
  }
  VOPT_RETURN_IF_ERROR(p.Need((3 + blocks) * word, "compression header"));
  uint64_t at = (3 + blocks) * word;
  for (uint64_t b = 0; b < blocks; ++b) {
    const uint64_t csize = p.WordAt((3 + b) * word);
    const std::string block = p.what + " zlib block " + std::to_string(b);
    if (csize > p.bytes.size() - at) {
      return DataLoss(block + " truncated: it needs " + HumanBytes(csize) + " but only " +
                      HumanBytes(p.bytes.size() - at) + " are left");
    }
    const uint64_t usize = b + 1 == blocks && last_size != 0 ? last_size : block_size;
    MemoryStream in(p.data() + at, static_cast<size_t>(csize));
    VOPT_RETURN_IF_ERROR(ReadCompressed(in, block, Codec::kZlib, "zlib", 0, usize, sink));
    at += csize;
  }
  return Status::Ok();
}

}  // namespace

StatusOr<Volume> ReadVti(const std::string& path, const VolumeReadOptions& options) {
  std::string file;
  VOPT_RETURN_IF_ERROR(ReadWholeFile(path, &file));
  const std::string_view text(file);
  size_t pos = 0;
  FileForm form;
  VOPT_RETURN_IF_ERROR(ReadVtkFileTag(text, path, &pos, &form));
  Layout layout;
  VOPT_RETURN_IF_ERROR(ReadElements(text, pos, path, &layout));
  VOPT_ASSIGN_OR_RETURN(const Grid grid, GridOf(layout, path));
  VOPT_ASSIGN_OR_RETURN(const ArrayRef* chosen, ChooseArray(layout, options, path));

  const ArrayRef& a = *chosen;
  const std::string what = path + ": DataArray '" + Printable(a.name, 40) + "'";
  if (a.components != 1) return NotScalarArray(path, a.name, a.components);
  ElementFormat fmt;
  if (!ParseXmlType(a.type, &fmt.type)) {
    return InvalidArgument(what + " type \"" + Printable(a.type) +
                           "\" not supported (Int8, UInt8, Int16, UInt16, Int32, UInt32, "
                           "Float32, Float64)");
  }
  fmt.big_endian = form.big_endian;
  Volume volume = EmptyVolume(grid.dims, grid.spacing, grid.origin);
  if (a.format == "ascii") {
    MemoryStream in(a.inline_text.data(), a.inline_text.size());
    VOPT_RETURN_IF_ERROR(ReadAscii(in, what, grid.voxels, a.inline_text.size(), &volume.data));
    return volume;
  }
  std::vector<uint8_t> decoded;
  VOPT_ASSIGN_OR_RETURN(const std::string_view bytes, ArrayBytes(a, layout, text, what, &decoded));
  const Payload payload{bytes,     what,           a.type, grid, uint64_t{grid.voxels} * fmt.size(),
                        form.word, form.big_endian};
  ElementSink sink(fmt, grid.voxels, &volume.data);
  VOPT_RETURN_IF_ERROR(form.zlib ? ReadZlibBlocks(payload, &sink)
                                 : ReadUncompressed(payload, &sink));
  return volume;
}

}  // namespace vopt::engine::io_detail
