// PNG encoding and decoding with libpng's classic API (see io/png.hpp).
//
// libpng reports errors by longjmp. The functions that call it below hold only plain
// data between setjmp and any libpng call (buffers are malloc'ed, never C++ objects with
// destructors), and hand a reason back as a fixed string (libpng's own message, kept in
// a thread-local buffer); the C++ wrappers throw.
#include "sqgrasp/io/png.hpp"

#include <fcntl.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

#include "sqgrasp/io/file_bytes.hpp"

namespace sqgrasp::io {
namespace {

constexpr std::size_t kMaxPixels = 100'000'000;

struct ByteSink {
  std::string* out;
};

void WriteToString(png_structp png, png_bytep data, png_size_t length) {
  auto* sink = static_cast<ByteSink*>(png_get_io_ptr(png));
  sink->out->append(reinterpret_cast<const char*>(data), length);
}

void FlushNothing(png_structp) {}

// libpng's messages go into a caller's buffer (not to stderr), then back to setjmp.
struct ErrorText {
  char text[160];
};

[[noreturn]] void OnPngError(png_structp png, png_const_charp message) {
  auto* error = static_cast<ErrorText*>(png_get_error_ptr(png));
  std::snprintf(error->text, sizeof(error->text), "%s", message);
  png_longjmp(png, 1);
}

void OnPngWarning(png_structp, png_const_charp) {}

// Encodes rows already laid out as PNG bytes (big-endian samples). Returns nullptr on
// success, else a reason.
const char* EncodeRows(int width, int height, int color_type, int bit_depth,
                       const unsigned char* bytes, std::size_t row_bytes, std::string* out) {
  static thread_local ErrorText error{};
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, &error, OnPngError, OnPngWarning);
  if (png == nullptr) return "libpng: cannot create a write structure";
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return "libpng: cannot create an info structure";
  }
  ByteSink sink{out};
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return error.text;
  }
  png_set_write_fn(png, &sink, WriteToString, FlushNothing);
  // Fixed choices, so the bytes depend on the pixels (and zlib) only.
  png_set_compression_level(png, 6);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB | PNG_FILTER_UP | PNG_FILTER_PAETH);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height),
               bit_depth, color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_BASE,
               PNG_FILTER_TYPE_BASE);
  png_write_info(png, info);
  for (int v = 0; v < height; ++v) {
    png_write_row(png, const_cast<png_bytep>(bytes + static_cast<std::size_t>(v) * row_bytes));
  }
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return nullptr;
}

struct ByteSource {
  const unsigned char* data;
  std::size_t size;
  std::size_t pos;
};

void ReadFromMemory(png_structp png, png_bytep data, png_size_t length) {
  auto* src = static_cast<ByteSource*>(png_get_io_ptr(png));
  if (length > src->size - src->pos) png_error(png, "truncated PNG data");
  std::memcpy(data, src->data + src->pos, length);
  src->pos += length;
}

struct DecodedRaw {
  png_uint_32 width;
  png_uint_32 height;
  int channels;
  int bit_depth;
  unsigned char* bytes;  // malloc'ed, height * row_bytes
  std::size_t row_bytes;
};

const char* DecodeRows(std::string_view in, DecodedRaw* result) {
  result->bytes = nullptr;
  if (in.size() < 8 || png_sig_cmp(reinterpret_cast<png_const_bytep>(in.data()), 0, 8) != 0)
    return "not a PNG file (bad signature)";
  static thread_local ErrorText error{};
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &error, OnPngError, OnPngWarning);
  if (png == nullptr) return "libpng: cannot create a read structure";
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    return "libpng: cannot create an info structure";
  }
  ByteSource src{reinterpret_cast<const unsigned char*>(in.data()), in.size(), 0};
  unsigned char* volatile bytes = nullptr;
  png_bytep* volatile rows = nullptr;
  if (setjmp(png_jmpbuf(png))) {
    std::free(bytes);
    std::free(rows);
    png_destroy_read_struct(&png, &info, nullptr);
    return error.text;
  }
  png_set_read_fn(png, &src, ReadFromMemory);
  png_read_info(png, info);
  const png_uint_32 width = png_get_image_width(png, info);
  const png_uint_32 height = png_get_image_height(png, info);
  if (width == 0 || height == 0 || static_cast<std::size_t>(width) * height > kMaxPixels) {
    png_destroy_read_struct(&png, &info, nullptr);
    return "image size out of range";
  }
  const int color_type = png_get_color_type(png, info);
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (png_get_bit_depth(png, info) < 8) png_set_expand(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const std::size_t row_bytes = png_get_rowbytes(png, info);
  bytes = static_cast<unsigned char*>(std::malloc(row_bytes * height));
  rows = static_cast<png_bytep*>(std::malloc(sizeof(png_bytep) * height));
  if (bytes == nullptr || rows == nullptr) {
    std::free(bytes);
    std::free(rows);
    png_destroy_read_struct(&png, &info, nullptr);
    return "out of memory";
  }
  for (png_uint_32 v = 0; v < height; ++v) rows[v] = bytes + v * row_bytes;
  png_read_image(png, rows);
  png_read_end(png, nullptr);
  result->width = width;
  result->height = height;
  result->channels = png_get_channels(png, info);
  result->bit_depth = png_get_bit_depth(png, info);
  result->bytes = bytes;
  result->row_bytes = row_bytes;
  std::free(rows);
  png_destroy_read_struct(&png, &info, nullptr);
  return nullptr;
}

