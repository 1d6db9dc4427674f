// Mask clean-up after the background model: surface, bubble pixels, morphology, components.
// The rules are listed in README.md ("Clean-up rules"); each is one step below, in that order.
#pragma once

#include <opencv2/core.hpp>

#include <poolcap/segment.h>

#include <vector>

namespace poolcap::segment {

struct CleanupReport {
  int components = 0;        // after morphology
  int removed_small = 0;     // below min_area_fraction
  int removed_bubbles = 0;   // bubble rule
  int removed_other = 0;     // keep_largest_only
  cv::Rect bbox;
  double fg_fraction = 0.0;
};

class Cleaner {
 public:
  explicit Cleaner(const Config& cfg);
  // fg: CV_8UC1 0/255, modified in place. image: the channel the model saw. water: 255 where
  // pixels may be foreground (empty: everywhere). background: CV_32FC1 estimate for the pixel
  // bubble rule (empty: rule skipped). top: rows above it are known to be 0 in fg (the model
  // never saw them): morphology and the component search skip them, with the same result.
  CleanupReport run(cv::Mat& fg, const cv::Mat& image, const cv::Mat& water,
                    const cv::Mat& background, int top = 0);
  // How many rows above `top` run() reads (of fg, and of image for the pixel bubble rule); the
  // bubble rings stop at `top`. Rows of `image` above top - margin() may be left undecoded.
  static int margin(const Config& cfg) { return cfg.open_radius + 2 * cfg.close_radius + 1; }

 private:
  void flush_removed(cv::Mat& fg_full);

  Config cfg_;
  cv::Mat open_k_, close_k_;
  std::vector<std::vector<cv::Point>> contours_, removed_;
  std::vector<double> areas_;
};

}  // namespace poolcap::segment
