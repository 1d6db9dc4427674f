#include "config.h"

#include <cstdlib>
#include <stdexcept>

namespace poolcap::replay {

namespace {

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

[[noreturn]] void bad(const char* var, const std::string& value, const char* expect) {
  throw std::invalid_argument(std::string(var) + "='" + value + "' is not valid: expected " + expect);
}

uint64_t number(const char* var, const std::string& s, const char* expect) {
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos) bad(var, s, expect);
  return std::stoull(s);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  size_t start = 0;
  for (;;) {
    size_t p = s.find(sep, start);
    out.push_back(s.substr(start, p - start));
    if (p == std::string::npos) return out;
    start = p + 1;
  }
}

FrameSet frame_set(const char* var) {
  const char* expect = "at:K[,K...] or every:N (stream frame numbers, 0-based)";
  std::string v = env(var);
  FrameSet fs;
  if (v.empty()) return fs;
  if (v.rfind("every:", 0) == 0) {
    fs.every = number(var, v.substr(6), expect);
    if (!fs.every) bad(var, v, expect);
  } else if (v.rfind("at:", 0) == 0) {
    for (const auto& k : split(v.substr(3), ',')) fs.at.insert(number(var, k, expect));
  } else {
    bad(var, v, expect);
  }
  return fs;
}

}  // namespace

Config Config::from_env() {
  Config c;
  if (!env("POOLCAP_REPLAY_DEVICE").empty()) c.device = env("POOLCAP_REPLAY_DEVICE");
  const std::string prefix = "/dev/video";
  if (c.device.rfind(prefix, 0) != 0)
    bad("POOLCAP_REPLAY_DEVICE", c.device, "/dev/videoN");
  c.minor = unsigned(number("POOLCAP_REPLAY_DEVICE", c.device.substr(prefix.size()), "/dev/videoN"));
  c.file = env("POOLCAP_REPLAY_FILE");
  if (c.file.empty())
    throw std::invalid_argument("POOLCAP_REPLAY_FILE is not set: give the .v4l2rec recording to serve");

  std::string pace = env("POOLCAP_REPLAY_PACE");
  if (pace.empty() || pace == "timestamps") c.pacing = Pacing::Timestamps;
  else if (pace == "unpaced") c.pacing = Pacing::Unpaced;
  else if (pace.rfind("fps:", 0) == 0) {
    c.pacing = Pacing::Fps;
    try {
      c.fps = std::stod(pace.substr(4));
    } catch (...) {
      c.fps = 0;
    }
    if (!(c.fps > 0 && c.fps <= 100000)) bad("POOLCAP_REPLAY_PACE", pace, "timestamps, fps:N or unpaced");
  } else {
    bad("POOLCAP_REPLAY_PACE", pace, "timestamps, fps:N or unpaced");
  }

  std::string clock = env("POOLCAP_REPLAY_CLOCK");
  if (clock.empty() || clock == "rebased") c.clock = Clock::Rebased;
  else if (clock == "recorded") c.clock = Clock::Recorded;
  else if (clock == "delivery") c.clock = Clock::Delivery;
  else bad("POOLCAP_REPLAY_CLOCK", clock, "rebased, recorded or delivery");

  std::string loop = env("POOLCAP_REPLAY_LOOP");
  if (loop == "1" || loop == "yes" || loop == "true") c.loop = true;
  else if (!(loop.empty() || loop == "0" || loop == "no" || loop == "false"))
    bad("POOLCAP_REPLAY_LOOP", loop, "0 or 1");

  c.drop = frame_set("POOLCAP_REPLAY_DROP");
  c.corrupt = frame_set("POOLCAP_REPLAY_CORRUPT");
  std::string stall = env("POOLCAP_REPLAY_STALL");
  if (!stall.empty()) {
    for (const auto& item : split(stall, ',')) {
      auto kv = split(item, ':');
      if (kv.size() != 2) bad("POOLCAP_REPLAY_STALL", stall, "K:MS[,K:MS...]");
      c.stalls.push_back({number("POOLCAP_REPLAY_STALL", kv[0], "K:MS[,K:MS...]"),
                          number("POOLCAP_REPLAY_STALL", kv[1], "K:MS[,K:MS...]")});
    }
  }
  std::string vanish = env("POOLCAP_REPLAY_VANISH_AFTER");
  if (!vanish.empty()) c.vanish_after = int64_t(number("POOLCAP_REPLAY_VANISH_AFTER", vanish, "a frame count"));
  std::string back = env("POOLCAP_REPLAY_RETURN_AFTER_MS");
  if (!back.empty()) c.return_after_ms = int64_t(number("POOLCAP_REPLAY_RETURN_AFTER_MS", back, "milliseconds"));
  c.verbose = env("POOLCAP_REPLAY_VERBOSE") == "1";
  c.drop_log = env("POOLCAP_REPLAY_DROP_LOG");
  return c;
}

}  // namespace poolcap::replay
