#include "core/io/npz.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "core/base/error.h"
#include "tests/support/process.h"

namespace fs = std::filesystem;
using panoman::DType;
using panoman::NpyArray;
using panoman::NpzArchive;

namespace {

/// A fresh, empty folder for the running test.
fs::path testDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(PANOMAN_TEST_TMP) / "npz" / info->name();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeBytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::vector<std::string> folderListing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

/// Runs f, which must throw panoman::Error, and returns the message.
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const panoman::Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw a non-panoman exception: " << e.what();
    return {};
  }
  ADD_FAILURE() << "did not throw";
  return {};
}

::testing::AssertionResult containsAll(const std::string& message,
                                       std::initializer_list<std::string> parts) {
  if (message.find('\n') != std::string::npos) {
    return ::testing::AssertionFailure() << "message spans lines: " << message;
  }
  for (const auto& p : parts) {
    if (message.find(p) == std::string::npos) {
      return ::testing::AssertionFailure() << "'" << message << "' lacks '" << p << "'";
    }
  }
  return ::testing::AssertionSuccess();
}

// --- Hand-made archives, so broken files can be crafted without going through writeNpz. ------

void put16(std::string& s, std::uint32_t v) {
  s += static_cast<char>(v & 0xFF);
  s += static_cast<char>((v >> 8) & 0xFF);
}
void put32(std::string& s, std::uint32_t v) {
  put16(s, v & 0xFFFF);
  put16(s, v >> 16);
}

std::uint32_t crc32(const std::string& data) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char byte : data) {
    crc ^= byte;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

struct RawEntry {
  std::string name;
  std::string data;
  bool corruptCrc = false;
  std::uint32_t claimedSize = 0;  ///< size written into both headers; 0: the real size
};

/// A zip archive of stored (uncompressed) entries, written field by field.
std::string rawZip(const std::vector<RawEntry>& entries) {
  std::string local;
  std::string central;
  for (const auto& e : entries) {
    const auto offset = static_cast<std::uint32_t>(local.size());
    const std::uint32_t crc = crc32(e.data) ^ (e.corruptCrc ? 1u : 0u);
    const auto size =
        e.claimedSize != 0 ? e.claimedSize : static_cast<std::uint32_t>(e.data.size());
    const auto nameLen = static_cast<std::uint32_t>(e.name.size());
    put32(local, 0x04034b50);
    put16(local, 20);    // version needed
    put16(local, 0);     // flags
    put16(local, 0);     // stored
    put16(local, 0);     // time
    put16(local, 0x21);  // date 1980-01-01
    put32(local, crc);
    put32(local, size);
    put32(local, size);
    put16(local, nameLen);
    put16(local, 0);
    local += e.name + e.data;

    put32(central, 0x02014b50);
    put16(central, 20);  // made by
    put16(central, 20);  // needed
    put16(central, 0);
    put16(central, 0);
    put16(central, 0);
    put16(central, 0x21);
    put32(central, crc);
    put32(central, size);
    put32(central, size);
    put16(central, nameLen);
    put16(central, 0);  // extra
    put16(central, 0);  // comment
    put16(central, 0);  // disk
    put16(central, 0);  // internal attributes
    put32(central, 0);  // external attributes
    put32(central, offset);
    central += e.name;
  }
  std::string out = local + central;
  put32(out, 0x06054b50);
  put16(out, 0);
  put16(out, 0);
  put16(out, static_cast<std::uint32_t>(entries.size()));
  put16(out, static_cast<std::uint32_t>(entries.size()));
  put32(out, static_cast<std::uint32_t>(central.size()));
  put32(out, static_cast<std::uint32_t>(local.size()));
  put16(out, 0);
  return out;
}

/// An .npy file: magic, version, little-endian header length, then `dict` and `data` verbatim.
std::string npyBytes(const std::string& dict, const std::string& data, int major = 1,
                     int minor = 0) {
  std::string out = "\x93NUMPY";
  out += static_cast<char>(major);
  out += static_cast<char>(minor);
  const auto len = static_cast<std::uint32_t>(dict.size());
  if (major == 1) {
    put16(out, len);
  } else {
    put32(out, len);
  }
  return out + dict + data;
}

template <class T>
std::string rawData(const std::vector<T>& values) {
  std::string s(values.size() * sizeof(T), '\0');
  if (!values.empty()) std::memcpy(s.data(), values.data(), s.size());
  return s;
}

/// Writes a one-entry archive holding `npy` as "a.npy" and returns its path.
fs::path oneEntryFile(const fs::path& dir, const std::string& npy, const std::string& file) {
  const fs::path p = dir / file;
  writeBytes(p, rawZip({{"a.npy", npy}}));
  return p;
}

std::string readError(const fs::path& p) {
  return errorOf([&] { panoman::readNpz(p.string()); });
}

// --- NumPy, when it is installed. ------------------------------------------------------------

using panoman::testproc::pythonWithNumpy;
using panoman::testproc::runCommand;
using panoman::testproc::shellQuoted;

/// Elements 0..n-1 of the 3-d test pattern: 100*i + 10*j + k at index (i, j, k).
std::vector<std::int64_t> pattern3d(std::int64_t d0, std::int64_t d1, std::int64_t d2) {
  std::vector<std::int64_t> v;
  for (std::int64_t i = 0; i < d0; ++i)
    for (std::int64_t j = 0; j < d1; ++j)
      for (std::int64_t k = 0; k < d2; ++k) v.push_back(100 * i + 10 * j + k);
  return v;
}

const std::string kUmlautEuroEmoji = "\xC3\xBC\xE2\x82\xAC\xF0\x9F\x98\x80";  // "ü€😀"

NpzArchive everyDType() {
  NpzArchive a;
  std::vector<double> f8(6);
  for (std::size_t i = 0; i < f8.size(); ++i) f8[i] = 0.1 * static_cast<double>(i) - 0.25;
  f8[4] = std::numeric_limits<double>::infinity();
  f8[5] = std::numeric_limits<double>::quiet_NaN();
  a["f8"] = NpyArray::fromDoubles(f8, {2, 3});
  std::vector<float> f4(24);
  for (std::size_t i = 0; i < f4.size(); ++i) f4[i] = static_cast<float>(i) / 7.0f;
  a["f4"] = NpyArray::fromFloats(f4, {2, 3, 4});
  a["i8"] = NpyArray::fromInt64(std::vector<std::int64_t>{
      std::numeric_limits<std::int64_t>::min(), -1, 0, std::numeric_limits<std::int64_t>::max()});
  a["i4"] =
      NpyArray::fromInt32(std::vector<std::int32_t>{std::numeric_limits<std::int32_t>::min(), 7, -7,
                                                    std::numeric_limits<std::int32_t>::max()},
                          {2, 2});
  std::vector<std::uint8_t> u1(256);
  for (std::size_t i = 0; i < u1.size(); ++i) u1[i] = static_cast<std::uint8_t>(i);
  a["u1"] = NpyArray::fromUInt8(u1, {16, 16});
  a["b1"] = NpyArray::fromBools({true, false, false, true, true, false}, {3, 2});
  a["str"] = NpyArray::fromStrings({"alpha", "", "rl_body", kUmlautEuroEmoji}, {2, 2});
  a["scalar_f8"] = NpyArray::scalarDouble(-2.5);
  a["scalar_f4"] = NpyArray::scalarFloat(0.125f);
  a["scalar_i8"] = NpyArray::scalarInt64(std::numeric_limits<std::int64_t>::min());
  a["scalar_i4"] = NpyArray::scalarInt32(-42);
  a["scalar_b1"] = NpyArray::scalarBool(true);
  a["scalar_str"] = NpyArray::scalarString("v1");
  a["empty_1d"] = NpyArray::fromDoubles(std::vector<double>{});
  a["empty_3d"] = NpyArray::fromInt32(std::vector<std::int32_t>{}, {2, 0, 3});
  a["nested/name"] = NpyArray::fromUInt8(std::vector<std::uint8_t>{1, 2, 3});
  return a;
}

}  // namespace

