#include "td_vio/frontend/feature_tracker.h"

#include "td_vio/config/yaml_reader.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

namespace td_vio {

namespace {

// VINS-Mono's virtual pinhole for the F-matrix threshold in pixels.
constexpr double kVirtualFocal = 460.0;
constexpr int kBorder = 1;

double nowMs() {
  return 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string describeType(int type) {
  switch (CV_MAT_DEPTH(type)) {
    case CV_8U: return "8U" + std::string("C") + std::to_string(CV_MAT_CN(type));
    case CV_16U: return "16U" + std::string("C") + std::to_string(CV_MAT_CN(type));
    case CV_32F: return "32F" + std::string("C") + std::to_string(CV_MAT_CN(type));
    default: return "type " + std::to_string(type);
  }
}

std::string directoryOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

}  // namespace

TrackerOptions TrackerOptions::load(const std::string& yaml_path) {
  const YamlReader y(yaml_path);
  TrackerOptions o;
  o.max_cnt = y.integer("max_cnt");
  o.min_dist = y.integer("min_dist");
  o.freq = y.number("freq");
  o.F_threshold = y.number("F_threshold");
  o.show_track = y.integer("show_track") != 0;
  o.equalize = y.integer("equalize") != 0;
  o.fisheye = y.integer("fisheye") != 0;
  if (o.max_cnt <= 0) throw ConfigError(yaml_path + ": key 'max_cnt' must be positive");
  if (o.min_dist < 0) throw ConfigError(yaml_path + ": key 'min_dist' must not be negative");
  if (o.freq < 0) throw ConfigError(yaml_path + ": key 'freq' must not be negative");
  if (!(o.F_threshold > 0)) throw ConfigError(yaml_path + ": key 'F_threshold' must be positive");
  const std::string mask = y.text("fisheye_mask", "");
  if (!mask.empty()) o.fisheye_mask_path = mask[0] == '/' ? mask : directoryOf(yaml_path) + "/" + mask;
  return o;
}

FeatureTracker::FeatureTracker(const TrackerOptions& options, std::shared_ptr<const CameraModel> camera)
    : opt_(options), camera_(std::move(camera)) {
  const int W = camera_->width(), H = camera_->height();
  base_mask_ = cv::Mat(H, W, CV_8UC1, cv::Scalar(255));
  if (opt_.fisheye) {
    if (!opt_.fisheye_mask_path.empty()) {
      cv::Mat m = cv::imread(opt_.fisheye_mask_path, cv::IMREAD_GRAYSCALE);
      if (m.empty()) throw ConfigError("fisheye mask '" + opt_.fisheye_mask_path + "' cannot be read");
      if (m.cols != W || m.rows != H)
        throw ConfigError("fisheye mask '" + opt_.fisheye_mask_path + "' is not " + std::to_string(W) +
                          "x" + std::to_string(H));
      base_mask_ = m > 0;
    } else {
      // No mask image: keep the inscribed circle, where a fisheye sees the scene.
      base_mask_.setTo(0);
      cv::circle(base_mask_, cv::Point(W / 2, H / 2), std::min(W, H) / 2 - 10, cv::Scalar(255), -1);
    }
  }
}

void FeatureTracker::reset() {
  prev_pyramid_.clear();
  cur_img_.release();
  prev_pts_.clear();
  cur_pts_.clear();
  ids_.clear();
  track_cnt_.clear();
  prev_xy_by_slot_.clear();
  has_prev_ = false;
  pub_count_ = 0;
}

template <typename T>
void FeatureTracker::keep(std::vector<T>* v, const std::vector<unsigned char>& status) {
  size_t j = 0;
  for (size_t i = 0; i < v->size(); ++i)
    if (status[i]) (*v)[j++] = (*v)[i];
  v->resize(j);
}

void FeatureTracker::keepAll(const std::vector<unsigned char>& status) {
  keep(&prev_pts_, status);
  keep(&cur_pts_, status);
  keep(&ids_, status);
  keep(&track_cnt_, status);
  keep(&prev_xy_by_slot_, status);
}

bool FeatureTracker::publishThisFrame(double stamp) {
  if (opt_.freq <= 0.0) return true;
  // VINS-Mono's rule: publish while the average rate since first_stamp_ is at
  // most freq; restart the average once it is on target, so it follows changes.
  const double elapsed = stamp - first_stamp_;
  if (elapsed <= 0.0) {
    ++pub_count_;
    return true;
  }
  if (std::round(pub_count_ / elapsed) <= opt_.freq) {
    ++pub_count_;
    if (std::abs(pub_count_ / elapsed - opt_.freq) < 0.01 * opt_.freq) {
      first_stamp_ = stamp;
      pub_count_ = 0;
    }
    return true;
  }
  return false;
}

void FeatureTracker::rejectWithF() {
  if (cur_pts_.size() < 8) return;
  std::vector<cv::Point2f> a, b;
  a.reserve(cur_pts_.size());
  b.reserve(cur_pts_.size());
  const double cx = camera_->width() / 2.0, cy = camera_->height() / 2.0;
  std::vector<unsigned char> liftable(cur_pts_.size(), 1);
  for (size_t i = 0; i < cur_pts_.size(); ++i) {
    Eigen::Vector2d pa, pb;
    if (!camera_->lift(Eigen::Vector2d(prev_pts_[i].x, prev_pts_[i].y), &pa) ||
        !camera_->lift(Eigen::Vector2d(cur_pts_[i].x, cur_pts_[i].y), &pb)) {
      liftable[i] = 0;
      continue;
    }
    a.emplace_back(kVirtualFocal * pa.x() + cx, kVirtualFocal * pa.y() + cy);
    b.emplace_back(kVirtualFocal * pb.x() + cx, kVirtualFocal * pb.y() + cy);
  }
  keepAll(liftable);
  if (a.size() < 8) return;
  std::vector<unsigned char> inlier;
  cv::findFundamentalMat(a, b, cv::FM_RANSAC, opt_.F_threshold, 0.99, inlier);
  if (inlier.size() == a.size()) keepAll(inlier);
}

void FeatureTracker::checkImage(const cv::Mat& image, double stamp) const {
  const int W = camera_->width(), H = camera_->height();
  if (image.empty()) throw ImageError("image is empty");
  if (image.type() != CV_8UC1)
    throw ImageError("image is " + describeType(image.type()) + ", expected 8-bit single channel (mono8)");
  if (image.cols != W || image.rows != H) {
    std::ostringstream msg;
    msg << "image is " << image.cols << "x" << image.rows << " but the configuration says " << W << "x" << H;
    throw ImageError(msg.str());
  }
  if (!std::isfinite(stamp)) throw ImageError("image stamp is not finite");
  if (has_prev_ && stamp == prev_stamp_) throw ImageError("image stamp repeats the previous one");
}

void FeatureTracker::followTracks(const std::vector<cv::Mat>& pyramid) {
  const int W = camera_->width(), H = camera_->height();
  const cv::Size window(opt_.klt_window, opt_.klt_window);
  cur_pts_.clear();
  if (!prev_pts_.empty()) {
    std::vector<unsigned char> status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(prev_pyramid_, pyramid, prev_pts_, cur_pts_, status, err, window,
                             opt_.klt_levels);
    for (size_t i = 0; i < cur_pts_.size(); ++i) {
      const cv::Point2f& p = cur_pts_[i];
      if (!(p.x >= kBorder && p.x < W - kBorder && p.y >= kBorder && p.y < H - kBorder)) status[i] = 0;
    }
    keepAll(status);
  }
  for (int& n : track_cnt_) ++n;
}

void FeatureTracker::fillObservations(double stamp, TrackedFrame* out) {
  const double dt = has_prev_ ? stamp - prev_stamp_ : 0.0;
  std::vector<unsigned char> liftable(cur_pts_.size(), 1);
  std::vector<Eigen::Vector2d> xy(cur_pts_.size());
  for (size_t i = 0; i < cur_pts_.size(); ++i)
    if (!camera_->lift(Eigen::Vector2d(cur_pts_[i].x, cur_pts_[i].y), &xy[i])) liftable[i] = 0;
  keepAll(liftable);
  keep(&xy, liftable);

  const size_t n = cur_pts_.size();
  out->ids = ids_;
  out->track_len = track_cnt_;
  out->xy = xy;
  out->uv.resize(n);
  out->velocity.resize(n);
  for (size_t i = 0; i < n; ++i) {
    out->uv[i] = Eigen::Vector2d(cur_pts_[i].x, cur_pts_[i].y);
    const Eigen::Vector2d& before = prev_xy_by_slot_[i];
    out->velocity[i] = (dt > 0.0 && before.allFinite()) ? Eigen::Vector2d((xy[i] - before) / dt)
                                                         : Eigen::Vector2d::Zero();
  }
  prev_xy_by_slot_ = std::move(xy);
}

TrackedFrame FeatureTracker::track(const cv::Mat& image, double stamp) {
  checkImage(image, stamp);
  TrackedFrame out;
  out.stamp = stamp;
  if (has_prev_ && (stamp - prev_stamp_ > opt_.max_gap || stamp < prev_stamp_)) {
    reset();
    out.restart = true;
  }

  double t = nowMs();
  auto lap = [&t](double* slot) {
    const double n = nowMs();
    *slot = n - t;
    t = n;
  };
  times_ = StageTimes();
  cv::Mat img;
  if (opt_.equalize) {
    static thread_local cv::Ptr<cv::CLAHE> clahe = cv::createCLAHE(3.0, cv::Size(8, 8));
    clahe->apply(image, img);
  } else {
    img = image;
  }

  if (!has_prev_) {
    first_stamp_ = stamp;
    pub_count_ = 0;
  }
  out.publish = publishThisFrame(stamp);
  lap(&times_.equalize);

  // The pyramid of this image is kept for the next call, so each image's
  // pyramid is built once.
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(img, pyramid, cv::Size(opt_.klt_window, opt_.klt_window), opt_.klt_levels);
  lap(&times_.pyramid);
  followTracks(pyramid);
  lap(&times_.klt);

  if (out.publish) {
    rejectWithF();
    lap(&times_.ransac);
    setMask();
    lap(&times_.mask);
    detect(img);
    lap(&times_.detect);
  }

  fillObservations(stamp, &out);
  lap(&times_.lift);

  prev_pyramid_ = std::move(pyramid);
  cur_img_ = image;
  prev_pts_ = cur_pts_;
  prev_stamp_ = stamp;
  has_prev_ = true;
  return out;
}

cv::Mat FeatureTracker::drawTracks() const {
  cv::Mat out;
  if (cur_img_.empty()) return out;
  cv::cvtColor(cur_img_, out, cv::COLOR_GRAY2BGR);
  for (size_t i = 0; i < prev_pts_.size(); ++i) {
    // Blue for new features, red for those seen in 20 frames or more.
    const double len = std::min(1.0, track_cnt_[i] / 20.0);
    cv::circle(out, prev_pts_[i], 2, cv::Scalar(255 * (1 - len), 0, 255 * len), 2);
  }
  return out;
}

void moveToMiddleRow(TrackedFrame* f, double readout, double height) {
  if (!(readout > 0.0) || !(height > 0.0)) return;
  for (size_t i = 0; i < f->size() && i < f->velocity.size() && i < f->uv.size(); ++i)
    f->xy[i] -= (f->uv[i].y() / height - 0.5) * readout * f->velocity[i];
}

}  // namespace td_vio
