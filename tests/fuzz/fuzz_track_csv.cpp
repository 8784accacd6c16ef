// Fuzz target: a kinematic track CSV (foresight-predict kinematics --in TRACK.csv): the text goes
// through parse_track_csv, then, as the CLI does, the prediction times up to a horizon and the
// constant-speed and constant-acceleration predictors (the GP ones fit per call: too slow here).
// The first input byte picks the horizon among the CLI's range [0.01, 3600] s.
#include "fuzz_util.hpp"

#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/track.hpp"

#include <sstream>
#include <string>

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  foresight::fuzz::quiet_log();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace foresight::predictor;
  if (size < 1) return 0;
  static const double kHorizons[4] = {0.01, 2.0, 60.0, 3600.0};
  const double horizon = kHorizons[data[0] & 3];
  std::istringstream in(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
  foresight::fuzz::expect_clean([&] {
    const Track track = parse_track_csv(in, "fuzz.csv");
    (void)sampling_interval(track);
    const std::vector<double> times = horizon_times(track, horizon);
    for (const char* method : {"cs", "ca"}) {
      auto p = make_kinematic_predictor(method);
      const Track out = p->predict(track, times);
      if (out.size() != times.size()) std::abort();
    }
  });
  return 0;
}
