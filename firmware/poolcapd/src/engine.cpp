#include "engine.h"

#include <pthread.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "log.h"

#ifdef POOLCAP_HAVE_V4L2REC
#include "poolcap/v4l2rec.h"
#endif

namespace poolcap::daemon {

namespace {
int64_t thread_cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
uint32_t fourcc_value(const std::string& s) {
  return s.size() == 4 ? uint32_t(uint8_t(s[0])) | uint32_t(uint8_t(s[1])) << 8 | uint32_t(uint8_t(s[2])) << 16 |
                             uint32_t(uint8_t(s[3])) << 24
                       : 0;
}
}  // namespace

Engine::Engine(const Config& cfg, const segment::Config& seg_cfg, Recorder& recorder, std::function<void(Reply&&)> reply)
    : cfg_(cfg), seg_cfg_(seg_cfg), recorder_(recorder), reply_(std::move(reply)) {
  seg_ = std::make_unique<segment::Pipeline>(seg_cfg_);
  // Results come back on one of the segmenter's workers, in submission order; hand them over
  // without waking the engine: it wakes for the next captured frame (or its 20 ms timeout)
  // anyway, and a mask may wait that long (the store commits every 100 ms).
  seg_->set_callback([this](segment::Result&& r) { inbox_.push(EngineItem(std::move(r)), false); });
}

Engine::~Engine() { stop(); }

void Engine::start() {
  running_ = true;
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "pcd-engine");  // for top -H and perf
    run();
  });
}

void Engine::stop() {
  if (!thread_.joinable()) return;
  inbox_.push(EngineCommand{EngineCommand::Kind::Shutdown, 0, now_monotonic_ns(), "shutdown", "daemon"});
  thread_.join();
}

void Engine::push(EngineItem&& item) {
  if (std::holds_alternative<CapturedItem>(item)) ++frame_backlog_;
  inbox_.push(std::move(item));
}

EngineStatus Engine::status() const {
  std::lock_guard<std::mutex> l(status_mutex_);
  return st_;
}

segment::StageStats Engine::segment_stats() const { return seg_->stats(); }

void Engine::run() {
  int64_t last_publish = 0;
  bool shutting_down = false;
  int64_t shutdown_deadline = 0;
  while (true) {
    int64_t now = now_monotonic_ns();
    heartbeat_ns_ = now;
    auto item = inbox_.pop(std::chrono::milliseconds(20));
    if (item) {
      if (auto* c = std::get_if<CapturedItem>(&*item)) {
        --frame_backlog_;
        on_captured(std::move(*c));
      } else if (auto* r = std::get_if<segment::Result>(&*item)) {
        on_result(std::move(*r));
      } else if (auto* cmd = std::get_if<EngineCommand>(&*item)) {
        if (cmd->kind == EngineCommand::Kind::Shutdown) {
          shutting_down = true;
          shutdown_deadline = now + 3000000000LL;
          if (recording_ && !stop_at_ns_) request_stop(now, "shutdown", 0);
        } else {
          on_command(std::move(*cmd));
          publish();  // [issue 4, button box] state changes reach the LEDs at once, not at the next 100 ms
        }
      }
    }
    now = now_monotonic_ns();
    tick(now);
    if (now - last_publish > 100000000LL) {
      cpu_ns_ = thread_cpu_ns();
      publish();
      last_publish = now;
    }
    if (shutting_down && (!recording_ || now > shutdown_deadline)) {
      // Results that never came (a stuck decoder) must not keep the session open: close it.
      if (recording_) maybe_finish_stop(INT64_MAX);
      break;
    }
  }
  publish();
}

