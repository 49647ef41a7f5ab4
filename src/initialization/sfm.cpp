#include "td_vio/initialization/sfm.h"

#include "sfm_internal.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace td_vio {

namespace {

using sfm_internal::Pose;
using sfm_internal::Track;

// Linear (DLT) triangulation from all observations in frames with a known pose;
// false when fewer than two views, a point behind a camera or a bad angle.
bool triangulate(const Track& tr, const std::vector<Pose>& poses, double max_err_norm,
                 Eigen::Vector3d* p) {
  int n = 0;
  for (const auto& o : tr.obs) n += poses[o.first].known;
  if (n < 2) return false;
  Eigen::MatrixXd A(2 * n, 4);
  int row = 0;
  Eigen::Vector3d first_ray = Eigen::Vector3d::UnitZ(), last_ray = Eigen::Vector3d::UnitZ();
  bool have_first = false;
  for (const auto& o : tr.obs) {
    const Pose& P = poses[o.first];
    if (!P.known) continue;
    Eigen::Matrix<double, 3, 4> M;
    M.leftCols<3>() = P.q.toRotationMatrix();
    M.col(3) = P.t;
    A.row(row++) = o.second.x() * M.row(2) - M.row(0);
    A.row(row++) = o.second.y() * M.row(2) - M.row(1);
    const Eigen::Vector3d ray = P.q.conjugate() * Eigen::Vector3d(o.second.x(), o.second.y(), 1.0);
    if (!have_first) first_ray = ray, have_first = true;
    last_ray = ray;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return false;
  const Eigen::Vector3d X = h.head<3>() / h(3);
  // Rays nearly parallel (< 0.5 deg) give no depth.
  if (first_ray.normalized().dot(last_ray.normalized()) > std::cos(0.5 * M_PI / 180.0)) return false;
  for (const auto& o : tr.obs) {
    const Pose& P = poses[o.first];
    if (!P.known) continue;
    const Eigen::Vector3d pc = P.q * X + P.t;
    if (pc.z() < 1e-3) return false;
    if ((pc.head<2>() / pc.z() - o.second).norm() > max_err_norm) return false;
  }
  *p = X;
  return true;
}

void triangulateAll(std::map<int, Track>* tracks, const std::vector<Pose>& poses, double max_err) {
  for (auto& kv : *tracks) {
    Track& tr = kv.second;
    if (tr.triangulated) continue;
    Eigen::Vector3d p;
    if (triangulate(tr, poses, max_err, &p)) tr.p = p, tr.triangulated = true;
  }
}

bool registerByPnp(int k, const Pose& guess, const std::map<int, Track>& tracks, const SfmOptions& opt,
                   Pose* out) {
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  for (const auto& kv : tracks) {
    if (!kv.second.triangulated) continue;
    for (const auto& o : kv.second.obs)
      if (o.first == k) {
        obj.emplace_back(kv.second.p.x(), kv.second.p.y(), kv.second.p.z());
        img.emplace_back(o.second.x(), o.second.y());
      }
  }
  if (static_cast<int>(obj.size()) < opt.min_pnp_points) return false;
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), rvec, tvec;
  Eigen::Matrix3d R0 = guess.q.toRotationMatrix();
  cv::Mat Rcv;
  cv::eigen2cv(R0, Rcv);
  cv::Rodrigues(Rcv, rvec);
  cv::eigen2cv(Eigen::Vector3d(guess.t), tvec);
  std::vector<int> inliers;
  if (!cv::solvePnPRansac(obj, img, K, cv::noArray(), rvec, tvec, true, 100,
                          3.0 / opt.focal, 0.99, inliers, cv::SOLVEPNP_ITERATIVE))
    return false;
  if (static_cast<int>(inliers.size()) < opt.min_pnp_points) return false;
  cv::Rodrigues(rvec, Rcv);
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  cv::cv2eigen(Rcv, R);
  cv::cv2eigen(tvec, t);
  out->known = true;
  out->q = Eigen::Quaterniond(R).normalized();
  out->t = t;
  return true;
}

// The initial pair: the oldest frame l with enough parallax and
// correspondences to the newest (r), and the pose of r relative to l
// (x_r = R_rl x_l + t_rl); -1 with the reason when none qualifies.
int initialPair(const std::vector<SfmFrame>& frames, const SfmOptions& opt, Eigen::Matrix3d* R_rl,
                Eigen::Vector3d* t_rl, std::string* why_not) {
  const int r = static_cast<int>(frames.size()) - 1;
  int l = -1;
  double best_parallax = 0.0;
  int best_common = 0;
  int tried = 0, best_inliers = 0;  // pairs that passed both gates, and their best pose
  for (int i = 0; i < r; ++i) {
    double par;
    int common;
    pairParallax(frames[i], frames[r], opt.focal, &par, &common);
    best_parallax = std::max(best_parallax, common >= opt.min_correspondences ? par : 0.0);
    best_common = std::max(best_common, common);
    if (common < opt.min_correspondences || par < opt.min_parallax_px) continue;
    ++tried;
    std::map<int, Eigen::Vector2d> in_i;
    for (size_t j = 0; j < frames[i].ids.size(); ++j) in_i[frames[i].ids[j]] = frames[i].xy[j];
    std::vector<cv::Point2d> pa, pb;
    for (size_t j = 0; j < frames[r].ids.size(); ++j) {
      auto it = in_i.find(frames[r].ids[j]);
      if (it == in_i.end()) continue;
      pa.emplace_back(it->second.x(), it->second.y());
      pb.emplace_back(frames[r].xy[j].x(), frames[r].xy[j].y());
    }
    cv::Mat mask;
    const cv::Mat E = cv::findEssentialMat(pa, pb, 1.0, cv::Point2d(0, 0), cv::RANSAC, 0.999,
                                           opt.ransac_threshold_px / opt.focal, mask);
    if (E.rows != 3 || E.cols != 3) continue;
    cv::Mat Rcv, tcv;
    const int good = cv::recoverPose(E, pa, pb, Rcv, tcv, 1.0, cv::Point2d(0, 0), mask);
    best_inliers = std::max(best_inliers, good);
    if (good < opt.min_inliers) continue;
    cv::cv2eigen(Rcv, *R_rl);
    cv::cv2eigen(tcv, *t_rl);
    l = i;
    break;
  }
  if (l < 0) {
    std::ostringstream ss;
    ss.precision(3);
    if (tried > 0) {
      // The parallax is there but no pose explains it with points in front
      // of both cameras: the camera turned rather than moved (or the tracks
      // are wrong), and a turn gives no baseline to triangulate from.
      ss << "no relative pose: " << tried << " frame pairs have parallax >= " << opt.min_parallax_px
         << " px and >= " << opt.min_correspondences << " correspondences, but at most " << best_inliers
         << " points fit one pose in front of both cameras (min " << opt.min_inliers
         << "); the camera turned more than it moved";
    } else {
      ss << "no frame pair with parallax >= " << opt.min_parallax_px << " px and >= "
         << opt.min_correspondences << " correspondences (best parallax " << best_parallax
         << " px, most common features " << best_common << ")";
    }
    *why_not = ss.str();
  }
  return l;
}

std::map<int, Track> tracksOf(const std::vector<SfmFrame>& frames) {
  std::map<int, Track> tracks;
  for (size_t k = 0; k < frames.size(); ++k)
    for (size_t j = 0; j < frames[k].ids.size(); ++j)
      tracks[frames[k].ids[j]].obs.emplace_back(static_cast<int>(k), frames[k].xy[j]);
  return tracks;
}

// Poses of all frames (world: camera l, unit baseline to r) with the
// features triangulated along the way; false with the reason when PnP
// fails for a frame.
bool registerFrames(int l, int r, const Eigen::Matrix3d& R_rl, const Eigen::Vector3d& t_rl, const SfmOptions& opt,
                    std::map<int, Track>* tracks, std::vector<Pose>* poses_out, std::string* why_not) {
  std::vector<Pose>& poses = *poses_out;
  poses[l].known = true;
  poses[r].known = true;
  poses[r].q = Eigen::Quaterniond(R_rl).normalized();
  poses[r].t = t_rl.normalized();
  const double tri_err = opt.max_reprojection_px / opt.focal;
  triangulateAll(tracks, poses, tri_err);

  // Register the frames between the pair, then the older ones, each from its neighbour's pose.
  for (int k = l + 1; k < r; ++k) {
    if (!registerByPnp(k, poses[k - 1], *tracks, opt, &poses[k])) {
      *why_not = "PnP failed for frame " + std::to_string(k);
      return false;
    }
    triangulateAll(tracks, poses, tri_err);
  }
  for (int k = l - 1; k >= 0; --k) {
    if (!registerByPnp(k, poses[k + 1], *tracks, opt, &poses[k])) {
      *why_not = "PnP failed for frame " + std::to_string(k);
      return false;
    }
    triangulateAll(tracks, poses, tri_err);
  }
  return true;
}

// The points without a large error anywhere, with the sum of their squared
// errors (sq) and their number of observations (kept).
std::map<int, Eigen::Vector3d> consistentPoints(const std::map<int, Track>& tracks, const std::vector<Pose>& poses,
                                                const SfmOptions& opt, double* sq_out, int* kept_out) {
  double sq = 0.0;
  int kept = 0;
  std::map<int, Eigen::Vector3d> pts_l;
  for (const auto& kv : tracks) {
    const Track& tr = kv.second;
    if (!tr.triangulated) continue;
    bool ok = true;
    double s = 0.0;
    for (const auto& o : tr.obs) {
      const Eigen::Vector3d pc = poses[o.first].q * tr.p + poses[o.first].t;
      const double e = pc.z() > 1e-3 ? opt.focal * (pc.head<2>() / pc.z() - o.second).norm() : 1e9;
      ok = ok && e < opt.max_reprojection_px;
      s += e * e;
    }
    if (!ok) continue;
    sq += s;
    kept += static_cast<int>(tr.obs.size());
    pts_l[kv.first] = tr.p;
  }
  *sq_out = sq;
  *kept_out = kept;
  return pts_l;
}

// Poses and points in camera 0 with |p_c0_c(K-1)| = 1 into result (pair,
// poses, points); false when there is no baseline.
bool expressInCamera0(const std::vector<Pose>& poses, const std::map<int, Eigen::Vector3d>& pts_l,
                      SfmResult* result) {
  const int K = static_cast<int>(poses.size());
  const int r = K - 1;
  const Eigen::Quaterniond q_l_c0 = poses[0].q.conjugate();  // camera 0 -> world(l) rotation
  const Eigen::Vector3d p_l_c0 = -(q_l_c0 * poses[0].t);     // camera 0 centre in world(l)
  const Eigen::Quaterniond q_c0_l = q_l_c0.conjugate();
  std::vector<Eigen::Quaterniond> q(K);
  std::vector<Eigen::Vector3d> p(K);
  for (int k = 0; k < K; ++k) {
    const Eigen::Quaterniond q_l_ck = poses[k].q.conjugate();
    const Eigen::Vector3d p_l_ck = -(q_l_ck * poses[k].t);
    q[k] = (q_c0_l * q_l_ck).normalized();
    p[k] = q_c0_l * (p_l_ck - p_l_c0);
  }
  const double scale = p[r].norm();
  if (scale < 1e-9) return false;
  result->q_c0_c = q;
  result->p_c0_c.resize(K);
  for (int k = 0; k < K; ++k) result->p_c0_c[k] = p[k] / scale;
  result->points.clear();
  for (const auto& kv : pts_l) result->points[kv.first] = q_c0_l * (kv.second - p_l_c0) / scale;
  return true;
}

}  // namespace