void CheckSize(int width, int height, std::size_t count, const char* what) {
  if (width <= 0 || height <= 0 || static_cast<std::size_t>(width) * height > kMaxPixels ||
      static_cast<std::size_t>(width) * height != count)
    throw FormatError(std::string("PNG ") + what + ": " + std::to_string(count) +
                      " pixels do not make a " + std::to_string(width) + "x" +
                      std::to_string(height) + " image");
}

}  // namespace

std::string EncodePngRgb(int width, int height, const std::vector<Rgb>& pixels) {
  CheckSize(width, height, pixels.size(), "rgb");
  std::vector<unsigned char> bytes(pixels.size() * 3);
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    bytes[3 * i] = pixels[i].r;
    bytes[3 * i + 1] = pixels[i].g;
    bytes[3 * i + 2] = pixels[i].b;
  }
  std::string out;
  if (const char* e = EncodeRows(width, height, PNG_COLOR_TYPE_RGB, 8, bytes.data(),
                                 static_cast<std::size_t>(width) * 3, &out))
    throw FormatError(std::string("PNG rgb: ") + e);
  return out;
}

std::string EncodePngGray16(int width, int height, const std::vector<std::uint16_t>& pixels) {
  CheckSize(width, height, pixels.size(), "grey16");
  std::vector<unsigned char> bytes(pixels.size() * 2);
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    bytes[2 * i] = static_cast<unsigned char>(pixels[i] >> 8);  // PNG is big-endian
    bytes[2 * i + 1] = static_cast<unsigned char>(pixels[i] & 0xff);
  }
  std::string out;
  if (const char* e = EncodeRows(width, height, PNG_COLOR_TYPE_GRAY, 16, bytes.data(),
                                 static_cast<std::size_t>(width) * 2, &out))
    throw FormatError(std::string("PNG grey16: ") + e);
  return out;
}

void WritePngRgb(const std::string& path, int width, int height, const std::vector<Rgb>& pixels) {
  std::string bytes;
  try {
    bytes = EncodePngRgb(width, height, pixels);
  } catch (const FormatError& e) {
    throw FormatError(path + ": " + e.what());
  }
  internal::WriteFileBytes(path, bytes);
}

void WritePngGray16(const std::string& path, int width, int height,
                    const std::vector<std::uint16_t>& pixels) {
  std::string bytes;
  try {
    bytes = EncodePngGray16(width, height, pixels);
  } catch (const FormatError& e) {
    throw FormatError(path + ": " + e.what());
  }
  internal::WriteFileBytes(path, bytes);
}

namespace {

png_voidp ArenaMalloc(png_structp png, png_alloc_size_t n) {
  return static_cast<PngWriter*>(png_get_mem_ptr(png))->ArenaAlloc(n);
}
void ArenaFree(png_structp, png_voidp) {}  // the arena is reset by the next Encode

void WriteToBuffer(png_structp png, png_bytep data, png_size_t length) {
  if (!static_cast<PngWriter*>(png_get_io_ptr(png))->Append(data, length))
    png_error(png, "output buffer full");
}

// The bytes one RGB image may need beyond its rows (zlib's state and window, libpng's
// structures and row buffers) and the encoded size's bound over the raw rows.
constexpr std::size_t kArenaBase = 1u << 20;

}  // namespace

PngWriter::PngWriter(int max_width, int max_height)
    : max_width_(std::max(max_width, 1)), max_height_(std::max(max_height, 1)) {
  const std::size_t row = static_cast<std::size_t>(max_width_) * 3 + 1;
  arena_capacity_ = kArenaBase + 8 * (row + 64);
  out_capacity_ = row * max_height_ + row * max_height_ / 64 + 65536;
  arena_ = static_cast<unsigned char*>(std::malloc(arena_capacity_));
  out_ = static_cast<unsigned char*>(std::malloc(out_capacity_));
  if (arena_ == nullptr || out_ == nullptr) throw std::bad_alloc();
}

