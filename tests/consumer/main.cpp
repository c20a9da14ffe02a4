// Links against the installed stagvio and runs a pipeline on a few frames.
#include <iostream>
#include <opencv2/imgproc.hpp>
#include <stagvio/stagvio.hpp>

int main() {
  stagvio::Config config;
  config.camera.image_width = config.pipeline.image_width = 160;
  config.camera.image_height = config.pipeline.image_height = 120;
  config.camera.cx = 80.0;
  config.camera.cy = 60.0;
  stagvio::Pipeline pipeline = stagvio::Pipeline::fromConfig(config);
  int frames = 0, features = 0;
  pipeline.setOutputCallback([&](const stagvio::PipelineOutput& out) {
    ++frames;
    features = out.diagnostics.features_total;
  });
  cv::Mat img(120, 160, CV_8UC1);
  cv::randu(img, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(5, 5), 1.5);
  for (int i = 0; i < 3; ++i) {
    const stagvio::Status s = pipeline.onImage({1000 + i * 50'000'000LL, static_cast<std::uint64_t>(i), img});
    if (!s.ok()) {
      std::cerr << s.toString() << '\n';
      return 1;
    }
  }
  std::cout << "consumer: stagvio " << stagvio::kVersionString << ", " << frames << " frames, " << features
            << " features\n";
  return (frames == 3 && features > 0) ? 0 : 1;
}
