// CNT ("counting", Sagi Zeevi 2016; opencv-contrib bgsegm's BackgroundSubtractorCNT with
// useHistory) for one 8-bit channel, vectorised.
//
// Per pixel: how long it has been stable (|now - previous frame| < 5), the colour that was
// stable longest ("history") and how stable that was. A pixel within 30 levels of its history
// colour is background once the history has more than minPixelStability frames; a pixel stable
// for longer than its history replaces it; anything else is foreground. Counters saturate at
// maxPixelStability. The same rules as OpenCV's, so the same masks (test_cnt_simd.cpp), without
// its virtual call per pixel and 16-byte state: here 16-bit counters and an 8-bit colour, on 8
// lanes of OpenCV's universal intrinsics (SSE2 / NEON).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace poolcap::segment {

class CntSimd {
 public:
  // max_stability is clamped to 1..32767 (the 16-bit counters); min < max.
  CntSimd(int min_stability, int max_stability);
  // image: CV_8UC1; fg: CV_8UC1 of the same size, 0 or 255. A new size restarts the model.
  void apply(const cv::Mat& image, cv::Mat& fg);

 private:
  int min_, max_;
  cv::Size size_;
  std::vector<uint16_t> stab_, hist_stab_;
  std::vector<uint8_t> hist_color_, prev_;
};

}  // namespace poolcap::segment
