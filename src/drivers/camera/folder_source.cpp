// A folder of recorded RGB-D frames replayed on the caller's clock (the bench's camera).
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "autopilot/drivers/camera.hpp"

namespace autopilot::drivers {

namespace {

struct IndexEntry {
  double time_s = 0.0;
  std::string colour;  // absolute, or empty
  std::string depth;
};

std::string Trim(std::string s) {
  const auto not_space = [](unsigned char c) { return !std::isspace(c); };
  s.erase(s.begin(), std::find_if(s.begin(), s.end(), not_space));
  s.erase(std::find_if(s.rbegin(), s.rend(), not_space).base(), s.end());
  return s;
}

class FolderSource final : public FrameSource {
 public:
  explicit FolderSource(const FolderOptions& options) : options_(options) {}

  core::Status Open() override {
    AUTOPILOT_RETURN_IF_ERROR(options_.Validate());
    Close();
    const std::filesystem::path dir(options_.path);
    const std::filesystem::path index_path = dir / "frames.csv";
    std::ifstream in(index_path);
    if (!in) return core::NotFoundError(Describe() + ": no " + index_path.string());
    std::vector<IndexEntry> entries;
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      line = Trim(line);
      if (line.empty() || line[0] == '#') continue;
      const std::string where = index_path.string() + ":" + std::to_string(line_no) + ": ";
      const auto c1 = line.find(',');
      const auto c2 = c1 == std::string::npos ? c1 : line.find(',', c1 + 1);
      if (c2 == std::string::npos || line.find(',', c2 + 1) != std::string::npos)
        return core::InvalidArgumentError(where + "expected time_s,colour,depth");
      IndexEntry e;
      const std::string t = Trim(line.substr(0, c1));
      char* end = nullptr;
      errno = 0;
      e.time_s = std::strtod(t.c_str(), &end);
      if (t.empty() || end != t.c_str() + t.size() || errno != 0 || !std::isfinite(e.time_s))
        return core::InvalidArgumentError(where + "time_s '" + t + "' is not a number");
      if (!entries.empty() && !(e.time_s > entries.back().time_s))
        return core::InvalidArgumentError(where + "times must increase");
      const std::string colour = Trim(line.substr(c1 + 1, c2 - c1 - 1));
      const std::string depth = Trim(line.substr(c2 + 1));
      if (colour.empty() && depth.empty())
        return core::InvalidArgumentError(where + "neither a colour nor a depth file");
      if (!colour.empty()) e.colour = (dir / colour).string();
      if (!depth.empty()) e.depth = (dir / depth).string();
      entries.push_back(std::move(e));
    }
    if (entries.empty()) return core::InvalidArgumentError(index_path.string() + ": no frames");
    entries_ = std::move(entries);
    next_ = 0;
    start_us_ = -1;
    open_ = true;
    return core::Status::Ok();
  }

  core::StatusOr<bool> Poll(core::TimeUs now_us, RgbdFrame* frame) override {
    if (!open_) return core::FailedPreconditionError(Describe() + ": not open");
    if (finished()) return false;
    if (start_us_ < 0) start_us_ = now_us;
    const double played_s = core::ToSeconds(now_us - start_us_) + entries_.front().time_s;
    if (entries_[next_].time_s > played_s) return false;
    // The newest due frame only (newest-frame-only, as from a live camera).
    std::size_t k = next_;
    while (k + 1 < entries_.size() && entries_[k + 1].time_s <= played_s) ++k;
    const IndexEntry& e = entries_[k];
    frame->time_us = start_us_ + core::FromSeconds(e.time_s - entries_.front().time_s);
    next_ = k + 1;
    if (next_ == entries_.size() && options_.loop) {
      next_ = 0;
      start_us_ = -1;
    }
    frame->rgb.clear();
    frame->depth_m.clear();
    cv::Mat depth;
    if (!e.depth.empty()) {
      depth = cv::imread(e.depth, cv::IMREAD_ANYDEPTH);
      if (depth.empty() || depth.type() != CV_16UC1) {
        ++bad_frames_;
        return false;
      }
    }
    cv::Mat bgr;
    if (!e.colour.empty()) {
      bgr = cv::imread(e.colour, cv::IMREAD_COLOR);
      if (bgr.empty()) {
        ++bad_frames_;
        return false;
      }
      // One size a frame: a colour image of another size is scaled onto the depth's grid.
      if (!depth.empty() && (bgr.cols != depth.cols || bgr.rows != depth.rows))
        cv::resize(bgr, bgr, depth.size(), 0, 0, cv::INTER_AREA);
    }
    const cv::Mat& any = depth.empty() ? bgr : depth;
    frame->width = any.cols;
    frame->height = any.rows;
    if (!depth.empty()) {
      frame->depth_m.resize(depth.total());
      cv::Mat out(depth.rows, depth.cols, CV_32FC1, frame->depth_m.data());
      depth.convertTo(out, CV_32F, 1e-3);
    }
    if (!bgr.empty()) {
      frame->rgb.resize(bgr.total() * 3);
      cv::Mat out(bgr.rows, bgr.cols, CV_8UC3, frame->rgb.data());
      cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
    }
    return true;
  }

  void Close() override { open_ = false; }
  std::string Describe() const override { return "folder " + options_.path; }
  std::uint64_t bad_frames() const override { return bad_frames_; }
  bool finished() const override { return open_ && next_ >= entries_.size(); }

 private:
  FolderOptions options_;
  std::vector<IndexEntry> entries_;
  std::size_t next_ = 0;
  core::TimeUs start_us_ = -1;  // the clock at the first poll of this pass
  bool open_ = false;
  std::uint64_t bad_frames_ = 0;
};

}  // namespace

core::Status FolderOptions::Validate() const {
  if (path.empty()) return core::InvalidArgumentError("folder: path is empty");
  return core::Status::Ok();
}

std::unique_ptr<FrameSource> MakeFolderSource(const FolderOptions& options) {
  return std::make_unique<FolderSource>(options);
}

}  // namespace autopilot::drivers
