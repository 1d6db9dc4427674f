// Zivkovic's adaptive Gaussian mixture (MOG2) for one 8-bit channel, vectorised.
//
// The same model as OpenCV's BackgroundSubtractorMOG2 (Zivkovic 2004, Zivkovic & van der Heijden
// 2006) with the same parameters and update equations, detect-shadows off: per pixel up to K
// Gaussians kept sorted by weight; a pixel is background when it lies within Tb variances of one of
// the heaviest modes whose cumulative weight stays below TB; the first mode (in weight order)
// within Tg variances absorbs it (weight + alpha, mean and variance by alpha/weight); modes whose
// weight falls below alpha*cT are pruned; an unmatched pixel replaces the weakest mode.
//
// Why our own: OpenCV's CPU path walks each pixel's modes with branches and scalar floats
// (~15 ns per pixel here, more than the whole DCT-scaled decode of the frame). Here every
// pixel runs the same branch-free steps over all K slots on 4 float lanes (OpenCV's universal
// intrinsics: SSE2 on x86-64, NEON on the Raspberry Pi), the state is laid out mode-major
// (structure of arrays) so each lane loads contiguously, and the sort after an update is one
// upward compare-exchange pass (only one mode changes order per frame). The masks agree with
// OpenCV's (test_mog2_simd.cpp measures it: ties between equal weights may sort differently).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace poolcap::segment {

struct Mog2Params {
  int history = 500;
  float var_threshold = 16.f;       // Tb: background test, squared Mahalanobis distance
  float var_threshold_gen = 9.f;    // Tg: a sample belongs to a mode (OpenCV default 3^2)
  float background_ratio = 0.9f;    // TB: cumulative weight of the background modes
  float var_init = 15.f, var_min = 4.f, var_max = 75.f;  // OpenCV's defaults
  float complexity_ct = 0.05f;      // cT: prior that prunes modes below alpha*cT
  int mixtures = 5;                 // K, 1..8
};

class Mog2Simd {
 public:
  explicit Mog2Simd(const Mog2Params& p);
  // image: CV_8UC1 (any step); fg: CV_8UC1 of the same size, 0 = background, 255 = foreground.
  // learning_rate < 0: automatic, 1/min(2n, history) as OpenCV's. A new size restarts the model.
  void apply(const cv::Mat& image, cv::Mat& fg, double learning_rate);
  int frames() const { return frames_; }

 private:
  template <int K>
  void run(const cv::Mat& image, cv::Mat& fg, float alpha);

  Mog2Params p_;
  cv::Size size_;
  int frames_ = 0;
  size_t padded_ = 0;            // pixels per mode plane, a multiple of 16
  std::vector<float> w_, mu_, var_;  // [mode][pixel], mode-major
  std::vector<uint8_t> in_tail_, out_tail_;
};

}  // namespace poolcap::segment
