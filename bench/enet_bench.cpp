// ENet inference time on this CPU, ms/frame p50/p99/max at 480x360 and 640x480: plain libtorch
// eager mode (eval(), autograd on, NCHW, batch norm as trained) as the baseline, then each
// optimisation added in turn, the thread setting, oneDNN off for comparison, and the whole
// RoadSegmenter (resize + network + mask) on a camera-size frame. First, with a second weights
// file, the two files side by side through RoadSegmenter at the robot's input sizes (320x240,
// 480x360) on 1 and 2 threads, interleaved in the same process so the VM's load falls on both.
//
//   enet_bench [iterations=30] [model=models/enet_road.pt] [threads=2] [before=none]
//
// Without the model file the weights are random (same shapes, so the same cost).

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "autopilot/perception/road_segmenter.hpp"
#include "enet_model.hpp"
#include "enet_training.hpp"

namespace enet = autopilot::perception::enet;

namespace {

struct Figures {
  double p50_ms = 0.0;
  double p99_ms = 0.0;
  double max_ms = 0.0;
  double cpu_p50_ms = 0.0;  // process CPU time per frame, all threads: less load-dependent
};

double CpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

Figures Time(int iterations, const std::function<void()>& fn) {
  for (int i = 0; i < 3; ++i) fn();  // warm-up: oneDNN primitive creation, allocator
  std::vector<double> ms(static_cast<std::size_t>(std::max(1, iterations)));
  std::vector<double> cpu(ms.size());
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const double c0 = CpuMs();
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    ms[i] =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    cpu[i] = CpuMs() - c0;
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu.begin(), cpu.end());
  auto at = [&](double q) {
    const auto idx = static_cast<std::size_t>(q * static_cast<double>(ms.size() - 1) + 0.5);
    return ms[std::min(idx, ms.size() - 1)];
  };
  return {at(0.5), at(0.99), at(1.0), cpu[cpu.size() / 2]};
}

enet::Enet LoadOrRandom(const std::string& path) {
  if (std::filesystem::exists(path)) {
    auto m = enet::LoadEnet(path);
    if (m.ok()) return m.value();
    std::printf("cannot load %s (%s); random weights\n", path.c_str(),
                m.status().ToString().c_str());
  } else {
    std::printf("%s not found; random weights (same cost)\n", path.c_str());
  }
  torch::manual_seed(1);
  enet::Enet m(enet::EnetOptions{2});
  m->eval();
  return m;
}

std::vector<uint8_t> CameraFrame() {
  std::vector<uint8_t> frame(640 * 480 * 3);
  for (std::size_t i = 0; i < frame.size(); ++i) frame[i] = static_cast<uint8_t>(i * 31);
  return frame;
}

// RoadSegmenter on a 640x480 frame at the given input size and threads; nullopt if the file
// does not load.
std::optional<Figures> TimeSegmenter(const std::string& model_path, int w, int h, int threads,
                                     int iterations) {
  autopilot::perception::RoadSegmenter::Options options;
  options.model_path = model_path;
  options.input_width_px = w;
  options.input_height_px = h;
  options.intra_op_threads = threads;
  auto seg = autopilot::perception::RoadSegmenter::Create(options);
  if (!seg.ok()) {
    std::printf("  %s: %s\n", model_path.c_str(), seg.status().ToString().c_str());
    return std::nullopt;
  }
  const std::vector<uint8_t> frame = CameraFrame();
  return Time(iterations, [&] {
    auto r = seg.value().Segment({640, 480, frame, 0});
    if (!r.ok()) std::abort();
  });
}

// The before / after table: ms per 640x480 frame through RoadSegmenter (resize + net + mask).
void BeforeAfter(const std::string& before, const std::string& after, int iterations) {
  std::printf("\nRoadSegmenter, 640x480 frame, ms/frame  before: %s  after: %s\n", before.c_str(),
              after.c_str());
  std::printf("  %-9s %-7s %8s %8s %8s   %8s %8s %8s   %s\n", "input", "threads", "p50",
              "p99", "max", "p50", "p99", "max", "after/before p50");
  for (auto [w, h] : {std::pair<int, int>{320, 240}, {480, 360}}) {
    for (int threads : {1, 2}) {
      const auto b = TimeSegmenter(before, w, h, threads, iterations);
      const auto a = TimeSegmenter(after, w, h, threads, iterations);
      if (!b || !a) return;
      std::printf("  %3dx%-5d %-7d %8.1f %8.1f %8.1f   %8.1f %8.1f %8.1f   %.2f\n", w, h, threads,
                  b->p50_ms, b->p99_ms, b->max_ms, a->p50_ms, a->p99_ms, a->max_ms,
                  a->p50_ms / b->p50_ms);
      std::fflush(stdout);
    }
  }
}

