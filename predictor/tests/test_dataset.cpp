// Recorder round trip: two short episodes written and read back match what the environment
// produced (shapes, quantised VM values, K, tracks, split by seed).
#include "foresight/common/config.hpp"
#include "foresight/common/npy.hpp"
#include "foresight/common/random.hpp"
#include "foresight/predictor/dataset.hpp"
#include "foresight/predictor/h5_file.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include <unistd.h>

using namespace foresight;
using namespace foresight::predictor;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("foresight_predictor_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

}  // namespace

TEST(PredictorDataset, SplitBySeed) {
  EXPECT_EQ(split_of_seed(0), "train");
  EXPECT_EQ(split_of_seed(7), "train");
  EXPECT_EQ(split_of_seed(18), "validation");
  EXPECT_EQ(split_of_seed(29), "test");
}

TEST(PredictorDataset, RecordTwoEpisodesAndReadBack) {
  const fs::path d = temp_dir("record");
  env::EnvConfig cfg = env::default_env_config(sim::scenario_kind("highway"));
  RecordOptions o;
  o.scenario = "highway";
  o.episodes = 2;
  o.seed = 17;  // seeds 17 (train) and 18 (validation)
  o.policy = "random";
  o.max_steps = 4;
  const nlohmann::json index = record_dataset(cfg, o, d.string());
  ASSERT_EQ(index["episodes"].size(), 2u);
  EXPECT_EQ(index["episodes"][0]["split"], "train");
  EXPECT_EQ(index["episodes"][1]["split"], "validation");

  // Replay the same episodes and compare frame by frame.
  const Dataset all = load_dataset(d.string(), "all");
  const Dataset train = load_dataset(d.string(), "train");
  const env::ObservationConfig& oc = cfg.observation;
  EXPECT_EQ(all.shape.channels, oc.channels());
  EXPECT_EQ(all.shape.height, oc.height);
  EXPECT_EQ(all.shape.width, oc.width);
  EXPECT_EQ(all.shape.k_rows, oc.k_rows());
  const size_t ff = oc.frame_floats(), kf = all.shape.k_floats();
  env::MultiAgentEnv e(cfg);
  size_t seq = 0;
  for (int ep = 0; ep < 2; ++ep) {
    e.reset(o.seed + static_cast<uint64_t>(ep));
    RandomStream rng(o.seed + static_cast<uint64_t>(ep), 11);
    const int n = e.agent_count();
    if (ep == 0) {
      EXPECT_EQ(train.sequences.size(), static_cast<size_t>(n));
    }
    std::vector<sim::MetaAction> actions(n, sim::MetaAction::kIdle);
    std::vector<int> t(n, 0);
    std::vector<bool> stopped(n, false);
    const auto check = [&]() {
      for (int k = 0; k < n; ++k) {
        if (stopped[k]) continue;
        const AgentSequence& s = all.sequences[seq + static_cast<size_t>(k)];
        ASSERT_LT(t[k], s.frames);
        EXPECT_EQ(s.vehicle_id, e.agent(k).vehicle_id);
        const float* vm = e.vm_frame(k, 0);
        double max_err = 0;
        for (size_t i = 0; i < ff; ++i) {
          const double want = std::min(1.0, std::max(0.0, static_cast<double>(vm[i])));
          max_err = std::max(max_err, std::abs(want - s.vm[static_cast<size_t>(t[k]) * ff + i]));
        }
        EXPECT_LE(max_err, 0.5 / 255 + 1e-6);
        const float* km = e.k_frame(k, 0);
        for (size_t i = 0; i < kf; ++i) EXPECT_EQ(km[i], s.k[static_cast<size_t>(t[k]) * kf + i]);
        ++t[k];
        if (e.agent(k).done) stopped[k] = true;
      }
    };
    check();
    int steps = 0;
    while (!e.episode_done() && steps < o.max_steps) {
      for (auto& a : actions) a = static_cast<sim::MetaAction>(rng.integer(sim::kActionCount));
      e.step(actions.data());
      ++steps;
      check();
    }
    for (int k = 0; k < n; ++k) EXPECT_EQ(all.sequences[seq + static_cast<size_t>(k)].frames, t[k]);
    // Tracks: (steps + 1) samples per vehicle present, columns id, t, x, y, v, psi.
    const NpyArray tr = read_entry_array(d.string(), index["episodes"][ep], index["episodes"][ep], "tracks");
    ASSERT_EQ(tr.shape.size(), 2u);
    EXPECT_EQ(tr.shape[1], 6);
    const auto& vehicles = e.simulation().road().vehicles();
    const int64_t rows = tr.shape[0];
    ASSERT_GE(rows, static_cast<int64_t>(vehicles.size()));
    const double* last = tr.f64() + (rows - static_cast<int64_t>(vehicles.size())) * 6;
    for (size_t v = 0; v < vehicles.size(); ++v) {
      EXPECT_EQ(last[v * 6 + 0], vehicles[v].id);
      EXPECT_DOUBLE_EQ(last[v * 6 + 1], e.simulation().time());
      EXPECT_DOUBLE_EQ(last[v * 6 + 2], vehicles[v].position.x);
      EXPECT_DOUBLE_EQ(last[v * 6 + 3], vehicles[v].position.y);
      EXPECT_DOUBLE_EQ(last[v * 6 + 4], vehicles[v].speed);
      EXPECT_DOUBLE_EQ(last[v * 6 + 5], vehicles[v].heading);
    }
    seq += static_cast<size_t>(n);
  }
  EXPECT_EQ(seq, all.sequences.size());

  // Samples: window 3, the first frame repeated before the start; target = next frame.
  const SampleSet s = make_samples(all, 3);
  int expected = 0;
  for (const auto& q : all.sequences) expected += q.frames - 1;
  ASSERT_EQ(s.count, expected);
  const AgentSequence& q0 = all.sequences[0];
  for (size_t i = 0; i < ff; ++i) {
    ASSERT_EQ(s.vm_in[i], q0.vm[i]);            // sample 0, window slot 0 = frame 0 (padding)
    ASSERT_EQ(s.vm_in[2 * ff + i], q0.vm[i]);   // slot 2 = frame 0 (current)
    ASSERT_EQ(s.vm_out[i], q0.vm[ff + i]);      // target = frame 1
  }
  // A gathered batch is the same as the corresponding samples of make_samples.
  const std::vector<SampleRef> refs = sample_refs(all);
  ASSERT_EQ(refs.size(), static_cast<size_t>(s.count));
  const SampleRef pick[2] = {refs[refs.size() - 1], refs[1]};
  SampleSet g;
  gather_samples(all, 3, pick, 2, &g);
  ASSERT_EQ(g.count, 2);
  const size_t last = refs.size() - 1;
  for (size_t i = 0; i < 3 * ff; ++i) {
    ASSERT_EQ(g.vm_in[i], s.vm_in[last * 3 * ff + i]);
    ASSERT_EQ(g.vm_in[3 * ff + i], s.vm_in[1 * 3 * ff + i]);
  }
  for (size_t i = 0; i < kf; ++i) ASSERT_EQ(g.k_out[kf + i], s.k_out[kf + i]);
  const SampleRef bad{0, all.sequences[0].frames - 1};  // no next frame
  EXPECT_THROW(gather_samples(all, 3, &bad, 1, &g), std::out_of_range);
  fs::remove_all(d);
}

