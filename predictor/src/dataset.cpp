#include "foresight/predictor/dataset.hpp"

#include "foresight/common/atomic_file.hpp"
#include "foresight/common/frame_codec.hpp"

#include "foresight/common/config.hpp"
#include "foresight/common/npy.hpp"
#include "foresight/common/random.hpp"
#include "foresight/predictor/h5_file.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>

namespace foresight::predictor {

namespace fs = std::filesystem;

namespace {

// Storage (predictor/README.md "Dataset files"): frames one per chunk so that a minibatch read
// decompresses only its frames; deflate level 1 (level 4 saves 7 % more at twice the CPU).
constexpr int kDeflate = 1;
constexpr int64_t kKChunkFrames = 64;      // K frames are 180 bytes: 64 per chunk
constexpr int64_t kTrackChunkRows = 4096;  // tracks and kinematics are read whole

// The HDF5 files of one read, each opened once.
class FileCache {
 public:
  explicit FileCache(std::string dir) : dir_(std::move(dir)) {}
  const H5File& get(const std::string& name) {
    auto it = files_.find(name);
    if (it == files_.end()) it = files_.emplace(name, H5File::open((fs::path(dir_) / name).string())).first;
    return it->second;
  }

 private:
  std::string dir_;
  std::map<std::string, H5File> files_;
};

// Rows [first, first + rows) (rows < 0: all) of array `key` of an index episode entry: a dataset
// in the episode's split file, or (datasets of version 1) a .npy file under dir.
NpyArray read_entry(const std::string& dir, const nlohmann::json& episode, const nlohmann::json& entry,
                    const std::string& key, FileCache* files, int64_t first = 0, int64_t rows = -1) {
  const std::string name = entry.at(key).get<std::string>();
  if (episode.contains("file")) return files->get(episode.at("file").get<std::string>()).read(name, first, rows);
  NpyArray a = read_npy((fs::path(dir) / name).string());
  if (first == 0 && rows < 0) return a;
  const int64_t total = a.shape.empty() ? 0 : a.shape[0];
  if (rows < 0) rows = total - first;
  if (first < 0 || rows < 0 || first + rows > total) throw std::runtime_error(name + ": rows out of range");
  const size_t row_bytes = a.bytes.size() / static_cast<size_t>(std::max<int64_t>(1, total));
  a.bytes.erase(a.bytes.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(first + rows) * row_bytes),
                a.bytes.end());
  a.bytes.erase(a.bytes.begin(), a.bytes.begin() + static_cast<std::ptrdiff_t>(static_cast<size_t>(first) * row_bytes));
  a.shape[0] = rows;
  return a;
}

// The frame code of a dataset: its value_max (older indexes give only vm_scale = value_max / 255).
FrameCodec codec_of(const nlohmann::json& index) {
  return FrameCodec(index.contains("frame_value_max") ? index.at("frame_value_max").get<double>()
                                                      : index.at("vm_scale").get<double>() * 255.0);
}

// VM (dequantised) and K of frames [first, first + count) of one agent entry, checked against the
// index's shapes.
void read_agent(const std::string& dir, const nlohmann::json& episode, const nlohmann::json& agent,
                const DatasetShape& shape, const FrameCodec& codec, int first, int count, FileCache* files, AgentSequence* s) {
  const NpyArray vm = read_entry(dir, episode, agent, "vm", files, first, count);
  const NpyArray k = read_entry(dir, episode, agent, "k", files, first, count);
  const std::vector<int64_t> want_vm{count, shape.channels, shape.height, shape.width};
  const std::vector<int64_t> want_k{count, shape.k_rows, 5};
  if (vm.dtype != "|u1" || vm.shape != want_vm || k.dtype != "<f4" || k.shape != want_k) {
    throw std::runtime_error(agent.at("vm").get<std::string>() + ": shape or dtype does not match the index");
  }
  s->vm.resize(static_cast<size_t>(vm.elements()));
  codec.decode(vm.u8(), s->vm.size(), s->vm.data());
  s->k.assign(k.f32(), k.f32() + k.elements());
}

DatasetShape shape_of(const nlohmann::json& index) {
  DatasetShape d;
  d.channels = index.at("vm_shape").at(0).get<int>();
  d.height = index.at("vm_shape").at(1).get<int>();
  d.width = index.at("vm_shape").at(2).get<int>();
  d.k_rows = index.at("k_shape").at(0).get<int>();
  return d;
}

}  // namespace

