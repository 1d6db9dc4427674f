// Our vectorised MOG2 against OpenCV's BackgroundSubtractorMOG2 with the same parameters: the
// same model, so the same masks (ties between exactly equal weights may order differently;
// on these sequences no pixel differs, the bound allows a handful).
#include "mog2_simd.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

using namespace poolcap::segment;

namespace {
// Water with noise, a flickering caustic band (a second background mode), a dark "swimmer"
// crossing, and a learning rate that drops when "recording" starts.
cv::Mat frame(int i, cv::Size size, cv::RNG& rng) {
  cv::Mat img(size, CV_8UC1);
  rng.fill(img, cv::RNG::NORMAL, 150, 3);
  cv::Mat band = img.rowRange(size.height / 3, size.height / 3 + 12);
  if (i % 3 == 0) band += cv::Scalar(40);  // bimodal pixels
  if (i > 60) cv::ellipse(img, {(7 * i) % size.width, size.height / 2}, {40, 10}, 0, 0, 360, cv::Scalar(50), -1);
  return img;
}

void compare(cv::Size size, int mixtures, double var_threshold, int history) {
  SCOPED_TRACE(::testing::Message() << size << " K=" << mixtures << " Tb=" << var_threshold);
  auto ref = cv::createBackgroundSubtractorMOG2(history, var_threshold, false);
  ref->setNMixtures(mixtures);
  Mog2Params p;
  p.mixtures = mixtures;
  p.var_threshold = float(var_threshold);
  p.history = history;
  Mog2Simd ours(p);
  cv::RNG rng(7);
  int64_t differ = 0, fg = 0;
  for (int i = 0; i < 150; ++i) {
    cv::Mat img = frame(i, size, rng), a, b;
    const double lr = i > 100 ? 0.0005 : i > 90 ? 0.0 : -1;
    ref->apply(img, a, lr);
    ours.apply(img, b, lr);
    ASSERT_EQ(b.size(), img.size());
    ASSERT_EQ(b.type(), CV_8UC1);
    differ += cv::countNonZero(a != b);
    fg += cv::countNonZero(b);
    EXPECT_EQ(cv::countNonZero((b != 0) & (b != 255)), 0) << "mask values are 0/255";
  }
  EXPECT_LE(differ, int64_t(size.area()) * 150 / 100000) << "pixels that differ from OpenCV's MOG2";
  EXPECT_GT(fg, int64_t(size.area()) * 150 / 100) << "the swimmer and the flicker's first frames are foreground";
}
}  // namespace

TEST(Mog2Simd, SameMasksAsOpenCvMog2) {
  compare({640, 120}, 5, 16, 500);
  compare({640, 120}, 3, 16, 500);
  compare({101, 37}, 3, 16, 200);  // a width that is no multiple of 16: the row tails
  compare({64, 64}, 1, 25, 100);
  compare({64, 64}, 8, 9, 50);
}

TEST(Mog2Simd, ReadsViewsAndRestartsOnANewSize) {
  Mog2Params p;
  Mog2Simd m(p);
  cv::RNG rng(3);
  cv::Mat big(100, 200, CV_8UC1), fg;
  rng.fill(big, cv::RNG::NORMAL, 120, 2);
  cv::Mat view = big(cv::Rect(3, 10, 150, 50));  // not continuous
  for (int i = 0; i < 20; ++i) m.apply(view, fg, -1);
  EXPECT_EQ(m.frames(), 20);
  EXPECT_LT(cv::countNonZero(fg), 20);  // static water is background
  cv::Mat dark = view.clone();
  dark(cv::Rect(40, 10, 30, 20)).setTo(20);
  m.apply(dark, fg, -1);
  EXPECT_EQ(cv::countNonZero(fg(cv::Rect(40, 10, 30, 20))), 600);
  cv::Mat other(30, 40, CV_8UC1, cv::Scalar(100));
  m.apply(other, fg, -1);
  EXPECT_EQ(m.frames(), 1);
  EXPECT_EQ(fg.size(), other.size());
}
