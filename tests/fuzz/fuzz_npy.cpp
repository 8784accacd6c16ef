// Fuzz target: the .npy reader (common/npy.hpp) behind the recorded prediction datasets and the
// HPN's data files: the input is written as a file and read back with read_npy.
#include "fuzz_util.hpp"

#include "foresight/common/npy.hpp"

namespace {
std::string npy_path;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  foresight::fuzz::quiet_log();
  npy_path = foresight::fuzz::scratch_path("array.npy");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  foresight::fuzz::write_file(npy_path, data, size);
  foresight::fuzz::expect_clean([&] {
    const foresight::NpyArray a = foresight::read_npy(npy_path);
    const size_t item = a.dtype == "|u1" ? 1 : a.dtype == "<f4" ? 4 : 8;
    if (a.bytes.size() != static_cast<size_t>(a.elements()) * item) std::abort();
  });
  return 0;
}
