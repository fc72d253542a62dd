#include "output_thread.h"

#include <algorithm>

namespace mass_spring_sim {
namespace ros_layer {

void OutputThread::start(StatePublisher* state, ros::Publisher* markers) {
  stop();
  state_pub_ = state;
  markers_pub_ = markers;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = false;
    state_head_ = state_count_ = frame_head_ = frame_count_ = 0;
  }
  thread_ = std::thread([this] { work(); });
}

void OutputThread::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  slot_free_.notify_all();
  if (thread_.joinable()) thread_.join();
}

StateSnapshot& OutputThread::state_slot() {
  std::unique_lock<std::mutex> lock(mutex_);
  slot_free_.wait(lock, [this] { return state_count_ < kStateSlots || stop_; });
  // After stop() the slot past the ring is still the loop's alone: nothing publishes it.
  return states_[(state_head_ + std::min(state_count_, kStateSlots - 1)) % kStateSlots];
}

void OutputThread::queue_state(const ros::Time& stamp) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stop_ || state_count_ >= kStateSlots) return;
    state_stamps_[(state_head_ + state_count_) % kStateSlots] = stamp;
    ++state_count_;
  }
  wake_.notify_one();
}

MarkerFrame* OutputThread::marker_slot() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (stop_) return nullptr;
  if (frame_count_ >= kMarkerSlots) {
    ++skipped_frames_;
    return nullptr;
  }
  return &frames_[(frame_head_ + frame_count_) % kMarkerSlots];
}

void OutputThread::queue_markers() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stop_ || frame_count_ >= kMarkerSlots) return;
    ++frame_count_;
  }
  wake_.notify_one();
}

std::int64_t OutputThread::skipped_marker_frames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return skipped_frames_;
}

std::int64_t OutputThread::published_states() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return published_states_;
}

std::int64_t OutputThread::published_state_bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return state_bytes_;
}

std::int64_t OutputThread::published_marker_bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return marker_bytes_;
}

std::int64_t OutputThread::published_marker_frames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return published_frames_;
}

void OutputThread::work() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    wake_.wait(lock, [this] { return stop_ || state_count_ > 0 || frame_count_ > 0; });
    if (stop_) return;
    // States first: they are small and must not wait behind a big marker array for long.
    if (state_count_ > 0) {
      const int k = state_head_;
      lock.unlock();  // the slot is ours until it leaves the ring
      const std::uint32_t bytes = state_pub_->publish(states_[k], state_stamps_[k]);
      lock.lock();
      state_bytes_ += bytes;
      state_head_ = (state_head_ + 1) % kStateSlots;
      --state_count_;
      ++published_states_;
      slot_free_.notify_one();
      continue;
    }
    MarkerFrame& f = frames_[frame_head_];
    lock.unlock();
    f.builder->build(f.input, f.frame_id, f.stamp, f.delete_all_first, f.out);
    f.out.markers.insert(f.out.markers.end(), f.extra.markers.begin(), f.extra.markers.end());
    markers_pub_->publish(f.out);
    const std::uint32_t bytes = ros::serialization::serializationLength(f.out);
    lock.lock();
    marker_bytes_ += bytes;
    frame_head_ = (frame_head_ + 1) % kMarkerSlots;
    --frame_count_;
    ++published_frames_;
  }
}

}  // namespace ros_layer
}  // namespace mass_spring_sim