// --- Round trips ------------------------------------------------------------------------------

TEST(Npz, RoundTripsEveryDType) {
  const fs::path dir = testDir();
  const NpzArchive original = everyDType();
  for (bool compress : {false, true}) {
    const fs::path p = dir / (compress ? "deflated.npz" : "stored.npz");
    panoman::writeNpz(p.string(), original, compress);
    const NpzArchive back = panoman::readNpz(p.string());
    ASSERT_EQ(back.size(), original.size());
    for (const auto& [name, a] : original) {
      SCOPED_TRACE(name + (compress ? " deflated" : " stored"));
      ASSERT_TRUE(back.contains(name));
      const NpyArray& b = back.at(name);
      EXPECT_EQ(b.dtype, a.dtype);
      EXPECT_EQ(b.shape, a.shape);
      EXPECT_EQ(b.itemsize, a.itemsize);
      EXPECT_EQ(b.bytes, a.bytes);  // bit-exact, NaN payload included
      EXPECT_EQ(b.size(), a.size());
    }
    EXPECT_EQ(back.at("i8").asInt64(), original.at("i8").asInt64());
    EXPECT_EQ(back.at("str").asStrings(),
              (std::vector<std::string>{"alpha", "", "rl_body", kUmlautEuroEmoji}));
    EXPECT_EQ(back.at("b1").asBools(), original.at("b1").asBools());
    EXPECT_EQ(back.at("scalar_f8").asScalarDouble(), -2.5);
    EXPECT_EQ(back.at("scalar_f4").asScalarFloat(), 0.125f);
    EXPECT_EQ(back.at("scalar_i8").asScalarInt64(), std::numeric_limits<std::int64_t>::min());
    EXPECT_EQ(back.at("scalar_i4").asScalarInt32(), -42);
    EXPECT_TRUE(back.at("scalar_b1").asScalarBool());
    EXPECT_EQ(back.at("scalar_str").asScalarString(), "v1");
    EXPECT_EQ(back.at("scalar_str").shape, std::vector<std::int64_t>{});
    EXPECT_EQ(back.at("empty_3d").size(), 0);
    EXPECT_TRUE(std::isnan(back.at("f8").asDoubles()[5]));
  }
}

TEST(Npz, RoundTripsEmptyArchive) {
  const fs::path p = testDir() / "empty.npz";
  panoman::writeNpz(p.string(), {});
  EXPECT_TRUE(panoman::readNpz(p.string()).empty());
}

TEST(Npz, StringsTakeTheLongestWidth) {
  const NpyArray s = NpyArray::fromStrings({"ab", kUmlautEuroEmoji, "abcd"});
  EXPECT_EQ(s.dtype, DType::Unicode);
  EXPECT_EQ(s.itemsize, 4 * 4);  // "abcd": 4 code points; the emoji string has 3
  EXPECT_EQ(NpyArray::fromStrings({"", ""}).itemsize, 4);  // like NumPy's '<U1'
  EXPECT_TRUE(containsAll(errorOf([] { NpyArray::fromStrings({"ok", "\xC3"}); }), {"UTF-8"}));
}

TEST(Npz, WritesVersion1HeadersPaddedTo64Bytes) {
  const fs::path p = testDir() / "stored.npz";
  panoman::writeNpz(p.string(), everyDType(), /*compress=*/false);
  const std::string file = readBytes(p);
  std::size_t found = 0;
  for (std::size_t at = file.find("\x93NUMPY"); at != std::string::npos;
       at = file.find("\x93NUMPY", at + 1)) {
    ++found;
    ASSERT_LE(at + 10, file.size());
    EXPECT_EQ(file[at + 6], '\x01');
    EXPECT_EQ(file[at + 7], '\x00');
    const std::size_t len =
        static_cast<unsigned char>(file[at + 8]) + 256u * static_cast<unsigned char>(file[at + 9]);
    EXPECT_EQ((10 + len) % 64, 0u);
    ASSERT_LE(at + 10 + len, file.size());
    EXPECT_EQ(file[at + 10], '{');
    EXPECT_EQ(file[at + 10 + len - 1], '\n');
  }
  EXPECT_EQ(found, everyDType().size());  // stored entries appear verbatim, one header each
}

