// The replayed V4L2 capture device: what the kernel's video node, the V4L2 core and a UVC-like
// vb2 driver do together, for one device path, inside the client's process.
//
// Each open() is a file handle whose descriptor is one end of an AF_UNIX socket pair; the device
// keeps the other end and makes the client's end readable while a buffer is ready to dequeue
// (POLLIN) and raises out-of-band data while an event is pending (POLLPRI). poll, select,
// epoll and O_NONBLOCK therefore work unchanged.
#pragma once

#include <linux/videodev2.h>
#include <poolcap/v4l2rec.h>
#include <sys/stat.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "config.h"
#include "controls.h"
#include "sensor.h"

namespace poolcap::replay {

struct FileHandle {
  int fd = -1;    // the client's first descriptor (the socket end it polls)
  int peer = -1;  // our end
  int refs = 1;   // descriptors referring to this handle (dup)
  v4l2_priority prio = V4L2_PRIORITY_DEFAULT;
  std::map<uint32_t, uint32_t> ctrl_subs;  // control id -> V4L2_EVENT_SUB_FL_*
  std::deque<v4l2_event> events;
  uint32_t event_seq = 0;
  bool sig_in = false, sig_pri = false;  // what the socket currently signals
};

struct Buffer {
  enum State { Dequeued, Queued, Done };
  uint32_t index = 0;
  State state = Dequeued;
  int memfd = -1;           // MMAP memory (also what EXPBUF exports)
  uint8_t* mem = nullptr;   // our mapping of it
  size_t length = 0;
  unsigned long userptr = 0;  // USERPTR memory, as last queued
  int mappings = 0;
  v4l2_buffer last{};       // what QUERYBUF / DQBUF report
};

struct Stats {
  uint64_t delivered = 0, dropped_injected = 0, dropped_no_buffer = 0, corrupted = 0;
};

class Device {
 public:
  // The process's replay device, or nullptr when POOLCAP_REPLAY_FILE is unset. A broken
  // configuration or recording prints one clear message and also yields nullptr.
  static Device* instance();
  static Device* existing();  // the device if it was already made, else nullptr (cheap)
  explicit Device(Config cfg);  // throws std::exception with a message for the user
  ~Device();

  const Config& config() const { return cfg_; }
  const v4l2rec::StreamInfo& info() const { return reader_->info(); }
  bool vanished() const { return vanished_.load(); }
  // False while unplugged; a vanished device whose POOLCAP_REPLAY_RETURN_AFTER_MS has passed is
  // plugged back in first (a fresh device to open: no buffers, not streaming, vanishing once only).
  bool present();
  dev_t rdev() const;
  void fill_stat(struct stat* st) const;

  // The entry points of the interposed libc functions. Each returns what the libc function
  // returns and sets errno on failure.
  int open(int flags);
  bool owns(int fd) const;
  int close(int fd);
  int dup_registered(int oldfd, int newfd);  // newfd now refers to oldfd's handle
  void forget(int fd);                       // fd was closed behind our back (dup2 onto it)
  int ioctl(int fd, unsigned long request, void* arg);
  void* mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset);
  void munmap_notify(void* addr, size_t length);
  Stats stats() const;

