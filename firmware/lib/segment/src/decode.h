// Frame -> one 8-bit channel at the processing size, without a full-size colour conversion.
//
// MJPEG: libjpeg-turbo decodes straight to raw Y/Cb planes with DCT scaling (the smallest n/8
// scale that still covers the processing size), so a 1280x720 frame is only ever
// reconstructed at 640x360, and only the planes the channel needs go through the inverse DCT
// (blue and Cb: Y and Cb; luma: Y; Cr never). Blue is then B = Y + 1.772 (Cb - 128) (JFIF), Cb
// is the chroma plane, luma the Y plane. YUYV: the channel is taken from the packed samples and
// area-resized.
#pragma once

#include <opencv2/core.hpp>

#include <poolcap/segment.h>

#include <cstdint>
#include <memory>
#include <string>

namespace poolcap::segment {

class FrameDecoder {
 public:
  FrameDecoder(Channel channel, cv::Size proc_size, bool accept_jpeg_warnings);
  ~FrameDecoder();
  FrameDecoder(const FrameDecoder&) = delete;
  FrameDecoder& operator=(const FrameDecoder&) = delete;

  // Fills `out` (CV_8UC1, proc size). False with `error` set when the payload is unusable.
  bool decode(const uint8_t* data, size_t size, uint32_t fourcc, int width, int height,
              cv::Mat& out, std::string& error);

  // Rows of the processing-size channel above `row` are not needed (above the water surface):
  // MJPEG skips the inverse DCT of the block rows wholly above it (with a margin for the
  // resize) and leaves them 0. 0: every row. Takes effect from the next decode().
  void set_first_row(int row) { first_row_ = row; }

  // MJPEG only: the scaled decode to the planes the channel needs (Y, and Cb unless luma), no
  // channel made; what decode() starts with. The benchmark's floor for the needed planes.
  bool decode_planes(const uint8_t* data, size_t size, int width, int height, std::string& error);

  // The DCT scale libjpeg-turbo would use for a width x height JPEG (num/denom), for reports.
  static cv::Size scaled_size(int width, int height, cv::Size proc);

 private:
  bool decode_jpeg(const uint8_t* data, size_t size, int width, int height, cv::Mat& out,
                   std::string& error);
  bool decode_yuyv(const uint8_t* data, size_t size, int width, int height, cv::Mat& out,
                   std::string& error);
  void fit(const cv::Mat& channel, cv::Mat& out);
  struct Jpeg;  // libjpeg's decompressor and error manager (decode.cpp), one per decoder

  Channel channel_;
  cv::Size proc_;
  bool accept_warnings_;
  bool gray_ = false;  // the last JPEG had one component
  int first_row_ = 0;     // set_first_row()
  int skipped_rows_ = 0;  // rows of the scaled planes the last decode left 0
  std::unique_ptr<Jpeg> jpeg_;  // one per decoder (i.e. per worker thread)
  cv::Mat y_buf_, cb_buf_, y_, cb_, up_, chan_;  // reused planes (y_, cb_: views of the buffers)
};

}  // namespace poolcap::segment
