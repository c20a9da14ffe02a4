#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include "stagvio/core/camera.hpp"
#include "support/euroc_camera.hpp"

namespace stagvio {
namespace {

using test::eurocCam0;

CameraOptions fisheyeCam() {
  CameraOptions o;
  o.model_type = "KANNALA_BRANDT";
  o.image_width = 640;
  o.image_height = 480;
  o.fx = 190.97;
  o.fy = 190.97;
  o.cx = 254.93;
  o.cy = 256.90;
  o.distortion = {0.0034823894, 0.00071520, -0.0020532361, 0.00020293};
  return o;
}

TEST(CameraOptions, ValidationNamesTheField) {
  CameraOptions o = eurocCam0();
  EXPECT_TRUE(o.validate().ok());
  o.fx = -1.0;
  EXPECT_NE(o.validate().message().find("CameraOptions.fx"), std::string::npos);
  o = eurocCam0();
  o.model_type = "MEI";
  EXPECT_NE(o.validate().message().find("CameraOptions.model_type"), std::string::npos);
  o = eurocCam0();
  o.distortion[2] = std::nan("");
  EXPECT_NE(o.validate().message().find("CameraOptions.distortion[2]"), std::string::npos);
  o = eurocCam0();
  o.image_width = 0;
  EXPECT_THROW(PinholeRadTanCamera{o}, InvalidArgumentError);
}

TEST(CameraOptions, ImplausibleCalibrationsAreRefusedRealOnesKept) {
  auto message = [](const CameraOptions& o) { return o.validate().message(); };
  EXPECT_TRUE(eurocCam0().validate().ok());
  CameraOptions o = eurocCam0();
  o.cx = 1e9;  // principal point far outside the image
  EXPECT_NE(message(o).find("CameraOptions.cx: must be inside the image"), std::string::npos) << message(o);
  o = eurocCam0();
  o.fx = 1.0;  // a 179.6 deg field of view across 752 px
  EXPECT_NE(message(o).find("CameraOptions.fx: must be in [0.01, 100] x image_width"), std::string::npos);
  o = eurocCam0();
  o.distortion[0] = 1e6;  // k1 typed a million times too large
  EXPECT_NE(message(o).find("CameraOptions.distortion[0]: must move the image corners by less than 5x"),
            std::string::npos)
      << message(o);
  o = eurocCam0();
  o.distortion[0] = -2.0;  // barrel distortion folding back before the corners
  o.distortion[1] = 0.0;
  EXPECT_NE(message(o).find("must not fold the image"), std::string::npos) << message(o);
  // Strong but real lenses stay valid: EuRoC's barrel at -0.5, a fisheye
  // (TUM-VI-like equidistant) and one of 8 % pincushion.
  o = eurocCam0();
  o.distortion[0] = -0.5;
  o.distortion[1] = 0.15;
  EXPECT_TRUE(o.validate().ok()) << message(o);
  EXPECT_TRUE(fisheyeCam().validate().ok()) << message(fisheyeCam());
  o = eurocCam0();
  o.distortion = {0.08, 0.0, 0.0, 0.0};
  EXPECT_TRUE(o.validate().ok()) << message(o);
}

TEST(PinholeRadTanCamera, ProjectUnprojectRoundTripOverTheImage) {
  const PinholeRadTanCamera cam(eurocCam0());
  for (int v = 0; v < 480; v += 24) {
    for (int u = 0; u < 752; u += 24) {
      const Eigen::Vector2d px(u, v);
      Eigen::Vector3d b;
      ASSERT_TRUE(cam.unproject(px, &b)) << px.transpose();
      EXPECT_NEAR(b.norm(), 1.0, 1e-12);
      Eigen::Vector2d back;
      ASSERT_TRUE(cam.project(3.0 * b, &back));
      EXPECT_LT((back - px).norm(), 1e-6) << px.transpose();
    }
  }
}

TEST(PinholeRadTanCamera, AgreesWithOpenCv) {
  const CameraOptions o = eurocCam0();
  const PinholeRadTanCamera cam(o);
  const cv::Matx33d K(o.fx, 0, o.cx, 0, o.fy, o.cy, 0, 0, 1);
  const std::vector<double> dist(o.distortion.begin(), o.distortion.end());
  std::vector<cv::Point3d> pts = {{0.1, -0.2, 1.0}, {-0.6, 0.4, 1.5}, {0.8, 0.5, 2.0}, {0, 0, 1}};
  std::vector<cv::Point2d> cv_px;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, cv_px);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Eigen::Vector2d px;
    ASSERT_TRUE(cam.project({pts[i].x, pts[i].y, pts[i].z}, &px));
    EXPECT_NEAR(px.x(), cv_px[i].x, 1e-9);
    EXPECT_NEAR(px.y(), cv_px[i].y, 1e-9);
  }
}

