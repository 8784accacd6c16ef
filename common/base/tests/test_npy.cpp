// The .npy writer and reader (common/npy.hpp): round trips of the three dtypes and the header
// text NumPy itself writes.
#include "foresight/common/npy.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <unistd.h>

using namespace foresight;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("foresight_npy_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST(Npy, RoundTripsTheThreeDtypes) {
  const fs::path d = temp_dir("round_trip");
  // Generate
  const std::vector<float> f{1.5f, -2.f, 3.25f, 0.f, 7.f, 8.f};
  write_npy((d / "a.npy").string(), f.data(), {2, 3});
  const std::vector<uint8_t> u{0, 255, 7};
  write_npy((d / "b.npy").string(), u.data(), {3});
  const std::vector<double> g{1e-300, -4.5};
  write_npy((d / "c.npy").string(), g.data(), {2, 1});
  // Check
  const NpyArray a = read_npy((d / "a.npy").string());
  EXPECT_EQ(a.dtype, "<f4");
  EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3}));
  for (size_t i = 0; i < f.size(); ++i) EXPECT_EQ(a.f32()[i], f[i]);
  const NpyArray b = read_npy((d / "b.npy").string());
  EXPECT_EQ(b.dtype, "|u1");
  EXPECT_EQ(b.shape, (std::vector<int64_t>{3}));
  EXPECT_EQ(b.u8()[1], 255);
  const NpyArray c = read_npy((d / "c.npy").string());
  EXPECT_EQ(c.dtype, "<f8");
  EXPECT_EQ(c.shape, (std::vector<int64_t>{2, 1}));
  EXPECT_EQ(c.f64()[0], 1e-300);
  EXPECT_EQ(c.f64()[1], -4.5);
  fs::remove_all(d);
}

TEST(Npy, WritesTheHeaderAsNumPyDoes) {
  const fs::path d = temp_dir("header");
  const std::vector<float> f(4 * 2 * 3, 0.5f);
  write_npy((d / "a.npy").string(), f.data(), {4, 2, 3});
  write_npy((d / "b.npy").string(), f.data(), {3});
  const std::string a = file_text(d / "a.npy"), b = file_text(d / "b.npy");
  EXPECT_NE(a.find("{'descr': '<f4', 'fortran_order': False, 'shape': (4, 2, 3), }"), std::string::npos);
  EXPECT_NE(b.find("'shape': (3,), }"), std::string::npos);
  // Magic, version 1.0, and data aligned to 64 bytes (the header ends in '\n').
  EXPECT_EQ(a.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
  const size_t header = static_cast<unsigned char>(a[8]) | (static_cast<size_t>(static_cast<unsigned char>(a[9])) << 8);
  EXPECT_EQ((10 + header) % 64, 0u);
  EXPECT_EQ(a[10 + header - 1], '\n');
  EXPECT_EQ(a.size(), 10 + header + f.size() * sizeof(float));
  fs::remove_all(d);
}

TEST(Npy, ReportsTheFileOnBadInput) {
  const fs::path d = temp_dir("bad");
  { std::ofstream(d / "x.npy") << "not numpy"; }
  try {
    read_npy((d / "x.npy").string());
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("x.npy"), std::string::npos);
  }
  EXPECT_THROW(read_npy((d / "missing.npy").string()), std::runtime_error);
  // a negative or huge shape is refused before anything is allocated (tests/fuzz/fuzz_npy)
  for (const char* shape : {"(-6,)", "(3, -1)", "(4294967296, 4294967296)", "(2x,)", "(99999999999999999999,)"}) {
    std::string header = std::string("{'descr': '<f4', 'fortran_order': False, 'shape': ") + shape + ", }";
    header.append(64 - (10 + header.size() + 1) % 64, ' ');
    header += '\n';
    std::ofstream out(d / "shape.npy", std::ios::binary);
    out.write("\x93NUMPY\x01\x00", 8);
    const char len[2] = {static_cast<char>(header.size() & 0xff), static_cast<char>(header.size() >> 8)};
    out.write(len, 2);
    out << header << "abcdefgh";
    out.close();
    EXPECT_THROW(read_npy((d / "shape.npy").string()), std::runtime_error) << shape;
  }
  fs::remove_all(d);
}
