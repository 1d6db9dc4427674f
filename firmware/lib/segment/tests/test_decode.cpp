// Scaled decode: the channel we make at 640x360 matches a full decode + colour conversion +
// resize, and damaged payloads come back as errors (never a crash, never a half-grey frame).
#include "decode.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <turbojpeg.h>

using namespace poolcap::segment;

namespace {
cv::Mat test_scene(int w, int h) {
  cv::Mat img(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img.at<cv::Vec3b>(y, x) = cv::Vec3b(uint8_t(80 + 120 * x / w), uint8_t(60 + 100 * y / h),
                                          uint8_t(40 + (x + y) % 64));
  cv::ellipse(img, {w / 2, h / 2}, {w / 6, h / 12}, 10, 0, 360, cv::Scalar(30, 90, 140), -1);
  cv::circle(img, {w / 5, h / 3}, h / 20, cv::Scalar(250, 250, 250), -1);
  return img;
}

std::vector<uint8_t> jpeg(const cv::Mat& bgr, int subsamp = TJSAMP_422, int quality = 90) {
  tjhandle h = tjInitCompress();
  unsigned char* out = nullptr;
  unsigned long size = 0;
  int rc = tjCompress2(h, bgr.data, bgr.cols, int(bgr.step), bgr.rows, TJPF_BGR, &out, &size,
                       subsamp, quality, 0);
  EXPECT_EQ(rc, 0) << tjGetErrorStr2(h);
  std::vector<uint8_t> v(out, out + size);
  tjFree(out);
  tjDestroy(h);
  return v;
}

double mean_abs_diff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  return cv::mean(d)[0];
}

const cv::Size kProc(640, 360);
}  // namespace

TEST(Decode, ScaledSizeUsesTheSmallestDctScaleCoveringTheProcessingSize) {
  EXPECT_EQ(FrameDecoder::scaled_size(1280, 720, kProc), cv::Size(640, 360));
  EXPECT_EQ(FrameDecoder::scaled_size(1920, 1080, kProc), cv::Size(720, 405));
  EXPECT_EQ(FrameDecoder::scaled_size(640, 360, kProc), cv::Size(640, 360));
  EXPECT_EQ(FrameDecoder::scaled_size(2560, 1440, kProc), cv::Size(640, 360));
}

TEST(Decode, BlueLumaAndCbMatchAFullDecode) {
  cv::Mat bgr = test_scene(1280, 720);
  for (int subsamp : {TJSAMP_422, TJSAMP_420, TJSAMP_444}) {
    SCOPED_TRACE(subsamp);
    auto j = jpeg(bgr, subsamp);
    cv::Mat full = cv::imdecode(j, cv::IMREAD_COLOR);
    cv::Mat ref_b, ref_y, ycc, ref_cb;
    cv::extractChannel(full, ref_b, 0);
    cv::cvtColor(full, ref_y, cv::COLOR_BGR2GRAY);
    cv::cvtColor(full, ycc, cv::COLOR_BGR2YCrCb);
    cv::extractChannel(ycc, ref_cb, 2);
    for (auto* m : {&ref_b, &ref_y, &ref_cb}) cv::resize(*m, *m, kProc, 0, 0, cv::INTER_AREA);

    std::string err;
    cv::Mat out;
    FrameDecoder blue(Channel::Blue, kProc, false), luma(Channel::Luma, kProc, false),
        cb(Channel::Cb, kProc, false);
    ASSERT_TRUE(blue.decode(j.data(), j.size(), kFourccMJPG, 1280, 720, out, err)) << err;
    EXPECT_EQ(out.size(), kProc);
    EXPECT_LT(mean_abs_diff(out, ref_b), 3.0);
    ASSERT_TRUE(luma.decode(j.data(), j.size(), kFourccMJPG, 1280, 720, out, err)) << err;
    EXPECT_LT(mean_abs_diff(out, ref_y), 2.0);
    ASSERT_TRUE(cb.decode(j.data(), j.size(), kFourccMJPG, 1280, 720, out, err)) << err;
    EXPECT_LT(mean_abs_diff(out, ref_cb), 3.0);
  }
}

TEST(Decode, FullHdIsScaledThenAreaResized) {
  cv::Mat bgr = test_scene(1920, 1080);
  auto j = jpeg(bgr);
  cv::Mat ref_b;
  cv::extractChannel(cv::imdecode(j, cv::IMREAD_COLOR), ref_b, 0);
  cv::resize(ref_b, ref_b, kProc, 0, 0, cv::INTER_AREA);
  FrameDecoder d(Channel::Blue, kProc, false);
  cv::Mat out;
  std::string err;
  ASSERT_TRUE(d.decode(j.data(), j.size(), kFourccMJPG, 1920, 1080, out, err)) << err;
  EXPECT_LT(mean_abs_diff(out, ref_b), 3.0);
}