PngWriter::~PngWriter() {
  std::free(arena_);
  std::free(out_);
}

void* PngWriter::ArenaAlloc(std::size_t n) {
  const std::size_t at = (arena_used_ + 15) & ~static_cast<std::size_t>(15);
  if (n > arena_capacity_ || at > arena_capacity_ - n) return nullptr;
  arena_used_ = at + n;
  arena_high_water_ = std::max(arena_high_water_, arena_used_);
  return arena_ + at;
}

bool PngWriter::Append(const unsigned char* data, std::size_t n) {
  if (n > out_capacity_ - out_size_) return false;
  std::memcpy(out_ + out_size_, data, n);
  out_size_ += n;
  return true;
}

Status PngWriter::Encode(int width, int height, const Rgb* pixels) {
  static_assert(sizeof(Rgb) == 3, "Rgb rows are passed to libpng as they are");
  out_size_ = 0;
  arena_used_ = 0;
  if (width <= 0 || height <= 0 || width > max_width_ || height > max_height_) {
    return Status::Error(StatusCode::kInvalidArgument, "PNG: %dx%d outside the writer's %dx%d",
                         width, height, max_width_, max_height_);
  }
  error_[0] = '\0';
  png_structp png = png_create_write_struct_2(PNG_LIBPNG_VER_STRING, error_, OnPngError,
                                              OnPngWarning, this, ArenaMalloc, ArenaFree);
  if (png == nullptr)
    return Status::Error(StatusCode::kCapacityExceeded, "PNG: no write structure");
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    return Status::Error(StatusCode::kCapacityExceeded, "PNG: no info structure");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    out_size_ = 0;
    return Status::Error(StatusCode::kCapacityExceeded, "PNG: %s", error_);
  }
  png_set_write_fn(png, this, WriteToBuffer, FlushNothing);
  // The same fixed choices as EncodeRows, so the bytes are EncodePngRgb's.
  png_set_compression_level(png, 6);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB | PNG_FILTER_UP | PNG_FILTER_PAETH);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_BASE,
               PNG_FILTER_TYPE_BASE);
  png_write_info(png, info);
  const auto* bytes = reinterpret_cast<const unsigned char*>(pixels);
  for (int v = 0; v < height; ++v) {
    png_write_row(png, const_cast<png_bytep>(bytes + static_cast<std::size_t>(v) * width * 3));
  }
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return Status::Ok();
}

Status PngWriter::WriteFile(const char* path, int width, int height, const Rgb* pixels) {
  const Status encoded = Encode(width, height, pixels);
  if (!encoded.ok()) return Status::Error(encoded.code(), "%s: %s", path, encoded.reason());
  const int fd =
      ::open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOCTTY | O_NOFOLLOW, 0644);
  if (fd < 0 && errno == ELOOP) {
    return Status::Error(StatusCode::kNotFound, "%s: a symbolic link, not written through", path);
  }
  if (fd < 0) return Status::Error(StatusCode::kNotFound, "%s: %s", path, std::strerror(errno));
  std::size_t written = 0;
  while (written < out_size_) {
    const ssize_t n = ::write(fd, out_ + written, out_size_ - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = errno;
      ::close(fd);
      return Status::Error(StatusCode::kNotFound, "%s: %s", path, std::strerror(e));
    }
    written += static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0)
    return Status::Error(StatusCode::kNotFound, "%s: %s", path, std::strerror(errno));
  return Status::Ok();
}

PngImage DecodePng(std::string_view bytes, const std::string& name) {
  DecodedRaw raw{};
  if (const char* e = DecodeRows(bytes, &raw)) throw FormatError(name + ": " + e);
  PngImage image;
  image.width = static_cast<int>(raw.width);
  image.height = static_cast<int>(raw.height);
  image.channels = raw.channels;
  image.bit_depth = raw.bit_depth;
  const std::size_t per_row = static_cast<std::size_t>(raw.width) * raw.channels;
  image.samples.resize(per_row * raw.height);
  for (std::size_t v = 0; v < raw.height; ++v) {
    const unsigned char* row = raw.bytes + v * raw.row_bytes;
    for (std::size_t k = 0; k < per_row; ++k) {
      image.samples[v * per_row + k] =
          raw.bit_depth == 16 ? static_cast<std::uint16_t>((row[2 * k] << 8) | row[2 * k + 1])
                              : row[k];
    }
  }
  std::free(raw.bytes);
  return image;
}

PngImage ReadPngFile(const std::string& path) {
  return DecodePng(internal::ReadFileBytes(path), path);
}

}  // namespace sqgrasp::io
