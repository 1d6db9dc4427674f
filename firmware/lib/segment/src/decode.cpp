#include "decode.h"

#include <turbojpeg.h>

#include <cstdio>  // jpeglib.h needs FILE and size_t declared first
#include <jpeglib.h>
// For the IDCT method table (struct jpeg_inverse_dct): the same override turbojpeg.c makes for
// tjDecompressToYUVPlanes. Debian's libjpeg62-turbo-dev installs this header.
#include <jpegint.h>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <csetjmp>

namespace poolcap::segment {

// libjpeg's decompressor with errors turned into a longjmp back to guarded() and warnings (a
// damaged entropy segment: libjpeg fills in and goes on) remembered.
struct FrameDecoder::Jpeg {
  struct Err {
    jpeg_error_mgr mgr;  // first: libjpeg's pointer to it is a pointer to this
    std::jmp_buf jmp;
    Jpeg* self;
  };
  jpeg_decompress_struct d{};
  Err err{};
  std::string error, warning;

  Jpeg() {
    d.err = jpeg_std_error(&err.mgr);
    err.self = this;
    err.mgr.error_exit = [](j_common_ptr c) {
      Err* e = reinterpret_cast<Err*>(c->err);
      e->self->error = message(c);
      std::longjmp(e->jmp, 1);
    };
    err.mgr.emit_message = [](j_common_ptr c, int level) {
      Err* e = reinterpret_cast<Err*>(c->err);
      if (level >= 0) return;  // trace messages
      ++c->err->num_warnings;
      if (e->self->warning.empty()) e->self->warning = message(c);
    };
    jpeg_create_decompress(&d);  // errors only on a library version mismatch
  }
  ~Jpeg() { jpeg_destroy_decompress(&d); }

