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

}  // namespace

StatusOr<Volume> ReadVtkLegacy(std::ifstream& in, const std::string& path, uint64_t file_size,
                               const VolumeReadOptions& options) {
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
  auto quoted = [&]() { return " '" + Printable(line) + "'"; };
  auto ended = [&](const std::string& expected) -> Status {
    if (!status.ok()) return status;
    return InvalidArgument(path + ": vtk header ends early: expected " + expected);
  };
  std::vector<std::string> w;
  if (!next(&w)) return ended("ASCII or BINARY");
  const std::string mode = Upper(w[0]);
  if (w.size() != 1 || (mode != "ASCII" && mode != "BINARY")) {
    return InvalidArgument(where() + quoted() + " malformed: expected ASCII or BINARY");
  }
  const bool binary = mode == "BINARY";
  if (!next(&w)) return ended("DATASET STRUCTURED_POINTS");
  if (Upper(w[0]) != "DATASET" || w.size() != 2) {
    return InvalidArgument(where() + quoted() + " malformed: expected DATASET <type>");
  }
  if (Upper(w[1]) != "STRUCTURED_POINTS") {
    return InvalidArgument(where() + ": dataset type '" + Printable(w[1]) +
                           "' unsupported: only STRUCTURED_POINTS is read");
  }
  uint64_t dims[3] = {0, 0, 0};
  bool have_dims = false;
  std::array<double, 3> spacing = {1.0, 1.0, 1.0};
  std::array<double, 3> origin = {0.0, 0.0, 0.0};
  uint64_t point_count = 0;
  bool have_points = false;
  // Geometry lines, in any order, until POINT_DATA.
  while (!have_points) {
    if (!next(&w)) return ended("POINT_DATA");
    const std::string key = Upper(w[0]);
    if (key == "DIMENSIONS") {
      if (w.size() != 4) {
        return InvalidArgument(where() + quoted() + " malformed: expected DIMENSIONS nx ny nz");
      }
      for (int i = 0; i < 3; ++i) {
        if (!ParseU64(w[i + 1], &dims[i])) {
          return InvalidArgument(where() + ": dimension '" + Printable(w[i + 1]) +
                                 "' is not a non-negative integer");
        }
      }
      have_dims = true;
    } else if (key == "SPACING" || key == "ASPECT_RATIO" || key == "ORIGIN") {
      if (w.size() != 4) {
        return InvalidArgument(where() + quoted() + " malformed: expected " + key + " x y z");
      }
      std::array<double, 3>& target = key == "ORIGIN" ? origin : spacing;
      for (int i = 0; i < 3; ++i) {
        if (!ParseDouble(w[i + 1], &target[i])) {
          return InvalidArgument(where() + ": " + Lower(key) + " '" + Printable(w[i + 1]) +
                                 "' is not a number");
        }
      }
    } else if (key == "POINT_DATA") {
      if (w.size() != 2 || !ParseU64(w[1], &point_count)) {
        return InvalidArgument(where() + quoted() + " malformed: expected POINT_DATA n");
      }
      have_points = true;
    } else if (key == "CELL_DATA") {
      return InvalidArgument(where() + ": CELL_DATA unsupported: expected POINT_DATA scalars");
    } else {
      return InvalidArgument(where() + quoted() + " unknown: expected DIMENSIONS, SPACING, "
                             "ORIGIN or POINT_DATA");
    }
  }
  if (!have_dims) return InvalidArgument(path + ": required DIMENSIONS missing");
  size_t voxels = 0;
  VOPT_RETURN_IF_ERROR(CheckDims(path, dims[0], dims[1], dims[2], &voxels));
  VOPT_RETURN_IF_ERROR(CheckSpacing(path, spacing));
  VOPT_RETURN_IF_ERROR(CheckOrigin(path, origin));
  if (point_count != voxels) {
    return InvalidArgument(path + ": POINT_DATA " + std::to_string(point_count) +
                           " does not match DIMENSIONS " + DimsString(dims[0], dims[1], dims[2]) +
                           " = " + std::to_string(voxels));
  }
  Volume volume = EmptyVolume(dims, spacing, origin);

  // Reads (take) or reads past n values of type_name at the stream's position.
  auto data = [&](bool take, const std::string& type_name, uint64_t n) -> Status {
    const VtkType t = LookUpVtkType(type_name);
    const uint64_t left = BytesLeft(in, file_size);
    if (take && !t.readable) return UnreadableType(path, type_name);
    if (!binary) {
      if (take) return ReadAscii(in, path, static_cast<size_t>(n), left, &volume.data);
      if (Lower(type_name) == "string") {
        return InvalidArgument(where() + ": a string array cannot be read past: choose an "
                               "array before it");
      }
      return SkipAscii(in, path, n);
    }
    if (t.size == 0) {
      return InvalidArgument(where() + ": type '" + Printable(type_name) +
                             "' cannot be read past in binary: choose an array before it");
    }
    const uint64_t bytes = n * t.size;
    if (left < bytes) {
      return DataLoss(path + ": data truncated: header declares " +
                      DimsString(dims[0], dims[1], dims[2]) + " " + Printable(type_name) +
                      " = " + HumanBytes(bytes) + " but only " + HumanBytes(left) +
                      " follow the header");
    }
    if (!take) {
      in.seekg(static_cast<std::streamoff>(bytes), std::ios::cur);
      return Status::Ok();
    }
    ElementSink sink(t.fmt, static_cast<size_t>(n), &volume.data);
    return ReadRaw(in, path, &sink);
  };
  auto count_of = [&](const std::string& s, uint64_t* n) -> Status {
    if (!ParseU64(s, n) || *n == 0 || *n > 1 << 20) {
      return InvalidArgument(where() + quoted() + " malformed: '" + Printable(s) +
                             "' is not a count");
    }
    return Status::Ok();
  };

  // The attribute records of the point data.
  std::vector<std::string> names;
  bool fallback = false;  // the first one-component array, for a file without SCALARS
  std::streampos fallback_pos;
  std::string fallback_type;
  auto choose = [&](const std::string& name, uint64_t ncomp, bool is_scalars) -> StatusOr<bool> {
    names.push_back(name);
    const bool wanted = options.array.empty() ? is_scalars : name == options.array;
    if (wanted && ncomp != 1) return NotScalarArray(path, name, ncomp);
    return wanted;
  };
  while (next(&w)) {
    const std::string key = Upper(w[0]);
    if (key == "SCALARS") {
      if (w.size() < 3 || w.size() > 4) {
        return InvalidArgument(where() + quoted() +
                               " malformed: expected SCALARS name type [components]");
      }
      uint64_t ncomp = 1;
      if (w.size() == 4 && !ParseU64(w[3], &ncomp)) {
        return InvalidArgument(where() + ": scalar components '" + Printable(w[3]) +
                               "' is not a number");
      }
      // LOOKUP_TABLE is optional here: without it the data start at once.
      const std::streampos data_start = in.tellg();
      Status peek_status;
      std::vector<std::string> peek;
      while (header.Next(&line, &peek_status)) {
        peek = SplitWords(line);
        if (!peek.empty() || binary) break;
      }
      if (!peek.empty() && Upper(peek[0]) == "LOOKUP_TABLE") {
        if (peek.size() != 2) {
          return InvalidArgument(where() + quoted() + " malformed: expected LOOKUP_TABLE name");
        }
      } else {
        in.clear();
        in.seekg(data_start);
      }
      VOPT_ASSIGN_OR_RETURN(bool take, choose(w[1], ncomp, true));
      VOPT_RETURN_IF_ERROR(data(take, w[2], voxels * ncomp));
      if (take) return volume;
    } else if (key == "VECTORS" || key == "NORMALS" || key == "TENSORS" || key == "TENSORS6" ||
               key == "TEXTURE_COORDINATES") {
      const bool tc = key == "TEXTURE_COORDINATES";
      if (w.size() != (tc ? 4u : 3u)) {
        return InvalidArgument(where() + quoted() + " malformed: expected " + key + " name " +
                               (tc ? "dim " : "") + "type");
      }
      uint64_t ncomp = key == "TENSORS" ? 9 : key == "TENSORS6" ? 6 : 3;
      if (tc) VOPT_RETURN_IF_ERROR(count_of(w[2], &ncomp));
      VOPT_ASSIGN_OR_RETURN(bool take, choose(w[1], ncomp, false));
      VOPT_RETURN_IF_ERROR(data(take, w.back(), voxels * ncomp));
    } else if (key == "COLOR_SCALARS") {
      uint64_t ncomp = 0;
      if (w.size() != 3) return InvalidArgument(where() + quoted() + " malformed");
      VOPT_RETURN_IF_ERROR(count_of(w[2], &ncomp));
      VOPT_ASSIGN_OR_RETURN(bool take, choose(w[1], ncomp, false));
      VOPT_RETURN_IF_ERROR(data(take, binary ? "unsigned_char" : "float", voxels * ncomp));
    } else if (key == "LOOKUP_TABLE") {
      uint64_t entries = 0;
      if (w.size() != 3) return InvalidArgument(where() + quoted() + " malformed");
      VOPT_RETURN_IF_ERROR(count_of(w[2], &entries));
      VOPT_RETURN_IF_ERROR(data(false, binary ? "unsigned_char" : "float", entries * 4));
    } else if (key == "FIELD") {
      uint64_t arrays = 0;
      if (w.size() != 3) {
        return InvalidArgument(where() + quoted() + " malformed: expected FIELD name n");
      }
      VOPT_RETURN_IF_ERROR(count_of(w[2], &arrays));
      for (uint64_t a = 0; a < arrays; ++a) {
        if (!next(&w)) return ended("FIELD array " + std::to_string(a));
        if (Upper(w[0]) == "METADATA") {  // belongs to the previous array
          while (header.Next(&line, &status) && !Trim(line).empty()) {
          }
          --a;
          continue;
        }
        uint64_t ncomp = 0, ntuples = 0;
        if (w.size() != 4 || !ParseU64(w[1], &ncomp) || !ParseU64(w[2], &ntuples) ||
            ncomp == 0 || ncomp > (1 << 20) || ntuples > kMaxVoxels) {
          return InvalidArgument(where() + quoted() +
                                 " malformed: expected 'name components tuples type'");
        }
        const bool point_array = ntuples == voxels;
        bool take = false;
        if (point_array) {
          VOPT_ASSIGN_OR_RETURN(take, choose(w[0], ncomp, false));
          if (!take && !fallback && ncomp == 1 && options.array.empty() &&
              LookUpVtkType(w[3]).readable) {
            fallback = true;
            fallback_pos = in.tellg();
            fallback_type = w[3];
          }
        }
        VOPT_RETURN_IF_ERROR(data(take, w[3], ncomp * ntuples));
        if (take) return volume;
      }
    } else if (key == "METADATA") {
      // INFORMATION / COMPONENT_NAMES lines, to a blank line.
      while (header.Next(&line, &status) && !Trim(line).empty()) {
      }
    } else if (key == "CELL_DATA" || key == "POINT_DATA") {
      break;  // cell arrays are not volumes
    } else {
      return InvalidArgument(where() + quoted() + " unknown: expected SCALARS, FIELD, VECTORS, "
                             "NORMALS, TENSORS, COLOR_SCALARS, LOOKUP_TABLE or CELL_DATA");
    }
  }
  VOPT_RETURN_IF_ERROR(status);
  if (!options.array.empty()) return UnknownArray(path, options.array, names);
  if (fallback) {
    in.clear();
    in.seekg(fallback_pos);
    VOPT_RETURN_IF_ERROR(data(true, fallback_type, voxels));
    return volume;
  }
  if (names.empty()) return ended("SCALARS");
  return InvalidArgument(path + ": no one-component point array to read: the file has " +
                         QuotedList(names));
}

}  // namespace vopt::engine::io_detail
