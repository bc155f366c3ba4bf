// train_enet: trains ENet on CamVid (road / not road, or every class with --classes), with
// checkpoints every epoch and --resume.
//
//   train_enet --data ../shared/data/camvid --work train/enet --epochs 200 --export
//     models/enet_road.pt
//   train_enet --work train/enet --resume     (continues from the last finished epoch)
//   train_enet --val-drives 0006R0 --lr-schedule poly --epochs 30 --select last --export F
//     (a fixed schedule whose last epoch is kept: the validation drive chooses nothing)
//   train_enet --init models/enet_road.pt --extra train/rendered --work train/enet_mixed
//     (fine-tunes on CamVid plus frames rendered by tools/render_frames)
//   train_enet --val-drives 0006R0 --work train/enet_unseen_0006R0
//     (validates on a drive it never trains on: CamVid's train and val frames are pooled and
//     split by drive, the file-name prefix before '_'; each validation drive is scored on its
//     own, and the best epoch is the best mean of their IoUs)
//
// Deterministic for a given seed and thread count: every epoch reseeds the data-order and
// augmentation RNG and libtorch's generator from (seed, epoch), so an interrupted run resumed
// from its checkpoint repeats the same epochs. The checkpoint holds the model, the Adam state,
// the next epoch and the best validation IoU; the RNG state is a function of (seed, epoch).

#include <ATen/Parallel.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/perception/segmentation_eval.hpp"
#include "enet_model.hpp"
#include "enet_training.hpp"

namespace fs = std::filesystem;
namespace enet = autopilot::perception::enet;

namespace {

struct Args {
  std::string data_dir = "../shared/data/camvid";
  std::string work_dir = "train/enet";
  std::string export_path;  // copy of the selected weights (see select)
  // Which epoch --export holds: "best" validation road IoU, or the "last" epoch run (the
  // validation frames then choose nothing, so their IoU is an unbiased figure).
  std::string select = "best";
  int width_px = 240;
  int height_px = 176;
  int batch = 4;
  int epochs = 200;
  double lr = 5e-4;
  double weight_decay = 2e-4;
  uint64_t seed = 1;
  int threads = 2;
  int road_class = 3;
  int void_class = 11;
  int max_steps = 0;  // per epoch, 0 = all (for timing runs)
  int max_val = 0;    // validation images, 0 = all
  bool resume = false;
  std::string init_path;  // start from these weights (fine-tuning); ignored with --resume
  std::string extra_dir;  // a second folder in CamVid's layout (render_frames), mixed in
  int extra_road_class = 3;
  std::vector<std::string> val_drives;  // validate on these drives, train on the others
  // 2: road / not road; more: CamVid's first `classes` labels each a class of its own (the
  // ENet paper's supervision), road = road_class.
  int classes = 2;
  bool class_weighting = false;        // ENet's 1 / ln(1.02 + p_class) on the cross-entropy
  std::string lr_schedule = "constant";  // or "poly": lr (1 - epoch / epochs)^0.9
  // "standard": scale, flip, brightness / contrast / saturation; "strong": also roll,
  // exposure curve, white balance, noise and defocus (enet::StrongAugmentOptions).
  std::string augment = "standard";
};

// The training target of road.
int64_t RoadIndex(const Args& a) { return a.classes > 2 ? a.road_class : 1; }

struct Dataset {
  std::vector<cv::Mat> rgb;
  std::vector<cv::Mat> labels;
  std::vector<std::string> names;
};

// Reads every PNG of image_dir with a label of the same name in label_dir. Unreadable or
// mismatched pairs are counted and skipped.
Dataset LoadSplit(const fs::path& image_dir, const fs::path& label_dir, const Args& args,
                  int road_class) {
  Dataset d;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(image_dir)) {
    if (e.path().extension() == ".png") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  int skipped = 0;
  for (const auto& f : files) {
    const cv::Mat bgr = cv::imread(f.string(), cv::IMREAD_COLOR);
    cv::Mat lab = cv::imread((label_dir / f.filename()).string(), cv::IMREAD_UNCHANGED);
    if (bgr.empty() || lab.empty() || lab.type() != CV_8UC1 || lab.size() != bgr.size()) {
      std::cerr << "skipping " << f << ": unreadable image or label, or sizes differ\n";
      ++skipped;
      continue;
    }
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    if (args.classes > 2) {
      enet::RemapClassLabels(&lab, args.classes, args.void_class);
    } else {
      enet::RemapRoadLabels(&lab, road_class, args.void_class);
    }
    d.rgb.push_back(rgb);
    d.labels.push_back(lab);
    d.names.push_back(f.filename().string());
  }
  std::cerr << image_dir << ": " << d.rgb.size() << " pairs, " << skipped << " skipped\n";
  return d;
}

struct State {
  int next_epoch = 0;
  double best_iou = -1.0;
  int best_epoch = -1;
  std::vector<std::pair<std::string, std::string>> settings;  // as written by WriteState
};

std::string Joined(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& x : v) out += (out.empty() ? "" : ",") + x;
  return out;
}

