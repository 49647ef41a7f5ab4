#include "td_vio/frontend/feature_tracker.h"

#include "td_vio/config/yaml_reader.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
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

void FeatureTracker::setMask() {
  mask_ = base_mask_.clone();
  std::vector<size_t> order(cur_pts_.size());
  std::iota(order.begin(), order.end(), 0);
  // Longest tracks claim their neighbourhood first.
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return track_cnt_[a] > track_cnt_[b]; });
  std::vector<unsigned char> status(cur_pts_.size(), 0);
  for (size_t i : order) {
    const cv::Point p(cvRound(cur_pts_[i].x), cvRound(cur_pts_[i].y));
    if (mask_.at<unsigned char>(p) == 255) {
      status[i] = 1;
      cv::circle(mask_, p, opt_.min_dist, cv::Scalar(0), -1);
    }
  }
  keepAll(status);
}

std::vector<cv::Rect> FeatureTracker::scoreFreeTiles(const cv::Mat& img) {
  // Shi-Tomasi as cv::goodFeaturesToTrack (quality 0.01, 3x3 block, min_dist
  // among the new corners), but the eigenvalues are computed only in tiles the
  // mask leaves free: with ~150 tracks and min_dist 30 most of the image is
  // masked, and the full-image pass was the tracker's largest cost.
  const int W = img.cols, H = img.rows;
  if (eig_.size() != img.size()) eig_.create(img.size(), CV_32F);
  eig_.setTo(0);
  std::vector<cv::Rect> tiles;
  for (int y = 0; y < H; y += kDetectTile)
    for (int x = 0; x < W; x += kDetectTile) {
      const cv::Rect r(x, y, std::min(kDetectTile, W - x), std::min(kDetectTile, H - y));
      if (cv::countNonZero(mask_(r)) == 0) continue;
      cv::Mat out = eig_(r);
      // On a sub-image OpenCV reads the neighbouring pixels, so values equal the full-image pass.
      cv::cornerMinEigenVal(img(r), out, 3);
      tiles.push_back(r);
    }
  return tiles;
}

std::vector<FeatureTracker::Corner> FeatureTracker::cornerCandidates(const std::vector<cv::Rect>& tiles,
                                                                     float threshold) const {
  const int W = eig_.cols, H = eig_.rows;
  // A tile (32 px, about min_dist) can hold only a few features at min_dist
  // apart, so its best 8 local maxima are all the global selection can use;
  // this keeps the sort small on noisy, contrast-equalised images.
  constexpr size_t kPerTile = 8;
  std::vector<Corner> candidates, in_tile;
  for (const cv::Rect& r : tiles) {
    in_tile.clear();
    for (int y = std::max(r.y, 1); y < std::min(r.y + r.height, H - 1); ++y) {
      const float* row = eig_.ptr<float>(y);
      const float* up = eig_.ptr<float>(y - 1);
      const float* down = eig_.ptr<float>(y + 1);
      const unsigned char* m = mask_.ptr<unsigned char>(y);
      for (int x = std::max(r.x, 1); x < std::min(r.x + r.width, W - 1); ++x) {
        const float v = row[x];
        if (v <= threshold || !m[x]) continue;
        // 3x3 local maximum, as the dilation in goodFeaturesToTrack.
        if (v < row[x - 1] || v < row[x + 1] || v < up[x - 1] || v < up[x] || v < up[x + 1] ||
            v < down[x - 1] || v < down[x] || v < down[x + 1])
          continue;
        in_tile.push_back({v, x, y});
      }
    }
    const auto by_score = [](const Corner& a, const Corner& b) { return a.score > b.score; };
    if (in_tile.size() > kPerTile) {
      std::partial_sort(in_tile.begin(), in_tile.begin() + kPerTile, in_tile.end(), by_score);
      in_tile.resize(kPerTile);
    }
    candidates.insert(candidates.end(), in_tile.begin(), in_tile.end());
  }
  std::sort(candidates.begin(), candidates.end(), [](const Corner& a, const Corner& b) { return a.score > b.score; });
  return candidates;
}

void FeatureTracker::addSpacedCorners(const std::vector<Corner>& candidates, int wanted) {
  // Greedy minimum distance on a grid of min_dist cells.
  const int W = eig_.cols, H = eig_.rows;
  const int cell = std::max(1, opt_.min_dist);
  const int gw = (W + cell - 1) / cell, gh = (H + cell - 1) / cell;
  std::vector<std::vector<cv::Point2f>> grid(static_cast<size_t>(gw) * gh);
  const float min_d2 = static_cast<float>(opt_.min_dist) * opt_.min_dist;
  int added = 0;
  for (const Corner& c : candidates) {
    const int gx = c.x / cell, gy = c.y / cell;
    bool ok = true;
    for (int yy = std::max(0, gy - 1); ok && yy <= std::min(gh - 1, gy + 1); ++yy)
      for (int xx = std::max(0, gx - 1); ok && xx <= std::min(gw - 1, gx + 1); ++xx)
        for (const cv::Point2f& q : grid[yy * gw + xx]) {
          const float dx = q.x - c.x, dy = q.y - c.y;
          if (dx * dx + dy * dy < min_d2) {
            ok = false;
            break;
          }
        }
    if (!ok) continue;
    const cv::Point2f p(static_cast<float>(c.x), static_cast<float>(c.y));
    grid[gy * gw + gx].push_back(p);
    prev_pts_.push_back(p);  // no previous observation: velocity 0
    cur_pts_.push_back(p);
    ids_.push_back(next_id_++);
    track_cnt_.push_back(1);
    prev_xy_by_slot_.push_back(Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN()));
    if (++added == wanted) break;
  }
}

void FeatureTracker::detect(const cv::Mat& img) {
  const int wanted = opt_.max_cnt - static_cast<int>(cur_pts_.size());
  if (wanted <= 0) return;
  const std::vector<cv::Rect> tiles = scoreFreeTiles(img);
  if (tiles.empty()) return;
  double max_eig = 0.0;
  for (const cv::Rect& r : tiles) {
    double m;
    cv::minMaxLoc(eig_(r), nullptr, &m, nullptr, nullptr, mask_(r));
    max_eig = std::max(max_eig, m);
  }
  const float threshold = static_cast<float>(0.01 * max_eig);
  if (!(threshold > 0.0f)) return;
  addSpacedCorners(cornerCandidates(tiles, threshold), wanted);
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
