#include "foresight/predictor/h5_file.hpp"

#include <hdf5.h>

#include <algorithm>
#include <stdexcept>

namespace foresight::predictor {

namespace {

// HDF5 reports through return codes; its own error stack printing is switched off once.
struct QuietErrors {
  QuietErrors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": " + what);
}

// Closes an HDF5 id of any kind at scope exit.
class Id {
 public:
  explicit Id(hid_t id) : id_(id) {}
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  ~Id() {
    if (id_ >= 0) H5Idec_ref(id_);
  }
  operator hid_t() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
};

hid_t file_type(const std::string& dtype) {
  return dtype == "|u1" ? H5T_NATIVE_UINT8 : dtype == "<f4" ? H5T_NATIVE_FLOAT : H5T_NATIVE_DOUBLE;
}

}  // namespace

H5File H5File::create(const std::string& path) {
  static QuietErrors quiet;
  // The 1.10 file format: its fixed-array chunk index takes a third of the metadata of the
  // default (1.8-compatible) B-tree for our many small per-agent datasets.
  const Id fapl(H5Pcreate(H5P_FILE_ACCESS));
  if (!fapl.ok() || H5Pset_libver_bounds(fapl, H5F_LIBVER_V110, H5F_LIBVER_V110) < 0) fail(path, "cannot set up the file");
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  if (id < 0) fail(path, "cannot create the HDF5 file");
  return H5File(id, path);
}

H5File H5File::open(const std::string& path) {
  static QuietErrors quiet;
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) fail(path, "cannot open as an HDF5 file");
  return H5File(id, path);
}

H5File::H5File(H5File&& other) noexcept : id_(other.id_), path_(std::move(other.path_)) { other.id_ = -1; }

H5File& H5File::operator=(H5File&& other) noexcept {
  if (this != &other) {
    if (id_ >= 0) H5Fclose(id_);
    id_ = other.id_, path_ = std::move(other.path_);
    other.id_ = -1;
  }
  return *this;
}

H5File::~H5File() {
  if (id_ >= 0) H5Fclose(id_);
}

void H5File::write_raw(const std::string& name, int64_t type, const void* data, const std::vector<int64_t>& shape,
                       int64_t chunk_rows, int level) {
  if (shape.empty()) fail(path_, name + ": a dataset needs at least one axis");
  std::vector<hsize_t> dims(shape.begin(), shape.end()), chunk = dims;
  chunk[0] = static_cast<hsize_t>(std::clamp<int64_t>(chunk_rows, 1, std::max<int64_t>(1, shape[0])));
  const Id space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr));
  const Id dcpl(H5Pcreate(H5P_DATASET_CREATE));
  const Id lcpl(H5Pcreate(H5P_LINK_CREATE));
  bool ok = space.ok() && dcpl.ok() && lcpl.ok() && H5Pset_create_intermediate_group(lcpl, 1) >= 0;
  // A chunk may not be empty: an array of 0 rows is stored contiguous.
  if (ok && shape[0] > 0) {
    ok = H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data()) >= 0;
    if (ok && level > 0 && type != H5T_NATIVE_UINT8) ok = H5Pset_shuffle(dcpl) >= 0;
    if (ok && level > 0) ok = H5Pset_deflate(dcpl, static_cast<unsigned>(level)) >= 0;
  }
  if (!ok) fail(path_, name + ": cannot set up the dataset");
  const Id d(H5Dcreate2(id_, name.c_str(), type, space, lcpl, dcpl, H5P_DEFAULT));
  if (!d.ok()) fail(path_, name + ": cannot create the dataset (does it exist already?)");
  if (H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) fail(path_, name + ": write failed");
}