  static std::string message(j_common_ptr c) {
    char buf[JMSG_LENGTH_MAX];
    (*c->err->format_message)(c, buf);
    return buf;
  }
  void reset_messages() {
    error.clear();
    warning.clear();
    err.mgr.num_warnings = 0;
  }
  // Runs libjpeg calls; false (message in `error`, the decompressor reset) if libjpeg gave up.
  // `f` must hold no objects with destructors: the longjmp skips them.
  template <class F>
  bool guarded(F&& f) {
    if (setjmp(err.jmp)) {
      jpeg_abort_decompress(&d);
      return false;
    }
    f();
    return true;
  }
};

FrameDecoder::FrameDecoder(Channel channel, cv::Size proc_size, bool accept_jpeg_warnings)
    : channel_(channel), proc_(proc_size), accept_warnings_(accept_jpeg_warnings),
      jpeg_(std::make_unique<Jpeg>()) {}

FrameDecoder::~FrameDecoder() = default;

cv::Size FrameDecoder::scaled_size(int width, int height, cv::Size proc) {
  int n = 0;
  tjscalingfactor* sf = tjGetScalingFactors(&n);
  cv::Size best(width, height);
  for (int i = 0; i < n; ++i) {
    int w = TJSCALED(width, sf[i]);
    int h = TJSCALED(height, sf[i]);
    // Never upscale in the decoder; pick the smallest that still covers the processing size.
    if (w > width || h > height) continue;
    if (w >= proc.width && h >= proc.height && w * h < best.area()) best = cv::Size(w, h);
  }
  return best;
}

// Resize (or copy) a channel to the processing size. After DCT scaling the remaining factor is
// below 2 for JPEG (e.g. 720x405 -> 640x360 for 1080p), where bilinear is as good as area
// averaging and several times cheaper; larger factors (YUYV at full size) are area-averaged.
void FrameDecoder::fit(const cv::Mat& channel, cv::Mat& out) {
  if (channel.size() == proc_) {
    channel.copyTo(out);
  } else {
    const bool mild = channel.cols < 2 * proc_.width && channel.rows < 2 * proc_.height;
    cv::resize(channel, out, proc_, 0, 0, mild ? cv::INTER_LINEAR : cv::INTER_AREA);
  }
}

namespace {
// B = Y + 1.772 (Cb - 128) (JFIF), saturated, with Cb replicated to the luma grid (what libjpeg's
// own "fast upsampling" does). One pass in 16-bit fixed point for chroma at half width (4:2:2,
// 4:2:0: the UVC cameras' layouts) or full width (4:4:4): 1.772 d is
// round(mul_hi(8 d, 29032) / 2), 29032 / 2^14 = 1.77197, within 0.5 grey level of the exact
// product for every d. Other layouts: a resize and OpenCV's weighted sum.
void blue_from_planes(const cv::Mat& y, const cv::Mat& cb, cv::Mat& cb_up, cv::Mat& out,
                      int first_row = 0) {
  const int w = y.cols, h = y.rows;
  const bool half_w = cb.cols == (w + 1) / 2, full_w = cb.cols == w;
  const int vsub = cb.rows == h ? 1 : cb.rows == (h + 1) / 2 ? 2 : 0;
  if (!(half_w || full_w) || vsub == 0) {
    const cv::Mat* c = &cb;
    if (cb.size() != y.size()) {
      cv::resize(cb, cb_up, y.size(), 0, 0, cv::INTER_NEAREST);
      c = &cb_up;
    }
    cv::addWeighted(y, 1.0, *c, 1.772, -1.772 * 128.0, out, CV_8U);
    return;
  }
  out.create(y.size(), CV_8UC1);
  first_row = std::clamp(first_row, 0, h);
  out.rowRange(0, first_row).setTo(0);  // not decoded (FrameDecoder::set_first_row)
  auto delta = [](int c) { return ((((c - 128) * 8 * 29032) >> 16) + 1) >> 1; };  // scalar twin
  for (int r = first_row; r < h; ++r) {
    const uint8_t* py = y.ptr<uint8_t>(r);
    const uint8_t* pc = cb.ptr<uint8_t>(r / vsub);
    uint8_t* po = out.ptr<uint8_t>(r);
    int x = 0;
#if CV_SIMD128
    const cv::v_int16x8 k128 = cv::v_setall_s16(128), kmul = cv::v_setall_s16(29032),
                        one = cv::v_setall_s16(1);
    for (; x + 16 <= w; x += 16) {
      cv::v_int16x8 d0, d1;
      if (half_w) {
        const cv::v_int16x8 c = cv::v_reinterpret_as_s16(cv::v_load_expand(pc + x / 2)) - k128;
        const cv::v_int16x8 d = cv::v_shr<1>(cv::v_mul_hi(cv::v_shl<3>(c), kmul) + one);
        cv::v_zip(d, d, d0, d1);
      } else {
        const cv::v_int16x8 c0 = cv::v_reinterpret_as_s16(cv::v_load_expand(pc + x)) - k128;
        const cv::v_int16x8 c1 = cv::v_reinterpret_as_s16(cv::v_load_expand(pc + x + 8)) - k128;
        d0 = cv::v_shr<1>(cv::v_mul_hi(cv::v_shl<3>(c0), kmul) + one);
        d1 = cv::v_shr<1>(cv::v_mul_hi(cv::v_shl<3>(c1), kmul) + one);
      }
      const cv::v_int16x8 y0 = cv::v_reinterpret_as_s16(cv::v_load_expand(py + x)) + d0;
      const cv::v_int16x8 y1 = cv::v_reinterpret_as_s16(cv::v_load_expand(py + x + 8)) + d1;
      cv::v_store(po + x, cv::v_pack_u(y0, y1));
    }
#endif
    for (; x < w; ++x) po[x] = cv::saturate_cast<uint8_t>(py[x] + delta(pc[half_w ? x / 2 : x]));
  }
}
}  // namespace

bool FrameDecoder::decode(const uint8_t* data, size_t size, uint32_t fourcc, int width,
                          int height, cv::Mat& out, std::string& error) {
  if (!data || size == 0) {
    error = "empty payload";
    return false;
  }
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384) {
    error = "bad frame size " + std::to_string(width) + "x" + std::to_string(height);
    return false;
  }
  if (fourcc == kFourccMJPG || fourcc == kFourccJPEG)
    return decode_jpeg(data, size, width, height, out, error);
  if (fourcc == kFourccYUYV) return decode_yuyv(data, size, width, height, out, error);
  error = "unsupported pixel format";
  return false;
}

