#pragma once
// Road segmentation on image folders, for `autopilot eval segmentation` and `autopilot segment`:
// reads the frames (and label PNGs), runs RoadSegmenter, and prints figures.
//
// Labels: 8-bit single-channel PNGs of class indices with the image's file name (CamVid:
// 3 = Road, 11 = void). Scores are counted at the label's resolution; void pixels are skipped.
// fps is frames per second of RoadSegmenter::Segment alone (resize, network, mask), measured with
// the steady clock; file reading is not counted.
//
// Thread safety: runs on the calling thread; libtorch uses Options::segmenter.intra_op_threads.
//
// Edges: a missing folder or model, or no image with a label, is an error (exit code 2 and a
// message). An unreadable image, a missing or mismatched label is counted, reported and skipped.

#include <ostream>
#include <string>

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
  int max_images = 0;   // first N images (sorted by name), 0 = all
  RoadSegmenter::Options segmenter;
};

struct EvalSegmentationResult {
  RoadScore score;
  int frames = 0;
  int skipped = 0;
  double fps = 0.0;
};

// Runs the evaluation; writes per-run figures to `out`, the last line `road_iou=<v> fps=<v>`.
core::StatusOr<EvalSegmentationResult> EvalRoadSegmentation(const EvalSegmentationOptions& options,
                                                            std::ostream& out);

// Segments one image file and writes an overlay PNG (road tinted green, 50 %).
core::Status WriteRoadOverlay(const RoadSegmenter::Options& segmenter, const std::string& in_path,
                              const std::string& out_path, std::ostream& out);

}  // namespace autopilot::perception
