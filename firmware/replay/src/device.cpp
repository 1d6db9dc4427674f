// The device: construction, descriptors (open, close, dup), mmap, readiness, the ioctl dispatcher.
#include "device.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/sysmacros.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "real.h"

namespace poolcap::replay {

int64_t monotonic_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

namespace {
std::atomic<Device*> g_device{nullptr};
}

Device* Device::existing() { return g_device.load(std::memory_order_acquire); }

Device* Device::instance() {
  // Built on first use (not in a constructor at load time: the client may not even touch V4L2).
  static Device* dev = []() -> Device* {
    if (!getenv("POOLCAP_REPLAY_FILE") && !getenv("POOLCAP_REPLAY_DEVICE")) return nullptr;
    try {
      Device* d = new Device(Config::from_env());  // lives until exit: clients may close late
      g_device.store(d, std::memory_order_release);
      return d;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "poolcap-v4l2replay: %s\n", e.what());
      return nullptr;
    }
  }();
  return dev;
}

Device::Device(Config cfg) : cfg_(std::move(cfg)) {
  reader_ = std::make_unique<v4l2rec::Reader>(cfg_.file);
  std::string err;
  auto frames = reader_->index(&err);
  if (!err.empty())
    std::fprintf(stderr, "poolcap-v4l2replay: %s (serving the %zu good buffers before it)\n",
                 err.c_str(), frames.size());
  if (frames.empty()) throw std::runtime_error(cfg_.file + ": the recording holds no buffers");
  const auto& in = reader_->info();
  if (in.formats.empty()) throw std::runtime_error(cfg_.file + ": the recording lists no formats");
  for (const auto& f : frames) max_payload_ = std::max<size_t>(max_payload_, f.bytesused);
  if (frames.front().flags & V4L2_BUF_FLAG_TIMESTAMP_MASK)
    ts_flags_ = frames.front().flags & (V4L2_BUF_FLAG_TIMESTAMP_MASK | V4L2_BUF_FLAG_TSTAMP_SRC_MASK);
  if ((ts_flags_ & V4L2_BUF_FLAG_TIMESTAMP_MASK) != V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC)
    ts_flags_ = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;  // we stamp on CLOCK_MONOTONIC
  fmt_.pixelformat = in.format.fourcc;
  fmt_.width = in.format.width;
  fmt_.height = in.format.height;
  fmt_.bytesperline = in.format.bytesperline;
  fmt_.sizeimage = std::max<uint32_t>(in.format.sizeimage, uint32_t(max_payload_));
  fmt_.field = in.format.field ? in.format.field : uint32_t(V4L2_FIELD_NONE);
  fmt_.colorspace = in.format.colorspace;
  fmt_.ycbcr_enc = in.format.ycbcr_enc;
  fmt_.quantization = in.format.quantization;
  fmt_.xfer_func = in.format.xfer_func;
  fmt_.priv = V4L2_PIX_FMT_PRIV_MAGIC;
  interval_ = {in.interval.numerator, in.interval.denominator};
  controls_ = std::make_unique<Controls>(in.controls);
  sensor_ = std::make_unique<Sensor>(cfg_, std::move(frames), in.interval);
  if (cfg_.verbose)
    std::fprintf(stderr, "poolcap-v4l2replay: %s serves %s (%s %ux%u, %zu buffers)\n", cfg_.device.c_str(),
                 cfg_.file.c_str(), v4l2rec::fourcc_string(fmt_.pixelformat).c_str(), fmt_.width,
                 fmt_.height, sensor_->recorded_frames());
  pacer_ = std::thread([this] { pacer_main(); });
  pacer_.detach();  // the process may exit without closing; the thread must not hold it up
}

Device::~Device() {
  Lock lk(mu_);
  quit_ = true;
  cv_.notify_all();
}

dev_t Device::rdev() const { return makedev(81, cfg_.minor); }

void Device::fill_stat(struct stat* st) const {
  std::memset(st, 0, sizeof *st);
  st->st_dev = makedev(0, 5);  // devtmpfs
  st->st_ino = 1000 + cfg_.minor;
  st->st_mode = S_IFCHR | 0660;
  st->st_nlink = 1;
  st->st_uid = 0;
  st->st_gid = 44;  // the "video" group on Debian
  st->st_rdev = rdev();
  st->st_blksize = 4096;
  timespec now;
  clock_gettime(CLOCK_REALTIME, &now);
  st->st_atim = st->st_mtim = st->st_ctim = now;
}

