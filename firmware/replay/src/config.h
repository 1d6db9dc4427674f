// Replay configuration, read once from the environment (documented in ../README.md).
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <vector>

namespace poolcap::replay {

enum class Pacing { Timestamps, Fps, Unpaced };
enum class Clock { Rebased, Recorded, Delivery };

// A set of stream frame numbers (0-based count of frames the device produced since the first
// STREAMON, loops included): "at:3,4,9" or "every:N" (frames N-1, 2N-1, ...).
struct FrameSet {
  std::set<uint64_t> at;
  uint64_t every = 0;
  bool contains(uint64_t k) const { return at.count(k) || (every && (k + 1) % every == 0); }
  bool empty() const { return at.empty() && !every; }
};

struct Stall {
  uint64_t after_frame = 0;  // the stall starts after this stream frame was produced
  uint64_t ms = 0;
};

struct Config {
  std::string device = "/dev/video0";  // POOLCAP_REPLAY_DEVICE
  std::string file;                    // POOLCAP_REPLAY_FILE
  Pacing pacing = Pacing::Timestamps;  // POOLCAP_REPLAY_PACE = timestamps | fps:N | unpaced
  double fps = 0;
  Clock clock = Clock::Rebased;        // POOLCAP_REPLAY_CLOCK = rebased | recorded | delivery
  bool loop = false;                   // POOLCAP_REPLAY_LOOP = 0 | 1
  FrameSet drop;                       // POOLCAP_REPLAY_DROP
  FrameSet corrupt;                    // POOLCAP_REPLAY_CORRUPT
  std::vector<Stall> stalls;           // POOLCAP_REPLAY_STALL = K:MS[,K:MS...]
  int64_t vanish_after = -1;           // POOLCAP_REPLAY_VANISH_AFTER = N frames delivered
  int64_t return_after_ms = -1;        // POOLCAP_REPLAY_RETURN_AFTER_MS = MS after vanishing, plugged back in
  bool verbose = false;                // POOLCAP_REPLAY_VERBOSE = 1
  std::string drop_log;                // POOLCAP_REPLAY_DROP_LOG = FILE: one line per frame lost for want of a buffer
  unsigned minor = 0;                  // N of /dev/videoN

  // Throws std::invalid_argument naming the variable and what to write instead.
  static Config from_env();
};

}  // namespace poolcap::replay
