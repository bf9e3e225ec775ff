#include "core/io/npz.h"

#include "core/io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zip.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string_view>
#include <type_traits>
#include <utility>

#include "core/base/error.h"
#include "core/base/message_text.h"

// NPY stores little-endian data and NpyArray::bytes holds it as-is; typed access is a memcpy.
static_assert(std::endian::native == std::endian::little, "npz.cpp assumes a little-endian host");

namespace panoman {
namespace {

namespace fs = std::filesystem;

constexpr char kMagic[] = "\x93NUMPY";
constexpr std::size_t kMagicSize = 6;
// Largest header we accept; NumPy itself refuses headers above 10000 bytes by default.
constexpr std::uint64_t kMaxHeaderBytes = 1u << 20;
// Largest n of '<U{n}' we accept, so that 4*n fits an int comfortably.
constexpr std::int64_t kMaxUnicodeChars = std::int64_t{1} << 28;
// NumPy's NPY_MAXDIMS (64 since NumPy 2; 32 before).
constexpr std::size_t kMaxDims = 64;

std::string hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%X", v);
  return buf;
}

/// A name from the file (zip entry, array) for a one-line message (core/base/error.h messageText).
std::string quoted(const std::string& name) {
  // Appended, not "'" + messageText(name): g++ 12 warns (-Wrestrict, falsely) on that form.
  std::string out(1, '\'');
  out += messageText(name);
  out += '\'';
  return out;
}

std::string arrayContext(const std::string& file, const std::string& name) {
  return file + ": array " + quoted(name) + ": ";
}

/// Python tuple syntax: "()", "(5,)", "(2, 3)"; with `wildcards`, -1 prints as "any".
std::string shapeString(const std::vector<std::int64_t>& shape, bool wildcards = false) {
  std::string s = "(";
  for (std::size_t i = 0; i < shape.size(); ++i) {
    if (i > 0) s += ", ";
    s += wildcards && shape[i] < 0 ? std::string("any") : std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

/// Fixed element width of a dtype; 0 for Unicode, whose width is 4*n.
int fixedItemsize(DType dtype) {
  switch (dtype) {
    case DType::Float64:
    case DType::Int64:
      return 8;
    case DType::Float32:
    case DType::Int32:
      return 4;
    case DType::UInt8:
    case DType::Bool:
      return 1;
    case DType::Unicode:
      return 0;
  }
  return 0;
}

std::string descrOf(DType dtype, int itemsize) {
  switch (dtype) {
    case DType::Float64:
      return "<f8";
    case DType::Float32:
      return "<f4";
    case DType::Int64:
      return "<i8";
    case DType::Int32:
      return "<i4";
    case DType::UInt8:
      return "|u1";
    case DType::Bool:
      return "|b1";
    case DType::Unicode:
      return "<U" + std::to_string(itemsize / 4);
  }
  return "?";
}

/// For messages: "float64", or "unicode (<U7)" when the width is known.
std::string dtypeLabel(DType dtype, int itemsize) {
  if (dtype == DType::Unicode && itemsize > 0) {
    return std::string(dtypeName(dtype)) + " (" + descrOf(dtype, itemsize) + ")";
  }
  return dtypeName(dtype);
}

/// Product of the axes, or nullopt if an axis is negative or the product exceeds int64.
std::optional<std::int64_t> checkedCount(const std::vector<std::int64_t>& shape) {
  std::int64_t count = 1;
  for (std::int64_t d : shape) {
    if (d < 0) return std::nullopt;
    if (d != 0 && count > std::numeric_limits<std::int64_t>::max() / d) {
      // Overflow unless a later axis is 0, in which case the product is 0.
      if (std::find(shape.begin(), shape.end(), 0) != shape.end()) return 0;
      return std::nullopt;
    }
    count *= d;
  }
  return count;
}

/// count * itemsize, or nullopt on overflow.
std::optional<std::int64_t> checkedBytes(std::int64_t count, int itemsize) {
  if (itemsize > 0 && count > std::numeric_limits<std::int64_t>::max() / itemsize) {
    return std::nullopt;
  }
  return count * itemsize;
}

std::string indexTuple(std::int64_t flat, const std::vector<std::int64_t>& shape) {
  std::vector<std::int64_t> index(shape.size());
  for (std::size_t k = shape.size(); k-- > 0;) {
    index[k] = flat % shape[k];
    flat /= shape[k];
  }
  return shapeString(index);
}

// ---------------------------------------------------------------------------------------------
// UTF-8 <-> code points

bool isScalarValue(std::uint32_t c) { return c < 0xD800 || (c > 0xDFFF && c <= 0x10FFFF); }

void appendUtf8(std::uint32_t c, std::string& out) {
  if (c < 0x80) {
    out += static_cast<char>(c);
  } else if (c < 0x800) {
    out += static_cast<char>(0xC0 | (c >> 6));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else if (c < 0x10000) {
    out += static_cast<char>(0xE0 | (c >> 12));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    out += static_cast<char>(0xF0 | (c >> 18));
    out += static_cast<char>(0x80 | ((c >> 12) & 0x3F));
    out += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    out += static_cast<char>(0x80 | (c & 0x3F));
  }
}

/// Strict decoder: rejects overlong forms, surrogates, values above U+10FFFF and stray bytes.
std::optional<std::vector<std::uint32_t>> decodeUtf8(std::string_view s) {
  std::vector<std::uint32_t> out;
  out.reserve(s.size());
  std::size_t i = 0;
  while (i < s.size()) {
    const auto b0 = static_cast<std::uint8_t>(s[i]);
    std::size_t len = 0;
    std::uint32_t c = 0;
    std::uint32_t min = 0;
    if (b0 < 0x80) {
      len = 1;
      c = b0;
    } else if ((b0 & 0xE0) == 0xC0) {
      len = 2;
      c = b0 & 0x1Fu;
      min = 0x80;
    } else if ((b0 & 0xF0) == 0xE0) {
      len = 3;
      c = b0 & 0x0Fu;
      min = 0x800;
    } else if ((b0 & 0xF8) == 0xF0) {
      len = 4;
      c = b0 & 0x07u;
      min = 0x10000;
    } else {
      return std::nullopt;
    }
    if (i + len > s.size()) return std::nullopt;
    for (std::size_t k = 1; k < len; ++k) {
      const auto b = static_cast<std::uint8_t>(s[i + k]);
      if ((b & 0xC0) != 0x80) return std::nullopt;
      c = (c << 6) | (b & 0x3Fu);
    }
    if (c < min || !isScalarValue(c)) return std::nullopt;
    out.push_back(c);
    i += len;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// NpyArray construction and typed access

std::vector<std::int64_t> checkedShape(const char* who, std::vector<std::int64_t> shape,
                                       std::size_t valueCount) {
  const auto count = checkedCount(shape);
  if (!count) {
    throw Error(std::string(who) + ": invalid shape " + shapeString(shape) +
                " (negative axis or too many elements)");
  }
  if (static_cast<std::uint64_t>(*count) != valueCount) {
    throw Error(std::string(who) + ": shape " + shapeString(shape) + " holds " +
                std::to_string(*count) + " elements but " + std::to_string(valueCount) +
                " values were given");
  }
  return shape;
}

template <class T>
NpyArray makeArray(const char* who, DType dtype, std::span<const T> values,
                   std::vector<std::int64_t> shape) {
  static_assert(std::is_trivially_copyable_v<T>);
  NpyArray a;
  a.dtype = dtype;
  a.shape = checkedShape(who, std::move(shape), values.size());
  a.itemsize = static_cast<int>(sizeof(T));
  a.bytes.resize(values.size_bytes());
  if (!values.empty()) std::memcpy(a.bytes.data(), values.data(), values.size_bytes());
  return a;
}

/// Throws unless `a` has dtype `want` and its bytes match its shape.
void checkAccess(const NpyArray& a, DType want) {
  if (a.dtype != want) {
    throw Error(std::string("array of dtype ") + dtypeLabel(a.dtype, a.itemsize) + " read as " +
                dtypeName(want) + " (no implicit conversion)");
  }
  const int fixed = fixedItemsize(want);
  const bool widthOk = fixed > 0 ? a.itemsize == fixed : a.itemsize > 0 && a.itemsize % 4 == 0;
  const auto count = checkedCount(a.shape);
  const auto bytes = count ? checkedBytes(*count, a.itemsize) : std::nullopt;
  if (!widthOk || !bytes || static_cast<std::uint64_t>(*bytes) != a.bytes.size()) {
    throw Error("array of shape " + shapeString(a.shape) + " and dtype " +
                dtypeLabel(a.dtype, a.itemsize) + " holds " + std::to_string(a.bytes.size()) +
                " bytes, which does not match");
  }
}

template <class T>
std::vector<T> copyAs(const NpyArray& a, DType want) {
  checkAccess(a, want);
  std::vector<T> out(a.bytes.size() / sizeof(T));
  if (!out.empty()) std::memcpy(out.data(), a.bytes.data(), a.bytes.size());
  return out;
}

template <class T>
T single(const NpyArray& a, std::vector<T> values) {
  if (values.size() != 1) {
    throw Error("array of shape " + shapeString(a.shape) + " read as a scalar (it holds " +
                std::to_string(values.size()) + " elements, not 1)");
  }
  return values.front();
}

std::uint32_t codeUnitAt(const NpyArray& a, std::size_t byteOffset) {
  std::uint32_t c = 0;
  std::memcpy(&c, a.bytes.data() + byteOffset, sizeof c);
  return c;
}

// ---------------------------------------------------------------------------------------------
// NPY header parsing: the Python literal dict {'descr': ..., 'fortran_order': ..., 'shape': ...}

/// A problem with one entry; the caller prefixes the file and array name.
struct EntryError {
  std::string message;
};

struct NpyHeader {
  DType dtype = DType::Float64;
  int itemsize = 0;
  bool fortranOrder = false;
  std::vector<std::int64_t> shape;
};

class HeaderParser {
 public:
  explicit HeaderParser(std::string_view text) : text_(text) {}

  NpyHeader parse() {
    std::optional<std::string> descr;
    std::optional<bool> fortran;
    std::optional<std::vector<std::int64_t>> shape;

    skipSpace();
    expect('{', "the header does not start with '{'");
    skipSpace();
    while (!peek('}')) {
      const std::string key = parseString("a quoted key");
      skipSpace();
      expect(':', "expected ':' after key '" + messageText(key) + "'");
      skipSpace();
      if (key == "descr") {
        if (descr) fail("key 'descr' appears twice");
        if (peek('[')) {
          throw EntryError{"unsupported descr: structured dtypes (a list descr) are not supported"};
        }
        descr = parseString("a quoted string as the value of 'descr'");
      } else if (key == "fortran_order") {
        if (fortran) fail("key 'fortran_order' appears twice");
        fortran = parseBool();
      } else if (key == "shape") {
        if (shape) fail("key 'shape' appears twice");
        shape = parseShape();
      } else {
        fail("unexpected key '" + messageText(key) + "'");
      }
      skipSpace();
      if (peek(',')) {
        ++pos_;
        skipSpace();
      } else if (!peek('}')) {
        fail("expected ',' or '}' after the value of '" + key + "'");
      }
    }
    ++pos_;  // '}'
    skipSpace();
    if (pos_ != text_.size()) fail("unexpected text after the closing '}'");
    if (!descr) fail("missing key 'descr'");
    if (!fortran) fail("missing key 'fortran_order'");
    if (!shape) fail("missing key 'shape'");

    NpyHeader h;
    parseDescr(*descr, h);
    h.fortranOrder = *fortran;
    h.shape = std::move(*shape);
    return h;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw EntryError{"malformed NPY header: " + what};
  }

  bool peek(char c) const { return pos_ < text_.size() && text_[pos_] == c; }

  void expect(char c, const std::string& what) {
    if (!peek(c)) fail(what);
    ++pos_;
  }

  void skipSpace() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t' ||
                                   text_[pos_] == '\n' || text_[pos_] == '\r')) {
      ++pos_;
    }
  }

  std::string parseString(const std::string& what) {
    if (!peek('\'') && !peek('"')) fail("expected " + what);
    const char quote = text_[pos_++];
    std::string s;
    while (pos_ < text_.size() && text_[pos_] != quote) {
      if (text_[pos_] == '\\') fail("escape sequences in strings are not supported");
      s += text_[pos_++];
    }
    if (pos_ == text_.size()) fail("unterminated string");
    ++pos_;
    return s;
  }

  bool parseBool() {
    if (text_.substr(pos_, 4) == "True") {
      pos_ += 4;
      return true;
    }
    if (text_.substr(pos_, 5) == "False") {
      pos_ += 5;
      return false;
    }
    fail("the value of 'fortran_order' must be True or False");
  }

  std::int64_t parseAxis() {
    if (peek('-')) fail("the shape has a negative axis");
    if (pos_ >= text_.size() || text_[pos_] < '0' || text_[pos_] > '9') {
      fail("the shape must be a tuple of non-negative integers");
    }
    std::int64_t v = 0;
    while (pos_ < text_.size() && text_[pos_] >= '0' && text_[pos_] <= '9') {
      const int digit = text_[pos_] - '0';
      if (v > (std::numeric_limits<std::int64_t>::max() - digit) / 10) {
        fail("a shape axis does not fit a 64-bit integer");
      }
      v = v * 10 + digit;
      ++pos_;
    }
    if (peek('L')) ++pos_;  // Python 2 long literal, written by old NumPy versions
    return v;
  }

  std::vector<std::int64_t> parseShape() {
    expect('(', "the value of 'shape' must be a tuple");
    std::vector<std::int64_t> shape;
    bool trailingComma = false;
    skipSpace();
    while (!peek(')')) {
      shape.push_back(parseAxis());
      if (shape.size() > kMaxDims) fail("the shape has more than 64 axes");
      skipSpace();
      trailingComma = false;
      if (peek(',')) {
        ++pos_;
        trailingComma = true;
        skipSpace();
      } else if (!peek(')')) {
        fail("expected ',' or ')' in the shape tuple");
      }
    }
    ++pos_;  // ')'
    if (shape.size() == 1 && !trailingComma) {
      fail("the value of 'shape' is not a tuple (a 1-tuple needs a trailing comma)");
    }
    return shape;
  }

  static void parseDescr(const std::string& d, NpyHeader& h) {
    const std::string supported = " (supported: <f8, <f4, <i8, <i4, |u1, |b1, <U{n})";
    if (d.size() < 3) throw EntryError{"unsupported descr '" + messageText(d) + "'" + supported};
    const char order = d[0];
    const std::string code = d.substr(1);
    if (order != '<' && order != '>' && order != '|' && order != '=') {
      throw EntryError{"unsupported descr '" + messageText(d) + "'" + supported};
    }
    const bool oneByte = code == "u1" || code == "b1";
    if (oneByte) {
      h.dtype = code == "u1" ? DType::UInt8 : DType::Bool;
      h.itemsize = 1;
      return;
    }
    if (order == '>') {
      throw EntryError{"big-endian descr '" + messageText(d) +
                       "' is not supported (save it as little-endian, e.g. a.astype('<" +
                       messageText(code) + "'))"};
    }
    if (order != '<') throw EntryError{"unsupported descr '" + messageText(d) + "'" + supported};
    if (code == "f8") {
      h.dtype = DType::Float64;
    } else if (code == "f4") {
      h.dtype = DType::Float32;
    } else if (code == "i8") {
      h.dtype = DType::Int64;
    } else if (code == "i4") {
      h.dtype = DType::Int32;
    } else if (code[0] == 'U' && code.size() > 1 && code.size() <= 10 &&
               std::all_of(code.begin() + 1, code.end(),
                           [](char c) { return c >= '0' && c <= '9'; })) {
      const std::int64_t n = std::stoll(code.substr(1));
      if (n < 1 || n > kMaxUnicodeChars) {
        throw EntryError{"unsupported descr '" + messageText(d) + "' (string width out of range)"};
      }
      h.dtype = DType::Unicode;
      h.itemsize = static_cast<int>(4 * n);
      return;
    } else {
      throw EntryError{"unsupported descr '" + messageText(d) + "'" + supported};
    }
    h.itemsize = fixedItemsize(h.dtype);
  }

  std::string_view text_;
  std::size_t pos_ = 0;
};

/// Reorders Fortran-order element data (first axis contiguous) to C order.
std::vector<std::uint8_t> fortranToC(const std::vector<std::uint8_t>& in,
                                     const std::vector<std::int64_t>& shape, int itemsize) {
  const std::size_t ndim = shape.size();
  if (in.empty() || ndim < 2) return in;
  std::vector<std::uint8_t> out(in.size());
  std::vector<std::int64_t> stride(ndim);  // Fortran strides in elements
  stride[0] = 1;
  for (std::size_t k = 1; k < ndim; ++k) stride[k] = stride[k - 1] * shape[k - 1];
  std::vector<std::int64_t> index(ndim, 0);
  const auto width = static_cast<std::size_t>(itemsize);
  const std::size_t count = in.size() / width;
  std::int64_t source = 0;
  for (std::size_t c = 0; c < count; ++c) {
    std::memcpy(out.data() + c * width, in.data() + static_cast<std::size_t>(source) * width,
                width);
    // Advance the C-order index (last axis fastest), keeping `source` in step.
    for (std::size_t k = ndim; k-- > 0;) {
      if (++index[k] < shape[k]) {
        source += stride[k];
        break;
      }
      source -= stride[k] * (shape[k] - 1);
      index[k] = 0;
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Reading entries through libzip

struct ZipDiscard {
  void operator()(zip_t* z) const { zip_discard(z); }
};
struct ZipFileClose {
  void operator()(zip_file_t* f) const { zip_fclose(f); }
};
using ZipPtr = std::unique_ptr<zip_t, ZipDiscard>;
using ZipFilePtr = std::unique_ptr<zip_file_t, ZipFileClose>;

std::string zipErrorString(int code) {
  zip_error_t e;
  zip_error_init_with_code(&e, code);
  std::string s = zip_error_strerror(&e);
  zip_error_fini(&e);
  return s;
}

/// Reads up to n bytes, looping over short reads; returns the count read (< n only at the end
/// of the entry). Throws EntryError on a read error (damaged data, CRC mismatch).
std::size_t readUpTo(zip_file_t* f, std::uint8_t* out, std::size_t n) {
  std::size_t got = 0;
  while (got < n) {
    const zip_int64_t r = zip_fread(f, out + got, n - got);
    if (r < 0) {
      throw EntryError{std::string("cannot read the entry's data, the archive is damaged (") +
                       zip_file_strerror(f) + ")"};
    }
    if (r == 0) break;
    got += static_cast<std::size_t>(r);
  }
  return got;
}

std::uint64_t readLittleEndian(const std::uint8_t* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t k = n; k-- > 0;) v = (v << 8) | p[k];
  return v;
}

/// Parses one .npy stream of `entrySize` bytes (the zip directory's uncompressed size, or the
/// file size); `readUpTo(out, n)` reads up to n bytes and returns how many it got (0 at the end).
template <class Read>
NpyArray readNpyStream(const Read& readUpTo, std::uint64_t entrySize) {
  std::array<std::uint8_t, 12> prefix{};
  const std::size_t gotMagic = readUpTo(prefix.data(), 8);
  if (gotMagic < kMagicSize || std::memcmp(prefix.data(), kMagic, kMagicSize) != 0) {
    throw EntryError{"bad magic, not an .npy file"};
  }
  if (gotMagic < 8) throw EntryError{"truncated NPY header"};
  const int major = prefix[6];
  const int minor = prefix[7];
  std::size_t lenBytes = 0;
  if (major == 1 && minor == 0) {
    lenBytes = 2;
  } else if (major == 2 && minor == 0) {
    lenBytes = 4;
  } else {
    throw EntryError{"unsupported NPY format version " + std::to_string(major) + "." +
                     std::to_string(minor) + " (supported: 1.0, 2.0)"};
  }
  if (readUpTo(prefix.data() + 8, lenBytes) < lenBytes) {
    throw EntryError{"truncated NPY header"};
  }
  const std::uint64_t prefixSize = 8 + lenBytes;
  const std::uint64_t headerSize = readLittleEndian(prefix.data() + 8, lenBytes);
  if (headerSize > kMaxHeaderBytes) {
    throw EntryError{"NPY header of " + std::to_string(headerSize) +
                     " bytes exceeds the 1 MiB limit"};
  }
  if (prefixSize + headerSize > entrySize) {
    throw EntryError{"NPY header length " + std::to_string(headerSize) +
                     " runs past the end of the entry (" + std::to_string(entrySize) + " bytes)"};
  }
  std::string headerText(headerSize, '\0');
  if (readUpTo(reinterpret_cast<std::uint8_t*>(headerText.data()), headerSize) < headerSize) {
    throw EntryError{"truncated NPY header"};
  }
  const NpyHeader h = HeaderParser(headerText).parse();

  const auto count = checkedCount(h.shape);
  const auto dataSize = count ? checkedBytes(*count, h.itemsize) : std::nullopt;
  if (!dataSize) {
    throw EntryError{"shape " + shapeString(h.shape) + " of " + dtypeLabel(h.dtype, h.itemsize) +
                     " overflows a 64-bit byte count"};
  }
  const std::uint64_t available = entrySize - prefixSize - headerSize;
  if (static_cast<std::uint64_t>(*dataSize) != available) {
    throw EntryError{"shape " + shapeString(h.shape) + " of " + dtypeLabel(h.dtype, h.itemsize) +
                     " needs " + std::to_string(*dataSize) + " bytes of data but the entry holds " +
                     std::to_string(available)};
  }

  NpyArray a;
  a.dtype = h.dtype;
  a.itemsize = h.itemsize;
  a.shape = h.shape;
  // Grow with the bytes actually delivered rather than trusting the directory's size.
  const auto want = static_cast<std::uint64_t>(*dataSize);
  constexpr std::uint64_t kChunk = std::uint64_t{1} << 24;
  a.bytes.reserve(static_cast<std::size_t>(std::min(want, kChunk)));
  std::uint64_t got = 0;
  while (got < want) {
    const std::uint64_t step = std::min(kChunk, want - got);
    a.bytes.resize(static_cast<std::size_t>(got + step));
    const std::size_t r = readUpTo(a.bytes.data() + got, static_cast<std::size_t>(step));
    got += r;
    if (r < step) break;
  }
  if (got < want) {
    throw EntryError{"entry data is truncated (read " + std::to_string(got) + " of " +
                     std::to_string(want) + " bytes)"};
  }
  std::uint8_t extra = 0;
  if (readUpTo(&extra, 1) != 0) {  // for zip entries also makes libzip verify the CRC
    throw EntryError{"entry holds more data than its zip directory size"};
  }

  if (h.fortranOrder) a.bytes = fortranToC(a.bytes, a.shape, a.itemsize);
  if (a.dtype == DType::Unicode) {
    for (std::size_t off = 0; off < a.bytes.size(); off += 4) {
      const std::uint32_t c = codeUnitAt(a, off);
      if (!isScalarValue(c)) {
        throw EntryError{"element " + std::to_string(off / static_cast<std::size_t>(a.itemsize)) +
                         " holds an invalid Unicode code point " + hex(c)};
      }
    }
  }
  return a;
}

// ---------------------------------------------------------------------------------------------
// Writing

/// Throws unless the array can be written as `name` into `path`.
void validateForWrite(const std::string& path, const std::string& name, const NpyArray& a) {
  if (name.empty()) throw Error(path + ": cannot write an array with an empty name");
  if (name.find('\0') != std::string::npos) {
    throw Error(path + ": array name " + quoted(name) + " contains a NUL character");
  }
  const std::string ctx = arrayContext(path, name);
  const int fixed = fixedItemsize(a.dtype);
  if (fixed > 0 ? a.itemsize != fixed : (a.itemsize <= 0 || a.itemsize % 4 != 0)) {
    throw Error(ctx + "itemsize " + std::to_string(a.itemsize) + " does not fit dtype " +
                dtypeName(a.dtype));
  }
  if (a.dtype == DType::Unicode && a.itemsize / 4 > kMaxUnicodeChars) {
    throw Error(ctx + "string width " + std::to_string(a.itemsize / 4) + " is too large");
  }
  if (a.shape.size() > kMaxDims) throw Error(ctx + "more than 64 axes");
  const auto count = checkedCount(a.shape);
  const auto bytes = count ? checkedBytes(*count, a.itemsize) : std::nullopt;
  if (!bytes) {
    throw Error(ctx + "invalid shape " + shapeString(a.shape) +
                " (negative axis or byte count overflow)");
  }
  if (static_cast<std::uint64_t>(*bytes) != a.bytes.size()) {
    throw Error(ctx + "holds " + std::to_string(a.bytes.size()) + " bytes but shape " +
                shapeString(a.shape) + " of " + dtypeLabel(a.dtype, a.itemsize) + " needs " +
                std::to_string(*bytes));
  }
}

std::string npyHeader(const NpyArray& a) { return npyHeaderFor(a.dtype, a.itemsize, a.shape); }

}  // namespace

std::string npyHeaderFor(DType dtype, int itemsize, const std::vector<std::int64_t>& shape) {
  std::string dict = "{'descr': '" + descrOf(dtype, itemsize) +
                     "', 'fortran_order': False, 'shape': " + shapeString(shape) + ", }";
  for (std::size_t prefix : {std::size_t{10}, std::size_t{12}}) {
    const std::size_t unpadded = prefix + dict.size() + 1;
    const std::size_t headerSize = dict.size() + (64 - unpadded % 64) % 64 + 1;
    if (prefix == 10 && headerSize > 0xFFFF) continue;
    std::string out(kMagic, kMagicSize);
    out += static_cast<char>(prefix == 10 ? 1 : 2);
    out += '\0';
    for (std::size_t k = 0; k < prefix - 8; ++k) {
      out += static_cast<char>((headerSize >> (8 * k)) & 0xFF);
    }
    out += dict;
    out.append(headerSize - dict.size() - 1, ' ');
    out += '\n';
    return out;
  }
  return {};  // unreachable: a 2.0 header holds 4 GiB
}

namespace {

/// Removes a file on scope exit unless released.
class TempFile {
 public:
  explicit TempFile(std::string path) : path_(std::move(path)) {}
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    if (!path_.empty()) ::unlink(path_.c_str());
  }
  const std::string& path() const { return path_; }
  void release() { path_.clear(); }

 private:
  std::string path_;
};

std::string temporaryPathFor(const std::string& path) {
  std::random_device rd;
  const std::uint64_t r = (std::uint64_t{rd()} << 32) ^ rd();
  char suffix[17];
  std::snprintf(suffix, sizeof suffix, "%016llx", static_cast<unsigned long long>(r));
  return path + ".tmp-" + std::to_string(::getpid()) + "-" + suffix;
}

std::string systemError() { return std::strerror(errno); }

void writeEmptyZip(const std::string& path, const std::string& tmp) {
  // End of central directory record of an archive with no entries.
  std::array<char, 22> eocd{'P', 'K', 5, 6};
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) throw Error(path + ": cannot write (" + systemError() + ")");
  const bool ok = ::write(fd, eocd.data(), eocd.size()) == static_cast<ssize_t>(eocd.size());
  const std::string err = ok ? "" : systemError();
  ::close(fd);
  if (!ok) throw Error(path + ": cannot write (" + err + ")");
}

void writeZip(const std::string& path, const std::string& tmp, const NpzArchive& arrays,
              bool compress) {
  std::vector<std::string> headers;
  headers.reserve(arrays.size());
  // libzip reads the buffers only in zip_close, so they live until then.
  std::vector<std::array<zip_buffer_fragment_t, 2>> fragments(arrays.size());

  int code = 0;
  ZipPtr z(zip_open(tmp.c_str(), ZIP_CREATE | ZIP_EXCL, &code));
  if (!z) throw Error(path + ": cannot write (" + zipErrorString(code) + ")");
  std::size_t i = 0;
  for (const auto& [name, a] : arrays) {
    headers.push_back(npyHeader(a));
    auto& frag = fragments[i++];
    std::uint64_t n = 0;
    frag[n++] = {reinterpret_cast<zip_uint8_t*>(headers.back().data()), headers.back().size()};
    if (!a.bytes.empty()) {
      frag[n++] = {const_cast<zip_uint8_t*>(a.bytes.data()), a.bytes.size()};
    }
    zip_source_t* src = zip_source_buffer_fragment(z.get(), frag.data(), n, 0);
    if (!src)
      throw Error(arrayContext(path, name) + "cannot write (" + zip_strerror(z.get()) + ")");
    const zip_int64_t index = zip_file_add(z.get(), (name + ".npy").c_str(), src, ZIP_FL_ENC_UTF_8);
    if (index < 0) {
      zip_source_free(src);
      throw Error(arrayContext(path, name) + "cannot write (" + zip_strerror(z.get()) + ")");
    }
    if (zip_set_file_compression(z.get(), static_cast<zip_uint64_t>(index),
                                 compress ? ZIP_CM_DEFLATE : ZIP_CM_STORE, 0) != 0) {
      throw Error(arrayContext(path, name) + "cannot write (" + zip_strerror(z.get()) + ")");
    }
  }
  if (zip_close(z.get()) != 0) {
    throw Error(path + ": cannot write (" + zip_strerror(z.get()) + ")");
  }
  (void)z.release();  // zip_close freed it
}

void syncFile(const std::string& path, const std::string& file, int flags) {
  const int fd = ::open(file.c_str(), flags | O_CLOEXEC);
  if (fd < 0) throw Error(path + ": cannot write (" + systemError() + ")");
  const bool ok = ::fsync(fd) == 0 || errno == EINVAL;  // EINVAL: no fsync on this fs/dir
  const std::string err = ok ? "" : systemError();
  ::close(fd);
  if (!ok) throw Error(path + ": cannot write (" + err + ")");
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const char* dtypeName(DType dtype) {
  switch (dtype) {
    case DType::Float64:
      return "float64";
    case DType::Float32:
      return "float32";
    case DType::Int64:
      return "int64";
    case DType::Int32:
      return "int32";
    case DType::UInt8:
      return "uint8";
    case DType::Bool:
      return "bool";
    case DType::Unicode:
      return "unicode";
  }
  return "?";
}

std::int64_t NpyArray::size() const {
  std::int64_t n = 1;
  for (std::int64_t d : shape) n *= d;
  return n;
}

NpyArray NpyArray::fromDoubles(std::span<const double> values, std::vector<std::int64_t> shape) {
  return makeArray("NpyArray::fromDoubles", DType::Float64, values, std::move(shape));
}
NpyArray NpyArray::fromDoubles(std::span<const double> values) {
  return fromDoubles(values, {static_cast<std::int64_t>(values.size())});
}
NpyArray NpyArray::fromFloats(std::span<const float> values, std::vector<std::int64_t> shape) {
  return makeArray("NpyArray::fromFloats", DType::Float32, values, std::move(shape));
}
NpyArray NpyArray::fromFloats(std::span<const float> values) {
  return fromFloats(values, {static_cast<std::int64_t>(values.size())});
}
NpyArray NpyArray::fromInt64(std::span<const std::int64_t> values,
                             std::vector<std::int64_t> shape) {
  return makeArray("NpyArray::fromInt64", DType::Int64, values, std::move(shape));
}
NpyArray NpyArray::fromInt64(std::span<const std::int64_t> values) {
  return fromInt64(values, {static_cast<std::int64_t>(values.size())});
}
NpyArray NpyArray::fromInt32(std::span<const std::int32_t> values,
                             std::vector<std::int64_t> shape) {
  return makeArray("NpyArray::fromInt32", DType::Int32, values, std::move(shape));
}
NpyArray NpyArray::fromInt32(std::span<const std::int32_t> values) {
  return fromInt32(values, {static_cast<std::int64_t>(values.size())});
}
NpyArray NpyArray::fromUInt8(std::span<const std::uint8_t> values,
                             std::vector<std::int64_t> shape) {
  return makeArray("NpyArray::fromUInt8", DType::UInt8, values, std::move(shape));
}
NpyArray NpyArray::fromUInt8(std::span<const std::uint8_t> values) {
  return fromUInt8(values, {static_cast<std::int64_t>(values.size())});
}
NpyArray NpyArray::fromBools(const std::vector<bool>& values, std::vector<std::int64_t> shape) {
  std::vector<std::uint8_t> raw(values.begin(), values.end());
  NpyArray a = makeArray<std::uint8_t>("NpyArray::fromBools", DType::Bool, raw, std::move(shape));
  return a;
}
NpyArray NpyArray::fromBools(const std::vector<bool>& values) {
  return fromBools(values, {static_cast<std::int64_t>(values.size())});
}
NpyArray NpyArray::fromStrings(const std::vector<std::string>& values,
                               std::vector<std::int64_t> shape) {
  std::vector<std::vector<std::uint32_t>> decoded;
  decoded.reserve(values.size());
  std::size_t width = 1;
  for (std::size_t i = 0; i < values.size(); ++i) {
    auto codes = decodeUtf8(values[i]);
    if (!codes) {
      throw Error("NpyArray::fromStrings: string " + std::to_string(i) + " is not valid UTF-8");
    }
    width = std::max(width, codes->size());
    decoded.push_back(std::move(*codes));
  }
  if (width > static_cast<std::size_t>(kMaxUnicodeChars)) {
    throw Error("NpyArray::fromStrings: a string of " + std::to_string(width) +
                " characters is too long");
  }
  std::vector<std::uint32_t> units(values.size() * width, 0);
  for (std::size_t i = 0; i < decoded.size(); ++i) {
    std::copy(decoded[i].begin(), decoded[i].end(), units.begin() + i * width);
  }
  NpyArray a;
  a.dtype = DType::Unicode;
  a.shape = checkedShape("NpyArray::fromStrings", std::move(shape), values.size());
  a.itemsize = static_cast<int>(4 * width);
  a.bytes.resize(units.size() * 4);
  if (!units.empty()) std::memcpy(a.bytes.data(), units.data(), a.bytes.size());
  return a;
}
NpyArray NpyArray::fromStrings(const std::vector<std::string>& values) {
  return fromStrings(values, {static_cast<std::int64_t>(values.size())});
}

NpyArray NpyArray::scalarDouble(double value) { return fromDoubles({&value, 1}, {}); }
NpyArray NpyArray::scalarFloat(float value) { return fromFloats({&value, 1}, {}); }
NpyArray NpyArray::scalarInt64(std::int64_t value) { return fromInt64({&value, 1}, {}); }
NpyArray NpyArray::scalarInt32(std::int32_t value) { return fromInt32({&value, 1}, {}); }
NpyArray NpyArray::scalarBool(bool value) { return fromBools({value}, {}); }
NpyArray NpyArray::scalarString(const std::string& value) { return fromStrings({value}, {}); }

std::vector<double> NpyArray::asDoubles() const { return copyAs<double>(*this, DType::Float64); }
std::vector<float> NpyArray::asFloats() const { return copyAs<float>(*this, DType::Float32); }
std::vector<std::int64_t> NpyArray::asInt64() const {
  return copyAs<std::int64_t>(*this, DType::Int64);
}
std::vector<std::int32_t> NpyArray::asInt32() const {
  return copyAs<std::int32_t>(*this, DType::Int32);
}
std::vector<std::uint8_t> NpyArray::asUInt8() const {
  return copyAs<std::uint8_t>(*this, DType::UInt8);
}
std::vector<bool> NpyArray::asBools() const {
  const auto raw = copyAs<std::uint8_t>(*this, DType::Bool);
  std::vector<bool> out(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) out[i] = raw[i] != 0;
  return out;
}
std::vector<std::string> NpyArray::asStrings() const {
  checkAccess(*this, DType::Unicode);
  const auto width = static_cast<std::size_t>(itemsize);
  std::vector<std::string> out;
  out.reserve(bytes.size() / width);
  for (std::size_t start = 0; start < bytes.size(); start += width) {
    std::size_t end = start + width;
    while (end > start && codeUnitAt(*this, end - 4) == 0) end -= 4;
    std::string s;
    for (std::size_t off = start; off < end; off += 4) {
      const std::uint32_t c = codeUnitAt(*this, off);
      if (!isScalarValue(c)) {
        throw Error("unicode array element " + std::to_string(out.size()) +
                    " holds an invalid code point " + hex(c));
      }
      appendUtf8(c, s);
    }
    out.push_back(std::move(s));
  }
  return out;
}

double NpyArray::asScalarDouble() const { return single(*this, asDoubles()); }
float NpyArray::asScalarFloat() const { return single(*this, asFloats()); }
std::int64_t NpyArray::asScalarInt64() const { return single(*this, asInt64()); }
std::int32_t NpyArray::asScalarInt32() const { return single(*this, asInt32()); }
bool NpyArray::asScalarBool() const {
  const auto v = asBools();
  return single(*this, std::vector<char>(v.begin(), v.end())) != 0;
}
std::string NpyArray::asScalarString() const { return single(*this, asStrings()); }

std::vector<double> NpyArray::convertToDoubles() const {
  auto convert = [](const auto& values) {
    return std::vector<double>(values.begin(), values.end());
  };
  switch (dtype) {
    case DType::Float64:
      return asDoubles();
    case DType::Float32:
      return convert(asFloats());
    case DType::Int64: {
      const auto v = asInt64();
      std::vector<double> out(v.size());
      for (std::size_t i = 0; i < v.size(); ++i) out[i] = static_cast<double>(v[i]);
      return out;
    }
    case DType::Int32:
      return convert(asInt32());
    case DType::UInt8:
      return convert(asUInt8());
    case DType::Bool: {
      const auto v = asBools();
      std::vector<double> out(v.size());
      for (std::size_t i = 0; i < v.size(); ++i) out[i] = v[i] ? 1.0 : 0.0;
      return out;
    }
    case DType::Unicode:
      break;
  }
  throw Error("array of dtype " + dtypeLabel(dtype, itemsize) + " cannot be converted to float64");
}

// ---------------------------------------------------------------------------------------------

void writeNpz(const std::string& path, const NpzArchive& arrays, bool compress) {
  for (const auto& [name, a] : arrays) validateForWrite(path, name, a);

  TempFile tmp(temporaryPathFor(path));
  if (arrays.empty()) {
    writeEmptyZip(path, tmp.path());  // libzip writes no file for an archive without entries
  } else {
    writeZip(path, tmp.path(), arrays, compress);
  }
  syncFile(path, tmp.path(), O_RDONLY);
  {
    struct stat written {};
    if (::stat(tmp.path().c_str(), &written) == 0 &&
        injectedWriteFault(path, static_cast<long long>(written.st_size)))
      throw Error(path + ": not written: write failed (" + std::strerror(ENOSPC) +
                  "); the previous file is unchanged");
  }

  struct stat old {};
  if (::stat(path.c_str(), &old) == 0 && S_ISREG(old.st_mode)) {
    ::chmod(tmp.path().c_str(), old.st_mode & 07777);
  }
  if (std::rename(tmp.path().c_str(), path.c_str()) != 0) {
    throw Error(path + ": cannot replace the file (" + systemError() + ")");
  }
  tmp.release();
  // Make the rename itself durable; a failure here leaves a complete file, so it is not fatal.
  fs::path folder = fs::path(path).parent_path();
  if (folder.empty()) folder = ".";
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

namespace {

/// Size of the regular file `path`; throws naming it when it is missing or a folder.
std::uintmax_t existingFileSize(const std::string& path, const char* kind, std::error_code& ec) {
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) {
    throw Error(path + ": cannot open (" + (ec ? ec.message() : "file not found") + ")");
  }
  if (fs::is_directory(status)) throw Error(path + ": is a folder, not an " + kind + " file");
  return fs::file_size(path, ec);
}

}  // namespace

namespace {

/// The entries of the open archive `z` (of `fileSize` bytes), named `path` in errors.
NpzArchive readEntries(zip_t* zip, const std::string& path, std::uintmax_t fileSize);

}  // namespace

NpzArchive readNpz(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t fileSize = existingFileSize(path, ".npz", ec);
  // 22 bytes is the end-of-central-directory record alone; libzip would open an empty file as
  // an empty archive.
  if (ec || fileSize < 22) throw Error(path + ": truncated or not a zip archive");

  int code = 0;
  ZipPtr z(zip_open(path.c_str(), ZIP_RDONLY, &code));
  if (!z) {
    if (code == ZIP_ER_NOZIP || code == ZIP_ER_INCONS || code == ZIP_ER_EOF ||
        code == ZIP_ER_SEEK || code == ZIP_ER_MULTIDISK) {
      throw Error(path + ": truncated or not a zip archive");
    }
    throw Error(path + ": cannot open (" + zipErrorString(code) + ")");
  }
  return readEntries(z.get(), path, fileSize);
}

NpzArchive parseNpz(std::span<const std::uint8_t> bytes, const std::string& source) {
  if (bytes.size() < 22) throw Error(source + ": truncated or not a zip archive");
  zip_error_t error;
  zip_error_init(&error);
  zip_source_t* src = zip_source_buffer_create(bytes.data(), bytes.size(), 0, &error);
  if (src == nullptr) {
    const std::string why = zip_error_strerror(&error);
    zip_error_fini(&error);
    throw Error(source + ": cannot open (" + why + ")");
  }
  ZipPtr z(zip_open_from_source(src, ZIP_RDONLY, &error));
  if (!z) {
    zip_source_free(src);  // zip_open_from_source keeps it only on success
    const int code = zip_error_code_zip(&error);
    const std::string why = zip_error_strerror(&error);
    zip_error_fini(&error);
    if (code == ZIP_ER_NOZIP || code == ZIP_ER_INCONS || code == ZIP_ER_EOF ||
        code == ZIP_ER_SEEK || code == ZIP_ER_MULTIDISK) {
      throw Error(source + ": truncated or not a zip archive");
    }
    throw Error(source + ": cannot open (" + why + ")");
  }
  zip_error_fini(&error);
  return readEntries(z.get(), source, bytes.size());
}

namespace {

NpzArchive readEntries(zip_t* zip, const std::string& path, std::uintmax_t fileSize) {
  NpzArchive out;
  const zip_int64_t entries = zip_get_num_entries(zip, 0);
  for (zip_int64_t i = 0; i < entries; ++i) {
    const auto index = static_cast<zip_uint64_t>(i);
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(zip, index, 0, &st) != 0 || !(st.valid & ZIP_STAT_NAME) ||
        !(st.valid & ZIP_STAT_SIZE) || !(st.valid & ZIP_STAT_COMP_SIZE)) {
      throw Error(path + ": cannot read entry " + std::to_string(i) + " of the zip directory (" +
                  zip_strerror(zip) + ")");
    }
    const std::string entryName = st.name;
    const std::string_view suffix = ".npy";
    if (entryName.size() < suffix.size() || !entryName.ends_with(suffix)) {
      throw Error(path + ": entry " + quoted(entryName) +
                  " is not an .npy array (every entry of an .npz must end in .npy)");
    }
    const std::string name = entryName.substr(0, entryName.size() - suffix.size());
    if (name.empty()) throw Error(path + ": entry '.npy' has an empty array name");
    if (out.contains(name)) throw Error(path + ": array " + quoted(name) + " appears twice");
    if (st.comp_size > fileSize) {
      throw Error(arrayContext(path, name) + "the zip directory claims " +
                  std::to_string(st.comp_size) + " compressed bytes, more than the file holds");
    }
    ZipFilePtr f(zip_fopen_index(zip, index, 0));
    if (!f) {
      throw Error(arrayContext(path, name) + "cannot open the entry (" + zip_strerror(zip) +
                  ")");
    }
    try {
      out.emplace(name, readNpyStream([&](std::uint8_t* p, std::size_t n) {
                    return readUpTo(f.get(), p, n);
                  }, st.size));
    } catch (const EntryError& e) {
      throw Error(arrayContext(path, name) + e.message);
    }
  }
  return out;
}

}  // namespace

NpyArray readNpy(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t fileSize = existingFileSize(path, ".npy", ec);
  if (ec) throw Error(path + ": cannot read its size (" + ec.message() + ")");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw Error(path + ": cannot open (" + std::strerror(errno) + ")");
  try {
    return readNpyStream(
        [&](std::uint8_t* p, std::size_t n) {
          const std::size_t got = std::fread(p, 1, n, f.get());
          if (got < n && std::ferror(f.get())) {
            throw EntryError{std::string("read error (") + std::strerror(errno) + ")"};
          }
          return got;
        },
        static_cast<std::uint64_t>(fileSize));
  } catch (const EntryError& e) {
    throw Error(path + ": " + e.message);
  }
}

NpyArray parseNpy(std::span<const std::uint8_t> bytes, const std::string& source) {
  std::size_t pos = 0;
  try {
    return readNpyStream(
        [&](std::uint8_t* p, std::size_t n) {
          const std::size_t got = std::min(n, bytes.size() - pos);
          if (got > 0) std::memcpy(p, bytes.data() + pos, got);
          pos += got;
          return got;
        },
        static_cast<std::uint64_t>(bytes.size()));
  } catch (const EntryError& e) {
    throw Error(source + ": " + e.message);
  }
}

const NpyArray& requireArray(const NpzArchive& archive, const std::string& file,
                             const std::string& name, DType dtype,
                             const std::vector<std::int64_t>& shape) {
  const auto it = archive.find(name);
  if (it == archive.end()) throw Error(file + ": array " + quoted(name) + " is missing");
  const NpyArray& a = it->second;
  if (a.dtype != dtype) {
    throw Error(arrayContext(file, name) + "expected dtype " + dtypeName(dtype) + ", found " +
                dtypeLabel(a.dtype, a.itemsize));
  }
  bool match = a.shape.size() == shape.size();
  for (std::size_t k = 0; match && k < shape.size(); ++k) {
    match = shape[k] < 0 || shape[k] == a.shape[k];
  }
  if (!match) {
    throw Error(arrayContext(file, name) + "expected shape " + shapeString(shape, true) +
                ", found " + shapeString(a.shape));
  }
  return a;
}

void requireFinite(const NpyArray& array, const std::string& file, const std::string& name) {
  auto check = [&](const auto& values) {
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (std::isfinite(values[i])) continue;
      const std::string what = std::isnan(values[i]) ? "nan" : values[i] > 0 ? "inf" : "-inf";
      const auto flat = static_cast<std::int64_t>(i);
      throw Error(arrayContext(file, name) + "element " + std::to_string(flat) + " at " +
                  indexTuple(flat, array.shape) + " is " + what);
    }
  };
  if (array.dtype == DType::Float64) check(array.asDoubles());
  if (array.dtype == DType::Float32) check(array.asFloats());
}

}  // namespace panoman
