// The replay device driven through the real V4L2 API (open, ioctl, mmap, poll) in a process
// that preloads libpoolcap-v4l2replay.so, serving the shared vector tests/vectors/v4l2rec/good.v4l2rec
// (MJPG 64x48 at 1/120, sequences 0 1 2 4 5).
//
// Each test runs in a forked child with its own POOLCAP_REPLAY_* settings: the library reads
// them when the device is first opened, once per process.
#include <algorithm>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <poolcap/v4l2rec.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace {

const char* kDev = "/dev/video7";
const std::string kVector = std::string(POOLCAP_SOURCE_ROOT) + "/tests/vectors/v4l2rec/good.v4l2rec";
const std::vector<uint32_t> kSeqs = {0, 1, 2, 4, 5};

std::vector<uint8_t> payload(uint32_t seq) {
  std::vector<uint8_t> p(100 + seq);
  for (size_t i = 0; i < p.size(); ++i) p[i] = uint8_t((seq * 7 + i) & 0xff);
  return p;
}

double now_s() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return double(ts.tv_sec) + ts.tv_nsec * 1e-9;
}

// Run `body` in a child with the given environment; the test fails if any check in it failed.
void in_child(const std::map<std::string, std::string>& env, const std::function<void()>& body) {
  fflush(stdout);
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    alarm(30);
    for (const char* k : {"POOLCAP_REPLAY_PACE", "POOLCAP_REPLAY_LOOP", "POOLCAP_REPLAY_DROP", "POOLCAP_REPLAY_CORRUPT",
                          "POOLCAP_REPLAY_STALL", "POOLCAP_REPLAY_VANISH_AFTER", "POOLCAP_REPLAY_CLOCK",
                          "POOLCAP_REPLAY_DROP_LOG"})
      unsetenv(k);
    for (const auto& [k, v] : env) setenv(k.c_str(), v.c_str(), 1);
    body();
    fflush(stdout);
    _exit(testing::Test::HasFailure() ? 1 : 0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "child died by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 0) << "a check failed in the child (see above)";
}

int xioctl(int fd, unsigned long req, void* arg) {
  int r;
  do r = ioctl(fd, req, arg);
  while (r < 0 && errno == EINTR);
  return r < 0 ? errno : 0;
}

struct Stream {
  int fd = -1;
  uint32_t memory = V4L2_MEMORY_MMAP;
  std::vector<void*> maps;
  std::vector<size_t> lengths;
  std::vector<std::vector<uint8_t>> user;

  explicit Stream(int fd_, uint32_t count = 4, uint32_t mem = V4L2_MEMORY_MMAP) : fd(fd_), memory(mem) {
    v4l2_requestbuffers rb{};
    rb.count = count;
    rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    rb.memory = memory;
    EXPECT_EQ(xioctl(fd, VIDIOC_REQBUFS, &rb), 0);
    for (uint32_t i = 0; i < rb.count; ++i) {
      v4l2_buffer b{};
      b.index = i;
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = memory;
      EXPECT_EQ(xioctl(fd, VIDIOC_QUERYBUF, &b), 0);
      lengths.push_back(b.length);
      if (memory == V4L2_MEMORY_MMAP) {
        void* p = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, b.m.offset);
        EXPECT_NE(p, MAP_FAILED);
        maps.push_back(p);
      } else {
        user.emplace_back(b.length);
        maps.push_back(user.back().data());
      }
    }
  }
  int queue(uint32_t i) {
    v4l2_buffer b{};
    b.index = i;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = memory;
    if (memory == V4L2_MEMORY_USERPTR) {
      b.m.userptr = reinterpret_cast<unsigned long>(maps[i]);
      b.length = uint32_t(lengths[i]);
    }
    return xioctl(fd, VIDIOC_QBUF, &b);
  }
  void queue_all() {
    for (uint32_t i = 0; i < maps.size(); ++i) EXPECT_EQ(queue(i), 0);
  }
  int on() {
    uint32_t t = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    return xioctl(fd, VIDIOC_STREAMON, &t);
  }
  int dq(v4l2_buffer& b) {
    b = {};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = memory;
    return xioctl(fd, VIDIOC_DQBUF, &b);
  }
  std::vector<uint8_t> bytes(const v4l2_buffer& b) const {
    const auto* p = static_cast<const uint8_t*>(maps[b.index]);
    return {p, p + b.bytesused};
  }
};

