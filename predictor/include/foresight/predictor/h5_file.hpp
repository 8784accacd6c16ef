// HDF5 files for the prediction datasets (libhdf5's C API, kept out of this header): create or
// open a file, write whole arrays chunked along their first axis with deflate, read all rows or a
// range of rows (a partial read decompresses only the chunks it touches), double attributes.
// Arrays in memory are NpyArray (common/npy.hpp): dtype "|u1", "<f4" or "<f8", C order.
#pragma once

#include "foresight/common/npy.hpp"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace foresight::predictor {

class H5File {
 public:
  /// Creates (truncates) `path` for writing, or opens it read-only; throws std::runtime_error.
  static H5File create(const std::string& path);
  static H5File open(const std::string& path);
  H5File(H5File&& other) noexcept;
  H5File& operator=(H5File&& other) noexcept;
  H5File(const H5File&) = delete;
  H5File& operator=(const H5File&) = delete;
  ~H5File();

  /// Writes `data` (prod(shape) elements) as dataset `name` ("/a/b/c"; groups are created),
  /// chunks of `chunk_rows` rows of the first axis, deflate `level` (0: none; shuffle first for
  /// float types).
  void write(const std::string& name, const uint8_t* data, const std::vector<int64_t>& shape, int64_t chunk_rows,
             int level);
  void write(const std::string& name, const float* data, const std::vector<int64_t>& shape, int64_t chunk_rows,
             int level);
  void write(const std::string& name, const double* data, const std::vector<int64_t>& shape, int64_t chunk_rows,
             int level);
  /// A double attribute on the object `object` ("/" for the file, or a group or dataset).
  void set_attribute(const std::string& object, const std::string& name, double value);
  double attribute(const std::string& object, const std::string& name) const;

  /// Shape of dataset `name`.
  std::vector<int64_t> shape(const std::string& name) const;
  /// Rows [first, first + rows) of dataset `name` (rows < 0: to the end), in its own dtype.
  NpyArray read(const std::string& name, int64_t first = 0, int64_t rows = -1) const;
  const std::string& path() const { return path_; }

 private:
  H5File(int64_t id, std::string path) : id_(id), path_(std::move(path)) {}
  void write_raw(const std::string& name, int64_t type, const void* data, const std::vector<int64_t>& shape,
                 int64_t chunk_rows, int level);
  int64_t id_ = -1;  ///< hid_t
  std::string path_;
};

}  // namespace foresight::predictor