TEST(Npz, CompressedWriteDeflates) {
  const fs::path dir = testDir();
  const NpzArchive a{{"zeros", NpyArray::fromDoubles(std::vector<double>(100000, 0.0))}};
  panoman::writeNpz((dir / "stored.npz").string(), a, false);
  panoman::writeNpz((dir / "deflated.npz").string(), a, true);
  const auto raw = a.at("zeros").bytes.size();
  EXPECT_GT(fs::file_size(dir / "stored.npz"), raw);
  EXPECT_LT(fs::file_size(dir / "deflated.npz"), raw / 10);
  EXPECT_EQ(panoman::readNpz((dir / "deflated.npz").string()).at("zeros").bytes,
            a.at("zeros").bytes);
}

// --- Reading hand-made files -----------------------------------------------------------------

TEST(Npz, ReadsFortranOrderAsCOrder) {
  const fs::path dir = testDir();
  const std::int64_t d0 = 2, d1 = 3, d2 = 4;
  const std::vector<std::int64_t> c = pattern3d(d0, d1, d2);
  std::vector<std::int64_t> f(c.size());
  for (std::int64_t i = 0; i < d0; ++i)
    for (std::int64_t j = 0; j < d1; ++j)
      for (std::int64_t k = 0; k < d2; ++k)
        f[static_cast<std::size_t>(i + d0 * j + d0 * d1 * k)] = 100 * i + 10 * j + k;
  const fs::path p = oneEntryFile(
      dir, npyBytes("{'descr': '<i8', 'fortran_order': True, 'shape': (2, 3, 4), }", rawData(f)),
      "fortran.npz");
  const NpyArray a = panoman::readNpz(p.string()).at("a");
  EXPECT_EQ(a.shape, (std::vector<std::int64_t>{d0, d1, d2}));
  EXPECT_EQ(a.asInt64(), c);
}

TEST(Npz, ReadsVersion2Headers) {
  const fs::path dir = testDir();
  const std::vector<float> v{1.5f, -2.0f, 3.25f};
  const fs::path p = oneEntryFile(
      dir, npyBytes("{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }\n", rawData(v), 2),
      "v2.npz");
  EXPECT_EQ(panoman::readNpz(p.string()).at("a").asFloats(), v);
}

TEST(Npz, ReadsHeaderSpellingVariants) {
  const fs::path dir = testDir();
  const std::vector<std::int32_t> v{4, 5, 6};
  const std::vector<std::string> dicts{
      "{'descr': '<i4', 'fortran_order': False, 'shape': (3,), }",
      "{'descr': '<i4', 'fortran_order': False, 'shape': (3,)}",
      "{\"shape\": (3,), \"descr\": \"<i4\", \"fortran_order\": False}      \n",
      "{'descr':'<i4','fortran_order':False,'shape':(3L,)}",
      "  { 'descr' : '<i4' , 'fortran_order' : False , 'shape' : ( 3 , ) , }  ",
  };
  for (const auto& d : dicts) {
    SCOPED_TRACE(d);
    const fs::path p = oneEntryFile(dir, npyBytes(d, rawData(v)), "variant.npz");
    EXPECT_EQ(panoman::readNpz(p.string()).at("a").asInt32(), v);
  }
  const fs::path p0 = oneEntryFile(
      dir, npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': ()}", rawData<double>({7})),
      "scalar.npz");
  const NpyArray s = panoman::readNpz(p0.string()).at("a");
  EXPECT_TRUE(s.shape.empty());
  EXPECT_EQ(s.asScalarDouble(), 7.0);
}

// --- Rejections ------------------------------------------------------------------------------

TEST(Npz, RejectsMissingFile) {
  const fs::path p = testDir() / "absent.npz";
  EXPECT_TRUE(containsAll(readError(p), {p.string(), "cannot open"}));
}

TEST(Npz, RejectsFileThatIsNotAZip) {
  const fs::path dir = testDir();
  writeBytes(dir / "text.npz", "this is a text file, long enough to pass the size check\n");
  writeBytes(dir / "empty.npz", "");
  EXPECT_TRUE(containsAll(readError(dir / "text.npz"),
                          {(dir / "text.npz").string(), "truncated or not a zip archive"}));
  EXPECT_TRUE(containsAll(readError(dir / "empty.npz"),
                          {(dir / "empty.npz").string(), "truncated or not a zip archive"}));
  EXPECT_TRUE(containsAll(readError(dir), {dir.string(), "folder"}));
}

TEST(Npz, RejectsTruncatedFile) {
  const fs::path dir = testDir();
  for (bool compress : {false, true}) {
    const fs::path whole = dir / "whole.npz";
    panoman::writeNpz(whole.string(), everyDType(), compress);
    const std::string bytes = readBytes(whole);
    const std::size_t n = bytes.size();
    for (std::size_t len :
         {std::size_t{1}, std::size_t{21}, std::size_t{22}, n / 4, n / 2, n - 22, n - 21, n - 1}) {
      SCOPED_TRACE(len);
      const fs::path p = dir / "cut.npz";
      writeBytes(p, bytes.substr(0, len));
      EXPECT_TRUE(containsAll(readError(p), {p.string(), "truncated or not a zip archive"}));
    }
  }
}