TEST(Replay, IdentityAsAUvcCamera) {
  in_child({}, [] {
    int fd = open(kDev, O_RDWR);
    ASSERT_GE(fd, 0) << strerror(errno);
    v4l2_capability cap{};
    ASSERT_EQ(xioctl(fd, VIDIOC_QUERYCAP, &cap), 0);
    EXPECT_STREQ(reinterpret_cast<char*>(cap.card), "poolcap test vector");
    EXPECT_STREQ(reinterpret_cast<char*>(cap.driver), "uvcvideo");
    EXPECT_EQ(cap.device_caps, uint32_t(V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING | V4L2_CAP_EXT_PIX_FORMAT));
    EXPECT_EQ(xioctl(fd, VIDIOC_QUERYCAP, nullptr), EFAULT);
    struct stat st {};
    ASSERT_EQ(fstat(fd, &st), 0);
    EXPECT_TRUE(S_ISCHR(st.st_mode));
    EXPECT_EQ(major(st.st_rdev), 81u);
    EXPECT_EQ(minor(st.st_rdev), 7u);
    ASSERT_EQ(stat(kDev, &st), 0);
    EXPECT_EQ(minor(st.st_rdev), 7u);
    EXPECT_EQ(access(kDev, R_OK | W_OK), 0);
    std::ifstream uevent("/sys/dev/char/81:7/uevent");
    std::string all((std::istreambuf_iterator<char>(uevent)), {});
    EXPECT_NE(all.find("DEVNAME=video7"), std::string::npos) << all;
    std::ifstream name("/sys/class/video4linux/video7/name");
    std::string n;
    std::getline(name, n);
    EXPECT_EQ(n, "poolcap test vector");
    // read() is not a capture method here (no V4L2_CAP_READWRITE)
    char c;
    EXPECT_EQ(read(fd, &c, 1), -1);
    EXPECT_EQ(errno, EINVAL);
    EXPECT_EQ(xioctl(fd, _IOC(_IOC_NONE, 'V', 0xff, 0), nullptr), ENOTTY);
    v4l2_std_id std = 0;
    EXPECT_EQ(xioctl(fd, VIDIOC_G_STD, &std), ENOTTY);
    EXPECT_EQ(close(fd), 0);
  });
}

TEST(Replay, FormatsAndIntervalsAreTheRecording) {
  in_child({}, [] {
    int fd = open(kDev, O_RDWR);
    v4l2_fmtdesc d{};
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    ASSERT_EQ(xioctl(fd, VIDIOC_ENUM_FMT, &d), 0);
    EXPECT_EQ(d.pixelformat, uint32_t(V4L2_PIX_FMT_MJPEG));
    EXPECT_TRUE(d.flags & V4L2_FMT_FLAG_COMPRESSED);
    d.index = 1;
    EXPECT_EQ(xioctl(fd, VIDIOC_ENUM_FMT, &d), EINVAL);
    v4l2_frmsizeenum fs{};
    fs.pixel_format = V4L2_PIX_FMT_MJPEG;
    ASSERT_EQ(xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &fs), 0);
    EXPECT_EQ(fs.discrete.width, 64u);
    EXPECT_EQ(fs.discrete.height, 48u);
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.pixelformat = V4L2_PIX_FMT_YUYV;  // not recorded: the driver picks what it has
    f.fmt.pix.width = 1920;
    f.fmt.pix.height = 1080;
    ASSERT_EQ(xioctl(fd, VIDIOC_TRY_FMT, &f), 0);
    EXPECT_EQ(f.fmt.pix.pixelformat, uint32_t(V4L2_PIX_FMT_MJPEG));
    EXPECT_EQ(f.fmt.pix.width, 64u);
    v4l2_streamparm p{};
    p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    p.parm.capture.timeperframe = {1, 1000};
    ASSERT_EQ(xioctl(fd, VIDIOC_S_PARM, &p), 0);
    EXPECT_EQ(p.parm.capture.timeperframe.denominator, 120u);
    close(fd);
  });
}

