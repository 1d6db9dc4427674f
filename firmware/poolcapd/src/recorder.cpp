#include "recorder.h"

#include <pthread.h>

#include <sys/statvfs.h>
#include <time.h>

#include <algorithm>

#include "log.h"

namespace poolcap::daemon {

static int64_t thread_cpu_ns() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return int64_t(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

Recorder::Recorder(std::string root, store::Options options, std::function<void(Reply&&)> reply,
                   std::function<void(EngineCommand&&)> to_engine)
    : root_(std::move(root)), opt_(std::move(options)), reply_(std::move(reply)), to_engine_(std::move(to_engine)) {}

Recorder::~Recorder() { stop(); }

void Recorder::start() {
  running_ = true;
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "pcd-store");  // for top -H and perf
    run();
  });
}

void Recorder::stop() {
  if (!thread_.joinable()) return;
  running_ = false;
  thread_.join();
}

uint64_t Recorder::free_bytes() const {
  struct statvfs v;
  if (::statvfs(root_.c_str(), &v) != 0) return 0;
  return uint64_t(v.f_bavail) * v.f_frsize;
}

RecorderStatus Recorder::status() const {
  std::lock_guard<std::mutex> l(status_mutex_);
  return status_;
}

void Recorder::run() {
  int64_t last_space_check = 0;
  while (running_ || inbox_.size() > 0) {
    heartbeat_ns_ = now_monotonic_ns();
    auto it = inbox_.pop(std::chrono::milliseconds(10));
    if (it) handle(*it);
    if (!writer_) {
      retry_unclosed();
      continue;
    }
    int64_t now = now_monotonic_ns();
    try {
      if (writer_->commit(now)) {
        const auto& s = writer_->stats();
        std::lock_guard<std::mutex> l(status_mutex_);
        status_.frames = s.frames;
        status_.mask_bytes = s.mask_bytes;
        status_.last_commit_ms = s.commit_ms.back();
        status_.max_commit_ms = std::max(status_.max_commit_ms, s.commit_ms.back());
      }
      if (now - last_space_check > 100000000LL) {  // statvfs at most 10 times a second
        last_space_check = now;
        uint64_t free = writer_->free_bytes();
        {
          std::lock_guard<std::mutex> l(status_mutex_);
          status_.free_bytes = free;
        }
        if (free < opt_.reserve_bytes && !stop_requested_) {
          stop_requested_ = true;
          low_latched_ = true;
          log_err("store: " + std::to_string(free >> 20) + " MiB free, below the reserve of " +
                  std::to_string(opt_.reserve_bytes >> 20) + " MiB: stopping the recording");
          store::Event e;
          e.t_ns = now;
          e.kind = "error";
          e.detail = {{"error", "disk_low"}, {"free_bytes", free}, {"reserve_bytes", opt_.reserve_bytes}};
          writer_->add_event(e);
          to_engine_({EngineCommand::Kind::NeedStop, 0, now, "disk_low", "store"});
        }
      }
    } catch (const std::exception& e) {
      fail(e.what());
    }
  }
  if (writer_) close_session("shutdown", 0);
}

// A write failed (disk full despite the reserve, I/O error): keep what is committed, close if we
// can, otherwise leave the session to recovery at the next start. Never delete anything.
void Recorder::fail(const std::string& what) {
  log_err("store: " + what);
  {
    std::lock_guard<std::mutex> l(status_mutex_);
    status_.last_error = what;
  }
  try {
    store::Event e;
    e.t_ns = now_monotonic_ns();
    e.kind = "error";
    e.detail = {{"error", "store_write_failed"}, {"message", what}};
    writer_->add_event(e);
    writer_->close(store::State::Complete);
  } catch (const std::exception& e2) {
    unclosed_ = true;
    log_err(std::string("store: could not close the session; it will be closed when there is space again: ") + e2.what());
  }
  writer_.reset();
  std::lock_guard<std::mutex> l(status_mutex_);
  status_.session.clear();
  if (!stop_requested_) to_engine_({EngineCommand::Kind::NeedStop, 0, now_monotonic_ns(), "store_error", "store"});
  stop_requested_ = true;
}

// A session whose close failed (no space for the WAL checkpoint) has no manifest, so sync cannot
// serve it. Once there is room again (synced sessions deleted), close it as recovery would.
void Recorder::retry_unclosed() {
  if (!unclosed_) return;
  int64_t now = now_monotonic_ns();
  if (now - last_recovery_try_ < 10000000000LL || free_bytes() < opt_.reserve_bytes) return;
  last_recovery_try_ = now;
  bool all = true;
  for (auto& r : store::recover(root_)) {
    log_info("store: " + r.name + " closed as " + r.state + ": " + r.note);
    all &= r.state != "recovered" || r.integrity_ok;
  }
  unclosed_ = !all;
}

