// The built-in stage types: one registration per type (its name, the reader
// of its YAML map stagvio.<stage>.<type>, its validation and its factory).
// A new type is one more registration here, in its stage's section; its
// options go in Config::stage_options via makeStageRegistration unless the
// CLI or tests need a typed Config field (then `typed` below). Keys are
// documented in docs/configuration.md.

#include "pipeline/builtin_stages.hpp"

#include "stagvio/detection/darknet_yolo_detector.hpp"
#include "stagvio/detection/null_detector.hpp"
#include "stagvio/detection/onnx_yolo_detector.hpp"
#include "stagvio/detection/replay_detector.hpp"
#include "stagvio/estimation/sliding_window_estimator.hpp"
#include "stagvio/estimation/strapdown_estimator.hpp"
#include "stagvio/frontend/anms_redistributor.hpp"
#include "stagvio/frontend/klt_feature_tracker.hpp"
#include "stagvio/frontend/vins_redistributor.hpp"
#include "stagvio/refinement/identity_mask_refiner.hpp"
#include "stagvio/refinement/morphological_mask_refiner.hpp"
#include "stagvio/segmentation/box_segmenter.hpp"
#include "stagvio/segmentation/grabcut_segmenter.hpp"
#include "stagvio/segmentation/oracle_segmenter.hpp"
#include "stagvio/segmentation/sam_like_segmenter.hpp"
#include "stagvio/segmentation/sam_onnx_segmenter.hpp"
#include "stagvio/tracking/adaptive_kalman_prompt_tracker.hpp"
#include "stagvio/tracking/passthrough_prompt_tracker.hpp"

