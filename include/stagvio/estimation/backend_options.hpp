#pragma once
/// \file estimation/backend_options.hpp
/// Option types of the sliding-window back-end's building blocks that its
/// public options embed: the robust loss and residual form of the visual
/// factors, and the visual-inertial initializer's SfM and alignment
/// settings. The algorithms themselves are internal (src/estimation/).

#include <cmath>
#include <optional>

#include "stagvio/core/status.hpp"
#include "stagvio/export.hpp"
#include "stagvio/pipeline/options_description.hpp"

namespace stagvio::estimation {

/// Residual form of the reprojection factor (reprojection_factor.hpp in src/).
enum class ReprojectionResidual { kUnitPlane, kUnitSphere };

/// Robust loss rho(s) of a squared residual norm s (Ceres' definitions:
/// Huber rho = s for s <= a^2, else 2 a sqrt(s) - a^2; Cauchy
/// rho = a^2 log(1 + s / a^2)). `scale` a is in residual units.
struct RobustLoss {
  enum class Type { kNone, kHuber, kCauchy };
  Type type = Type::kNone;
  double scale = 1.0;

  /// rho(s) and rho'(s).
  void evaluate(double s, double* rho, double* drho) const {
    const double a2 = scale * scale;
    switch (type) {
      case Type::kNone:
        *rho = s;
        *drho = 1.0;
        return;
      case Type::kHuber:
        if (s <= a2) {
          *rho = s;
          *drho = 1.0;
        } else {
          const double r = std::sqrt(s);
          *rho = 2.0 * scale * r - a2;
          *drho = scale / r;
        }
        return;
      case Type::kCauchy:
        *rho = a2 * std::log1p(s / a2);
        *drho = 1.0 / (1.0 + s / a2);
        return;
    }
  }
};

/// Visual SfM of the initializer (src/estimation/visual_sfm.hpp).
struct STAGVIO_EXPORT VisualSfmOptions {
  /// Virtual focal length converting the px thresholds to the unit plane. px, > 0.
  double focal_length_px = 460.0;
  /// Reference frame rule (VINS-Mono: 30 px, 20 correspondences). px, > 0; >= 8.
  double min_parallax_px = 30.0;
  int min_correspondences = 20;
  /// Five-point RANSAC inlier threshold, px at focal_length_px, > 0 (VINS-Mono: 0.3).
  double ransac_threshold_px = 0.3;
  /// Fewer essential-matrix inliers refuse (VINS-Mono: 12). >= 5.
  int min_inliers = 12;
  /// Mean parallax left after removing the estimated rotation, px, > 0:
  /// below it the motion is (nearly) a pure rotation and the SfM refuses.
  double min_translation_parallax_px = 5.0;
  /// Minimum points for PnP of a frame, >= 6 (VINS-Mono: 15 then 10).
  int min_pnp_points = 10;
  /// Triangulated points reprojecting worse than this in any posed view are
  /// left out. px at focal_length_px, > 0.
  double max_reprojection_px = 5.0;
  /// Points are triangulated only once the posed views' rays to them span
  /// this angle (short baselines give unreliable depths). rad, >= 0.
  double min_triangulation_angle_rad = 0.02;
  /// Bundle adjustment iterations (>= 1) and final RMS reprojection limit
  /// (px at focal_length_px, > 0).
  int ba_iterations = 20;
  double max_ba_rms_px = 3.0;