void H5File::write(const std::string& name, const uint8_t* data, const std::vector<int64_t>& shape,
                   int64_t chunk_rows, int level) {
  write_raw(name, H5T_NATIVE_UINT8, data, shape, chunk_rows, level);
}
void H5File::write(const std::string& name, const float* data, const std::vector<int64_t>& shape, int64_t chunk_rows,
                   int level) {
  write_raw(name, H5T_NATIVE_FLOAT, data, shape, chunk_rows, level);
}
void H5File::write(const std::string& name, const double* data, const std::vector<int64_t>& shape,
                   int64_t chunk_rows, int level) {
  write_raw(name, H5T_NATIVE_DOUBLE, data, shape, chunk_rows, level);
}

void H5File::set_attribute(const std::string& object, const std::string& name, double value) {
  const Id space(H5Screate(H5S_SCALAR));
  const Id a(H5Acreate_by_name(id_, object.c_str(), name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT,
                               H5P_DEFAULT));
  if (!a.ok() || H5Awrite(a, H5T_NATIVE_DOUBLE, &value) < 0) fail(path_, object + ": cannot write attribute " + name);
}

double H5File::attribute(const std::string& object, const std::string& name) const {
  const Id a(H5Aopen_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT));
  double v = 0;
  if (!a.ok() || H5Aread(a, H5T_NATIVE_DOUBLE, &v) < 0) fail(path_, object + ": no attribute " + name);
  return v;
}

std::vector<int64_t> H5File::shape(const std::string& name) const {
  const Id d(H5Dopen2(id_, name.c_str(), H5P_DEFAULT));
  if (!d.ok()) fail(path_, "no dataset " + name);
  const Id space(H5Dget_space(d));
  hsize_t dims[H5S_MAX_RANK];
  const int rank = space.ok() ? H5Sget_simple_extent_dims(space, dims, nullptr) : -1;
  if (rank < 0) fail(path_, name + ": cannot read the shape");
  return std::vector<int64_t>(dims, dims + rank);
}

NpyArray H5File::read(const std::string& name, int64_t first, int64_t rows) const {
  const Id d(H5Dopen2(id_, name.c_str(), H5P_DEFAULT));
  if (!d.ok()) fail(path_, "no dataset " + name);
  NpyArray a;
  const Id type(H5Dget_type(d));
  const H5T_class_t cls = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  if (cls == H5T_INTEGER && size == 1 && H5Tget_sign(type) == H5T_SGN_NONE) {
    a.dtype = "|u1";
  } else if (cls == H5T_FLOAT && (size == 4 || size == 8)) {
    a.dtype = size == 4 ? "<f4" : "<f8";
  } else {
    fail(path_, name + ": unsupported type (want uint8, float32 or float64)");
  }
  const Id fspace(H5Dget_space(d));
  hsize_t dims[H5S_MAX_RANK];
  const int rank = H5Sget_simple_extent_dims(fspace, dims, nullptr);
  if (rank < 1) fail(path_, name + ": not an array");
  const int64_t total = static_cast<int64_t>(dims[0]);
  if (rows < 0) rows = total - first;
  if (first < 0 || rows < 0 || first + rows > total) {
    fail(path_, name + ": rows [" + std::to_string(first) + ", " + std::to_string(first + rows) + ") outside [0, " +
                    std::to_string(total) + ")");
  }
  a.shape.assign(dims, dims + rank);
  a.shape[0] = rows;
  a.bytes.resize(static_cast<size_t>(a.elements()) * size);
  if (rows == 0) return a;
  hsize_t start[H5S_MAX_RANK] = {static_cast<hsize_t>(first)}, count[H5S_MAX_RANK];
  for (int i = 0; i < rank; ++i) count[i] = dims[i];
  count[0] = static_cast<hsize_t>(rows);
  const Id mspace(H5Screate_simple(rank, count, nullptr));
  if (H5Sselect_hyperslab(fspace, H5S_SELECT_SET, start, nullptr, count, nullptr) < 0 ||
      H5Dread(d, file_type(a.dtype), mspace, fspace, H5P_DEFAULT, a.bytes.data()) < 0) {
    fail(path_, name + ": read failed");
  }
  return a;
}

}  // namespace foresight::predictor
