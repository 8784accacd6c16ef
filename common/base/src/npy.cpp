#include "foresight/common/npy.hpp"

#include "foresight/common/atomic_file.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace foresight {

int64_t NpyArray::elements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

namespace {

void write_npy_raw(const std::string& path, const char* dtype, size_t item, const void* data,
                   const std::vector<int64_t>& shape) {
  // As NumPy writes the tuple: "(4, 32, 128)", "(3,)", "()".
  std::string dims;
  int64_t n = 1;
  for (size_t k = 0; k < shape.size(); ++k) {
    dims += (k ? ", " : "") + std::to_string(shape[k]);
    n *= shape[k];
  }
  if (shape.size() == 1) dims += ",";
  std::string header = std::string("{'descr': '") + dtype + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header += '\n';
  std::string bytes("\x93NUMPY\x01\x00", 8);
  const uint16_t len = static_cast<uint16_t>(header.size());
  bytes += static_cast<char>(len & 0xff);
  bytes += static_cast<char>(len >> 8);
  bytes += header;
  bytes.append(static_cast<const char*>(data), static_cast<size_t>(n) * item);
  write_file_atomic(path, bytes.data(), bytes.size());  // whole or absent; a failure names the file
}

}  // namespace

void write_npy(const std::string& path, const uint8_t* data, const std::vector<int64_t>& shape) {
  write_npy_raw(path, "|u1", 1, data, shape);
}
void write_npy(const std::string& path, const float* data, const std::vector<int64_t>& shape) {
  write_npy_raw(path, "<f4", 4, data, shape);
}
void write_npy(const std::string& path, const double* data, const std::vector<int64_t>& shape) {
  write_npy_raw(path, "<f8", 8, data, shape);
}

NpyArray read_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  char magic[10];
  in.read(magic, 10);
  if (!in || std::memcmp(magic, "\x93NUMPY", 6) != 0 || magic[6] != 1) {
    throw std::runtime_error(path + ": not a .npy file (format 1.0)");
  }
  const size_t len = static_cast<uint8_t>(magic[8]) | (static_cast<size_t>(static_cast<uint8_t>(magic[9])) << 8);
  std::string header(len, '\0');
  in.read(&header[0], static_cast<std::streamsize>(len));
  if (!in) throw std::runtime_error(path + ": truncated header");
  NpyArray a;
  size_t item = 0;
  for (const char* d : {"|u1", "<f4", "<f8"}) {
    if (header.find(std::string("'descr': '") + d + "'") != std::string::npos) a.dtype = d;
  }
  if (a.dtype.empty()) throw std::runtime_error(path + ": unsupported dtype (want |u1, <f4 or <f8)");
  item = a.dtype == "|u1" ? 1 : a.dtype == "<f4" ? 4 : 8;
  if (header.find("'fortran_order': False") == std::string::npos) {
    throw std::runtime_error(path + ": only C order is supported");
  }
  const size_t open = header.find("'shape': (");
  const size_t close = open == std::string::npos ? open : header.find(')', open);
  if (close == std::string::npos) throw std::runtime_error(path + ": no shape in header");
  std::string dims = header.substr(open + 10, close - open - 10);
  size_t pos = 0;
  // Every dimension a plain non-negative integer, and the data no larger than what the file holds,
  // checked before allocating: a shape of (-6,) or (1e18, 1e18) made the reader allocate without
  // bound or overflow (found by tests/fuzz/fuzz_npy).
  const std::streampos data_at = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff file_left = in.tellg() - data_at;
  in.seekg(data_at);
  uint64_t elements = 1;
  while (pos < dims.size()) {
    const size_t comma = dims.find(',', pos);
    std::string tok = dims.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    const size_t first = tok.find_first_not_of(' '), last = tok.find_last_not_of(' ');
    if (first != std::string::npos) {
      tok = tok.substr(first, last - first + 1);
      if (tok.size() > 18 || tok.find_first_not_of("0123456789") != std::string::npos)
        throw std::runtime_error(path + ": bad shape dimension '" + tok + "'");
      const uint64_t d = std::stoull(tok);
      if (d != 0 && elements > static_cast<uint64_t>(file_left) / d)
        throw std::runtime_error(path + ": shape larger than the file's data");
      elements *= d;
      a.shape.push_back(static_cast<int64_t>(d));
    }
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  if (elements * item > static_cast<uint64_t>(file_left)) throw std::runtime_error(path + ": truncated data");
  a.bytes.resize(static_cast<size_t>(elements) * item);
  in.read(reinterpret_cast<char*>(a.bytes.data()), static_cast<std::streamsize>(a.bytes.size()));
  if (!in) throw std::runtime_error(path + ": truncated data");
  return a;
}

}  // namespace foresight