void Engine::on_captured(CapturedItem&& c) {
  switch (c.kind) {
    case CapturedItem::Kind::CameraOpened: {
      {
        std::lock_guard<std::mutex> l(status_mutex_);
        st_.camera_ok = true;
        st_.format = c.format;
        st_.camera_error.clear();
      }
      publish();
      // A camera that came back may have moved: the background is learnt again.
      seg_->reset_model();
      ring_.clear();
      if (resume_when_camera_returns_ && !recording_) {
        resume_when_camera_returns_ = false;
        log_info("camera is back: resuming the recording in a new session");
        start_session(now_monotonic_ns(), "camera_returned", 0);
      }
      return;
    }
    case CapturedItem::Kind::CameraLost: {
      {
        std::lock_guard<std::mutex> l(status_mutex_);
        st_.camera_ok = false;
        st_.camera_error = c.message;
      }
      ring_.clear();
      publish();
      if (recording_ && !stop_at_ns_) {
        StoreItem ev{StoreItem::Kind::Event};
        ev.event.t_ns = c.receive_ns;
        ev.event.kind = "error";
        ev.event.detail = {{"error", "camera_lost"}, {"message", c.message}};
        recorder_.push(std::move(ev));
        resume_when_camera_returns_ = cfg_.resume_after_camera_loss;
        request_stop(c.receive_ns, "camera_lost", 0);
      }
      return;
    }
    case CapturedItem::Kind::Frame:
      break;
  }
  ++fps_in_count_;
  Entry e;
  const StreamFormat& f = st_.format;  // written only by this thread
  e.submitted = seg_->submit(c.payload, c.sequence, c.timestamp_ns, fourcc_value(f.fourcc), int(f.width), int(f.height));
  if (!e.submitted) {
    e.done = true;
    e.result.sequence = c.sequence;
    e.result.timestamp_ns = c.timestamp_ns;
    e.result.flags = kFlagNotSegmented;
    std::lock_guard<std::mutex> l(status_mutex_);
    st_.not_segmented++;
  }
  e.cap = std::move(c);
  last_frame_ts_ = e.cap.timestamp_ns;
  last_frame_seq_ = e.cap.sequence;
  {
    std::lock_guard<std::mutex> l(status_mutex_);
    st_.frames_in++;
    st_.drops += e.cap.dropped_before + e.cap.overrun_before;
    st_.overruns += e.cap.overrun_before;
  }
  // The row goes to the store now, the mask when it is made: the store never waits on the segmenter.
  if (recording_ && !(stop_at_ns_ && e.cap.timestamp_ns > stop_at_ns_)) write_row(e);
  pending_.push_back(std::move(e));
  flush_done();
}

void Engine::on_result(segment::Result&& r) {
  auto it = std::find_if(pending_.begin(), pending_.end(), [](const Entry& e) { return e.submitted && !e.done; });
  if (it == pending_.end() || it->cap.sequence != uint32_t(r.sequence)) {
    // Results are in submission order; anything else is a bug worth a log line, not a crash.
    it = std::find_if(pending_.begin(), pending_.end(),
                      [&](const Entry& e) { return e.submitted && !e.done && e.cap.sequence == uint32_t(r.sequence); });
    if (it == pending_.end()) {
      log_warn("segmenter result for unknown frame " + std::to_string(r.sequence) + ", ignoring");
      return;
    }
  }
  it->result = std::move(r);
  it->done = true;
  ++fps_out_count_;
  {
    std::lock_guard<std::mutex> l(status_mutex_);
    st_.results++;
    if (it->result.flags & segment::kFlagDecodeError) st_.corrupt++;
  }
  if (it->session && it->session == session_gen_ && recording_) write_mask(*it, true);
  flush_done();
}

void Engine::flush_done() {
  while (!pending_.empty() && pending_.front().done) {
    Entry e = std::move(pending_.front());
    pending_.pop_front();
    emit(std::move(e));
  }
  maybe_finish_stop(now_monotonic_ns());
}