void PushFrame(const Dataset& from, std::size_t i, Dataset* to) {
  to->rgb.push_back(from.rgb[i]);
  to->labels.push_back(from.labels[i]);
  to->names.push_back(from.names[i]);
}

// Moves the frames of `drives` (autopilot::perception::DriveOf) from `from` to the end of `to`.
void MoveDrives(const std::vector<std::string>& drives, Dataset* from, Dataset* to) {
  Dataset keep;
  for (std::size_t i = 0; i < from->rgb.size(); ++i) {
    const bool moved = std::find(drives.begin(), drives.end(),
                                 autopilot::perception::DriveOf(from->names[i])) != drives.end();
    PushFrame(*from, i, moved ? to : &keep);
  }
  *from = std::move(keep);
}

// The frames of one drive.
Dataset DriveFrames(const Dataset& d, const std::string& drive) {
  Dataset out;
  for (std::size_t i = 0; i < d.rgb.size(); ++i) {
    if (autopilot::perception::DriveOf(d.names[i]) == drive) PushFrame(d, i, &out);
  }
  return out;
}

// The settings a resumed run must share with the run it continues (determinism, shapes).
std::vector<std::pair<std::string, std::string>> Settings(const Args& a) {
  auto str = [](auto v) {
    std::ostringstream o;
    o << v;
    return o.str();
  };
  return {{"seed", str(a.seed)},
          {"width_px", str(a.width_px)},
          {"height_px", str(a.height_px)},
          {"batch", str(a.batch)},
          {"lr", str(a.lr)},
          {"weight_decay", str(a.weight_decay)},
          {"init", a.init_path.empty() ? "-" : a.init_path},
          {"extra", a.extra_dir.empty() ? "-" : a.extra_dir},
          {"val_drives", a.val_drives.empty() ? "-" : Joined(a.val_drives)},
          {"classes", str(a.classes)},
          {"class_weighting", a.class_weighting ? "on" : "off"},
          {"lr_schedule", a.lr_schedule},
          {"augment", a.augment},
          {"epochs", a.lr_schedule == "poly" ? str(a.epochs) : "-"}};  // poly's lr depends on it
}

bool ReadState(const fs::path& path, State* s) {
  std::ifstream in(path);
  std::string key;
  while (in >> key) {
    if (key == "next_epoch") {
      in >> s->next_epoch;
    } else if (key == "best_iou") {
      in >> s->best_iou;
    } else if (key == "best_epoch") {
      in >> s->best_epoch;
    } else {
      std::string value;
      in >> value;
      s->settings.emplace_back(key, value);
    }
  }
  return !in.bad() && s->next_epoch > 0;
}

void WriteState(const fs::path& path, const State& s, const Args& a) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out << "next_epoch " << s.next_epoch << "\nbest_iou " << s.best_iou << "\nbest_epoch "
        << s.best_epoch << "\n";
    for (const auto& [k, v] : Settings(a)) out << k << ' ' << v << "\n";
    out << "threads " << a.threads << "\n";
  }
  fs::rename(tmp, path);
}