bool FrameDecoder::decode_planes(const uint8_t* data, size_t size, int width, int height,
                                 std::string& error) {
  Jpeg& J = *jpeg_;
  J.reset_messages();
  skipped_rows_ = 0;
  const cv::Size scaled = scaled_size(width, height, proc_);
  int dct = 0;  // the IDCT's output size per 8x8 block: 8 * num / denom
  bool needed[3] = {true, channel_ != Channel::Luma, false};  // Y, Cb, Cr (never)
  const bool started = J.guarded([&] {
    jpeg_mem_src(&J.d, data, (unsigned long)size);
    jpeg_read_header(&J.d, TRUE);
  });
  if (!started) {
    error = "JPEG header: " + J.error;
    return false;
  }
  jpeg_decompress_struct& d = J.d;
  if (int(d.image_width) != width || int(d.image_height) != height) {
    // The negotiated size is what the rest of the session assumes; a different JPEG is damage.
    error = "JPEG is " + std::to_string(d.image_width) + "x" + std::to_string(d.image_height) +
            ", stream is " + std::to_string(width) + "x" + std::to_string(height);
    jpeg_abort_decompress(&d);
    return false;
  }
  const bool gray = d.num_components == 1 && d.jpeg_color_space == JCS_GRAYSCALE;
  if (!gray && !(d.num_components == 3 && d.jpeg_color_space == JCS_YCbCr)) {
    error = "JPEG colour space not supported (only YCbCr and greyscale: not RGB, CMYK or YCCK)";
    jpeg_abort_decompress(&d);
    return false;
  }
  // Chroma planes must be at most as large as luma, in whole ratios (4:4:4, 4:2:2, 4:2:0, 4:4:0,
  // 4:1:1): what the raw-plane path and the blue channel assume.
  for (int i = 1; i < d.num_components; ++i) {
    const auto& c = d.comp_info[i];
    const auto& y = d.comp_info[0];
    if (c.h_samp_factor != 1 || c.v_samp_factor != 1 || y.h_samp_factor > 4 ||
        y.v_samp_factor > 2) {
      error = "JPEG chroma subsampling not supported";
      jpeg_abort_decompress(&d);
      return false;
    }
  }
  // What tjDecompressToYUVPlanes does (libjpeg-turbo's turbojpeg.c), without the Cr plane:
  // raw planes at the DCT scale, every component with the same scaled IDCT (left alone,
  // libjpeg would pick a larger IDCT for subsampled chroma). Components not needed are still
  // entropy-decoded (the bit stream interleaves them) but never dequantised or transformed.
  // The fast integer IDCT only applies at full size; scaled decodes use libjpeg's reduced IDCTs
  // (and with the fast IDCT, libjpeg-turbo 2.1 mis-scales 4:2:0 chroma: measured 4.6 levels off).
  const bool full = scaled == cv::Size(width, height);
  for (int m = 1; m <= 16 && dct == 0; ++m)  // the n/8 whose output is `scaled` (scaled_size())
    if ((width * m + 7) / 8 == scaled.width && (height * m + 7) / 8 == scaled.height) dct = m;
  if (dct == 0) {
    error = "JPEG decode: no DCT scale gives " + std::to_string(scaled.width) + "x" +
            std::to_string(scaled.height);
    jpeg_abort_decompress(&d);
    return false;
  }
  d.scale_num = unsigned(dct);
  d.scale_denom = 8;
  d.raw_data_out = TRUE;
  d.do_fancy_upsampling = FALSE;
  d.dct_method = full ? JDCT_IFAST : JDCT_ISLOW;
  for (int i = 0; i < d.num_components; ++i) d.comp_info[i].component_needed = needed[i];
  if (!J.guarded([&] {
        jpeg_start_decompress(&d);
        for (int i = 0; i < d.num_components; ++i) {
          jpeg_component_info& c = d.comp_info[i];
          c.DCT_scaled_size = dct;
          c.MCU_sample_width = c.MCU_width * dct;
          d.idct->inverse_DCT[i] = d.idct->inverse_DCT[0];
        }
      })) {
    error = "JPEG decode: " + J.error;
    return false;
  }
  if (d.min_DCT_scaled_size != dct || int(d.output_width) != scaled.width ||
      int(d.output_height) != scaled.height) {
    error = "JPEG decode: libjpeg chose an unexpected scale";
    jpeg_abort_decompress(&d);
    return false;
  }
  // Plane buffers padded to whole blocks and whole calls (the last iMCU row is written whole);
  // y_ and cb_ are views of the image part.
  const int rows_per_call = d.max_v_samp_factor * dct;
  const int calls = (int(d.output_height) + rows_per_call - 1) / rows_per_call;
  cv::Mat* bufs[2] = {&y_buf_, &cb_buf_};
  cv::Mat* views[2] = {&y_, &cb_};
  for (int i = 0; i < std::min(2, d.num_components); ++i) {
    const jpeg_component_info& c = d.comp_info[i];
    if (!needed[i]) continue;
    const int rows = calls * c.v_samp_factor * dct, cols = int(c.width_in_blocks) * dct;
    if (bufs[i]->rows < rows || bufs[i]->cols < cols) bufs[i]->create(rows, cols, CV_8UC1);
    // (c.downsampled_* were computed for libjpeg's own IDCT choice, before the override)
    const int w = (int(d.output_width) * c.h_samp_factor + d.max_h_samp_factor - 1) / d.max_h_samp_factor;
    const int h = (int(d.output_height) * c.v_samp_factor + d.max_v_samp_factor - 1) / d.max_v_samp_factor;
    *views[i] = (*bufs[i])(cv::Rect(0, 0, w, h));
  }
  // Whole iMCU rows above first_row_ (with a margin for the resize to the processing size) are
  // entropy-decoded but not transformed (component_needed is read per block, so it can change
  // between calls); their plane rows are cleared. The caller needs none of them (set_first_row).
  const int first_scaled = first_row_ <= 0 ? 0
      : std::max(0, int(int64_t(first_row_) * d.output_height / proc_.height) - 2);
  const int skip_calls = std::min(calls, first_scaled / rows_per_call);
  skipped_rows_ = skip_calls * rows_per_call;
  for (int i = 0; i < std::min(2, d.num_components); ++i)
    if (needed[i] && skip_calls > 0)
      bufs[i]->rowRange(0, skip_calls * d.comp_info[i].v_samp_factor * dct).setTo(0);
  const bool ok = J.guarded([&] {
    JSAMPROW rows[2][32];  // at most v_samp (2) x 16 rows per call
    JSAMPARRAY planes[3] = {rows[0], rows[1], nullptr};  // Cr: never written (not needed)
    for (int call = 0; call < calls; ++call) {
      if (call == 0 || call == skip_calls)
        for (int i = 0; i < d.num_components; ++i)
          d.comp_info[i].component_needed = needed[i] && call >= skip_calls;
      for (int i = 0; i < std::min(2, d.num_components); ++i) {
        if (!needed[i]) {
          planes[i] = nullptr;
          continue;
        }
        const int n = d.comp_info[i].v_samp_factor * dct;
        for (int r = 0; r < n; ++r) rows[i][r] = bufs[i]->ptr<uint8_t>(call * n + r);
      }
      jpeg_read_raw_data(&d, planes, JDIMENSION(rows_per_call));
    }
    jpeg_finish_decompress(&d);
  });
  if (!ok) {
    error = "JPEG decode: " + J.error;
    return false;
  }
  if (!J.warning.empty() && !accept_warnings_) {
    error = "JPEG damaged: " + J.warning;
    return false;
  }
  gray_ = d.num_components == 1;
  return true;
}

