// The store thread: owns the open SessionWriter, commits on its timer, watches the free-space
// reserve. Everything reaches it through one ordered queue from the engine thread, so a session's
// frames, events and close arrive in the order they happened.
#pragma once

#include <atomic>
#include <functional>
#include <mutex>
#include <thread>

#include "inbox.h"
#include "items.h"

namespace poolcap::daemon {

struct RecorderStatus {
  std::string session;          // current session name, "" when none
  uint64_t frames = 0;          // committed in the current session
  uint64_t mask_bytes = 0;
  double last_commit_ms = 0, max_commit_ms = 0;
  uint64_t free_bytes = 0;
  uint64_t sessions_closed = 0;
  std::string last_error;
};

class Recorder {
 public:
  Recorder(std::string root, store::Options options, std::function<void(Reply&&)> reply,
           std::function<void(EngineCommand&&)> to_engine);
  ~Recorder();
  void start();
  void stop();  // closes an open session first
  // Per-frame items wait for the store thread's next 10 ms poll (one wake-up for a batch, not
  // two per frame); everything else (open, close, events) wakes it at once.
  void push(StoreItem&& item) {
    const bool per_frame = item.kind == StoreItem::Kind::Frame ||
                           item.kind == StoreItem::Kind::MaskUpdate ||
                           item.kind == StoreItem::Kind::DeleteFrame;
    inbox_.push(std::move(item), !per_frame);
  }
  size_t backlog() const { return inbox_.size(); }
  RecorderStatus status() const;
  int64_t cpu_ns() const { return cpu_ns_; }
  int64_t heartbeat_ns() const { return heartbeat_ns_; }
  uint64_t free_bytes() const;

 private:
  void run();
  void handle(StoreItem& it);
  void close_session(const std::string& reason, uint64_t request);
  void fail(const std::string& what);
  void retry_unclosed();

  std::string root_;
  store::Options opt_;
  std::function<void(Reply&&)> reply_;
  std::function<void(EngineCommand&&)> to_engine_;
  Inbox<StoreItem> inbox_;
  std::unique_ptr<store::SessionWriter> writer_;
  bool stop_requested_ = false;  // asked the engine to stop this session already
  bool low_latched_ = false;     // stopped for disk_low: starts need 1.5x the reserve (no flapping)
  bool unclosed_ = false;        // a session could not be closed (disk full): retry its recovery
  int64_t last_recovery_try_ = 0;
  std::atomic<bool> running_{false};
  std::thread thread_;
  mutable std::mutex status_mutex_;
  RecorderStatus status_;
  std::atomic<int64_t> cpu_ns_{0}, heartbeat_ns_{0};
};

}  // namespace poolcap::daemon
