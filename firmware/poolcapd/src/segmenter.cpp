#include "segmenter.h"

namespace poolcap::daemon {

segment::Config segment_config(const Config& c) {
  segment::Config s;
  try {
    s.model = segment::parse_model(c.model);
    s.channel = segment::parse_channel(c.channel);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(std::string("processing: ") + e.what());
  }
  s.proc_width = c.proc_width;
  s.proc_height = c.proc_height;
  for (auto& [x, y] : c.surface) s.surface.emplace_back(x, y);
  s.auto_surface = c.auto_surface;
  s.history = c.history;
  s.var_threshold = c.var_threshold;
  s.mixtures = c.mixtures;
  s.learning_rate_idle = c.learning_rate_idle;
  s.learning_rate_recording = c.learning_rate_recording;
  s.warmup_frames = c.warmup_frames;
  s.open_radius = c.open_radius;
  s.close_radius = c.close_radius;
  s.min_area_fraction = c.min_area_fraction;
  s.keep_largest_only = c.keep_largest_only;
  s.remove_bubbles = c.remove_bubbles;
  s.bubble_max_area_fraction = c.bubble_max_area_fraction;
  s.bubble_contrast = c.bubble_contrast;
  s.workers = c.workers;
  s.model_threads = c.model_threads;
  s.queue_capacity = size_t(c.queue_capacity);
  s.zstd = c.mask_zstd;
  s.encode = true;
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    std::string m = e.what();
    // lib/segment names its fields "segment.x"; the user knows them as processing.x.
    if (m.rfind("segment.proc_", 0) == 0) m = "processing.size (" + m + ")";
    else if (m.rfind("segment.", 0) == 0) m = "processing." + m.substr(8);
    throw ConfigError(m);
  }
  return s;
}

}  // namespace poolcap::daemon
