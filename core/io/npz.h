#pragma once
// NumPy .npz archives: a zip of .npy arrays, the container of the trained model (DESIGN.md §4),
// so that `numpy.load` opens what we write and we open what `numpy.savez` writes.
//
// Supported element types are the little-endian descrs '<f8', '<f4', '<i8', '<i4', '|u1', '|b1'
// and '<U{n}' (fixed-width UCS-4 strings). Arrays are always held in C (row-major) order: a file
// whose header says fortran_order True is transposed to C order on read, so shape and element
// order mean the same thing for every array this module hands out.

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

namespace panoman {

/// Element type of an array, one per supported NPY descr.
enum class DType {
  Float64,  ///< '<f8'
  Float32,  ///< '<f4'
  Int64,    ///< '<i8'
  Int32,    ///< '<i4'
  UInt8,    ///< '|u1'
  Bool,     ///< '|b1', one byte per element, 0 or 1
  Unicode,  ///< '<U{n}', n UCS-4 code units per element, padded with zeros
};

/// NumPy's name of a dtype ("float64", "int32", "bool", ...); for Unicode "unicode".
const char* dtypeName(DType dtype);

/// An n-dimensional array as stored in a .npy file: element type, shape and raw element bytes.
/// Invariant (checked by writeNpz, guaranteed by readNpz and the from* constructors):
/// bytes.size() == size() * itemsize, and itemsize is the dtype's width (4*n for '<U{n}').
struct NpyArray {
  DType dtype = DType::Float64;
  /// Extent of each axis, C order (last axis contiguous); {} for a 0-d array (one element).
  std::vector<std::int64_t> shape;
  /// Bytes per element: 8, 4, 8, 4, 1, 1 or 4*n for Unicode '<U{n}' (n >= 1).
  int itemsize = 8;
  /// Little-endian element data in C order, size() * itemsize bytes.
  std::vector<std::uint8_t> bytes;

  /// Number of elements: the product of shape (1 for a 0-d array, 0 if any axis is 0).
  std::int64_t size() const;

  // Constructors. `values` holds the elements in C order; `shape` gives the axes, and when it
  // is omitted the array is 1-d with values.size() elements. Every axis must be >= 0 and the
  // product of shape must equal values.size(); otherwise they throw panoman::Error.

  static NpyArray fromDoubles(std::span<const double> values, std::vector<std::int64_t> shape);
  static NpyArray fromDoubles(std::span<const double> values);
  static NpyArray fromFloats(std::span<const float> values, std::vector<std::int64_t> shape);
  static NpyArray fromFloats(std::span<const float> values);
  static NpyArray fromInt64(std::span<const std::int64_t> values, std::vector<std::int64_t> shape);
  static NpyArray fromInt64(std::span<const std::int64_t> values);
  static NpyArray fromInt32(std::span<const std::int32_t> values, std::vector<std::int64_t> shape);
  static NpyArray fromInt32(std::span<const std::int32_t> values);
  static NpyArray fromUInt8(std::span<const std::uint8_t> values, std::vector<std::int64_t> shape);
  static NpyArray fromUInt8(std::span<const std::uint8_t> values);
  static NpyArray fromBools(const std::vector<bool>& values, std::vector<std::int64_t> shape);
  static NpyArray fromBools(const std::vector<bool>& values);
  /// `values` are UTF-8 strings (ASCII is the common case); the dtype is '<U{n}' with n the
  /// longest string's length in code points (at least 1). Throws panoman::Error on invalid
  /// UTF-8. Trailing NUL characters do not survive a round trip (NumPy strips them too).
  static NpyArray fromStrings(const std::vector<std::string>& values,
                              std::vector<std::int64_t> shape);
  static NpyArray fromStrings(const std::vector<std::string>& values);

  // 0-d arrays (shape {}), what NumPy writes for np.float64(x), np.array(3), np.str_("v1").

  static NpyArray scalarDouble(double value);
  static NpyArray scalarFloat(float value);
  static NpyArray scalarInt64(std::int64_t value);
  static NpyArray scalarInt32(std::int32_t value);
  static NpyArray scalarBool(bool value);
  static NpyArray scalarString(const std::string& value);

  // Typed copies of the elements in C order. Each requires its own dtype and throws
  // panoman::Error otherwise: there is no silent conversion. To report mismatches with the file
  // and array name, loaders check the array with requireArray first.

  std::vector<double> asDoubles() const;
  std::vector<float> asFloats() const;
  std::vector<std::int64_t> asInt64() const;
  std::vector<std::int32_t> asInt32() const;
  std::vector<std::uint8_t> asUInt8() const;
  std::vector<bool> asBools() const;
  /// Unicode elements as UTF-8, trailing NUL code units removed. Throws on a code unit that is
  /// not a Unicode scalar value (readNpz already rejects such files).
  std::vector<std::string> asStrings() const;

