#include "cleanup.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <climits>

namespace poolcap::segment {
namespace {
cv::Mat disc(int r) {
  return r > 0 ? cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1))
               : cv::Mat();
}

// Pixel count of a filled outer contour: polygon area plus the half-pixel border it cuts off
// (exact for axis-aligned blobs, within a few pixels otherwise; a 1-pixel blob counts 1).
double pixel_area(const std::vector<cv::Point>& c) {
  return cv::contourArea(c) + 0.5 * cv::arcLength(c, true) + 1.0;
}

// Mean of `image` over the component (its filled contour) minus the mean over the background
// pixels of a ring around it (its bounding box grown by half its size, at least 3 px), within
// the water: the ring stops at row `top` (the model's first row, just above the surface), so
// the air above never counts as a bubble's surroundings (and is never decoded).
double contrast_to_ring(const cv::Mat& image, const cv::Mat& fg,
                        const std::vector<cv::Point>& contour, cv::Rect box, int top) {
  int grow = std::max(3, std::max(box.width, box.height) / 2);
  cv::Rect outer(box.x - grow, box.y - grow, box.width + 2 * grow, box.height + 2 * grow);
  outer &= cv::Rect(0, top, image.cols, image.rows - top);
  cv::Mat inner(outer.size(), CV_8UC1, cv::Scalar(0));
  cv::drawContours(inner, std::vector<std::vector<cv::Point>>{contour}, 0, cv::Scalar(255),
                   cv::FILLED, cv::LINE_8, cv::noArray(), INT_MAX, -outer.tl());
  cv::Mat ring = fg(outer) == 0;
  if (cv::countNonZero(ring) == 0) return 0.0;
  return cv::mean(image(outer), inner)[0] - cv::mean(image(outer), ring)[0];
}
}  // namespace

// Erases the components marked for removal in one fill: outer contours of distinct components
// never overlap, so filling them together is filling each in turn
// (Cleanup.RemovingComponentsTogetherEqualsOneByOne), at one call's set-up cost instead of one
// per speckle.
void Cleaner::flush_removed(cv::Mat& fg_full) {
  if (removed_.empty()) return;
  cv::drawContours(fg_full, removed_, -1, cv::Scalar(0), cv::FILLED, cv::LINE_8);
  removed_.clear();
}

Cleaner::Cleaner(const Config& cfg)
    : cfg_(cfg), open_k_(disc(cfg.open_radius)), close_k_(disc(cfg.close_radius)) {}

CleanupReport Cleaner::run(cv::Mat& fg_full, const cv::Mat& image, const cv::Mat& water,
                           const cv::Mat& background, int top) {
  CleanupReport rep;
  // Work on the rows from `top` up, plus a margin of zero rows: opening reaches r_open rows up,
  // closing's dilation r_close more and its erosion looks r_close further; OpenCV ignores the
  // border in both, so with that margin the view gives exactly the full image's result.
  const int margin = Cleaner::margin(cfg_);
  const int y0 = std::clamp(top - margin, 0, fg_full.rows);
  cv::Mat fg = fg_full.rowRange(y0, fg_full.rows);
  // 1. Above the surface is background.
  if (!water.empty()) cv::bitwise_and(fg, water.rowRange(y0, water.rows), fg);
  // 2. Pixel bubble rule: brighter than the background by more than the contrast.
  if (cfg_.bubble_pixel_rule && !background.empty()) {
    cv::Mat img_f;
    image.convertTo(img_f, CV_32F);
    cv::Mat bright = img_f > (background + cfg_.bubble_pixel_contrast);
    fg.setTo(0, bright.rowRange(y0, bright.rows));
  }
  // 3. Morphology: opening removes speckle, closing fills pin holes along the body. Only within
  // the box of what is foreground, grown by the same margin: what lies farther from every
  // foreground pixel is background before and after, so the box gives exactly the whole mask's
  // result (Cleanup.WorkingInTheForegroundsBoxEqualsTheWholeMask) at a fraction of the pixels
  // (a swimmer is a tenth to a fifth of the water).
  const cv::Rect fg_box = cv::boundingRect(fg);
  const cv::Rect work = fg_box.empty()
      ? cv::Rect()
      : cv::Rect(fg_box.x - margin, fg_box.y - margin, fg_box.width + 2 * margin, fg_box.height + 2 * margin) &
            cv::Rect(0, 0, fg.cols, fg.rows);
  cv::Mat sub = fg(work);
  if (!sub.empty()) {
    if (!open_k_.empty()) cv::morphologyEx(sub, sub, cv::MORPH_OPEN, open_k_);
    if (!close_k_.empty()) cv::morphologyEx(sub, sub, cv::MORPH_CLOSE, close_k_);
  }

  // 4. Components (outer contours, 8-connected): small ones and bubble blobs go. Contours cost
  // a fraction of a full labelling pass on a sparse mask, and the rules only need area, box and
  // the pixels of the few small candidates.
  contours_.clear();
  if (!sub.empty())
    cv::findContours(sub, contours_, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE, cv::Point(work.x, y0 + work.y));
  // (contours in full-frame coordinates: the bubble rings and the erasing below use the full mask)
  const int n = int(contours_.size());
  rep.components = n;
  if (n > 0) {
    const double area_all = double(fg_full.total());
    const double min_area = cfg_.min_area_fraction * area_all;
    const double bubble_max = cfg_.bubble_max_area_fraction * area_all;
    areas_.resize(size_t(n));
    int largest = 0;
    for (int i = 0; i < n; ++i) {
      areas_[size_t(i)] = pixel_area(contours_[size_t(i)]);
      if (areas_[size_t(i)] > areas_[size_t(largest)]) largest = i;
    }
    removed_.clear();
    for (int i = 0; i < n; ++i) {
      const double area = areas_[size_t(i)];
      const auto& c = contours_[size_t(i)];
      bool remove = false;
      const bool bubble_candidate = i != largest && cfg_.remove_bubbles && area <= bubble_max;
      if (area < min_area) {
        remove = true;
        ++rep.removed_small;
      } else if (bubble_candidate && (flush_removed(fg_full), true) &&  // the ring sees earlier
                 contrast_to_ring(image, fg_full, c, cv::boundingRect(c), top) >=  // removals as
                     cfg_.bubble_contrast) {                                  // background
        remove = true;
        ++rep.removed_bubbles;
      } else if (i != largest && cfg_.keep_largest_only) {
        remove = true;
        ++rep.removed_other;
      }
      if (remove) removed_.push_back(std::move(contours_[size_t(i)]));
      else rep.bbox |= cv::boundingRect(c);  // an outer contour passes through its extremes
    }
    flush_removed(fg_full);
  }
  // The box is the union of the kept components' boxes (exactly the mask's: what is inside a
  // kept outer contour stays inside its box), with no scan of the mask.
  const int count = sub.empty() ? 0 : cv::countNonZero(sub);
  rep.fg_fraction = double(count) / double(fg_full.total());
  if (count == 0) rep.bbox = cv::Rect();
  return rep;
}

}  // namespace poolcap::segment
