#include "poolcap/libcamera_mapping.h"

#include <algorithm>
#include <cmath>

namespace poolcap {

bool plan_libcamera(const CaptureSettings& s, uint32_t lw, uint32_t lh, LibcameraPlan* p, std::string* error) {
  auto bad = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (s.fourcc == "MJPG") p->main_pixel_format = "MJPEG";
  else if (s.fourcc == "YUYV") p->main_pixel_format = "YUYV";
  else return bad("camera.format: '" + s.fourcc + "' is not one of MJPG, YUYV");
  if (s.width == 0 || s.height == 0) return bad("camera.width/height: must be positive");
  if (!(s.fps > 0 && s.fps <= 1000)) return bad("camera.fps: must be in (0, 1000]");
  p->main_width = s.width;
  p->main_height = s.height;
  // The ISP's scaler needs even sizes (YUV420 chroma) and cannot upscale the low-res stream.
  if (lw == 0 || lh == 0 || lw > s.width || lh > s.height)
    return bad("processing.size: must be positive and no larger than the camera size");
  p->lores_width = lw & ~1u;
  p->lores_height = lh & ~1u;
  p->frame_duration_us = int64_t(std::llround(1e6 / s.fps));
  if (s.exposure_us >= 0) {
    if (s.exposure_us == 0) return bad("camera.exposure_us: must be positive or 'auto'");
    if (s.exposure_us > p->frame_duration_us)
      return bad("camera.exposure_us: " + std::to_string(s.exposure_us) + " µs is longer than one frame at " +
                 std::to_string(s.fps) + " fps (" + std::to_string(p->frame_duration_us) + " µs)");
    p->ae_enable = false;
    p->exposure_time_us = s.exposure_us;
  }
  if (s.gain >= 0) {
    // UVC gain is an integer in camera units; libcamera's AnalogueGain is a factor. We take the
    // config value as gain x100 (100 = unity) on CSI cameras, documented in the config.
    p->manual_gain = true;
    p->analogue_gain = std::max(1.0f, float(s.gain) / 100.0f);
  }
  if (s.white_balance_k >= 0) {
    if (s.white_balance_k < 1000 || s.white_balance_k > 20000)
      return bad("camera.white_balance_k: " + std::to_string(s.white_balance_k) + " K is outside 1000..20000");
    p->awb_enable = false;
    p->colour_temperature_k = s.white_balance_k;
  }
  p->buffer_count = queue_buffers(s);
  return true;
}

int RequestBook::acquire() {
  for (unsigned i = 0; i < state_.size(); ++i)
    if (state_[i] == State::Free) return int(i);
  return -1;
}

void RequestBook::queued(unsigned i) {
  if (i >= state_.size()) return;
  state_[i] = State::Queued;
  queue_order_.push_back(i);
}

uint32_t RequestBook::completed(unsigned i, uint32_t sensor_sequence) {
  if (i >= state_.size()) return 0;
  auto it = std::find(queue_order_.begin(), queue_order_.end(), i);
  if (it != queue_order_.end()) {
    if (it != queue_order_.begin()) ++out_of_order_;
    queue_order_.erase(it);
  }
  state_[i] = State::Completed;
  return seq_.observe(sensor_sequence);
}

void RequestBook::released(unsigned i) {
  if (i < state_.size()) state_[i] = State::Free;
}

unsigned RequestBook::in_flight() const {
  return unsigned(std::count(state_.begin(), state_.end(), State::Queued));
}

}  // namespace poolcap