bool FrameDecoder::decode_jpeg(const uint8_t* data, size_t size, int width, int height,
                               cv::Mat& out, std::string& error) {
  if (!decode_planes(data, size, width, height, error)) return false;
  const bool gray = gray_;
  const cv::Mat* src = &y_;
  if (!gray && channel_ == Channel::Blue) {
    if (y_.size() == proc_) {  // the common case: straight into the result
      blue_from_planes(y_, cb_, up_, out, skipped_rows_);
      return true;
    }
    blue_from_planes(y_, cb_, up_, chan_, skipped_rows_);
    src = &chan_;
  } else if (!gray && channel_ == Channel::Cb) {
    src = &cb_;  // fit() brings the subsampled plane up (or down) to the processing size
  }
  if (src == &cb_ && cb_.size() != proc_) {
    cv::resize(cb_, out, proc_, 0, 0, cb_.cols < proc_.width ? cv::INTER_LINEAR : cv::INTER_AREA);
  } else {
    fit(*src, out);
  }
  return true;
}

bool FrameDecoder::decode_yuyv(const uint8_t* data, size_t size, int width, int height,
                               cv::Mat& out, std::string& error) {
  if (width % 2 != 0) {
    error = "YUYV width must be even";
    return false;
  }
  const size_t need = size_t(width) * size_t(height) * 2;
  if (size < need) {
    error = "YUYV payload has " + std::to_string(size) + " bytes, " + std::to_string(need) +
            " needed";
    return false;
  }
  // Packed Y0 U Y1 V: as 4-channel pixels of half width, U is channel 1.
  cv::Mat packed(height, width / 2, CV_8UC4, const_cast<uint8_t*>(data));
  chan_.create(height, width, CV_8UC1);
  for (int r = 0; r < height; ++r) {
    const uint8_t* p = packed.ptr<uint8_t>(r);
    uint8_t* o = chan_.ptr<uint8_t>(r);
    for (int c = 0; c < width / 2; ++c, p += 4) {
      int y0 = p[0], u = p[1], y1 = p[2];
      switch (channel_) {
        case Channel::Luma: o[2 * c] = uint8_t(y0); o[2 * c + 1] = uint8_t(y1); break;
        case Channel::Cb: o[2 * c] = o[2 * c + 1] = uint8_t(u); break;
        case Channel::Blue: {
          int d = cvRound(1.772 * (u - 128));
          o[2 * c] = cv::saturate_cast<uint8_t>(y0 + d);
          o[2 * c + 1] = cv::saturate_cast<uint8_t>(y1 + d);
          break;
        }
      }
    }
  }
  fit(chan_, out);
  return true;
}

}  // namespace poolcap::segment
