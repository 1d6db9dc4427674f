// A multi-producer, single-consumer queue with a wake-up timeout. Producers never block.
// push(v, false) queues without waking the consumer: for items that may wait for its next
// wake-up or timeout (per-frame traffic on a consumer that polls anyway), which saves a futex
// wake and a context switch per item.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>

namespace poolcap::daemon {

template <class T>
class Inbox {
 public:
  void push(T v, bool wake = true) {
    {
      std::lock_guard<std::mutex> l(m_);
      q_.push_back(std::move(v));
    }
    if (wake) cv_.notify_one();
  }
  // Waits at most timeout for an item.
  std::optional<T> pop(std::chrono::microseconds timeout) {
    std::unique_lock<std::mutex> l(m_);
    if (q_.empty()) cv_.wait_for(l, timeout, [&] { return !q_.empty(); });
    if (q_.empty()) return std::nullopt;
    T v = std::move(q_.front());
    q_.pop_front();
    return v;
  }
  size_t size() const {
    std::lock_guard<std::mutex> l(m_);
    return q_.size();
  }

 private:
  mutable std::mutex m_;
  std::condition_variable cv_;
  std::deque<T> q_;
};

}  // namespace poolcap::daemon
