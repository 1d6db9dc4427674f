// Our vectorised CNT against opencv-contrib's BackgroundSubtractorCNT (useHistory, as the
// pipeline configures it): the same integer rules, so exactly the same masks.
#include "cnt_simd.h"

#include <gtest/gtest.h>
#include <opencv2/bgsegm.hpp>
#include <opencv2/imgproc.hpp>

using namespace poolcap::segment;

namespace {
void compare(cv::Size size, int max_stability) {
  SCOPED_TRACE(::testing::Message() << size << " max " << max_stability);
  auto ref = cv::bgsegm::createBackgroundSubtractorCNT(15, true, max_stability, false);
  CntSimd ours(15, max_stability);
  cv::RNG rng(11);
  int64_t fg = 0;
  for (int i = 0; i < 200; ++i) {
    cv::Mat img(size, CV_8UC1);
    rng.fill(img, cv::RNG::NORMAL, 140, i % 7 == 0 ? 4 : 1.5);  // noise, sometimes strong
    if (i > 40 && i < 120) img.rowRange(0, size.height / 4) += cv::Scalar(60);  // a lit band that stays
    if (i > 80) cv::circle(img, {(5 * i) % size.width, size.height / 2}, 12, cv::Scalar(30), -1);
    cv::Mat a, b;
    ref->apply(img, a);
    ours.apply(img, b);
    ASSERT_EQ(cv::countNonZero(a != b), 0) << "frame " << i;
    fg += cv::countNonZero(b);
  }
  EXPECT_GT(fg, int64_t(size.area()) * 200 / 100);
}
}  // namespace

TEST(CntSimd, SameMasksAsOpenCvCnt) {
  compare({640, 96}, 500);
  compare({77, 33}, 60);  // row tails (no multiple of 8)
  compare({64, 48}, 20);  // counters saturating early
}
