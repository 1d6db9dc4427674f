#include "capture_loop.h"

#include <pthread.h>

#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <chrono>

#include "log.h"

namespace poolcap::daemon {

static int64_t thread_cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

CaptureLoop::CaptureLoop(std::function<std::unique_ptr<Capture>()> factory, int retry_ms, size_t max_backlog,
                         Sink sink, std::function<size_t()> backlog)
    : factory_(std::move(factory)), retry_ms_(retry_ms), max_backlog_(max_backlog), sink_(std::move(sink)),
      backlog_(std::move(backlog)) {}

CaptureLoop::~CaptureLoop() { stop(); }

void CaptureLoop::start() {
  running_ = true;
  thread_ = std::thread([this] { run(); });
}

void CaptureLoop::stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

std::string CaptureLoop::last_error() const {
  std::lock_guard<std::mutex> l(err_mutex_);
  return last_error_;
}

// The capture thread does little per frame (dequeue, copy, requeue) but must never be late: a
// buffer not handed back in time is a frame the driver drops. Decoding and the model run on the
// segmenter's workers at the default priority; this thread asks for a little more (nice -5, per
// thread on Linux), so on a busy CPU it preempts them. Without the privilege (CAP_SYS_NICE or
// RLIMIT_NICE, e.g. systemd LimitNICE=-5) it stays at the default: said once in the log.
static void raise_capture_priority() {
  errno = 0;
  const int now = getpriority(PRIO_PROCESS, 0);
  if (errno != 0 || now <= -5) return;
  if (setpriority(PRIO_PROCESS, 0, -5) != 0)  // `who` 0 on Linux = the calling thread
    log_info(std::string("capture thread keeps the default priority (nice -5 refused: ") + std::strerror(errno) + ")");
}

void CaptureLoop::run() {
  raise_capture_priority();
  std::unique_ptr<Capture> cam;
  SequenceTracker seq(true);
  std::string last_logged;
  uint32_t overrun_pending = 0, gap_pending = 0;
  auto set_error = [&](const std::string& e) {
    std::lock_guard<std::mutex> l(err_mutex_);
    last_error_ = e;
  };
  while (running_) {
    c_.heartbeat_ns = now_monotonic_ns();
    c_.cpu_ns = thread_cpu_ns();
    if (!cam) {
      cam = factory_();
      int r = cam->open();
      if (r == 0) r = cam->start();
      if (r < 0) {
        std::string e = cam->last_error();
        set_error(e);
        if (e != last_logged) log_warn("camera: " + e + "; retrying every " + std::to_string(retry_ms_) + " ms");
        last_logged = e;
        cam.reset();
        for (int waited = 0; running_ && waited < retry_ms_; waited += 50) {
          c_.heartbeat_ns = now_monotonic_ns();
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
        continue;
      }
      // Named after the open: a thread the driver side starts meanwhile (the replay device's pacer
      // in tests) keeps the default name, so top -H and perf tell the two apart.
      pthread_setname_np(pthread_self(), "pcd-capture");
      last_logged.clear();
      set_error("");
      seq.reset();
      c_.opens++;
      c_.camera_ok = true;
      CapturedItem it;
      it.kind = CapturedItem::Kind::CameraOpened;
      it.format = cam->format();
      for (auto& w : cam->warnings()) {
        log_warn("camera: " + w);
        it.message += (it.message.empty() ? "" : "; ") + w;
      }
      log_info("camera: " + cam->format().card + " " + cam->format().fourcc + " " +
               std::to_string(cam->format().width) + "x" + std::to_string(cam->format().height) + " at " +
               std::to_string(cam->format().fps()) + " fps");
      sink_(std::move(it));
    }
    CapturedFrame f;
    CaptureResult r = cam->next(f, 200);
    if (r == CaptureResult::Timeout) continue;
    if (r == CaptureResult::Gone || r == CaptureResult::Error) {
      std::string e = cam->last_error();
      set_error(e);
      log_err("camera lost: " + e);
      cam->close();
      cam.reset();
      c_.camera_ok = false;
      c_.losses++;
      CapturedItem it;
      it.kind = CapturedItem::Kind::CameraLost;
      it.message = e.empty() ? "camera stopped delivering frames" : e;
      it.receive_ns = now_monotonic_ns();
      sink_(std::move(it));
      continue;
    }
    uint32_t missing = seq.observe(f.sequence);
    c_.frames++;
    c_.dropped += missing;
    if (backlog_() >= max_backlog_) {
      // The engine is starved of CPU: losing this frame is better than delaying the driver's.
      c_.overruns++;
      overrun_pending += 1;
      gap_pending += missing;
      continue;
    }
    CapturedItem it;
    it.kind = CapturedItem::Kind::Frame;
    it.sequence = f.sequence;
    it.timestamp_ns = f.timestamp_ns;
    it.receive_ns = f.receive_ns;
    it.v4l2_flags = f.flags;
    it.dropped_before = missing + gap_pending;
    it.overrun_before = overrun_pending;
    overrun_pending = gap_pending = 0;
    it.payload = std::make_shared<const std::vector<uint8_t>>(std::move(f.payload));
    sink_(std::move(it));
  }
  if (cam) cam->close();
  c_.camera_ok = false;
}

}  // namespace poolcap::daemon
