#include "stagvio/dataset/euroc_dataset.hpp"

#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "internal/text_file.hpp"
#include "stagvio/eval/trajectory_io.hpp"
#include "stagvio/segmentation/oracle_segmenter.hpp"
#include "stagvio/core/status.hpp"
#include "stagvio/pipeline/config.hpp"
#include "internal/validation.hpp"

namespace stagvio::dataset {

namespace fs = std::filesystem;

namespace {

// Splits a CSV line (commas, optional spaces); strips a trailing '\r'.
std::vector<std::string> splitCsv(std::string line) {
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::vector<std::string> out;
  std::string field;
  std::istringstream is(line);
  while (std::getline(is, field, ',')) {
    const auto b = field.find_first_not_of(" \t"), e = field.find_last_not_of(" \t");
    out.push_back(b == std::string::npos ? std::string() : field.substr(b, e - b + 1));
  }
  return out;
}

bool skippable(const std::string& line) {
  const auto b = line.find_first_not_of(" \t\r");
  return b == std::string::npos || line[b] == '#';
}

[[noreturn]] void lineError(const std::string& path, std::size_t line, const std::string& what) {
  throw IoError(path + ":" + std::to_string(line) + ": " + what);
}

// The next data row of a CSV stream (blank and '#' lines passed over) with
// exactly (`at_least`: at least) `expected` fields, else an error naming the
// line and `format`; false at the end.
bool nextCsvRow(std::istream& in, const std::string& path, std::size_t* line_no, std::size_t expected,
                const char* format, std::vector<std::string>* fields, bool at_least = false) {
  std::string line;
  while (std::getline(in, line)) {
    ++*line_no;
    detail::stripUtf8Bom(*line_no, &line);
    if (skippable(line)) continue;
    *fields = splitCsv(line);
    if (at_least ? fields->size() < expected : fields->size() != expected) {
      lineError(path, *line_no, std::string("expected ") + format);
    }
    return true;
  }
  return false;
}

Timestamp parseStamp(const std::string& s, const std::string& path, std::size_t line) {
  std::size_t used = 0;
  long long v = 0;
  try {
    v = std::stoll(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != s.size() || s.empty() || v < 0) lineError(path, line, "bad timestamp '" + s + "' (expected integer ns)");
  return static_cast<Timestamp>(v);
}

double parseNumber(const std::string& s, const std::string& path, std::size_t line) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != s.size() || s.empty()) lineError(path, line, "bad number '" + s + "'");
  return v;  // NaN and inf parse; the Pipeline rejects them with a status
}

// The image list of mav0/<camera>/data.csv. Rows repeating the previous
// row's stamp are skipped and counted in `*duplicates`.
std::vector<EurocImageEntry> readImageList(const fs::path& mav0, const std::string& camera, std::size_t* duplicates) {
  const fs::path cam_csv = mav0 / camera / "data.csv";
  std::ifstream f(cam_csv);
  if (!f) throw IoError("cannot read " + cam_csv.string());
  std::vector<EurocImageEntry> images;
  std::size_t n = 0;
  std::vector<std::string> fields;
  while (nextCsvRow(f, cam_csv.string(), &n, 2, "'timestamp,filename'", &fields)) {
    if (fields[1].empty()) lineError(cam_csv.string(), n, "expected 'timestamp,filename'");
    EurocImageEntry e;
    e.stamp = parseStamp(fields[0], cam_csv.string(), n);
    e.path = (mav0 / camera / "data" / fields[1]).string();
    if (!images.empty() && e.stamp == images.back().stamp) {
      ++*duplicates;  // documented recovery: a repeated row is skipped and counted
      continue;
    }
    if (!images.empty() && e.stamp < images.back().stamp) {
      lineError(cam_csv.string(), n, "timestamp " + fields[0] + " is not after the previous image's (out of order)");
    }
    if (!images.empty() && e.stamp - images.back().stamp > kMaxStampJump) {
      lineError(cam_csv.string(), n,
                "timestamp " + fields[0] + " is " + std::to_string(toSeconds(e.stamp - images.back().stamp)) +
                    " s after the previous image's (more than 1 h): a corrupt stamp?");
    }
    images.push_back(std::move(e));
  }
  if (images.empty()) throw IoError(cam_csv.string() + ": no images listed");
  return images;
}

// Pairs each cam0 entry with the cam1 entry of the nearest stamp within
// `tolerance` (each cam1 entry at most once; both lists ascend). Returns the
// number of cam1 entries left unpaired.
std::size_t pairCam1(const std::vector<EurocImageEntry>& cam1, Duration tolerance, std::vector<EurocImageEntry>* cam0) {
  std::size_t j = 0, paired = 0;
  for (EurocImageEntry& e : *cam0) {
    while (j < cam1.size() && cam1[j].stamp + tolerance < e.stamp) ++j;  // older than this frame: no frame of its own
    std::size_t best = cam1.size();
    for (std::size_t k = j; k < cam1.size() && cam1[k].stamp <= e.stamp + tolerance; ++k) {
      if (best == cam1.size() || std::abs(cam1[k].stamp - e.stamp) < std::abs(cam1[best].stamp - e.stamp)) best = k;
    }
    if (best == cam1.size()) continue;
    e.path_cam1 = cam1[best].path;
    ++paired;
    j = best + 1;
  }
  return cam1.size() - paired;
}

// An image file as 8-bit grey (see loadImage); IoError naming it when it
// cannot be read or has another depth.
cv::Mat readGrey(const std::string& path) {
  // ANYDEPTH keeps 16 bits (IMREAD_GRAYSCALE alone shifts them by 8, which
  // turns a 16-bit file holding 0-255 values black).
  cv::Mat raw = cv::imread(path, cv::IMREAD_GRAYSCALE | cv::IMREAD_ANYDEPTH);
  if (raw.empty()) throw IoError("cannot read image " + path);
  if (raw.depth() == CV_16U) {
    double max_v = 0.0;
    cv::minMaxLoc(raw, nullptr, &max_v);
    const double scale = max_v <= 255.0 ? 1.0 : (max_v <= 4095.0 ? 1.0 / 16.0 : 1.0 / 256.0);
    cv::Mat out;
    raw.convertTo(out, CV_8U, scale);
    return out;
  }
  if (raw.depth() != CV_8U) throw IoError("image " + path + ": unsupported pixel depth (expected 8 or 16 bits)");
  return raw;
}

}  // namespace