TEST(Npz, RejectsEntryNotEndingInNpy) {
  const fs::path dir = testDir();
  const std::string npy =
      npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (), }", rawData<double>({1}));
  writeBytes(dir / "x.npz", rawZip({{"a.npy", npy}, {"notes.txt", "hello"}}));
  EXPECT_TRUE(containsAll(readError(dir / "x.npz"), {"x.npz", "'notes.txt'", ".npy"}));
}

TEST(Npz, RejectsDuplicateNames) {
  const fs::path dir = testDir();
  const std::string npy =
      npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (), }", rawData<double>({1}));
  writeBytes(dir / "x.npz", rawZip({{"w.npy", npy}, {"w.npy", npy}}));
  EXPECT_TRUE(containsAll(readError(dir / "x.npz"), {"x.npz", "'w'", "twice"}));
}

TEST(Npz, RejectsBadMagic) {
  const fs::path dir = testDir();
  std::string npy =
      npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (), }", rawData<double>({1}));
  for (std::size_t at : {std::size_t{0}, std::size_t{3}, std::size_t{5}}) {
    std::string broken = npy;
    broken[at] = static_cast<char>(broken[at] ^ 0x20);
    const fs::path p = oneEntryFile(dir, broken, "magic.npz");
    EXPECT_TRUE(containsAll(readError(p), {"magic.npz", "'a'", "magic"}));
  }
  const fs::path shortEntry = oneEntryFile(dir, "\x93NUM", "short.npz");
  EXPECT_TRUE(containsAll(readError(shortEntry), {"short.npz", "'a'", "magic"}));
  const fs::path emptyEntry = oneEntryFile(dir, "", "emptyentry.npz");
  EXPECT_TRUE(containsAll(readError(emptyEntry), {"emptyentry.npz", "'a'", "magic"}));
  const fs::path noLength = oneEntryFile(dir, std::string("\x93NUMPY\x01\x00", 8), "nolen.npz");
  EXPECT_TRUE(containsAll(readError(noLength), {"nolen.npz", "'a'", "truncated NPY header"}));
}

TEST(Npz, RejectsUnsupportedVersion) {
  const fs::path dir = testDir();
  const std::string dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (), }";
  for (auto [major, minor] : {std::pair{3, 0}, std::pair{1, 1}, std::pair{0, 0}, std::pair{4, 0}}) {
    const fs::path p =
        oneEntryFile(dir, npyBytes(dict, rawData<double>({1}), major, minor), "version.npz");
    EXPECT_TRUE(containsAll(readError(p), {"version.npz", "'a'", "unsupported NPY format version",
                                           std::to_string(major) + "." + std::to_string(minor)}));
  }
}

TEST(Npz, RejectsMalformedHeader) {
  const fs::path dir = testDir();
  const std::string data = rawData<double>({1, 2, 3});
  const std::vector<std::string> dicts{
      "",
      "descr: <f8",
      "{'descr': '<f8', 'fortran_order': False}",
      "{'descr': '<f8', 'shape': (3,)}",
      "{'fortran_order': False, 'shape': (3,)}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': (3,), 'extra': 1}",
      "{'descr': '<f8', 'descr': '<f8', 'fortran_order': False, 'shape': (3,)}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': (3,)",
      "{'descr': '<f8, 'fortran_order': False, 'shape': (3,)}",
      "{'descr': '<f8' 'fortran_order': False, 'shape': (3,)}",
      "{'descr' '<f8', 'fortran_order': False, 'shape': (3,)}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': [3]}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': (3)}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': (3.0,)}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': (-3,)}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': (,)}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': (3,,)}",
      "{'descr': '<f8', 'fortran_order': 0, 'shape': (3,)}",
      "{'descr': '<f8', 'fortran_order': false, 'shape': (3,)}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': (3,)} trailing",
      "{'descr': '<\\x66\\x38', 'fortran_order': False, 'shape': (3,)}",
      "{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999999999,)}",
  };
  for (const auto& d : dicts) {
    SCOPED_TRACE(d);
    const fs::path p = oneEntryFile(dir, npyBytes(d, data), "header.npz");
    EXPECT_TRUE(containsAll(readError(p), {"header.npz", "array 'a'", "malformed NPY header"}));
  }
  // A header length that runs past the end of the entry.
  std::string npy = npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (3,)}", data);
  npy[8] = '\xFF';
  npy[9] = '\x7F';
  const fs::path p = oneEntryFile(dir, npy, "length.npz");
  EXPECT_TRUE(containsAll(readError(p), {"length.npz", "array 'a'", "header length"}));
}

// Fuzzing regression: header keys, descrs and entry names were copied into the message as
// they were, so a line break in the file broke the one-line rule of panoman::Error.
TEST(Npz, TextFromTheFileInMessagesStaysOnOneLine) {
  const fs::path dir = testDir();
  const std::string data = rawData<double>({1, 2, 3});
  for (const std::string d :
       {"{'descr': '<f8', 'fortran_order': False, 'sh\nape': (3,)}",
        "{'descr': '<f8', 'fortran_order': False, 'shape\r\n' (3,)}",
        "{'descr': '<f\n8', 'fortran_order': False, 'shape': (3,)}",
        "{'descr': '>f\n8', 'fortran_order': False, 'shape': (3,)}"}) {
    SCOPED_TRACE(d);
    const std::string message = readError(oneEntryFile(dir, npyBytes(d, data), "text.npz"));
    EXPECT_TRUE(containsAll(message, {"text.npz", "array 'a'"})) << message;
    EXPECT_EQ(message.find_first_of("\r\n"), std::string::npos) << message;
  }
  const fs::path named = dir / "named.npz";
  writeBytes(named, rawZip({{"a\nb.txt", npyBytes("{'descr': '<f8', 'fortran_order': False, "
                                                   "'shape': (3,)}", data)}}));
  const std::string message = readError(named);
  EXPECT_TRUE(containsAll(message, {"named.npz", "a?b.txt"})) << message;
  EXPECT_EQ(message.find_first_of("\r\n"), std::string::npos) << message;
}