TEST(Replay, MmapStreamDeliversTheRecordedBytesAndSequences) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 3);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    for (uint32_t want : kSeqs) {
      v4l2_buffer b;
      ASSERT_EQ(s.dq(b), 0);
      EXPECT_EQ(b.sequence, want);
      EXPECT_EQ(s.bytes(b), payload(want));
      EXPECT_TRUE(b.flags & V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC);
      EXPECT_TRUE(b.flags & V4L2_BUF_FLAG_MAPPED);
      EXPECT_EQ(b.field, uint32_t(V4L2_FIELD_NONE));
      EXPECT_EQ(s.queue(b.index), 0);
    }
    // The recording is over: nothing more, and a non-blocking dequeue says so.
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    v4l2_buffer b;
    EXPECT_EQ(s.dq(b), EAGAIN);
    pollfd pfd{fd, POLLIN, 0};
    EXPECT_EQ(poll(&pfd, 1, 50), 0);
    close(fd);
  });
}

TEST(Replay, PollSelectsReadyBuffersAndTimestampsFollowTheRecording) {
  in_child({{"POOLCAP_REPLAY_PACE", "timestamps"}}, [] {
    int fd = open(kDev, O_RDWR | O_NONBLOCK);
    Stream s(fd, 4);
    s.queue_all();
    const double t0 = now_s();
    ASSERT_EQ(s.on(), 0);
    std::vector<int64_t> ts;
    for (size_t i = 0; i < kSeqs.size(); ++i) {
      pollfd pfd{fd, POLLIN, 0};
      ASSERT_EQ(poll(&pfd, 1, 2000), 1);
      EXPECT_TRUE(pfd.revents & POLLIN);
      v4l2_buffer b;
      ASSERT_EQ(s.dq(b), 0);
      EXPECT_EQ(b.sequence, kSeqs[i]);
      ts.push_back(int64_t(b.timestamp.tv_sec) * 1000000 + b.timestamp.tv_usec);
      s.queue(b.index);
    }
    // frame 5 is due 41.67 ms after frame 0: real time, not as fast as possible
    EXPECT_GE(now_s() - t0, 0.040);
    for (size_t i = 0; i < ts.size(); ++i)  // the recorded spacing, on today's monotonic clock
      EXPECT_NEAR(double(ts[i] - ts[0]), 8333.333 * kSeqs[i], 2.0);
    close(fd);
  });
}

TEST(Replay, ClockChoices) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}, {"POOLCAP_REPLAY_CLOCK", "recorded"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    for (uint32_t want : kSeqs) {
      v4l2_buffer b;
      ASSERT_EQ(s.dq(b), 0);
      const int64_t rec_ns = 1000000000 + 8333333LL * want;  // the vector's timestamps
      EXPECT_EQ(int64_t(b.timestamp.tv_sec) * 1000000 + b.timestamp.tv_usec, rec_ns / 1000);
      s.queue(b.index);
    }
  });
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}, {"POOLCAP_REPLAY_CLOCK", "delivery"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    v4l2_buffer b;
    ASSERT_EQ(s.dq(b), 0);
    const double ts = double(b.timestamp.tv_sec) + b.timestamp.tv_usec * 1e-6;
    EXPECT_NEAR(ts, now_s(), 0.5);  // stamped when filled, on CLOCK_MONOTONIC
  });
}

TEST(Replay, BadSettingsRefuseToOpen) {
  in_child({{"POOLCAP_REPLAY_DROP", "sometimes"}}, [] {
    EXPECT_EQ(open(kDev, O_RDWR), -1);
    EXPECT_EQ(errno, ENODEV);
  });
}

TEST(Replay, FixedRatePacing) {
  in_child({{"POOLCAP_REPLAY_PACE", "fps:50"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 4);
    s.queue_all();
    const double t0 = now_s();
    ASSERT_EQ(s.on(), 0);
    for (size_t i = 0; i < kSeqs.size(); ++i) {
      v4l2_buffer b;
      ASSERT_EQ(s.dq(b), 0);  // blocking
      s.queue(b.index);
    }
    EXPECT_GE(now_s() - t0, 0.079);  // 4 periods of 20 ms
  });
}