// A frame whose row and mask are in the session is finished; any other goes to the pre-trigger ring.
void Engine::emit(Entry&& e) {
  if (e.session) return;
  if (recording_ && !(stop_at_ns_ && e.cap.timestamp_ns > stop_at_ns_)) {  // not expected: be safe
    write_row(e);
    return;
  }
  ring_.push_back(std::move(e));
  // [issue 4, button box] + 300 ms: a press reaches the engine some 30-80 ms after it happened (box
  // debounce, link, event loop) and the window is counted back from the press itself.
  int64_t keep_from = ring_.back().cap.timestamp_ns - int64_t(cfg_.pre_trigger_s * 1e9) - 300000000LL;
  while (!ring_.empty() && ring_.front().cap.timestamp_ns < keep_from) ring_.pop_front();
}

// Drop events and the frame's row: with its mask when the entry is done, else flagged pending.
void Engine::write_row(Entry& e) {
  e.session = session_gen_;
  if (e.cap.dropped_before) {
    StoreItem ev{StoreItem::Kind::Event};
    ev.event.t_ns = e.cap.timestamp_ns;
    ev.event.kind = "drop";
    ev.event.sequence = e.cap.sequence;
    ev.event.detail = {{"count", e.cap.dropped_before}, {"reason", "driver"},
                       {"first_missing", e.cap.sequence - e.cap.dropped_before - e.cap.overrun_before}};
    recorder_.push(std::move(ev));
  }
  if (e.cap.overrun_before) {
    StoreItem ev{StoreItem::Kind::Event};
    ev.event.t_ns = e.cap.timestamp_ns;
    ev.event.kind = "drop";
    ev.event.sequence = e.cap.sequence;
    ev.event.detail = {{"count", e.cap.overrun_before}, {"reason", "overrun"}};
    recorder_.push(std::move(ev));
  }
  {
    std::lock_guard<std::mutex> l(status_mutex_);
    st_.session_drops += e.cap.dropped_before + e.cap.overrun_before;
  }
  if (e.done && (e.result.flags & segment::kFlagDecodeError)) {
    write_mask(e, false);  // the corrupt-frame event, no row
    return;
  }
  StoreItem it{StoreItem::Kind::Frame};
  store::Frame& f = it.frame;
  f.sequence = e.cap.sequence;
  f.timestamp_ns = e.cap.timestamp_ns;
  f.receive_ns = e.cap.receive_ns;
  f.v4l2_flags = e.cap.v4l2_flags;
  if (cfg_.raw_stream) f.payload = e.cap.payload;
  if (e.done) {
    f.flags = e.result.flags;
    f.fg_fraction = e.result.fg_fraction;
    f.bbox_x = e.result.bbox.x, f.bbox_y = e.result.bbox.y, f.bbox_w = e.result.bbox.width, f.bbox_h = e.result.bbox.height;
    f.mask = std::move(e.result.encoded);
    key_frame_candidate(e);
  } else {
    f.flags = kFlagMaskPending;
  }
  recorder_.push(std::move(it));
  std::lock_guard<std::mutex> l(status_mutex_);
  st_.session_frames++;
}

// The mask of a frame whose row is already in the session (or, for a corrupt frame, its removal).
void Engine::write_mask(Entry& e, bool row_written) {
  if (e.result.flags & segment::kFlagDecodeError) {
    if (row_written) {
      StoreItem del{StoreItem::Kind::DeleteFrame};
      del.frame.sequence = e.cap.sequence;
      recorder_.push(std::move(del));
      std::lock_guard<std::mutex> l(status_mutex_);
      st_.session_frames--;
    }
    StoreItem ev{StoreItem::Kind::Event};
    ev.event.t_ns = e.cap.timestamp_ns;
    ev.event.kind = "corrupt_frame";
    ev.event.sequence = e.cap.sequence;
    ev.event.detail = {{"error", e.result.error}, {"bytes", e.cap.payload ? e.cap.payload->size() : 0}};
    recorder_.push(std::move(ev));
    std::lock_guard<std::mutex> l(status_mutex_);
    st_.session_corrupt++;
    return;
  }
  key_frame_candidate(e);
  StoreItem it{StoreItem::Kind::MaskUpdate};
  store::Frame& f = it.frame;
  f.sequence = e.cap.sequence;
  f.flags = e.result.flags;
  f.fg_fraction = e.result.fg_fraction;
  f.bbox_x = e.result.bbox.x, f.bbox_y = e.result.bbox.y, f.bbox_w = e.result.bbox.width, f.bbox_h = e.result.bbox.height;
  f.mask = std::move(e.result.encoded);
  recorder_.push(std::move(it));
}