TEST(Npz, RejectsBigEndianAndUnsupportedDescr) {
  const fs::path dir = testDir();
  const std::string data(16, '\0');
  auto dict = [](const std::string& descr) {
    return "{'descr': " + descr + ", 'fortran_order': False, 'shape': (2,), }";
  };
  const fs::path big = oneEntryFile(dir, npyBytes(dict("'>f8'"), data), "big.npz");
  EXPECT_TRUE(containsAll(readError(big), {"big.npz", "array 'a'", "big-endian", ">f8"}));
  for (const std::string descr : {"'<c16'", "'<f2'", "'<i2'", "'<u4'", "'|O'", "'<U0'", "'<f'",
                                  "'=f8'", "'f8'", "'<M8[s]'", "'|S8'", "'<U'"}) {
    SCOPED_TRACE(descr);
    const fs::path p = oneEntryFile(dir, npyBytes(dict(descr), data), "descr.npz");
    EXPECT_TRUE(containsAll(readError(p), {"descr.npz", "array 'a'", "unsupported descr"}));
  }
  const fs::path structured =
      oneEntryFile(dir, npyBytes(dict("[('x', '<f8')]"), data), "structured.npz");
  EXPECT_TRUE(containsAll(readError(structured), {"structured.npz", "array 'a'", "structured"}));
}

TEST(Npz, RejectsShapeThatDisagreesWithData) {
  const fs::path dir = testDir();
  auto dict = [](const std::string& shape) {
    return "{'descr': '<f8', 'fortran_order': False, 'shape': " + shape + ", }";
  };
  // A header claiming about 8 TB must be refused before anything that size is allocated.
  for (const std::string shape : {"(1000000000000,)", "(3,)", "(1,)", "()", "(0,)", "(1, 2, 2)"}) {
    SCOPED_TRACE(shape);
    const fs::path p =
        oneEntryFile(dir, npyBytes(dict(shape), rawData<double>({1, 2})), "shape.npz");
    EXPECT_TRUE(containsAll(readError(p), {"shape.npz", "array 'a'", "needs", "holds"}));
  }
}

TEST(Npz, RejectsShapeWhoseByteCountOverflows) {
  const fs::path dir = testDir();
  for (const std::string shape : {"(4611686018427387904, 4)", "(9223372036854775807, 2)",
                                  "(4294967296, 4294967296)", "(2305843009213693952,)"}) {
    SCOPED_TRACE(shape);
    const fs::path p =
        oneEntryFile(dir,
                     npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': " + shape + ", }",
                              rawData<double>({1})),
                     "overflow.npz");
    EXPECT_TRUE(containsAll(readError(p), {"overflow.npz", "array 'a'", "overflows"}));
  }
}

TEST(Npz, RejectsDamagedEntryData) {
  const fs::path dir = testDir();
  const std::string npy = npyBytes("{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }",
                                   rawData<double>({1, 2}));
  writeBytes(dir / "crc.npz", rawZip({{"a.npy", npy, /*corruptCrc=*/true}}));
  EXPECT_TRUE(containsAll(readError(dir / "crc.npz"), {"crc.npz", "array 'a'", "damaged"}));

  // Flip a data byte inside a deflated entry: inflate or the CRC check must catch it.
  const fs::path deflated = dir / "deflated.npz";
  std::vector<double> v(4096);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = std::sin(static_cast<double>(i));
  panoman::writeNpz(deflated.string(), {{"a", NpyArray::fromDoubles(v)}}, true);
  std::string bytes = readBytes(deflated);
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x55);
  writeBytes(deflated, bytes);
  EXPECT_TRUE(containsAll(readError(deflated), {deflated.string(), "array 'a'"}));
}

TEST(Npz, RejectsEntryShorterThanItsDirectorySize) {
  // The zip directory and the NPY header agree on a size, but the entry's data is shorter: the
  // reader must go by the bytes actually there.
  const fs::path dir = testDir();
  auto npyOf = [](std::int64_t n) {
    return npyBytes(
        "{'descr': '<f8', 'fortran_order': False, 'shape': (" + std::to_string(n) + ",), }",
        rawData<double>({1, 2}));
  };
  // 1. A size larger than the whole file.
  const std::string big = npyOf(1000);
  writeBytes(dir / "big.npz",
             rawZip({{"a.npy", big, false, static_cast<std::uint32_t>(big.size() + 998 * 8)}}));
  EXPECT_TRUE(containsAll(readError(dir / "big.npz"), {"big.npz", "array 'a'"}));

  // 2. A size within the file's length whose data runs past its end. Two-digit shapes keep the
  // header length fixed while n varies.
  const std::size_t fileSize = rawZip({{"a.npy", npyOf(10)}}).size();
  const std::size_t dataStart = 30 + std::string("a.npy").size();  // local header + name
  const std::size_t headerBytes = npyOf(10).size() - 16;
  const auto n = static_cast<std::int64_t>((fileSize - headerBytes) / 8);
  const std::size_t claimed = headerBytes + 8 * static_cast<std::size_t>(n);
  ASSERT_LT(n, 100);
  ASSERT_GT(dataStart + claimed, fileSize);
  ASSERT_LE(claimed, fileSize);
  writeBytes(dir / "past.npz",
             rawZip({{"a.npy", npyOf(n), false, static_cast<std::uint32_t>(claimed)}}));
  EXPECT_TRUE(containsAll(readError(dir / "past.npz"), {"past.npz", "array 'a'"}));
}

TEST(Npz, RejectsInvalidUnicodeCodePoint) {
  const fs::path dir = testDir();
  const fs::path p =
      oneEntryFile(dir,
                   npyBytes("{'descr': '<U1', 'fortran_order': False, 'shape': (2,), }",
                            rawData<std::uint32_t>({0x41, 0xD800})),
                   "unicode.npz");
  EXPECT_TRUE(
      containsAll(readError(p), {"unicode.npz", "array 'a'", "element 1", "code point 0xD800"}));
}

