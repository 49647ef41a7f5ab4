#pragma once
// Estimator output -> the messages VINS-Mono's estimator publishes (odometry,
// camera frustum, window poses, landmark clouds, the keyframe handed to a pose
// graph). Pure functions; the estimator nodelet only publishes them.

#include "td_vio/TimeOffsetStamped.h"
#include "td_vio/estimator/estimator.h"
#include "td_vio/frontend/feature_tracker.h"

#include <nav_msgs/Odometry.h>
#include <sensor_msgs/PointCloud.h>
#include <visualization_msgs/Marker.h>
#include <visualization_msgs/MarkerArray.h>

#include <Eigen/Geometry>

#include <map>
#include <string>
#include <vector>

namespace td_vio {
namespace ros_adapter {

// Pose of `child` in "world" with the world-frame velocity in twist.linear.
nav_msgs::Odometry::Ptr toOdometry(double stamp, const Eigen::Vector3d& p, const Eigen::Quaterniond& q,
                                   const Eigen::Vector3d& v, const std::string& child_frame);

// Camera frustum as one LINE_LIST marker (VINS-Mono's camera_pose_visual).
visualization_msgs::MarkerArray::Ptr cameraFrustum(double stamp, const Eigen::Vector3d& p_w_c,
                                                   const Eigen::Quaterniond& q_w_c, double size);

// Window frames at their corrected times as a SPHERE_LIST (key_poses).
visualization_msgs::Marker::Ptr windowPoses(double stamp, const std::vector<WindowFrameState>& window);

// Points in "world", no channels (point_cloud, history_cloud).
sensor_msgs::PointCloud::Ptr landmarkCloud(double stamp, const std::vector<Eigen::Vector3d>& p_w_f);

// VINS-Mono's keyframe_point: the frame's triangulated landmarks in world,
// per point one channel [x_norm, y_norm, u, v, feature_id]. Pixels from the
// tracked frame of the same stamp (landmarks without one are left out).
sensor_msgs::PointCloud::Ptr keyframePoints(double stamp, const WindowFrameState& frame, const TrackedFrame& tracked,
                                            const std::map<int, Eigen::Vector3d>& landmarks);

TimeOffsetStamped::Ptr toTimeOffset(double image_stamp, double td, double sigma_o);

}  // namespace ros_adapter
}  // namespace td_vio
