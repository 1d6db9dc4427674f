#include "daemon.h"

#include <poll.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <sys/signalfd.h>
#include <sys/stat.h>
#include <systemd/sd-daemon.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <sstream>
#include <thread>

#include "log.h"
#include "segmenter.h"
#include "sync_token.h"

#include <poolcap/store.h>

namespace poolcap::daemon {

namespace {
// Every complete session has been acknowledged by the laptop (poolcap-syncd writes
// <session>/.acked, docs/sync-api.yaml): the box's LINK LED shows "synced".
bool all_sessions_acknowledged(const std::string& root) {
  for (const std::string& name : store::list_sessions(root)) {
    std::string dir = root + "/" + name;
    struct stat st {};
    if (::stat((dir + "/manifest.json").c_str(), &st) == 0 && ::stat((dir + "/.acked").c_str(), &st) != 0)
      return false;
  }
  return true;
}

int64_t process_cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
double round2(double v) { return std::round(v * 100.0) / 100.0; }
}  // namespace

Daemon::Daemon(Config cfg, std::string config_path) : cfg_(std::move(cfg)), config_path_(std::move(config_path)) {
  if (cfg_.device_id.empty()) cfg_.device_id = default_device_id();
  if (!cfg_.athletes.empty()) athlete_ = cfg_.athletes[0];
}

Daemon::~Daemon() {
  if (signal_fd_ >= 0) ::close(signal_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

// run() reads as the daemon's table of contents.
int Daemon::run() {
  recover_sessions();
  synced_ = all_sessions_acknowledged(cfg_.store_root);
  token_ = ensure_sync_token(cfg_.state_dir);
  setup_signals();
  control_.listen(cfg_.control_socket);
  start_threads();
  sd_notify(0, "READY=1\nSTATUS=waiting for the camera");
  log_info("ready: control socket " + cfg_.control_socket + ", store " + cfg_.store_root);
  event_loop();
  sd_notify(0, "STOPPING=1\nSTATUS=closing the session and stopping");
  shut_down();
  return exit_status_;
}

static void make_dirs(const std::string& path) {
  std::string cur;
  for (size_t i = 0; i <= path.size(); ++i) {
    if ((i == path.size() || path[i] == '/') && !cur.empty()) ::mkdir(cur.c_str(), 0750);
    if (i < path.size()) cur += path[i];
  }
}

void Daemon::recover_sessions() {
  make_dirs(cfg_.store_root);
  make_dirs(cfg_.state_dir);
  for (auto& r : store::recover(cfg_.store_root)) {
    std::string msg = "recovery: " + r.name + " -> " + r.state + " (" + std::to_string(r.frames) + " frames): " + r.note;
    if (r.integrity_ok) log_warn(msg);
    else log_err(msg);
    recovered_.push_back({{"session", r.name}, {"state", r.state}, {"frames", r.frames}, {"integrity_ok", r.integrity_ok},
                          {"note", r.note}});
  }
}

void Daemon::setup_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  // Blocked in every thread (they are started after this), delivered through the signalfd.
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  signal(SIGPIPE, SIG_IGN);
  signal_fd_ = signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
  wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
}

void Daemon::post_reply(Reply&& r) {
  {
    std::lock_guard<std::mutex> l(replies_mutex_);
    replies_.push_back(std::move(r));
  }
  uint64_t one = 1;
  if (::write(wake_fd_, &one, sizeof one) < 0) {}
}

void Daemon::start_threads() {
  store::Options so;
  so.commit_interval_ms = cfg_.commit_interval_ms;
  so.synchronous_full = cfg_.synchronous_full;
  so.reserve_bytes = cfg_.reserve_mb << 20;
  so.raw_stream = false;  // the raw stream needs the INFO record: set per session (see README)
  recorder_ = std::make_unique<Recorder>(cfg_.store_root, so, [this](Reply&& r) { post_reply(std::move(r)); },
                                         [this](EngineCommand&& c) { engine_->push(EngineItem(std::move(c))); });
  engine_ = std::make_unique<Engine>(cfg_, segment_config(cfg_), *recorder_, [this](Reply&& r) { post_reply(std::move(r)); });
  CaptureSettings cs = cfg_.camera;
  std::function<std::unique_ptr<Capture>()> factory = [cs]() { return make_v4l2_capture(cs); };
#ifdef POOLCAP_HAVE_LIBCAMERA
  if (cfg_.camera_backend == "libcamera") factory = [cs]() { return make_libcamera_capture(cs); };
#endif
  // Two seconds of frames may wait for the engine; beyond that the engine is starved and frames are
  // dropped (counted) rather than delaying the driver's buffers.
  size_t backlog = size_t(std::max(16.0, cfg_.camera.fps * 2));
  capture_ = std::make_unique<CaptureLoop>(factory, cfg_.camera_retry_ms, backlog,
                                           [this](CapturedItem&& it) { engine_->push(EngineItem(std::move(it))); },
                                           [this]() { return engine_->frame_backlog(); });
  recorder_->start();
  engine_->start();
  capture_->start();
#ifdef POOLCAP_HAVE_TRIGGER
  // ---- triggers (button box, GPIO): wired here; both call the sink methods below ----
  if (!cfg_.serial_box.empty()) {
    SerialTriggerConfig sc;
    sc.path = cfg_.serial_box;
    triggers_.push_back(make_serial_trigger(sc, *this));
  }
  if (cfg_.gpio_enabled) {
    GpioTriggerConfig gc;
    gc.chip = cfg_.gpio_chip;
    gc.button_line = cfg_.gpio_button_line;
    gc.led_line = cfg_.gpio_led_line;
    try {
      triggers_.push_back(make_gpio_trigger(gc, open_gpiod_lines(gc), *this));
    } catch (const std::exception& e) {
      log_err(std::string("trigger.gpio: ") + e.what() + ", ignoring");
    }
  }
#endif
  load_wall_ns_ = now_monotonic_ns();
  load_cpu_ns_ = process_cpu_ns();
}

void Daemon::event_loop() {
  uint64_t watchdog_us = 0;
  bool watchdog = sd_watchdog_enabled(0, &watchdog_us) > 0;
  int64_t next_status = now_monotonic_ns();
  while (!quit_) {
    std::vector<pollfd> fds;
    fds.push_back({signal_fd_, POLLIN, 0});
    fds.push_back({wake_fd_, POLLIN, 0});
    fds.push_back({control_.listen_fd(), POLLIN, 0});
    for (int fd : control_.client_fds()) fds.push_back({fd, POLLIN, 0});
    int64_t now = now_monotonic_ns();
    int64_t wake = next_status;
#ifdef POOLCAP_HAVE_TRIGGER
    size_t trig_base = fds.size();
    for (auto& t : triggers_) {
      fds.push_back({t->poll_fd(), t->poll_events(), 0});
      wake = std::min(wake, t->next_wakeup_ns());
    }
    // With LEDs to drive, look at the state every 50 ms: the box shows a change within 100 ms.
    if (!triggers_.empty()) wake = std::min<int64_t>(wake, now + 50000000LL);
#endif
    int timeout = int(std::clamp<int64_t>((wake - now) / 1000000, 0, 1000));
    int r = ::poll(fds.data(), fds.size(), timeout);
    if (r < 0 && errno != EINTR) {
      log_err(std::string("poll: ") + strerror(errno));
      exit_status_ = 1;
      break;
    }
#ifdef POOLCAP_HAVE_TRIGGER
    // [issue 4, button box] read the box first: its press times are taken when its line is read,
    // so a status request being answered must not delay them
    for (auto& t : triggers_) t->service(now_monotonic_ns());
#endif
    if (fds[0].revents & POLLIN) {
      signalfd_siginfo si;
      while (::read(signal_fd_, &si, sizeof si) == sizeof si) {
        if (si.ssi_signo == SIGHUP) {
          log_info("SIGHUP: configuration is read at start only; restart the service to apply changes, ignoring");
        } else {
          log_info(std::string("signal ") + strsignal(int(si.ssi_signo)) + ": stopping");
          quit_ = true;
        }
      }
    }
    if (fds[1].revents & POLLIN) {
      uint64_t v;
      if (::read(wake_fd_, &v, sizeof v) < 0) {}
      deliver_replies();
    }
    if (fds[2].revents & POLLIN) control_.accept_clients();
    for (size_t i = 3; i < fds.size(); ++i) {
#ifdef POOLCAP_HAVE_TRIGGER
      if (i >= trig_base) break;
#endif
      if (!fds[i].revents) continue;
      std::vector<std::string> lines;
      bool alive = control_.read_lines(fds[i].fd, &lines);
      for (auto& l : lines) handle_request(fds[i].fd, l);
      if (!alive || (fds[i].revents & (POLLERR | POLLHUP))) {
        for (auto it = waiting_.begin(); it != waiting_.end();)
          it = it->second == fds[i].fd ? waiting_.erase(it) : std::next(it);
        control_.drop(fds[i].fd);
      }
    }
#ifdef POOLCAP_HAVE_TRIGGER
    if (!triggers_.empty()) update_status_views();
#endif
    now = now_monotonic_ns();
    if (now >= next_status) {
      next_status = now + int64_t(cfg_.status_interval_ms) * 1000000LL;
      on_status_timer();
      if (watchdog) {
        // Only a daemon whose threads all make progress tells systemd it is alive.
        int64_t stale = int64_t(watchdog_us) * 1000 / 2;
        bool alive = now - capture_->counters().heartbeat_ns < stale && now - engine_->heartbeat_ns() < stale &&
                     now - recorder_->heartbeat_ns() < stale;
        if (alive) sd_notify(0, "WATCHDOG=1");
        else log_err("a worker thread is stuck; not feeding the watchdog");
      }
    }
    if (watchdog) next_status = std::min<int64_t>(next_status, now + int64_t(watchdog_us) * 1000 / 3);
  }
}

void Daemon::shut_down() {
  capture_->stop();   // no new frames
  engine_->stop();    // closes an open session (waits briefly for the last masks)
  recorder_->stop();  // final commit, manifest
  deliver_replies();
}

void Daemon::deliver_replies() {
  std::vector<Reply> rs;
  {
    std::lock_guard<std::mutex> l(replies_mutex_);
    rs.swap(replies_);
  }
  for (auto& r : rs) {
    std::string ev = r.body.value("event", "");
    if (r.request == 0) {
      if (!r.body.value("ok", true)) log_warn("store: " + r.body.value("error", ""));
      continue;
    }
    auto it = waiting_.find(r.request);
    if (it == waiting_.end()) continue;  // the client left
    r.body.erase("event");
    control_.send_line(it->second, r.body.dump());
    waiting_.erase(it);
  }
  update_status_views();
}

void Daemon::handle_request(int fd, const std::string& line) {
  nlohmann::json req;
  try {
    req = nlohmann::json::parse(line);
  } catch (const std::exception& e) {
    control_.send_line(fd, nlohmann::json({{"ok", false}, {"error", std::string("request is not JSON: ") + e.what()}}).dump());
    return;
  }
  std::string cmd = req.is_object() ? req.value("cmd", "") : "";
  int64_t now = now_monotonic_ns();
  auto async = [&]() {
    uint64_t id = next_request_++;
    waiting_[id] = fd;
    return id;
  };
  if (cmd == "status") {
    control_.send_line(fd, status_json().dump());
  } else if (cmd == "start") {
    if (req.contains("athlete") && req["athlete"].is_string()) athlete_ = req["athlete"].get<std::string>();
    start_recording("poolcapctl", async(), now);
  } else if (cmd == "stop") {
    stop_recording("poolcapctl", async(), now);
  } else if (cmd == "mark") {
    std::string label = req.contains("label") && req["label"].is_string() ? req["label"].get<std::string>() : "";
    mark("poolcapctl", label, async(), now);
  } else if (cmd == "list") {
    control_.send_line(fd, list_json().dump());
  } else if (cmd == "pair") {
    control_.send_line(fd, nlohmann::json({{"ok", true}, {"token", token_}, {"device_id", cfg_.device_id},
                                           {"token_file", cfg_.state_dir + "/sync-token"}}).dump());
  } else if (cmd == "config-check") {
    try {
      Config c = load_config(config_path_);
      segment_config(c);
      control_.send_line(fd, nlohmann::json({{"ok", true}, {"config", config_path_},
                                             {"note", "valid; a restart applies it"}}).dump());
    } catch (const std::exception& e) {
      control_.send_line(fd, nlohmann::json({{"ok", false}, {"config", config_path_}, {"error", e.what()}}).dump());
    }
  } else {
    control_.send_line(fd, nlohmann::json({{"ok", false}, {"error", "unknown command '" + cmd +
                                            "' (status, start, stop, mark, list, pair, config-check)"}}).dump());
  }
}

void Daemon::start_recording(const std::string& source, uint64_t request, int64_t t_ns) {
  engine_->push(EngineItem(EngineCommand{EngineCommand::Kind::Start, request, t_ns, athlete_, source}));
}
void Daemon::stop_recording(const std::string& source, uint64_t request, int64_t t_ns) {
  engine_->push(EngineItem(EngineCommand{EngineCommand::Kind::Stop, request, t_ns, "stop", source}));
}
void Daemon::mark(const std::string& source, const std::string& label, uint64_t request, int64_t t_ns) {
  engine_->push(EngineItem(EngineCommand{EngineCommand::Kind::Mark, request, t_ns, label, source}));
}
void Daemon::toggle_recording(const std::string& source, uint64_t request) {
  if (engine_->status().state == "recording") stop_recording(source, request, now_monotonic_ns());
  else start_recording(source, request, now_monotonic_ns());
}

#ifdef POOLCAP_HAVE_TRIGGER
void Daemon::on_record_toggle(const TriggerSource& s) { toggle_recording(s.id, 0); }
// [issue 4, button box] start/stop at the (latency-corrected) press time, so the session holds
// the full pre-trigger window before the press and ends where the coach pressed.
void Daemon::on_record_toggle_at(const TriggerSource& s, int64_t t_press_ns) {
  int64_t t = std::min(t_press_ns, now_monotonic_ns());
  if (engine_->status().state == "recording") stop_recording(s.id, 0, t);
  else start_recording(s.id, 0, t);
}
void Daemon::on_mark(const TriggerSource& s, int64_t t_ns) { mark(s.id, "button", 0, t_ns); }
void Daemon::on_next(const TriggerSource& s) {
  if (cfg_.athletes.empty()) return;
  athlete_index_ = (athlete_index_ + 1) % cfg_.athletes.size();
  athlete_ = cfg_.athletes[athlete_index_];
  log_info("athlete tag for the next session: " + athlete_ + " (from " + s.id + ")");
  update_status_views();
}
void Daemon::on_link_change(const TriggerSource& s, bool up) {
  log_info("trigger " + s.id + (up ? ": link up" : ": link down"));
}
#endif

void Daemon::update_status_views() {
#ifdef POOLCAP_HAVE_TRIGGER
  EngineStatus es = engine_->status();
  DeviceStatus d;
  d.camera_missing = !es.camera_ok;
  d.disk_low = es.disk_low || recorder_->free_bytes() < (cfg_.reserve_mb << 20);
  d.ready = es.camera_ok && !d.disk_low;
  d.recording = es.state == "recording";
  d.error = d.camera_missing || d.disk_low;
  d.athlete = athlete_;
  d.synced = synced_;
  if (d != shown_) {
    shown_ = d;
    for (auto& t : triggers_) t->set_status(d);
  }
#endif
}

void Daemon::update_load() {
  int64_t now = now_monotonic_ns();
  int64_t wall = now - load_wall_ns_;
  if (wall < 500000000LL) return;
  int64_t cpu = process_cpu_ns();
  EngineStatus es = engine_->status();
  segment::StageStats ss = engine_->segment_stats();
  int64_t frames = int64_t(es.frames_in);
  int64_t df = frames - load_frames_;
  unsigned ncpu = std::max(1u, std::thread::hardware_concurrency());
  LoadReport L;
  L.load = double(cpu - load_cpu_ns_) / double(wall) / ncpu;
  // The one stage that must run in order (one frame at a time) is the background model; clean-up
  // and encoding run on any worker.
  uint64_t model_ns = ss.model_ns - load_seg_.model_ns;
  L.model_thread_busy = double(model_ns) / double(wall);
  if (df <= 0) {  // idle (no camera, or the stream paused): keep the last per-frame costs
    L.ms_per_frame_decode = load_.ms_per_frame_decode, L.ms_per_frame_model = load_.ms_per_frame_model;
    L.ms_per_frame_cleanup = load_.ms_per_frame_cleanup, L.ms_per_frame_encode = load_.ms_per_frame_encode;
    L.ms_per_frame_capture = load_.ms_per_frame_capture, L.ms_per_frame_engine = load_.ms_per_frame_engine;
    L.ms_per_frame_store = load_.ms_per_frame_store, L.ms_per_frame_total = load_.ms_per_frame_total;
  } else {
    auto per = [&](uint64_t a, uint64_t b) { return round2(double(a - b) / 1e6 / double(df)); };
    L.ms_per_frame_decode = per(ss.decode_ns, load_seg_.decode_ns);
    L.ms_per_frame_model = per(ss.model_ns, load_seg_.model_ns);
    L.ms_per_frame_cleanup = per(ss.cleanup_ns, load_seg_.cleanup_ns);
    L.ms_per_frame_encode = per(ss.encode_ns, load_seg_.encode_ns);
    L.ms_per_frame_capture = per(uint64_t(capture_->counters().cpu_ns.load()), uint64_t(load_capture_ns_));
    L.ms_per_frame_engine = per(uint64_t(engine_->cpu_ns()), uint64_t(load_engine_ns_));
    L.ms_per_frame_store = per(uint64_t(recorder_->cpu_ns()), uint64_t(load_store_ns_));
    L.ms_per_frame_total = round2(double(cpu - load_cpu_ns_) / 1e6 / double(df));
  }
  L.load = round2(L.load);
  L.model_thread_busy = round2(L.model_thread_busy);
  // No headroom: all cores nearly busy, or the one in-order model thread nearly saturated, or the
  // segmenter's queue filling up (it will start refusing frames).
  std::ostringstream w;
  if (L.load > cfg_.load_warn)
    w << "CPU load " << L.load << " of " << ncpu << " cores exceeds daemon.load_warn " << cfg_.load_warn;
  else if (L.model_thread_busy > 0.9)
    w << "the in-order background model is busy " << int(L.model_thread_busy * 100) << "% of one core";
  else if (ss.queued > size_t(cfg_.queue_capacity) * 3 / 4)
    w << "the segmenter queue is " << ss.queued << " of " << cfg_.queue_capacity;
  if (!w.str().empty()) {
    L.headroom = false;
    L.warning = w.str() + " at " + std::to_string(int(es.fps_in)) +
                " fps: no headroom; use a smaller processing.size or processing.model = cnt";
    if (now - last_load_warning_ns_ > 60000000000LL) {
      log_warn(L.warning);
      last_load_warning_ns_ = now;
    }
  }
  load_ = L;
  load_wall_ns_ = now;
  load_cpu_ns_ = cpu;
  load_frames_ = frames;
  load_seg_ = ss;
  load_capture_ns_ = capture_->counters().cpu_ns;
  load_engine_ns_ = engine_->cpu_ns();
  load_store_ns_ = recorder_->cpu_ns();
}

void Daemon::on_status_timer() {
  update_load();
  synced_ = all_sessions_acknowledged(cfg_.store_root);
  update_status_views();
  EngineStatus es = engine_->status();
  RecorderStatus rs = recorder_->status();
  std::ostringstream s;
  s << "STATUS=" << es.state;
  if (!rs.session.empty()) s << " " << rs.session << " (" << rs.frames << " frames)";
  s << ", " << int(es.fps_in + 0.5) << " fps in, " << es.drops << " dropped";
  if (!es.camera_ok && !es.camera_error.empty()) s << ", camera: " << es.camera_error;
  if (!load_.headroom) s << ", NO HEADROOM";
  if (s.str() != last_notify_status_) {
    sd_notify(0, s.str().c_str());
    last_notify_status_ = s.str();
  }
}

nlohmann::json Daemon::since_start_costs(const segment::StageStats& ss, const EngineStatus& es) {
  double n = double(std::max<uint64_t>(1, es.frames_in));
  auto ms = [&](double ns) { return round2(ns / 1e6 / n); };
  return {{"frames", es.frames_in}, {"segmented", ss.completed},
          {"decode", round2(double(ss.decode_ns) / 1e6 / double(std::max<uint64_t>(1, ss.completed)))},
          {"model", round2(double(ss.model_ns) / 1e6 / double(std::max<uint64_t>(1, ss.completed)))},
          {"cleanup", round2(double(ss.cleanup_ns) / 1e6 / double(std::max<uint64_t>(1, ss.completed)))},
          {"encode", round2(double(ss.encode_ns) / 1e6 / double(std::max<uint64_t>(1, ss.completed)))},
          {"capture", ms(double(capture_->counters().cpu_ns.load()))}, {"engine", ms(double(engine_->cpu_ns()))},
          {"store", ms(double(recorder_->cpu_ns()))}};
}

nlohmann::json Daemon::status_json() {
  EngineStatus es = engine_->status();
  RecorderStatus rs = recorder_->status();
  segment::StageStats ss = engine_->segment_stats();
  const auto& cc = capture_->counters();
  nlohmann::json j = {
      {"ok", true},
      {"state", es.state},
      {"device_id", cfg_.device_id},
      {"version", POOLCAP_VERSION},
      {"camera", {{"ok", es.camera_ok}, {"device", cfg_.camera.device}, {"error", es.camera_error},
                  {"card", es.format.card}, {"format", es.format.fourcc}, {"width", es.format.width},
                  {"height", es.format.height}, {"fps", es.format.fps()}, {"opens", cc.opens.load()},
                  {"losses", cc.losses.load()}}},
      {"fps_in", round2(es.fps_in)},
      {"fps_out", round2(es.fps_out)},
      {"frames_in", es.frames_in},
      {"drops", es.drops},
      {"overruns", es.overruns},
      {"corrupt", es.corrupt},
      {"not_segmented", es.not_segmented},
      {"pre_trigger", {{"frames", es.ring_frames}, {"seconds", round2(es.ring_seconds)}}},
      {"segmenter", {{"model", cfg_.model}, {"queued", ss.queued}, {"submitted", ss.submitted}, {"rejected", ss.rejected},
                     {"decode_errors", ss.decode_errors}}},
      {"cpu", {{"load", load_.load}, {"model_thread_busy", load_.model_thread_busy},
               {"ms_per_frame", {{"capture", load_.ms_per_frame_capture}, {"decode", load_.ms_per_frame_decode},
                                 {"model", load_.ms_per_frame_model}, {"cleanup", load_.ms_per_frame_cleanup},
                                 {"encode", load_.ms_per_frame_encode}, {"engine", load_.ms_per_frame_engine},
                                 {"store", load_.ms_per_frame_store}, {"total", load_.ms_per_frame_total}}},
               {"headroom", load_.headroom}, {"warning", load_.warning},
               // Since start: the numbers firmware/README.md sizes a Raspberry Pi from.
               {"ms_per_frame_since_start", since_start_costs(ss, es)}}},
      {"disk", {{"free_bytes", recorder_->free_bytes()}, {"reserve_bytes", cfg_.reserve_mb << 20}, {"low", es.disk_low}}},
      {"athlete", athlete_},
      {"last_stop_reason", es.last_stop_reason},
      {"synced", synced_},
      {"recovered_at_start", recovered_},
  };
  if (!rs.session.empty())
    j["session"] = {{"name", rs.session}, {"frames_committed", rs.frames}, {"frames", es.session_frames},
                    {"drops", es.session_drops}, {"corrupt", es.session_corrupt},
                    {"mask_bytes_per_frame", rs.frames ? double(rs.mask_bytes) / rs.frames : 0.0},
                    {"last_commit_ms", round2(rs.last_commit_ms)}, {"max_commit_ms", round2(rs.max_commit_ms)}};
  else
    j["session"] = nullptr;
  if (!rs.last_error.empty()) j["store_error"] = rs.last_error;
#ifdef POOLCAP_HAVE_TRIGGER
  nlohmann::json trig = nlohmann::json::array();
  for (auto& t : triggers_) {
    TriggerStats st = t->stats();
    trig.push_back({{"id", t->source().id}, {"link_up", st.link_up}, {"port_open", st.port_open}, {"box_id", st.box_id},
                    {"firmware", st.firmware_version}, {"events", st.events}, {"bad_checksum", st.bad_checksum},
                    // [issue 4, button box] the rest of the link's counters, for poolcapctl and the e2e tests
                    {"lines_ok", st.lines_ok}, {"bad_syntax", st.bad_syntax}, {"overlong", st.overlong},
                    {"garbage_bytes", st.garbage_bytes}, {"duplicates", st.duplicates},
                    {"before_hello", st.before_hello}, {"rate_limited", st.rate_limited},
                    {"heartbeat_timeouts", st.heartbeat_timeouts}, {"reconnects", st.reconnects},
                    {"hellos", st.hellos}, {"last_rtt_ms", st.last_rtt_ns < 0 ? -1.0 : st.last_rtt_ns / 1e6}});
  }
  j["triggers"] = trig;
#endif
  return j;
}

nlohmann::json Daemon::list_json() {
  nlohmann::json out = nlohmann::json::array();
  for (auto& name : store::list_sessions(cfg_.store_root)) {
    auto m = store::read_manifest(cfg_.store_root + "/" + name);
    if (m.is_null()) {
      out.push_back({{"name", name}, {"state", "recording"}});
      continue;
    }
    uint64_t bytes = 0;
    for (auto& f : m["files"]) bytes += f.value("size", uint64_t(0));
    out.push_back({{"name", name}, {"state", m.value("state", "")}, {"frames", m.value("frames", 0)},
                   {"duration_s", m.value("duration_s", 0.0)}, {"athlete", m.value("athlete", "")}, {"bytes", bytes}});
  }
  return {{"ok", true}, {"sessions", out}};
}

}  // namespace poolcap::daemon