TEST(Decode, YuyvChannelsMatchTheSamples) {
  const int w = 1280, h = 720;
  std::vector<uint8_t> yuyv(size_t(w) * h * 2);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; x += 2) {
      uint8_t* p = &yuyv[(size_t(y) * w + x) * 2];
      p[0] = p[2] = uint8_t(16 + (x * 200) / w);  // Y ramps left to right
      p[1] = uint8_t(128 + (y * 100) / h);        // U (Cb) ramps down
      p[3] = 128;
    }
  FrameDecoder luma(Channel::Luma, kProc, false), cb(Channel::Cb, kProc, false),
      blue(Channel::Blue, kProc, false);
  cv::Mat out;
  std::string err;
  ASSERT_TRUE(luma.decode(yuyv.data(), yuyv.size(), kFourccYUYV, w, h, out, err)) << err;
  EXPECT_NEAR(out.at<uint8_t>(100, 0), 16, 1);
  EXPECT_NEAR(out.at<uint8_t>(100, 639), 16 + 199, 2);
  ASSERT_TRUE(cb.decode(yuyv.data(), yuyv.size(), kFourccYUYV, w, h, out, err)) << err;
  EXPECT_NEAR(out.at<uint8_t>(0, 300), 128, 1);
  EXPECT_NEAR(out.at<uint8_t>(359, 300), 227, 2);
  ASSERT_TRUE(blue.decode(yuyv.data(), yuyv.size(), kFourccYUYV, w, h, out, err)) << err;
  // B = Y + 1.772 (Cb - 128): at the bottom-left, 16 + 1.772 * 99 = 191
  EXPECT_NEAR(out.at<uint8_t>(359, 0), 191, 3);
}

TEST(Decode, DamagedPayloadsAreErrorsNotCrashes) {
  auto j = jpeg(test_scene(1280, 720));
  FrameDecoder d(Channel::Blue, kProc, false);
  cv::Mat out;
  std::string err;
  // truncated in the entropy-coded data: libjpeg only warns; we refuse the frame
  std::vector<uint8_t> cut(j.begin(), j.begin() + j.size() / 2);
  EXPECT_FALSE(d.decode(cut.data(), cut.size(), kFourccMJPG, 1280, 720, out, err));
  EXPECT_NE(err.find("JPEG"), std::string::npos) << err;
  // ... unless the configuration accepts warnings
  FrameDecoder lenient(Channel::Blue, kProc, true);
  EXPECT_TRUE(lenient.decode(cut.data(), cut.size(), kFourccMJPG, 1280, 720, out, err)) << err;
  // garbage, a cut header, nothing, the wrong size, a short YUYV frame
  std::vector<uint8_t> junk(5000);
  cv::randu(cv::Mat(junk, false), 0, 255);
  EXPECT_FALSE(d.decode(junk.data(), junk.size(), kFourccMJPG, 1280, 720, out, err));
  EXPECT_FALSE(d.decode(j.data(), 100, kFourccMJPG, 1280, 720, out, err));
  EXPECT_FALSE(d.decode(j.data(), 0, kFourccMJPG, 1280, 720, out, err));
  EXPECT_FALSE(d.decode(j.data(), j.size(), kFourccMJPG, 1920, 1080, out, err));
  EXPECT_NE(err.find("1280x720"), std::string::npos) << err;
  EXPECT_FALSE(d.decode(j.data(), j.size(), kFourccYUYV, 1280, 720, out, err));
  EXPECT_FALSE(d.decode(j.data(), j.size(), 0x34325247 /* RG24 */, 1280, 720, out, err));
  // corrupt bytes in the middle of the scan
  std::vector<uint8_t> flipped = j;
  cv::RNG rng(1);
  for (int i = 0; i < 200; ++i) flipped[600 + rng.uniform(0, int(j.size()) - 700)] ^= 0xA5;
  bool ok = d.decode(flipped.data(), flipped.size(), kFourccMJPG, 1280, 720, out, err);
  if (ok) {  // libjpeg may not notice every flip; it must not crash
    EXPECT_EQ(out.size(), kProc);
  }
  // and the decoder still works afterwards
  EXPECT_TRUE(d.decode(j.data(), j.size(), kFourccMJPG, 1280, 720, out, err)) << err;
}