void pairParallax(const SfmFrame& a, const SfmFrame& b, double focal, double* parallax_px,
                  int* common) {
  std::map<int, Eigen::Vector2d> in_a;
  for (size_t i = 0; i < a.ids.size(); ++i) in_a[a.ids[i]] = a.xy[i];
  double sum = 0.0;
  int n = 0;
  for (size_t i = 0; i < b.ids.size(); ++i) {
    auto it = in_a.find(b.ids[i]);
    if (it == in_a.end()) continue;
    sum += (it->second - b.xy[i]).norm();
    ++n;
  }
  *common = n;
  *parallax_px = n > 0 ? focal * sum / n : 0.0;
}

bool solveSfm(const std::vector<SfmFrame>& frames, const SfmOptions& opt, SfmResult* result,
              std::string* why_not) {
  const int K = static_cast<int>(frames.size());
  auto fail = [&](const std::string& s) {
    if (why_not) *why_not = s;
    return false;
  };
  if (K < 3) return fail("fewer than 3 frames");
  const int r = K - 1;
  std::string why;

  Eigen::Matrix3d R_rl;
  Eigen::Vector3d t_rl;
  const int l = initialPair(frames, opt, &R_rl, &t_rl, &why);
  if (l < 0) return fail(why);

  std::map<int, Track> tracks = tracksOf(frames);
  std::vector<Pose> poses(K);
  if (!registerFrames(l, r, R_rl, t_rl, opt, &tracks, &poses, &why)) return fail(why);
  if (!sfm_internal::bundleAdjust(l, r, opt, &poses, &tracks, &why)) return fail(why);

  // Drop points with a large error anywhere; the rest give the RMS.
  double sq = 0.0;
  int kept = 0;
  const std::map<int, Eigen::Vector3d> pts_l = consistentPoints(tracks, poses, opt, &sq, &kept);
  if (kept == 0) return fail("no feature survives the bundle adjustment");
  const double rms = std::sqrt(sq / kept);
  if (rms > opt.max_final_rms_px) {
    std::ostringstream ss;
    ss << "bundle adjustment RMS " << rms << " px above " << opt.max_final_rms_px;
    return fail(ss.str());
  }

  // Express in camera 0 with |p_c0_c(K-1)| = 1.
  if (!expressInCamera0(poses, pts_l, result)) return fail("degenerate reconstruction (no baseline)");
  result->pair_first = l;
  result->pair_second = r;
  result->rms_px = rms;
  result->inliers = kept;
  return true;
}

}  // namespace td_vio
