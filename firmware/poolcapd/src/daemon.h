// poolcapd's main thread: the event loop (control socket, signals, triggers, timers), the status
// it reports, and sd_notify. The work happens in the capture, engine and store threads.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "capture_loop.h"
#include "config.h"
#include "control.h"
#include "engine.h"
#include "recorder.h"

#ifdef POOLCAP_HAVE_TRIGGER
#include "poolcap/trigger.h"
#endif

namespace poolcap::daemon {

// CPU per stage, and whether the measured load leaves headroom at the camera's rate.
struct LoadReport {
  double load = 0;              // share of all CPUs used by poolcapd
  double model_thread_busy = 0; // share of one core used by the in-order model thread
  double ms_per_frame_decode = 0, ms_per_frame_model = 0, ms_per_frame_cleanup = 0, ms_per_frame_encode = 0;
  double ms_per_frame_capture = 0, ms_per_frame_engine = 0, ms_per_frame_store = 0, ms_per_frame_total = 0;
  bool headroom = true;
  std::string warning;
};

class Daemon
#ifdef POOLCAP_HAVE_TRIGGER
    : public TriggerSink
#endif
{
 public:
  Daemon(Config cfg, std::string config_path);
  ~Daemon();
  int run();  // returns the exit status

#ifdef POOLCAP_HAVE_TRIGGER
  void on_record_toggle(const TriggerSource& source) override;
  // [issue 4, button box] the press time starts the pre-trigger window (not its delivery)
  void on_record_toggle_at(const TriggerSource& source, int64_t t_press_ns) override;
  void on_mark(const TriggerSource& source, int64_t t_ns) override;
  void on_next(const TriggerSource& source) override;
  void on_link_change(const TriggerSource& source, bool up) override;
#endif

 private:
  void recover_sessions();
  void setup_signals();
  void start_threads();
  void event_loop();
  void shut_down();
  void handle_request(int fd, const std::string& line);
  void deliver_replies();
  void post_reply(Reply&& r);
  void on_status_timer();
  void update_load();
  void update_status_views();
  nlohmann::json status_json();
  nlohmann::json since_start_costs(const segment::StageStats& ss, const EngineStatus& es);
  nlohmann::json list_json();
  // Start/stop/mark from any source go through here (poolcapctl and buttons alike).
  void toggle_recording(const std::string& source, uint64_t request);
  void start_recording(const std::string& source, uint64_t request, int64_t t_ns);
  void stop_recording(const std::string& source, uint64_t request, int64_t t_ns);
  void mark(const std::string& source, const std::string& label, uint64_t request, int64_t t_ns);

  Config cfg_;
  std::string config_path_;
  std::string token_;
  std::unique_ptr<Recorder> recorder_;
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<CaptureLoop> capture_;
  ControlServer control_;
  int signal_fd_ = -1, wake_fd_ = -1;
  bool quit_ = false;
  int exit_status_ = 0;

  std::mutex replies_mutex_;
  std::vector<Reply> replies_;
  uint64_t next_request_ = 1;
  std::map<uint64_t, int> waiting_;  // request -> client fd
  std::vector<nlohmann::json> recovered_;
  size_t athlete_index_ = 0;
  std::string athlete_;

  // load measurement
  int64_t load_wall_ns_ = 0, load_cpu_ns_ = 0, load_frames_ = 0;
  int64_t load_capture_ns_ = 0, load_engine_ns_ = 0, load_store_ns_ = 0;
  segment::StageStats load_seg_{};
  LoadReport load_;
  int64_t last_load_warning_ns_ = 0;
  std::string last_notify_status_;
  // Every complete session acknowledged by the laptop (<session>/.acked): the box's LINK LED and
  // status "synced". Refreshed on the status timer, not on every loop turn (it lists the store).
  bool synced_ = true;

#ifdef POOLCAP_HAVE_TRIGGER
  std::vector<std::unique_ptr<Trigger>> triggers_;
  DeviceStatus shown_;
#endif
};

}  // namespace poolcap::daemon