void Recorder::close_session(const std::string& reason, uint64_t request) {
  if (!writer_) {
    if (request) reply_({request, {{"ok", false}, {"error", "not recording"}}});
    return;
  }
  std::string name = writer_->name();
  try {
    store::Event e;
    e.t_ns = now_monotonic_ns();
    e.kind = "stop";
    e.detail = {{"reason", reason}};
    writer_->add_event(e);
    auto m = writer_->close(store::State::Complete);
    log_info("session " + name + " closed (" + reason + "): " + std::to_string(m.value("frames", 0)) + " frames");
    reply_({request, {{"ok", true}, {"session", name}, {"frames", m.value("frames", 0)}, {"state", m.value("state", "")},
                      {"reason", reason}, {"event", "session_closed"}}});
    std::lock_guard<std::mutex> l(status_mutex_);
    status_.sessions_closed++;
  } catch (const std::exception& ex) {
    unclosed_ = true;
    log_err("store: closing " + name + ": " + ex.what() + "; it will be closed when there is space again");
    reply_({request, {{"ok", false}, {"error", std::string("closing ") + name + ": " + ex.what()}, {"event", "session_closed"}}});
  }
  writer_.reset();
  std::lock_guard<std::mutex> l(status_mutex_);
  status_.session.clear();
}

void Recorder::handle(StoreItem& it) {
  heartbeat_ns_ = now_monotonic_ns();
  cpu_ns_ = thread_cpu_ns();
  switch (it.kind) {
    case StoreItem::Kind::Open: {
      if (writer_) close_session("new session", 0);
      stop_requested_ = false;
      uint64_t free = free_bytes();
      // After a stop for low space, closing the session frees a little (the WAL): without this
      // margin a new session would start and stop again at once.
      uint64_t need = low_latched_ ? opt_.reserve_bytes + opt_.reserve_bytes / 2 : opt_.reserve_bytes;
      if (free >= need) low_latched_ = false;
      if (free < need) {
        std::string e = "disk low: " + std::to_string(free >> 20) + " MiB free, need " + std::to_string(need >> 20) +
                        " MiB (store.reserve_mb " + std::to_string(opt_.reserve_bytes >> 20) +
                        (low_latched_ ? " + 50 % after a stop for low space" : "") +
                        "); free space or let the laptop sync so acknowledged sessions can go";
        reply_({it.request, {{"ok", false}, {"error", e}}});
        stop_requested_ = true;
        to_engine_({EngineCommand::Kind::NeedStop, 0, now_monotonic_ns(), "disk_low", "store"});
        return;
      }
      try {
        store::Options o = opt_;
        if (it.meta.contains("_raw_info")) {
          o.raw_stream = true;
          o.raw_info_json = it.meta["_raw_info"].get<std::string>();
          it.meta.erase("_raw_info");
        }
        writer_ = std::make_unique<store::SessionWriter>(root_, int64_t(time(nullptr)), it.meta, o);
        log_info("session " + writer_->name() + " started");
        {
          std::lock_guard<std::mutex> l(status_mutex_);
          status_.session = writer_->name();
          status_.frames = status_.mask_bytes = 0;
          status_.max_commit_ms = 0;
          status_.last_error.clear();
        }
        reply_({it.request, {{"ok", true}, {"session", writer_->name()}, {"event", "session_started"}}});
      } catch (const std::exception& e) {
        log_err(std::string("store: cannot create a session: ") + e.what());
        writer_.reset();
        reply_({it.request, {{"ok", false}, {"error", std::string("cannot create a session: ") + e.what()}}});
        stop_requested_ = true;
        to_engine_({EngineCommand::Kind::NeedStop, 0, now_monotonic_ns(), "store_error", "store"});
      }
      return;
    }
    case StoreItem::Kind::Close:
      close_session(it.reason, it.request);
      return;
    default:
      break;
  }
  if (!writer_) return;  // the session already ended (disk low, store error): discarded, counted by the engine
  try {
    switch (it.kind) {
      case StoreItem::Kind::Frame: writer_->add_frame(it.frame); break;
      case StoreItem::Kind::MaskUpdate: {
        const store::Frame& f = it.frame;
        writer_->update_mask(f.sequence, f.flags, f.fg_fraction, f.bbox_x, f.bbox_y, f.bbox_w, f.bbox_h, f.mask);
        break;
      }
      case StoreItem::Kind::DeleteFrame: writer_->delete_frame(it.frame.sequence); break;
      case StoreItem::Kind::Event: writer_->add_event(it.event); break;
      case StoreItem::Kind::KeyFrame: writer_->add_key_frame(it.sequence, it.timestamp_ns, it.width, it.height, it.jpeg); break;
      default: break;
    }
  } catch (const std::exception& e) {
    fail(e.what());
  }
}

}  // namespace poolcap::daemon
