// The node's output thread: serialises and publishes ~state and builds and publishes ~markers,
// so that the loop thread (node.h) keeps its core for the physics. On the 64^2 cloth the marker
// array (60 000 points, 2.3 MB at 30 Hz) cost about twice the physics when the loop built it.
//
// Hand-off: the loop thread copies what an output needs out of the World (StateSnapshot,
// MarkerInput) into a free slot and queues it; the output thread reads only slots, never the
// World, so the World still has one thread (the loop's). The slots are allocated once and reused
// (no allocation per message once sized).
//   ~state    a slot is always found: with every slot queued the loop waits for the output
//             thread, so no state is dropped and seq has no gaps.
//   ~markers  a frame is skipped (counted) while the previous one is still being built: rviz
//             wants the latest picture, not every one.
// roscpp's Publisher::publish is thread-safe; the publishers are only used here once queued.
#pragma once

#include <ros/publisher.h>
#include <ros/time.h>
#include <visualization_msgs/MarkerArray.h>

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "markers.h"
#include "snapshot.h"
#include "state_message.h"

namespace mass_spring_sim {
namespace ros_layer {

// One marker array to build: its input and everything build() and the publisher need. The
// builder is shared, so that a new scene (a new builder) never pulls it from under a build.
struct MarkerFrame {
  std::shared_ptr<const MarkerBuilder> builder;
  MarkerInput input;
  std::string frame_id;
  ros::Time stamp;
  bool delete_all_first = false;
  visualization_msgs::MarkerArray extra;  // appended as they are (the obstacles)
  visualization_msgs::MarkerArray out;    // built here, kept for its capacity
};

class OutputThread {
 public:
  OutputThread() = default;
  ~OutputThread() { stop(); }
  OutputThread(const OutputThread&) = delete;
  OutputThread& operator=(const OutputThread&) = delete;

  // Starts the thread; `state` and `markers` must outlive stop().
  void start(StatePublisher* state, ros::Publisher* markers);
  // Finishes the message being published, drops what is still queued, joins. Idempotent.
  void stop();

  // Loop thread. A state slot to fill (waits while every slot is queued), then queue it.
  StateSnapshot& state_slot();
  void queue_state(const ros::Time& stamp);
  // Loop thread. A marker frame to fill, or nullptr while the previous frame is being built
  // (counted in skipped_marker_frames); then queue it.
  MarkerFrame* marker_slot();
  void queue_markers();

  std::int64_t skipped_marker_frames() const;
  std::int64_t published_states() const;
  std::int64_t published_marker_frames() const;
  // Serialised bytes published so far: states, marker arrays.
  std::int64_t published_state_bytes() const;
  std::int64_t published_marker_bytes() const;

 private:
  static constexpr int kStateSlots = 3;   // one being published, one queued, one being filled
  static constexpr int kMarkerSlots = 2;  // one being built, one being filled
  void work();

  StatePublisher* state_pub_ = nullptr;
  ros::Publisher* markers_pub_ = nullptr;
  mutable std::mutex mutex_;
  std::condition_variable wake_;       // the output thread: something queued, or stop
  std::condition_variable slot_free_;  // the loop thread: a state slot was published
  bool stop_ = false;
  std::thread thread_;
  // Rings: slots [head, head + count) are queued in order (head is being published).
  StateSnapshot states_[kStateSlots];
  ros::Time state_stamps_[kStateSlots];
  int state_head_ = 0, state_count_ = 0;
  MarkerFrame frames_[kMarkerSlots];
  int frame_head_ = 0, frame_count_ = 0;
  std::int64_t skipped_frames_ = 0, published_states_ = 0, published_frames_ = 0;
  std::int64_t state_bytes_ = 0, marker_bytes_ = 0;
};

}  // namespace ros_layer
}  // namespace mass_spring_sim