TEST(Replay, UserptrStreaming) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2, V4L2_MEMORY_USERPTR);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    v4l2_buffer b;
    ASSERT_EQ(s.dq(b), 0);
    EXPECT_EQ(s.bytes(b), payload(0));
    EXPECT_EQ(b.m.userptr, reinterpret_cast<unsigned long>(s.maps[b.index]));
    close(fd);
  });
}

TEST(Replay, InjectedDropsAreSequenceGaps) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}, {"POOLCAP_REPLAY_DROP", "at:1,3"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    std::vector<uint32_t> got;
    fcntl(fd, F_SETFL, O_NONBLOCK);
    v4l2_buffer b;
    while (s.dq(b) == 0) {
      got.push_back(b.sequence);
      EXPECT_EQ(s.bytes(b), payload(b.sequence));
      s.queue(b.index);
    }
    EXPECT_EQ(got, (std::vector<uint32_t>{0, 2, 5}));  // stream frames 1 (seq 1) and 3 (seq 4) lost
  });
}

TEST(Replay, CorruptedPayloadsDifferOnlyWhereInjected) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}, {"POOLCAP_REPLAY_CORRUPT", "at:2"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    for (uint32_t want : kSeqs) {
      v4l2_buffer b;
      ASSERT_EQ(s.dq(b), 0);
      EXPECT_EQ(b.bytesused, payload(want).size());
      if (want == 2) EXPECT_NE(s.bytes(b), payload(want));
      else EXPECT_EQ(s.bytes(b), payload(want));
      s.queue(b.index);
    }
  });
}

TEST(Replay, StallHoldsFramesBack) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}, {"POOLCAP_REPLAY_STALL", "1:150"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    std::vector<double> t;
    std::vector<int64_t> ts;
    for (size_t i = 0; i < 4; ++i) {
      v4l2_buffer b;
      ASSERT_EQ(s.dq(b), 0);
      t.push_back(now_s());
      ts.push_back(int64_t(b.timestamp.tv_sec) * 1000000 + b.timestamp.tv_usec);
      s.queue(b.index);
    }
    EXPECT_LT(t[1] - t[0], 0.1);
    EXPECT_GE(t[2] - t[1], 0.14);  // the stall after stream frame 1
    // and the timestamps say so: recorded spacing plus the 150 ms
    EXPECT_NEAR(double(ts[1] - ts[0]), 8333.3, 2);
    EXPECT_NEAR(double(ts[2] - ts[1]), 8333.3 + 150000, 2);
    EXPECT_NEAR(double(ts[3] - ts[2]), 2 * 8333.3, 2);  // recorded sequence 2 -> 4
  });
}

TEST(Replay, VanishingDeviceAnswersEnodevLikeAnUnpluggedCamera) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}, {"POOLCAP_REPLAY_VANISH_AFTER", "2"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    v4l2_buffer b;
    ASSERT_EQ(s.dq(b), 0);
    EXPECT_EQ(s.queue(b.index), 0);
    ASSERT_EQ(s.dq(b), 0);
    EXPECT_EQ(b.sequence, 1u);
    EXPECT_EQ(s.queue(b.index), ENODEV);  // the third frame never comes: the camera is gone
    EXPECT_EQ(s.dq(b), ENODEV);
    v4l2_capability cap{};
    EXPECT_EQ(xioctl(fd, VIDIOC_QUERYCAP, &cap), ENODEV);
    pollfd pfd{fd, POLLIN, 0};
    ASSERT_EQ(poll(&pfd, 1, 100), 1);
    EXPECT_TRUE(pfd.revents & (POLLHUP | POLLERR | POLLIN));
    EXPECT_EQ(open(kDev, O_RDWR), -1);
    EXPECT_EQ(errno, ENOENT);
    struct stat st;
    EXPECT_EQ(stat(kDev, &st), -1);
    EXPECT_EQ(close(fd), 0);
  });
}