void Engine::key_frame_candidate(const Entry& e) {
  if (!e.cap.payload) return;
  int64_t window = int64_t((e.cap.timestamp_ns - session_start_ns_) / (cfg_.key_frame_interval_s * 1e9));
  if (window != key_window_) {
    if (key_best_.valid) emit_key_frame(key_best_);
    key_best_ = KeyCandidate();
    key_window_ = window;
  }
  key_last_ = {true, 0, e.cap.sequence, e.cap.timestamp_ns, e.cap.payload};
  if (e.result.flags & (segment::kFlagWarmup | kFlagNotSegmented)) return;
  // The model maker needs the whole body: prefer the fullest view that does not touch the border.
  const cv::Rect& b = e.result.bbox;
  bool touches = b.x <= 0 || b.y <= 0 || b.x + b.width >= seg_cfg_.proc_width ||
                 (seg_cfg_.proc_height > 0 && b.y + b.height >= seg_cfg_.proc_height);
  double score = e.result.fg_fraction * (touches ? 0.5 : 1.0);
  if (score > key_best_.score) key_best_ = {true, score, e.cap.sequence, e.cap.timestamp_ns, e.cap.payload};
}

void Engine::emit_key_frame(KeyCandidate& k) {
  if (!k.valid) return;
  const StreamFormat& f = st_.format;
  StoreItem it{StoreItem::Kind::KeyFrame};
  it.sequence = k.sequence;
  it.timestamp_ns = k.timestamp_ns;
  it.width = int(f.width);
  it.height = int(f.height);
  if (f.fourcc == "YUYV") {
    if (k.payload->size() < size_t(f.width) * f.height * 2) return;
    cv::Mat yuyv(int(f.height), int(f.width), CV_8UC2, const_cast<uint8_t*>(k.payload->data()));
    cv::Mat bgr;
    cv::cvtColor(yuyv, bgr, cv::COLOR_YUV2BGR_YUYV);
    cv::imencode(".jpg", bgr, it.jpeg, {cv::IMWRITE_JPEG_QUALITY, 92});
  } else {
    it.jpeg = *k.payload;  // already a colour JPEG, as the camera made it
  }
  recorder_.push(std::move(it));
  ++key_frames_;
  k.valid = false;
}

void Engine::on_command(EngineCommand&& c) {
  switch (c.kind) {
    case EngineCommand::Kind::Start: {
      if (recording_ && !stop_at_ns_) {
        reply_({c.request, {{"ok", false}, {"error", "already recording " + recorder_.status().session}}});
        return;
      }
      if (recording_) maybe_finish_stop(INT64_MAX);
      if (!st_.camera_ok) {
        reply_({c.request, {{"ok", false}, {"error", "no camera: " + st_.camera_error}}});
        return;
      }
      {
        std::lock_guard<std::mutex> l(status_mutex_);
        st_.athlete = c.text;
        st_.disk_low = false;
      }
      start_session(c.t_ns, c.source, c.request);
      return;
    }
    case EngineCommand::Kind::Stop:
    case EngineCommand::Kind::NeedStop:
      if (c.kind == EngineCommand::Kind::NeedStop && c.text == "disk_low") {
        std::lock_guard<std::mutex> l(status_mutex_);
        st_.disk_low = true;
      }
      if (!recording_ || stop_at_ns_) {
        if (c.request) reply_({c.request, {{"ok", false}, {"error", "not recording"}}});
        return;
      }
      resume_when_camera_returns_ = false;
      request_stop(c.t_ns, c.text, c.request);
      return;
    case EngineCommand::Kind::Mark: {
      if (!recording_) {
        if (c.request) reply_({c.request, {{"ok", false}, {"error", "not recording"}}});
        return;
      }
      StoreItem ev{StoreItem::Kind::Event};
      ev.event.t_ns = c.t_ns;
      ev.event.kind = "mark";
      ev.event.sequence = last_frame_ts_ <= c.t_ns ? int64_t(last_frame_seq_) : -1;
      ev.event.detail = {{"label", c.text}, {"source", c.source}};
      recorder_.push(std::move(ev));
      if (c.request) reply_({c.request, {{"ok", true}, {"t_ns", c.t_ns}}});
      return;
    }
    case EngineCommand::Kind::Shutdown:
      return;
  }
}