// H5File: the three dtypes whole and by rows, attributes, and errors that name the file.
TEST(PredictorH5File, RoundTripsRowsAndAttributes) {
  const fs::path d = temp_dir("h5file");
  fs::create_directories(d);
  const std::string path = (d / "a.h5").string();
  // Generate
  std::vector<uint8_t> u(5 * 2 * 3);
  for (size_t i = 0; i < u.size(); ++i) u[i] = static_cast<uint8_t>(i * 7);
  const std::vector<float> f{1.5f, -2.f, 3.25f, 0.f};
  const std::vector<double> g{1e-300, -4.5, 2.0};
  {
    H5File h = H5File::create(path);
    h.write("/g/u", u.data(), {5, 2, 3}, 1, 1);
    h.write("/g/f", f.data(), {2, 2}, 64, 1);
    h.write("/d", g.data(), {3}, 2, 0);
    h.write("/empty", g.data(), {0, 7}, 16, 1);
    h.set_attribute("/", "rate", 5.0);
    h.set_attribute("/g/u", "scale", 0.25);
  }
  // Check
  const H5File h = H5File::open(path);
  const NpyArray all = h.read("/g/u");
  EXPECT_EQ(all.dtype, "|u1");
  EXPECT_EQ(all.shape, (std::vector<int64_t>{5, 2, 3}));
  EXPECT_EQ(all.bytes, u);
  const NpyArray rows = h.read("/g/u", 3, 2);
  EXPECT_EQ(rows.shape, (std::vector<int64_t>{2, 2, 3}));
  EXPECT_EQ(std::vector<uint8_t>(rows.bytes.begin(), rows.bytes.end()), std::vector<uint8_t>(u.begin() + 18, u.end()));
  const NpyArray fa = h.read("/g/f");
  EXPECT_EQ(fa.dtype, "<f4");
  for (size_t i = 0; i < f.size(); ++i) EXPECT_EQ(fa.f32()[i], f[i]);
  const NpyArray da = h.read("/d", 1);
  EXPECT_EQ(da.dtype, "<f8");
  ASSERT_EQ(da.shape, (std::vector<int64_t>{2}));
  EXPECT_EQ(da.f64()[0], -4.5);
  EXPECT_EQ(h.read("/empty").shape, (std::vector<int64_t>{0, 7}));
  EXPECT_EQ(h.shape("/g/f"), (std::vector<int64_t>{2, 2}));
  EXPECT_EQ(h.attribute("/", "rate"), 5.0);
  EXPECT_EQ(h.attribute("/g/u", "scale"), 0.25);
  auto message = [](const std::function<void()>& run) {
    try {
      run();
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message([&] { h.read("/g/u", 4, 2); }).find("a.h5: /g/u: rows [4, 6) outside [0, 5)"), std::string::npos);
  EXPECT_NE(message([&] { h.read("/nope"); }).find("no dataset /nope"), std::string::npos);
  EXPECT_NE(message([&] { H5File::open((d / "missing.h5").string()); }).find("missing.h5"), std::string::npos);
  fs::remove_all(d);
}

// One HDF5 file per split; a partial read of frames equals the same frames of the whole read; a
// dataset of .npy files (version 1, from before HDF5) reads the same as the HDF5 one.
TEST(PredictorDataset, SplitFilesPartialReadsAndNpyDatasets) {
  // Generate
  const fs::path d = temp_dir("h5");
  env::EnvConfig cfg = env::default_env_config(sim::scenario_kind("highway"));
  RecordOptions o;
  o.episodes = 2;
  o.seed = 17;  // train, validation
  o.max_steps = 5;
  const nlohmann::json index = record_dataset(cfg, o, d.string());
  // Check
  EXPECT_TRUE(fs::exists(d / "train.h5"));
  EXPECT_TRUE(fs::exists(d / "validation.h5"));
  EXPECT_FALSE(fs::exists(d / "test.h5"));
  const Dataset all = load_dataset(d.string(), "all");
  const size_t ff = all.shape.frame_floats(), kf = all.shape.k_floats();
  const AgentSequence part = read_agent_frames(d.string(), 1, 0, 2, 3);
  ASSERT_EQ(part.frames, 3);
  const AgentSequence& whole = all.sequences[index["episodes"][0]["agents"].size()];  // episode 1, agent 0
  EXPECT_EQ(part.vehicle_id, whole.vehicle_id);
  for (size_t i = 0; i < 3 * ff; ++i) ASSERT_EQ(part.vm[i], whole.vm[2 * ff + i]);
  for (size_t i = 0; i < 3 * kf; ++i) ASSERT_EQ(part.k[i], whole.k[2 * kf + i]);
  EXPECT_THROW(read_agent_frames(d.string(), 1, 0, whole.frames - 1, 2), std::runtime_error);

  // The same recording as .npy files with a version 1 index.
  const fs::path v1 = temp_dir("npy_v1");
  nlohmann::json old = index;
  old["version"] = 1;
  old.erase("storage");
  for (auto& ep : old["episodes"]) {
    const std::string rel = ep["split"].get<std::string>() + "/episode_" + std::to_string(ep["seed"].get<uint64_t>());
    fs::create_directories(v1 / rel);
    for (const char* key : {"tracks", "kinematics"}) {
      const NpyArray a = read_entry_array(d.string(), ep, ep, key);
      write_npy((v1 / rel / (std::string(key) + ".npy")).string(), a.f64(), a.shape);
      ep[key] = rel + "/" + key + ".npy";
    }
    for (auto& ag : ep["agents"]) {
      const std::string stem = rel + "/agent" + std::to_string(ag["agent"].get<int>());
      const NpyArray vm = read_entry_array(d.string(), ep, ag, "vm"), k = read_entry_array(d.string(), ep, ag, "k");
      write_npy((v1 / (stem + "_vm.npy")).string(), vm.u8(), vm.shape);
      write_npy((v1 / (stem + "_k.npy")).string(), k.f32(), k.shape);
      ag["vm"] = stem + "_vm.npy", ag["k"] = stem + "_k.npy";
    }
    ep.erase("file");
    ep["path"] = rel;
  }
  std::ofstream(v1 / "index.json") << old.dump(1);
  const Dataset from_npy = load_dataset(v1.string(), "all");
  ASSERT_EQ(from_npy.sequences.size(), all.sequences.size());
  for (size_t q = 0; q < all.sequences.size(); ++q) {
    EXPECT_EQ(from_npy.sequences[q].vm, all.sequences[q].vm);
    EXPECT_EQ(from_npy.sequences[q].k, all.sequences[q].k);
  }
  const AgentSequence part_npy = read_agent_frames(v1.string(), 1, 0, 2, 3);
  EXPECT_EQ(part_npy.vm, part.vm);
  const std::vector<VehicleTrack> tracks = load_kinematic_tracks(d.string(), "all");
  const std::vector<VehicleTrack> tracks_npy = load_kinematic_tracks(v1.string(), "all");
  ASSERT_EQ(tracks_npy.size(), tracks.size());
  for (size_t i = 0; i < tracks.size(); ++i) EXPECT_EQ(tracks_npy[i].track.size(), tracks[i].track.size());
  fs::remove_all(d);
  fs::remove_all(v1);
}

// Kinematics: every vehicle at the kinematic rate (5 Hz), uniform, AV flags set, and at the
// policy instants the same states as the tracks.
TEST(PredictorDataset, KinematicTracksAtTheKinematicRate) {
  const fs::path d = temp_dir("kinematics");
  env::EnvConfig cfg = env::default_env_config(sim::scenario_kind("highway"));
  RecordOptions o;
  o.episodes = 1;
  o.seed = 3;
  o.max_steps = 5;
  record_dataset(cfg, o, d.string());
  EXPECT_DOUBLE_EQ(dataset_kinematic_rate(d.string()), cfg.observation.kinematic_rate);
  const std::vector<VehicleTrack> tracks = load_kinematic_tracks(d.string(), "all");
  ASSERT_FALSE(tracks.empty());
  const double dt = 1.0 / cfg.observation.kinematic_rate;
  int avs = 0;
  size_t longest = 0;
  for (const VehicleTrack& v : tracks) {
    EXPECT_EQ(v.seed, 3u);
    avs += v.is_av ? 1 : 0;
    longest = std::max(longest, v.track.size());
    for (size_t i = 1; i < v.track.size(); ++i) ASSERT_NEAR(v.track[i].t - v.track[i - 1].t, dt, 1e-9);
  }
  env::MultiAgentEnv e(cfg);
  e.reset(3);
  EXPECT_EQ(avs, e.agent_count());
  // 5 policy steps of 1 s: samples at 0, 0.2, ..., 5.0 s for a vehicle present throughout.
  EXPECT_EQ(longest, static_cast<size_t>(std::lround(o.max_steps * cfg.observation.kinematic_rate)) + 1);

  const nlohmann::json index = load_json_file((d / "index.json").string());
  const NpyArray tr = read_entry_array(d.string(), index["episodes"][0], index["episodes"][0], "tracks");
  int matched = 0;
  for (int64_t r = 0; r < tr.shape[0]; ++r) {
    const double* row = tr.f64() + r * 6;
    for (const VehicleTrack& v : tracks) {
      if (v.vehicle_id != static_cast<int>(row[0])) continue;
      for (const KinematicState& s : v.track) {
        if (std::abs(s.t - row[1]) > 1e-9) continue;
        EXPECT_DOUBLE_EQ(s.x, row[2]);
        EXPECT_DOUBLE_EQ(s.v, row[4]);
        ++matched;
      }
    }
  }
  EXPECT_EQ(matched, tr.shape[0]);
  fs::remove_all(d);
}

TEST(PredictorDataset, TrackWindows) {
  Track t;
  for (int i = 0; i < 10; ++i) t.push_back({0.2 * i, 1.0 * i, 0, 5, 0});
  const std::vector<TrackWindow> w = make_track_windows({t, Track(t.begin(), t.begin() + 4)}, 3, 2, 2);
  ASSERT_EQ(w.size(), 3u);  // starts 0, 2, 4 of the long track; the short one is too short
  EXPECT_EQ(w[1].history.front().x, 2.0);
  EXPECT_EQ(w[1].future.front().x, 5.0);
  EXPECT_EQ(w[2].future.back().x, 8.0);
  EXPECT_THROW(make_track_windows({t}, 1, 2, 1), std::invalid_argument);
}
