#include "enet_training.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace autopilot::perception::enet {

void RemapRoadLabels(cv::Mat* labels, int road_class, int void_class) {
  CV_Assert(labels != nullptr && labels->type() == CV_8UC1);
  for (int r = 0; r < labels->rows; ++r) {
    uint8_t* row = labels->ptr<uint8_t>(r);
    for (int c = 0; c < labels->cols; ++c) {
      const int v = row[c];
      row[c] = v == road_class ? uint8_t{1} : (v == void_class ? kIgnoreLabel : uint8_t{0});
    }
  }
}

void RemapClassLabels(cv::Mat* labels, int classes, int void_class) {
  CV_Assert(labels != nullptr && labels->type() == CV_8UC1 && classes >= 2 && classes < 255);
  for (int r = 0; r < labels->rows; ++r) {
    uint8_t* row = labels->ptr<uint8_t>(r);
    for (int c = 0; c < labels->cols; ++c) {
      const int v = row[c];
      if (v == void_class || v >= classes) row[c] = kIgnoreLabel;
    }
  }
}

torch::Tensor EnetClassWeights(const std::vector<cv::Mat>& labels, int classes, double c) {
  if (classes < 1 || !(c > 1.0)) throw std::invalid_argument("EnetClassWeights: bad arguments");
  std::vector<double> count(static_cast<std::size_t>(classes), 0.0);
  double total = 0.0;
  for (const cv::Mat& l : labels) {
    CV_Assert(l.type() == CV_8UC1);
    for (int r = 0; r < l.rows; ++r) {
      const uint8_t* row = l.ptr<uint8_t>(r);
      for (int k = 0; k < l.cols; ++k) {
        if (row[k] >= classes) continue;  // kIgnoreLabel
        count[row[k]] += 1.0;
        total += 1.0;
      }
    }
  }
  torch::Tensor w = torch::empty({classes}, torch::kFloat);
  for (int k = 0; k < classes; ++k) {
    const double p = total > 0.0 ? count[static_cast<std::size_t>(k)] / total : 0.0;
    w[k] = static_cast<float>(1.0 / std::log(c + p));
  }
  return w;
}

void Augment(const cv::Mat& rgb, const cv::Mat& labels, const AugmentOptions& options,
             std::mt19937_64& rng, cv::Mat* out_rgb, cv::Mat* out_labels) {
  CV_Assert(rgb.type() == CV_8UC3 && labels.type() == CV_8UC1 && rgb.size() == labels.size());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double scale = options.min_scale + (options.max_scale - options.min_scale) * unit(rng);
  // Resize so the image covers the crop in both directions, then by the random scale.
  const double cover = std::max(static_cast<double>(options.out_width_px) / rgb.cols,
                                static_cast<double>(options.out_height_px) / rgb.rows);
  const int w =
      std::max(options.out_width_px, static_cast<int>(std::lround(rgb.cols * cover * scale)));
  const int h =
      std::max(options.out_height_px, static_cast<int>(std::lround(rgb.rows * cover * scale)));
  cv::Mat rgb_s;
  cv::Mat lab_s;
  cv::resize(rgb, rgb_s, {w, h}, 0, 0, w < rgb.cols ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::resize(labels, lab_s, {w, h}, 0, 0, cv::INTER_NEAREST_EXACT);
  const int x0 =
      static_cast<int>(unit(rng) * (w - options.out_width_px + 1)) % (w - options.out_width_px + 1);
  const int y0 = static_cast<int>(unit(rng) * (h - options.out_height_px + 1)) %
                 (h - options.out_height_px + 1);
  if (options.max_rotation_deg > 0.0) {
    const double angle = options.max_rotation_deg * (2.0 * unit(rng) - 1.0);
    const cv::Mat r = cv::getRotationMatrix2D({0.5F * static_cast<float>(w - 1),
                                               0.5F * static_cast<float>(h - 1)},
                                              angle, 1.0);
    cv::warpAffine(rgb_s, rgb_s, r, rgb_s.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
    cv::warpAffine(lab_s, lab_s, r, lab_s.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT,
                   cv::Scalar::all(kIgnoreLabel));
  }
  const cv::Rect roi(x0, y0, options.out_width_px, options.out_height_px);
  cv::Mat rgb_c = rgb_s(roi).clone();
  cv::Mat lab_c = lab_s(roi).clone();
  if (unit(rng) < options.flip_probability) {
    cv::flip(rgb_c, rgb_c, 1);
    cv::flip(lab_c, lab_c, 1);
  }
  const double brightness = 1.0 + options.brightness_jitter * (2.0 * unit(rng) - 1.0);
  const double contrast = 1.0 + options.contrast_jitter * (2.0 * unit(rng) - 1.0);
  const double saturation = 1.0 + options.saturation_jitter * (2.0 * unit(rng) - 1.0);
  cv::Mat f;
  rgb_c.convertTo(f, CV_32FC3, brightness);
  cv::Mat grey;
  cv::cvtColor(f, grey, cv::COLOR_RGB2GRAY);
  const double mean = cv::mean(grey)[0];
  cv::Mat grey3;
  cv::cvtColor(grey, grey3, cv::COLOR_GRAY2RGB);
  // Saturation: blend with the grey image; contrast: scale around the mean grey level.
  f = grey3 + (f - grey3) * saturation;
  f = (f - cv::Scalar::all(mean)) * contrast + cv::Scalar::all(mean);
  if (options.gamma_jitter > 0.0) {
    const double g = std::exp(std::log1p(options.gamma_jitter) * (2.0 * unit(rng) - 1.0));
    cv::max(f, 0.0, f);
    cv::min(f, 255.0, f);
    cv::pow(f * (1.0 / 255.0), g, f);
    f *= 255.0;
  }
  if (options.channel_gain_jitter > 0.0) {
    cv::Scalar gain;
    for (int c = 0; c < 3; ++c) gain[c] = 1.0 + options.channel_gain_jitter * (2.0 * unit(rng) - 1.0);
    cv::multiply(f, gain, f);
  }
  if (options.blur_probability > 0.0 && unit(rng) < options.blur_probability) {
    const double sigma = 0.5 + unit(rng);
    cv::GaussianBlur(f, f, {0, 0}, sigma);
  }
  if (options.max_noise_stddev > 0.0) {
    const double stddev = options.max_noise_stddev * unit(rng);
    cv::Mat noise(f.size(), CV_32FC3);
    cv::RNG noise_rng(rng());
    noise_rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0.0), cv::Scalar::all(stddev));
    f += noise;
  }
  f.convertTo(*out_rgb, CV_8UC3);  // saturates to [0, 255]
  *out_labels = lab_c;
}