Status EurocDatasetOptions::validate() const {
  constexpr const char* kOwner = "EurocDatasetOptions";
  STAGVIO_REQUIRE_FIELD(!camera.empty(), kOwner, "camera", "non-empty", "\"\"");
  STAGVIO_REQUIRE_FIELD(!imu.empty(), kOwner, "imu", "non-empty", "\"\"");
  STAGVIO_REQUIRE_FIELD(!stereo || (!camera1.empty() && camera1 != camera), kOwner, "camera1",
                        "non-empty and not the camera's folder", camera1);
  STAGVIO_REQUIRE_FIELD(cam1_width >= 0, kOwner, "cam1_width", ">= 0 (0 = any)", cam1_width);
  STAGVIO_REQUIRE_FIELD(cam1_height >= 0, kOwner, "cam1_height", ">= 0 (0 = any)", cam1_height);
  STAGVIO_REQUIRE_FIELD(stereo_tolerance >= 0 && stereo_tolerance <= 10000000, kOwner, "stereo_tolerance",
                        "in [0, 10 ms]", stereo_tolerance);
  return Status::Ok();
}

EurocDatasetOptions eurocOptions(const Config& config) {
  EurocDatasetOptions o;
  if (config.cam1) {
    o.stereo = true;
    o.cam1_width = config.cam1->camera.image_width;
    o.cam1_height = config.cam1->camera.image_height;
  }
  return o;
}

EurocDataset::EurocDataset(const std::string& root, const std::string& camera, const std::string& imu)
    : EurocDataset(root, [&] {
        EurocDatasetOptions o;
        o.camera = camera;
        o.imu = imu;
        return o;
      }()) {}

