#pragma once
// The RGB-D camera's frame sources and the camera that pairs them: the Orbbec Astra's colour
// through V4L2 (UVC, OpenCV's videoio), its depth through OpenNI2 (libOpenNI2), and a folder of
// recorded frames (colour images and 16-bit depth PNGs with a time index) that replays in their
// place on the bench. RgbdCamera pairs each new depth frame with the newest colour frame (when it
// is within max_pair_gap_s), scales both to the configured size and reopens a lost source on its
// own schedule.
//
// Units and frames: times in microseconds on the caller's clock (frames are stamped on arrival;
// a folder's by its index, offset to the clock at the first poll); depth in metres along the
// optical axis (0 = no return); colour RGB, 3 bytes a pixel; images row-major, row 0 at the top.
// Thread-safety: a source and a camera are used by one thread (the camera task); counters() may
// be called from that thread only.
// Edges: a missing device or folder fails Open() with the reason, and the camera retries every
// retry_s; a device that stops delivering (unplugged) is closed and retried the same way; a frame
// that cannot be decoded (a corrupt PNG, a wrong size) is counted and skipped; a depth frame with
// no colour frame within max_pair_gap_s goes out without colour. A folder's index is read whole
// at Open(): a malformed line fails it, naming the file and the line.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::drivers {

struct RgbdFrame {
  core::TimeUs time_us = 0;  // exposure (arrival) time
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;     // width * height, or empty: no depth in this frame
  std::vector<std::uint8_t> rgb;  // width * height * 3, or empty: no colour in this frame
};

// One stream (or, for a folder, both): opened, polled without waiting, closed.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual core::Status Open() = 0;
  // The next frame when one is ready: true and `*frame` filled; false when none is ready yet; an
  // error when the device is lost (the caller closes it and opens it again later).
  virtual core::StatusOr<bool> Poll(core::TimeUs now_us, RgbdFrame* frame) = 0;
  virtual void Close() = 0;
  // "v4l2 /dev/video0 640x480@30", "openni2 any", "folder tests/data/rgbd_campus".
  virtual std::string Describe() const = 0;
  // Frames read but refused (undecodable, a wrong size) since construction.
  virtual std::uint64_t bad_frames() const = 0;
  // A folder at its end: no frame will ever come again.
  virtual bool finished() const { return false; }
};

struct V4l2ColourOptions {
  std::string device = "/dev/video0";  // the UVC node (the Astra's colour camera)
  int width = 640;                     // requested capture size, px, [16, 4096]
  int height = 480;                    // [12, 4096]
  double rate_hz = 30.0;               // requested frame rate, (0, 120]
  core::Status Validate() const;
};
std::unique_ptr<FrameSource> MakeV4l2ColourSource(const V4l2ColourOptions& options);

struct OpenNi2DepthOptions {
  std::string uri;  // OpenNI2 device URI ("" = the first device found) or an .oni recording
  int width = 640;  // requested depth mode, px, [16, 4096]
  int height = 480;
  double rate_hz = 30.0;           // requested frame rate, (0, 120]
  bool register_to_colour = true;  // the device's depth-to-colour registration, where it has one
  core::Status Validate() const;
};
std::unique_ptr<FrameSource> MakeOpenNi2DepthSource(const OpenNi2DepthOptions& options);

// A recorded folder: `frames.csv` with lines `time_s,colour,depth` (a `#` line is a comment;
// either file may be empty, not both), paths relative to the folder; colour any image OpenCV
// reads, depth a 16-bit PNG in millimetres (OpenNI2's DEPTH_1_MM; 0 = no return). A frame is
// due when the clock has moved as far past the first poll as its time past the first frame's.
struct FolderOptions {
  std::string path;   // the folder
  bool loop = false;  // start again at the end (a bench demo); else finished() at the end
  core::Status Validate() const;
};
std::unique_ptr<FrameSource> MakeFolderSource(const FolderOptions& options);

struct RgbdCameraOptions {
  int width = 160;               // output size, px (the pipeline's), [16, 4096]
  int height = 120;              // [12, 4096]
  double max_pair_gap_s = 0.05;  // colour this far from the depth frame or nearer pairs, (0, 1]
  double retry_s = 1.0;          // a failed or lost source is opened again after this, (0, 60]
  core::Status Validate() const;
};

struct RgbdCameraCounters {
  std::uint64_t frames = 0;         // frames handed out
  std::uint64_t colour_frames = 0;  // colour frames read
  std::uint64_t depth_frames = 0;   // depth frames read
  std::uint64_t unpaired = 0;       // depth frames handed out without colour
  std::uint64_t bad_frames = 0;     // refused by the sources
  std::uint64_t reopens = 0;        // successful opens after a failure or a loss
};

class RgbdCamera {
 public:
  // `colour` may be null (a depth-only camera); `depth` may be the same source as colour's when
  // one source gives both (a folder): pass it as `depth` and leave `colour` null.
  RgbdCamera(std::unique_ptr<FrameSource> colour, std::unique_ptr<FrameSource> depth,
             const RgbdCameraOptions& options);
  RgbdCamera(const RgbdCamera&) = delete;
  RgbdCamera& operator=(const RgbdCamera&) = delete;
  ~RgbdCamera();

  // Opens both sources; the first failure's reason (the camera still retries later).
  core::Status Open(core::TimeUs now_us);
  // Polls the sources (reopening what is due); true with `*frame` at the output size when a new
  // depth frame came.
  bool Step(core::TimeUs now_us, RgbdFrame* frame);

  // "open", "reopening" (a source lost or never opened), "finished" (a folder's end).
  std::string State() const;
  std::string Describe() const;
  std::string last_error() const { return last_error_; }
  RgbdCameraCounters counters() const;

 private:
  struct Stream {
    std::unique_ptr<FrameSource> source;
    bool open = false;
    bool ever_open = false;
    core::TimeUs next_attempt_us = 0;
  };
  bool Ensure(Stream* s, core::TimeUs now_us);
  // Polls `s` until it has no frame ready (at most a few); the newest into `*newest`. Returns
  // how many frames came.
  std::uint64_t Drain(Stream* s, core::TimeUs now_us, RgbdFrame* newest);
  void Lose(Stream* s, core::TimeUs now_us, const core::Status& why);

  RgbdCameraOptions options_;
  Stream colour_;
  Stream depth_;
  RgbdFrame last_colour_;  // the newest colour frame, at its own size
  bool have_colour_ = false;
  RgbdCameraCounters counters_;
  std::string last_error_;
};

// Scales a frame to width x height: depth by nearest neighbour (no mixed edges), colour by area.
// A frame already that size is returned as is; an empty plane stays empty.
RgbdFrame ScaleFrame(RgbdFrame frame, int width, int height);

}  // namespace autopilot::drivers