TEST(Replay, LoopContinuesSequencesAndTimestamps) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}, {"POOLCAP_REPLAY_LOOP", "1"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    std::vector<uint32_t> seq;
    int64_t last_ts = -1;
    for (int i = 0; i < 12; ++i) {
      v4l2_buffer b;
      ASSERT_EQ(s.dq(b), 0);
      seq.push_back(b.sequence);
      int64_t ts = int64_t(b.timestamp.tv_sec) * 1000000 + b.timestamp.tv_usec;
      EXPECT_GT(ts, last_ts);
      last_ts = ts;
      s.queue(b.index);
    }
    EXPECT_EQ(seq, (std::vector<uint32_t>{0, 1, 2, 4, 5, 6, 7, 8, 10, 11, 12, 13}));
  });
}

TEST(Replay, StarvedClientLosesFramesAsWithARealCamera) {
  in_child({{"POOLCAP_REPLAY_PACE", "timestamps"}, {"POOLCAP_REPLAY_LOOP", "1"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 1);
    EXPECT_GE(s.maps.size(), 1u);  // the driver may give more than asked; we queue one
    EXPECT_EQ(s.queue(0), 0);
    ASSERT_EQ(s.on(), 0);
    v4l2_buffer b;
    ASSERT_EQ(s.dq(b), 0);
    EXPECT_EQ(b.sequence, 0u);
    usleep(60000);  // ~7 frame periods with no buffer queued
    s.queue(b.index);
    ASSERT_EQ(s.dq(b), 0);
    EXPECT_GE(b.sequence, 6u);
  });
}

// The drop log says who was late: here the client, idle for longer than its one buffer lasts, with
// the replay thread on time. One line per lost frame, their sequences the gap's.
TEST(Replay, DropLogNamesTheLostFramesAndTheIdleClient) {
  char path[] = "/tmp/replay-droplog-XXXXXX";
  int tmp = mkstemp(path);
  ASSERT_GE(tmp, 0);
  close(tmp);
  in_child({{"POOLCAP_REPLAY_PACE", "timestamps"}, {"POOLCAP_REPLAY_LOOP", "1"}, {"POOLCAP_REPLAY_DROP_LOG", path}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 1);
    EXPECT_EQ(s.queue(0), 0);
    ASSERT_EQ(s.on(), 0);
    v4l2_buffer b;
    ASSERT_EQ(s.dq(b), 0);
    usleep(60000);
    s.queue(b.index);
    ASSERT_EQ(s.dq(b), 0);
    std::printf("resumed at sequence %u\n", b.sequence);
    uint32_t t = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    xioctl(fd, VIDIOC_STREAMOFF, &t);
    close(fd);
    // the frames between 0 and the one delivered after the pause are the log's
    std::ifstream in(getenv("POOLCAP_REPLAY_DROP_LOG"));
    std::string line;
    std::vector<uint32_t> seqs;
    double idle_max = 0, late_max = 0;
    while (std::getline(in, line)) {
      unsigned seq;
      double t_ms, idle, late;
      size_t waiting;
      ASSERT_EQ(std::sscanf(line.c_str(), "t_ms=%lf sequence=%u client_idle_ms=%lf late_ms=%lf waiting=%zu", &t_ms,
                            &seq, &idle, &late, &waiting), 5)
          << line;
      seqs.push_back(seq);
      idle_max = std::max(idle_max, idle);
      late_max = std::max(late_max, late);
    }
    // every sequence between the two delivered frames is logged, but for the test recording's own
    // gaps (sequences 3 and 9 of each 11-sequence loop were never recorded:
    // LoopContinuesSequencesAndTimestamps). Frames that fall due after the second one, while the
    // client holds its only buffer until STREAMOFF, are lost too and logged after it: on a loaded
    // machine that stretch lasted six frames (sequences 6-11, CI).
    ASSERT_FALSE(seqs.empty());
    EXPECT_EQ(seqs.front(), 1u);
    for (size_t i = 1; i < seqs.size(); ++i) EXPECT_GT(seqs[i], seqs[i - 1]);
    size_t between = 0;
    for (uint32_t q : seqs) between += (q < b.sequence);
    EXPECT_EQ(std::count(seqs.begin(), seqs.end(), b.sequence), 0);  // the delivered frame is not lost
    size_t expected = 0;
    for (uint32_t q = 1; q < b.sequence; ++q) expected += (q % 11 != 3 && q % 11 != 9);
    EXPECT_EQ(between, expected);
    EXPECT_GT(idle_max, 30.0);       // no buffer queued for most of the pause
    EXPECT_LT(late_max, idle_max);   // every lost frame fell due after the client's last QBUF
    EXPECT_GE(late_max, 0.0);
  });
  unlink(path);
}

