// Buffers and streaming, as vb2 does them for a UVC camera: MMAP (memfd-backed, exportable) and
// USERPTR memory, one queue per device owned by the handle that allocated it, and the pacer that
// "captures" a frame into the oldest queued buffer when it is due (or drops it if none is queued).
#include <fcntl.h>
#include <poll.h>
#include <sys/mman.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

#include "device.h"
#include "real.h"

namespace poolcap::replay {

namespace {

constexpr uint32_t kMaxBuffers = 32;  // UVC_MAX_VIDEO_BUFFERS
// Fewer than this are raised to it (drivers may: the count REQBUFS returns is the driver's).
// It keeps a client that asks for 2 from losing frames each time it is descheduled briefly.
constexpr uint32_t kMinBuffers = 4;

size_t page_align(size_t n) {
  const size_t pg = size_t(sysconf(_SC_PAGESIZE));
  return (n + pg - 1) / pg * pg;
}

bool is_capture(uint32_t type) { return type == V4L2_BUF_TYPE_VIDEO_CAPTURE; }
bool memory_ok(uint32_t m) { return m == V4L2_MEMORY_MMAP || m == V4L2_MEMORY_USERPTR; }

// Whether every page of [p, p+n) is mapped in this process (what the kernel checks by pinning).
bool user_memory_mapped(unsigned long p, size_t n) {
  const unsigned long pg = static_cast<unsigned long>(sysconf(_SC_PAGESIZE));
  const unsigned long start = p / pg * pg;
  const size_t len = page_align(p + n - start);
  std::vector<unsigned char> vec(len / pg);
  return mincore(reinterpret_cast<void*>(start), len, vec.data()) == 0;
}

// Copy into client memory without crashing on a read-only or vanished mapping (EFAULT instead).
bool copy_to_user(void* dst, const void* src, size_t n) {
  iovec local{const_cast<void*>(src), n}, remote{dst, n};
  return process_vm_writev(getpid(), &local, 1, &remote, 1, 0) == ssize_t(n);
}

}  // namespace

size_t Device::buffer_size() const { return std::max<size_t>(fmt_.sizeimage, max_payload_); }

uint32_t Device::caps_for_reqbufs() const {
  return V4L2_BUF_CAP_SUPPORTS_MMAP | V4L2_BUF_CAP_SUPPORTS_USERPTR | V4L2_BUF_CAP_SUPPORTS_ORPHANED_BUFS;
}

int Device::allocate(uint32_t count, uint32_t memory, size_t size) {
  size_t offset = 0;
  for (const auto& b : buffers_) offset = std::max(offset, size_t(b.last.m.offset) + page_align(b.length));
  for (uint32_t i = 0; i < count; ++i) {
    Buffer b;
    b.index = uint32_t(buffers_.size());
    b.length = size;
    if (memory == V4L2_MEMORY_MMAP) {
      b.memfd = memfd_create("poolcap-v4l2replay-buffer", MFD_CLOEXEC);
      if (b.memfd < 0 || ftruncate(b.memfd, off_t(page_align(size))) != 0) {
        if (b.memfd >= 0) real::close(b.memfd);
        return ENOMEM;
      }
      void* p = real::mmap(nullptr, page_align(size), PROT_READ | PROT_WRITE, MAP_SHARED, b.memfd, 0);
      if (p == MAP_FAILED) {
        real::close(b.memfd);
        return ENOMEM;
      }
      b.mem = static_cast<uint8_t*>(p);
    }
    std::memset(&b.last, 0, sizeof b.last);
    b.last.index = b.index;
    b.last.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.last.memory = memory;
    b.last.length = uint32_t(size);
    b.last.field = V4L2_FIELD_NONE;
    b.last.flags = ts_flags_;
    if (memory == V4L2_MEMORY_MMAP) b.last.m.offset = uint32_t(offset);
    offset += page_align(size);
    buffers_.push_back(b);
  }
  memory_ = memory;
  return 0;
}

void Device::free_buffers() {
  for (auto& b : buffers_) {
    // Client mappings stay valid (orphaned buffers): the memfd pages live while mapped.
    if (b.mem) real::munmap(b.mem, page_align(b.length));
    if (b.memfd >= 0) real::close(b.memfd);
  }
  buffers_.clear();
  mappings_.clear();
  queued_.clear();
  done_.clear();
  memory_ = 0;
}

void Device::stop_streaming() {
  if (streaming_ && cfg_.verbose)
    std::fprintf(stderr, "poolcap-v4l2replay: stream off: %llu delivered, %llu dropped (injected), "
                 "%llu dropped (no buffer queued), %llu corrupted\n",
                 (unsigned long long)stats_.delivered, (unsigned long long)stats_.dropped_injected,
                 (unsigned long long)stats_.dropped_no_buffer, (unsigned long long)stats_.corrupted);
  streaming_ = false;
  queued_.clear();
  done_.clear();
  for (auto& b : buffers_) {
    b.state = Buffer::Dequeued;
    b.last.bytesused = 0;
    b.last.sequence = 0;
    b.last.timestamp = {0, 0};
    b.last.flags = ts_flags_;
  }
  signal_owner();
  cv_.notify_all();
}

void Device::fill_buffer_info(const Buffer& b, v4l2_buffer& out) const {
  out = b.last;
  out.flags &= ~(V4L2_BUF_FLAG_QUEUED | V4L2_BUF_FLAG_DONE | V4L2_BUF_FLAG_MAPPED);
  if (b.state == Buffer::Queued) out.flags |= V4L2_BUF_FLAG_QUEUED;
  if (b.state == Buffer::Done) out.flags |= V4L2_BUF_FLAG_DONE;
  if (b.mappings > 0) out.flags |= V4L2_BUF_FLAG_MAPPED;
  if (memory_ == V4L2_MEMORY_USERPTR) out.m.userptr = b.userptr;
}

int Device::reqbufs(FileHandle& fh, v4l2_requestbuffers& r) {
  if (!is_capture(r.type)) return EINVAL;
  r.capabilities = caps_for_reqbufs();
  r.flags = 0;
  std::memset(r.reserved, 0, sizeof r.reserved);
  if (!memory_ok(r.memory)) return EINVAL;
  if (owner_ && owner_ != &fh) return EBUSY;
  if (!prio_ok(fh)) return EBUSY;
  if (streaming_) return EBUSY;
  free_buffers();
  owner_ = nullptr;
  if (r.count == 0) return 0;
  const uint32_t n = std::clamp(r.count, kMinBuffers, kMaxBuffers);
  if (int e = allocate(n, r.memory, buffer_size())) {
    free_buffers();
    return e;
  }
  owner_ = &fh;
  r.count = n;
  return 0;
}

int Device::create_bufs(FileHandle& fh, v4l2_create_buffers& c) {
  if (!is_capture(c.format.type)) return EINVAL;
  c.capabilities = caps_for_reqbufs();
  c.flags = 0;
  std::memset(c.reserved, 0, sizeof c.reserved);
  if (!memory_ok(c.memory)) return EINVAL;
  if (owner_ && owner_ != &fh) return EBUSY;
  if (!prio_ok(fh)) return EBUSY;
  if (!buffers_.empty() && c.memory != memory_) return EINVAL;
  c.index = uint32_t(buffers_.size());
  if (c.count == 0) return 0;
  // As uvc_queue_setup: a requested size below what a frame needs is refused.
  if (c.format.fmt.pix.sizeimage < fmt_.sizeimage) return EINVAL;
  const uint32_t room = kMaxBuffers - uint32_t(buffers_.size());
  if (room == 0) return ENOBUFS;
  const uint32_t n = std::min(c.count, room);
  if (int e = allocate(n, c.memory, std::max<size_t>(c.format.fmt.pix.sizeimage, buffer_size()))) return e;
  owner_ = &fh;
  c.count = n;
  return 0;
}

int Device::querybuf(v4l2_buffer& b) const {
  if (!is_capture(b.type)) return EINVAL;
  if (b.index >= buffers_.size()) return EINVAL;
  fill_buffer_info(buffers_[b.index], b);
  return 0;
}

int Device::qbuf(FileHandle& fh, v4l2_buffer& b) {
  if (!is_capture(b.type)) return EINVAL;
  if (buffers_.empty() || b.index >= buffers_.size()) return EINVAL;
  if (owner_ != &fh) return EBUSY;
  if (b.memory != memory_) return EINVAL;
  Buffer& x = buffers_[b.index];
  if (x.state != Buffer::Dequeued) return EINVAL;
  if (memory_ == V4L2_MEMORY_USERPTR) {
    if (!b.m.userptr || b.length < buffer_size()) return EINVAL;
    if (!user_memory_mapped(b.m.userptr, b.length)) return EFAULT;  // get_user_pages would fail
    x.userptr = b.m.userptr;
    x.last.length = b.length;
  }
  x.state = Buffer::Queued;
  x.last.bytesused = 0;
  x.last.sequence = 0;
  x.last.timestamp = {0, 0};
  x.last.flags = ts_flags_;
  queued_.push_back(x.index);
  last_qbuf_ns_ = monotonic_ns();
  fill_buffer_info(x, b);
  if (streaming_ && cfg_.pacing == Pacing::Unpaced) {
    const int64_t now = monotonic_ns();
    if (hold_until_ <= now) produce_ready(now);
    else pacer_cv_.notify_all();
  } else if (streaming_ && queued_.size() == 1) {
    pacer_cv_.notify_all();  // a frame may be waiting for a buffer
  }
  return 0;
}

int Device::dqbuf(Lock& lk, FileHandle& fh, int fd, v4l2_buffer& b) {
  if (!is_capture(b.type)) return EINVAL;
  if (owner_ && owner_ != &fh) return EBUSY;
  if (b.memory != memory_ || buffers_.empty()) return EINVAL;
  for (;;) {
    if (vanished_) return ENODEV;
    if (!streaming_) return EINVAL;
    if (!done_.empty()) break;
    if (real::fcntl(fd, F_GETFL, 0) & O_NONBLOCK) return EAGAIN;
    if (int e = wait_ready(lk, fd, POLLIN)) return e;
  }
  Buffer& x = buffers_[done_.front()];
  done_.pop_front();
  x.state = Buffer::Dequeued;
  fill_buffer_info(x, b);
  signal(fh);
  if (vanish_pending_ && done_.empty()) vanish();
  return 0;
}

int Device::wait_ready(Lock& lk, int fd, short events) {
  // Wait on the client's own descriptor, as the kernel sleeps in the ioctl: a signal interrupts
  // it with EINTR. The timeout re-checks the state (a STREAMOFF from another thread raises
  // nothing on this socket); a wake-up for the other kind of readiness waits on the condition.
  lk.unlock();
  pollfd p{fd, events, 0};
  const int r = ::poll(&p, 1, 100);
  const int err = errno;
  lk.lock();
  if (r < 0 && err == EINTR) return EINTR;
  if (r > 0 && !(p.revents & (POLLHUP | POLLERR))) cv_.wait_for(lk, std::chrono::milliseconds(10));
  return 0;
}

int Device::expbuf(FileHandle& fh, v4l2_exportbuffer& e) {
  (void)fh;
  if (!is_capture(e.type)) return EINVAL;
  if (memory_ != V4L2_MEMORY_MMAP || e.index >= buffers_.size() || e.plane != 0) return EINVAL;
  if (e.flags & ~(O_CLOEXEC | O_ACCMODE)) return EINVAL;
  // A new open file description of the buffer's memory, as a dma-buf export gives.
  char path[64];
  std::snprintf(path, sizeof path, "/proc/self/fd/%d", buffers_[e.index].memfd);
  int fd = real::open(path, (e.flags & (O_CLOEXEC | O_ACCMODE)) | O_RDWR, 0);
  if (fd < 0) fd = real::fcntl(buffers_[e.index].memfd, (e.flags & O_CLOEXEC) ? F_DUPFD_CLOEXEC : F_DUPFD, 0);
  if (fd < 0) return errno;
  e.fd = fd;
  std::memset(e.reserved, 0, sizeof e.reserved);
  return 0;
}

int Device::streamon(FileHandle& fh, const uint32_t* type) {
  if (!is_capture(*type)) return EINVAL;
  if (owner_ && owner_ != &fh) return EBUSY;
  if (!prio_ok(fh)) return EBUSY;
  if (buffers_.empty()) return EINVAL;
  if (streaming_) return 0;
  const auto& rec = info().format;
  if (fmt_.pixelformat != rec.fourcc || fmt_.width != rec.width || fmt_.height != rec.height) {
    std::fprintf(stderr, "poolcap-v4l2replay: %s holds %s %ux%u only; the client selected %s %ux%u\n",
                 cfg_.file.c_str(), v4l2rec::fourcc_string(rec.fourcc).c_str(), rec.width, rec.height,
                 v4l2rec::fourcc_string(fmt_.pixelformat).c_str(), fmt_.width, fmt_.height);
    return EIO;
  }
  streaming_ = true;
  const int64_t now = monotonic_ns();
  sensor_->start(now);
  hold_until_ = 0;
  if (cfg_.pacing == Pacing::Unpaced) produce_ready(now);
  pacer_cv_.notify_all();
  return 0;
}

int Device::streamoff(FileHandle& fh, const uint32_t* type) {
  if (!is_capture(*type)) return EINVAL;
  if (owner_ && owner_ != &fh) return EBUSY;
  if (!prio_ok(fh)) return EBUSY;
  stop_streaming();
  pacer_cv_.notify_all();
  return 0;
}

// ------------------------------------------------------------------------- frame production

void Device::produce_ready(int64_t now) {
  Frame f;
  while (streaming_ && !vanished_ && !vanish_pending_ && !queued_.empty() && hold_until_ <= now && sensor_->next(f)) produce(f, now);
}

void Device::produce(const Frame& f, int64_t now) {
  if (cfg_.vanish_after >= 0 && stats_.delivered >= uint64_t(cfg_.vanish_after)) {
    // Frame N+1 is due: the camera is unplugged. The client still dequeues the N it was given
    // (they were done before the unplug), then every call answers ENODEV.
    vanish_pending_ = true;
    if (done_.empty()) vanish();
    return;
  }
  sensor_->consume(f, now);
  if (f.stall_ms) hold_until_ = std::max(now, f.due_ns) + int64_t(f.stall_ms) * 1000000;
  if (f.drop) {
    stats_.dropped_injected++;
    return;
  }
  if (queued_.empty()) {  // the client had no buffer queued: the driver drops the frame
    stats_.dropped_no_buffer++;
    log_drop(f, now);
    return;
  }
  Buffer& b = buffers_[queued_.front()];
  queued_.pop_front();
  uint8_t* dst = memory_ == V4L2_MEMORY_MMAP ? b.mem : reinterpret_cast<uint8_t*>(b.userptr);
  const size_t cap = memory_ == V4L2_MEMORY_MMAP ? b.length : b.last.length;
  const size_t n = std::min<size_t>(f.size, cap);
  uint32_t flags = ts_flags_ | (f.flags & V4L2_BUF_FLAG_ERROR);
  if (memory_ == V4L2_MEMORY_MMAP) std::memcpy(dst, f.data, n);
  else if (!copy_to_user(dst, f.data, n)) flags |= V4L2_BUF_FLAG_ERROR;
  if (n < f.size) flags |= V4L2_BUF_FLAG_ERROR;  // could not hold it all
  if (f.corrupt && n && !(flags & V4L2_BUF_FLAG_ERROR)) {
    // A damaged transfer: a window in the middle of the payload is garbage.
    const size_t len = std::min<size_t>(256, std::max<size_t>(1, n / 4));
    for (size_t i = n / 2; i < std::min(n, n / 2 + len); ++i) dst[i] ^= 0x5a;
    stats_.corrupted++;
  }
  const int64_t ts = cfg_.clock == Clock::Delivery ? now : f.timestamp_ns;
  b.last.bytesused = uint32_t(n);
  b.last.flags = flags;
  b.last.field = f.field ? f.field : uint32_t(V4L2_FIELD_NONE);
  b.last.sequence = f.sequence;
  b.last.timestamp.tv_sec = ts / 1000000000;
  b.last.timestamp.tv_usec = (ts % 1000000000) / 1000;
  b.state = Buffer::Done;
  done_.push_back(b.index);
  stats_.delivered++;
  signal_owner();
  cv_.notify_all();
}

// POOLCAP_REPLAY_DROP_LOG: who was late when a frame was lost. The client, if it had not queued a
// buffer for longer than its queue lasts; this thread as well, if it produced the frame well after
// it was due (then the whole process, or the machine, was not running). One line per frame:
//   t_ms=<CLOCK_MONOTONIC> sequence=<N> client_idle_ms=<since the last QBUF> late_ms=<after due> waiting=<filled, not dequeued>
void Device::log_drop(const Frame& f, int64_t now) {
  if (cfg_.drop_log.empty()) return;
  FILE* out = std::fopen(cfg_.drop_log.c_str(), "a");
  if (!out) return;  // a diagnostic: never a reason to fail the stream
  std::fprintf(out, "t_ms=%.3f sequence=%u client_idle_ms=%.3f late_ms=%.3f waiting=%zu\n", now / 1e6, f.sequence,
               last_qbuf_ns_ ? (now - last_qbuf_ns_) / 1e6 : -1.0, f.due_ns ? (now - f.due_ns) / 1e6 : 0.0, done_.size());
  std::fclose(out);
}

void Device::pacer_main() {
  Lock lk(mu_);
  while (!quit_) {
    Frame f;
    if (!streaming_ || vanished_ || vanish_pending_ || !sensor_->next(f)) {
      pacer_cv_.wait(lk);
      continue;
    }
    const int64_t now = monotonic_ns();
    if (cfg_.pacing == Pacing::Unpaced) {
      // QBUF fills buffers itself; the pacer only ends stalls.
      if (hold_until_ > now) {
        pacer_cv_.wait_for(lk, std::chrono::nanoseconds(hold_until_ - now));
        continue;
      }
      if (queued_.empty()) {
        pacer_cv_.wait(lk);
        continue;
      }
      produce_ready(now);
      continue;
    }
    const int64_t due = std::max(f.due_ns, hold_until_);
    if (due > now) {
      pacer_cv_.wait_for(lk, std::chrono::nanoseconds(due - now));
      continue;
    }
    // No buffer queued: the frame waits for one until the next is due (a one-frame FIFO, as
    // camera hardware has; it also absorbs this thread's own scheduling delays), then drops.
    const bool vanishing = cfg_.vanish_after >= 0 && stats_.delivered >= uint64_t(cfg_.vanish_after);
    const int64_t grace_end = due + sensor_->period_ns();
    if (queued_.empty() && !f.drop && !vanishing && now < grace_end) {
      pacer_cv_.wait_for(lk, std::chrono::nanoseconds(grace_end - now));
      continue;
    }
    produce(f, now);
  }
}

}  // namespace poolcap::replay
