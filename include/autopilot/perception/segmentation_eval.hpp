#pragma once
// Road segmentation on image folders, for `autopilot eval segmentation` and `autopilot segment`:
// reads the frames (and label PNGs), runs RoadSegmenter, and prints figures.
//
// Labels: 8-bit single-channel PNGs of class indices with the image's file name (CamVid:
// 3 = Road, 11 = void). Scores are counted at the label's resolution; void pixels are skipped.
// fps is frames per second of RoadSegmenter::Segment alone (resize, network, mask), measured with
// the steady clock; file reading is not counted.
//
// Drives: a frame's drive is its file name up to the first '_' (CamVid's 0001TP_006690.png is
// drive 0001TP). Every drive is scored on its own as well (a network scored on frames of a drive
// it trained on measures memory of that drive, not what it does on a new street), and
// `drives` keeps only the frames of the drives named.
//
// Thread safety: runs on the calling thread; libtorch uses Options::segmenter.intra_op_threads.
//
// Edges: a missing folder or model, or no image with a label, is an error (exit code 2 and a
// message). An unreadable image, a missing or mismatched label is counted, reported and skipped.

#include <map>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include "autopilot/perception/road_segmenter.hpp"

namespace autopilot::perception {

struct RoadScore {
  long long true_positive = 0;
  long long false_positive = 0;
  long long false_negative = 0;
  double Iou() const;        // tp / (tp + fp + fn), 0 when the union is empty
  double Precision() const;  // tp / (tp + fp), 0 when nothing is predicted road
  double Recall() const;     // tp / (tp + fn), 0 when there is no road
};

struct EvalSegmentationOptions {
  std::string images_dir;
  std::string labels_dir;
  int road_class = 3;   // label value of road
  int void_class = 11;  // label value not scored; -1: none
  int max_images = 0;   // first N images (sorted by name, after `drives`), 0 = all
  std::vector<std::string> drives;  // only these drives' frames; empty = all
  // Also segment each frame made unusable on purpose, five ways, and report for the clean and
  // the degraded frames the share RoadSegmentation::usable flags, with the quantiles of its
  // measures (certainty, clipped fraction, texture). The ways: overexposed (the exposure that
  // takes the ground's median grey to white), dark (the frame's 99th-percentile grey to 10),
  // lens covered (the frame shrunk 32x, blurred and darkened to a warm tone: a fingertip),
  // motion blur (a horizontal streak an eighth of the width long), the sky (a blue gradient
  // with soft clouds, nothing of the frame).
  bool degradations = false;
  RoadSegmenter::Options segmenter;
};

// The usability measures of one kind of frame, and how many were flagged unusable.
struct CertaintyStats {
  std::vector<float> values;  // certainty
  std::vector<float> clipped;  // clipped_fraction
  std::vector<float> texture;
  int flagged = 0;
};

struct DriveScore {
  RoadScore score;
  int frames = 0;
};

struct EvalSegmentationResult {
  RoadScore score;
  std::map<std::string, DriveScore> drives;  // by drive name
  CertaintyStats clean;                         // the frames as they are
  // By way: "overexposed", "dark", "lens_covered", "motion_blur", "sky" (with degradations).
  std::map<std::string, CertaintyStats> degraded;
  int frames = 0;
  int skipped = 0;
  double fps = 0.0;
};

// The drive a frame belongs to: its file name up to the first '_', or its stem without one.
std::string DriveOf(std::string_view file_name);

// Runs the evaluation; writes per-run and per-drive figures to `out`, the last line
// `road_iou=<v> fps=<v>` (all frames).
core::StatusOr<EvalSegmentationResult> EvalRoadSegmentation(const EvalSegmentationOptions& options,
                                                            std::ostream& out);

// Segments one image file and writes an overlay PNG (road tinted green, 50 %).
core::Status WriteRoadOverlay(const RoadSegmenter::Options& segmenter, const std::string& in_path,
                              const std::string& out_path, std::ostream& out);

}  // namespace autopilot::perception