EurocDataset::EurocDataset(const std::string& root, const EurocDatasetOptions& options)
    : options_(options), root_(root), camera_(options.camera) {
  if (Status s = options.validate(); !s.ok()) throw InvalidArgumentError(root + ": " + s.message());
  const fs::path mav0 = fs::path(root) / "mav0";
  if (!fs::is_directory(mav0)) throw IoError(root + ": not an EuRoC/ASL dataset (no mav0/ folder)");
  images_ = readImageList(mav0, options.camera, &duplicate_images_);
  if (options.stereo) {
    const fs::path cam1_dir = mav0 / options.camera1;
    if (!fs::is_directory(cam1_dir)) {
      throw IoError(root + ": a stereo rig (num_of_cam: 2) needs the second camera's folder " + cam1_dir.string() +
                    ", which does not exist");
    }
    std::size_t cam1_duplicates = 0;  // a repeated cam1 row pairs with nothing: not counted twice
    stereo_counts_.cam1_unmatched = pairCam1(readImageList(mav0, options.camera1, &cam1_duplicates),
                                             options.stereo_tolerance, &images_);
  }
  imu_path_ = (mav0 / options.imu / "data.csv").string();
  rewindImu();
  const fs::path wheel_csv = mav0 / "wheel0" / "data.csv";
  if (fs::exists(wheel_csv)) {
    wheel_path_ = wheel_csv.string();
    wheel_stream_ = std::make_unique<std::ifstream>(wheel_path_);
    if (!*wheel_stream_) throw IoError("cannot read " + wheel_path_);
  }
}

EurocDataset::~EurocDataset() = default;
EurocDataset::EurocDataset(EurocDataset&&) noexcept = default;
EurocDataset& EurocDataset::operator=(EurocDataset&&) noexcept = default;

void EurocDataset::rewindImu() {
  imu_stream_ = std::make_unique<std::ifstream>(imu_path_);
  if (!*imu_stream_) throw IoError("cannot read " + imu_path_);
  imu_line_ = 0;
  have_imu_stamp_ = false;
}

bool EurocDataset::nextImu(ImuSample* sample) {
  std::vector<std::string> fields;
  if (nextCsvRow(*imu_stream_, imu_path_, &imu_line_, 7, "7 fields 'timestamp,wx,wy,wz,ax,ay,az'", &fields)) {
    sample->stamp = parseStamp(fields[0], imu_path_, imu_line_);
    // The first sample against the first image, later ones against the
    // previous sample: one absurd stamp would otherwise hold back every later
    // sample (the run waits for the IMU to reach each image's time).
    const Timestamp ref = have_imu_stamp_ ? last_imu_stamp_ : images_.front().stamp;
    const Duration jump = sample->stamp > ref ? sample->stamp - ref : ref - sample->stamp;
    if (jump > kMaxStampJump && (have_imu_stamp_ ? sample->stamp > ref : true)) {
      lineError(imu_path_, imu_line_,
                "timestamp " + fields[0] + " is " + std::to_string(toSeconds(jump)) + " s away from the " +
                    (have_imu_stamp_ ? "previous sample's" : "first image's") + " (more than 1 h): a corrupt stamp?");
    }
    if (!have_imu_stamp_ || sample->stamp > last_imu_stamp_) last_imu_stamp_ = sample->stamp;
    have_imu_stamp_ = true;
    for (int k = 0; k < 3; ++k) sample->gyro[k] = parseNumber(fields[1 + k], imu_path_, imu_line_);
    for (int k = 0; k < 3; ++k) sample->accel[k] = parseNumber(fields[4 + k], imu_path_, imu_line_);
    return true;
  }
  return false;
}

bool EurocDataset::nextWheelSpeed(WheelSpeedSample* sample) {
  if (!wheel_stream_) return false;
  std::vector<std::string> fields;
  if (nextCsvRow(*wheel_stream_, wheel_path_, &wheel_line_, 2, "2 fields 'timestamp,speed'", &fields)) {
    sample->stamp = parseStamp(fields[0], wheel_path_, wheel_line_);
    sample->speed_mps = parseNumber(fields[1], wheel_path_, wheel_line_);
    return true;
  }
  return false;
}

