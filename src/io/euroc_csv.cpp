#include "td_vio/io/euroc_csv.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace td_vio {

namespace {

// Parses one comma-separated row of numbers; the first column is integer ns.
std::vector<double> parseRow(const std::string& line, const std::string& path, size_t line_no,
                             size_t columns, long long* stamp_ns) {
  std::vector<double> values;
  std::stringstream ss(line);
  std::string cell;
  size_t col = 0;
  while (std::getline(ss, cell, ',')) {
    const char* begin = cell.c_str();
    char* end = nullptr;
    errno = 0;
    if (col == 0) {
      *stamp_ns = std::strtoll(begin, &end, 10);
    } else {
      values.push_back(std::strtod(begin, &end));
    }
    while (end && (*end == ' ' || *end == '\r')) ++end;
    if (end == begin || errno != 0 || (end && *end != '\0'))
      throw DataError(path + ":" + std::to_string(line_no) + ": column " + std::to_string(col + 1) +
                      " is not a number: '" + cell + "'");
    ++col;
  }
  if (col != columns)
    throw DataError(path + ":" + std::to_string(line_no) + ": expected " + std::to_string(columns) +
                    " columns, found " + std::to_string(col));
  for (double v : values)
    if (!std::isfinite(v))
      throw DataError(path + ":" + std::to_string(line_no) + ": value is NaN or inf");
  return values;
}

template <typename RowFn>
void readRows(const std::string& path, size_t columns, RowFn fn) {
  std::ifstream in(path);
  if (!in) throw DataError(path + ": cannot open");
  std::string line;
  size_t line_no = 0;
  long long last_ns = 0;
  bool first = true;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#' || line == "\r") continue;
    long long ns = 0;
    const std::vector<double> v = parseRow(line, path, line_no, columns, &ns);
    if (!first && ns <= last_ns)
      throw DataError(path + ":" + std::to_string(line_no) + ": timestamp " + std::to_string(ns) +
                      " is not after the previous one " + std::to_string(last_ns));
    first = false;
    last_ns = ns;
    fn(static_cast<double>(ns) * 1e-9, v);
  }
  if (first) throw DataError(path + ": no data rows");
}

}  // namespace

std::vector<ImageEntry> readEurocImageCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DataError(path + ": cannot open");
  const size_t slash = path.find_last_of('/');
  const std::string data_dir = (slash == std::string::npos ? std::string(".") : path.substr(0, slash)) + "/data/";
  std::vector<ImageEntry> out;
  std::string line;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const size_t comma = line.find(',');
    if (comma == std::string::npos)
      throw DataError(path + ":" + std::to_string(line_no) + ": expected 'timestamp,filename'");
    ImageEntry e;
    char* end = nullptr;
    e.stamp_ns = std::strtoll(line.c_str(), &end, 10);
    if (end != line.c_str() + comma)
      throw DataError(path + ":" + std::to_string(line_no) + ": timestamp is not an integer");
    std::string name = line.substr(comma + 1);
    while (!name.empty() && name.front() == ' ') name.erase(name.begin());
    if (name.empty()) throw DataError(path + ":" + std::to_string(line_no) + ": missing filename");
    e.path = data_dir + name;
    if (!out.empty() && e.stamp_ns <= out.back().stamp_ns)
      throw DataError(path + ":" + std::to_string(line_no) + ": timestamp is not after the previous one");
    out.push_back(e);
  }
  if (out.empty()) throw DataError(path + ": no images listed");
  return out;
}

std::vector<ImuSample> readEurocImuCsv(const std::string& path) {
  std::vector<ImuSample> out;
  readRows(path, 7, [&](double t, const std::vector<double>& v) {
    ImuSample s;
    s.t = t;
    s.gyr = Eigen::Vector3d(v[0], v[1], v[2]);
    s.acc = Eigen::Vector3d(v[3], v[4], v[5]);
    out.push_back(s);
  });
  return out;
}

