#pragma once
// td_vio_run's input side: the bag and the topics it reads, and the reader
// thread that puts the messages, in bag order, into a bounded queue for the
// estimator thread (images tracked on the way, bad messages marked with why).

#include "td_vio/frontend/feature_tracker.h"
#include "td_vio/imu/imu_types.h"
#include "td_vio/io/euroc_csv.h"
#include "td_vio/pipeline/run_options.h"

#include <rosbag/bag.h>

#include <cmath>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <mutex>
#include <string>
#include <vector>

namespace td_vio {

// One input for the estimator thread, in bag order.
struct Input {
  enum Kind { kImu, kFrame, kFeatures, kBadImage, kBadFeatures, kEndOfPlay, kEnd };
  Kind kind = kEnd;
  ImuSample imu;
  TrackedFrame frame;
  double stamp = NAN;  // of a frame or of a dropped message
  std::string error;   // why it was dropped
};

// Bounded queue between the reader/tracker thread and the estimator thread.
class InputQueue {
 public:
  explicit InputQueue(size_t capacity) : capacity_(capacity) {}
  // Blocks while full; false once closed (the consumer gave up).
  bool push(Input in);
  Input pop();
  void close();

 private:
  size_t capacity_;
  std::mutex mutex_;
  std::condition_variable not_full_, not_empty_;
  std::deque<Input> queue_;
  bool closed_ = false;
};

// The bag and the topics the run reads from it.
struct BagInput {
  rosbag::Bag bag;
  std::string path, imu_topic, frame_topic;
  bool use_features = false;  // frame_topic carries PointCloud features, not images
  size_t imu_messages = 0, frame_messages = 0;
};

// Images or features (features with --features or when the bag has no
// images); throws naming the bag when a topic is empty.
void chooseTopics(const RunOptions& run, const std::string& imu_topic, const std::string& image_topic,
                  BagInput* in);

// Ground truth: TUM, or EuRoC csv by its ending.
std::vector<GroundTruthState> readGroundTruth(const std::string& path);

// Ground truth rotated z-up from the bag's IMU when its frame is not
// gravity-aligned (ground_truth_gravity.h).
void alignGroundTruthWithGravity(rosbag::Bag& bag, const std::string& imu_topic, std::vector<GroundTruthState>* gt);

// Every play of the bag into `inputs`, each ended by kEndOfPlay, then kEnd.
// An error (a wrong message type) ends it early, kept in *error.
void readBag(const BagInput& in, const std::string& config_path, int plays, InputQueue* inputs,
             std::exception_ptr* error);

}  // namespace td_vio
