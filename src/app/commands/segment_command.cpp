// `autopilot eval segmentation` (road IoU, precision, recall, fps of ENet over an image folder
// with label PNGs) and `autopilot segment` (one image -> road overlay PNG).

#include <iostream>
#include <memory>
#include <string>

#include "autopilot/perception/segmentation_eval.hpp"
#include "commands.hpp"
#include "data_paths.hpp"

namespace autopilot::app {
namespace {

void AddSegmenterOptions(CLI::App* cmd, perception::RoadSegmenter::Options* s) {
  cmd->add_option("--model", s->model_path, "ENet weights (tools/train_enet)")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  cmd->add_option("--width", s->input_width_px, "Network input width, px, divisible by 8")
      ->capture_default_str();
  cmd->add_option("--height", s->input_height_px, "Network input height, px, divisible by 8")
      ->capture_default_str();
  cmd->add_option("--threads", s->intra_op_threads, "libtorch intra-op threads")
      ->capture_default_str();
  cmd->add_option("--threshold", s->road_probability_threshold, "Road probability threshold")
      ->capture_default_str();
  cmd->add_option("--min-texture", s->min_texture,
                  "A frame's ground flatter than this (grey levels per pixel) is unusable")
      ->capture_default_str();
  cmd->add_option("--max-clipped", s->max_clipped_fraction,
                  "A frame's ground more clipped than this share is unusable")
      ->capture_default_str();
}

}  // namespace

void AddSegmentCommands(const CommandContext& ctx) {
  auto eval_args = std::make_shared<perception::EvalSegmentationOptions>();
  eval_args->segmenter.model_path = DataPath("models/enet_road.pt");
  CLI::App* eval = ctx.eval->add_subcommand(
      "segmentation", "ENet road segmentation on images with label PNGs: road IoU and fps");
  eval->add_option("--images", eval_args->images_dir, "Folder of RGB images")
      ->required()
      ->check(CLI::ExistingDirectory);
  eval->add_option("--labels", eval_args->labels_dir, "Folder of label PNGs (same file names)")
      ->required()
      ->check(CLI::ExistingDirectory);
  eval->add_option("--road-class", eval_args->road_class, "Label value of road (CamVid: 3)")
      ->capture_default_str();
  eval->add_option("--void-class", eval_args->void_class, "Label value not scored; -1 none")
      ->capture_default_str();
  eval->add_option("--max-images", eval_args->max_images, "First N images; 0 = all")
      ->check(CLI::NonNegativeNumber);
  eval->add_option("--drives", eval_args->drives,
                   "Only these drives' frames (file-name prefix before '_', CamVid: 0001TP, "
                   "0006R0, 0016E5)")
      ->delimiter(',');
  eval->add_flag("--degraded", eval_args->degradations,
                 "Also segment every frame made unusable five ways (overexposed, dark, lens "
                 "covered, motion blur, sky) and report how many of each are flagged unusable");
  AddSegmenterOptions(eval, &eval_args->segmenter);
  OnRun(eval, ctx, [eval_args] {
    auto result = perception::EvalRoadSegmentation(*eval_args, std::cout);
    if (!result.ok()) {
      std::cerr << "eval segmentation: " << result.status().ToString() << "\n";
      return 2;
    }
    return 0;
  });

  struct SegmentArgs {
    perception::RoadSegmenter::Options segmenter;
    std::string in;
    std::string out;
  };
  auto seg_args = std::make_shared<SegmentArgs>();
  seg_args->segmenter.model_path = DataPath("models/enet_road.pt");
  CLI::App* segment =
      ctx.app->add_subcommand("segment", "Segment the road in one image; write an overlay PNG");
  segment->add_option("--in", seg_args->in, "Input image")->required()->check(CLI::ExistingFile);
  segment->add_option("--out", seg_args->out, "Overlay PNG to write")->required();
  AddSegmenterOptions(segment, &seg_args->segmenter);
  OnRun(segment, ctx, [seg_args] {
    const core::Status s =
        perception::WriteRoadOverlay(seg_args->segmenter, seg_args->in, seg_args->out, std::cout);
    if (!s.ok()) {
      std::cerr << "segment: " << s.ToString() << "\n";
      return 2;
    }
    return 0;
  });
}

}  // namespace autopilot::app