void Progress(bool tty, int epoch, int step, int steps, double loss, double seconds) {
  const int width = 30;
  const int filled = steps == 0 ? width : step * width / steps;
  if (!tty && step != steps && step % std::max(1, steps / 10) != 0) return;
  std::fprintf(stderr, "%sepoch %3d [%.*s%*s] %3d/%d loss %.4f %.1f s/step", tty ? "\r" : "", epoch,
               filled, "##############################", width - filled, "", step, steps, loss,
               step == 0 ? 0.0 : seconds / step);
  std::fprintf(stderr, tty && step != steps ? "" : "\n");
  std::fflush(stderr);
}

enet::RoadCounts Validate(enet::Enet& model, const Dataset& val, const Args& args) {
  torch::NoGradGuard no_grad;
  model->eval();
  enet::RoadCounts counts;
  const std::size_t n =
      args.max_val > 0
          ? std::min<std::size_t>(val.rgb.size(), static_cast<std::size_t>(args.max_val))
          : val.rgb.size();
  if (n == 0) return counts;
  for (std::size_t i = 0; i < n; ++i) {
    cv::Mat rgb;
    cv::Mat lab;
    cv::resize(val.rgb[i], rgb, {args.width_px, args.height_px}, 0, 0, cv::INTER_AREA);
    cv::resize(val.labels[i], lab, {args.width_px, args.height_px}, 0, 0, cv::INTER_NEAREST_EXACT);
    const enet::Batch b = enet::MakeBatch({rgb}, {lab});
    const torch::Tensor road = model->forward(b.input).argmax(1).eq(RoadIndex(args));
    counts.Add(enet::CountRoad(road, b.target, RoadIndex(args)));
  }
  return counts;
}

