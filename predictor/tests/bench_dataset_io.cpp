// Dataset storage: .npy files per agent (the recorder's layout) against one HDF5 file per split
// (chunked per frame, deflate), on a recorded dataset. Prints bytes on disk, write time, the time
// to read a training epoch (every VM and K frame of the train split) and random minibatch reads
// (32 samples of window 3 + the next frame, read from the files), each the best of three runs. Warm page cache: both formats
// are read from memory-backed files, so the times compare the formats, not the disk.
// The dataset is recorded first as deploy/predict-eval.sh records it (mixed behaviour, random AV
// actions), with fewer episodes.
// Usage: foresight_bench_dataset_io WORK_DIR [SCENARIO [EPISODES]]   (default highway, 20)
#include "foresight/common/config.hpp"
#include "foresight/common/npy.hpp"
#include "foresight/common/random.hpp"
#include "foresight/predictor/dataset.hpp"
#include "foresight/predictor/h5_file.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

using namespace foresight;
using foresight::predictor::H5File;
namespace fs = std::filesystem;

namespace {

struct Agent {
  std::string vm_rel, k_rel;  // paths under the dataset
  NpyArray vm, k;
};
struct Episode {
  uint64_t seed = 0;
  std::string split, rel;
  std::vector<Agent> agents;
  NpyArray tracks, kinematics;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

uint64_t bytes_under(const fs::path& p) {
  uint64_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(p)) {
    if (e.is_regular_file()) n += e.file_size();
  }
  return n;
}

// The recorder's chunking (dataset.cpp), deflate `level`.
void put_h5(H5File* f, const std::string& name, const NpyArray& a, int64_t chunk_rows, int level) {
  if (a.dtype == "|u1") f->write(name, a.u8(), a.shape, chunk_rows, level);
  else if (a.dtype == "<f4") f->write(name, a.f32(), a.shape, chunk_rows, level);
  else f->write(name, a.f64(), a.shape, chunk_rows, level);
}

std::string h5_vm(const Episode& e, size_t k) { return "/episode_" + std::to_string(e.seed) + "/agent" + std::to_string(k) + "/vm"; }
std::string h5_k(const Episode& e, size_t k) { return "/episode_" + std::to_string(e.seed) + "/agent" + std::to_string(k) + "/k"; }

void write_h5(const std::vector<Episode>& eps, const fs::path& out, int level) {
  std::map<std::string, H5File> files;
  for (const Episode& e : eps) {
    auto it = files.find(e.split);
    if (it == files.end()) it = files.emplace(e.split, H5File::create((out / (e.split + ".h5")).string())).first;
    for (size_t k = 0; k < e.agents.size(); ++k) {
      put_h5(&it->second, h5_vm(e, k), e.agents[k].vm, 1, level);
      put_h5(&it->second, h5_k(e, k), e.agents[k].k, 64, level);
    }
    put_h5(&it->second, "/episode_" + std::to_string(e.seed) + "/tracks", e.tracks, 4096, level);
    put_h5(&it->second, "/episode_" + std::to_string(e.seed) + "/kinematics", e.kinematics, 4096, level);
  }
}

void write_npy_tree(const std::vector<Episode>& eps, const fs::path& out) {
  auto put = [](const fs::path& p, const NpyArray& a) {
    if (a.dtype == "|u1") write_npy(p.string(), a.u8(), a.shape);
    else if (a.dtype == "<f4") write_npy(p.string(), a.f32(), a.shape);
    else write_npy(p.string(), a.f64(), a.shape);
  };
  for (const Episode& e : eps) {
    fs::create_directories(out / e.rel);
    for (const Agent& a : e.agents) {
      put(out / a.vm_rel, a.vm);
      put(out / a.k_rel, a.k);
    }
    put(out / (e.rel + "/tracks.npy"), e.tracks);
    put(out / (e.rel + "/kinematics.npy"), e.kinematics);
  }
}

// Rows [r0, r0 + n) of a .npy file: the header's length, then one seek.
void npy_read_rows(const std::string& path, size_t row_bytes, int64_t r0, int64_t n, void* dst) {
  std::ifstream in(path, std::ios::binary);
  char head[10];
  in.read(head, 10);
  const size_t len = static_cast<uint8_t>(head[8]) | (static_cast<size_t>(static_cast<uint8_t>(head[9])) << 8);
  in.seekg(static_cast<std::streamoff>(10 + len + static_cast<size_t>(r0) * row_bytes));
  in.read(static_cast<char*>(dst), static_cast<std::streamsize>(static_cast<size_t>(n) * row_bytes));
  if (!in) throw std::runtime_error(path + ": short read");
}

struct Ref {
  size_t e, a;  // episode, agent
  int64_t t0;   // first of 4 frames
};
struct Timing {
  double mb = 0, write_s = INFINITY, epoch_s = INFINITY, random_s = INFINITY;
  size_t checksum = 0;
};

// One format (level < 0: .npy files; else HDF5 with deflate `level`) written to `out` and read
// back, the best of `reps` runs.
Timing measure(const std::vector<Episode>& eps, const std::vector<Ref>& refs, const fs::path& out, int level,
               size_t vm_row, size_t k_row, int reps) {
  Timing m;
  std::vector<uint8_t> vm_buf(4 * vm_row), k_buf(4 * k_row);
  for (int rep = 0; rep < reps; ++rep) {
    fs::remove_all(out);
    fs::create_directories(out);
    auto t0 = std::chrono::steady_clock::now();
    if (level < 0) {
      write_npy_tree(eps, out);
    } else {
      write_h5(eps, out, level);
    }
    m.write_s = std::min(m.write_s, seconds_since(t0));
    m.mb = static_cast<double>(bytes_under(out)) / 1e6;

    // Epoch: every VM and K array of the train split into memory.
    m.checksum = 0;
    t0 = std::chrono::steady_clock::now();
    std::unique_ptr<H5File> train;
    if (level >= 0) train = std::make_unique<H5File>(H5File::open((out / "train.h5").string()));
    for (const Episode& e : eps) {
      if (e.split != "train") continue;
      for (size_t k = 0; k < e.agents.size(); ++k) {
        const NpyArray vm = level < 0 ? read_npy((out / e.agents[k].vm_rel).string()) : train->read(h5_vm(e, k));
        const NpyArray km = level < 0 ? read_npy((out / e.agents[k].k_rel).string()) : train->read(h5_k(e, k));
        m.checksum += vm.bytes[vm.bytes.size() / 2] + km.bytes.size();
      }
    }
    m.epoch_s = std::min(m.epoch_s, seconds_since(t0));

    // Minibatches: per sample, 4 consecutive frames of VM and K.
    t0 = std::chrono::steady_clock::now();
    for (const Ref& r : refs) {
      const Episode& e = eps[r.e];
      if (level < 0) {
        npy_read_rows((out / e.agents[r.a].vm_rel).string(), vm_row, r.t0, 4, vm_buf.data());
        npy_read_rows((out / e.agents[r.a].k_rel).string(), k_row, r.t0, 4, k_buf.data());
      } else {
        const NpyArray vm = train->read(h5_vm(e, r.a), r.t0, 4), km = train->read(h5_k(e, r.a), r.t0, 4);
        std::copy(vm.bytes.begin(), vm.bytes.end(), vm_buf.begin());
        std::copy(km.bytes.begin(), km.bytes.end(), k_buf.begin());
      }
      m.checksum += vm_buf[vm_row];
    }
    m.random_s = std::min(m.random_s, seconds_since(t0));
  }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 4) {
    std::fprintf(stderr, "usage: foresight_bench_dataset_io WORK_DIR [SCENARIO [EPISODES]]\n");
    return 2;
  }
  const fs::path work = argv[1], src = work / "recorded";
  predictor::RecordOptions ro;
  ro.scenario = argc > 2 ? argv[2] : "highway";
  ro.episodes = argc > 3 ? std::atoi(argv[3]) : 20;
  ro.policy = "random";
  const sim::ScenarioKind kind = sim::scenario_kind(ro.scenario);
  const env::EnvConfig ec = env::read_env_config({{ro.scenario, {{"behaviour", "mixed"}}}}, "mixed", kind);
  fs::remove_all(src);
  const auto t_rec = std::chrono::steady_clock::now();
  const nlohmann::json index = predictor::record_dataset(ec, ro, src.string());
  std::printf("recorded %s, %d episodes (record_dataset, simulation included): %.1f s\n", ro.scenario.c_str(),
              ro.episodes, seconds_since(t_rec));
  std::vector<Episode> eps;
  size_t frames = 0;
  for (const auto& je : index.at("episodes")) {
    Episode e;
    e.seed = je.at("seed").get<uint64_t>();
    e.split = je.at("split").get<std::string>();
    e.rel = e.split + "/episode_" + std::to_string(e.seed);
    for (const auto& ja : je.at("agents")) {
      Agent a;
      a.vm_rel = e.rel + "/agent" + std::to_string(e.agents.size()) + "_vm.npy";  // the layout of version 1
      a.k_rel = e.rel + "/agent" + std::to_string(e.agents.size()) + "_k.npy";
      a.vm = predictor::read_entry_array(src.string(), je, ja, "vm");
      a.k = predictor::read_entry_array(src.string(), je, ja, "k");
      frames += static_cast<size_t>(a.vm.shape[0]);
      e.agents.push_back(std::move(a));
    }
    e.tracks = predictor::read_entry_array(src.string(), je, je, "tracks");
    e.kinematics = predictor::read_entry_array(src.string(), je, je, "kinematics");
    eps.push_back(std::move(e));
  }
  const int64_t C = eps[0].agents[0].vm.shape[1], H = eps[0].agents[0].vm.shape[2], W = eps[0].agents[0].vm.shape[3];
  const int64_t R = eps[0].agents[0].k.shape[1];
  const size_t vm_row = static_cast<size_t>(C * H * W), k_row = static_cast<size_t>(R * 5 * 4);
  std::printf("dataset: %zu episodes, %zu agent frames of %lldx%lldx%lld VM (uint8) + %lldx5 K (float32)\n",
              eps.size(), frames, static_cast<long long>(C), static_cast<long long>(H),
              static_cast<long long>(W), static_cast<long long>(R));