TEST(Replay, StreamoffWakesABlockedDequeue) {
  in_child({{"POOLCAP_REPLAY_PACE", "fps:1"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    v4l2_buffer first;
    ASSERT_EQ(s.dq(first), 0);  // frame 0 comes at once; the next one only in a second
    int result = -1;
    std::thread waiter([&] {
      v4l2_buffer b;
      result = s.dq(b);  // blocks: nothing is due yet
    });
    usleep(100000);
    uint32_t t = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    const double t0 = now_s();
    ASSERT_EQ(xioctl(fd, VIDIOC_STREAMOFF, &t), 0);
    waiter.join();
    EXPECT_LT(now_s() - t0, 0.5);
    EXPECT_EQ(result, EINVAL);  // as vb2: not streaming any more
    close(fd);
  });
}

TEST(Replay, ASignalInterruptsABlockedDequeue) {
  in_child({{"POOLCAP_REPLAY_PACE", "fps:1"}}, [] {
    struct sigaction sa {};
    sa.sa_handler = [](int) {};  // a handler without SA_RESTART, like a client's SIGINT handler
    sigaction(SIGUSR1, &sa, nullptr);
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    v4l2_buffer b;
    ASSERT_EQ(s.dq(b), 0);
    const pthread_t me = pthread_self();
    std::thread killer([me] {
      // well inside the device's first 100 ms poll: at 100 ms the signal could land between two
      // polls, where nothing is waiting to be interrupted (failed once in a qemu run)
      usleep(30000);
      pthread_kill(me, SIGUSR1);
    });
    errno = 0;
    EXPECT_EQ(ioctl(fd, VIDIOC_DQBUF, &b), -1);  // not xioctl: it would retry on EINTR
    EXPECT_EQ(errno, EINTR);
    killer.join();
    close(fd);
  });
}

TEST(Replay, ControlsClampAndNotifyOtherHandles) {
  in_child({}, [] {
    int a = open(kDev, O_RDWR), c = open(kDev, O_RDWR | O_NONBLOCK);
    v4l2_event_subscription sub{};
    sub.type = V4L2_EVENT_CTRL;
    sub.id = V4L2_CID_BRIGHTNESS;
    ASSERT_EQ(xioctl(c, VIDIOC_SUBSCRIBE_EVENT, &sub), 0);
    pollfd pfd{c, POLLPRI, 0};
    EXPECT_EQ(poll(&pfd, 1, 0), 0);
    v4l2_control ctl{V4L2_CID_BRIGHTNESS, 1000};
    ASSERT_EQ(xioctl(a, VIDIOC_S_CTRL, &ctl), 0);
    EXPECT_EQ(ctl.value, 64);  // clamped to the maximum
    ASSERT_EQ(poll(&pfd, 1, 100), 1);
    EXPECT_TRUE(pfd.revents & POLLPRI);
    v4l2_event ev{};
    ASSERT_EQ(xioctl(c, VIDIOC_DQEVENT, &ev), 0);
    EXPECT_EQ(ev.id, uint32_t(V4L2_CID_BRIGHTNESS));
    EXPECT_EQ(ev.u.ctrl.value, 64);
    EXPECT_EQ(xioctl(c, VIDIOC_DQEVENT, &ev), ENOENT);
    EXPECT_EQ(poll(&pfd, 1, 0), 0);
    v4l2_control g{V4L2_CID_BRIGHTNESS, 0};
    ASSERT_EQ(xioctl(c, VIDIOC_G_CTRL, &g), 0);
    EXPECT_EQ(g.value, 64);
    v4l2_control menu{V4L2_CID_EXPOSURE_AUTO, 0};  // index 0 has no menu item on this camera
    EXPECT_EQ(xioctl(a, VIDIOC_S_CTRL, &menu), EINVAL);
    close(a);
    close(c);
  });
}

TEST(Replay, PriorityAndQueueOwnership) {
  in_child({}, [] {
    int a = open(kDev, O_RDWR), c = open(kDev, O_RDWR);
    uint32_t prio = V4L2_PRIORITY_RECORD;
    ASSERT_EQ(xioctl(a, VIDIOC_S_PRIORITY, &prio), 0);
    v4l2_control ctl{V4L2_CID_CONTRAST, 10};
    EXPECT_EQ(xioctl(c, VIDIOC_S_CTRL, &ctl), EBUSY);
    Stream s(a, 2);
    v4l2_requestbuffers rb{};
    rb.count = 2;
    rb.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    rb.memory = V4L2_MEMORY_MMAP;
    EXPECT_EQ(xioctl(c, VIDIOC_REQBUFS, &rb), EBUSY);  // a owns the queue
    close(a);                                           // and its last close releases it
    EXPECT_EQ(xioctl(c, VIDIOC_REQBUFS, &rb), 0);
    close(c);
  });
}

TEST(Replay, DuplicatedDescriptorIsTheSameHandle) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    s.queue_all();
    int d = dup(fd);
    ASSERT_GE(d, 0);
    close(fd);
    s.fd = d;
    ASSERT_EQ(s.on(), 0);
    v4l2_buffer b;
    ASSERT_EQ(s.dq(b), 0);
    EXPECT_EQ(s.bytes(b), payload(0));
    close(d);
  });
}

