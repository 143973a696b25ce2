// Legacy VTK STRUCTURED_POINTS (BINARY, big-endian, or ASCII): the point
// data's SCALARS, FIELD arrays, VECTORS, NORMALS, TENSORS and others, one of
// them chosen by name (VolumeReadOptions::array) or the first SCALARS.
#include <fstream>
#include <string>
#include <vector>

#include "io/io_detail.h"

namespace vopt::engine::io_detail {
namespace {

// A legacy type name: its element format where readable, and its size so
// that an array of it can be read past.
struct VtkType {
  bool readable = false;
  ElementFormat fmt;
  size_t size = 0;  // 0: cannot be skipped in binary (string, bit)
};

VtkType LookUpVtkType(const std::string& name) {
  const std::string n = Lower(name);
  VtkType t;
  t.fmt.big_endian = true;  // legacy VTK binary data is big-endian
  auto set = [&](Elem e) {
    t.readable = true;
    t.fmt.type = e;
    t.size = t.fmt.size();
  };
  if (n == "unsigned_char") set(Elem::kU8);
  else if (n == "char" || n == "signed_char") set(Elem::kI8);
  else if (n == "unsigned_short") set(Elem::kU16);
  else if (n == "short") set(Elem::kI16);
  else if (n == "int") set(Elem::kI32);
  else if (n == "float") set(Elem::kF32);
  else if (n == "double") set(Elem::kF64);
  else if (n == "unsigned_int" || n == "vtkidtype") t.size = 4;
  else if (n == "long" || n == "unsigned_long" || n == "vtktypeint64" || n == "vtktypeuint64") t.size = 8;
  return t;
}

Status UnreadableType(const std::string& path, const std::string& name) {
  return InvalidArgument(path + ": scalar type '" + Printable(name) +
                         "' unsupported: expected unsigned_char, char, unsigned_short, short, "
                         "int, float or double");
}

// One legacy file's header and records, read in order from the stream.
class LegacyReader {
 public:
  LegacyReader(std::ifstream& in, const std::string& path, uint64_t file_size,
               const VolumeReadOptions& options)
      : in_(in), path_(path), file_size_(file_size), options_(options), header_(in, path) {}

  StatusOr<Volume> Read();

 private:
  // The version and title lines, ASCII or BINARY, DATASET STRUCTURED_POINTS.
  Status ReadPreamble();
  // Geometry lines, in any order, until POINT_DATA: the empty volume.
  Status ReadGeometry();
  Status ReadGeometryLine(const std::string& key, bool* have_dims, std::array<double, 3>* spacing,
                          std::array<double, 3>* origin, uint64_t* point_count, bool* have_points);
  // One attribute record of the point data (w_, its first line); true when
  // it was the array read into the volume.
  StatusOr<bool> ReadRecord(const std::string& key);
  StatusOr<bool> ReadScalars();
  // VECTORS, NORMALS, TENSORS, TENSORS6, TEXTURE_COORDINATES.
  Status ReadTuples(const std::string& key);
  StatusOr<bool> ReadField();
  // The records ended without the array read: the fallback, or why not.
  StatusOr<Volume> Finish();

  // Non-blank lines from here on.
  bool Next(std::vector<std::string>* words);
  std::string Where() const { return path_ + ": line " + std::to_string(header_.line_number()); }
  std::string Quoted() const { return " '" + Printable(line_) + "'"; }
  Status Ended(const std::string& expected) const;
  Status CountOf(const std::string& s, uint64_t* n) const;
  // INFORMATION / COMPONENT_NAMES lines, to a blank line.
  void SkipMetadata();
  // Whether the array `name` is the one to read (a one-component array).
  StatusOr<bool> Choose(const std::string& name, uint64_t ncomp, bool is_scalars);
  // Reads (take) or reads past n values of type_name at the stream's position.
  Status Data(bool take, const std::string& type_name, uint64_t n);

