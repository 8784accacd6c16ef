// Prediction datasets: MultiAgentEnv episodes recorded as per-AV VelocityMap and K sequences plus
// every vehicle's kinematic track, in one HDF5 file per split with a JSON index (layout in
// predictor/README.md; datasets of .npy files from before are still read), and the
// (window, next frame) samples the HPN trains on.
#pragma once

#include "foresight/common/npy.hpp"
#include "foresight/env/env.hpp"
#include "foresight/predictor/track.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace foresight::predictor {

struct RecordOptions {
  std::string scenario = "highway";
  int episodes = 1;
  uint64_t seed = 0;            ///< episode e runs with seed + e
  std::string policy = "idle";  ///< idle | random (AV actions)
  int max_steps = 0;            ///< 0: run each episode to its end
  double vm_max = 1.0;          ///< VM value stored as 255 (values are clipped to [0, vm_max])
};

/// "train" (seed % 10 in 0..7), "validation" (8) or "test" (9).
std::string split_of_seed(uint64_t seed);

/// Records `options.episodes` episodes into `dir` (created): dir/<split>.h5 and dir/index.json.
/// Returns the index written.
nlohmann::json record_dataset(const env::EnvConfig& config, const RecordOptions& options, const std::string& dir);

/// One AV's sequence: frames[t] is the observation after t policy steps (t = 0 at reset).
struct AgentSequence {
  int vehicle_id = -1;
  int frames = 0;
  std::vector<float> vm;  ///< frames x C x H x W, dequantised to [0, vm_max]
  std::vector<float> k;   ///< frames x rows x 5
};

struct DatasetShape {
  int channels = 0, height = 0, width = 0, k_rows = 0;
  size_t frame_floats() const { return static_cast<size_t>(channels) * height * width; }
  size_t k_floats() const { return static_cast<size_t>(k_rows) * 5; }
};

struct Dataset {
  DatasetShape shape;
  std::vector<AgentSequence> sequences;
};

/// Reads every episode of `split` ("train", "validation", "test" or "all") listed in dir/index.json.
Dataset load_dataset(const std::string& dir, const std::string& split);

/// One vehicle's whole kinematic track in one episode, at the dataset's `kinematic_rate`
/// (the environment's kinematic history rate, 5 Hz by default), world coordinates.
struct VehicleTrack {
  uint64_t seed = 0;   ///< the episode's seed
  int vehicle_id = -1;
  bool is_av = false;
  Track track;
};

/// Every vehicle track of the episodes of `split` ("train", "validation", "test" or "all") from
/// each episode's kinematics array. Throws std::runtime_error for a dataset without kinematics
/// (recorded before they were added) or a malformed file.
std::vector<VehicleTrack> load_kinematic_tracks(const std::string& dir, const std::string& split);
/// The kinematic sampling rate [Hz] of a dataset (index.json `kinematic_rate`).
double dataset_kinematic_rate(const std::string& dir);

/// Frames [first, first + count) of agent `agent` of the `episode`-th episode of dir/index.json: a
/// partial read (HDF5 decompresses only those frames' chunks). Throws std::runtime_error for
/// frames or entries that do not exist.
AgentSequence read_agent_frames(const std::string& dir, size_t episode, int agent, int first, int count);
/// Array `key` of `entry`, whole, in its stored dtype: `entry` is an index.json episode (keys
/// "tracks": rows id, t, x, y, v, psi; "kinematics": the same and is_av) or one of its agents
/// (keys "vm": uint8 frames, "k": float32 frames).
NpyArray read_entry_array(const std::string& dir, const nlohmann::json& episode, const nlohmann::json& entry,
                          const std::string& key);

/// Training samples: inputs are the `window` frames ending at t (oldest first, the first frame
/// repeated before the sequence start, as the environment pads), targets frame t + 1.
struct SampleSet {
  DatasetShape shape;
  int window = 1;
  int count = 0;
  std::vector<float> vm_in;   ///< count x window x C x H x W
  std::vector<float> k_in;    ///< count x window x rows x 5
  std::vector<float> vm_out;  ///< count x C x H x W
  std::vector<float> k_out;   ///< count x rows x 5
};
/// Every sample of `data` as a (sequence, t) pair, in order.
struct SampleRef {
  int sequence = 0;
  int t = 0;
};
std::vector<SampleRef> sample_refs(const Dataset& data);
/// The samples `refs[0..n)` in SampleSet's layout, into `out` (arrays replaced; memory is per
/// batch, not per dataset: what `foresight-predict train` uses).
void gather_samples(const Dataset& data, int window, const SampleRef* refs, int n, SampleSet* out);
/// All samples at once (gather_samples over sample_refs).
SampleSet make_samples(const Dataset& data, int window);

}  // namespace foresight::predictor