AugmentOptions StrongAugmentOptions(int out_width_px, int out_height_px) {
  AugmentOptions o;
  o.out_width_px = out_width_px;
  o.out_height_px = out_height_px;
  o.brightness_jitter = 0.4;
  o.contrast_jitter = 0.4;
  o.saturation_jitter = 0.4;
  o.max_rotation_deg = 5.0;
  o.gamma_jitter = 0.6;  // g in [0.63, 1.6]: a stop or so darker or brighter mid-tones
  o.channel_gain_jitter = 0.1;
  o.max_noise_stddev = 6.0;
  o.blur_probability = 0.3;
  return o;
}

Batch MakeBatch(const std::vector<cv::Mat>& rgb, const std::vector<cv::Mat>& labels) {
  if (rgb.empty() || rgb.size() != labels.size()) {
    throw std::invalid_argument("MakeBatch: need as many labels as images, at least one");
  }
  const int h = rgb[0].rows;
  const int w = rgb[0].cols;
  const auto n = static_cast<int64_t>(rgb.size());
  torch::Tensor images = torch::empty({n, h, w, 3}, torch::kUInt8);
  torch::Tensor targets = torch::empty({n, h, w}, torch::kUInt8);
  for (int64_t i = 0; i < n; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    CV_Assert(rgb[idx].type() == CV_8UC3 && labels[idx].type() == CV_8UC1);
    CV_Assert(rgb[idx].rows == h && rgb[idx].cols == w && labels[idx].size() == rgb[idx].size());
    cv::Mat dst_img(h, w, CV_8UC3, images[i].data_ptr<uint8_t>());
    rgb[idx].copyTo(dst_img);
    cv::Mat dst_lab(h, w, CV_8UC1, targets[i].data_ptr<uint8_t>());
    labels[idx].copyTo(dst_lab);
  }
  return {NormalizeRgbBatch(images), targets.to(torch::kLong)};
}

LossParts DiceCrossEntropyLoss(const torch::Tensor& logits, const torch::Tensor& target,
                               int64_t road_index, const torch::Tensor& class_weights) {
  namespace F = torch::nn::functional;
  LossParts parts;
  auto ce = F::CrossEntropyFuncOptions().ignore_index(kIgnoreLabel);
  if (class_weights.defined()) ce.weight(class_weights.to(logits.scalar_type()));
  parts.cross_entropy = F::cross_entropy(logits, target, ce);
  const torch::Tensor valid = target.ne(kIgnoreLabel).to(logits.scalar_type());
  const torch::Tensor road_p = torch::softmax(logits, 1).select(1, road_index) * valid;
  const torch::Tensor road_g = target.eq(road_index).to(logits.scalar_type());
  // Soft Dice (Milletari et al. 2016) with a smoothing of 1 pixel.
  const torch::Tensor inter = (road_p * road_g).sum();
  parts.dice = 1.0 - (2.0 * inter + 1.0) / (road_p.sum() + road_g.sum() + 1.0);
  parts.total = parts.cross_entropy + parts.dice;
  return parts;
}

