#include "td_vio/pipeline/run_summary.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace td_vio {

namespace {

std::string jsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

std::string jsonString(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", c);
      o += buf;
    } else {
      o += c;
    }
  }
  return o + "\"";
}

}  // namespace

void RunSummary::addImage(double stamp) {
  ++images_in_;
  if (std::isnan(first_image_)) first_image_ = last_image_ = stamp;
  last_image_ = std::max(last_image_, stamp);
}

void RunSummary::addOutput(const EstimatorOutput& out) {
  ++estimated_;
  if (std::isnan(first_estimate_delay_) && !std::isnan(first_image_))
    first_estimate_delay_ = out.stamp - first_image_;
  if (!std::isnan(last_estimate_) && out.stamp - last_estimate_ <= kCoverageGap && out.stamp > last_estimate_)
    estimated_span_ += out.stamp - last_estimate_;
  last_estimate_ = out.stamp;
}

void RunSummary::addReset(const std::string& why) { reset_reasons_.push_back(why); }

void RunSummary::endPlay() {
  image_span_total_ += currentImageSpan();
  estimated_span_total_ += estimated_span_;
  first_image_ = last_image_ = last_estimate_ = NAN;
  estimated_span_ = 0.0;
}

double RunSummary::coverage() const {
  const double span = imageSpan();
  return span > 0.0 ? std::min(1.0, estimatedSpan() / span) : 0.0;
}

std::vector<std::pair<std::string, int>> RunSummary::resetReasons() const {
  std::vector<std::pair<std::string, int>> reasons;
  for (const auto& why : reset_reasons_) {
    auto it = std::find_if(reasons.begin(), reasons.end(), [&](const auto& r) { return r.first == why; });
    if (it == reasons.end())
      reasons.emplace_back(why, 1);
    else
      ++it->second;
  }
  return reasons;
}

void RunSummary::set(const std::string& key, double value) {
  extra_.emplace_back(key, jsonNumber(value));
}

void RunSummary::set(const std::string& key, const std::string& value) {
  extra_.emplace_back(key, jsonString(value));
}

std::string RunSummary::json() const {
  std::ostringstream o;
  o << "{\n  \"images_in\": " << images_in_ << ",\n  \"estimated\": " << estimated_
    << ",\n  \"time_to_first_estimate_s\": " << jsonNumber(first_estimate_delay_)
    << ",\n  \"image_span_s\": " << jsonNumber(imageSpan())
    << ",\n  \"estimated_span_s\": " << jsonNumber(estimatedSpan())
    << ",\n  \"coverage\": " << jsonNumber(coverage()) << ",\n  \"resets\": " << resets()
    << ",\n  \"reset_reasons\": [";
  const auto reasons = resetReasons();
  for (size_t i = 0; i < reasons.size(); ++i)
    o << (i ? ", " : "") << "{\"reason\": " << jsonString(reasons[i].first) << ", \"count\": " << reasons[i].second
      << "}";
  o << "]";
  for (const auto& [key, value] : extra_) o << ",\n  " << jsonString(key) << ": " << value;
  o << "\n}\n";
  return o.str();
}

}  // namespace td_vio
