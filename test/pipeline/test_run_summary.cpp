// RunSummary: time to first estimate, coverage with holes (a reset, a gap),
// resets counted by reason, several plays, and its JSON.
#include "td_vio/pipeline/run_summary.h"

#include <gtest/gtest.h>

using namespace td_vio;

namespace {

EstimatorOutput at(double stamp) {
  EstimatorOutput o;
  o.stamp = stamp;
  return o;
}

}  // namespace

TEST(RunSummary, NothingEstimated) {
  RunSummary s;
  for (int i = 0; i < 20; ++i) s.addImage(100.0 + 0.05 * i);
  EXPECT_TRUE(std::isnan(s.timeToFirstEstimate()));
  EXPECT_EQ(s.coverage(), 0.0);
  EXPECT_NEAR(s.imageSpan(), 0.95, 1e-9);
  EXPECT_NE(s.json().find("\"time_to_first_estimate_s\": null"), std::string::npos) << s.json();
}

TEST(RunSummary, FirstEstimateAndCoverageWithAHole) {
  RunSummary s;
  // 10 s of images at 20 Hz; estimates from 2 s to 5 s, a reset, again from 6 s to the end.
  for (int i = 0; i <= 200; ++i) {
    const double t = 0.05 * i;
    s.addImage(t);
    if ((t >= 2.0 - 1e-9 && t <= 5.0 + 1e-9) || t >= 6.0 - 1e-9) s.addOutput(at(t));
    if (i == 100) s.addReset("position jumped");
  }
  s.addReset("position jumped");
  s.addReset("solver failed");
  EXPECT_NEAR(s.timeToFirstEstimate(), 2.0, 1e-9);
  EXPECT_NEAR(s.estimatedSpan(), 3.0 + 4.0, 1e-9);  // the 1 s hole is not counted
  EXPECT_NEAR(s.coverage(), 0.7, 1e-9);
  EXPECT_EQ(s.resets(), 3);
  const auto reasons = s.resetReasons();
  ASSERT_EQ(reasons.size(), 2u);
  EXPECT_EQ(reasons[0].first, "position jumped");
  EXPECT_EQ(reasons[0].second, 2);
  EXPECT_EQ(reasons[1].second, 1);
  s.set("ate_m", 0.0123);
  s.set("waiting_reason", std::string("say \"why\"\n"));
  const std::string j = s.json();
  EXPECT_NE(j.find("\"coverage\": 0.7"), std::string::npos) << j;
  EXPECT_NE(j.find("{\"reason\": \"position jumped\", \"count\": 2}"), std::string::npos) << j;
  EXPECT_NE(j.find("\"ate_m\": 0.0123"), std::string::npos) << j;
  EXPECT_NE(j.find("\"waiting_reason\": \"say \\\"why\\\"\\u000a\""), std::string::npos) << j;
}

TEST(RunSummary, PlaysAddUp) {
  RunSummary s;
  for (int play = 0; play < 2; ++play) {
    for (int i = 0; i <= 100; ++i) {  // 5 s, estimated from 1 s
      s.addImage(50.0 + 0.05 * i);
      if (i >= 20) s.addOutput(at(50.0 + 0.05 * i));
    }
    s.endPlay();
  }
  EXPECT_NEAR(s.imageSpan(), 10.0, 1e-9);
  EXPECT_NEAR(s.estimatedSpan(), 8.0, 1e-9);
  EXPECT_NEAR(s.timeToFirstEstimate(), 1.0, 1e-9);  // of the first play
  EXPECT_EQ(s.estimated(), 162);
}
