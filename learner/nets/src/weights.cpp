#include "foresight/nets/weights.hpp"

#include <cstring>
#include <limits>
#include <stdexcept>

namespace foresight::nets {
namespace {

// The format is little-endian; so is every machine we build for (x86-64, aarch64).
static_assert(sizeof(float) == 4, "float32 expected");

constexpr uint32_t kMaxNameLength = 4096;
constexpr uint32_t kMaxDims = 8;

template <typename T>
void put(std::vector<uint8_t>& out, T v) {
  const size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &v, sizeof(T));
}

class Reader {
 public:
  Reader(const uint8_t* p, size_t n) : p_(p), n_(n) {}
  template <typename T>
  T get(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, p_ + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  const uint8_t* take(size_t bytes, const char* what) {
    need(bytes, what);
    const uint8_t* r = p_ + at_;
    at_ += bytes;
    return r;
  }
  size_t at() const { return at_; }

 private:
  void need(size_t bytes, const char* what) const {
    if (bytes > n_ - at_) throw std::runtime_error(std::string("weights blob truncated reading ") + what);
  }
  const uint8_t* p_;
  size_t n_;
  size_t at_ = 0;
};

}  // namespace


std::string hex64(uint64_t value) {
  static const char* kDigits = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i, value >>= 4) s[i] = kDigits[value & 0xf];
  return s;
}

WeightsWriter::WeightsWriter(int64_t version, uint32_t count) : count_(count) {
  put(bytes_, kWeightsMagic);
  put(bytes_, kWeightsFormatVersion);
  put(bytes_, version);
  put(bytes_, count);
}

void WeightsWriter::add(const std::string& name, const std::vector<int64_t>& shape, const float* data) {
  if (added_ >= count_) throw std::logic_error("WeightsWriter: more parameters than announced");
  if (name.size() > kMaxNameLength || shape.size() > kMaxDims)
    throw std::logic_error("WeightsWriter: name or rank too large for " + name);
  int64_t numel = 1;
  for (int64_t d : shape) {
    if (d < 0) throw std::logic_error("WeightsWriter: negative dimension in " + name);
    numel *= d;
  }
  put(bytes_, static_cast<uint32_t>(name.size()));
  bytes_.insert(bytes_.end(), name.begin(), name.end());
  put(bytes_, static_cast<uint32_t>(shape.size()));
  for (int64_t d : shape) put(bytes_, d);
  const size_t at = bytes_.size();
  const size_t n = static_cast<size_t>(numel) * sizeof(float);
  bytes_.resize(at + n);
  if (n > 0) std::memcpy(bytes_.data() + at, data, n);
  ++added_;
}

std::vector<uint8_t> WeightsWriter::finish() {
  if (added_ != count_) throw std::logic_error("WeightsWriter: fewer parameters than announced");
  put(bytes_, xxh3_64(bytes_.data(), bytes_.size()));
  return std::move(bytes_);
}

WeightsView parse_weights(const uint8_t* bytes, size_t size) {
  if (bytes == nullptr || size < 28) throw std::runtime_error("weights blob too short");
  // The checksum first: a corrupted blob is reported as such, not as whatever field it hit.
  uint64_t stored;
  std::memcpy(&stored, bytes + size - sizeof(uint64_t), sizeof(uint64_t));
  const size_t body = size - sizeof(uint64_t);
  uint32_t format;
  std::memcpy(&format, bytes + sizeof(uint32_t), sizeof(uint32_t));
  // Format 1 (checkpoints written before XXH3) carries FNV-1a 64; the layout is the same.
  const uint64_t computed = format == kWeightsFormatFnv1a ? fnv1a64(bytes, body) : xxh3_64(bytes, body);
  if (computed != stored) throw std::runtime_error("weights blob checksum mismatch");
  Reader r(bytes, body);
  if (r.get<uint32_t>("magic") != kWeightsMagic) throw std::runtime_error("not a weights blob (bad magic)");
  r.get<uint32_t>("format version");
  if (format != kWeightsFormatVersion && format != kWeightsFormatFnv1a)
    throw std::runtime_error("unsupported weights format version " + std::to_string(format));
  WeightsView view;
  view.version = r.get<int64_t>("version");
  const uint32_t count = r.get<uint32_t>("parameter count");
  if (count > body / 8) throw std::runtime_error("weights blob parameter count out of range");
  view.parameters.reserve(count);
  for (uint32_t i = 0; i < count; ++i) {
    ParameterView p;
    const uint32_t name_length = r.get<uint32_t>("name length");
    if (name_length > kMaxNameLength) throw std::runtime_error("weights blob name too long");
    const uint8_t* name = r.take(name_length, "name");
    p.name.assign(reinterpret_cast<const char*>(name), name_length);
    const uint32_t ndim = r.get<uint32_t>("rank");
    if (ndim > kMaxDims) throw std::runtime_error("weights blob rank too large for " + p.name);
    p.numel = 1;
    for (uint32_t d = 0; d < ndim; ++d) {
      const int64_t dim = r.get<int64_t>("dimension");
      if (dim < 0 || (dim > 0 && p.numel > std::numeric_limits<int64_t>::max() / 4 / dim))
        throw std::runtime_error("weights blob dimension out of range for " + p.name);
      p.shape.push_back(dim);
      p.numel *= dim;
    }
    p.data = r.take(static_cast<size_t>(p.numel) * sizeof(float), "data");
    view.parameters.push_back(std::move(p));
  }
  if (r.at() != body) throw std::runtime_error("weights blob has trailing bytes");
  return view;
}

}  // namespace foresight::nets