// --- Atomic writes ---------------------------------------------------------------------------

TEST(Npz, FailedWriteLeavesPreviousFileIntact) {
  const fs::path dir = testDir();
  const fs::path p = dir / "model.npz";
  panoman::writeNpz(p.string(), everyDType());
  const std::string before = readBytes(p);
  const auto listing = folderListing(dir);

  NpzArchive bad = everyDType();
  bad["zz_broken"] = NpyArray::fromDoubles(std::vector<double>{1, 2, 3, 4}, {2, 2});
  bad["zz_broken"].bytes.pop_back();  // bytes no longer match the shape
  EXPECT_TRUE(containsAll(errorOf([&] { panoman::writeNpz(p.string(), bad); }),
                          {p.string(), "array 'zz_broken'", "bytes"}));

  NpzArchive wrongItemsize{{"w", NpyArray::fromDoubles(std::vector<double>{1})}};
  wrongItemsize["w"].itemsize = 4;
  EXPECT_TRUE(containsAll(errorOf([&] { panoman::writeNpz(p.string(), wrongItemsize); }),
                          {p.string(), "array 'w'", "itemsize"}));

  NpzArchive emptyName{{"", NpyArray::scalarInt32(1)}};
  EXPECT_TRUE(containsAll(errorOf([&] { panoman::writeNpz(p.string(), emptyName); }),
                          {p.string(), "empty name"}));

  EXPECT_EQ(readBytes(p), before);
  EXPECT_EQ(folderListing(dir), listing);
}

TEST(Npz, WriteIntoMissingFolderThrows) {
  const fs::path dir = testDir();
  const fs::path p = dir / "no" / "such" / "folder" / "model.npz";
  for (bool compress : {false, true}) {
    EXPECT_TRUE(containsAll(errorOf([&] { panoman::writeNpz(p.string(), everyDType(), compress); }),
                            {p.string(), "cannot write"}));
  }
  EXPECT_TRUE(containsAll(errorOf([&] { panoman::writeNpz(p.string(), {}); }),
                          {p.string(), "cannot write"}));
  EXPECT_FALSE(fs::exists(dir / "no"));
  EXPECT_TRUE(folderListing(dir).empty());
}

TEST(Npz, FailedRenameRemovesTemporaryFile) {
  const fs::path dir = testDir();
  const fs::path target = dir / "occupied.npz";
  fs::create_directory(target);  // a folder where the file should go: rename must fail
  writeBytes(target / "keep.txt", "keep");
  EXPECT_TRUE(containsAll(errorOf([&] { panoman::writeNpz(target.string(), everyDType()); }),
                          {target.string()}));
  EXPECT_TRUE(fs::is_directory(target));
  EXPECT_EQ(readBytes(target / "keep.txt"), "keep");
  EXPECT_EQ(folderListing(dir), std::vector<std::string>{"occupied.npz"});
}

TEST(Npz, UnwritableFolderLeavesFileIntact) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores folder permissions";
  const fs::path dir = testDir();
  const fs::path p = dir / "model.npz";
  panoman::writeNpz(p.string(), everyDType());
  const std::string before = readBytes(p);
  fs::permissions(dir, fs::perms::owner_read | fs::perms::owner_exec);
  const std::string message = errorOf([&] { panoman::writeNpz(p.string(), {}); });
  fs::permissions(dir, fs::perms::owner_all);
  EXPECT_TRUE(containsAll(message, {p.string(), "cannot write"}));
  EXPECT_EQ(readBytes(p), before);
  EXPECT_EQ(folderListing(dir), std::vector<std::string>{"model.npz"});
}

