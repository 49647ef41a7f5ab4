#include "td_vio/ros/initial_state_conversions.h"

#include "td_vio/ros/bag_topic.h"
#include "td_vio/ros/feature_conversions.h"

#include <sensor_msgs/PointCloud.h>

#include <cmath>
#include <stdexcept>

namespace td_vio {
namespace ros_adapter {

namespace {

template <typename V>
void put3(std::vector<double>* a, const V& v) {
  a->push_back(v.x()), a->push_back(v.y()), a->push_back(v.z());
}

Eigen::Vector3d get3(const std::vector<double>& a, size_t i) {
  return Eigen::Vector3d(a[3 * i], a[3 * i + 1], a[3 * i + 2]);
}

void checkSize(const char* field, size_t got, size_t want) {
  if (got != want)
    throw std::invalid_argument(std::string("InitialStateMsg: ") + field + " has " + std::to_string(got) +
                                " values, expected " + std::to_string(want));
}

void checkFinite(const char* field, const std::vector<double>& a) {
  for (double x : a)
    if (!std::isfinite(x)) throw std::invalid_argument(std::string("InitialStateMsg: non-finite value in ") + field);
}

}  // namespace

InitialStateMsg::Ptr toInitialStateMsg(const InitialState& s, const std_msgs::Header& header) {
  InitialStateMsg::Ptr m(new InitialStateMsg);
  m->header = header;
  m->td = s.td;
  m->td_sigma = s.td_sigma;
  m->stamps = s.stamps;
  for (const NavState& x : s.states) {
    put3(&m->p_w_b, x.p_w_b);
    put3(&m->v_w_b, x.v_w_b);
    const Eigen::Quaterniond q = x.q_w_b.normalized();
    m->q_w_b.push_back(q.x()), m->q_w_b.push_back(q.y()), m->q_w_b.push_back(q.z()), m->q_w_b.push_back(q.w());
    put3(&m->ba, x.ba);
    put3(&m->bg, x.bg);
  }
  for (int i = 0; i < 3; ++i) m->g_w[i] = s.g_w(i), m->p_b_c[i] = s.p_b_c(i);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m->R_b_c[3 * r + c] = s.R_b_c(r, c);
  for (const auto& kv : s.p_w_f) {
    m->landmark_ids.push_back(static_cast<uint32_t>(kv.first));
    put3(&m->p_w_f, kv.second);
  }
  m->scale = s.scale;
  m->at_rest = s.at_rest;
  m->bg_sigma = s.bg_sigma;
  return m;
}

InitialState fromInitialStateMsg(const InitialStateMsg& m) {
  const size_t n = m.stamps.size();
  checkSize("p_w_b", m.p_w_b.size(), 3 * n);
  checkSize("v_w_b", m.v_w_b.size(), 3 * n);
  checkSize("q_w_b", m.q_w_b.size(), 4 * n);
  checkSize("ba", m.ba.size(), 3 * n);
  checkSize("bg", m.bg.size(), 3 * n);
  checkSize("p_w_f", m.p_w_f.size(), 3 * m.landmark_ids.size());
  for (const auto* f : {&m.stamps, &m.p_w_b, &m.v_w_b, &m.q_w_b, &m.ba, &m.bg, &m.p_w_f}) checkFinite("arrays", *f);
  if (!std::isfinite(m.td) || !std::isfinite(m.scale)) throw std::invalid_argument("InitialStateMsg: non-finite td or scale");
  if (!(m.td_sigma > 0.0) || !std::isfinite(m.td_sigma))
    throw std::invalid_argument("InitialStateMsg: td_sigma must be positive and finite");
  if (!(m.bg_sigma >= 0.0) || !std::isfinite(m.bg_sigma))
    throw std::invalid_argument("InitialStateMsg: bg_sigma must be finite and >= 0");
  InitialState s;
  s.bg_sigma = m.bg_sigma;
  s.td = m.td;
  s.td_sigma = m.td_sigma;
  s.at_rest = m.at_rest;
  s.stamps = m.stamps;
  s.states.resize(n);
  for (size_t k = 0; k < n; ++k) {
    NavState& x = s.states[k];
    x.p_w_b = get3(m.p_w_b, k);
    x.v_w_b = get3(m.v_w_b, k);
    x.q_w_b = Eigen::Quaterniond(m.q_w_b[4 * k + 3], m.q_w_b[4 * k], m.q_w_b[4 * k + 1], m.q_w_b[4 * k + 2]);
    if (std::abs(x.q_w_b.norm() - 1.0) > 1e-6) throw std::invalid_argument("InitialStateMsg: q_w_b not unit");
    x.q_w_b.normalize();
    x.ba = get3(m.ba, k);
    x.bg = get3(m.bg, k);
  }
  for (int i = 0; i < 3; ++i) s.g_w(i) = m.g_w[i], s.p_b_c(i) = m.p_b_c[i];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) s.R_b_c(r, c) = m.R_b_c[3 * r + c];
  for (size_t i = 0; i < m.landmark_ids.size(); ++i) s.p_w_f[static_cast<int>(m.landmark_ids[i])] = get3(m.p_w_f, i);
  s.scale = m.scale;
  return s;
}

std::vector<TrackedFrame> readFeaturesFromBag(const std::string& bag_path, const std::string& topic) {
  return readTopicFromBag<sensor_msgs::PointCloud>(bag_path, topic, [](const sensor_msgs::PointCloud& m) {
    TrackedFrame f = fromPointCloud(m);
    f.publish = true;
    return f;
  });
}

}  // namespace ros_adapter
}  // namespace td_vio