std::vector<GroundTruthState> readEurocGroundTruthCsv(const std::string& path) {
  std::vector<GroundTruthState> out;
  readRows(path, 17, [&](double t, const std::vector<double>& v) {
    GroundTruthState g;
    g.t = t;
    g.x.p_w_b = Eigen::Vector3d(v[0], v[1], v[2]);
    g.x.q_w_b = Eigen::Quaterniond(v[3], v[4], v[5], v[6]).normalized();
    g.x.v_w_b = Eigen::Vector3d(v[7], v[8], v[9]);
    g.x.bg = Eigen::Vector3d(v[10], v[11], v[12]);
    g.x.ba = Eigen::Vector3d(v[13], v[14], v[15]);
    out.push_back(g);
  });
  return out;
}

std::vector<GroundTruthState> readTumTrajectory(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DataError(path + ": cannot open");
  std::vector<GroundTruthState> out;
  std::string line;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    double v[8];
    for (double& x : v)
      if (!(ss >> x)) throw DataError(path + ":" + std::to_string(line_no) + ": expected 't x y z qx qy qz qw'");
    for (double x : v)
      if (!std::isfinite(x)) throw DataError(path + ":" + std::to_string(line_no) + ": value is NaN or inf");
    GroundTruthState g;
    g.t = v[0];
    g.x.p_w_b = Eigen::Vector3d(v[1], v[2], v[3]);
    g.x.q_w_b = Eigen::Quaterniond(v[7], v[4], v[5], v[6]).normalized();
    if (!out.empty() && g.t <= out.back().t)
      throw DataError(path + ":" + std::to_string(line_no) + ": time is not after the previous one");
    out.push_back(g);
  }
  if (out.size() < 2) throw DataError(path + ": fewer than 2 poses");
  for (size_t i = 0; i < out.size(); ++i) {
    const size_t a = i == 0 ? 0 : i - 1, b = std::min(out.size() - 1, i + 1);
    out[i].x.v_w_b = (out[b].x.p_w_b - out[a].x.p_w_b) / (out[b].t - out[a].t);
  }
  return out;
}

std::vector<SimulatedFrameTime> readSimulatorTdCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw DataError(path + ": cannot open");
  std::vector<SimulatedFrameTime> out;
  std::string line;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    long long frame;
    char c1, c2, c3, c4;
    SimulatedFrameTime f;
    std::istringstream ss(line);
    if (!(ss >> frame >> c1 >> f.stamp_ns >> c2 >> f.first_row_ns >> c3 >> f.mid_row_ns >> c4 >> f.td))
      throw DataError(path + ":" + std::to_string(line_no) + ": expected 'frame,stamp_ns,t_first_row_ns,t_mid_row_ns,td_s'");
    out.push_back(f);
  }
  return out;
}

bool interpolateGroundTruth(const std::vector<GroundTruthState>& gt, double t, NavState* x) {
  auto hi = std::lower_bound(gt.begin(), gt.end(), t, [](const GroundTruthState& g, double v) { return g.t < v; });
  if (hi == gt.end()) return false;
  if (hi->t == t) {
    *x = hi->x;
    return true;
  }
  if (hi == gt.begin()) return false;
  const GroundTruthState& a = *(hi - 1);
  const GroundTruthState& b = *hi;
  const double s = (t - a.t) / (b.t - a.t);
  x->p_w_b = a.x.p_w_b + s * (b.x.p_w_b - a.x.p_w_b);
  x->v_w_b = a.x.v_w_b + s * (b.x.v_w_b - a.x.v_w_b);
  x->q_w_b = a.x.q_w_b.slerp(s, b.x.q_w_b);
  x->ba = a.x.ba + s * (b.x.ba - a.x.ba);
  x->bg = a.x.bg + s * (b.x.bg - a.x.bg);
  return true;
}

}  // namespace td_vio