  std::ifstream& in_;
  const std::string& path_;
  const uint64_t file_size_;
  const VolumeReadOptions& options_;
  HeaderReader header_;
  std::string line_;            // the last line read
  Status status_;               // the header reader's
  std::vector<std::string> w_;  // the words of the last non-blank line
  bool binary_ = false;
  uint64_t dims_[3] = {0, 0, 0};
  size_t voxels_ = 0;
  Volume volume_;
  std::vector<std::string> names_;  // the point arrays seen
  bool fallback_ = false;           // the first one-component array, for a file without SCALARS
  std::vector<std::string> fallbacks_;  // the one-component point arrays that could be it
  std::streampos fallback_pos_;
  std::string fallback_type_;
};

StatusOr<Volume> LegacyReader::Read() {
  VOPT_RETURN_IF_ERROR(ReadPreamble());
  VOPT_RETURN_IF_ERROR(ReadGeometry());
  // The attribute records of the point data.
  while (Next(&w_)) {
    const std::string key = Upper(w_[0]);
    if (key == "CELL_DATA" || key == "POINT_DATA") break;  // cell arrays are not volumes
    VOPT_ASSIGN_OR_RETURN(const bool taken, ReadRecord(key));
    if (taken) return std::move(volume_);
  }
  return Finish();
}

bool LegacyReader::Next(std::vector<std::string>* words) {
  while (header_.Next(&line_, &status_)) {
    *words = SplitWords(line_);
    if (!words->empty()) return true;
  }
  return false;
}

Status LegacyReader::Ended(const std::string& expected) const {
  if (!status_.ok()) return status_;
  return InvalidArgument(path_ + ": vtk header ends early: expected " + expected);
}

Status LegacyReader::CountOf(const std::string& s, uint64_t* n) const {
  if (!ParseU64(s, n) || *n == 0 || *n > 1 << 20) {
    return InvalidArgument(Where() + Quoted() + " malformed: '" + Printable(s) +
                           "' is not a count");
  }
  return Status::Ok();
}

void LegacyReader::SkipMetadata() {
  while (header_.Next(&line_, &status_) && !Trim(line_).empty()) {
  }
}

StatusOr<bool> LegacyReader::Choose(const std::string& name, uint64_t ncomp, bool is_scalars) {
  names_.push_back(name);
  const bool wanted = options_.array.empty() ? is_scalars : name == options_.array;
  if (wanted && ncomp != 1) return NotScalarArray(path_, name, ncomp);
  return wanted;
}

Status LegacyReader::Data(bool take, const std::string& type_name, uint64_t n) {
  const VtkType t = LookUpVtkType(type_name);
  const uint64_t left = BytesLeft(in_, file_size_);
  if (take && !t.readable) return UnreadableType(path_, type_name);
  if (!binary_) {
    if (take) return ReadAscii(in_, path_, static_cast<size_t>(n), left, &volume_.data);
    if (Lower(type_name) == "string") {
      return InvalidArgument(Where() +
                             ": a string array cannot be read past: choose an "
                             "array before it");
    }
    return SkipAscii(in_, path_, n);
  }
  if (t.size == 0) {
    return InvalidArgument(Where() + ": type '" + Printable(type_name) +
                           "' cannot be read past in binary: choose an array before it");
  }
  const uint64_t bytes = n * t.size;
  if (left < bytes) {
    return DataLoss(path_ + ": data truncated: header declares " +
                    DimsString(dims_[0], dims_[1], dims_[2]) + " " + Printable(type_name) + " = " +
                    HumanBytes(bytes) + " but only " + HumanBytes(left) + " follow the header");
  }
  if (!take) {
    in_.seekg(static_cast<std::streamoff>(bytes), std::ios::cur);
    return Status::Ok();
  }
  ElementSink sink(t.fmt, static_cast<size_t>(n), &volume_.data);
  return ReadRaw(in_, path_, &sink);
}

Status LegacyReader::ReadPreamble() {
  header_.Next(&line_, &status_);  // "# vtk DataFile Version x.y", already checked
  if (!header_.Next(&line_, &status_)) {
    return status_.ok() ? InvalidArgument(path_ + ": vtk header ends before the title line")
                        : status_;
  }
  if (!Next(&w_)) return Ended("ASCII or BINARY");
  const std::string mode = Upper(w_[0]);
  if (w_.size() != 1 || (mode != "ASCII" && mode != "BINARY")) {
    return InvalidArgument(Where() + Quoted() + " malformed: expected ASCII or BINARY");
  }
  binary_ = mode == "BINARY";
  if (!Next(&w_)) return Ended("DATASET STRUCTURED_POINTS");
  if (Upper(w_[0]) != "DATASET" || w_.size() != 2) {
    return InvalidArgument(Where() + Quoted() + " malformed: expected DATASET <type>");
  }
  if (Upper(w_[1]) != "STRUCTURED_POINTS") {
    return InvalidArgument(Where() + ": dataset type '" + Printable(w_[1]) +
                           "' unsupported: only STRUCTURED_POINTS is read");
  }
  return Status::Ok();
}

Status LegacyReader::ReadGeometry() {
  bool have_dims = false, have_points = false;
  std::array<double, 3> spacing = {1.0, 1.0, 1.0};
  std::array<double, 3> origin = {0.0, 0.0, 0.0};
  uint64_t point_count = 0;
  while (!have_points) {
    if (!Next(&w_)) return Ended("POINT_DATA");
    VOPT_RETURN_IF_ERROR(
        ReadGeometryLine(Upper(w_[0]), &have_dims, &spacing, &origin, &point_count, &have_points));
  }
  if (!have_dims) return InvalidArgument(path_ + ": required DIMENSIONS missing");
  VOPT_RETURN_IF_ERROR(CheckDims(path_, dims_[0], dims_[1], dims_[2], &voxels_));
  VOPT_RETURN_IF_ERROR(CheckSpacing(path_, spacing));
  VOPT_RETURN_IF_ERROR(CheckOrigin(path_, origin));
  if (point_count != voxels_) {
    return InvalidArgument(
        path_ + ": POINT_DATA " + std::to_string(point_count) + " does not match DIMENSIONS " +
        DimsString(dims_[0], dims_[1], dims_[2]) + " = " + std::to_string(voxels_));
  }
  volume_ = EmptyVolume(dims_, spacing, origin);
  return Status::Ok();
}

Status LegacyReader::ReadGeometryLine(const std::string& key, bool* have_dims,
                                      std::array<double, 3>* spacing, std::array<double, 3>* origin,
                                      uint64_t* point_count, bool* have_points) {
  const std::vector<std::string>& w = w_;
  if (key == "DIMENSIONS") {
    if (w.size() != 4)
      return InvalidArgument(Where() + Quoted() + " malformed: expected DIMENSIONS nx ny nz");
    for (int i = 0; i < 3; ++i) {
      if (!ParseU64(w[i + 1], &dims_[i])) {
        return InvalidArgument(Where() + ": dimension '" + Printable(w[i + 1]) +
                               "' is not a non-negative integer");
      }
    }
    *have_dims = true;
  } else if (key == "SPACING" || key == "ASPECT_RATIO" || key == "ORIGIN") {
    if (w.size() != 4)
      return InvalidArgument(Where() + Quoted() + " malformed: expected " + key + " x y z");
    std::array<double, 3>& target = key == "ORIGIN" ? *origin : *spacing;
    for (int i = 0; i < 3; ++i) {
      if (!ParseDouble(w[i + 1], &target[i])) {
        return InvalidArgument(Where() + ": " + Lower(key) + " '" + Printable(w[i + 1]) +
                               "' is not a number");
      }
    }
  } else if (key == "POINT_DATA") {
    if (w.size() != 2 || !ParseU64(w[1], point_count)) {
      return InvalidArgument(Where() + Quoted() + " malformed: expected POINT_DATA n");
    }
    *have_points = true;
  } else if (key == "CELL_DATA") {
    return InvalidArgument(Where() + ": CELL_DATA unsupported: expected POINT_DATA scalars");
  } else {
    return InvalidArgument(Where() + Quoted() +
                           " unknown: expected DIMENSIONS, SPACING, "
                           "ORIGIN or POINT_DATA");
  }
  return Status::Ok();
}

StatusOr<bool> LegacyReader::ReadRecord(const std::string& key) {
  if (key == "SCALARS") return ReadScalars();
  if (key == "VECTORS" || key == "NORMALS" || key == "TENSORS" || key == "TENSORS6" ||
      key == "TEXTURE_COORDINATES") {
    VOPT_RETURN_IF_ERROR(ReadTuples(key));
    return false;
  }
  if (key == "COLOR_SCALARS") {
    uint64_t ncomp = 0;
    if (w_.size() != 3) return InvalidArgument(Where() + Quoted() + " malformed");
    VOPT_RETURN_IF_ERROR(CountOf(w_[2], &ncomp));
    VOPT_ASSIGN_OR_RETURN(bool take, Choose(w_[1], ncomp, false));
    VOPT_RETURN_IF_ERROR(Data(take, binary_ ? "unsigned_char" : "float", voxels_ * ncomp));
    return false;
  }
  if (key == "LOOKUP_TABLE") {
    uint64_t entries = 0;
    if (w_.size() != 3) return InvalidArgument(Where() + Quoted() + " malformed");
    VOPT_RETURN_IF_ERROR(CountOf(w_[2], &entries));
    VOPT_RETURN_IF_ERROR(Data(false, binary_ ? "unsigned_char" : "float", entries * 4));
    return false;
  }
  if (key == "FIELD") return ReadField();
  if (key == "METADATA") {
    SkipMetadata();
    return false;
  }
  return InvalidArgument(Where() + Quoted() +
                         " unknown: expected SCALARS, FIELD, VECTORS, "
                         "NORMALS, TENSORS, COLOR_SCALARS, LOOKUP_TABLE or CELL_DATA");
}

StatusOr<bool> LegacyReader::ReadScalars() {
  const std::vector<std::string>& w = w_;
  if (w.size() < 3 || w.size() > 4) {
    return InvalidArgument(Where() + Quoted() +
                           " malformed: expected SCALARS name type [components]");
  }
  uint64_t ncomp = 1;
  if (w.size() == 4 && !ParseU64(w[3], &ncomp)) {
    return InvalidArgument(Where() + ": scalar components '" + Printable(w[3]) +
                           "' is not a number");
  }
  // LOOKUP_TABLE is optional here: without it the data start at once.
  const std::streampos data_start = in_.tellg();
  Status peek_status;
  std::vector<std::string> peek;
  while (header_.Next(&line_, &peek_status)) {
    peek = SplitWords(line_);
    if (!peek.empty() || binary_) break;
  }
  if (!peek.empty() && Upper(peek[0]) == "LOOKUP_TABLE") {
    if (peek.size() != 2)
      return InvalidArgument(Where() + Quoted() + " malformed: expected LOOKUP_TABLE name");
  } else {
    in_.clear();
    in_.seekg(data_start);
  }
  VOPT_ASSIGN_OR_RETURN(bool take, Choose(w[1], ncomp, true));
  VOPT_RETURN_IF_ERROR(Data(take, w[2], voxels_ * ncomp));
  return take;
}

Status LegacyReader::ReadTuples(const std::string& key) {
  const bool tc = key == "TEXTURE_COORDINATES";
  if (w_.size() != (tc ? 4u : 3u)) {
    return InvalidArgument(Where() + Quoted() + " malformed: expected " + key + " name " +
                           (tc ? "dim " : "") + "type");
  }
  uint64_t ncomp = key == "TENSORS" ? 9 : key == "TENSORS6" ? 6 : 3;
  if (tc) VOPT_RETURN_IF_ERROR(CountOf(w_[2], &ncomp));
  VOPT_ASSIGN_OR_RETURN(bool take, Choose(w_[1], ncomp, false));
  return Data(take, w_.back(), voxels_ * ncomp);
}

StatusOr<bool> LegacyReader::ReadField() {
  uint64_t arrays = 0;
  if (w_.size() != 3)
    return InvalidArgument(Where() + Quoted() + " malformed: expected FIELD name n");
  VOPT_RETURN_IF_ERROR(CountOf(w_[2], &arrays));
  for (uint64_t a = 0; a < arrays; ++a) {
    if (!Next(&w_)) return Ended("FIELD array " + std::to_string(a));
    if (Upper(w_[0]) == "METADATA") {  // belongs to the previous array
      SkipMetadata();
      --a;
      continue;
    }
    uint64_t ncomp = 0, ntuples = 0;
    if (w_.size() != 4 || !ParseU64(w_[1], &ncomp) || !ParseU64(w_[2], &ntuples) || ncomp == 0 ||
        ncomp > (1 << 20) || ntuples > kMaxVoxels) {
      return InvalidArgument(Where() + Quoted() +
                             " malformed: expected 'name components tuples type'");
    }
    const bool point_array = ntuples == voxels_;
    bool take = false;
    if (point_array) {
      VOPT_ASSIGN_OR_RETURN(take, Choose(w_[0], ncomp, false));
      if (!take && ncomp == 1 && options_.array.empty() && LookUpVtkType(w_[3]).readable) fallbacks_.push_back(w_[0]);
      if (!take && !fallback_ && ncomp == 1 && options_.array.empty() &&
          LookUpVtkType(w_[3]).readable) {
        fallback_ = true;
        fallback_pos_ = in_.tellg();
        fallback_type_ = w_[3];
      }
    }
    VOPT_RETURN_IF_ERROR(Data(take, w_[3], ncomp * ntuples));
    if (take) return true;
  }
  return false;
}

StatusOr<Volume> LegacyReader::Finish() {
  VOPT_RETURN_IF_ERROR(status_);
  if (!options_.array.empty()) return UnknownArray(path_, options_.array, names_);
  if (fallback_ && options_.refuse_ambiguous && fallbacks_.size() > 1) {
    return InvalidArgument(path_ + ": " + std::to_string(fallbacks_.size()) + " scalar point arrays and no SCALARS: " +
                           QuotedList(fallbacks_) + "; choose one by name (--array NAME)");
  }
  if (fallback_) {
    in_.clear();
    in_.seekg(fallback_pos_);
    VOPT_RETURN_IF_ERROR(Data(true, fallback_type_, voxels_));
    return std::move(volume_);
  }
  if (names_.empty()) return Ended("SCALARS");
  return InvalidArgument(path_ + ": no one-component point array to read: the file has " +
                         QuotedList(names_));
}

}  // namespace

StatusOr<Volume> ReadVtkLegacy(std::ifstream& in, const std::string& path, uint64_t file_size,
                               const VolumeReadOptions& options) {
  return LegacyReader(in, path, file_size, options).Read();
}

}  // namespace vopt::engine::io_detail