TEST(Npz, ReplacingKeepsPermissionsAndLeavesNoTemporaryFile) {
  const fs::path dir = testDir();
  const fs::path p = dir / "model.npz";
  panoman::writeNpz(p.string(), {{"a", NpyArray::scalarInt64(1)}});
  fs::permissions(p, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  panoman::writeNpz(p.string(), {{"a", NpyArray::scalarInt64(2)}});
  EXPECT_EQ(fs::status(p).permissions(),
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  EXPECT_EQ(panoman::readNpz(p.string()).at("a").asScalarInt64(), 2);
  EXPECT_EQ(folderListing(dir), std::vector<std::string>{"model.npz"});
}

// --- Validation helpers and accessors --------------------------------------------------------

TEST(Npz, RequireArrayMessagesNameFileAndArray) {
  const NpzArchive a{
      {"rl_body_mean", NpyArray::fromInt64(std::vector<std::int64_t>(6, 0), {2, 3})},
      {"names", NpyArray::fromStrings({"a", "bcd"})},
  };
  EXPECT_TRUE(
      containsAll(errorOf([&] {
                    panoman::requireArray(a, "model.npz", "shape_mean", DType::Float64, {-1, 3});
                  }),
                  {"model.npz", "'shape_mean'", "missing"}));
  EXPECT_TRUE(
      containsAll(errorOf([&] {
                    panoman::requireArray(a, "model.npz", "rl_body_mean", DType::Float32, {2, 3});
                  }),
                  {"model.npz: array 'rl_body_mean': expected dtype float32, found int64"}));
  EXPECT_TRUE(
      containsAll(errorOf([&] {
                    panoman::requireArray(a, "model.npz", "rl_body_mean", DType::Int64, {-1, 4});
                  }),
                  {"model.npz", "'rl_body_mean'", "expected shape (any, 4)", "(2, 3)"}));
  EXPECT_TRUE(containsAll(
      errorOf([&] { panoman::requireArray(a, "model.npz", "rl_body_mean", DType::Int64, {6}); }),
      {"model.npz", "'rl_body_mean'", "expected shape (6,)"}));
  const NpyArray& ok = panoman::requireArray(a, "model.npz", "rl_body_mean", DType::Int64, {-1, 3});
  EXPECT_EQ(&ok, &a.at("rl_body_mean"));
  EXPECT_NO_THROW(panoman::requireArray(a, "model.npz", "names", DType::Unicode, {2}));
}

TEST(Npz, RequireFiniteNamesTheFirstBadElement) {
  std::vector<double> v(6, 1.0);
  v[5] = std::numeric_limits<double>::quiet_NaN();
  v[4] = -std::numeric_limits<double>::infinity();
  EXPECT_TRUE(containsAll(errorOf([&] {
                            panoman::requireFinite(NpyArray::fromDoubles(v, {2, 3}), "m.npz", "w");
                          }),
                          {"m.npz", "array 'w'", "element 4", "(1, 1)", "-inf"}));
  std::vector<float> f(3, 0.0f);
  f[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(
      containsAll(errorOf([&] { panoman::requireFinite(NpyArray::fromFloats(f), "m.npz", "b"); }),
                  {"m.npz", "array 'b'", "element 1", "(1,)", "nan"}));
  EXPECT_NO_THROW(
      panoman::requireFinite(NpyArray::fromDoubles(std::vector<double>(3, 2.0)), "m.npz", "ok"));
  EXPECT_NO_THROW(panoman::requireFinite(NpyArray::scalarInt64(5), "m.npz", "ints"));
}

TEST(Npz, TypedAccessorsRejectOtherDTypes) {
  const NpyArray d = NpyArray::fromDoubles(std::vector<double>{1.5, 2.5});
  EXPECT_TRUE(containsAll(errorOf([&] { d.asFloats(); }), {"float64", "float32"}));
  EXPECT_TRUE(containsAll(errorOf([&] { d.asInt64(); }), {"float64", "int64"}));
  EXPECT_TRUE(containsAll(errorOf([&] { d.asStrings(); }), {"float64", "unicode"}));
  EXPECT_TRUE(containsAll(errorOf([&] { d.asScalarDouble(); }), {"scalar"}));
  const NpyArray s = NpyArray::fromStrings({"x"});
  EXPECT_TRUE(containsAll(errorOf([&] { s.convertToDoubles(); }), {"unicode"}));

  EXPECT_EQ(NpyArray::fromInt32(std::vector<std::int32_t>{-3, 4}).convertToDoubles(),
            (std::vector<double>{-3.0, 4.0}));
  EXPECT_EQ(NpyArray::fromBools({true, false}).convertToDoubles(), (std::vector<double>{1, 0}));
  EXPECT_EQ(NpyArray::fromFloats(std::vector<float>{0.5f}).convertToDoubles(),
            std::vector<double>{0.5});
  EXPECT_EQ(NpyArray::fromUInt8(std::vector<std::uint8_t>{255}).convertToDoubles(),
            std::vector<double>{255});
  EXPECT_EQ(NpyArray::scalarInt64(-9).convertToDoubles(), std::vector<double>{-9});
}

TEST(Npz, ConstructorsRejectShapeThatDoesNotFitValues) {
  const std::vector<double> v{1, 2, 3, 4, 5};
  EXPECT_TRUE(containsAll(errorOf([&] {
                            NpyArray::fromDoubles(v, {2, 3});
                          }),
                          {"fromDoubles", "(2, 3)", "6", "5"}));
  EXPECT_TRUE(containsAll(errorOf([&] { NpyArray::fromDoubles(v, {-5}); }), {"fromDoubles"}));
  EXPECT_TRUE(containsAll(errorOf([] {
                            NpyArray::fromStrings({"a", "b"}, {3});
                          }),
                          {"fromStrings"}));
  EXPECT_EQ(NpyArray::fromDoubles(v, {5, 1}).size(), 5);
}

// --- Interoperability with NumPy -------------------------------------------------------------

TEST(Npz, ReadsWhatNumPyWrites) {
  const std::string python = pythonWithNumpy();
  if (python.empty()) GTEST_SKIP() << "no python3 with numpy";
  const fs::path dir = testDir();
  const fs::path script = dir / "write.py";
  writeBytes(script, R"PY(# -*- coding: utf-8 -*-
import sys, zipfile
import numpy as np
out = sys.argv[1]
arrays = {
    'f8': np.arange(24, dtype='<f8').reshape(2, 3, 4) * 0.25 - 1.5,
    'f4': (np.arange(6, dtype='<f4') / 4).reshape(3, 2),
    'i8': np.array([-2**63, -1, 0, 2**63 - 1], dtype='<i8'),
    'i4': np.arange(-5, 5, dtype='<i4'),
    'u1': np.arange(256, dtype='u1'),
    'b1': np.array([True, False, True]),
    'str': np.array(['alpha', '', '\u00fc\u20ac\U0001F600']),
    'scalar_f8': np.float64(2.5),
    'scalar_i8': np.int64(-7),
    'scalar_str': np.str_('v1'),
    'fortran': np.asfortranarray(
        np.array([[[100 * i + 10 * j + k for k in range(4)] for j in range(3)] for i in range(2)],
                 dtype='<i8')),
    'empty': np.zeros((2, 0, 3)),
}
np.savez(out + '/savez.npz', **arrays)
np.savez_compressed(out + '/savez_compressed.npz', **arrays)
with zipfile.ZipFile(out + '/v2.npz', 'w') as z:
    with z.open('v2.npy', 'w') as f:
        np.lib.format.write_array(f, np.arange(5, dtype='<f8'), version=(2, 0))
)PY");
  ASSERT_EQ(
      runCommand(python + " " + shellQuoted(script.string()) + " " + shellQuoted(dir.string())), 0);

  for (const char* file : {"savez.npz", "savez_compressed.npz"}) {
    SCOPED_TRACE(file);
    const std::string path = (dir / file).string();
    const NpzArchive a = panoman::readNpz(path);
    EXPECT_EQ(a.size(), 12u);  // the arrays in the script's dict

    const auto f8 = panoman::requireArray(a, path, "f8", DType::Float64, {2, 3, 4}).asDoubles();
    for (std::size_t i = 0; i < f8.size(); ++i) EXPECT_EQ(f8[i], 0.25 * double(i) - 1.5);
    const auto f4 = panoman::requireArray(a, path, "f4", DType::Float32, {3, 2}).asFloats();
    for (std::size_t i = 0; i < f4.size(); ++i) EXPECT_EQ(f4[i], float(i) / 4.0f);
    EXPECT_EQ(panoman::requireArray(a, path, "i8", DType::Int64, {4}).asInt64(),
              (std::vector<std::int64_t>{std::numeric_limits<std::int64_t>::min(), -1, 0,
                                         std::numeric_limits<std::int64_t>::max()}));
    const auto i4 = panoman::requireArray(a, path, "i4", DType::Int32, {10}).asInt32();
    for (std::size_t i = 0; i < i4.size(); ++i) EXPECT_EQ(i4[i], static_cast<int>(i) - 5);
    const auto u1 = panoman::requireArray(a, path, "u1", DType::UInt8, {256}).asUInt8();
    for (std::size_t i = 0; i < u1.size(); ++i) EXPECT_EQ(u1[i], i);
    EXPECT_EQ(panoman::requireArray(a, path, "b1", DType::Bool, {3}).asBools(),
              (std::vector<bool>{true, false, true}));
    EXPECT_EQ(panoman::requireArray(a, path, "str", DType::Unicode, {3}).asStrings(),
              (std::vector<std::string>{"alpha", "", kUmlautEuroEmoji}));
    EXPECT_EQ(panoman::requireArray(a, path, "scalar_f8", DType::Float64, {}).asScalarDouble(),
              2.5);
    EXPECT_EQ(panoman::requireArray(a, path, "scalar_i8", DType::Int64, {}).asScalarInt64(), -7);
    EXPECT_EQ(panoman::requireArray(a, path, "scalar_str", DType::Unicode, {}).asScalarString(),
              "v1");
    EXPECT_EQ(panoman::requireArray(a, path, "fortran", DType::Int64, {2, 3, 4}).asInt64(),
              pattern3d(2, 3, 4));
    EXPECT_EQ(panoman::requireArray(a, path, "empty", DType::Float64, {2, 0, 3}).size(), 0);
  }
  const NpzArchive v2 = panoman::readNpz((dir / "v2.npz").string());
  EXPECT_EQ(v2.at("v2").asDoubles(), (std::vector<double>{0, 1, 2, 3, 4}));
}

TEST(Npz, NumPyReadsWhatWeWrite) {
  const std::string python = pythonWithNumpy();
  if (python.empty()) GTEST_SKIP() << "no python3 with numpy";
  const fs::path dir = testDir();
  panoman::writeNpz((dir / "stored.npz").string(), everyDType(), false);
  panoman::writeNpz((dir / "deflated.npz").string(), everyDType(), true);
  const fs::path script = dir / "check.py";
  writeBytes(script, R"PY(# -*- coding: utf-8 -*-
import sys
import numpy as np
i64 = np.iinfo(np.int64)
i32 = np.iinfo(np.int32)
for name in ('stored.npz', 'deflated.npz'):
    with np.load(sys.argv[1] + '/' + name, allow_pickle=False) as z:
        assert len(z.files) == int(sys.argv[2]), z.files
        f8 = z['f8']
        assert f8.dtype == np.dtype('<f8') and f8.shape == (2, 3)
        flat = f8.ravel()
        for i in range(4):
            assert flat[i] == 0.1 * i - 0.25
        assert np.isposinf(flat[4]) and np.isnan(flat[5])
        f4 = z['f4']
        assert f4.dtype == np.dtype('<f4') and f4.shape == (2, 3, 4)
        assert np.array_equal(f4.ravel(), np.arange(24, dtype='<f4') / np.float32(7))
        assert z['i8'].dtype == np.dtype('<i8')
        assert z['i8'].tolist() == [i64.min, -1, 0, i64.max]
        assert z['i4'].tolist() == [[i32.min, 7], [-7, i32.max]]
        assert z['u1'].dtype == np.dtype('u1') and z['u1'].shape == (16, 16)
        assert np.array_equal(z['u1'].ravel(), np.arange(256))
        assert z['b1'].dtype == np.dtype(bool)
        assert z['b1'].tolist() == [[True, False], [False, True], [True, False]]
        assert z['str'].dtype == np.dtype('<U7'), z['str'].dtype
        assert z['str'].tolist() == [['alpha', ''], ['rl_body', '\u00fc\u20ac\U0001F600']]
        assert z['scalar_f8'].shape == () and z['scalar_f8'][()] == -2.5
        assert z['scalar_f4'].dtype == np.dtype('<f4') and z['scalar_f4'][()] == 0.125
        assert z['scalar_i8'][()] == i64.min
        assert z['scalar_i4'].dtype == np.dtype('<i4') and z['scalar_i4'][()] == -42
        assert z['scalar_b1'].shape == () and bool(z['scalar_b1'])
        assert z['scalar_str'].shape == () and str(z['scalar_str']) == 'v1'
        assert z['empty_1d'].shape == (0,) and z['empty_1d'].dtype == np.dtype('<f8')
        assert z['empty_3d'].shape == (2, 0, 3) and z['empty_3d'].dtype == np.dtype('<i4')
        assert z['nested/name'].tolist() == [1, 2, 3]
print('ok')
)PY");
  const std::string count = std::to_string(everyDType().size());
  EXPECT_EQ(runCommand(python + " " + shellQuoted(script.string()) + " " +
                       shellQuoted(dir.string()) + " " + count),
            0);
}
