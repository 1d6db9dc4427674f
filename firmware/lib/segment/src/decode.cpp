#include "decode.h"

#include <turbojpeg.h>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/imgproc.hpp>

#include <array>

namespace poolcap::segment {

FrameDecoder::FrameDecoder(Channel channel, cv::Size proc_size, bool accept_jpeg_warnings)
    : channel_(channel), proc_(proc_size), accept_warnings_(accept_jpeg_warnings) {
  tj_ = tjInitDecompress();
  if (!tj_) throw std::runtime_error(std::string("tjInitDecompress: ") + tjGetErrorStr2(nullptr));
}

FrameDecoder::~FrameDecoder() {
  if (tj_) tjDestroy(tj_);
}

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
void blue_from_planes(const cv::Mat& y, const cv::Mat& cb, cv::Mat& cb_up, cv::Mat& out) {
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
  auto delta = [](int c) { return ((((c - 128) * 8 * 29032) >> 16) + 1) >> 1; };  // scalar twin
  for (int r = 0; r < h; ++r) {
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

bool FrameDecoder::decode_jpeg(const uint8_t* data, size_t size, int width, int height,
                               cv::Mat& out, std::string& error) {
  int w = 0, h = 0, subsamp = 0, colorspace = 0;
  auto* buf = const_cast<unsigned char*>(data);  // turbojpeg 2.1 takes non-const; it never writes
  if (tjDecompressHeader3(tj_, buf, (unsigned long)size, &w, &h, &subsamp, &colorspace) != 0) {
    error = std::string("JPEG header: ") + tjGetErrorStr2(tj_);
    return false;
  }
  if (w != width || h != height) {
    // The negotiated size is what the rest of the session assumes; a different JPEG is damage.
    error = "JPEG is " + std::to_string(w) + "x" + std::to_string(h) + ", stream is " +
            std::to_string(width) + "x" + std::to_string(height);
    return false;
  }
  if (colorspace == TJCS_CMYK || colorspace == TJCS_YCCK || subsamp < 0) {
    error = "JPEG colour space not supported (CMYK/YCCK or unknown subsampling)";
    return false;
  }
  cv::Size scaled = scaled_size(w, h, proc_);
  const bool gray = subsamp == TJSAMP_GRAY;
  const int nplanes = gray ? 1 : 3;
  cv::Mat* planes_m[3] = {&y_, &cb_, &cr_};
  unsigned char* planes[3] = {nullptr, nullptr, nullptr};
  int strides[3] = {0, 0, 0};
  for (int i = 0; i < nplanes; ++i) {
    int pw = tjPlaneWidth(i, scaled.width, subsamp);
    int ph = tjPlaneHeight(i, scaled.height, subsamp);
    planes_m[i]->create(ph, pw, CV_8UC1);
    planes[i] = planes_m[i]->data;
    strides[i] = int(planes_m[i]->step[0]);
  }
  // The fast integer IDCT only applies at full size; scaled decodes use libjpeg's reduced IDCTs
  // (and with FASTDCT set, libjpeg-turbo 2.1 mis-scales 4:2:0 chroma: measured 4.6 levels off).
  const int flags = scaled == cv::Size(w, h) ? TJFLAG_FASTDCT : 0;
  int rc = tjDecompressToYUVPlanes(tj_, buf, (unsigned long)size, planes, scaled.width, strides,
                                   scaled.height, flags);
  if (rc != 0) {
    bool warning = tjGetErrorCode(tj_) == TJERR_WARNING;
    if (!(warning && accept_warnings_)) {
      error = std::string(warning ? "JPEG damaged: " : "JPEG decode: ") + tjGetErrorStr2(tj_);
      return false;
    }
  }
  const cv::Mat* src = &y_;
  if (!gray && channel_ == Channel::Blue) {
    if (y_.size() == proc_) {  // the common case: straight into the result
      blue_from_planes(y_, cb_, up_, out);
      return true;
    }
    blue_from_planes(y_, cb_, up_, chan_);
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