void Row(const char* name, const Figures& f, double baseline_p50) {
  std::printf("  %-44s %8.1f %8.1f %8.1f   %5.2fx %9.1f\n", name, f.p50_ms, f.p99_ms, f.max_ms,
              baseline_p50 / f.p50_ms, f.cpu_p50_ms);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  const int iterations = argc > 1 ? std::max(1, std::atoi(argv[1])) : 30;
  const std::string model_path = argc > 2 ? argv[2] : "models/enet_road.pt";
  const int threads = argc > 3 ? std::max(1, std::atoi(argv[3])) : 2;
  const std::string before_path = argc > 4 ? argv[4] : "";
  std::printf("ENet inference, %d iterations per row, %d intra-op threads (oneDNN %s)\n",
              iterations, threads, at::hasMKLDNN() ? "built in" : "absent");
  if (!before_path.empty()) BeforeAfter(before_path, model_path, iterations);

  for (auto [w, h] : {std::pair<int64_t, int64_t>{480, 360}, {640, 480}}) {
    std::printf("\n%lldx%lld  %-40s %8s %8s %8s   %s %9s\n", static_cast<long long>(w),
                static_cast<long long>(h), "(ms/frame)", "p50", "p99", "max", "vs base", "cpu p50");
    at::set_num_threads(threads);
    const torch::Tensor x = torch::randn({1, 3, h, w});
    const torch::Tensor x_nhwc = x.contiguous(torch::MemoryFormat::ChannelsLast);

    enet::Enet model = LoadOrRandom(model_path);
    model->eval();
    const Figures base = Time(iterations, [&] { (void)model->forward(x); });
    Row("eager (eval, autograd on) [baseline]", base, base.p50_ms);
    const Figures no_grad = Time(iterations, [&] {
      torch::NoGradGuard g;
      (void)model->forward(x);
    });
    Row("+ NoGradGuard", no_grad, base.p50_ms);
    const Figures inference = Time(iterations, [&] {
      c10::InferenceMode g;
      (void)model->forward(x);
    });
    Row("+ InferenceMode (instead)", inference, base.p50_ms);

    enet::Enet folded = LoadOrRandom(model_path);
    folded->eval();
    folded->FoldBatchNorm();
    const Figures fold = Time(iterations, [&] {
      c10::InferenceMode g;
      (void)folded->forward(x);
    });
    Row("+ BN folded", fold, base.p50_ms);

    enet::Enet nhwc = LoadOrRandom(model_path);
    nhwc->eval();
    nhwc->FoldBatchNorm();
    nhwc->ToMemoryFormat(torch::MemoryFormat::ChannelsLast);
    const Figures cl = Time(iterations, [&] {
      c10::InferenceMode g;
      (void)nhwc->forward(x_nhwc);
    });
    Row("+ channels_last", cl, base.p50_ms);

    at::set_num_threads(1);
    const Figures one = Time(iterations, [&] {
      c10::InferenceMode g;
      (void)folded->forward(x);
    });
    Row("BN folded, NCHW, 1 thread", one, base.p50_ms);
    at::set_num_threads(threads);

    at::globalContext().setUserEnabledMkldnn(false);
    const Figures no_dnnl = Time(iterations, [&] {
      c10::InferenceMode g;
      (void)folded->forward(x);
    });
    at::globalContext().setUserEnabledMkldnn(true);
    Row("BN folded, NCHW, oneDNN off", no_dnnl, base.p50_ms);

    // The whole segmenter on a 640x480 camera frame resized to the network size.
    if (std::filesystem::exists(model_path)) {
      for (bool channels_last : {false, true}) {
        autopilot::perception::RoadSegmenter::Options options;
        options.model_path = model_path;
        options.input_width_px = static_cast<int>(w);
        options.input_height_px = static_cast<int>(h);
        options.intra_op_threads = threads;
        options.channels_last = channels_last;
        auto seg = autopilot::perception::RoadSegmenter::Create(options);
        if (!seg.ok()) {
          std::printf("  RoadSegmenter: %s\n", seg.status().ToString().c_str());
          break;
        }
        const std::vector<uint8_t> frame = CameraFrame();
        const Figures f = Time(iterations, [&] {
          auto r = seg.value().Segment({640, 480, frame, 0});
          if (!r.ok()) std::abort();
        });
        Row(channels_last ? "RoadSegmenter 640x480 frame, channels_last"
                          : "RoadSegmenter 640x480 frame (resize+net+mask)",
            f, base.p50_ms);
      }
    }
  }
  return 0;
}
