#include "td_vio/io/trajectory_writer.h"

#include <opencv2/core/eigen.hpp>
#include <opencv2/core/persistence.hpp>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <stdexcept>
#include <system_error>

namespace td_vio {

double residentMemoryMb() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return NAN;
  return pages_resident * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

namespace {

void open(std::ofstream* f, const std::string& path) {
  f->open(path, std::ios::out | std::ios::trunc);
  if (!*f) throw std::runtime_error("cannot write " + path);
}

}  // namespace

TrajectoryWriter::TrajectoryWriter(const std::string& dir) : dir_(dir.empty() ? "." : dir) {
  // "~/output/" as in the sample YAMLs: the user's home, as a shell would read it.
  const char* home = std::getenv("HOME");
  if (dir_[0] == '~' && (dir_.size() == 1 || dir_[1] == '/') && home) dir_ = home + dir_.substr(1);
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw std::runtime_error("cannot create output directory " + dir_ + ": " + ec.message());
  open(&vins_, dir_ + "/vins_result_no_loop.csv");
  open(&tum_, dir_ + "/trajectory.tum");
  open(&td_bias_, dir_ + "/td_bias.csv");
  open(&timing_, dir_ + "/timing.csv");
  tum_ << "# timestamp(s) tx ty tz qx qy qz qw  (td_vio: body pose at the corrected image time t_k + td_k)\n";
  td_bias_ << "#stamp_s,t_corrected_s,td_s,bax,bay,baz,bgx,bgy,bgz,keyframe\n";
  timing_ << "#stamp_s,solve_ms,marginalization_ms,iterations,landmarks,evaluation_ms,linear_solver_ms,rss_mb,"
             "imu_buffered,frames_queued\n";
  tum_.flush();
  td_bias_.flush();
  timing_.flush();
}

void TrajectoryWriter::write(const EstimatorOutput& o, const RunHealth& health) {
  const Eigen::Quaterniond& q = o.q_w_b_corrected;
  const Eigen::Vector3d& p = o.p_w_b_corrected;
  const Eigen::Vector3d& v = o.v_w_b_corrected;
  // VINS-Mono's layout: t_ns without decimals, 5 decimals, trailing comma.
  vins_ << std::fixed << std::setprecision(0) << o.t_corrected * 1e9 << "," << std::setprecision(5) << p.x() << ","
        << p.y() << "," << p.z() << "," << q.w() << "," << q.x() << "," << q.y() << "," << q.z() << "," << v.x()
        << "," << v.y() << "," << v.z() << "," << "\n";
  tum_ << std::fixed << std::setprecision(9) << o.t_corrected << " " << p.x() << " " << p.y() << " " << p.z() << " "
       << q.x() << " " << q.y() << " " << q.z() << " " << q.w() << "\n";
  td_bias_ << std::fixed << std::setprecision(9) << o.stamp << "," << o.t_corrected << "," << o.td << ","
           << o.state.ba.x() << "," << o.state.ba.y() << "," << o.state.ba.z() << "," << o.state.bg.x() << ","
           << o.state.bg.y() << "," << o.state.bg.z() << "," << o.keyframe << "\n";
  timing_ << std::fixed << std::setprecision(9) << o.stamp << "," << std::setprecision(3) << o.solve_ms << ","
          << o.marginalization_ms << "," << o.iterations << "," << o.landmarks << "," << o.evaluation_ms << ","
          << o.linear_solver_ms << "," << std::setprecision(1) << residentMemoryMb() << "," << health.imu_buffered
          << "," << health.frames_queued << "\n";
  vins_.flush();
  tum_.flush();
  td_bias_.flush();
  timing_.flush();
  if (!vins_ || !tum_ || !td_bias_ || !timing_) throw std::runtime_error("writing to " + dir_ + " failed");
}

void TrajectoryWriter::writeExtrinsic(const EstimatorOutput& o) const {
  const std::string path = dir_ + "/extrinsic_parameter.csv";
  cv::FileStorage fs(path, cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw std::runtime_error("cannot write " + path);
  cv::Mat R, t;
  cv::eigen2cv(o.R_b_c, R);
  cv::eigen2cv(o.p_b_c, t);
  fs << "extrinsicRotation" << R << "extrinsicTranslation" << t;
}

}  // namespace td_vio