TEST(PinholeRadTanCamera, RejectsPointsBehindAndNonFinite) {
  const PinholeRadTanCamera cam(eurocCam0());
  Eigen::Vector2d px;
  EXPECT_FALSE(cam.project({0.1, 0.1, -1.0}, &px));
  EXPECT_FALSE(cam.project({0.1, 0.1, 0.0}, &px));
  EXPECT_FALSE(cam.project({std::nan(""), 0.1, 1.0}, &px));
  Eigen::Vector3d b;
  EXPECT_FALSE(cam.unproject({std::nan(""), 3.0}, &b));
}

TEST(PinholeRadTanCamera, InImageRespectsBorder) {
  const PinholeRadTanCamera cam(eurocCam0());
  EXPECT_TRUE(cam.inImage({0.0, 0.0}));
  EXPECT_FALSE(cam.inImage({0.0, 0.0}, 5.0));
  EXPECT_TRUE(cam.inImage({751.0, 479.0}));
  EXPECT_FALSE(cam.inImage({752.0, 100.0}));
  EXPECT_FALSE(cam.inImage({-1.0, 100.0}));
}

TEST(EquidistantCamera, AgreesWithOpenCvFisheye) {
  const CameraOptions o = fisheyeCam();
  const EquidistantCamera cam(o);
  const cv::Matx33d K(o.fx, 0, o.cx, 0, o.fy, o.cy, 0, 0, 1);
  const cv::Vec4d D(o.distortion[0], o.distortion[1], o.distortion[2], o.distortion[3]);
  std::vector<cv::Point3d> pts = {{0.1, -0.2, 1.0}, {-0.9, 0.4, 0.8}, {1.5, 0.5, 1.0}, {0.3, 0.0, 2.0}};
  std::vector<cv::Point2d> cv_px;
  cv::fisheye::projectPoints(pts, cv_px, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    Eigen::Vector2d px;
    ASSERT_TRUE(cam.project({pts[i].x, pts[i].y, pts[i].z}, &px));
    EXPECT_NEAR(px.x(), cv_px[i].x, 1e-7);
    EXPECT_NEAR(px.y(), cv_px[i].y, 1e-7);
  }
}

TEST(EquidistantCamera, RoundTripIncludingWideAngles) {
  const EquidistantCamera cam(fisheyeCam());
  for (double theta_deg : {0.0, 5.0, 30.0, 60.0, 85.0, 95.0}) {
    for (double az = 0.0; az < 2 * M_PI; az += 0.7) {
      const double t = theta_deg * M_PI / 180.0;
      const Eigen::Vector3d ray(std::sin(t) * std::cos(az), std::sin(t) * std::sin(az), std::cos(t));
      Eigen::Vector2d px;
      ASSERT_TRUE(cam.project(2.0 * ray, &px)) << theta_deg;
      Eigen::Vector3d b;
      ASSERT_TRUE(cam.unproject(px, &b)) << theta_deg;
      EXPECT_LT((b - ray).norm(), 1e-9) << theta_deg;
    }
  }
}

TEST(MakeCamera, BuildsTheNamedModel) {
  EXPECT_EQ(makeCamera(eurocCam0())->type(), "PINHOLE");
  EXPECT_EQ(makeCamera(fisheyeCam())->type(), "KANNALA_BRANDT");
  CameraOptions bad = eurocCam0();
  bad.fy = 0.0;
  EXPECT_THROW(makeCamera(bad), InvalidArgumentError);
  EXPECT_THROW(EquidistantCamera{eurocCam0()}, InvalidArgumentError);  // wrong model_type
}

}  // namespace
}  // namespace stagvio
