// PNG through libpng: RGBA8 out, and anything libpng reads converted to
// RGBA8 in (palette, grey, grey+alpha, RGB, 16-bit, interlaced).
//
// libpng reports errors by longjmp. Objects with destructors live outside
// the setjmp scope (in the caller), and the error text is copied into a
// plain char array before the jump.
#include <png.h>

#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "vopt/engine/io.h"

namespace vopt::engine {
namespace {

// Images larger than this are refused (1 GiB of RGBA).
constexpr uint64_t kMaxPixels = uint64_t{1} << 28;

struct ErrorState {
  char message[256] = {};
};

void OnError(png_structp png, png_const_charp msg) {
  auto* state = static_cast<ErrorState*>(png_get_error_ptr(png));
  if (state != nullptr) {
    std::snprintf(state->message, sizeof(state->message), "%s",
                  msg != nullptr ? msg : "unknown libpng error");
  }
  png_longjmp(png, 1);
}

void OnWarning(png_structp, png_const_charp) {}

struct WriteBuffer {
  std::vector<uint8_t>* bytes;
};

void WriteToVector(png_structp png, png_bytep data, png_size_t length) {
  auto* buf = static_cast<WriteBuffer*>(png_get_io_ptr(png));
  buf->bytes->insert(buf->bytes->end(), data, data + length);
}

void FlushNothing(png_structp) {}

Status CheckImage(const Image& image, const std::string& what) {
  if (image.width <= 0 || image.height <= 0) {
    return InvalidArgument(what + "image size " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) + " invalid: must be at least 1x1");
  }
  const uint64_t pixels = static_cast<uint64_t>(image.width) * static_cast<uint64_t>(image.height);
  if (pixels > kMaxPixels) {
    return InvalidArgument(what + "image size " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) + " too large: the limit is 2^28 pixels");
  }
  if (image.rgba.size() != pixels * 4) {
    return InvalidArgument(what + "image " + std::to_string(image.width) + "x" +
                           std::to_string(image.height) + " has " +
                           std::to_string(image.rgba.size()) + " bytes: expected " +
                           std::to_string(pixels * 4) + " (RGBA8)");
  }
  return Status::Ok();
}