void Engine::start_session(int64_t t_ns, const std::string& source, uint64_t request) {
  const StreamFormat& f = st_.format;
  session_start_ns_ = t_ns - int64_t(cfg_.pre_trigger_s * 1e9);
  session_opened_mono_ = now_monotonic_ns();
  nlohmann::json meta = {
      {"device_id", cfg_.device_id},
      {"software_version", POOLCAP_VERSION},
      {"athlete", st_.athlete},
      {"camera", {{"card", f.card}, {"driver", f.driver}, {"bus_info", f.bus_info}, {"device", cfg_.camera.device},
                  {"backend", cfg_.camera_backend}}},
      {"format", f.fourcc},
      {"width", f.width},
      {"height", f.height},
      {"fps", f.fps()},
      {"exposure_us", cfg_.camera.exposure_us},
      {"gain", cfg_.camera.gain},
      {"white_balance_k", cfg_.camera.white_balance_k},
      {"proc_width", seg_cfg_.proc_width},
      {"proc_height", seg_cfg_.proc_height ? seg_cfg_.proc_height : int(f.height * seg_cfg_.proc_width / std::max(1u, f.width))},
      {"mask_encoding", "poolcap-mask/1"},
      {"segmenter", {{"model", cfg_.model}, {"channel", cfg_.channel}, {"history", cfg_.history},
                     {"var_threshold", cfg_.var_threshold}, {"learning_rate_idle", cfg_.learning_rate_idle},
                     {"learning_rate_recording", cfg_.learning_rate_recording}, {"warmup_frames", cfg_.warmup_frames},
                     {"open_radius", cfg_.open_radius}, {"close_radius", cfg_.close_radius},
                     {"min_area_fraction", cfg_.min_area_fraction}, {"keep_largest_only", cfg_.keep_largest_only},
                     {"remove_bubbles", cfg_.remove_bubbles}, {"bubble_max_area_fraction", cfg_.bubble_max_area_fraction},
                     {"bubble_contrast", cfg_.bubble_contrast}}},
      {"pre_trigger_s", cfg_.pre_trigger_s},
      {"trigger_t_ns", t_ns},
      {"trigger_source", source},
      {"clock", "CLOCK_MONOTONIC"},
  };
  nlohmann::json surf = nlohmann::json::array();
  for (auto& [x, y] : cfg_.surface) surf.push_back({x, y});
  meta["surface"] = surf;
  nlohmann::json surf_proc = nlohmann::json::array();
  for (auto& p : seg_->surface_proc()) surf_proc.push_back({p.x, p.y});
  meta["surface_proc"] = surf_proc;
#ifdef POOLCAP_HAVE_V4L2REC
  if (cfg_.raw_stream) {
    auto info = v4l2rec::StreamInfo::for_camera(f.fourcc, f.width, f.height, uint32_t(std::lround(f.fps())), f.card,
                                                f.driver, f.bus_info);
    info.source_json = nlohmann::json({{"recorder", "poolcapd"}, {"version", POOLCAP_VERSION}}).dump();
    meta["_raw_info"] = info.to_json();  // taken out by the store thread, not stored as metadata
  }
#endif
  StoreItem open{StoreItem::Kind::Open};
  open.request = request;
  open.meta = std::move(meta);
  recorder_.push(std::move(open));
  StoreItem ev{StoreItem::Kind::Event};
  ev.event.t_ns = t_ns;
  ev.event.kind = "start";
  ev.event.detail = {{"source", source}, {"pre_trigger_s", cfg_.pre_trigger_s}};
  recorder_.push(std::move(ev));
  recording_ = true;
  ++session_gen_;
  stop_at_ns_ = 0;
  key_window_ = -1;
  key_best_ = key_last_ = KeyCandidate();
  key_frames_ = 0;
  {
    std::lock_guard<std::mutex> l(status_mutex_);
    st_.session_frames = st_.session_drops = st_.session_corrupt = 0;
    st_.session_started_ns = session_start_ns_;
  }
  seg_->set_recording(true);
  publish();  // the LEDs follow the state at once, not at the next status tick
  // The pre-trigger window goes in first: the session begins before the button was pressed.
  while (!ring_.empty()) {
    Entry e = std::move(ring_.front());
    ring_.pop_front();
    if (e.cap.timestamp_ns >= session_start_ns_) write_row(e);
  }
  // Frames captured before the press whose masks are still being made: rows now, masks later.
  for (auto& e : pending_)
    if (e.cap.timestamp_ns >= session_start_ns_) write_row(e);
}