  /// Its keys live in `sliding_window.initialization` (flattened).
  template <class V>
  void visit(V& v) {
    v.internal("VisualSfmOptions.focal_length_px", focal_length_px, opt::positive("px"));
    v("min_parallax_px", min_parallax_px, "SfM reference frame: mean parallax", opt::positive("px"));
    v("min_correspondences", min_correspondences, "SfM reference frame: correspondences", opt::atLeast(8));
    v("ransac_threshold_px", ransac_threshold_px, "five-point RANSAC inlier threshold", opt::positive("px"));
    v("min_inliers", min_inliers, "fewer essential-matrix inliers refuse", opt::atLeast(5));
    v("min_translation_parallax_px", min_translation_parallax_px,
      "rotation-compensated parallax below which the SfM refuses (pure rotation)", opt::positive("px"));
    v("min_pnp_points", min_pnp_points, "minimum points for PnP of a frame", opt::atLeast(6));
    v("max_sfm_reprojection_px", max_reprojection_px, "SfM points reprojecting worse are left out",
      opt::positive("px"));
    v.internal("VisualSfmOptions.min_triangulation_angle_rad", min_triangulation_angle_rad, opt::nonNegative("rad"));
    v("ba_iterations", ba_iterations, "SfM bundle adjustment iterations", opt::atLeast(1));
    v("max_ba_rms_px", max_ba_rms_px, "SfM final RMS reprojection limit", opt::positive("px"));
  }
  Status validate() const;
};

/// Visual-inertial alignment of the initializer (src/estimation/visual_inertial_alignment.hpp).
struct STAGVIO_EXPORT VisualInertialAlignmentOptions {
  /// | |g_free| - g_norm | limit of the unconstrained (free-magnitude)
  /// gravity, m/s^2, > 0 (VINS-Mono refuses beyond 1.0 m/s^2).
  double max_gravity_error = 1.0;
  /// Smallest accepted metric scale (SfM unit baseline -> m), > 0.
  double min_scale = 1e-3;
  /// Accelerometer excitation: std of the frames' mean accelerations
  /// (beta / dt, each in its own body frame), m/s^2, >= 0; 0 disables (the
  /// default). Kept for compatibility: it is not a measure of observability
  /// (a car on a constant-speed turn has a body-fixed centripetal
  /// acceleration, std ~0.04 m/s^2, and a well-observed scale once the
  /// accelerometer bias is estimated); max_relative_scale_std is.
  double min_accel_excitation = 0.0;
  /// Prior std of the accelerometer bias estimated with the gravity
  /// refinement, m/s^2, > 0 (as ImuNoise/initial_accel_bias_sigma).
  double accel_bias_sigma = 0.2;
  /// Refuse while the scale's marginal std exceeds this fraction of the
  /// scale, > 0. The std comes from the whitened alignment (variance factor
  /// from its residuals) with the full accelerometer bias as a considered
  /// parameter (prior accel_bias_sigma): at constant velocity, or while the
  /// acceleration is indistinguishable from a gravity tilt or a horizontal
  /// bias over the buffer, the scale is not observable and an
  /// initialization would start with it wrong.
  double max_relative_scale_std = 0.1;
  /// Gravity refinement iterations, >= 1 (VINS-Mono: 4).
  int gravity_refinement_iterations = 4;

  /// Its keys live in `sliding_window.initialization` (flattened).
  template <class V>
  void visit(V& v) {
    v("max_gravity_error", max_gravity_error, "| |g_free| - g_norm | limit", opt::positive("m/s^2"));
    v("min_scale", min_scale, "smallest accepted metric scale", opt::positive());
    v("min_accel_excitation", min_accel_excitation, "accelerometer excitation gate (0 disables)",
      opt::nonNegative("m/s^2"));
    v("accel_bias_sigma", accel_bias_sigma, "prior std of the accelerometer bias", opt::positive("m/s^2"));
    v("max_relative_scale_std", max_relative_scale_std, "refuse while the scale's relative std exceeds this",
      opt::positive());
    v("gravity_refinement_iterations", gravity_refinement_iterations, "gravity refinement iterations",
      opt::atLeast(1));
  }
  Status validate() const;
};

/// The closed-form initializer (estimation/init/closed_form_initializer.hpp,
/// initializeClosedForm), tried when the SfM + alignment path refuses:
/// rotations from the gyro, positions from the pre-integrated
/// accelerometer, so a feature needs only >= 2 observations in the buffer,
/// not a track from the SfM reference frame (a car's features live 1-2 s).
/// Same gates: alignment.max_relative_scale_std (its std from the whole
/// maximum-likelihood problem), max_gravity_error, then `confirmations`.
struct STAGVIO_EXPORT ClosedFormInitializerOptions {
  /// An observation whose ray misses its point by more than this (px at
  /// sfm.focal_length_px) removes the feature, > 0. Looser than
  /// sfm.max_reprojection_px: the gyro bias is not yet estimated.
  double outlier_px = 8.0;
  /// The fewest features with a solved position, >= 6.
  int min_features = 20;
  /// Accepted only once this many consecutive closed-form attempts (each
  /// passing the std gate, on the growing buffer) agree in scale, >= 1 (1:
  /// no consistency gate). A scale that is not yet fixed by the data moves
  /// from one attempt to the next.
  int confirmations = 3;
  /// Largest relative change of the scale between consecutive attempts that
  /// still counts as agreement (the speeds at their common frames), > 0.
  double max_scale_change = 0.05;