// Blue from the decoded planes (fixed-point, vectorised, chroma replicated) against the JFIF
// formula computed exactly from the same planes; a width that is no multiple of 16 exercises
// the row tails.
TEST(Decode, BlueIsTheJfifFormulaOnTheDecodedPlanes) {
  const int w = 1000, h = 600;
  const cv::Size proc(500, 300);
  cv::Mat bgr = test_scene(w, h);
  for (int subsamp : {TJSAMP_422, TJSAMP_420, TJSAMP_444}) {
    SCOPED_TRACE(subsamp);
    auto j = jpeg(bgr, subsamp);
    tjhandle tj = tjInitDecompress();
    cv::Mat y(tjPlaneHeight(0, proc.width, subsamp), tjPlaneWidth(0, proc.width, subsamp), CV_8UC1);
    cv::Mat cb(tjPlaneHeight(1, proc.height, subsamp), tjPlaneWidth(1, proc.width, subsamp), CV_8UC1);
    cv::Mat cr = cb.clone();
    unsigned char* planes[3] = {y.data, cb.data, cr.data};
    int strides[3] = {y.cols, cb.cols, cr.cols};
    ASSERT_EQ(tjDecompressToYUVPlanes(tj, j.data(), j.size(), planes, proc.width, strides, proc.height, 0), 0);
    tjDestroy(tj);
    cv::Mat want(proc, CV_8UC1);
    const int sx = proc.width / cb.cols, sy = proc.height / cb.rows;
    for (int r = 0; r < proc.height; ++r)
      for (int c = 0; c < proc.width; ++c)
        want.at<uint8_t>(r, c) = cv::saturate_cast<uint8_t>(
            y.at<uint8_t>(r, c) + std::floor(1.772 * (cb.at<uint8_t>(r / sy, c / sx) - 128) + 0.5));
    FrameDecoder d(Channel::Blue, proc, false);
    cv::Mat out;
    std::string err;
    ASSERT_TRUE(d.decode(j.data(), j.size(), kFourccMJPG, w, h, out, err)) << err;
    ASSERT_EQ(out.size(), proc);
    cv::Mat diff;
    cv::absdiff(out, want, diff);
    double worst = 0;
    cv::minMaxLoc(diff, nullptr, &worst);
    EXPECT_LE(worst, 1.0);  // 1.772 x 125 = 221.5 rounds down in fixed point
    EXPECT_LT(cv::countNonZero(diff), int(want.total() / 100));
  }
}

// Rows above the water are not decoded: from the first row needed on, the channel equals the
// whole decode exactly; above, it is 0. For 720p (DCT scale 1/2, no resize) and 1080p (3/8, then
// bilinear: the margin keeps the resized rows exact), every channel and chroma layout.
TEST(Decode, RowsAboveTheFirstNeededAreSkippedAndTheRestIsExact) {
  for (cv::Size src : {cv::Size(1280, 720), cv::Size(1920, 1080)}) {
    cv::Mat bgr = test_scene(src.width, src.height);
    for (int subsamp : {TJSAMP_422, TJSAMP_420}) {
      auto j = jpeg(bgr, subsamp);
      for (Channel ch : {Channel::Blue, Channel::Luma, Channel::Cb}) {
        SCOPED_TRACE(testing::Message() << src << " subsamp " << subsamp << " channel " << int(ch));
        FrameDecoder whole(ch, kProc, false), part(ch, kProc, false);
        cv::Mat want, got;
        std::string err;
        ASSERT_TRUE(whole.decode(j.data(), j.size(), kFourccMJPG, src.width, src.height, want, err)) << err;
        for (int first : {0, 1, 37, 93, 200, 359}) {
          part.set_first_row(first);
          ASSERT_TRUE(part.decode(j.data(), j.size(), kFourccMJPG, src.width, src.height, got, err)) << err;
          ASSERT_EQ(got.size(), kProc);
          EXPECT_EQ(cv::countNonZero(got.rowRange(first, kProc.height) != want.rowRange(first, kProc.height)), 0)
              << "first row " << first;
        }
        // 0 above, where whole blocks were skipped (at least the first rows for a line at 200)
        part.set_first_row(200);
        ASSERT_TRUE(part.decode(j.data(), j.size(), kFourccMJPG, src.width, src.height, got, err)) << err;
        EXPECT_EQ(cv::countNonZero(got.rowRange(0, 150)), 0);
        // and back to whole frames
        part.set_first_row(0);
        ASSERT_TRUE(part.decode(j.data(), j.size(), kFourccMJPG, src.width, src.height, got, err)) << err;
        EXPECT_EQ(cv::countNonZero(got != want), 0);
      }
    }
  }
}