int Run(const Args& args) {
  if (args.width_px % 8 != 0 || args.height_px % 8 != 0) {
    std::cerr << "--width and --height must be divisible by 8\n";
    return 2;
  }
  const fs::path data(args.data_dir);
  const fs::path work(args.work_dir);
  fs::create_directories(work);
  at::set_num_threads(args.threads);

  const fs::path model_ckpt = work / "checkpoint_model.pt";
  const fs::path optim_ckpt = work / "checkpoint_optim.pt";
  const fs::path state_file = work / "state.txt";
  const fs::path best_path = work / "best_model.pt";

  if (args.classes > 2 && (args.road_class < 0 || args.road_class >= args.classes)) {
    std::cerr << "--road-class must be one of the " << args.classes << " classes\n";
    return 2;
  }
  if (args.classes > 2 && !args.extra_dir.empty() && args.extra_road_class != args.road_class) {
    std::cerr << "--classes " << args.classes << " keeps every label as it is: --extra's road "
              << "class must be --road-class\n";
    return 2;
  }
  if (args.lr_schedule != "constant" && args.lr_schedule != "poly") {
    std::cerr << "--lr-schedule must be constant or poly\n";
    return 2;
  }
  torch::manual_seed(args.seed);
  enet::Enet model(enet::EnetOptions{args.classes});
  State state;
  if (args.resume) {
    if (!ReadState(state_file, &state)) {
      std::cerr << "--resume: no finished epoch in " << state_file << "\n";
      return 2;
    }
    for (const auto& [k, v] : Settings(args)) {
      for (const auto& [sk, sv] : state.settings) {
        if (sk == k && sv != v) {
          std::cerr << "--resume: " << k << " is " << v << " but the run in " << work << " used "
                    << sv << "; resume with the run's settings (" << state_file << ")\n";
          return 2;
        }
      }
    }
    auto loaded = enet::LoadEnet(model_ckpt.string());
    if (!loaded.ok()) {
      std::cerr << loaded.status().ToString() << "\n";
      return 2;
    }
    model = loaded.value();
  } else if (!args.init_path.empty()) {
    auto loaded = enet::LoadEnet(args.init_path);
    if (!loaded.ok()) {
      std::cerr << "--init: " << loaded.status().ToString() << "\n";
      return 2;
    }
    if (loaded.value()->classes() != args.classes) {
      std::cerr << "--init: '" << args.init_path << "' has " << loaded.value()->classes()
                << " classes, --classes is " << args.classes << "\n";
      return 2;
    }
    model = loaded.value();
    std::cerr << "starting from " << args.init_path << "\n";
  }
  torch::optim::Adam optimizer(model->parameters(),
                               torch::optim::AdamOptions(args.lr).weight_decay(args.weight_decay));
  if (args.resume) {
    torch::load(optimizer, optim_ckpt.string());
    std::cerr << "resumed at epoch " << state.next_epoch << ", best val road IoU " << state.best_iou
              << " (epoch " << state.best_epoch << ")\n";
  }
  std::cerr << "ENet, " << enet::CountParameters(*model) << " parameters, " << args.width_px << "x"
            << args.height_px << ", batch " << args.batch << ", lr " << args.lr << ", "
            << at::get_num_threads() << " threads\n";

  Dataset train = LoadSplit(data / "train", data / "trainannot", args, args.road_class);
  Dataset val = LoadSplit(data / "val", data / "valannot", args, args.road_class);
  // Validation by drive: both splits pooled, the named drives validate, the others train.
  std::vector<Dataset> val_by_drive;
  if (!args.val_drives.empty()) {
    Dataset pooled;
    MoveDrives(args.val_drives, &val, &pooled);
    MoveDrives(args.val_drives, &train, &pooled);
    for (std::size_t i = 0; i < val.rgb.size(); ++i) PushFrame(val, i, &train);  // the rest trains
    val = std::move(pooled);
    for (const std::string& drive : args.val_drives) {
      val_by_drive.push_back(DriveFrames(val, drive));
      if (val_by_drive.back().rgb.empty()) {
        std::cerr << "--val-drives: no frame of drive " << drive << " under " << data << "\n";
        return 2;
      }
      std::cerr << "validation drive " << drive << ": " << val_by_drive.back().rgb.size()
                << " frames\n";
    }
    std::cerr << "training on " << train.rgb.size() << " frames of the other drives\n";
  }
  if (train.rgb.empty() || val.rgb.empty()) {
    std::cerr << "no training or validation pairs under " << data << "\n";
    return 2;
  }
  // The extra frames join the training set; their val split is scored on its own, and the best
  // epoch is the one with the best mean of the two IoUs.
  Dataset extra_val;
  if (!args.extra_dir.empty()) {
    const fs::path extra(args.extra_dir);
    Dataset extra_train =
        LoadSplit(extra / "train", extra / "trainannot", args, args.extra_road_class);
    extra_val = LoadSplit(extra / "val", extra / "valannot", args, args.extra_road_class);
    if (extra_train.rgb.empty()) {
      std::cerr << "no training pairs under " << extra << "\n";
      return 2;
    }
    for (std::size_t i = 0; i < extra_train.rgb.size(); ++i) PushFrame(extra_train, i, &train);
  }
  torch::Tensor class_weights;
  if (args.class_weighting) {
    class_weights = enet::EnetClassWeights(train.labels, args.classes);
    std::cerr << "class weights";
    for (int k = 0; k < args.classes; ++k) std::cerr << ' ' << class_weights[k].item<float>();
    std::cerr << "\n";
  }
  enet::AugmentOptions aug;
  aug.out_width_px = args.width_px;
  aug.out_height_px = args.height_px;
  if (args.augment == "strong") aug = enet::StrongAugmentOptions(args.width_px, args.height_px);

  std::ofstream log(work / "log.csv", std::ios::app);
  if (state.next_epoch == 0) {
    log << "epoch,train_loss,train_ce,train_dice,val_road_iou,val_precision,val_recall,seconds"
        << (extra_val.rgb.empty() ? "" : ",extra_val_road_iou,extra_val_precision,extra_val_recall");
    for (const std::string& drive : args.val_drives) {
      log << ",val_" << drive << "_road_iou,val_" << drive << "_precision,val_" << drive
          << "_recall";
    }
    log << "\n";
  }
  const bool tty = isatty(fileno(stderr)) != 0;
  const int steps_per_epoch = static_cast<int>(train.rgb.size()) / args.batch;
  const int steps =
      args.max_steps > 0 ? std::min(args.max_steps, steps_per_epoch) : steps_per_epoch;

  for (int epoch = state.next_epoch; epoch < args.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    // Everything random in an epoch is a function of (seed, epoch): resume repeats it exactly.
    const auto epoch_u = static_cast<uint64_t>(epoch);
    std::mt19937_64 rng(args.seed * uint64_t{1000003} + epoch_u);
    torch::manual_seed(args.seed * uint64_t{7919} + epoch_u);
    std::vector<std::size_t> order(train.rgb.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::shuffle(order.begin(), order.end(), rng);
    const double lr =
        args.lr_schedule == "poly"
            ? args.lr * std::pow(1.0 - static_cast<double>(epoch) / args.epochs, 0.9)
            : args.lr;
    for (auto& group : optimizer.param_groups()) {
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    }

    double loss_sum = 0.0;
    double ce_sum = 0.0;
    double dice_sum = 0.0;
    Progress(tty, epoch, 0, steps, 0.0, 0.0);
    for (int s = 0; s < steps; ++s) {
      std::vector<cv::Mat> imgs(static_cast<std::size_t>(args.batch));
      std::vector<cv::Mat> labs(static_cast<std::size_t>(args.batch));
      for (int b = 0; b < args.batch; ++b) {
        const std::size_t i = order[static_cast<std::size_t>(s * args.batch + b)];
        const auto bi = static_cast<std::size_t>(b);
        enet::Augment(train.rgb[i], train.labels[i], aug, rng, &imgs[bi], &labs[bi]);
      }
      const enet::LossParts loss = enet::TrainStep(model, optimizer, enet::MakeBatch(imgs, labs),
                                                   RoadIndex(args), class_weights);
      loss_sum += loss.total.item<double>();
      ce_sum += loss.cross_entropy.item<double>();
      dice_sum += loss.dice.item<double>();
      const double secs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      Progress(tty, epoch, s + 1, steps, loss_sum / (s + 1), secs);
    }
    // By drive, the pooled figures their sum (validating the pooled set too would double it).
    std::vector<enet::RoadCounts> drive_counts;
    enet::RoadCounts val_counts;
    if (val_by_drive.empty()) {
      val_counts = Validate(model, val, args);
    } else {
      for (const Dataset& d : val_by_drive) {
        drive_counts.push_back(Validate(model, d, args));
        val_counts.Add(drive_counts.back());
      }
    }
    const enet::RoadCounts extra_counts = Validate(model, extra_val, args);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double iou = val_counts.Iou();
    std::fprintf(
        stderr, "epoch %3d loss %.4f val road IoU %.4f precision %.4f recall %.4f (%.0f s)\n",
        epoch, loss_sum / steps, iou, val_counts.Precision(), val_counts.Recall(), seconds);
    log << epoch << ',' << loss_sum / steps << ',' << ce_sum / steps << ',' << dice_sum / steps
        << ',' << iou << ',' << val_counts.Precision() << ',' << val_counts.Recall() << ','
        << seconds;
    if (!extra_val.rgb.empty()) {
      std::fprintf(stderr, "          extra val road IoU %.4f precision %.4f recall %.4f\n",
                   extra_counts.Iou(), extra_counts.Precision(), extra_counts.Recall());
      log << ',' << extra_counts.Iou() << ',' << extra_counts.Precision() << ','
          << extra_counts.Recall();
      iou = 0.5 * (iou + extra_counts.Iou());
    }
    if (!val_by_drive.empty()) {
      // Each unseen drive weighs the same, however many frames it has.
      double drive_iou_sum = 0.0;
      for (std::size_t k = 0; k < val_by_drive.size(); ++k) {
        const enet::RoadCounts& c = drive_counts[k];
        std::fprintf(stderr, "          drive %s road IoU %.4f precision %.4f recall %.4f\n",
                     args.val_drives[k].c_str(), c.Iou(), c.Precision(), c.Recall());
        log << ',' << c.Iou() << ',' << c.Precision() << ',' << c.Recall();
        drive_iou_sum += c.Iou();
      }
      iou = drive_iou_sum / static_cast<double>(val_by_drive.size());
      if (!extra_val.rgb.empty()) iou = 0.5 * (iou + extra_counts.Iou());
    }
    log << std::endl;

    enet::SaveEnet(model, model_ckpt.string(), RoadIndex(args));
    {
      const fs::path tmp = optim_ckpt.string() + ".tmp";
      torch::save(optimizer, tmp.string());
      fs::rename(tmp, optim_ckpt);
    }
    if (args.select == "last" && !args.export_path.empty()) {
      enet::SaveEnet(model, args.export_path, RoadIndex(args));
    }
    if (iou > state.best_iou) {
      state.best_iou = iou;
      state.best_epoch = epoch;
      enet::SaveEnet(model, best_path.string(), RoadIndex(args));
      if (args.select == "best" && !args.export_path.empty()) {
        enet::SaveEnet(model, args.export_path, RoadIndex(args));
      }
      std::fprintf(stderr, "new best val road IoU %.4f at epoch %d%s%s\n", iou, epoch,
                   val_by_drive.size() > 1 ? " (mean over the validation drives)" : "",
                   extra_val.rgb.empty() ? "" : " (mean with the extra val set)");
    }
    state.next_epoch = epoch + 1;
    WriteState(state_file, state, args);  // last: a crash before it repeats this epoch
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  CLI::App app{"Train ENet on CamVid (road / not road, or every class)"};
  app.add_option("--data", args.data_dir, "CamVid folder (train/, trainannot/, val/, valannot/)");
  app.add_option("--work", args.work_dir, "Working folder: checkpoints, state.txt, log.csv");
  app.add_option("--export", args.export_path, "Also write the selected epoch's weights here");
  app.add_option("--select", args.select,
                 "best: --export holds the epoch of the best validation IoU; last: the last "
                 "epoch run (validation then chooses nothing)")
      ->check(CLI::IsMember({"best", "last"}));
  app.add_option("--width", args.width_px, "Training crop width, px, divisible by 8");
  app.add_option("--height", args.height_px, "Training crop height, px, divisible by 8");
  app.add_option("--batch", args.batch, "Images per step")->check(CLI::PositiveNumber);
  app.add_option("--epochs", args.epochs, "Last epoch + 1")->check(CLI::PositiveNumber);
  app.add_option("--lr", args.lr, "Adam learning rate")->check(CLI::PositiveNumber);
  app.add_option("--weight-decay", args.weight_decay, "Adam L2 weight decay");
  app.add_option("--seed", args.seed, "Seed of data order, augmentation and initialisation");
  app.add_option("--threads", args.threads, "libtorch intra-op threads")->check(CLI::Range(1, 64));
  app.add_option("--road-class", args.road_class, "Label index of road");
  app.add_option("--void-class", args.void_class, "Label index ignored by loss and IoU; -1: none");
  app.add_option("--max-steps", args.max_steps, "Steps per epoch, 0 = all (timing)");
  app.add_option("--max-val", args.max_val, "Validation images, 0 = all");
  app.add_flag("--resume", args.resume, "Continue from the checkpoint in --work");
  app.add_option("--init", args.init_path, "Start from these weights (fine-tuning)")
      ->check(CLI::ExistingFile);
  app.add_option("--extra", args.extra_dir,
                 "Second folder in CamVid's layout (tools/render_frames) mixed into training; its "
                 "val/ is scored on its own and the best epoch is the best mean IoU");
  app.add_option("--extra-road-class", args.extra_road_class, "Label index of road in --extra");
  app.add_option("--val-drives", args.val_drives,
                 "Validate on these drives (file-name prefix before '_', CamVid: 0001TP, 0006R0, "
                 "0016E5) and train on the others, train/ and val/ pooled")
      ->delimiter(',');
  app.add_option("--classes", args.classes,
                 "2: road / not road; more: the labels below it each a class (CamVid: 11), road "
                 "= --road-class")
      ->check(CLI::Range(2, 254));
  app.add_flag("--class-weighting", args.class_weighting,
               "Weigh the cross-entropy by ENet's 1 / ln(1.02 + class share)");
  app.add_option("--lr-schedule", args.lr_schedule,
                 "constant, or poly: lr (1 - epoch / epochs)^0.9")
      ->check(CLI::IsMember({"constant", "poly"}));
  app.add_option("--augment", args.augment,
                 "standard: scale, flip, brightness / contrast / saturation; strong: also roll, "
                 "exposure curve, white balance, noise, defocus")
      ->check(CLI::IsMember({"standard", "strong"}));
  CLI11_PARSE(app, argc, argv);
  try {
    return Run(args);
  } catch (const std::exception& e) {
    std::cerr << "train_enet: " << e.what() << "\n";
    return 1;
  }
}