std::string split_of_seed(uint64_t seed) {
  const uint64_t r = seed % 10;
  return r <= 7 ? "train" : r == 8 ? "validation" : "test";
}

namespace {

/// One recorded episode: per AV its frames (in the frame code) and K matrices, every vehicle's
/// track per policy step and at the kinematic rate.
struct EpisodeRecording {
  int steps = 0;
  std::vector<std::vector<uint8_t>> vm;
  std::vector<std::vector<float>> km;
  std::vector<int> frames;
  std::vector<bool> stopped;
  std::vector<double> track;  // rows id, t, x, y, v, psi
  // Every vehicle at the kinematic rate: the environment keeps history_seconds of samples per
  // vehicle, more than one policy step, so each step appends the samples newer than the last.
  std::vector<double> kin;    // rows id, t, x, y, v, psi, is_av
  std::vector<double> kin_last_t;
  std::vector<env::KinematicSample> kin_buf = std::vector<env::KinematicSample>(256);
  std::vector<char> is_av;

  explicit EpisodeRecording(const env::MultiAgentEnv& e) {
    const int n = e.agent_count();
    vm.resize(n);
    km.resize(n);
    frames.assign(n, 0);
    stopped.assign(n, false);
    for (int k = 0; k < n; ++k) {
      const int id = e.agent(k).vehicle_id;
      if (id >= static_cast<int>(is_av.size())) is_av.resize(id + 1, 0);
      is_av[id] = 1;
    }
  }