// The part between setjmp and the end: no objects with destructors.
bool EncodeInto(const Image& image, std::vector<png_bytep>* rows, WriteBuffer* buf,
                ErrorState* err) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, err, OnError, OnWarning);
  if (png == nullptr) {
    std::snprintf(err->message, sizeof(err->message), "cannot create a libpng write struct");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    std::snprintf(err->message, sizeof(err->message), "cannot create a libpng info struct");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, buf, WriteToVector, FlushNothing);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width),
               static_cast<png_uint_32>(image.height), 8, PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 6);
  png_write_info(png, info);
  png_write_image(png, rows->data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

// Reads the header, sets up the RGBA8 transforms and checks the size;
// then (when image is resized by the caller) the rows.
bool DecodeFrom(FILE* file, Image* image, std::vector<png_bytep>* rows, ErrorState* err) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, err, OnError, OnWarning);
  if (png == nullptr) {
    std::snprintf(err->message, sizeof(err->message), "cannot create a libpng read struct");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    std::snprintf(err->message, sizeof(err->message), "cannot create a libpng info struct");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_init_io(png, file);
  png_set_sig_bytes(png, 8);
  png_set_user_limits(png, 1u << 16, 1u << 16);
  png_read_info(png, info);
  const png_byte colour_type = png_get_color_type(png, info);
  const png_byte bit_depth = png_get_bit_depth(png, info);
  if (colour_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  if (bit_depth == 16) png_set_strip_16(png);
  if (colour_type == PNG_COLOR_TYPE_GRAY || colour_type == PNG_COLOR_TYPE_GRAY_ALPHA) {
    png_set_gray_to_rgb(png);
  }
  if (!(colour_type & PNG_COLOR_MASK_ALPHA) && !png_get_valid(png, info, PNG_INFO_tRNS)) {
    png_set_filler(png, 0xff, PNG_FILLER_AFTER);
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const png_uint_32 width = png_get_image_width(png, info);
  const png_uint_32 height = png_get_image_height(png, info);
  const uint64_t pixels = uint64_t{width} * uint64_t{height};
  if (width == 0 || height == 0 || pixels > kMaxPixels) {
    std::snprintf(err->message, sizeof(err->message), "image size %ux%u unsupported",
                  static_cast<unsigned>(width), static_cast<unsigned>(height));
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  if (png_get_rowbytes(png, info) != static_cast<size_t>(width) * 4) {
    std::snprintf(err->message, sizeof(err->message),
                  "cannot convert to RGBA8 (row of %zu bytes for width %u)",
                  static_cast<size_t>(png_get_rowbytes(png, info)), static_cast<unsigned>(width));
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  // The caller-owned vectors are resized here; a longjmp out of the read
  // below leaves them valid (their destructors run in the caller).
  image->width = static_cast<int>(width);
  image->height = static_cast<int>(height);
  image->rgba.assign(static_cast<size_t>(pixels) * 4, 0);
  rows->resize(height);
  for (png_uint_32 y = 0; y < height; ++y) {
    (*rows)[y] = image->rgba.data() + static_cast<size_t>(y) * width * 4;
  }
  png_read_image(png, rows->data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

}  // namespace

StatusOr<std::vector<uint8_t>> EncodePng(const Image& image) {
  VOPT_RETURN_IF_ERROR(CheckImage(image, "cannot encode png: "));
  std::vector<png_bytep> rows(static_cast<size_t>(image.height));
  for (int y = 0; y < image.height; ++y) {
    // libpng does not write through these.
    rows[static_cast<size_t>(y)] =
        const_cast<png_bytep>(image.rgba.data() + static_cast<size_t>(y) * image.width * 4);
  }
  std::vector<uint8_t> bytes;
  WriteBuffer buf{&bytes};
  ErrorState err;
  if (!EncodeInto(image, &rows, &buf, &err)) {
    return Internal(std::string("cannot encode png: ") + err.message);
  }
  return bytes;
}

Status WritePng(const std::string& path, const Image& image) {
  StatusOr<std::vector<uint8_t>> bytes = EncodePng(image);
  if (!bytes.ok()) return bytes.status().WithContext(path);
  FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    return NotFound(path + ": cannot open for writing: " + std::strerror(errno));
  }
  const size_t written = std::fwrite(bytes->data(), 1, bytes->size(), file);
  const bool closed = std::fclose(file) == 0;
  if (written != bytes->size() || !closed) {
    return DataLoss(path + ": write failed: " + std::strerror(errno));
  }
  return Status::Ok();
}

namespace {

// The rest of a PNG whose signature was read from `file`, which it closes.
StatusOr<Image> DecodeAndClose(FILE* file, const std::string& what) {
  Image image;
  std::vector<png_bytep> rows;
  ErrorState err;
  const bool ok = DecodeFrom(file, &image, &rows, &err);
  std::fclose(file);
  if (!ok) return InvalidArgument(what + ": corrupt png: " + err.message);
  return image;
}

}  // namespace

StatusOr<Image> ReadPng(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return NotFound(path + ": no such file");
  if (std::filesystem::is_directory(path, ec)) {
    return InvalidArgument(path + ": is a directory, not a png file");
  }
  FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    return NotFound(path + ": cannot open for reading: " + std::strerror(errno));
  }
  png_byte sig[8] = {};
  const size_t got = std::fread(sig, 1, sizeof(sig), file);
  if (got != sizeof(sig) || png_sig_cmp(sig, 0, sizeof(sig)) != 0) {
    std::fclose(file);
    return InvalidArgument(path + ": not a png file (bad signature)");
  }
  return DecodeAndClose(file, path);
}

StatusOr<Image> DecodePng(const std::vector<uint8_t>& bytes, const std::string& what) {
  if (bytes.size() < 8 || png_sig_cmp(bytes.data(), 0, 8) != 0) {
    return InvalidArgument(what + ": not a png (bad signature)");
  }
  FILE* file = fmemopen(const_cast<uint8_t*>(bytes.data()), bytes.size(), "rb");
  if (file == nullptr) return Internal(what + ": cannot read the png from memory: " + std::strerror(errno));
  std::fseek(file, 8, SEEK_SET);
  return DecodeAndClose(file, what);
}

}  // namespace vopt::engine