// ------------------------------------------------------------------------- descriptors

bool Device::present() {
  if (!vanished_) return true;
  Lock lk(mu_);
  if (!vanished_) return true;
  if (cfg_.return_after_ms < 0 || monotonic_ns() - vanished_at_ns_ < cfg_.return_after_ms * 1000000) return false;
  vanished_ = false;
  vanish_pending_ = false;
  cfg_.vanish_after = -1;  // plugged back in for good
  if (cfg_.verbose) std::fprintf(stderr, "poolcap-v4l2replay: %s is back\n", cfg_.device.c_str());
  return true;
}

int Device::open(int flags) {
  if (!present()) {
    errno = ENOENT;  // the node is gone, as after an unplug
    return -1;
  }
  int sv[2];
  int type = SOCK_STREAM | ((flags & O_CLOEXEC) ? SOCK_CLOEXEC : 0) | ((flags & O_NONBLOCK) ? SOCK_NONBLOCK : 0);
  if (::socketpair(AF_UNIX, type, 0, sv) != 0) return -1;
  if (sv[0] >= kMaxFd) {
    real::close(sv[0]);
    real::close(sv[1]);
    errno = EMFILE;
    return -1;
  }
  real::fcntl(sv[1], F_SETFL, real::fcntl(sv[1], F_GETFL, 0) | O_NONBLOCK);
  real::fcntl(sv[1], F_SETFD, FD_CLOEXEC);
  auto fh = std::make_shared<FileHandle>();
  fh->fd = sv[0];
  fh->peer = sv[1];
  Lock lk(mu_);
  fds_[sv[0]] = fh;
  handles_.push_back(fh);
  mark_ours(sv[0], true);
  if (cfg_.verbose) std::fprintf(stderr, "poolcap-v4l2replay: open -> fd %d\n", sv[0]);
  return sv[0];
}

bool Device::owns(int fd) const { return is_ours(fd); }

int Device::close(int fd) {
  {
    Lock lk(mu_);
    release(fd);
  }
  return real::close(fd);
}

void Device::forget(int fd) {
  Lock lk(mu_);
  release(fd);
}

void Device::release(int fd) {
  auto it = fds_.find(fd);
  if (it == fds_.end()) return;
  std::shared_ptr<FileHandle> fh = it->second;
  fds_.erase(it);
  mark_ours(fd, false);
  if (--fh->refs > 0) return;  // a dup of it is still open: the same file handle lives on
  if (owner_ == fh.get()) {     // the last close of the owner releases the queue, as vb2 does
    stop_streaming();
    free_buffers();
    owner_ = nullptr;
  }
  handles_.erase(std::remove(handles_.begin(), handles_.end(), fh), handles_.end());
  real::close(fh->peer);
  cv_.notify_all();
}

int Device::dup_registered(int oldfd, int newfd) {
  Lock lk(mu_);
  auto it = fds_.find(oldfd);
  if (it == fds_.end() || newfd < 0) return newfd;
  fds_[newfd] = it->second;
  it->second->refs++;
  mark_ours(newfd, true);
  return newfd;
}

void* Device::mmap(void* addr, size_t length, int prot, int flags, int fd, off_t offset) {
  Lock lk(mu_);
  if (vanished_) {
    errno = ENODEV;
    return MAP_FAILED;
  }
  if (!fds_.count(fd) || memory_ != V4L2_MEMORY_MMAP || !(flags & MAP_SHARED)) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  for (auto& b : buffers_) {
    if (off_t(b.last.m.offset) != offset) continue;
    if (length > b.length) break;
    void* p = real::mmap(addr, length, prot, flags, b.memfd, 0);
    if (p != MAP_FAILED) {
      b.mappings++;
      mappings_[p] = {b.index, length};
    }
    return p;
  }
  errno = EINVAL;
  return MAP_FAILED;
}

void Device::munmap_notify(void* addr, size_t length) {
  Lock lk(mu_);
  auto it = mappings_.find(addr);
  if (it == mappings_.end() || it->second.second != length) return;
  if (it->second.first < buffers_.size()) buffers_[it->second.first].mappings--;
  mappings_.erase(it);
}

