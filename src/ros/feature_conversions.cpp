#include "td_vio/ros/feature_conversions.h"

#include <cmath>
#include <string>

namespace td_vio {
namespace ros_adapter {

FeatureFrame::Ptr toFeatureFrame(const TrackedFrame& f, const std_msgs::Header& header) {
  FeatureFrame::Ptr msg(new FeatureFrame);
  msg->header = header;
  msg->restart = f.restart;
  const size_t n = f.size();
  msg->ids.resize(n);
  msg->x.resize(n);
  msg->y.resize(n);
  msg->u.resize(n);
  msg->v.resize(n);
  msg->velocity_x.resize(n);
  msg->velocity_y.resize(n);
  msg->track_len.resize(n);
  for (size_t i = 0; i < n; ++i) {
    msg->ids[i] = static_cast<uint32_t>(f.ids[i]);
    msg->x[i] = f.xy[i].x();
    msg->y[i] = f.xy[i].y();
    msg->u[i] = static_cast<float>(f.uv[i].x());
    msg->v[i] = static_cast<float>(f.uv[i].y());
    msg->velocity_x[i] = f.velocity[i].x();
    msg->velocity_y[i] = f.velocity[i].y();
    msg->track_len[i] = static_cast<uint32_t>(f.track_len[i]);
  }
  return msg;
}

TrackedFrame fromFeatureFrame(const FeatureFrame& msg) {
  const size_t n = msg.ids.size();
  if (msg.x.size() != n || msg.y.size() != n || msg.u.size() != n || msg.v.size() != n ||
      msg.velocity_x.size() != n || msg.velocity_y.size() != n || msg.track_len.size() != n)
    throw std::invalid_argument("FeatureFrame: arrays of different lengths");
  TrackedFrame f;
  f.stamp = msg.header.stamp.toSec();
  f.publish = true;
  f.restart = msg.restart;
  for (size_t i = 0; i < n; ++i) {
    f.ids.push_back(static_cast<int>(msg.ids[i]));
    f.xy.emplace_back(msg.x[i], msg.y[i]);
    f.uv.emplace_back(msg.u[i], msg.v[i]);
    f.velocity.emplace_back(msg.velocity_x[i], msg.velocity_y[i]);
    f.track_len.push_back(static_cast<int>(msg.track_len[i]));
  }
  return f;
}

sensor_msgs::PointCloud::Ptr toPointCloud(const TrackedFrame& f, const std_msgs::Header& header) {
  sensor_msgs::PointCloud::Ptr cloud(new sensor_msgs::PointCloud);
  cloud->header = header;
  cloud->header.frame_id = "world";
  cloud->channels.resize(5);
  for (size_t i = 0; i < f.size(); ++i) {
    if (f.track_len[i] < 2) continue;
    geometry_msgs::Point32 p;
    p.x = static_cast<float>(f.xy[i].x());
    p.y = static_cast<float>(f.xy[i].y());
    p.z = 1.0f;
    cloud->points.push_back(p);
    cloud->channels[0].values.push_back(static_cast<float>(f.ids[i]));
    cloud->channels[1].values.push_back(static_cast<float>(f.uv[i].x()));
    cloud->channels[2].values.push_back(static_cast<float>(f.uv[i].y()));
    cloud->channels[3].values.push_back(static_cast<float>(f.velocity[i].x()));
    cloud->channels[4].values.push_back(static_cast<float>(f.velocity[i].y()));
  }
  return cloud;
}

TrackedFrame fromPointCloud(const sensor_msgs::PointCloud& msg) {
  const size_t n = msg.points.size();
  if (msg.channels.size() < 5)
    throw std::invalid_argument("feature PointCloud has " + std::to_string(msg.channels.size()) +
                                " channels, expected 5 (id, u, v, velocity_x, velocity_y)");
  for (size_t c = 0; c < 5; ++c)
    if (msg.channels[c].values.size() != n)
      throw std::invalid_argument("feature PointCloud channel " + std::to_string(c) + " has " +
                                  std::to_string(msg.channels[c].values.size()) + " values for " +
                                  std::to_string(n) + " points");
  TrackedFrame f;
  f.stamp = msg.header.stamp.toSec();
  f.publish = true;
  for (size_t i = 0; i < n; ++i) {
    const auto& p = msg.points[i];
    const float id = msg.channels[0].values[i];
    const float u = msg.channels[1].values[i], v = msg.channels[2].values[i];
    const float vx = msg.channels[3].values[i], vy = msg.channels[4].values[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !std::isfinite(id) ||
        !std::isfinite(u) || !std::isfinite(v) || !std::isfinite(vx) || !std::isfinite(vy))
      throw std::invalid_argument("feature PointCloud point " + std::to_string(i) + " has a NaN or inf");
    if (!(p.z > 0.0f)) throw std::invalid_argument("feature PointCloud point " + std::to_string(i) + " has z <= 0");
    if (id < 0 || id != std::floor(id))
      throw std::invalid_argument("feature PointCloud point " + std::to_string(i) + " has a bad id");
    f.ids.push_back(static_cast<int>(id));
    f.xy.emplace_back(p.x / p.z, p.y / p.z);
    f.uv.emplace_back(u, v);
    f.velocity.emplace_back(vx, vy);
    f.track_len.push_back(2);  // the layout only carries features seen at least twice
  }
  return f;
}

}  // namespace ros_adapter
}  // namespace td_vio
