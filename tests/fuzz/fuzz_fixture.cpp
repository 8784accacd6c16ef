// Fuzz target: a highway-env scene file (foresight-sim replay, the fidelity tests): JSON text ->
// load_fixture_file -> a few simulation steps with every vehicle's state written out, as
// `foresight-sim replay --out` does.
#include "fuzz_util.hpp"

#include "foresight/sim/fixture.hpp"

#include <algorithm>
#include <string>

namespace {
std::string scene_path;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  foresight::fuzz::quiet_log();
  scene_path = foresight::fuzz::scratch_path("scene.json");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  foresight::fuzz::write_file(scene_path, data, size);
  foresight::fuzz::expect_clean([&] {
    foresight::sim::Fixture f = foresight::sim::load_fixture_file(scene_path);
    foresight::sim::Road& road = *f.road;
    const int steps = std::min(f.n_steps, 3);
    for (int k = 0; k < steps; ++k) {
      road.act();
      road.step(f.dt);
    }
    for (const auto& v : road.vehicles()) (void)foresight::sim::vehicle_state_json(road, v).dump();
  });
  return 0;
}
