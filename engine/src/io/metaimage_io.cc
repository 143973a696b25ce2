// MetaImage (.mha with ElementDataFile = LOCAL, .mhd with a data file
// beside it): "Key = Value" lines to ElementDataFile, then raw, zlib or
// ascii data.
#include <fstream>
#include <string>
#include <vector>

#include "io/io_detail.h"

namespace vopt::engine::io_detail {
namespace {

struct MetaFields {
  std::string object_type = "Image";
  std::string ndims, dim_size, spacing, element_size, origin, element_type, data_file;
  std::string channels = "1";
  bool big_endian = false;
  bool binary = true;
  bool compressed = false;
  int64_t header_size = 0;
};

bool ParseBool(const std::string& v, bool* out) {
  const std::string l = Lower(v);
  if (l == "true" || l == "1") {
    *out = true;
  } else if (l == "false" || l == "0") {
    *out = false;
  } else {
    return false;
  }
  return true;
}

bool ParseElementType(const std::string& v, Elem* e) {
  static const std::pair<const char*, Elem> kTypes[] = {
      {"MET_UCHAR", Elem::kU8},  {"MET_CHAR", Elem::kI8},   {"MET_USHORT", Elem::kU16},
      {"MET_SHORT", Elem::kI16}, {"MET_UINT", Elem::kU32},  {"MET_INT", Elem::kI32},
      {"MET_FLOAT", Elem::kF32}, {"MET_DOUBLE", Elem::kF64}};
  for (const auto& [name, elem] : kTypes) {
    if (Upper(v) == name) {
      *e = elem;
      return true;
    }
  }
  return false;
}

Status Triple(const std::string& path, const std::string& key, const std::string& value,
              std::array<double, 3>* out) {
  const std::vector<std::string> w = SplitWords(value);
  bool ok = w.size() == 3;
  for (size_t i = 0; ok && i < 3; ++i) ok = ParseDouble(w[i], &(*out)[i]);
  if (!ok) {
    return InvalidArgument(path + ": " + key + " \"" + Printable(value) +
                           "\" invalid: expected 3 numbers");
  }
  return Status::Ok();
}

// One "Key = Value" line of the header into *f (key in lower case; where
// names the key as written). ElementDataFile ends the header.
Status SetField(const std::string& key, const std::string& value, const std::string& where,
                MetaFields* f, bool* have_data_file) {
  auto boolean = [&](bool* out) -> Status {
    if (!ParseBool(value, out)) {
      return InvalidArgument(where + " \"" + Printable(value) + "\" invalid (True, False)");
    }
    return Status::Ok();
  };
  if (key == "objecttype") f->object_type = value;
  else if (key == "ndims") f->ndims = value;
  else if (key == "dimsize") f->dim_size = value;
  else if (key == "elementspacing") f->spacing = value;
  else if (key == "elementsize") f->element_size = value;
  else if (key == "offset" || key == "origin" || key == "position") f->origin = value;
  else if (key == "elementtype") f->element_type = value;
  else if (key == "elementnumberofchannels") f->channels = value;
  else if (key == "elementbyteordermsb" || key == "binarydatabyteordermsb") {
    VOPT_RETURN_IF_ERROR(boolean(&f->big_endian));
  } else if (key == "binarydata") {
    VOPT_RETURN_IF_ERROR(boolean(&f->binary));
  } else if (key == "compresseddata") {
    VOPT_RETURN_IF_ERROR(boolean(&f->compressed));
  } else if (key == "headersize") {
    if (!ParseI64(value, &f->header_size) || f->header_size < -1) {
      return InvalidArgument(where + " \"" + Printable(value) + "\" invalid (-1 or >= 0)");
    }
  } else if (key == "elementdatafile") {
    f->data_file = value;
    *have_data_file = true;
  }
  // Other keys (TransformMatrix, CenterOfRotation, AnatomicalOrientation,
  // CompressedDataSize, ...) do not change how the samples are read.
  return Status::Ok();
}

// "Key = Value" lines up to ElementDataFile, which must come; the stream is
// left at the line after it (the data of LOCAL).
Status ParseHeader(std::ifstream& in, const std::string& path, MetaFields* f) {
  HeaderReader header(in, path);
  std::string line;
  Status status;
  bool have_data_file = false;
  while (!have_data_file && header.Next(&line, &status)) {
    const std::string_view l = Trim(line);
    if (l.empty()) continue;
    const size_t eq = l.find('=');
    if (eq == std::string_view::npos) {
      return InvalidArgument(path + ": header line " + std::to_string(header.line_number()) +
                             " '" + Printable(l) + "' malformed: expected 'Key = Value'");
    }
    const std::string key = Lower(Trim(l.substr(0, eq)));
    const std::string value(Trim(l.substr(eq + 1)));
    const std::string where = path + ": " + std::string(Trim(l.substr(0, eq)));
    VOPT_RETURN_IF_ERROR(SetField(key, value, where, f, &have_data_file));
  }
  VOPT_RETURN_IF_ERROR(status);
  if (!have_data_file) {
    return InvalidArgument(path + ": ElementDataFile missing: the header must end with "
                           "'ElementDataFile = LOCAL' or a file name");
  }
  return Status::Ok();
}

// What the header says of the volume and its elements.
struct MetaLayout {
  uint64_t dims[3] = {0, 0, 0};
  size_t voxels = 0;
  std::array<double, 3> spacing = {1.0, 1.0, 1.0}, origin = {0.0, 0.0, 0.0};
  ElementFormat fmt;
};

// ObjectType, NDims, channels, DimSize, spacing, origin, ElementType and
// HeaderSize checked, in that order, into *l.
Status CheckFields(const std::string& path, const MetaFields& f, MetaLayout* l) {
  if (Lower(f.object_type) != "image") {
    return InvalidArgument(path + ": ObjectType \"" + Printable(f.object_type) +
                           "\" not supported (Image)");
  }
  if (f.ndims != "3") {
    return InvalidArgument(path + ": NDims \"" + Printable(f.ndims) +
                           "\" not supported (3: a 3-d volume)");
  }
  uint64_t channels = 0;
  if (!ParseU64(f.channels, &channels) || channels != 1) {
    return InvalidArgument(path + ": ElementNumberOfChannels \"" + Printable(f.channels) +
                           "\" not supported (1: only scalar images are read)");
  }
  const std::vector<std::string> dw = SplitWords(f.dim_size);
  bool ok = dw.size() == 3;
  for (size_t i = 0; ok && i < 3; ++i) ok = ParseU64(dw[i], &l->dims[i]);
  if (!ok) {
    return InvalidArgument(path + ": DimSize \"" + Printable(f.dim_size) +
                           "\" invalid: expected 3 non-negative integers");
  }
  VOPT_RETURN_IF_ERROR(CheckDims(path, l->dims[0], l->dims[1], l->dims[2], &l->voxels));
  if (!f.spacing.empty()) {
    VOPT_RETURN_IF_ERROR(Triple(path, "ElementSpacing", f.spacing, &l->spacing));
  } else if (!f.element_size.empty()) {
    VOPT_RETURN_IF_ERROR(Triple(path, "ElementSize", f.element_size, &l->spacing));
  }
  VOPT_RETURN_IF_ERROR(CheckSpacing(path, l->spacing));
  if (!f.origin.empty()) VOPT_RETURN_IF_ERROR(Triple(path, "Offset", f.origin, &l->origin));
  VOPT_RETURN_IF_ERROR(CheckOrigin(path, l->origin));
  if (!ParseElementType(f.element_type, &l->fmt.type)) {
    return InvalidArgument(path + ": ElementType \"" + Printable(f.element_type) +
                           "\" not supported (MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, "
                           "MET_UINT, MET_INT, MET_FLOAT, MET_DOUBLE)");
  }
  l->fmt.big_endian = f.big_endian;
  if (f.header_size == -1 && (f.compressed || !f.binary)) {
    return InvalidArgument(path + ": HeaderSize -1 with " +
                           std::string(f.compressed ? "CompressedData" : "ascii data") +
                           " not supported: -1 (the data end the file) needs raw binary data");
  }
  return Status::Ok();
}

// The data file named by ElementDataFile (one name beside the header), opened
// into *detached; *where names it, *data_size is its size.
Status OpenDataFile(const std::string& path, const MetaFields& f, std::ifstream* detached,
                    uint64_t* data_size, std::string* where) {
  const std::vector<std::string> fw = SplitWords(f.data_file);
  if (fw.empty() || Upper(fw[0]) == "LIST" || fw.size() > 1) {
    return Unimplemented(path + ": ElementDataFile \"" + Printable(f.data_file) +
                         "\" not supported (LOCAL or one file name)");
  }
  const std::string full = SiblingPath(path, f.data_file);
  *where = path + ": ElementDataFile '" + Printable(full, 200) + "'";
  const Status open = OpenForReading(full, detached, data_size);
  if (!open.ok()) {
    return Status(open.code(), *where + (open.code() == StatusCode::kNotFound
                                             ? ": no such file"
                                             : ": cannot be read"));
  }
  return Status::Ok();
}

// The samples from data (data_size bytes in all, where naming it): HeaderSize
// skipped, then ascii, zlib or raw binary.
Status ReadData(std::istream& data, uint64_t data_size, const std::string& where,
                const MetaFields& f, const MetaLayout& l, std::vector<float>* out) {
  const uint64_t data_bytes = uint64_t{l.voxels} * l.fmt.size();
  if (f.header_size == -1) {
    if (data_size < data_bytes) {
      return DataLoss(where + ": data truncated: DimSize " +
                      DimsString(l.dims[0], l.dims[1], l.dims[2]) + " " + f.element_type +
                      " = " + HumanBytes(data_bytes) + " but the file has only " +
                      HumanBytes(data_size));
    }
    data.seekg(static_cast<std::streamoff>(data_size - data_bytes));
  } else if (f.header_size > 0) {
    if (BytesLeft(data, data_size) < static_cast<uint64_t>(f.header_size)) {
      return DataLoss(where + ": HeaderSize " + std::to_string(f.header_size) +
                      " invalid: the file has only " + HumanBytes(BytesLeft(data, data_size)));
    }
    data.seekg(f.header_size, std::ios::cur);
  }
  const uint64_t left = BytesLeft(data, data_size);
  if (!f.binary) return ReadAscii(data, where, l.voxels, left, out);
  ElementSink sink(l.fmt, l.voxels, out);
  if (f.compressed) return ReadCompressed(data, where, Codec::kZlib, "zlib", 0, data_bytes, &sink);
  if (left < data_bytes) {
    return DataLoss(where + ": data truncated: DimSize " +
                    DimsString(l.dims[0], l.dims[1], l.dims[2]) + " " + f.element_type + " = " +
                    HumanBytes(data_bytes) + " but only " + HumanBytes(left) + " follow");
  }
  return ReadRaw(data, where, &sink);
}

}  // namespace

StatusOr<Volume> ReadMetaImage(std::ifstream& in, const std::string& path, uint64_t file_size,
                               const VolumeReadOptions& options) {
  MetaFields f;
  VOPT_RETURN_IF_ERROR(ParseHeader(in, path, &f));
  if (!options.array.empty()) {
    return InvalidArgument(path + ": array '" + Printable(options.array, 40) +
                           "' not found: a MetaImage file has one unnamed array (give no array "
                           "name)");
  }
  MetaLayout l;
  VOPT_RETURN_IF_ERROR(CheckFields(path, f, &l));

  // The data: after the header (LOCAL) or in a file beside it.
  std::ifstream detached;
  std::ifstream* data = &in;
  uint64_t data_size = file_size;
  std::string where = path;
  if (Upper(f.data_file) != "LOCAL") {
    VOPT_RETURN_IF_ERROR(OpenDataFile(path, f, &detached, &data_size, &where));
    data = &detached;
  }
  Volume volume = EmptyVolume(l.dims, l.spacing, l.origin);
  VOPT_RETURN_IF_ERROR(ReadData(*data, data_size, where, f, l, &volume.data));
  return volume;
}

}  // namespace vopt::engine::io_detail