TEST(Replay, ExportedBufferMapsTheSameBytes) {
  in_child({{"POOLCAP_REPLAY_PACE", "unpaced"}}, [] {
    int fd = open(kDev, O_RDWR);
    Stream s(fd, 2);
    v4l2_exportbuffer e{};
    e.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    e.index = 0;
    e.flags = O_CLOEXEC | O_RDONLY;
    ASSERT_EQ(xioctl(fd, VIDIOC_EXPBUF, &e), 0);
    s.queue_all();
    ASSERT_EQ(s.on(), 0);
    v4l2_buffer b;
    ASSERT_EQ(s.dq(b), 0);
    ASSERT_EQ(b.index, 0u);
    void* p = mmap(nullptr, s.lengths[0], PROT_READ, MAP_SHARED, e.fd, 0);
    ASSERT_NE(p, MAP_FAILED);
    EXPECT_EQ(0, memcmp(p, payload(0).data(), 100));
    close(e.fd);
    close(fd);
  });
}

TEST(Replay, WithoutConfigurationTheLibraryStaysOutOfTheWay) {
  in_child({}, [] {
    // Another path is untouched: open fails exactly as without the library.
    EXPECT_EQ(open("/dev/video8", O_RDWR), -1);
    EXPECT_EQ(errno, ENOENT);
    int fd = open("/dev/null", O_RDWR);
    ASSERT_GE(fd, 0);
    v4l2_capability cap{};
    EXPECT_EQ(ioctl(fd, VIDIOC_QUERYCAP, &cap), -1);
    EXPECT_EQ(errno, ENOTTY);  // the real kernel answer for /dev/null
    close(fd);
  });
}

}  // namespace

int main(int argc, char** argv) {
  // The library must be preloaded from the start of the process: re-execute ourselves with it.
  const char* pre = getenv("LD_PRELOAD");
  if (!pre || !strstr(pre, "libpoolcap-v4l2replay")) {
    setenv("LD_PRELOAD", POOLCAP_REPLAY_LIB, 1);
    setenv("POOLCAP_REPLAY_FILE", kVector.c_str(), 1);
    setenv("POOLCAP_REPLAY_DEVICE", kDev, 1);
    execv("/proc/self/exe", argv);
    perror("execv");
    return 2;
  }
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