 private:
  using Lock = std::unique_lock<std::mutex>;
  int dispatch(Lock& lk, FileHandle& fh, int fd, unsigned request, void* arg);
  void release(int fd);  // fd no longer refers to its handle (closed or replaced)
  // device identity, formats, parameters, inputs, priority
  int querycap(v4l2_capability& c) const;
  int enum_fmt(v4l2_fmtdesc& f) const;
  int enum_framesizes(v4l2_frmsizeenum& f) const;
  int enum_frameintervals(v4l2_frmivalenum& f) const;
  int g_fmt(v4l2_format& f) const;
  int try_fmt(v4l2_format& f) const;
  int s_fmt(FileHandle& fh, v4l2_format& f);
  int g_parm(v4l2_streamparm& p) const;
  int s_parm(FileHandle& fh, v4l2_streamparm& p);
  int enuminput(v4l2_input& in) const;
  int s_priority(FileHandle& fh, uint32_t prio);
  v4l2_priority max_priority() const;
  bool prio_ok(const FileHandle& fh) const { return fh.prio >= max_priority(); }
  // controls and events (device_controls.cpp)
  int g_ctrl(v4l2_control& c) const;
  int s_ctrl(FileHandle& fh, v4l2_control& c);
  int ext_ctrls(FileHandle& fh, v4l2_ext_controls& cs, unsigned request);
  void control_changed(FileHandle* from, const Ctrl& c, uint32_t changes);
  int subscribe(FileHandle& fh, const v4l2_event_subscription& s);
  int unsubscribe(FileHandle& fh, const v4l2_event_subscription& s);
  int dqevent(Lock& lk, FileHandle& fh, int fd, v4l2_event& ev);
  void queue_ctrl_event(FileHandle& fh, const Ctrl& c, uint32_t changes);
  // buffers and streaming (device_buffers.cpp)
  int reqbufs(FileHandle& fh, v4l2_requestbuffers& r);
  int create_bufs(FileHandle& fh, v4l2_create_buffers& c);
  int querybuf(v4l2_buffer& b) const;
  int qbuf(FileHandle& fh, v4l2_buffer& b);
  int dqbuf(Lock& lk, FileHandle& fh, int fd, v4l2_buffer& b);
  int expbuf(FileHandle& fh, v4l2_exportbuffer& e);
  int streamon(FileHandle& fh, const uint32_t* type);
  int streamoff(FileHandle& fh, const uint32_t* type);
  int allocate(uint32_t count, uint32_t memory, size_t size);
  void free_buffers();
  void stop_streaming();
  void fill_buffer_info(const Buffer& b, v4l2_buffer& out) const;
  size_t buffer_size() const;
  uint32_t caps_for_reqbufs() const;
  // frame production
  void pacer_main();
  void produce_ready(int64_t now);  // unpaced: fill every queued buffer now
  void log_drop(const Frame& f, int64_t now);
  void produce(const Frame& f, int64_t now);
  void vanish();
  void signal(FileHandle& fh);
  int wait_ready(Lock& lk, int fd, short events);  // one blocking wait; EINTR on a signal
  void signal_owner() { if (owner_) signal(*owner_); }

  Config cfg_;
  std::unique_ptr<v4l2rec::Reader> reader_;
  std::unique_ptr<Controls> controls_;
  std::unique_ptr<Sensor> sensor_;
  mutable std::mutex mu_;
  std::condition_variable cv_;         // DQBUF / DQEVENT waiters
  std::condition_variable pacer_cv_;   // the pacer thread
  std::map<int, std::shared_ptr<FileHandle>> fds_;  // every descriptor of every handle
  std::vector<std::shared_ptr<FileHandle>> handles_;
  v4l2_pix_format fmt_{};
  v4l2_fract interval_{};
  uint32_t ts_flags_ = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
  size_t max_payload_ = 0;
  // the buffer queue (one per device, owned by the handle that allocated it)
  FileHandle* owner_ = nullptr;
  uint32_t memory_ = 0;
  std::vector<Buffer> buffers_;
  std::map<void*, std::pair<uint32_t, size_t>> mappings_;  // client mapping -> (buffer, length)
  std::deque<uint32_t> queued_, done_;
  bool streaming_ = false;
  int64_t hold_until_ = 0;  // no frame before this (a stall)
  int64_t last_qbuf_ns_ = 0;  // when the client last queued a buffer (for the drop log)
  Stats stats_;
  std::atomic<bool> vanished_{false};
  bool vanish_pending_ = false;  // unplugged once the client has dequeued what it was given
  int64_t vanished_at_ns_ = 0;
  bool quit_ = false;
  std::thread pacer_;
};

int64_t monotonic_ns();

}  // namespace poolcap::replay
