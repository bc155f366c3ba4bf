#include "autopilot/perception/segmentation_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "autopilot/core/format.hpp"
#include "autopilot/perception/camera_jpeg.hpp"

namespace autopilot::perception {
namespace {

namespace fs = std::filesystem;


// Reads an 8-bit colour image as RGB; empty on failure.
cv::Mat ReadRgb(const std::string& path) {
  const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  if (bgr.empty()) return {};
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

RgbImageView View(const cv::Mat& rgb, int64_t sample_time_us) {
  RgbImageView v;
  v.width = rgb.cols;
  v.height = rgb.rows;
  v.rgb = std::span<const uint8_t>(rgb.ptr<uint8_t>(), rgb.total() * 3);
  v.sample_time_us = sample_time_us;
  return v;
}

// The q-quantile of an 8-bit grey image.
double GreyQuantile(const cv::Mat& grey, double q) {
  int histogram[256] = {};
  for (int r = 0; r < grey.rows; ++r) {
    const uint8_t* row = grey.ptr<uint8_t>(r);
    for (int c = 0; c < grey.cols; ++c) ++histogram[row[c]];
  }
  const double want = q * static_cast<double>(grey.total());
  double seen = 0.0;
  for (int v = 0; v < 256; ++v) {
    seen += histogram[v];
    if (seen >= want) return v;
  }
  return 255.0;
}

// A frame made unusable on purpose (EvalSegmentationOptions::degradations).
cv::Mat Degrade(const cv::Mat& rgb, const std::string& way, uint64_t seed) {
  cv::Mat out;
  cv::Mat grey;
  cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
  if (way == "overexposed") {
    // The sensor saturated: the exposure that takes the ground's median grey to white.
    const double median = std::max(1.0, GreyQuantile(grey.rowRange(grey.rows / 2, grey.rows), 0.5));
    rgb.convertTo(out, CV_8UC3, 255.0 / median);
  } else if (way == "dark") {
    // Underexposed: the exposure that takes the frame's 99th-percentile grey to 10.
    rgb.convertTo(out, CV_8UC3, 10.0 / std::max(1.0, GreyQuantile(grey, 0.99)));
  } else if (way == "lens_covered") {
    cv::Mat small;
    cv::resize(rgb, small, {std::max(1, rgb.cols / 32), std::max(1, rgb.rows / 32)}, 0, 0,
               cv::INTER_AREA);
    cv::resize(small, out, rgb.size(), 0, 0, cv::INTER_LINEAR);
    cv::GaussianBlur(out, out, {0, 0}, std::max(2.0, rgb.cols / 20.0));
    // Light through a fingertip: dim and red-orange.
    out.convertTo(out, CV_32FC3, 0.15);
    out = out + cv::Scalar(70, 30, 20);
    out.convertTo(out, CV_8UC3);
  } else if (way == "motion_blur") {
    const int len = std::max(3, rgb.cols / 8);
    const cv::Mat kernel(1, len, CV_32F, cv::Scalar(1.0 / len));
    cv::filter2D(rgb, out, -1, kernel);
  } else {  // sky
    std::mt19937_64 rng(seed);
    cv::Mat clouds(std::max(1, rgb.rows / 16), std::max(1, rgb.cols / 16), CV_32F);
    cv::randu(clouds, 0.0, 1.0);
    cv::resize(clouds, clouds, rgb.size(), 0, 0, cv::INTER_CUBIC);
    cv::GaussianBlur(clouds, clouds, {0, 0}, rgb.cols / 30.0 + 1.0);
    const double shift = std::uniform_real_distribution<double>(-20.0, 20.0)(rng);
    out.create(rgb.size(), CV_8UC3);
    for (int r = 0; r < out.rows; ++r) {
      const double t = static_cast<double>(r) / std::max(1, out.rows - 1);
      const double sky[3] = {60 + 90 * t + shift, 120 + 70 * t + shift, 220 + 25 * t};
      for (int c = 0; c < out.cols; ++c) {
        const double w = std::clamp(clouds.at<float>(r, c) * 1.6 - 0.5, 0.0, 1.0);
        cv::Vec3b& px = out.at<cv::Vec3b>(r, c);
        for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<uint8_t>(sky[k] + w * (235 - sky[k]));
      }
    }
  }
  return out;
}

constexpr const char* kDegradations[] = {"overexposed", "dark", "lens_covered", "motion_blur",
                                         "sky"};

void AddCertainty(const RoadSegmentation& seg, CertaintyStats* stats) {
  stats->values.push_back(seg.certainty);
  stats->clipped.push_back(seg.clipped_fraction);
  stats->texture.push_back(seg.texture);
  if (!seg.usable) ++stats->flagged;
}

// "p5 0.710 p50 0.880 p95 0.950" of the values.
std::string Quantiles(std::vector<float> v) {
  if (v.empty()) return "none";
  std::sort(v.begin(), v.end());
  auto q = [&](double f) {
    return v[std::min(v.size() - 1, static_cast<std::size_t>(f * static_cast<double>(v.size())))];
  };
  return "min " + core::FormatFixed(v.front(), 3) + " p1 " + core::FormatFixed(q(0.01), 3) + " p5 " + core::FormatFixed(q(0.05), 3) +
         " p50 " + core::FormatFixed(q(0.5), 3) + " p95 " + core::FormatFixed(q(0.95), 3) + " p99 " + core::FormatFixed(q(0.99), 3) +
         " max " + core::FormatFixed(v.back(), 3);
}

}  // namespace

std::string DriveOf(std::string_view file_name) {
  const std::size_t slash = file_name.find_last_of('/');
  if (slash != std::string_view::npos) file_name.remove_prefix(slash + 1);
  const std::size_t cut = file_name.find('_');
  if (cut != std::string_view::npos) return std::string(file_name.substr(0, cut));
  return std::string(file_name.substr(0, file_name.rfind('.')));
}

double RoadScore::Iou() const {
  const long long u = true_positive + false_positive + false_negative;
  return u == 0 ? 0.0 : static_cast<double>(true_positive) / static_cast<double>(u);
}
double RoadScore::Precision() const {
  const long long p = true_positive + false_positive;
  return p == 0 ? 0.0 : static_cast<double>(true_positive) / static_cast<double>(p);
}
double RoadScore::Recall() const {
  const long long g = true_positive + false_negative;
  return g == 0 ? 0.0 : static_cast<double>(true_positive) / static_cast<double>(g);
}

core::StatusOr<EvalSegmentationResult> EvalRoadSegmentation(const EvalSegmentationOptions& options,
                                                            std::ostream& out) {
  std::error_code ec;
  if (!fs::is_directory(options.images_dir, ec)) {
    return core::NotFoundError("images folder '" + options.images_dir + "' not found");
  }
  if (!fs::is_directory(options.labels_dir, ec)) {
    return core::NotFoundError("labels folder '" + options.labels_dir + "' not found");
  }
  if (options.road_class < 0 || options.road_class > 255 || options.void_class > 255 ||
      options.road_class == options.void_class) {
    return core::InvalidArgumentError("road class must be in [0, 255] and differ from void");
  }
  if (options.max_images < 0) return core::InvalidArgumentError("max_images is negative");
  auto segmenter = RoadSegmenter::Create(options.segmenter);
  if (!segmenter.ok()) return segmenter.status();

  std::vector<fs::path> images;
  for (const auto& e : fs::directory_iterator(options.images_dir, ec)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg") images.push_back(e.path());
  }
  std::sort(images.begin(), images.end());
  if (!options.drives.empty()) {
    std::erase_if(images, [&](const fs::path& p) {
      return std::find(options.drives.begin(), options.drives.end(),
                       DriveOf(p.filename().string())) == options.drives.end();
    });
  }
  if (options.max_images > 0 && images.size() > static_cast<std::size_t>(options.max_images)) {
    images.resize(static_cast<std::size_t>(options.max_images));
  }

  EvalSegmentationResult result;
  double segment_s = 0.0;
  for (const fs::path& image_path : images) {
    fs::path label_path = fs::path(options.labels_dir) / image_path.filename();
    label_path.replace_extension(".png");
    const cv::Mat rgb = ReadRgb(image_path.string());
    const cv::Mat label = cv::imread(label_path.string(), cv::IMREAD_UNCHANGED);
    if (rgb.empty() || label.empty() || label.type() != CV_8UC1) {
      out << "skipped " << image_path.filename().string()
          << ": unreadable image, or label missing or not 8-bit single-channel\n";
      ++result.skipped;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    auto seg = segmenter.value().Segment(View(rgb, result.frames));
    segment_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!seg.ok()) {
      out << "skipped " << image_path.filename().string() << ": " << seg.status().ToString()
          << "\n";
      ++result.skipped;
      continue;
    }
    // Score at the label's resolution (CamVid: the same as the image).
    cv::Mat mask(seg.value().height, seg.value().width, CV_8UC1, seg.value().mask.data());
    if (mask.size() != label.size()) {
      cv::Mat resized;
      cv::resize(mask, resized, label.size(), 0, 0, cv::INTER_NEAREST_EXACT);
      mask = resized;
    }
    DriveScore& drive = result.drives[DriveOf(image_path.filename().string())];
    RoadScore frame;
    for (int r = 0; r < label.rows; ++r) {
      const uint8_t* l = label.ptr<uint8_t>(r);
      const uint8_t* m = mask.ptr<uint8_t>(r);
      for (int c = 0; c < label.cols; ++c) {
        if (l[c] == options.void_class) continue;
        const bool truth = l[c] == options.road_class;
        const bool pred = m[c] != 0;
        frame.true_positive += truth && pred;
        frame.false_positive += !truth && pred;
        frame.false_negative += truth && !pred;
      }
    }
    for (RoadScore* sum : {&result.score, &drive.score}) {
      sum->true_positive += frame.true_positive;
      sum->false_positive += frame.false_positive;
      sum->false_negative += frame.false_negative;
    }
    ++drive.frames;
    ++result.frames;
    AddCertainty(seg.value(), &result.clean);
    if (options.degradations) {
      for (const char* way : kDegradations) {
        const cv::Mat bad = Degrade(rgb, way, static_cast<uint64_t>(result.frames));
        auto bad_seg = segmenter.value().Segment(View(bad, result.frames));
        if (!bad_seg.ok()) {
          out << "skipped " << image_path.filename().string() << " " << way << ": "
              << bad_seg.status().ToString() << "\n";
          continue;
        }
        AddCertainty(bad_seg.value(), &result.degraded[way]);
      }
    }
  }
  if (result.frames == 0) {
    return core::NotFoundError("no image in '" + options.images_dir +
                               "' with a readable label in '" + options.labels_dir + "'" +
                               (options.drives.empty() ? "" : " of the drives asked for"));
  }
  result.fps = segment_s > 0.0 ? result.frames / segment_s : 0.0;
  const auto& s = options.segmenter;
  out << "model " << s.model_path << ", input " << s.input_width_px << "x" << s.input_height_px
      << ", " << s.intra_op_threads << " threads\n"
      << "frames " << result.frames << " (skipped " << result.skipped << ")\n";
  for (const auto& [name, d] : result.drives) {
    out << "drive " << name << ": frames " << d.frames << " iou " << core::FormatFixed(d.score.Iou(), 4)
        << " precision " << core::FormatFixed(d.score.Precision(), 4) << " recall "
        << core::FormatFixed(d.score.Recall(), 4) << "\n";
  }
  auto usable_line = [&](const std::string& name, const CertaintyStats& c) {
    const double n = static_cast<double>(std::max<std::size_t>(1, c.values.size()));
    out << "unusable " << name << ": " << c.flagged << " of " << c.values.size() << " ("
        << core::FormatFixed(100.0 * c.flagged / n, 1) << " %); certainty " << Quantiles(c.values)
        << "; clipped " << Quantiles(c.clipped) << "; texture " << Quantiles(c.texture) << "\n";
  };
  usable_line("clean", result.clean);
  for (const auto& [way, c] : result.degraded) usable_line(way, c);
  out << "road_precision=" << core::FormatFixed(result.score.Precision(), 4)
      << " road_recall=" << core::FormatFixed(result.score.Recall(), 4) << "\n"
      << "ms_per_frame=" << core::FormatFixed(1000.0 * segment_s / result.frames, 1) << "\n"
      << "road_iou=" << core::FormatFixed(result.score.Iou(), 4) << " fps=" << core::FormatFixed(result.fps, 2) << "\n";
  return result;
}

core::Status WriteRoadOverlay(const RoadSegmenter::Options& segmenter, const std::string& in_path,
                              const std::string& out_path, std::ostream& out) {
  const cv::Mat rgb = ReadRgb(in_path);
  if (rgb.empty()) return core::InvalidArgumentError("cannot read image '" + in_path + "'");
  auto seg_model = RoadSegmenter::Create(segmenter);
  if (!seg_model.ok()) return seg_model.status();
  auto seg = seg_model.value().Segment(View(rgb, 0));
  if (!seg.ok()) return seg.status();
  const cv::Mat contiguous = rgb.isContinuous() ? rgb : rgb.clone();
  std::vector<std::uint8_t> tinted =
      TintRoad(contiguous.cols, contiguous.rows,
               {contiguous.data, contiguous.total() * contiguous.elemSize()}, seg.value().mask);
  cv::Mat overlay;
  cv::cvtColor(cv::Mat(contiguous.rows, contiguous.cols, CV_8UC3, tinted.data()), overlay,
               cv::COLOR_RGB2BGR);
  try {
    if (!cv::imwrite(out_path, overlay)) {
      return core::InvalidArgumentError("cannot write '" + out_path + "'");
    }
  } catch (const std::exception& e) {
    return core::InvalidArgumentError("cannot write '" + out_path + "': " + e.what());
  }
  out << "road pixels " << seg.value().road_pixel_count << " of " << rgb.total()
      << ", mean road confidence " << core::FormatFixed(seg.value().mean_road_confidence, 3) << ", wrote "
      << out_path << "\n";
  return core::Status::Ok();
}

}  // namespace autopilot::perception
