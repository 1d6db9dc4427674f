// poolcap capture: one frame interface over V4L2 (UVC, mmap streaming) and libcamera (CSI).
//
// Shared by poolcapd and poolcap-v4l2rec so that the recorder records exactly what the daemon sees.
// Conventions (after libcamera's `cam`): functions return 0 or a negative errno, last_error() says
// which ioctl failed and why, next() never blocks longer than its timeout.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace poolcap {

// What the user asked for. Controls left at -1 stay with the camera's automatic mode.
struct CaptureSettings {
  std::string device = "/dev/video0";
  std::string fourcc = "MJPG";  // "MJPG" or "YUYV"
  uint32_t width = 1280;
  uint32_t height = 720;
  double fps = 120.0;
  unsigned buffers = 0;       // buffers queued to the driver; 0: queue_buffers() from the frame rate
  int exposure_us = -1;       // manual shutter in µs (-1: auto). Short shutters stop motion blur.
  int gain = -1;              // manual analogue gain in the camera's units (-1: auto)
  int white_balance_k = -1;   // manual white balance in kelvin (-1: auto)
};

// How much the capture thread may be late before the driver drops a frame: the queued buffers'
// worth of time. A count fixed for 30 fps gives 120 fps a quarter of the slack; on a loaded board
// the thread is descheduled for tens of ms at a time, and make bench-capture measured stalls of the
// whole development machine of 80-218 ms (125 ms of buffers lost frames in the longest), so the
// default is set in time: 250 ms of frames, 4..32 buffers (VIDEO_MAX_FRAME and uvcvideo's limit
// are 32). At 120 fps that is 30 buffers, about 55 MB of 1280x720 MJPEG buffers (uvcvideo sizes
// each at width x height x 2); at 60 fps 15.
constexpr double kQueueSeconds = 0.25;
inline unsigned queue_buffers(const CaptureSettings& s) {
  if (s.buffers) return s.buffers < 2 ? 2u : s.buffers;
  const double n = s.fps * kQueueSeconds;
  const unsigned want = n >= 32 ? 32u : unsigned(n + 0.999);
  return want < 4 ? 4u : want;
}

// What the driver agreed to (it may differ from the settings; the caller decides if that is fatal).
struct StreamFormat {
  std::string fourcc;
  uint32_t width = 0, height = 0, bytesperline = 0, sizeimage = 0;
  uint32_t interval_num = 0, interval_den = 0;  // frame interval in seconds, as V4L2 gives it
  std::string card, driver, bus_info;
  double fps() const { return interval_num ? double(interval_den) / interval_num : 0.0; }
};

// One buffer as the driver delivered it. The payload is a copy: the driver buffer is requeued
// before next() returns, so the capture loop never waits on whoever holds the frame.
struct CapturedFrame {
  uint32_t sequence = 0;      // driver sequence number (gaps = drops)
  int64_t timestamp_ns = 0;   // driver timestamp (CLOCK_MONOTONIC for UVC and libcamera)
  uint32_t flags = 0;         // V4L2 buffer flags (V4L2_BUF_FLAG_ERROR etc.)
  int64_t receive_ns = 0;     // CLOCK_MONOTONIC when the frame was dequeued
  std::vector<uint8_t> payload;
};

enum class CaptureResult { Frame, Timeout, Gone, Error };

class Capture {
 public:
  virtual ~Capture() = default;
  // Opens the device, negotiates format/size/interval and applies the controls.
  virtual int open() = 0;
  virtual int start() = 0;
  // Waits at most timeout_ms for one frame. Gone: the device disappeared (ENODEV, unplugged).
  virtual CaptureResult next(CapturedFrame& out, int timeout_ms) = 0;
  virtual void close() = 0;
  virtual const StreamFormat& format() const = 0;
  // Non-fatal findings while opening (a control the camera lacks, a clamped value), "…, ignoring".
  virtual const std::vector<std::string>& warnings() const = 0;
  virtual const std::string& last_error() const = 0;
};

std::unique_ptr<Capture> make_v4l2_capture(const CaptureSettings& settings);
#ifdef POOLCAP_HAVE_LIBCAMERA
// CSI cameras through libcamera (settings.device: a libcamera camera id; a /dev path = the first).
std::unique_ptr<Capture> make_libcamera_capture(const CaptureSettings& settings);
#endif

// CLOCK_MONOTONIC in nanoseconds (the clock of driver timestamps, marks and events).
int64_t now_monotonic_ns();

// Counts sequence gaps. A sequence that goes backwards means the stream was restarted (a new count
// begins, nothing is reported as dropped). V4L2 drivers number frames from 0 at STREAMON, so with
// starts_at_zero a first frame numbered k means k frames were lost before it.
class SequenceTracker {
 public:
  explicit SequenceTracker(bool starts_at_zero = false) : starts_at_zero_(starts_at_zero) {}
  // Frames missing between the previous frame and this one.
  uint32_t observe(uint32_t sequence);
  uint64_t frames() const { return frames_; }
  uint64_t dropped() const { return dropped_; }
  void reset() { started_ = false; }

 private:
  bool starts_at_zero_;
  bool started_ = false;
  uint32_t last_ = 0;
  uint64_t frames_ = 0;
  uint64_t dropped_ = 0;
};

// Keeps statistics of frame intervals to report timestamp regularity (recorder, daemon status).
class IntervalStats {
 public:
  void observe(int64_t timestamp_ns);
  uint64_t count() const { return n_; }
  double mean_ms() const;
  double stddev_ms() const;
  double max_ms() const { return max_ns_ / 1e6; }
  double min_ms() const { return n_ ? min_ns_ / 1e6 : 0.0; }
  uint64_t non_increasing() const { return non_increasing_; }

 private:
  bool started_ = false;
  int64_t last_ = 0;
  uint64_t n_ = 0, non_increasing_ = 0;
  double sum_ = 0, sum2_ = 0;
  int64_t max_ns_ = 0, min_ns_ = INT64_MAX;
};

}  // namespace poolcap
