#include "autopilot/perception/segmentation_eval.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace autopilot::perception {
namespace {

namespace fs = std::filesystem;

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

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
    out << "drive " << name << ": frames " << d.frames << " iou " << Fixed(d.score.Iou(), 4)
        << " precision " << Fixed(d.score.Precision(), 4) << " recall "
        << Fixed(d.score.Recall(), 4) << "\n";
  }
  out
      << "road_precision=" << Fixed(result.score.Precision(), 4)
      << " road_recall=" << Fixed(result.score.Recall(), 4) << "\n"
      << "ms_per_frame=" << Fixed(1000.0 * segment_s / result.frames, 1) << "\n"
      << "road_iou=" << Fixed(result.score.Iou(), 4) << " fps=" << Fixed(result.fps, 2) << "\n";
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
  const cv::Mat mask(seg.value().height, seg.value().width, CV_8UC1, seg.value().mask.data());
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::Mat tinted = bgr.clone();
  tinted.setTo(cv::Scalar(0, 255, 0), mask);
  cv::Mat overlay;
  cv::addWeighted(bgr, 0.5, tinted, 0.5, 0.0, overlay);
  try {
    if (!cv::imwrite(out_path, overlay)) {
      return core::InvalidArgumentError("cannot write '" + out_path + "'");
    }
  } catch (const std::exception& e) {
    return core::InvalidArgumentError("cannot write '" + out_path + "': " + e.what());
  }
  out << "road pixels " << seg.value().road_pixel_count << " of " << rgb.total()
      << ", mean road confidence " << Fixed(seg.value().mean_road_confidence, 3) << ", wrote "
      << out_path << "\n";
  return core::Status::Ok();
}

}  // namespace autopilot::perception