LossParts TrainStep(Enet& model, torch::optim::Optimizer& optimizer, const Batch& batch,
                    int64_t road_index, const torch::Tensor& class_weights) {
  model->train();
  optimizer.zero_grad();
  const torch::Tensor logits = model->forward(batch.input);
  LossParts parts = DiceCrossEntropyLoss(logits, batch.target, road_index, class_weights);
  parts.total.backward();
  optimizer.step();
  return {parts.total.detach(), parts.cross_entropy.detach(), parts.dice.detach()};
}

void RoadCounts::Add(const RoadCounts& o) {
  true_positive += o.true_positive;
  false_positive += o.false_positive;
  false_negative += o.false_negative;
  true_negative += o.true_negative;
}

double RoadCounts::Iou() const {
  const int64_t u = true_positive + false_positive + false_negative;
  return u == 0 ? 0.0 : static_cast<double>(true_positive) / static_cast<double>(u);
}

double RoadCounts::Precision() const {
  const int64_t p = true_positive + false_positive;
  return p == 0 ? 0.0 : static_cast<double>(true_positive) / static_cast<double>(p);
}

double RoadCounts::Recall() const {
  const int64_t g = true_positive + false_negative;
  return g == 0 ? 0.0 : static_cast<double>(true_positive) / static_cast<double>(g);
}

RoadCounts CountRoad(const torch::Tensor& predicted_road, const torch::Tensor& target,
                     int64_t road_index) {
  const torch::Tensor valid = target.ne(kIgnoreLabel);
  const torch::Tensor pred = predicted_road.to(torch::kBool) & valid;
  const torch::Tensor truth = target.eq(road_index) & valid;
  RoadCounts c;
  c.true_positive = (pred & truth).sum().item<int64_t>();
  c.false_positive = (pred & ~truth).sum().item<int64_t>();
  c.false_negative = (~pred & truth).sum().item<int64_t>();
  c.true_negative = (valid & ~pred & ~truth).sum().item<int64_t>();
  return c;
}

void SaveEnet(Enet& model, const std::string& path, int64_t road_index) {
  if (road_index < 0 || road_index >= model->classes()) {
    throw std::invalid_argument("SaveEnet: road index " + std::to_string(road_index) +
                                " is not one of the " + std::to_string(model->classes()) +
                                " classes");
  }
  torch::serialize::OutputArchive archive;
  model->save(archive);
  archive.write("enet_classes", torch::tensor({model->classes()}, torch::kLong), true);
  archive.write("enet_road_index", torch::tensor({road_index}, torch::kLong), true);
  // Write then rename, so a reader (or a crash) never sees half a file.
  const std::string tmp = path + ".tmp";
  archive.save_to(tmp);
  std::filesystem::rename(tmp, path);
}

namespace {

// Opens a weights file into `archive` and reads its class count (2..256): NotFound for a missing
// file, InvalidArgument for one that is not ENet weights.
core::StatusOr<int64_t> OpenWeights(const std::string& path,
                                    torch::serialize::InputArchive* archive) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return core::NotFoundError("ENet weights '" + path + "' not found");
  }
  archive->load_from(path);
  torch::Tensor classes;
  if (!archive->try_read("enet_classes", classes, true) || classes.numel() != 1) {
    return core::InvalidArgumentError("'" + path +
                                      "' is not an ENet weights file (no class count)");
  }
  const int64_t n = classes.item<int64_t>();
  if (n < 2 || n > 256) {
    return core::InvalidArgumentError("'" + path + "' has " + std::to_string(n) +
                                      " classes; need 2..256");
  }
  return n;
}

// libtorch's messages carry a C++ backtrace after their first line: a person reads the line.
std::string FirstLine(const std::string& what) { return what.substr(0, what.find('\n')); }

}  // namespace

core::StatusOr<Enet> LoadEnet(const std::string& path) {
  try {
    torch::serialize::InputArchive archive;
    auto classes = OpenWeights(path, &archive);
    if (!classes.ok()) return classes.status();
    EnetOptions options;
    options.classes = classes.value();
    Enet model(options);
    model->load(archive);
    model->eval();
    return model;
  } catch (const std::exception& e) {
    return core::InvalidArgumentError("cannot read ENet weights '" + path +
                                      "': " + FirstLine(e.what()));
  }
}

core::StatusOr<int64_t> LoadEnetRoadIndex(const std::string& path) {
  try {
    torch::serialize::InputArchive archive;
    auto classes = OpenWeights(path, &archive);
    if (!classes.ok()) return classes.status();
    torch::Tensor road;
    if (!archive.try_read("enet_road_index", road, true)) return int64_t{1};
    if (road.numel() != 1 || road.item<int64_t>() < 0 || road.item<int64_t>() >= classes.value()) {
      return core::InvalidArgumentError("'" + path + "' names a road class it does not have");
    }
    return road.item<int64_t>();
  } catch (const std::exception& e) {
    return core::InvalidArgumentError("cannot read ENet weights '" + path +
                                      "': " + FirstLine(e.what()));
  }
}

}  // namespace autopilot::perception::enet
