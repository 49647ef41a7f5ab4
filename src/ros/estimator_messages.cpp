#include "td_vio/ros/estimator_messages.h"

#include <boost/make_shared.hpp>

#include <unordered_map>

namespace td_vio {
namespace ros_adapter {

namespace {

geometry_msgs::Point point(const Eigen::Vector3d& p) {
  geometry_msgs::Point m;
  m.x = p.x();
  m.y = p.y();
  m.z = p.z();
  return m;
}

std_msgs::Header worldHeader(double stamp) {
  std_msgs::Header h;
  h.stamp.fromSec(stamp);
  h.frame_id = "world";
  return h;
}

}  // namespace

nav_msgs::Odometry::Ptr toOdometry(double stamp, const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                                   const Eigen::Vector3d& v, const std::string& child_frame) {
  auto m = boost::make_shared<nav_msgs::Odometry>();
  m->header = worldHeader(stamp);
  m->child_frame_id = child_frame;
  m->pose.pose.position = point(p);
  const Eigen::Quaterniond qn = q.normalized();
  m->pose.pose.orientation.w = qn.w();
  m->pose.pose.orientation.x = qn.x();
  m->pose.pose.orientation.y = qn.y();
  m->pose.pose.orientation.z = qn.z();
  m->twist.twist.linear.x = v.x();
  m->twist.twist.linear.y = v.y();
  m->twist.twist.linear.z = v.z();
  return m;
}

visualization_msgs::MarkerArray::Ptr cameraFrustum(double stamp, const Eigen::Vector3d& p_w_c,
                                                   const Eigen::Quaterniond& q_w_c, double size) {
  // Apex at the optical centre, image plane at z = size (camera frame, z forward).
  const double w = size, h = 0.75 * size, z = size;
  const Eigen::Vector3d corners_c[4] = {{-w, -h, z}, {w, -h, z}, {w, h, z}, {-w, h, z}};
  visualization_msgs::Marker m;
  m.header = worldHeader(stamp);
  m.ns = "camera_pose_visual";
  m.id = 0;
  m.type = visualization_msgs::Marker::LINE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = 0.02 * size / 0.4 + 0.005;
  m.color.r = 0.0;
  m.color.g = 1.0;
  m.color.b = 0.0;
  m.color.a = 1.0;
  Eigen::Vector3d corners_w[4];
  for (int i = 0; i < 4; ++i) corners_w[i] = p_w_c + q_w_c * corners_c[i];
  for (int i = 0; i < 4; ++i) {
    m.points.push_back(point(p_w_c));
    m.points.push_back(point(corners_w[i]));
    m.points.push_back(point(corners_w[i]));
    m.points.push_back(point(corners_w[(i + 1) % 4]));
  }
  auto a = boost::make_shared<visualization_msgs::MarkerArray>();
  a->markers.push_back(m);
  return a;
}

visualization_msgs::Marker::Ptr windowPoses(double stamp, const std::vector<WindowFrameState>& window) {
  auto m = boost::make_shared<visualization_msgs::Marker>();
  m->header = worldHeader(stamp);
  m->ns = "key_poses";
  m->id = 0;
  m->type = visualization_msgs::Marker::SPHERE_LIST;
  m->action = visualization_msgs::Marker::ADD;
  m->pose.orientation.w = 1.0;
  m->scale.x = m->scale.y = m->scale.z = 0.05;
  m->color.r = 1.0;
  m->color.a = 1.0;
  for (const WindowFrameState& f : window) m->points.push_back(point(f.p_w_b_corrected));
  return m;
}

sensor_msgs::PointCloud::Ptr landmarkCloud(double stamp, const std::vector<Eigen::Vector3d>& p_w_f) {
  auto c = boost::make_shared<sensor_msgs::PointCloud>();
  c->header = worldHeader(stamp);
  c->points.reserve(p_w_f.size());
  for (const Eigen::Vector3d& p : p_w_f) {
    geometry_msgs::Point32 q;
    q.x = static_cast<float>(p.x());
    q.y = static_cast<float>(p.y());
    q.z = static_cast<float>(p.z());
    c->points.push_back(q);
  }
  return c;
}

sensor_msgs::PointCloud::Ptr keyframePoints(double stamp, const WindowFrameState& frame, const TrackedFrame& tracked,
                                            const std::map<int, Eigen::Vector3d>& landmarks) {
  std::unordered_map<int, size_t> index;
  for (size_t i = 0; i < tracked.size(); ++i) index[tracked.ids[i]] = i;
  auto c = boost::make_shared<sensor_msgs::PointCloud>();
  c->header = worldHeader(stamp);
  for (const auto& [id, xy] : frame.observations) {
    auto l = landmarks.find(id);
    auto t = index.find(id);
    if (l == landmarks.end() || t == index.end()) continue;
    geometry_msgs::Point32 q;
    q.x = static_cast<float>(l->second.x());
    q.y = static_cast<float>(l->second.y());
    q.z = static_cast<float>(l->second.z());
    c->points.push_back(q);
    sensor_msgs::ChannelFloat32 ch;
    const Eigen::Vector2d& uv = tracked.uv[t->second];
    ch.values = {static_cast<float>(xy.x()), static_cast<float>(xy.y()), static_cast<float>(uv.x()),
                 static_cast<float>(uv.y()), static_cast<float>(id)};
    c->channels.push_back(ch);
  }
  return c;
}

TimeOffsetStamped::Ptr toTimeOffset(double image_stamp, double td, double sigma_o) {
  auto m = boost::make_shared<TimeOffsetStamped>();
  m->header = worldHeader(image_stamp);
  m->td = td;
  m->td_sigma = sigma_o;
  return m;
}

}  // namespace ros_adapter
}  // namespace td_vio