  template <class V>
  void visit(V& v) {
    v("outlier_px", outlier_px, "a ray missing its point by more removes the feature", opt::positive("px"));
    v("min_features", min_features, "fewest solved features", opt::atLeast(6));
    v("confirmations", confirmations, "consecutive attempts that must agree in scale (1: no such gate)",
      opt::atLeast(1));
    v("max_scale_change", max_scale_change, "largest relative scale change between them", opt::positive());
  }
  Status validate() const;
};

struct STAGVIO_EXPORT VisualInertialInitializerOptions {
  VisualSfmOptions sfm;
  VisualInertialAlignmentOptions alignment;
  /// When the SfM + alignment path refuses, try the closed-form solve
  /// (ClosedFormInitializerOptions); off when absent. Off by default: on
  /// `stagvio sim` drives moving from t = 0 the scale is not observable
  /// within 3 s (std 0.25-0.45 at 2-3 s), so it initializes in few of them
  /// within 20 s (docs/initialization.md, "Measured"). YAML:
  /// `initialization: { closed_form: { KEY: VALUE } }` (`{}`: on with defaults).
  std::optional<ClosedFormInitializerOptions> closed_form;

  /// Stereo rigs: the SfM's scale is measured from the stereo depths of
  /// its points (the median ratio of stereo to SfM depth over every frame's
  /// stereo-matched points) instead of from the accelerations. Only points
  /// nearer than stereo_scale_max_depth_baselines stereo baselines count
  /// (> 0; at 80, 8.8 m on EuRoC's 0.11 m rig, a 0.5 px matching error is
  /// ~6 % of one depth); fewer than stereo_scale_min_points (>= 3) such
  /// point-frames refuse.
  double stereo_scale_max_depth_baselines = 80.0;
  int stereo_scale_min_points = 15;

  /// Its keys live in `sliding_window.initialization`.
  template <class V>
  void visit(V& v) {
    v.inlined(sfm);
    v.inlined(alignment);
    v("stereo_scale_max_depth_baselines", stereo_scale_max_depth_baselines,
      "stereo scale: points nearer than this many baselines count", opt::positive());
    v("stereo_scale_min_points", stereo_scale_min_points, "stereo scale: fewer such point-frames refuse",
      opt::atLeast(3));
    v.optional("closed_form", closed_form,
               "when the SfM path refuses, try the closed-form solve (gyro rotations, no SfM); on when given");
    v.removed("closed_form_outlier_px", "use 'closed_form: { outlier_px: ... }'");
    v.removed("closed_form_min_features", "use 'closed_form: { min_features: ... }'");
    v.removed("closed_form_confirmations", "use 'closed_form: { confirmations: ... }'");
    v.removed("closed_form_max_scale_change", "use 'closed_form: { max_scale_change: ... }'");
  }
  Status validate() const;
};

}  // namespace stagvio::estimation
