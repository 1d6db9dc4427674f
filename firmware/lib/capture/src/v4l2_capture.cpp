// V4L2 capture: the canonical loop of v4l-utils' capture-example.c (mmap buffers, every dequeue
// behind poll with a timeout), plus S_PARM for the frame rate and the UVC controls we need.
#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <string>
#include <vector>

#include "poolcap/capture.h"

namespace poolcap {
namespace {

std::string fourcc_str(uint32_t f) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) s[i] = char((f >> (8 * i)) & 0xff);
  return s;
}

uint32_t fourcc_of(const std::string& s) {
  if (s.size() != 4) return 0;
  return v4l2_fourcc(s[0], s[1], s[2], s[3]);
}

int xioctl(int fd, unsigned long req, void* arg) {
  int r;
  do r = ::ioctl(fd, req, arg);
  while (r < 0 && errno == EINTR);
  return r;
}

bool device_gone(int err) { return err == ENODEV || err == ENXIO || err == EIO; }

class V4l2Capture final : public Capture {
 public:
  explicit V4l2Capture(const CaptureSettings& s) : s_(s) {}
  ~V4l2Capture() override { close(); }

  int open() override {
    close();
    warnings_.clear();
    fd_ = ::open(s_.device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) return fail("open " + s_.device);

    v4l2_capability cap{};
    if (xioctl(fd_, VIDIOC_QUERYCAP, &cap) < 0) return fail("VIDIOC_QUERYCAP");
    uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) return fail_msg(s_.device + " is not a video capture device", ENODEV);
    if (!(caps & V4L2_CAP_STREAMING)) return fail_msg(s_.device + " does not support streaming I/O", ENOTSUP);
    fmt_.card = reinterpret_cast<const char*>(cap.card);
    fmt_.driver = reinterpret_cast<const char*>(cap.driver);
    fmt_.bus_info = reinterpret_cast<const char*>(cap.bus_info);

