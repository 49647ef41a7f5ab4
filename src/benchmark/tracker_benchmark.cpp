// Time per frame of the td_vio feature tracker against a plain OpenCV loop
// (calcOpticalFlowPyrLK + goodFeaturesToTrack) on the same images, same run.
//
//   td_vio_bench_tracker --config <VINS yaml> --images <mav0/cam0/data.csv> [--images ...] [--passes N]

#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/io/euroc_csv.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

using namespace td_vio;

namespace {

struct Stats {
  double p50, p95, mean;
};

Stats stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (double x : v) sum += x;
  return {v[v.size() / 2], v[std::min(v.size() - 1, static_cast<size_t>(0.95 * v.size()))], sum / v.size()};
}

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The baseline: track, drop lost points, top up to max_cnt.
class PlainLoop {
 public:
  explicit PlainLoop(int max_cnt, int min_dist) : max_cnt_(max_cnt), min_dist_(min_dist) {}
  size_t track(const cv::Mat& img) {
    std::vector<cv::Point2f> next;
    if (!pts_.empty()) {
      std::vector<unsigned char> status;
      std::vector<float> err;
      cv::calcOpticalFlowPyrLK(prev_, img, pts_, next, status, err, cv::Size(21, 21), 3);
      size_t j = 0;
      for (size_t i = 0; i < next.size(); ++i)
        if (status[i]) next[j++] = next[i];
      next.resize(j);
    }
    if (static_cast<int>(next.size()) < max_cnt_) {
      std::vector<cv::Point2f> fresh;
      cv::goodFeaturesToTrack(img, fresh, max_cnt_ - static_cast<int>(next.size()), 0.01, min_dist_);
      next.insert(next.end(), fresh.begin(), fresh.end());
    }
    prev_ = img;
    pts_ = next;
    return pts_.size();
  }

 private:
  int max_cnt_, min_dist_;
  cv::Mat prev_;
  std::vector<cv::Point2f> pts_;
};

}  // namespace

int main(int argc, char** argv) {
  std::string config;
  std::vector<std::string> lists;
  int passes = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--config")) config = argv[i + 1];
    else if (!std::strcmp(argv[i], "--images")) lists.push_back(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--passes")) passes = std::atoi(argv[i + 1]);
  }
  if (config.empty() || lists.empty()) {
    std::fprintf(stderr, "usage: td_vio_bench_tracker --config <VINS yaml> --images <cam0/data.csv> [--images ...] [--passes N]\n");
    return 2;
  }
  try {
    const TrackerOptions base = TrackerOptions::load(config);
    std::shared_ptr<const CameraModel> camera = loadCamera(config);
    std::printf("feature tracker benchmark: %dx%d, max_cnt %d, min_dist %d, OpenCV %s, %d threads\n",
                camera->width(), camera->height(), base.max_cnt, base.min_dist, CV_VERSION, cv::getNumThreads());
    std::printf("%-44s %8s %8s %8s %8s\n", "images / tracker", "p50 ms", "p95 ms", "mean ms", "features");
    for (const std::string& list : lists) {
      std::vector<cv::Mat> images;
      std::vector<double> stamps;
      for (const ImageEntry& e : readEurocImageCsv(list)) {
        images.push_back(cv::imread(e.path, cv::IMREAD_GRAYSCALE));
        if (images.back().empty()) throw std::runtime_error("cannot read " + e.path);
        stamps.push_back(e.stamp_ns * 1e-9);
      }
      struct Variant {
        const char* name;
        double freq;  // <0: the plain OpenCV loop
      };
      for (const Variant& v : {Variant{"td_vio tracker, freq from YAML", base.freq},
                               Variant{"td_vio tracker, freq 0 (detect every frame)", 0.0},
                               Variant{"plain OpenCV LK + goodFeaturesToTrack", -1.0}}) {
        std::vector<double> ms;
        double features = 0;
        FeatureTracker::StageTimes sum;
        for (int pass = 0; pass < passes; ++pass) {
          TrackerOptions o = base;
          o.freq = v.freq;
          FeatureTracker tracker(o, camera);
          PlainLoop plain(base.max_cnt, base.min_dist);
          // Each pass continues the clock so the tracker sees one stream.
          for (size_t i = 0; i < images.size(); ++i) {
            const double t0 = now();
            const size_t n = v.freq >= 0 ? tracker.track(images[i], stamps[i]).size() : plain.track(images[i]);
            ms.push_back(1e3 * (now() - t0));
            features += n;
            if (v.freq >= 0) {
              const auto& st = tracker.lastStageTimes();
              sum.equalize += st.equalize, sum.pyramid += st.pyramid, sum.klt += st.klt;
              sum.ransac += st.ransac, sum.mask += st.mask, sum.detect += st.detect, sum.lift += st.lift;
            }
          }
        }
        const Stats s = stats(ms);
        std::printf("%-44s %8.2f %8.2f %8.2f %8.0f\n", v.name, s.p50, s.p95, s.mean, features / ms.size());
        if (v.freq >= 0) {
          const double k = 1.0 / ms.size();
          std::printf("    mean per stage [ms]: CLAHE %.2f, pyramid %.2f, KLT %.2f, RANSAC %.2f, mask %.2f, "
                      "detect %.2f, lift %.2f\n", k * sum.equalize, k * sum.pyramid, k * sum.klt,
                      k * sum.ransac, k * sum.mask, k * sum.detect, k * sum.lift);
        }
      }
      std::printf("  (%zu frames x %d passes of %s)\n", images.size(), passes, list.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "td_vio_bench_tracker: %s\n", e.what());
    return 1;
  }
}