  void observe(const env::MultiAgentEnv& e, const FrameCodec& codec) {
    const env::ObservationConfig& oc = e.config().observation;
    const size_t ff = oc.frame_floats(), kf = static_cast<size_t>(oc.k_rows()) * env::ObservationConfig::kColumns;
    for (int k = 0; k < e.agent_count(); ++k) {
      if (stopped[k]) continue;
      const float* f = e.vm_frame(k, 0);
      const size_t at = vm[k].size();
      vm[k].resize(at + ff);
      codec.encode(f, ff, vm[k].data() + at);
      const float* kk = e.k_frame(k, 0);
      km[k].insert(km[k].end(), kk, kk + kf);
      ++frames[k];
      if (e.agent(k).done) stopped[k] = true;  // its last frame is the one it ended in
    }
    const double t = e.simulation().time();
    for (const sim::Vehicle& v : e.simulation().road().vehicles()) {
      track.insert(track.end(), {static_cast<double>(v.id), t, v.position.x, v.position.y, v.speed, v.heading});
      if (v.id >= static_cast<int>(kin_last_t.size())) kin_last_t.resize(v.id + 1, -1e300);
      const int got = e.kinematic_track(v.id, kin_buf.data(), static_cast<int>(kin_buf.size()));
      const double av = v.id < static_cast<int>(is_av.size()) && is_av[v.id] ? 1.0 : 0.0;
      for (int i = 0; i < got; ++i) {
        const env::KinematicSample& q = kin_buf[i];
        if (q.t <= kin_last_t[v.id] + 1e-9) continue;
        kin.insert(kin.end(), {static_cast<double>(v.id), q.t, q.x, q.y, q.v, q.psi, av});
        kin_last_t[v.id] = q.t;
      }
    }
  }
};

/// The episode of `seed` under o.policy (idle or random AV actions), up to o.max_steps.
EpisodeRecording record_episode(env::MultiAgentEnv& e, const RecordOptions& o, uint64_t seed, const FrameCodec& codec) {
  RandomStream rng(seed, 11);
  e.reset(seed);
  EpisodeRecording rec(e);
  rec.observe(e, codec);
  std::vector<sim::MetaAction> actions(e.agent_count(), sim::MetaAction::kIdle);
  while (!e.episode_done() && (o.max_steps <= 0 || rec.steps < o.max_steps)) {
    if (o.policy == "random") {
      for (auto& a : actions) a = static_cast<sim::MetaAction>(rng.integer(sim::kActionCount));
    }
    e.step(actions.data());
    ++rec.steps;
    rec.observe(e, codec);
  }
  return rec;
}

/// Writes `rec` into `h5` under /episode_<seed>; returns its index entry.
nlohmann::json write_episode(H5File& h5, const env::MultiAgentEnv& e, const EpisodeRecording& rec, uint64_t seed,
                             const std::string& split) {
  const env::ObservationConfig& oc = e.config().observation;
  const int C = oc.channels(), H = oc.height, W = oc.width, R = oc.k_rows();
  const std::string group = "/episode_" + std::to_string(seed);
  nlohmann::json entry{{"seed", seed}, {"split", split}, {"file", split + ".h5"}, {"path", group}, {"steps", rec.steps}};
  entry["agents"] = nlohmann::json::array();
  for (int k = 0; k < e.agent_count(); ++k) {
    const std::string vm_name = group + "/agent" + std::to_string(k) + "/vm";
    const std::string k_name = group + "/agent" + std::to_string(k) + "/k";
    h5.write(vm_name, rec.vm[k].data(), {rec.frames[k], C, H, W}, 1, kDeflate);
    h5.write(k_name, rec.km[k].data(), {rec.frames[k], R, env::ObservationConfig::kColumns}, kKChunkFrames, kDeflate);
    entry["agents"].push_back({{"agent", k}, {"vehicle_id", e.agent(k).vehicle_id}, {"frames", rec.frames[k]},
                               {"vm", vm_name}, {"k", k_name}});
  }
  h5.set_attribute(group, "steps", rec.steps);
  const std::string tr_name = group + "/tracks";
  h5.write(tr_name, rec.track.data(), {static_cast<int64_t>(rec.track.size() / 6), 6}, kTrackChunkRows, kDeflate);
  entry["tracks"] = tr_name;
  const std::string kin_name = group + "/kinematics";
  h5.write(kin_name, rec.kin.data(), {static_cast<int64_t>(rec.kin.size() / 7), 7}, kTrackChunkRows, kDeflate);
  entry["kinematics"] = kin_name;
  return entry;
}

}  // namespace

nlohmann::json record_dataset(const env::EnvConfig& config, const RecordOptions& o, const std::string& dir) {
  if (o.policy != "idle" && o.policy != "random") {
    throw std::invalid_argument("policy must be idle or random, got '" + o.policy + "'");
  }
  if (o.episodes < 1) throw std::invalid_argument("episodes must be at least 1");
  if (!(o.vm_max > 0)) throw std::invalid_argument("vm_max must be positive");
  fs::create_directories(dir);
  env::MultiAgentEnv e(config);
  const env::ObservationConfig& oc = config.observation;

  nlohmann::json index;
  index["format"] = "foresight-prediction-dataset";
  index["version"] = 2;  // 1: .npy files per agent (still read)
  index["storage"] = "hdf5";
  index["scenario"] = o.scenario;
  index["policy"] = o.policy;
  index["vm_shape"] = {oc.channels(), oc.height, oc.width};
  index["k_shape"] = {oc.k_rows(), env::ObservationConfig::kColumns};
  const FrameCodec codec(o.vm_max);  // the frame code of the actors and the replay
  index["vm_scale"] = o.vm_max / 255.0;
  index["frame_value_max"] = o.vm_max;
  index["policy_frequency"] = config.scenario.policy_frequency;
  index["kinematic_rate"] = oc.kinematic_rate;
  index["episodes"] = nlohmann::json::array();
  std::map<std::string, H5File> files;  // split -> DIR/<split>.h5, created at its first episode

  for (int ep = 0; ep < o.episodes; ++ep) {
    const uint64_t seed = o.seed + static_cast<uint64_t>(ep);
    const EpisodeRecording rec = record_episode(e, o, seed, codec);
    const std::string split = split_of_seed(seed);
    auto file = files.find(split);
    if (file == files.end()) {
      file = files.emplace(split, H5File::create((fs::path(dir) / (split + ".h5")).string())).first;
      file->second.set_attribute("/", "vm_scale", o.vm_max / 255.0);
      file->second.set_attribute("/", "policy_frequency", config.scenario.policy_frequency);
      file->second.set_attribute("/", "kinematic_rate", oc.kinematic_rate);
    }
    index["episodes"].push_back(write_episode(file->second, e, rec, seed, split));
  }
  files.clear();  // closes the .h5 files before the index names them
  write_text_atomic((fs::path(dir) / "index.json").string(), index.dump(1) + "\n");
  return index;
}