    int r = negotiate_format();
    if (r < 0) return r;
    r = negotiate_interval();
    if (r < 0) return r;
    apply_controls();
    return map_buffers();
  }

  int start() override {
    for (unsigned i = 0; i < bufs_.size(); ++i) {
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      b.index = i;
      if (xioctl(fd_, VIDIOC_QBUF, &b) < 0) return fail("VIDIOC_QBUF");
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd_, VIDIOC_STREAMON, &type) < 0) return fail("VIDIOC_STREAMON");
    streaming_ = true;
    return 0;
  }

  CaptureResult next(CapturedFrame& out, int timeout_ms) override {
    if (fd_ < 0 || gone_after_) return CaptureResult::Gone;
    pollfd p{fd_, POLLIN, 0};
    int r;
    do r = ::poll(&p, 1, timeout_ms);
    while (r < 0 && errno == EINTR);
    if (r < 0) {
      fail("poll");
      return CaptureResult::Error;
    }
    if (r == 0) return CaptureResult::Timeout;
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL)) {
      // A vanished UVC camera reports POLLERR; confirm with DQBUF, which then fails with ENODEV.
      if (!(p.revents & POLLIN)) {
        v4l2_buffer b{};
        b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b.memory = V4L2_MEMORY_MMAP;
        if (xioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
          int e = errno;
          fail("VIDIOC_DQBUF");
          return (device_gone(e) || (p.revents & (POLLHUP | POLLNVAL))) ? CaptureResult::Gone
                                                                       : CaptureResult::Error;
        }
        return deliver(b, out);
      }
    }
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd_, VIDIOC_DQBUF, &b) < 0) {
      int e = errno;
      if (e == EAGAIN) return CaptureResult::Timeout;
      fail("VIDIOC_DQBUF");
      return device_gone(e) ? CaptureResult::Gone : CaptureResult::Error;
    }
    return deliver(b, out);
  }

  void close() override {
    if (fd_ >= 0 && streaming_) {
      int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      xioctl(fd_, VIDIOC_STREAMOFF, &type);
    }
    streaming_ = false;
    gone_after_ = false;
    for (auto& b : bufs_)
      if (b.start && b.start != MAP_FAILED) ::munmap(b.start, b.length);
    bufs_.clear();
    if (fd_ >= 0) {
      // Release the buffers so the next open can negotiate a new format.
      v4l2_requestbuffers req{};
      req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      req.memory = V4L2_MEMORY_MMAP;
      req.count = 0;
      xioctl(fd_, VIDIOC_REQBUFS, &req);
      ::close(fd_);
    }
    fd_ = -1;
  }

  const StreamFormat& format() const override { return fmt_; }
  const std::vector<std::string>& warnings() const override { return warnings_; }
  const std::string& last_error() const override { return error_; }

 private:
  struct Buffer {
    void* start = nullptr;
    size_t length = 0;
  };

  CaptureResult deliver(const v4l2_buffer& b, CapturedFrame& out) {
    out.receive_ns = now_monotonic_ns();
    out.sequence = b.sequence;
    out.timestamp_ns = int64_t(b.timestamp.tv_sec) * 1000000000LL + int64_t(b.timestamp.tv_usec) * 1000LL;
    out.flags = b.flags;
    size_t n = 0;
    if (b.index < bufs_.size()) {
      n = std::min<size_t>(b.bytesused, bufs_[b.index].length);
      const uint8_t* src = static_cast<const uint8_t*>(bufs_[b.index].start);
      out.payload.assign(src, src + n);
    } else {
      out.payload.clear();
    }
    // Back to the driver at once: the capture loop never holds a driver buffer.
    v4l2_buffer q{};
    q.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    q.memory = V4L2_MEMORY_MMAP;
    q.index = b.index;
    if (xioctl(fd_, VIDIOC_QBUF, &q) < 0) {
      int e = errno;
      fail("VIDIOC_QBUF");
      // The frame we already copied is still good; the next call will report the failure.
      if (device_gone(e)) gone_after_ = true;
    }
    return CaptureResult::Frame;
  }

  int negotiate_format() {
    uint32_t want = fourcc_of(s_.fourcc);
    if (!want) return fail_msg("camera format '" + s_.fourcc + "' is not a fourcc", EINVAL);
    // Check the camera offers the pixel format at all, so the error says so plainly.
    bool offered = false;
    std::string offered_list;
    for (uint32_t i = 0;; ++i) {
      v4l2_fmtdesc d{};
      d.index = i;
      d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (xioctl(fd_, VIDIOC_ENUM_FMT, &d) < 0) break;
      if (d.pixelformat == want) offered = true;
      offered_list += (offered_list.empty() ? "" : ",") + fourcc_str(d.pixelformat);
    }
    if (!offered && !offered_list.empty())
      return fail_msg(s_.device + " does not offer " + s_.fourcc + " (it offers " + offered_list + ")", EINVAL);

    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.width = s_.width;
    f.fmt.pix.height = s_.height;
    f.fmt.pix.pixelformat = want;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    if (xioctl(fd_, VIDIOC_S_FMT, &f) < 0) return fail("VIDIOC_S_FMT");
    if (f.fmt.pix.pixelformat != want)
      return fail_msg("VIDIOC_S_FMT: driver chose " + fourcc_str(f.fmt.pix.pixelformat) + " instead of " + s_.fourcc, EINVAL);
    if (f.fmt.pix.width != s_.width || f.fmt.pix.height != s_.height)
      return fail_msg("VIDIOC_S_FMT: " + s_.device + " has no " + std::to_string(s_.width) + "x" +
                          std::to_string(s_.height) + " " + s_.fourcc + " mode (driver offered " +
                          std::to_string(f.fmt.pix.width) + "x" + std::to_string(f.fmt.pix.height) + ")",
                      EINVAL);
    fmt_.fourcc = fourcc_str(f.fmt.pix.pixelformat);
    fmt_.width = f.fmt.pix.width;
    fmt_.height = f.fmt.pix.height;
    fmt_.bytesperline = f.fmt.pix.bytesperline;
    fmt_.sizeimage = f.fmt.pix.sizeimage;
    return 0;
  }

  int negotiate_interval() {
    v4l2_streamparm p{};
    p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(fd_, VIDIOC_G_PARM, &p) < 0) return fail("VIDIOC_G_PARM");
    if (!(p.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) {
      warnings_.push_back(s_.device + " cannot set the frame rate (no V4L2_CAP_TIMEPERFRAME), ignoring");
    } else {
      // fps as a fraction: 120 -> 1/120, 59.94 -> 1001/60000.
      uint32_t den = 1000, num = uint32_t(std::lround(1000.0 / s_.fps * 1000.0));
      if (std::fabs(s_.fps - std::round(s_.fps)) < 1e-6) {
        num = 1;
        den = uint32_t(std::lround(s_.fps));
      } else {
        num = 1000;
        den = uint32_t(std::lround(s_.fps * 1000.0));
      }
      p.parm.capture.timeperframe.numerator = num;
      p.parm.capture.timeperframe.denominator = den;
      if (xioctl(fd_, VIDIOC_S_PARM, &p) < 0) return fail("VIDIOC_S_PARM");
    }
    fmt_.interval_num = p.parm.capture.timeperframe.numerator;
    fmt_.interval_den = p.parm.capture.timeperframe.denominator;
    double got = fmt_.fps();
    if (got > 0 && std::fabs(got - s_.fps) > 0.01 * s_.fps)
      return fail_msg("VIDIOC_S_PARM: " + s_.device + " runs " + s_.fourcc + " " + std::to_string(s_.width) + "x" +
                          std::to_string(s_.height) + " at " + std::to_string(got) + " fps, not the " +
                          std::to_string(s_.fps) + " asked for",
                      EINVAL);
    return 0;
  }

  // Sets one control if the camera has it; a control it lacks is a warning, not a failure,
  // because the user can still record (and sees the warning in the log and status).
  bool set_control(uint32_t id, int value, const char* name) {
    v4l2_queryctrl q{};
    q.id = id;
    if (xioctl(fd_, VIDIOC_QUERYCTRL, &q) < 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED)) {
      warnings_.push_back(std::string("camera has no control '") + name + "', ignoring");
      return false;
    }
    int v = value;
    if (q.type == V4L2_CTRL_TYPE_INTEGER && (v < q.minimum || v > q.maximum)) {
      v = std::max(q.minimum, std::min(q.maximum, v));
      warnings_.push_back(std::string("control '") + name + "' value " + std::to_string(value) +
                          " outside the camera's range [" + std::to_string(q.minimum) + ", " +
                          std::to_string(q.maximum) + "], using " + std::to_string(v));
    }
    v4l2_control c{};
    c.id = id;
    c.value = v;
    if (xioctl(fd_, VIDIOC_S_CTRL, &c) < 0) {
      warnings_.push_back(std::string("VIDIOC_S_CTRL ") + name + "=" + std::to_string(v) + ": " + strerror(errno) + ", ignoring");
      return false;
    }
    return true;
  }

  void apply_controls() {
    if (s_.exposure_us >= 0) {
      // UVC: manual exposure is menu entry V4L2_EXPOSURE_MANUAL; absolute exposure is in 100 µs.
      set_control(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL, "exposure_auto");
      set_control(V4L2_CID_EXPOSURE_ABSOLUTE, std::max(1, (s_.exposure_us + 50) / 100), "exposure_absolute");
    }
    // A UVC camera may lower the frame rate to lengthen exposure in dim light; never at the pool.
    v4l2_queryctrl q{};
    q.id = V4L2_CID_EXPOSURE_AUTO_PRIORITY;
    if (xioctl(fd_, VIDIOC_QUERYCTRL, &q) == 0 && !(q.flags & V4L2_CTRL_FLAG_DISABLED))
      set_control(V4L2_CID_EXPOSURE_AUTO_PRIORITY, 0, "exposure_auto_priority");
    if (s_.gain >= 0) set_control(V4L2_CID_GAIN, s_.gain, "gain");
    if (s_.white_balance_k >= 0) {
      set_control(V4L2_CID_AUTO_WHITE_BALANCE, 0, "white_balance_automatic");
      set_control(V4L2_CID_WHITE_BALANCE_TEMPERATURE, s_.white_balance_k, "white_balance_temperature");
    }
  }

  int map_buffers() {
    v4l2_requestbuffers req{};
    req.count = queue_buffers(s_);
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    if (xioctl(fd_, VIDIOC_REQBUFS, &req) < 0) return fail("VIDIOC_REQBUFS");
    if (req.count < 2) return fail_msg("VIDIOC_REQBUFS: driver granted only " + std::to_string(req.count) + " buffer", ENOMEM);
    bufs_.resize(req.count);
    for (uint32_t i = 0; i < req.count; ++i) {
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      b.index = i;
      if (xioctl(fd_, VIDIOC_QUERYBUF, &b) < 0) return fail("VIDIOC_QUERYBUF");
      bufs_[i].length = b.length;
      bufs_[i].start = ::mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
      if (bufs_[i].start == MAP_FAILED) {
        bufs_[i].start = nullptr;
        return fail("mmap");
      }
    }
    return 0;
  }

  int fail(const std::string& what) {
    int e = errno;
    error_ = what + ": " + strerror(e);
    return -e;
  }
  int fail_msg(const std::string& msg, int err) {
    error_ = msg;
    return -err;
  }

  CaptureSettings s_;
  StreamFormat fmt_;
  int fd_ = -1;
  bool streaming_ = false;
  bool gone_after_ = false;
  std::vector<Buffer> bufs_;
  std::vector<std::string> warnings_;
  std::string error_;
};

}  // namespace

std::unique_ptr<Capture> make_v4l2_capture(const CaptureSettings& settings) {
  return std::make_unique<V4l2Capture>(settings);
}

}  // namespace poolcap