ImageFrame EurocDataset::loadImage(std::size_t i) const {
  const EurocImageEntry& e = images_.at(i);
  ImageFrame f;
  f.stamp = e.stamp;
  f.seq = i;
  f.image = readGrey(e.path);
  if (options_.stereo && !e.path_cam1.empty()) {
    try {
      f.image_cam1 = readGrey(e.path_cam1);
    } catch (const IoError&) {
      f.image_cam1.release();  // documented fallback: the frame is mono (counted by nextImage)
    }
    const cv::Mat& im = f.image_cam1;
    if (!im.empty() && ((options_.cam1_width > 0 && im.cols != options_.cam1_width) ||
                        (options_.cam1_height > 0 && im.rows != options_.cam1_height))) {
      throw Error("image " + e.path_cam1 + " is " + std::to_string(f.image_cam1.cols) + "x" +
                  std::to_string(f.image_cam1.rows) + ", cam1's camera (cam1_calib) is " +
                  std::to_string(options_.cam1_width) + "x" + std::to_string(options_.cam1_height));
    }
  }
  return f;
}

namespace {
std::string ifExists(const fs::path& p) { return fs::exists(p) ? p.string() : std::string(); }
}  // namespace

std::string EurocDataset::groundTruthPath() const {
  return ifExists(fs::path(root_) / "mav0" / "state_groundtruth_estimate0" / "data.csv");
}
std::string EurocDataset::detectionsPath() const { return ifExists(fs::path(root_) / "mav0" / "stagvio" / "detections.csv"); }
std::string EurocDataset::instancesDir() const { return ifExists(fs::path(root_) / "mav0" / camera_ / "instances"); }
std::string EurocDataset::configPath() const { return ifExists(fs::path(root_) / "config.yaml"); }

bool EurocDataset::nextImage(ImageFrame* frame) {
  if (next_image_ >= images_.size()) return false;
  const std::size_t i = next_image_++;  // advance first: a failed frame is passed over
  *frame = loadImage(i);
  if (options_.stereo) ++(frame->isStereo() ? stereo_counts_.frames : stereo_counts_.frames_missing_cam1);
  return true;
}

std::string EurocDataset::currentImageName() const {
  return next_image_ == 0 ? root_ : images_[next_image_ - 1].path;
}

eval::Trajectory EurocDataset::groundTruth() {
  const std::string p = groundTruthPath();
  if (p.empty()) throw IoError(root_ + ": no ground truth (mav0/state_groundtruth_estimate0/data.csv)");
  return eval::readTrajectory(p);
}

NavState EurocDataset::groundTruthStateAt(Timestamp stamp) {
  const std::string path = groundTruthPath();
  if (path.empty()) throw IoError(root_ + ": no ground truth (mav0/state_groundtruth_estimate0/data.csv)");
  std::ifstream f(path);
  if (!f) throw IoError("cannot read " + path);
  std::size_t n = 0;
  std::vector<std::string> fields;
  while (nextCsvRow(f, path, &n, 17, "17 EuRoC ground-truth columns", &fields, true)) {
    const Timestamp t = parseStamp(fields[0], path, n);
    if (t < stamp) continue;
    double v[16];
    for (int k = 0; k < 16; ++k) v[k] = parseNumber(fields[1 + k], path, n);
    NavState s;
    s.stamp = t;
    s.T_world_body = Pose3(Eigen::Quaterniond(v[3], v[4], v[5], v[6]), Eigen::Vector3d(v[0], v[1], v[2]));
    s.v_world = Eigen::Vector3d(v[7], v[8], v[9]);
    s.bias_gyro = Eigen::Vector3d(v[10], v[11], v[12]);
    s.bias_accel = Eigen::Vector3d(v[13], v[14], v[15]);
    return s;
  }
  throw IoError(path + ": no ground truth at or after t=" + std::to_string(stamp) + " ns");
}

std::shared_ptr<segmentation::IInstanceImageSource> EurocDataset::instanceImages() {
  const std::string dir = instancesDir();
  return dir.empty() ? nullptr : std::make_shared<segmentation::InstanceImageDirectory>(dir);
}

}  // namespace stagvio::dataset
