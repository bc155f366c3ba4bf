// The colour camera through V4L2 (the Astra's RGB is a UVC device), with OpenCV's V4L2 backend.
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "autopilot/drivers/camera.hpp"

namespace autopilot::drivers {

namespace {

// Waits at most this long for a frame in one poll: the camera task never blocks on the device.
constexpr std::int64_t kPollWaitNs = 1'000'000;

class V4l2ColourSource final : public FrameSource {
 public:
  explicit V4l2ColourSource(const V4l2ColourOptions& options) : options_(options) {}
  ~V4l2ColourSource() override { Close(); }

  core::Status Open() override {
    AUTOPILOT_RETURN_IF_ERROR(options_.Validate());
    Close();
    std::error_code ec;
    if (!std::filesystem::exists(options_.device, ec))
      return core::UnavailableError(Describe() + ": no such device");
    try {
      cv::VideoCapture cap;
      if (!cap.open(options_.device, cv::CAP_V4L2))
        return core::UnavailableError(Describe() +
                                      ": cannot be opened as a capture device (busy, or not one)");
      cap.set(cv::CAP_PROP_FRAME_WIDTH, options_.width);
      cap.set(cv::CAP_PROP_FRAME_HEIGHT, options_.height);
      cap.set(cv::CAP_PROP_FPS, options_.rate_hz);
      cap.set(cv::CAP_PROP_BUFFERSIZE, 1);  // the newest frame, not a queue of old ones
      caps_.push_back(std::move(cap));
    } catch (const cv::Exception& e) {
      return core::UnavailableError(Describe() + ": " + e.what());
    }
    return core::Status::Ok();
  }

  core::StatusOr<bool> Poll(core::TimeUs now_us, RgbdFrame* frame) override {
    if (caps_.empty()) return core::FailedPreconditionError(Describe() + ": not open");
    std::error_code ec;
    if (!std::filesystem::exists(options_.device, ec))
      return core::UnavailableError(Describe() + ": the device went away");
    try {
      std::vector<int> ready;
      if (!cv::VideoCapture::waitAny(caps_, ready, kPollWaitNs) || ready.empty()) return false;
      if (!caps_[0].retrieve(bgr_) || bgr_.empty())
        return core::UnavailableError(Describe() + ": a frame was ready but could not be read");
    } catch (const cv::Exception& e) {
      return core::UnavailableError(Describe() + ": " + e.what());
    }
    if (bgr_.type() != CV_8UC3) {
      ++bad_frames_;
      return false;
    }
    frame->time_us = now_us;
    frame->width = bgr_.cols;
    frame->height = bgr_.rows;
    frame->depth_m.clear();
    frame->rgb.resize(bgr_.total() * 3);
    cv::Mat rgb(bgr_.rows, bgr_.cols, CV_8UC3, frame->rgb.data());
    cv::cvtColor(bgr_, rgb, cv::COLOR_BGR2RGB);
    return true;
  }

  void Close() override { caps_.clear(); }

  std::string Describe() const override {
    return "v4l2 " + options_.device + " " + std::to_string(options_.width) + "x" +
           std::to_string(options_.height);
  }
  std::uint64_t bad_frames() const override { return bad_frames_; }

 private:
  V4l2ColourOptions options_;
  std::vector<cv::VideoCapture> caps_;  // one, or none while closed (waitAny takes a list)
  cv::Mat bgr_;
  std::uint64_t bad_frames_ = 0;
};

}  // namespace

core::Status V4l2ColourOptions::Validate() const {
  if (device.empty()) return core::InvalidArgumentError("v4l2: device is empty");
  if (width < 16 || width > 4096 || height < 12 || height > 4096)
    return core::InvalidArgumentError("v4l2: width x height must be in [16, 4096] x [12, 4096]");
  if (!(rate_hz > 0.0 && rate_hz <= 120.0))
    return core::InvalidArgumentError("v4l2: rate_hz must be in (0, 120]");
  return core::Status::Ok();
}

std::unique_ptr<FrameSource> MakeV4l2ColourSource(const V4l2ColourOptions& options) {
  return std::make_unique<V4l2ColourSource>(options);
}

}  // namespace autopilot::drivers