  // The single element of an array that holds exactly one (0-d or any shape of size 1), with
  // the same dtype rule as the vector accessors.

  double asScalarDouble() const;
  float asScalarFloat() const;
  std::int64_t asScalarInt64() const;
  std::int32_t asScalarInt32() const;
  bool asScalarBool() const;
  std::string asScalarString() const;

  /// Every numeric dtype (all but Unicode) converted to double, in C order. Int64 values of
  /// magnitude above 2^53 are rounded to the nearest double. Throws for Unicode.
  std::vector<double> convertToDoubles() const;
};

/// The .npy header (magic, version, length, dict padded so data starts at a multiple of 64 bytes,
/// as numpy.lib.format writes it) of a C-order array of `shape`; for streaming writers.
std::string npyHeaderFor(DType dtype, int itemsize, const std::vector<std::int64_t>& shape);

/// Arrays of one archive, by name: the zip entry name without its ".npy" suffix.
using NpzArchive = std::map<std::string, NpyArray>;

/// Writes `arrays` to the .npz file `path`, one entry "<name>.npy" per array, in NPY format
/// version 1.0 (2.0 only if a header exceeds 65535 bytes), headers padded to 64 bytes like
/// NumPy's.
///
/// Inputs:
///   path      file to create or replace
///   arrays    the arrays; every name must be non-empty and free of NUL characters, and every
///             array must satisfy the NpyArray invariant (bytes.size() == size() * itemsize,
///             itemsize matching dtype, axes >= 0)
///   compress  false: stored entries (numpy.savez); true: deflated (numpy.savez_compressed)
///
/// The write is atomic: the archive goes to a temporary file in path's folder, is flushed to
/// disk and then renamed over `path`. Arrays are validated before anything is written. On any
/// failure this throws panoman::Error naming `path` (and the array, where one is at fault), the
/// temporary file is removed and an existing file at `path` is left untouched. A replaced file
/// keeps its permission bits.
void writeNpz(const std::string& path, const NpzArchive& arrays, bool compress = false);

/// Reads every array of the .npz file `path` (stored or deflated entries, NPY 1.0 or 2.0).
///
/// Throws panoman::Error naming `path`, and the array where one is at fault, if the file cannot
/// be opened, is not a zip or is truncated, holds an entry whose name does not end in ".npy" or
/// two entries of the same name, or if an entry is not a valid .npy of a supported dtype: bad
/// magic, version other than 1.0/2.0, malformed header dictionary, big-endian or unsupported
/// descr, a shape whose byte count overflows or differs from the entry's size in the zip
/// directory or from the bytes actually read, or damaged (CRC) data. Memory grows with the bytes
/// actually read, never with a size that a header or the zip directory claims. Fortran-order
/// arrays are transposed to C order.
NpzArchive readNpz(const std::string& path);

/// readNpz on an .npz file's bytes already in memory (libzip reads them in place); `source`
/// names the input in errors. The same checks, the same result.
NpzArchive parseNpz(std::span<const std::uint8_t> bytes, const std::string& source);

/// Reads a single .npy file (numpy.save's format) with the same checks as an .npz entry: magic,
/// header, dtype, and a data size that matches the file exactly; memory grows with the bytes
/// actually read. Throws panoman::Error naming `path` and the problem.
NpyArray readNpy(const std::string& path);

/// Parses the bytes of one .npy file held in memory, exactly as readNpy parses a file's
/// contents; `source` names the bytes in error messages ("<source>: <problem>").
NpyArray parseNpy(std::span<const std::uint8_t> bytes, const std::string& source);

/// Fetches the array `name` of `archive` and checks its dtype and shape; what loaders call for
/// every array they need.
///
/// Inputs:
///   archive  arrays read from `file`
///   file     how to name the file in messages, normally the path given to readNpz
///   name     array name (entry name without ".npy")
///   dtype    required dtype; for Unicode any width '<U{n}' is accepted
///   shape    required shape, one entry per axis; -1 accepts any extent on that axis;
///            {} requires a 0-d array
/// Returns a reference into `archive`.
/// Throws panoman::Error, e.g. "model.npz: array 'rl_body_mean': expected dtype float32, found
/// int64", if the array is missing or its dtype or shape differ.
const NpyArray& requireArray(const NpzArchive& archive, const std::string& file,
                             const std::string& name, DType dtype,
                             const std::vector<std::int64_t>& shape);

/// Checks that every element of a Float64 or Float32 array is finite; other dtypes always pass.
///
/// Inputs:
///   array  the array to check
///   file   how to name the file in messages
///   name   how to name the array in messages
/// Throws panoman::Error naming file, array and the first non-finite element by flat index and
/// by index tuple, e.g. "model.npz: array 'w': element 5 at (1, 2) is nan".
void requireFinite(const NpyArray& array, const std::string& file, const std::string& name);

}  // namespace panoman