  // Random samples of the train split: (episode, agent, t) with window 3 and the next frame.
  std::vector<Ref> refs;
  RandomStream rng(1, 0);
  std::vector<Ref> all;
  for (size_t e = 0; e < eps.size(); ++e) {
    if (eps[e].split != "train") continue;
    for (size_t a = 0; a < eps[e].agents.size(); ++a) {
      for (int64_t t = 0; t + 4 <= eps[e].agents[a].vm.shape[0]; ++t) all.push_back({e, a, t});
    }
  }
  const int batches = 100, batch = 32;
  for (int i = 0; i < batches * batch; ++i) refs.push_back(all[static_cast<size_t>(rng.integer(static_cast<int>(all.size())))]);

  std::printf("%-28s %8s %9s %13s %16s\n", "format", "MB", "write s", "epoch read s", "100x32 random s");
  for (int level : {-1, 0, 1, 4}) {
    const fs::path out = work / (level < 0 ? std::string("npy") : "h5_deflate" + std::to_string(level));
    const Timing m = measure(eps, refs, out, level, vm_row, k_row, 3);  // the best of 3: the cores are shared
    std::printf("%-28s %8.1f %9.3f %13.3f %16.3f   (checksum %zu)\n",
                level < 0 ? ".npy per agent" : ("h5 chunk 1 frame, deflate " + std::to_string(level)).c_str(), m.mb,
                m.write_s, m.epoch_s, m.random_s, m.checksum);
  }
  return 0;
}
