// foresight-predict chain-strip: a picture of one prediction chain (paper Algorithm 1, the
// qualitative figure of the paper's prediction-chain results). Top row: the observed VM at t and
// the true VMs at t+1..t+M; bottom row: the chain's predicted VMs at t+1..t+M (below each, its
// MSE against the truth). Also prints the per-step VM and K mean squared errors.
#include "commands.hpp"

#include "foresight/common/config.hpp"
#include "foresight/predictor/dataset.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/sim/render.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::predictor {

namespace {

namespace fs = std::filesystem;

const char* kChainStripHelp =
    "Runs the HPN chain of MODEL (written by `train`) for M steps from the window of W frames ending\n"
    "at frame T (default W-1, the first full window) of the N-th sequence (in index order) of DIR's\n"
    "split that has at least T+M+1 frames, and writes STRIP.png: the true VMs t, t+1..t+M above the\n"
    "predicted t+1..t+M, each pixel S x S. Prints the per-step VM and K mean squared errors. With\n"
    "several models (comma-separated; W is the largest window), one predicted row per model, labelled\n"
    "with --labels (default: the model files' names).";

struct ChainStripArgs {
  std::string data, model, out, split = "test", labels;
  int sample = 0, steps = 4, frame = 0, scale = 3;
  CLI::Option* frame_opt = nullptr;
};

double mse(const float* a, const float* b, size_t n) {
  double s = 0;
  for (size_t i = 0; i < n; ++i) {
    const double d = static_cast<double>(a[i]) - b[i];
    s += d * d;
  }
  return s / static_cast<double>(n);
}

void put_text(cv::Mat* img, const std::string& text, int x, int y, double size = 0.5) {
  cv::putText(*img, text, {x, y}, cv::FONT_HERSHEY_SIMPLEX, size, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

std::string step_label(int m, double interval) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "t+%g s", m * interval);
  return buf;
}

/// The models of --model with their labels (--labels, else the files' names) and the largest window.
struct Models {
  std::vector<std::unique_ptr<HybridPredictiveNetwork>> nets;
  std::vector<std::string> labels;
  int window = 1;
};

Models load_models(const ChainStripArgs& a) {
  const std::vector<std::string> paths = cli::split_list(a.model);
  if (paths.empty()) throw cli::UsageError("--model: no model given");
  Models m;
  m.labels = cli::split_list(a.labels);
  if (!m.labels.empty() && m.labels.size() != paths.size()) {
    throw cli::UsageError("--labels: " + std::to_string(m.labels.size()) + " labels for " + std::to_string(paths.size()) +
                          " models");
  }
  for (size_t i = 0; i < paths.size(); ++i) {
    m.nets.push_back(HybridPredictiveNetwork::load(paths[i]));
    m.window = std::max(m.window, m.nets.back()->shape().window);
    if (m.labels.size() < paths.size()) m.labels.push_back(fs::path(paths[i]).filename().string());
    const HpnShape& a0 = m.nets.front()->shape();
    const HpnShape& ai = m.nets.back()->shape();
    if (ai.channels != a0.channels || ai.height != a0.height || ai.width != a0.width || ai.k_rows != a0.k_rows) {
      throw std::invalid_argument(paths[i] + ": VM/K shape differs from " + paths[0] + "'s");
    }
  }
  return m;
}

void check_dataset_shape(const Dataset& data, const HpnShape& s, const std::string& data_dir) {
  if (data.shape.channels != s.channels || data.shape.height != s.height || data.shape.width != s.width ||
      data.shape.k_rows != s.k_rows) {
    throw std::invalid_argument(data_dir + ": frames are " + std::to_string(data.shape.channels) + " x " +
                                std::to_string(data.shape.height) + " x " + std::to_string(data.shape.width) + ", K " +
                                std::to_string(data.shape.k_rows) + " rows; the model expects " +
                                std::to_string(s.channels) + " x " + std::to_string(s.height) + " x " +
                                std::to_string(s.width) + ", K " + std::to_string(s.k_rows) + " rows");
  }
}

/// The --sample-th sequence long enough for the window ending at t and M true frames after it.
const AgentSequence& pick_sequence(const Dataset& data, const ChainStripArgs& a, int t, int window, int* seq_index) {
  const int needed = t + a.steps + 1;
  int found = 0;
  for (size_t i = 0; i < data.sequences.size(); ++i) {
    if (data.sequences[i].frames < needed) continue;
    if (found++ == a.sample) {
      *seq_index = static_cast<int>(i);
      return data.sequences[i];
    }
  }
  throw std::invalid_argument(a.data + " (" + a.split + "): --sample " + std::to_string(a.sample) + " asked, but only " +
                              std::to_string(found) + " sequences have at least " + std::to_string(needed) +
                              " frames (window " + std::to_string(window) + " ending at frame " + std::to_string(t) +
                              " + " + std::to_string(a.steps) + " steps)");
}

/// Each model's chain from the window ending at t, its per-step VM MSE into `vm_mse` (printed with
/// the K MSE).
std::vector<ChainResult> run_chains(const Models& models, const AgentSequence& seq, int t, int steps, double interval,
                                    std::vector<std::vector<double>>* vm_mse) {
  const HpnShape& s = models.nets.front()->shape();
  const size_t ff = s.frame_floats(), kf = s.k_floats();
  std::vector<ChainResult> chains;
  for (size_t i = 0; i < models.nets.size(); ++i) {
    const int w = models.nets[i]->shape().window;
    const size_t first = static_cast<size_t>(t - w + 1);
    const std::vector<float> vm_window(seq.vm.begin() + static_cast<std::ptrdiff_t>(first * ff),
                                       seq.vm.begin() + static_cast<std::ptrdiff_t>((first + w) * ff));
    const std::vector<float> k_window(seq.k.begin() + static_cast<std::ptrdiff_t>(first * kf),
                                      seq.k.begin() + static_cast<std::ptrdiff_t>((first + w) * kf));
    chains.push_back(models.nets[i]->predict_chain(vm_window.data(), k_window.data(), steps));
    const ChainResult& chain = chains.back();
    vm_mse->emplace_back(static_cast<size_t>(steps));
    std::printf("%s (window %d):\n", models.labels[i].c_str(), w);
    for (int m = 0; m < steps; ++m) {
      const float* truth_vm = seq.vm.data() + static_cast<size_t>(t + 1 + m) * ff;
      const float* truth_k = seq.k.data() + static_cast<size_t>(t + 1 + m) * kf;
      (*vm_mse)[i][static_cast<size_t>(m)] = mse(chain.vm.data() + static_cast<size_t>(m) * ff, truth_vm, ff);
      std::printf("step %d (%s): VM MSE %.6f, K MSE %.6f\n", m + 1, step_label(m + 1, interval).c_str(),
                  (*vm_mse)[i][static_cast<size_t>(m)], mse(chain.k.data() + static_cast<size_t>(m) * kf, truth_k, kf));
    }
  }
  return chains;
}

/// The strip: a label column, then M + 1 picture columns (t, t+1..t+M); a title line above each
/// column, the true row, then per model a predicted row with an MSE line below each prediction.
void draw_strip(const ChainStripArgs& a, const Models& models, const AgentSequence& seq, int t, double interval,
                const std::vector<ChainResult>& chains, const std::vector<std::vector<double>>& vm_mse) {
  const HpnShape& s = models.nets.front()->shape();
  const size_t ff = s.frame_floats();
  const int steps = a.steps, scale = a.scale;
  const int pw = s.width * scale, ph = s.height * scale;
  const int gap = 8, left = 140, top = 26, bottom = 24;
  const int rows = static_cast<int>(models.nets.size());
  const int width = left + (steps + 1) * (pw + gap), height = top + ph + rows * (gap + ph + bottom);
  std::vector<unsigned char> canvas(static_cast<size_t>(width) * height * 3, 0);
  auto column_x = [&](int c) { return left + c * (pw + gap); };
  auto picture = [&](const float* vm) { return sim::velocity_map_picture(vm, s.channels, s.width, s.height, scale); };
  sim::paste(&canvas, width, height, picture(seq.vm.data() + static_cast<size_t>(t) * ff), pw, ph, column_x(0), top);
  auto row_y = [&](int r) { return top + ph + gap + r * (ph + bottom + gap); };
  for (int m = 0; m < steps; ++m) {
    sim::paste(&canvas, width, height, picture(seq.vm.data() + static_cast<size_t>(t + 1 + m) * ff), pw, ph,
               column_x(m + 1), top);
    for (int r = 0; r < rows; ++r) {
      sim::paste(&canvas, width, height, picture(chains[static_cast<size_t>(r)].vm.data() + static_cast<size_t>(m) * ff),
                 pw, ph, column_x(m + 1), row_y(r));
    }
  }
  cv::Mat img(height, width, CV_8UC3, canvas.data());  // a view: the text goes into `canvas`
  put_text(&img, "t (observed)", column_x(0), top - 8);
  put_text(&img, "true", 8, top + ph / 2 + 5);
  for (int m = 0; m < steps; ++m) put_text(&img, step_label(m + 1, interval), column_x(m + 1), top - 8);
  for (int r = 0; r < rows; ++r) {
    for (int m = 0; m < steps; ++m) {
      char buf[48];
      std::snprintf(buf, sizeof buf, "MSE %.5f", vm_mse[static_cast<size_t>(r)][static_cast<size_t>(m)]);
      put_text(&img, buf, column_x(m + 1), row_y(r) + ph + 18, 0.45);
    }
    put_text(&img, rows == 1 ? "predicted" : models.labels[static_cast<size_t>(r)], 8, row_y(r) + ph / 2 + 5, 0.45);
  }
  sim::write_png(a.out, canvas, width, height);
  std::printf("wrote %s (%d x %d)\n", a.out.c_str(), width, height);
}

int chain_strip(const ChainStripArgs& a) {
  const Models models = load_models(a);
  const HpnShape& s = models.nets.front()->shape();
  const int window = models.window;
  const int t = a.frame_opt->count() ? a.frame : window - 1;
  if (t < window - 1) {
    throw cli::UsageError("--frame: must be " + cli::integer_range(window - 1, 1000000) + " for this window-" +
                          std::to_string(window) + " model, got '" + std::to_string(t) + "'");
  }
  const Dataset data = load_dataset(a.data, a.split);
  check_dataset_shape(data, s, a.data);
  const nlohmann::json index = load_json_file(a.data + "/index.json");
  const double interval = 1.0 / index.value("policy_frequency", 1.0);
  int seq_index = -1;
  const AgentSequence& seq = pick_sequence(data, a, t, window, &seq_index);
  std::printf("sequence %d (vehicle %d, %d frames), window ending at t = %d, %d steps of %g s\n", seq_index,
              seq.vehicle_id, seq.frames, t, a.steps, interval);
  std::vector<std::vector<double>> vm_mse;
  const std::vector<ChainResult> chains = run_chains(models, seq, t, a.steps, interval, &vm_mse);
  draw_strip(a, models, seq, t, interval, chains, vm_mse);
  return 0;
}

}  // namespace

CommandRun add_chain_strip(CLI::App& app) {
  auto a = std::make_shared<ChainStripArgs>();
  auto* c = app.add_subcommand("chain-strip", "draw the true and predicted VMs of one prediction chain");
  c->footer(kChainStripHelp);
  add_data_option(*c, a->data, false);
  c->add_option("--model", a->model, "HPN model(s) (train)")->required()->type_name("MODEL[,MODEL...]");
  c->add_option("--labels", a->labels, "row labels, one per model")->type_name("L1,L2,...");
  c->add_option("--out", a->out, "picture")->required()->type_name("STRIP.png");
  cli::add_choice(*c, "--split", a->split, {"train", "validation", "test", "all"}, "dataset split");
  cli::add_integer(*c, "--sample", a->sample, 0, 1000000, "sequence N of the split");
  cli::add_integer(*c, "--steps", a->steps, 1, 1000, "chain steps M");
  a->frame_opt = cli::add_integer_opt(*c, "--frame", a->frame, 0, 1000000, "last frame T of the input window, default W-1");
  cli::add_integer(*c, "--scale", a->scale, 1, 16, "pixels per VM cell S");
  return [a] { return chain_strip(*a); };
}

}  // namespace foresight::predictor