Dataset load_dataset(const std::string& dir, const std::string& split) {
  const std::string index_path = (fs::path(dir) / "index.json").string();
  const nlohmann::json index = load_json_file(index_path);
  Dataset d;
  FileCache files(dir);
  try {
    d.shape = shape_of(index);
    const FrameCodec codec = codec_of(index);
    for (const auto& ep : index.at("episodes")) {
      if (split != "all" && ep.at("split").get<std::string>() != split) continue;
      for (const auto& ag : ep.at("agents")) {
        AgentSequence s;
        s.vehicle_id = ag.at("vehicle_id").get<int>();
        s.frames = ag.at("frames").get<int>();
        read_agent(dir, ep, ag, d.shape, codec, 0, s.frames, &files, &s);
        d.sequences.push_back(std::move(s));
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(index_path + ": " + e.what());
  }
  return d;
}

double dataset_kinematic_rate(const std::string& dir) {
  const std::string index_path = (fs::path(dir) / "index.json").string();
  const nlohmann::json index = load_json_file(index_path);
  if (!index.contains("kinematic_rate")) {
    throw std::runtime_error(index_path + ": no 'kinematic_rate' (recorded before the kinematic tracks existed; record again)");
  }
  return index.at("kinematic_rate").get<double>();
}

std::vector<VehicleTrack> load_kinematic_tracks(const std::string& dir, const std::string& split) {
  const std::string index_path = (fs::path(dir) / "index.json").string();
  const nlohmann::json index = load_json_file(index_path);
  std::vector<VehicleTrack> out;
  FileCache files(dir);
  try {
    for (const auto& ep : index.at("episodes")) {
      if (split != "all" && ep.at("split").get<std::string>() != split) continue;
      if (!ep.contains("kinematics")) {
        throw std::runtime_error(index_path + ": episode " + std::to_string(ep.at("seed").get<uint64_t>()) +
                                 " has no kinematics (recorded by an older version; record again)");
      }
      const std::string name = ep.at("kinematics").get<std::string>();
      const NpyArray a = read_entry(dir, ep, ep, "kinematics", &files);
      if (a.dtype != "<f8" || a.shape.size() != 2 || a.shape[1] != 7) {
        throw std::runtime_error(name + ": expected float64 [N][7] (id, t, x, y, v, psi, is_av)");
      }
      const uint64_t seed = ep.at("seed").get<uint64_t>();
      std::vector<int> slot;  // vehicle id -> index in out (this episode)
      const size_t first = out.size();
      const double* r = a.f64();
      for (int64_t i = 0; i < a.shape[0]; ++i, r += 7) {
        const int id = static_cast<int>(r[0]);
        if (id < 0 || r[0] != id) throw std::runtime_error(name + ": row " + std::to_string(i) + ": bad vehicle id");
        if (id >= static_cast<int>(slot.size())) slot.resize(id + 1, -1);
        if (slot[id] < 0) {
          slot[id] = static_cast<int>(out.size() - first);
          out.push_back({seed, id, r[6] != 0.0, {}});
        }
        Track& t = out[first + static_cast<size_t>(slot[id])].track;
        if (!t.empty() && !(r[1] > t.back().t)) {
          throw std::runtime_error(name + ": row " + std::to_string(i) + ": time does not increase for vehicle " +
                                   std::to_string(id));
        }
        t.push_back({r[1], r[2], r[3], r[4], r[5]});
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(index_path + ": " + e.what());
  }
  return out;
}

NpyArray read_entry_array(const std::string& dir, const nlohmann::json& episode, const nlohmann::json& entry,
                          const std::string& key) {
  FileCache files(dir);
  return read_entry(dir, episode, entry, key, &files);
}

AgentSequence read_agent_frames(const std::string& dir, size_t episode, int agent, int first, int count) {
  const std::string index_path = (fs::path(dir) / "index.json").string();
  const nlohmann::json index = load_json_file(index_path);
  FileCache files(dir);
  AgentSequence s;
  try {
    const nlohmann::json& ep = index.at("episodes").at(episode);
    const nlohmann::json& ag = ep.at("agents").at(static_cast<size_t>(agent));
    s.vehicle_id = ag.at("vehicle_id").get<int>();
    s.frames = count;
    read_agent(dir, ep, ag, shape_of(index), codec_of(index), first, count, &files, &s);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(index_path + ": " + e.what());
  }
  return s;
}

std::vector<SampleRef> sample_refs(const Dataset& data) {
  std::vector<SampleRef> refs;
  for (size_t q = 0; q < data.sequences.size(); ++q) {
    for (int t = 0; t + 1 < data.sequences[q].frames; ++t) refs.push_back({static_cast<int>(q), t});
  }
  return refs;
}

void gather_samples(const Dataset& data, int window, const SampleRef* refs, int n, SampleSet* s) {
  if (window < 1) throw std::invalid_argument("window must be at least 1");
  s->shape = data.shape;
  s->window = window;
  s->count = 0;
  s->vm_in.clear(), s->k_in.clear(), s->vm_out.clear(), s->k_out.clear();
  const size_t ff = data.shape.frame_floats(), kf = data.shape.k_floats();
  for (int i = 0; i < n; ++i) {
    const SampleRef r = refs[i];
    if (r.sequence < 0 || static_cast<size_t>(r.sequence) >= data.sequences.size()) {
      throw std::out_of_range("sample sequence out of range");
    }
    const AgentSequence& q = data.sequences[static_cast<size_t>(r.sequence)];
    const int t = r.t;
    if (t < 0 || t + 1 >= q.frames) throw std::out_of_range("sample time out of range");
    for (int w = 0; w < window; ++w) {
      const int src = std::max(0, t - window + 1 + w);
      s->vm_in.insert(s->vm_in.end(), q.vm.begin() + static_cast<std::ptrdiff_t>(src * ff),
                      q.vm.begin() + static_cast<std::ptrdiff_t>((src + 1) * ff));
      s->k_in.insert(s->k_in.end(), q.k.begin() + static_cast<std::ptrdiff_t>(src * kf),
                     q.k.begin() + static_cast<std::ptrdiff_t>((src + 1) * kf));
    }
    s->vm_out.insert(s->vm_out.end(), q.vm.begin() + static_cast<std::ptrdiff_t>((t + 1) * ff),
                     q.vm.begin() + static_cast<std::ptrdiff_t>((t + 2) * ff));
    s->k_out.insert(s->k_out.end(), q.k.begin() + static_cast<std::ptrdiff_t>((t + 1) * kf),
                    q.k.begin() + static_cast<std::ptrdiff_t>((t + 2) * kf));
    ++s->count;
  }
}

SampleSet make_samples(const Dataset& data, int window) {
  const std::vector<SampleRef> refs = sample_refs(data);
  SampleSet s;
  gather_samples(data, window, refs.data(), static_cast<int>(refs.size()), &s);
  return s;
}

}  // namespace foresight::predictor