// ------------------------------------------------------------------------- readiness

void Device::signal(FileHandle& fh) {
  if (vanished_) return;  // the peer is shut down: the client sees POLLHUP
  const bool want_in = &fh == owner_ && !done_.empty();
  const bool want_pri = !fh.events.empty();
  if (want_in == fh.sig_in && want_pri == fh.sig_pri) return;
  char c = 0;
  if (!fh.sig_pri && !want_pri) {  // the common case: one byte in, one byte out
    if (want_in) ::send(fh.peer, "b", 1, MSG_DONTWAIT | MSG_NOSIGNAL);
    else ::recv(fh.fd, &c, 1, MSG_DONTWAIT);
  } else {
    // Out-of-band data is involved: empty the socket, then raise what is wanted, normal byte
    // first so that it lies before the out-of-band mark.
    if (fh.sig_pri) ::recv(fh.fd, &c, 1, MSG_OOB | MSG_DONTWAIT);
    char buf[16];
    while (::recv(fh.fd, buf, sizeof buf, MSG_DONTWAIT) > 0) {
    }
    if (want_in) ::send(fh.peer, "b", 1, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (want_pri) ::send(fh.peer, "e", 1, MSG_OOB | MSG_DONTWAIT | MSG_NOSIGNAL);
  }
  fh.sig_in = want_in;
  fh.sig_pri = want_pri;
}

void Device::vanish() {
  if (vanished_) return;
  vanished_ = true;
  vanished_at_ns_ = monotonic_ns();
  if (cfg_.verbose) std::fprintf(stderr, "poolcap-v4l2replay: %s vanished\n", cfg_.device.c_str());
  for (auto& fh : handles_) ::shutdown(fh->peer, SHUT_RDWR);  // poll wakes with POLLHUP
  streaming_ = false;
  cv_.notify_all();
}

Stats Device::stats() const {
  Lock lk(mu_);
  return stats_;
}

// ------------------------------------------------------------------------- ioctl

namespace {

// The V4L2 core copies the argument in and out; a NULL argument is EFAULT for every ioctl
// that has one.
bool needs_arg(unsigned request) { return _IOC_SIZE(request) != 0; }

template <class T>
T& as(void* p) {
  return *static_cast<T*>(p);
}

bool handled(unsigned request) {
  switch (request) {
    case VIDIOC_QUERYCAP: case VIDIOC_ENUM_FMT: case VIDIOC_ENUM_FRAMESIZES:
    case VIDIOC_ENUM_FRAMEINTERVALS: case VIDIOC_G_FMT: case VIDIOC_TRY_FMT: case VIDIOC_S_FMT:
    case VIDIOC_G_PARM: case VIDIOC_S_PARM: case VIDIOC_ENUMINPUT: case VIDIOC_G_INPUT:
    case VIDIOC_S_INPUT: case VIDIOC_G_PRIORITY: case VIDIOC_S_PRIORITY: case VIDIOC_QUERYCTRL:
    case VIDIOC_QUERY_EXT_CTRL: case VIDIOC_QUERYMENU: case VIDIOC_G_CTRL: case VIDIOC_S_CTRL:
    case VIDIOC_G_EXT_CTRLS: case VIDIOC_S_EXT_CTRLS: case VIDIOC_TRY_EXT_CTRLS:
    case VIDIOC_SUBSCRIBE_EVENT: case VIDIOC_UNSUBSCRIBE_EVENT: case VIDIOC_DQEVENT:
    case VIDIOC_REQBUFS: case VIDIOC_CREATE_BUFS: case VIDIOC_QUERYBUF: case VIDIOC_QBUF:
    case VIDIOC_DQBUF: case VIDIOC_EXPBUF: case VIDIOC_STREAMON: case VIDIOC_STREAMOFF:
      return true;
    default:
      return false;
  }
}

}  // namespace

int Device::ioctl(int fd, unsigned long request_l, void* arg) {
  const unsigned request = unsigned(request_l);
  Lock lk(mu_);
  auto it = fds_.find(fd);
  if (it == fds_.end()) {
    errno = EBADF;
    return -1;
  }
  std::shared_ptr<FileHandle> fh = it->second;
  int r;
  if (vanished_) r = ENODEV;
  else if (needs_arg(request) && !arg && handled(request)) r = EFAULT;
  else r = dispatch(lk, *fh, fd, request, arg);
  if (cfg_.verbose)
    std::fprintf(stderr, "poolcap-v4l2replay: ioctl 0x%08x nr %u -> %s\n", request, _IOC_NR(request),
                 r ? std::strerror(r) : "ok");
  if (r) {
    errno = r;
    return -1;
  }
  return 0;
}

int Device::dispatch(Lock& lk, FileHandle& fh, int fd, unsigned request, void* arg) {
  switch (request) {
    case VIDIOC_QUERYCAP: return querycap(as<v4l2_capability>(arg));
    case VIDIOC_ENUM_FMT: return enum_fmt(as<v4l2_fmtdesc>(arg));
    case VIDIOC_ENUM_FRAMESIZES: return enum_framesizes(as<v4l2_frmsizeenum>(arg));
    case VIDIOC_ENUM_FRAMEINTERVALS: return enum_frameintervals(as<v4l2_frmivalenum>(arg));
    case VIDIOC_G_FMT: return g_fmt(as<v4l2_format>(arg));
    case VIDIOC_TRY_FMT: return try_fmt(as<v4l2_format>(arg));
    case VIDIOC_S_FMT: return s_fmt(fh, as<v4l2_format>(arg));
    case VIDIOC_G_PARM: return g_parm(as<v4l2_streamparm>(arg));
    case VIDIOC_S_PARM: return s_parm(fh, as<v4l2_streamparm>(arg));
    case VIDIOC_ENUMINPUT: return enuminput(as<v4l2_input>(arg));
    case VIDIOC_G_INPUT: as<int>(arg) = 0; return 0;
    case VIDIOC_S_INPUT:
      if (!prio_ok(fh)) return EBUSY;
      return as<int>(arg) == 0 ? 0 : EINVAL;
    case VIDIOC_G_PRIORITY: as<uint32_t>(arg) = max_priority(); return 0;  // the device's, not the handle's
    case VIDIOC_S_PRIORITY: return s_priority(fh, as<uint32_t>(arg));
    case VIDIOC_QUERYCTRL: return controls_->query(as<v4l2_queryctrl>(arg));
    case VIDIOC_QUERY_EXT_CTRL: return controls_->query_ext(as<v4l2_query_ext_ctrl>(arg));
    case VIDIOC_QUERYMENU: return controls_->querymenu(as<v4l2_querymenu>(arg));
    case VIDIOC_G_CTRL: return g_ctrl(as<v4l2_control>(arg));
    case VIDIOC_S_CTRL: return s_ctrl(fh, as<v4l2_control>(arg));
    case VIDIOC_G_EXT_CTRLS:
    case VIDIOC_S_EXT_CTRLS:
    case VIDIOC_TRY_EXT_CTRLS: return ext_ctrls(fh, as<v4l2_ext_controls>(arg), request);
    case VIDIOC_SUBSCRIBE_EVENT: return subscribe(fh, as<v4l2_event_subscription>(arg));
    case VIDIOC_UNSUBSCRIBE_EVENT: return unsubscribe(fh, as<v4l2_event_subscription>(arg));
    case VIDIOC_DQEVENT: return dqevent(lk, fh, fd, as<v4l2_event>(arg));
    case VIDIOC_REQBUFS: return reqbufs(fh, as<v4l2_requestbuffers>(arg));
    case VIDIOC_CREATE_BUFS: return create_bufs(fh, as<v4l2_create_buffers>(arg));
    case VIDIOC_QUERYBUF: return querybuf(as<v4l2_buffer>(arg));
    case VIDIOC_QBUF: return qbuf(fh, as<v4l2_buffer>(arg));
    case VIDIOC_DQBUF: return dqbuf(lk, fh, fd, as<v4l2_buffer>(arg));
    case VIDIOC_EXPBUF: return expbuf(fh, as<v4l2_exportbuffer>(arg));
    case VIDIOC_STREAMON: return streamon(fh, static_cast<uint32_t*>(arg));
    case VIDIOC_STREAMOFF: return streamoff(fh, static_cast<uint32_t*>(arg));
    default:
      // Everything a UVC camera does not implement (standards, DV timings, tuners, audio,
      // selection, overlay, JPEG compression, registers, ...) is ENOTTY, as from the kernel.
      return ENOTTY;
  }
}

}  // namespace poolcap::replay