void Engine::request_stop(int64_t t_ns, const std::string& reason, uint64_t request) {
  stop_at_ns_ = std::max<int64_t>(t_ns, 1);
  stop_asked_ns_ = now_monotonic_ns();
  stop_reason_ = reason;
  stop_request_ = request;
  maybe_finish_stop(stop_asked_ns_);
}

void Engine::maybe_finish_stop(int64_t now) {
  if (!recording_ || !stop_at_ns_) return;
  // Frames captured before the stop still belong to the session: wait for their masks (briefly).
  bool waiting = std::any_of(pending_.begin(), pending_.end(),
                             [&](const Entry& e) { return e.session == session_gen_ && !e.done; });
  if (waiting && now != INT64_MAX && now - stop_asked_ns_ < 2000000000LL) return;
  if (key_best_.valid) emit_key_frame(key_best_);
  else if (key_frames_ == 0 && key_last_.valid) emit_key_frame(key_last_);
  StoreItem close{StoreItem::Kind::Close};
  close.request = stop_request_;
  close.reason = stop_reason_;
  recorder_.push(std::move(close));
  recording_ = false;
  stop_at_ns_ = 0;
  seg_->set_recording(false);
  publish();
  {
    std::lock_guard<std::mutex> l(status_mutex_);
    st_.last_stop_reason = stop_reason_;
  }
  if (restart_after_stop_) {
    restart_after_stop_ = false;
    start_session(now_monotonic_ns(), "max_session_s", 0);
  }
}

void Engine::tick(int64_t now) {
  maybe_finish_stop(now);
  if (recording_ && !stop_at_ns_ && now - session_opened_mono_ > int64_t(cfg_.max_session_s * 1e9)) {
    restart_after_stop_ = true;
    request_stop(now, "max_session_s", 0);
  }
  if (fps_window_start_ == 0) fps_window_start_ = now;
  if (now - fps_window_start_ >= 1000000000LL) {
    double s = double(now - fps_window_start_) / 1e9;
    std::lock_guard<std::mutex> l(status_mutex_);
    st_.fps_in = fps_in_count_ / s;
    st_.fps_out = fps_out_count_ / s;
    fps_in_count_ = fps_out_count_ = 0;
    fps_window_start_ = now;
  }
}

void Engine::publish() {
  std::lock_guard<std::mutex> l(status_mutex_);
  st_.state = !st_.camera_ok ? (recording_ ? "recording" : "waiting_for_camera") : (recording_ ? "recording" : "idle");
  st_.ring_frames = ring_.size();
  st_.ring_seconds = ring_.size() > 1 ? double(ring_.back().cap.timestamp_ns - ring_.front().cap.timestamp_ns) / 1e9 : 0;
}

}  // namespace poolcap::daemon
