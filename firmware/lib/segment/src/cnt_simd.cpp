#include "cnt_simd.h"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <cstdlib>

namespace poolcap::segment {
namespace {
constexpr int kThreshold = 5;          // |now - previous| below this: stable (OpenCV's value)
constexpr int kThresholdHistory = 30;  // |now - history colour| below this: the history colour

// The scalar rules, as OpenCV's BGSubtractPixelWithHistory; used for the row tails.
inline uint8_t step1(uint8_t c, uint8_t& prev, uint8_t& hc, uint16_t& s, uint16_t& hs, int mn, int mx) {
  bool fg;
  if (std::abs(c - hc) < kThresholdHistory) {
    s = 0;
    if (hs < mx) ++hs;
    fg = hs <= mn;
  } else if (std::abs(c - prev) < kThreshold) {
    if (s < mx) ++s;
    if (s > mn && s >= hs) {
      hc = c;
      hs = s;
      fg = false;
    } else {
      if (s > mn && hs > 0) --hs;
      fg = true;
    }
  } else {
    s = 0;
    if (hs > 0) --hs;
    fg = true;
  }
  prev = c;
  return fg ? 255 : 0;
}
}  // namespace

CntSimd::CntSimd(int min_stability, int max_stability)
    : min_(std::max(0, min_stability)), max_(std::clamp(max_stability, min_ + 1, 32767)) {}

void CntSimd::apply(const cv::Mat& image, cv::Mat& fg) {
  CV_Assert(image.type() == CV_8UC1);
  const int w = image.cols, h = image.rows;
  fg.create(image.size(), CV_8UC1);
  if (image.size() != size_) {  // as OpenCV: history colour and previous frame = this frame
    size_ = image.size();
    const size_t n = size_t(w) * size_t(h);
    stab_.assign(n, 0);
    hist_stab_.assign(n, 0);
    hist_color_.resize(n);
    prev_.resize(n);
    for (int y = 0; y < h; ++y) {
      std::copy_n(image.ptr<uint8_t>(y), w, hist_color_.data() + size_t(y) * size_t(w));
      std::copy_n(image.ptr<uint8_t>(y), w, prev_.data() + size_t(y) * size_t(w));
    }
  }
  const uint16_t mn = uint16_t(min_), mx = uint16_t(max_);
  for (int y = 0; y < h; ++y) {
    const size_t o = size_t(y) * size_t(w);
    const uint8_t* cur = image.ptr<uint8_t>(y);
    uint8_t* out = fg.ptr<uint8_t>(y);
    uint8_t* prev = prev_.data() + o;
    uint8_t* hc = hist_color_.data() + o;
    uint16_t* s = stab_.data() + o;
    uint16_t* hs = hist_stab_.data() + o;
    int x = 0;
#if CV_SIMD128
    using cv::v_int16x8;
    const v_int16x8 thr = cv::v_setall_s16(kThreshold), thr_h = cv::v_setall_s16(kThresholdHistory),
                    vmin = cv::v_setall_s16(int16_t(mn)), vmax = cv::v_setall_s16(int16_t(mx)),
                    one = cv::v_setall_s16(1), zero = cv::v_setzero_s16();
    for (; x + 8 <= w; x += 8) {
      const v_int16x8 c = cv::v_reinterpret_as_s16(cv::v_load_expand(cur + x));
      const v_int16x8 p = cv::v_reinterpret_as_s16(cv::v_load_expand(prev + x));
      v_int16x8 hcol = cv::v_reinterpret_as_s16(cv::v_load_expand(hc + x));
      v_int16x8 st = cv::v_reinterpret_as_s16(cv::v_load(s + x));
      v_int16x8 hst = cv::v_reinterpret_as_s16(cv::v_load(hs + x));
      const v_int16x8 near_hist = cv::v_reinterpret_as_s16(cv::v_absdiff(c, hcol)) < thr_h;
      const v_int16x8 stable = ~near_hist & (cv::v_reinterpret_as_s16(cv::v_absdiff(c, p)) < thr);
      const v_int16x8 changed = ~near_hist & ~stable;
      // near the history colour: stability 0, history +1 (saturating); bg once past min
      const v_int16x8 hs_up = cv::v_min(hst + one, vmax);
      const v_int16x8 hs_down = cv::v_max(hst - one, zero);
      const v_int16x8 s_up = cv::v_min(st + one, vmax);
      const v_int16x8 long_stable = stable & (s_up > vmin);
      const v_int16x8 replaces = long_stable & (s_up >= hst);  // becomes the history colour
      const v_int16x8 loses = long_stable & ~replaces;         // stable, but less than history
      v_int16x8 fgm = (near_hist & (hs_up <= vmin)) | (stable & ~replaces) | changed;
      hst = cv::v_select(near_hist, hs_up, hst);
      hst = cv::v_select(replaces, s_up, hst);
      hst = cv::v_select(loses | changed, hs_down, hst);
      hcol = cv::v_select(replaces, c, hcol);
      st = cv::v_select(stable, s_up, zero);
      cv::v_store(s + x, cv::v_reinterpret_as_u16(st));
      cv::v_store(hs + x, cv::v_reinterpret_as_u16(hst));
      cv::v_pack_store(hc + x, cv::v_reinterpret_as_u16(hcol));
      cv::v_pack_store(prev + x, cv::v_reinterpret_as_u16(c));
      cv::v_pack_store(out + x, cv::v_reinterpret_as_u16(fgm & cv::v_setall_s16(255)));
    }
#endif
    for (; x < w; ++x) out[x] = step1(cur[x], prev[x], hc[x], s[x], hs[x], mn, mx);
  }
}

}  // namespace poolcap::segment
