// NumPy .npy files (format 1.0, C order, little-endian): the one writer and reader of the tree,
// for the simulator's observation dumps and the predictor's datasets. uint8, float32 and float64
// arrays only. Headers are written as NumPy writes them ("'shape': (4, 32, 128), }", "(3,)").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace foresight {

struct NpyArray {
  std::string dtype;            ///< "|u1", "<f4" or "<f8"
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;   ///< raw little-endian data, C order
  int64_t elements() const;
  const float* f32() const { return reinterpret_cast<const float*>(bytes.data()); }
  const double* f64() const { return reinterpret_cast<const double*>(bytes.data()); }
  const uint8_t* u8() const { return bytes.data(); }
};

/// Writes prod(shape) elements from `data`; throws std::runtime_error ("PATH: problem") on failure.
void write_npy(const std::string& path, const uint8_t* data, const std::vector<int64_t>& shape);
void write_npy(const std::string& path, const float* data, const std::vector<int64_t>& shape);
void write_npy(const std::string& path, const double* data, const std::vector<int64_t>& shape);
/// Throws std::runtime_error ("PATH: problem") on anything but the three dtypes above, Fortran
/// order, a bad header or a short file.
NpyArray read_npy(const std::string& path);

}  // namespace foresight
