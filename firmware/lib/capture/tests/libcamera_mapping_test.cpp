#include <gtest/gtest.h>

#include "poolcap/libcamera_mapping.h"

using namespace poolcap;

TEST(LibcameraPlan, DefaultsMapToAutoControls) {
  CaptureSettings s;
  LibcameraPlan p;
  std::string err;
  ASSERT_TRUE(plan_libcamera(s, 640, 360, &p, &err)) << err;
  EXPECT_EQ(p.main_pixel_format, "MJPEG");
  EXPECT_EQ(p.lores_width, 640u);
  EXPECT_EQ(p.lores_height, 360u);
  EXPECT_EQ(p.frame_duration_us, 8333);
  EXPECT_TRUE(p.ae_enable);
  EXPECT_TRUE(p.awb_enable);
  EXPECT_FALSE(p.manual_gain);
}

TEST(LibcameraPlan, ManualShutterGainWhiteBalance) {
  CaptureSettings s;
  s.exposure_us = 1000;
  s.gain = 400;
  s.white_balance_k = 5600;
  s.fourcc = "YUYV";
  LibcameraPlan p;
  std::string err;
  ASSERT_TRUE(plan_libcamera(s, 641, 361, &p, &err)) << err;
  EXPECT_EQ(p.main_pixel_format, "YUYV");
  EXPECT_EQ(p.lores_width, 640u);  // even for YUV420 chroma
  EXPECT_EQ(p.lores_height, 360u);
  EXPECT_FALSE(p.ae_enable);
  EXPECT_EQ(p.exposure_time_us, 1000);
  EXPECT_TRUE(p.manual_gain);
  EXPECT_FLOAT_EQ(p.analogue_gain, 4.0f);
  EXPECT_FALSE(p.awb_enable);
  EXPECT_EQ(p.colour_temperature_k, 5600);
}

TEST(LibcameraPlan, ShutterLongerThanFrameNamesTheKey) {
  CaptureSettings s;
  s.exposure_us = 10000;  // 10 ms > 8.3 ms at 120 fps
  LibcameraPlan p;
  std::string err;
  EXPECT_FALSE(plan_libcamera(s, 640, 360, &p, &err));
  EXPECT_NE(err.find("camera.exposure_us"), std::string::npos) << err;
}

TEST(LibcameraPlan, LoresLargerThanMainIsRejected) {
  CaptureSettings s;
  s.width = 640;
  s.height = 480;
  LibcameraPlan p;
  std::string err;
  EXPECT_FALSE(plan_libcamera(s, 1280, 720, &p, &err));
  EXPECT_NE(err.find("processing.size"), std::string::npos);
}

TEST(RequestBook, CyclesAndCountsDropsFromSensorSequence) {
  RequestBook b(3);
  for (int k = 0; k < 3; ++k) {
    int i = b.acquire();
    ASSERT_GE(i, 0);
    b.queued(unsigned(i));
  }
  EXPECT_EQ(b.acquire(), -1);
  EXPECT_EQ(b.in_flight(), 3u);
  EXPECT_EQ(b.completed(0, 100), 0u);
  EXPECT_EQ(b.completed(1, 103), 2u);
  b.released(0);
  EXPECT_EQ(b.acquire(), 0);
  EXPECT_EQ(b.completed(2, 104), 0u);
  EXPECT_EQ(b.dropped(), 2u);
  EXPECT_EQ(b.out_of_order(), 0u);
}

TEST(RequestBook, OutOfOrderCompletionIsNoticed) {
  RequestBook b(2);
  b.queued(0);
  b.queued(1);
  b.completed(1, 1);
  b.completed(0, 2);
  EXPECT_EQ(b.out_of_order(), 1u);
}

// The driver's queue is sized in time (capture.h): the same slack at every frame rate.
TEST(QueueBuffers, AutoGivesAQuarterOfASecondOfFrames) {
  CaptureSettings s;
  s.fps = 120;
  EXPECT_EQ(queue_buffers(s), 30u);
  s.fps = 60;
  EXPECT_EQ(queue_buffers(s), 15u);
  s.fps = 25;  // 6.25 frames: rounded up
  EXPECT_EQ(queue_buffers(s), 7u);
  s.fps = 10;  // a slow camera still gets a few
  EXPECT_EQ(queue_buffers(s), 4u);
  s.fps = 1000;  // VIDEO_MAX_FRAME
  EXPECT_EQ(queue_buffers(s), 32u);
  s.buffers = 6;  // a configured count is kept
  EXPECT_EQ(queue_buffers(s), 6u);
  s.buffers = 1;  // streaming needs two
  EXPECT_EQ(queue_buffers(s), 2u);
}

TEST(LibcameraPlan, RequestsFollowTheFrameRate) {
  CaptureSettings s;
  LibcameraPlan p;
  std::string err;
  ASSERT_TRUE(plan_libcamera(s, 640, 360, &p, &err)) << err;
  EXPECT_EQ(p.buffer_count, 30u);  // 120 fps: a quarter of a second
}