namespace stagvio::detail {

namespace {

// A built-in type whose options are a typed Config field.
template <typename Interface, typename Options>
StageRegistration<Interface> typed(const char* type, Options Config::*field, const char* options_name,
                                   std::function<void(OptionsReader&, Options*)> read,
                                   std::function<std::unique_ptr<Interface>(const StageContext&)> make) {
  StageRegistration<Interface> r;
  r.type = type;
  r.options_name = options_name;
  r.read = [field, read](OptionsReader& o, Config* c) { read(o, &(c->*field)); };
  r.validate = [field](const Config& c) { return (c.*field).validate(); };
  r.make = std::move(make);
  return r;
}

// Model files are checked by the stage's constructor (IoError); report them against the config key.
template <typename Make>
auto withKey(const StageContext& x, const std::string& key, Make make) {
  try {
    return make();
  } catch (const IoError& e) {
    x.fail(key, e.what());
  }
}

void readYoloPostprocess(OptionsReader& r, detection::YoloPostprocessOptions* p) {
  r.readFloat("confidence_threshold", &p->confidence_threshold);
  r.readFloat("nms_iou_threshold", &p->nms_iou_threshold);
  r.readInt("max_detections", &p->max_detections);
  r.readIntList("dynamic_classes", &p->dynamic_classes);
}

// ---- detector -------------------------------------------------------------
void registerDetectors(StageRegistry& r) {
  using detection::IDetector;
  r.add<IDetector>({"none", nullptr, nullptr,
                    [](const StageContext&) -> std::unique_ptr<IDetector> {
                      return std::make_unique<detection::NullDetector>();
                    },
                    ""});
  r.add<IDetector>({"replay",
                    [](OptionsReader& o, Config* c) { o.readPath("file", &c->replay_detections_file); },
                    nullptr,
                    [](const StageContext& x) -> std::unique_ptr<IDetector> {
                      const std::string key = "stagvio.detector.replay.file";
                      if (x.config.replay_detections_file.empty()) x.fail(key, "required by the replay detector");
                      return withKey(x, key, [&]() -> std::unique_ptr<IDetector> {
                        return std::make_unique<detection::ReplayDetector>(x.config.replay_detections_file);
                      });
                    },
                    ""});
  r.add(typed<IDetector, detection::OnnxYoloDetectorOptions>(
      "onnx_yolo", &Config::onnx_yolo_detector, "OnnxYoloDetectorOptions",
      [](OptionsReader& o, detection::OnnxYoloDetectorOptions* y) {
        o.readPath("model", &y->model_path);
        o.readInt("input_width", &y->input_width);
        o.readInt("input_height", &y->input_height);
        o.readEnum("layout", detection::parseYoloLayout, "auto, yolov8, yolov5, end2end, yolox, rtdetr, darknet",
                   &y->layout);
        o.readEnum("resize", detection::parseResizeMode, "letterbox, letterbox_top_left, stretch", &y->resize);
        o.readBool("rgb", &y->rgb);
        o.readDouble("input_scale", &y->input_scale);
        o.readDouble("pad_value", &y->pad_value);
        o.readString("output_name", &y->output_name);
        o.readInt("num_threads", &y->num_threads);
        readYoloPostprocess(o, &y->postprocess);
      },
      [](const StageContext& x) {
        return withKey(x, "stagvio.detector.onnx_yolo.model", [&]() -> std::unique_ptr<IDetector> {
          return std::make_unique<detection::OnnxYoloDetector>(x.config.onnx_yolo_detector);
        });
      }));
  r.add(typed<IDetector, detection::DarknetYoloDetectorOptions>(
      "darknet_yolo", &Config::darknet_yolo_detector, "DarknetYoloDetectorOptions",
      [](OptionsReader& o, detection::DarknetYoloDetectorOptions* d) {
        o.readPath("cfg", &d->cfg_path);
        o.readPath("weights", &d->weights_path);
        o.readInt("input_width", &d->input_width);
        o.readInt("input_height", &d->input_height);
        o.readEnum("resize", detection::parseResizeMode, "letterbox, letterbox_top_left, stretch", &d->resize);
        o.readBool("rgb", &d->rgb);
        o.readDouble("input_scale", &d->input_scale);
        o.readDouble("pad_value", &d->pad_value);
        o.readInt("num_threads", &d->num_threads);
        readYoloPostprocess(o, &d->postprocess);
      },
      [](const StageContext& x) {
        return withKey(x, "stagvio.detector.darknet_yolo.cfg/weights", [&]() -> std::unique_ptr<IDetector> {
          return std::make_unique<detection::DarknetYoloDetector>(x.config.darknet_yolo_detector);
        });
      }));
}

// ---- prompt_tracker -------------------------------------------------------
void registerPromptTrackers(StageRegistry& r) {
  using tracking::IPromptTracker;
  r.add(typed<IPromptTracker, tracking::PassthroughPromptTrackerOptions>(
      "passthrough", &Config::passthrough_prompt_tracker, "PassthroughPromptTrackerOptions",
      [](OptionsReader& o, tracking::PassthroughPromptTrackerOptions* p) { o.readFloat("min_score", &p->min_score); },
      [](const StageContext& x) -> std::unique_ptr<IPromptTracker> {
        return std::make_unique<tracking::PassthroughPromptTracker>(x.config.passthrough_prompt_tracker);
      }));
  r.add(typed<IPromptTracker, tracking::AdaptiveKalmanPromptTrackerOptions>(
      "adaptive_kalman", &Config::adaptive_kalman_prompt_tracker, "AdaptiveKalmanPromptTrackerOptions",
      [](OptionsReader& a, tracking::AdaptiveKalmanPromptTrackerOptions* k) {
        a.readDouble("min_iou", &k->min_iou);
        a.readFloat("high_score", &k->high_score);
        a.readFloat("min_score", &k->min_score);
        a.readBool("low_score_round", &k->low_score_round);
        a.readDouble("low_score_min_iou", &k->low_score_min_iou);
        a.readBool("class_aware", &k->class_aware);
        a.readInt("min_hits", &k->min_hits);
        a.readInt("max_age", &k->max_age);
        a.readInt("max_age_tentative", &k->max_age_tentative);
        a.readDouble("accel_std_position", &k->accel_std_position);
        a.readDouble("accel_std_size", &k->accel_std_size);
        a.readDouble("init_velocity_std", &k->init_velocity_std);
        a.readBool("hold_size_when_coasting", &k->hold_size_when_coasting);
        a.readDouble("adaptive_process_noise_gain", &k->adaptive_process_noise_gain);
        a.readBool("adaptive_noise", &k->adaptive_noise);
        a.readInt("window", &k->window);
        a.readDouble("lambda", &k->lambda);
        a.readDouble("beta", &k->beta);
        a.readDouble("r_min", &k->r_min);
        a.readDouble("r_max", &k->r_max);
        a.readDouble("fixed_r", &k->fixed_r);
        a.readDouble("min_box_size_px", &k->min_box_size_px);
        a.readBool("camera_motion_compensation", &k->camera_motion_compensation);
      },
      [](const StageContext& x) -> std::unique_ptr<IPromptTracker> {
        return std::make_unique<tracking::AdaptiveKalmanPromptTracker>(x.config.adaptive_kalman_prompt_tracker);
      }));
}

// ---- segmenter ------------------------------------------------------------
void registerSegmenters(StageRegistry& r) {
  using segmentation::ISegmenter;
  r.add(typed<ISegmenter, segmentation::BoxSegmenterOptions>(
      "box", &Config::box_segmenter, "BoxSegmenterOptions",
      [](OptionsReader& o, segmentation::BoxSegmenterOptions* b) { o.readDouble("margin_px", &b->margin_px); },
      [](const StageContext& x) -> std::unique_ptr<ISegmenter> {
        return std::make_unique<segmentation::BoxSegmenter>(x.config.box_segmenter);
      }));
  r.add(typed<ISegmenter, segmentation::GrabCutSegmenterOptions>(
      "grabcut", &Config::grabcut_segmenter, "GrabCutSegmenterOptions",
      [](OptionsReader& g, segmentation::GrabCutSegmenterOptions* o) {
        g.readInt("iterations", &o->iterations);
        g.readInt("context_px", &o->context_px);
        g.readInt("min_box_px", &o->min_box_px);
      },
      [](const StageContext& x) -> std::unique_ptr<ISegmenter> {
        return std::make_unique<segmentation::GrabCutSegmenter>(x.config.grabcut_segmenter);
      }));
  StageRegistration<ISegmenter> oracle = typed<ISegmenter, segmentation::OracleSegmenterOptions>(
      "oracle", &Config::oracle_segmenter, "OracleSegmenterOptions",
      [](OptionsReader& o, segmentation::OracleSegmenterOptions* s) {
        o.readInt("margin_px", &s->margin_px);
        o.readDouble("min_fill", &s->min_fill);
      },
      [](const StageContext& x) -> std::unique_ptr<ISegmenter> {
        // A dataset's own instance images win over the config's folder.
        if (x.instances) return std::make_unique<segmentation::OracleSegmenter>(x.config.oracle_segmenter, x.instances);
        const std::string key = "stagvio.segmenter.oracle.instances_dir";
        if (x.config.oracle_instances_dir.empty()) x.fail(key, "required by the oracle segmenter");
        return withKey(x, key, [&]() -> std::unique_ptr<ISegmenter> {
          return std::make_unique<segmentation::OracleSegmenter>(
              x.config.oracle_segmenter,
              std::make_shared<segmentation::InstanceImageDirectory>(x.config.oracle_instances_dir));
        });
      });
  oracle.read = [read = oracle.read](OptionsReader& o, Config* c) {
    o.readPath("instances_dir", &c->oracle_instances_dir);
    read(o, c);
  };
  r.add(std::move(oracle));
  r.add(typed<ISegmenter, segmentation::SamLikeSegmenterOptions>(
      "sam_like", &Config::sam_like_segmenter, "SamLikeSegmenterOptions",
      [](OptionsReader& sl, segmentation::SamLikeSegmenterOptions* sk) {
        sl.readDouble("miss_rate", &sk->miss_rate);
        sl.readDouble("boundary_px", &sk->boundary_px);
        sl.readDouble("boundary_rel", &sk->boundary_rel);
        sl.readDouble("boundary_cell_px", &sk->boundary_cell_px);
        sl.readDouble("hole_rate", &sk->hole_rate);
        sl.readDouble("leak_rate", &sk->leak_rate);
        sl.readDouble("blob_rel", &sk->blob_rel);
        int seed = static_cast<int>(sk->seed);
        sl.readInt("seed", &seed);
        sk->seed = static_cast<std::uint64_t>(seed);
      },
      [](const StageContext& x) -> std::unique_ptr<ISegmenter> {
        // The oracle's true masks (the dataset's instance images, or
        // stagvio.segmenter.oracle.instances_dir), degraded like a box-prompted SAM's.
        segmentation::SamLikeSegmenterOptions o = x.config.sam_like_segmenter;
        o.oracle = x.config.oracle_segmenter;
        if (x.instances) return std::make_unique<segmentation::SamLikeSegmenter>(o, x.instances);
        const std::string key = "stagvio.segmenter.oracle.instances_dir";
        if (x.config.oracle_instances_dir.empty()) x.fail(key, "required by the sam_like segmenter");
        return withKey(x, key, [&]() -> std::unique_ptr<ISegmenter> {
          return std::make_unique<segmentation::SamLikeSegmenter>(
              o, std::make_shared<segmentation::InstanceImageDirectory>(x.config.oracle_instances_dir));
        });
      }));
  r.add(typed<ISegmenter, segmentation::SamOnnxSegmenterOptions>(
      "sam_onnx", &Config::sam_onnx_segmenter, "SamOnnxSegmenterOptions",
      [](OptionsReader& sm, segmentation::SamOnnxSegmenterOptions* so) {
        sm.readPath("encoder", &so->encoder_path);
        sm.readPath("decoder", &so->decoder_path);
        sm.readInt("input_size", &so->input_size);
        sm.readDouble3("pixel_mean", &so->pixel_mean);
        sm.readDouble3("pixel_std", &so->pixel_std);
        sm.readBool("rgb", &so->rgb);
        sm.readFloat("mask_threshold", &so->mask_threshold);
        sm.readBool("padding_point", &so->padding_point);
        sm.readInt("mask_input_size", &so->mask_input_size);
        for (const auto& [key, field] : {std::pair<const char*, std::string*>{"encoder_input", &so->encoder_input},
                                         {"encoder_output", &so->encoder_output},
                                         {"image_embeddings", &so->image_embeddings},
                                         {"point_coords", &so->point_coords},
                                         {"point_labels", &so->point_labels},
                                         {"mask_input", &so->mask_input},
                                         {"has_mask_input", &so->has_mask_input},
                                         {"orig_im_size", &so->orig_im_size},
                                         {"masks", &so->masks},
                                         {"iou_predictions", &so->iou_predictions}}) {
          sm.readString(key, field);
        }
      },
      [](const StageContext& x) {
        return withKey(x, "stagvio.segmenter.sam_onnx.encoder/decoder", [&]() -> std::unique_ptr<ISegmenter> {
          return std::make_unique<segmentation::SamOnnxSegmenter>(x.config.sam_onnx_segmenter);
        });
      }));
}

// ---- mask_refiner ---------------------------------------------------------
void registerMaskRefiners(StageRegistry& r) {
  using refinement::IMaskRefiner;
  r.add<IMaskRefiner>({"identity", nullptr, nullptr,
                       [](const StageContext&) -> std::unique_ptr<IMaskRefiner> {
                         return std::make_unique<refinement::IdentityMaskRefiner>();
                       },
                       ""});
  r.add(typed<IMaskRefiner, refinement::MorphologicalMaskRefinerOptions>(
      "morphological", &Config::morphological_mask_refiner, "MorphologicalMaskRefinerOptions",
      [](OptionsReader& o, refinement::MorphologicalMaskRefinerOptions* mr) {
        o.readInt("dilate_size", &mr->dilate_size);
        o.readInt("erode_size", &mr->erode_size);
        o.readBool("scale_with_resolution", &mr->scale_with_resolution);
        o.readInt("reference_width", &mr->reference_width);
        o.readBool("box_relative_dilation", &mr->box_relative_dilation);
        o.readDouble("box_dilation_fraction", &mr->box_dilation_fraction);
        o.readInt("min_dilate_size", &mr->min_dilate_size);
        o.readInt("max_dilate_size", &mr->max_dilate_size);
        o.readInt("coasting_extra_px", &mr->coasting_extra_px);
      },
      [](const StageContext& x) -> std::unique_ptr<IMaskRefiner> {
        return std::make_unique<refinement::MorphologicalMaskRefiner>(x.config.morphological_mask_refiner);
      }));
}

// ---- feature_tracker ------------------------------------------------------
void registerFeatureTrackers(StageRegistry& r) {
  using frontend::IFeatureTracker;
  r.add(typed<IFeatureTracker, frontend::KltFeatureTrackerOptions>(
      "klt", &Config::klt_feature_tracker, "KltFeatureTrackerOptions",
      [](OptionsReader& o, frontend::KltFeatureTrackerOptions* k) {
        o.readInt("window_size", &k->window_size);
        o.readInt("max_pyramid_level", &k->max_pyramid_level);
        o.readInt("max_iterations", &k->max_iterations);
        o.readDouble("epsilon", &k->epsilon);
        o.readBool("forward_backward_check", &k->forward_backward_check);
        o.readDouble("forward_backward_threshold_px", &k->forward_backward_threshold_px);
        o.readDouble("border_px", &k->border_px);
        o.readBool("clahe", &k->clahe);
        o.readDouble("clahe_clip_limit", &k->clahe_clip_limit);
        o.readInt("clahe_tile_grid", &k->clahe_tile_grid);
        o.readBool("ransac", &k->ransac);
        o.readDouble("ransac_threshold_px", &k->ransac_threshold_px);
        o.readDouble("ransac_focal_px", &k->ransac_focal_px);
        o.readDouble("ransac_confidence", &k->ransac_confidence);
        o.readInt("ransac_min_features", &k->ransac_min_features);
        o.readBool("use_rotation_prediction", &k->use_rotation_prediction);
        o.readInt("prediction_pyramid_level", &k->prediction_pyramid_level);
        o.readBool("template_refinement", &k->template_refinement);
        o.readInt("template_half_px", &k->template_half_px);
        o.readBool("template_homography", &k->template_homography);
        o.readInt("template_max_iterations", &k->template_max_iterations);
        o.readDouble("template_epsilon_px", &k->template_epsilon_px);
        o.readDouble("template_min_zncc", &k->template_min_zncc);
        o.readDouble("template_max_shift_px", &k->template_max_shift_px);
        o.readDouble("template_min_scale", &k->template_min_scale);
        o.readDouble("template_max_scale", &k->template_max_scale);
        o.readBool("appearance_check", &k->appearance_check);
        o.readDouble("appearance_min_zncc", &k->appearance_min_zncc);
        o.readInt("appearance_half_px", &k->appearance_half_px);
        o.readInt("appearance_failures", &k->appearance_failures);
        o.readBool("noise_adaptive", &k->noise_adaptive);
        o.readDouble("noise_reference_dn", &k->noise_reference_dn);
        o.readDouble("noise_max_scale", &k->noise_max_scale);
        o.readDouble("noise_smoothing_px", &k->noise_smoothing_px);
      },
      [](const StageContext& x) -> std::unique_ptr<IFeatureTracker> {
        return std::make_unique<frontend::KltFeatureTracker>(
            x.config.klt_feature_tracker, std::shared_ptr<const CameraModel>(makeCamera(x.config.camera)));
      }));
}

// ---- redistributor --------------------------------------------------------
void registerRedistributors(StageRegistry& r) {
  using frontend::IFeatureRedistributor;
  r.add(typed<IFeatureRedistributor, frontend::VinsRedistributorOptions>(
      "vins", &Config::vins_redistributor, "VinsRedistributorOptions",
      [](OptionsReader& o, frontend::VinsRedistributorOptions* v) {
        o.readInt("max_features", &v->max_features);
        o.readDouble("min_distance_px", &v->min_distance_px);
        o.readDouble("quality_level", &v->quality_level);
      },
      [](const StageContext& x) -> std::unique_ptr<IFeatureRedistributor> {
        return std::make_unique<frontend::VinsRedistributor>(x.config.vins_redistributor);
      }));
  r.add(typed<IFeatureRedistributor, frontend::AnmsRedistributorOptions>(
      "anms", &Config::anms_redistributor, "AnmsRedistributorOptions",
      [](OptionsReader& a, frontend::AnmsRedistributorOptions* an) {
        a.readInt("max_features", &an->max_features);
        a.readDouble("min_distance_px", &an->min_distance_px);
        a.readInt("fast_threshold", &an->fast_threshold);
        a.readInt("min_fast_threshold", &an->min_fast_threshold);
        a.readBool("harris_score", &an->harris_score);
        a.readInt("max_candidates", &an->max_candidates);
        a.readInt("subpixel_refine_half_px", &an->subpixel_refine_half_px);
        a.readBool("existing_suppress", &an->existing_suppress);
      },
      [](const StageContext& x) -> std::unique_ptr<IFeatureRedistributor> {
        return std::make_unique<frontend::AnmsRedistributor>(x.config.anms_redistributor);
      }));
}

// ---- estimator ------------------------------------------------------------
void registerEstimators(StageRegistry& r) {
  using estimation::IEstimator;
  r.add(typed<IEstimator, estimation::StrapdownEstimatorOptions>(
      "strapdown", &Config::strapdown_estimator, "StrapdownEstimatorOptions",
      [](OptionsReader& o, estimation::StrapdownEstimatorOptions* s) {
        o.readInt("alignment_samples", &s->alignment_samples);
        o.readDouble("max_alignment_accel_std", &s->max_alignment_accel_std);
      },
      [](const StageContext& x) -> std::unique_ptr<IEstimator> {
        return std::make_unique<estimation::StrapdownEstimator>(x.config.strapdown_estimator);
      }));
  r.add(typed<IEstimator, estimation::SlidingWindowEstimatorOptions>(
      "sliding_window", &Config::sliding_window_estimator, "SlidingWindowEstimatorOptions",
      [](OptionsReader& o, estimation::SlidingWindowEstimatorOptions* w) { readSlidingWindowOptions(o, w); },
      [](const StageContext& x) -> std::unique_ptr<IEstimator> {
        return std::make_unique<estimation::SlidingWindowEstimator>(x.config.sliding_window_estimator, x.config.imu,
                                                                    x.config.T_body_cam);
      }));
}

}  // namespace

void registerBuiltinStages(StageRegistry& r) {
  registerDetectors(r);
  registerPromptTrackers(r);
  registerSegmenters(r);
  registerMaskRefiners(r);
  registerFeatureTrackers(r);
  registerRedistributors(r);
  registerEstimators(r);
}

}  // namespace stagvio::detail
