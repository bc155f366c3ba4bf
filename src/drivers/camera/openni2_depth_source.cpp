// The depth camera through OpenNI2 (the Astra's depth; any OpenNI2 device, or an .oni recording
// through OpenNI2's file driver).
#include <OpenNI.h>

#include <cmath>
#include <cstdlib>

#include "autopilot/drivers/camera.hpp"

namespace autopilot::drivers {

namespace {

// Waits at most this long for a frame in one poll (ms): the camera task never blocks on it.
constexpr int kPollWaitMs = 1;

std::string OniError() {
  const char* e = openni::OpenNI::getExtendedError();
  std::string s = e != nullptr ? e : "";
  // OpenNI2's messages start with a tab and may end with newlines.
  while (!s.empty() && (s.front() == '\t' || s.front() == ' ')) s.erase(s.begin());
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s.empty() ? "no reason given" : s;
}

class OpenNi2DepthSource final : public FrameSource {
 public:
  explicit OpenNi2DepthSource(const OpenNi2DepthOptions& options) : options_(options) {}
  ~OpenNi2DepthSource() override {
    Close();
    if (initialized_) openni::OpenNI::shutdown();
  }

  core::Status Open() override {
    AUTOPILOT_RETURN_IF_ERROR(options_.Validate());
    Close();
    if (!initialized_) {
      if (openni::OpenNI::initialize() != openni::STATUS_OK)
        return core::UnavailableError(Describe() + ": OpenNI2 did not start: " + OniError());
      initialized_ = true;
    }
    const char* uri = options_.uri.empty() ? openni::ANY_DEVICE : options_.uri.c_str();
    if (device_.open(uri) != openni::STATUS_OK)
      return core::UnavailableError(Describe() + ": " + OniError());
    if (!device_.hasSensor(openni::SENSOR_DEPTH)) {
      device_.close();
      return core::UnavailableError(Describe() + ": the device has no depth sensor");
    }
    if (stream_.create(device_, openni::SENSOR_DEPTH) != openni::STATUS_OK) {
      const std::string why = OniError();
      device_.close();
      return core::UnavailableError(Describe() + ": no depth stream: " + why);
    }
    // A recording plays the mode it was recorded in; a device gets the nearest supported one.
    if (!device_.isFile()) ChooseMode();
    stream_.setMirroringEnabled(false);
    if (options_.register_to_colour &&
        device_.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR)) {
      device_.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR);
    }
    if (stream_.start() != openni::STATUS_OK) {
      const std::string why = OniError();
      stream_.destroy();
      device_.close();
      return core::UnavailableError(Describe() + ": the depth stream did not start: " + why);
    }
    open_ = true;
    return core::Status::Ok();
  }

  core::StatusOr<bool> Poll(core::TimeUs now_us, RgbdFrame* frame) override {
    if (!open_) return core::FailedPreconditionError(Describe() + ": not open");
    openni::VideoStream* streams[] = {&stream_};
    int ready = -1;
    const openni::Status wait = openni::OpenNI::waitForAnyStream(streams, 1, &ready, kPollWaitMs);
    if (wait == openni::STATUS_TIME_OUT) return false;
    if (wait != openni::STATUS_OK) return core::UnavailableError(Describe() + ": " + OniError());
    if (stream_.readFrame(&ref_) != openni::STATUS_OK || !ref_.isValid())
      return core::UnavailableError(Describe() +
                                    ": a frame was ready but could not be read: " + OniError());
    const openni::PixelFormat format = ref_.getVideoMode().getPixelFormat();
    const int w_px = ref_.getWidth(), h_px = ref_.getHeight();
    const int stride_px = ref_.getStrideInBytes() / 2;
    const double m_per_unit = format == openni::PIXEL_FORMAT_DEPTH_100_UM ? 1e-4 : 1e-3;
    if ((format != openni::PIXEL_FORMAT_DEPTH_1_MM &&
         format != openni::PIXEL_FORMAT_DEPTH_100_UM) ||
        w_px <= 0 || h_px <= 0 || stride_px < w_px || ref_.getDataSize() < stride_px * 2 * h_px) {
      ++bad_frames_;
      return false;
    }
    const auto* data = static_cast<const std::uint16_t*>(ref_.getData());
    frame->time_us = now_us;
    frame->width = w_px;
    frame->height = h_px;
    frame->rgb.clear();
    const auto w = static_cast<std::size_t>(w_px), stride = static_cast<std::size_t>(stride_px);
    frame->depth_m.resize(w * static_cast<std::size_t>(h_px));
    for (std::size_t v = 0; v < static_cast<std::size_t>(h_px); ++v) {
      for (std::size_t u = 0; u < w; ++u) {
        frame->depth_m[v * w + u] = static_cast<float>(data[v * stride + u] * m_per_unit);
      }
    }
    return true;
  }

  void Close() override {
    if (!open_ && !stream_.isValid() && !device_.isValid()) return;
    ref_.release();
    if (stream_.isValid()) {
      stream_.stop();
      stream_.destroy();
    }
    if (device_.isValid()) device_.close();
    open_ = false;
  }

  std::string Describe() const override {
    return "openni2 " + (options_.uri.empty() ? std::string("any device") : options_.uri);
  }
  std::uint64_t bad_frames() const override { return bad_frames_; }

 private:
  // The supported depth mode nearest the requested size and rate, in millimetres.
  void ChooseMode() {
    const openni::SensorInfo& info = stream_.getSensorInfo();
    const openni::Array<openni::VideoMode>& modes = info.getSupportedVideoModes();
    int best = -1;
    double best_cost = 0.0;
    for (int i = 0; i < modes.getSize(); ++i) {
      const openni::VideoMode& m = modes[i];
      if (m.getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_1_MM) continue;
      const double cost = std::abs(m.getResolutionX() - options_.width) +
                          std::abs(m.getResolutionY() - options_.height) +
                          10.0 * std::abs(m.getFps() - options_.rate_hz);
      if (best < 0 || cost < best_cost) {
        best = i;
        best_cost = cost;
      }
    }
    if (best >= 0) stream_.setVideoMode(modes[best]);
  }

  OpenNi2DepthOptions options_;
  bool initialized_ = false;
  bool open_ = false;
  openni::Device device_;
  openni::VideoStream stream_;
  openni::VideoFrameRef ref_;
  std::uint64_t bad_frames_ = 0;
};

}  // namespace

core::Status OpenNi2DepthOptions::Validate() const {
  if (width < 16 || width > 4096 || height < 12 || height > 4096)
    return core::InvalidArgumentError("openni2: width x height must be in [16, 4096] x [12, 4096]");
  if (!(rate_hz > 0.0 && rate_hz <= 120.0))
    return core::InvalidArgumentError("openni2: rate_hz must be in (0, 120]");
  return core::Status::Ok();
}

std::unique_ptr<FrameSource> MakeOpenNi2DepthSource(const OpenNi2DepthOptions& options) {
  return std::make_unique<OpenNi2DepthSource>(options);
}

}  // namespace autopilot::drivers
