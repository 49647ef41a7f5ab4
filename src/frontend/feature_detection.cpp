// FeatureTracker's corner detection: masks around the kept tracks and adds
// spaced Shi-Tomasi corners, apart from the per-frame tracking steps.
#include "td_vio/frontend/feature_tracker.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <limits>
#include <numeric>
#include <vector>

namespace td_vio {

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

}  // namespace td_vio
