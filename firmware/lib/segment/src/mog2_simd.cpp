#include "mog2_simd.h"

#include <opencv2/core/hal/intrin.hpp>

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace poolcap::segment {
namespace {

using cv::v_float32x4;
using cv::v_uint32x4;

struct Consts {
  v_float32x4 alpha, alpha1, prune, neg_prune, tb_ratio, tb, tg, var_init, var_min, var_max, zero,
      one, eps;
};

// One step of the model for 4 pixels. w/mu/var point at the first of the 4 pixels in mode plane 0;
// `plane` is the distance between mode planes. Returns the background mask (all ones = bg).
//
// Most pixels are water that its heaviest mode explains: once every lane has found its fitting
// mode, the remaining modes only decay (and are pruned), only the modes up to the last fit are
// updated, no mode is added, and when all lanes fit their first mode the order cannot change,
// so the sort pass is skipped. These are branches per group of 4 pixels, not per pixel.
template <int K>
__attribute__((always_inline)) inline v_float32x4 step4(float* w, float* mu, float* var, size_t plane,
                                                        const v_float32x4& x, const Consts& c,
                                                        bool add_modes) {
  v_float32x4 W[K], M[K], V[K], D[K], D2[K], fit[K];
#pragma GCC unroll 8
  for (int k = 0; k < K; ++k) {
    W[k] = cv::v_load(w + k * plane);
    M[k] = V[k] = D[k] = D2[k] = fit[k] = c.zero;  // (dead stores, for the compiler's checks)
  }
  // Walk the modes in weight order, as OpenCV does, but on every lane at once: `found` marks the
  // lanes whose first fitting mode has been seen; later modes only decay there.
  v_float32x4 total = c.zero, found = c.zero, bg = c.zero, wfit = c.one;
  int searched = K;  // modes 0..searched-1 may hold a lane's fitting mode
#pragma GCC unroll 8
  for (int k = 0; k < K; ++k) {
    v_float32x4 wn = c.alpha1 * W[k] + c.prune;  // decayed weight
    if (k < searched) {
      M[k] = cv::v_load(mu + k * plane);
      V[k] = cv::v_load(var + k * plane);
      const v_float32x4 active = (W[k] > c.zero) & ~found;
      D[k] = M[k] - x;
      D2[k] = D[k] * D[k];
      // Background: one of the modes up to the first fit, while the weight before it is < TB.
      bg = bg | (active & (total < c.tb_ratio) & (D2[k] < c.tb * V[k]));
      fit[k] = active & (D2[k] < c.tg * V[k]);
      found = found | fit[k];
      wn = cv::v_select(fit[k], wn + c.alpha, wn);
      wfit = cv::v_select(fit[k], wn, wfit);
      if (cv::v_signmask(found) == 0xF) searched = k + 1;
    }
    wn = cv::v_select(wn < c.neg_prune, c.zero, wn);  // prune (never the fitting mode)
    total = total + wn;
    W[k] = wn;
  }
  // The fitting mode follows the sample at rate alpha / its new weight.
  const v_float32x4 kf = c.alpha / wfit;
#pragma GCC unroll 8
  for (int k = 0; k < searched; ++k) {
    M[k] = cv::v_select(fit[k], M[k] - kf * D[k], M[k]);
    v_float32x4 vn = V[k] + kf * (D2[k] - V[k]);
    vn = cv::v_min(cv::v_max(vn, c.var_min), c.var_max);
    V[k] = cv::v_select(fit[k], vn, V[k]);
  }
  const v_float32x4 has_total = total > c.eps;
  const v_float32x4 inv = cv::v_select(has_total, c.one / cv::v_select(has_total, total, c.one), c.zero);
#pragma GCC unroll 8
  for (int k = 0; k < K; ++k) W[k] = W[k] * inv;
  bool reorder = searched > 1;
  if (add_modes && searched == K && cv::v_signmask(found) != 0xF) {
    // No mode fits: a new one (weight alpha, mean = sample, var_init) replaces the weakest, or
    // takes the first free slot; the others make room (x (1 - alpha)). Alone it weighs 1.
    const v_float32x4 nofit = ~found;
    v_float32x4 used = c.zero;
#pragma GCC unroll 8
    for (int k = 0; k < K; ++k) used = used + ((W[k] > c.zero) & c.one);
    const v_float32x4 slot = cv::v_min(used, cv::v_setall_f32(float(K - 1)));
    // (with K = 1 the replaced mode is always alone)
    const v_float32x4 w_new = K == 1 ? c.one : cv::v_select(used == c.zero, c.one, c.alpha);
#pragma GCC unroll 8
    for (int k = 0; k < K; ++k) {
      const v_float32x4 here = nofit & (slot == cv::v_setall_f32(float(k)));
      W[k] = cv::v_select(nofit, W[k] * c.alpha1, W[k]);
      W[k] = cv::v_select(here, w_new, W[k]);
      M[k] = cv::v_select(here, x, M[k]);
      V[k] = cv::v_select(here, c.var_init, V[k]);
    }
    reorder = true;
  }
  if (reorder) {
    // Only one mode changed its weight relative to the others (the fitting one went up, or the
    // new one came in at the bottom): one upward compare-exchange pass restores the order.
#pragma GCC unroll 8
    for (int k = searched; k < K; ++k) {  // modes below the last fit were not loaded yet
      M[k] = cv::v_load(mu + k * plane);
      V[k] = cv::v_load(var + k * plane);
    }
#pragma GCC unroll 8
    for (int k = K - 1; k > 0; --k) {
      const v_float32x4 up = W[k] > W[k - 1];
      const v_float32x4 w0 = W[k - 1], m0 = M[k - 1], v0 = V[k - 1];
      W[k - 1] = cv::v_select(up, W[k], w0);
      W[k] = cv::v_select(up, w0, W[k]);
      M[k - 1] = cv::v_select(up, M[k], m0);
      M[k] = cv::v_select(up, m0, M[k]);
      V[k - 1] = cv::v_select(up, V[k], v0);
      V[k] = cv::v_select(up, v0, V[k]);
    }
#pragma GCC unroll 8
    for (int k = 0; k < K; ++k) {
      cv::v_store(mu + k * plane, M[k]);
      cv::v_store(var + k * plane, V[k]);
    }
  } else {
    cv::v_store(mu, M[0]);
    cv::v_store(var, V[0]);
  }
#pragma GCC unroll 8
  for (int k = 0; k < K; ++k) cv::v_store(w + k * plane, W[k]);
  return bg;
}

inline v_float32x4 u8_to_f32(const cv::v_uint16x8& h, bool high) {
  cv::v_uint32x4 a, b;
  cv::v_expand(h, a, b);
  return cv::v_cvt_f32(cv::v_reinterpret_as_s32(high ? b : a));
}

}  // namespace

Mog2Simd::Mog2Simd(const Mog2Params& p) : p_(p) {
  if (p_.mixtures < 1 || p_.mixtures > 8) throw std::invalid_argument("MOG2 mixtures must be in 1..8");
  p_.var_min = std::min(p.var_min, p.var_max);
  p_.var_max = std::max(p.var_min, p.var_max);
}

void Mog2Simd::apply(const cv::Mat& image, cv::Mat& fg, double learning_rate) {
  CV_Assert(image.type() == CV_8UC1);
  if (frames_ == 0 || learning_rate >= 1 || image.size() != size_) {
    size_ = image.size();
    frames_ = 0;
    const size_t row = (size_t(size_.width) + 15) / 16 * 16;
    padded_ = row * size_t(size_.height);
    const size_t n = padded_ * size_t(p_.mixtures);
    w_.assign(n, 0.f);  // weight 0 = an unused slot
    mu_.assign(n, 0.f);
    var_.assign(n, 0.f);
  }
  ++frames_;
  const double lr = learning_rate >= 0 && frames_ > 1
                        ? learning_rate
                        : 1.0 / std::min(2 * frames_, std::max(1, p_.history));
  fg.create(size_, CV_8UC1);
  switch (p_.mixtures) {
    case 1: run<1>(image, fg, float(lr)); break;
    case 2: run<2>(image, fg, float(lr)); break;
    case 3: run<3>(image, fg, float(lr)); break;
    case 4: run<4>(image, fg, float(lr)); break;
    case 5: run<5>(image, fg, float(lr)); break;
    case 6: run<6>(image, fg, float(lr)); break;
    case 7: run<7>(image, fg, float(lr)); break;
    default: run<8>(image, fg, float(lr)); break;
  }
}

template <int K>
void Mog2Simd::run(const cv::Mat& image, cv::Mat& fg, float alpha) {
  Consts c;
  c.alpha = cv::v_setall_f32(alpha);
  c.alpha1 = cv::v_setall_f32(1.f - alpha);
  c.prune = cv::v_setall_f32(-alpha * p_.complexity_ct);
  c.neg_prune = cv::v_setall_f32(alpha * p_.complexity_ct);
  c.tb_ratio = cv::v_setall_f32(p_.background_ratio);
  c.tb = cv::v_setall_f32(p_.var_threshold);
  c.tg = cv::v_setall_f32(p_.var_threshold_gen);
  c.var_init = cv::v_setall_f32(p_.var_init);
  c.var_min = cv::v_setall_f32(p_.var_min);
  c.var_max = cv::v_setall_f32(p_.var_max);
  c.zero = cv::v_setzero_f32();
  c.one = cv::v_setall_f32(1.f);
  c.eps = cv::v_setall_f32(FLT_EPSILON);
  const bool add_modes = alpha > 0.f;  // OpenCV adds no mode when it does not learn

  const int cols = size_.width;
  const size_t row = (size_t(cols) + 15) / 16 * 16;
  uint8_t in16[16], out16[16];
  for (int y = 0; y < size_.height; ++y) {
    const uint8_t* src = image.ptr<uint8_t>(y);
    uint8_t* dst = fg.ptr<uint8_t>(y);
    for (int x0 = 0; x0 < cols; x0 += 16) {
      const int n = std::min(16, cols - x0);
      const uint8_t* s = src + x0;
      if (n < 16) {  // the row's tail: padded lanes run on zeros, their output is dropped
        std::memset(in16, 0, sizeof in16);
        std::memcpy(in16, s, size_t(n));
        s = in16;
      }
      const cv::v_uint8x16 px = cv::v_load(s);
      cv::v_uint16x8 lo, hi;
      cv::v_expand(px, lo, hi);
      const size_t off = size_t(y) * row + size_t(x0);
      float* w = w_.data() + off;
      float* mu = mu_.data() + off;
      float* var = var_.data() + off;
      const v_float32x4 b0 = step4<K>(w, mu, var, padded_, u8_to_f32(lo, false), c, add_modes);
      const v_float32x4 b1 = step4<K>(w + 4, mu + 4, var + 4, padded_, u8_to_f32(lo, true), c, add_modes);
      const v_float32x4 b2 = step4<K>(w + 8, mu + 8, var + 8, padded_, u8_to_f32(hi, false), c, add_modes);
      const v_float32x4 b3 = step4<K>(w + 12, mu + 12, var + 12, padded_, u8_to_f32(hi, true), c, add_modes);
      // Foreground = not background: 255 per pixel.
      const cv::v_uint8x16 bgmask =
          cv::v_pack_b(cv::v_reinterpret_as_u32(b0), cv::v_reinterpret_as_u32(b1),
                       cv::v_reinterpret_as_u32(b2), cv::v_reinterpret_as_u32(b3));
      const cv::v_uint8x16 fgmask = ~bgmask;
      if (n == 16) {
        cv::v_store(dst + x0, fgmask);
      } else {
        cv::v_store(out16, fgmask);
        std::memcpy(dst + x0, out16, size_t(n));
      }
    }
  }
}

}  // namespace poolcap::segment
