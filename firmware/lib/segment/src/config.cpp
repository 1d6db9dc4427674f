// Names of models and channels, and the range checks of Config (the daemon's config check
// reports these messages as they are, so each names the field and the allowed range).
#include <poolcap/segment.h>

#include <sstream>

namespace poolcap::segment {

const char* to_string(Model m) {
  switch (m) {
    case Model::MOG2: return "mog2";
    case Model::KNN: return "knn";
    case Model::CNT: return "cnt";
    case Model::GSOC: return "gsoc";
    case Model::MOG2_OPENCV: return "mog2-opencv";
  }
  return "?";
}

const char* to_string(Channel c) {
  switch (c) {
    case Channel::Blue: return "blue";
    case Channel::Cb: return "cb";
    case Channel::Luma: return "luma";
  }
  return "?";
}

Model parse_model(const std::string& name) {
  for (Model m : {Model::MOG2, Model::KNN, Model::CNT, Model::GSOC, Model::MOG2_OPENCV})
    if (name == to_string(m)) return m;
  throw std::invalid_argument("unknown segmentation model '" + name +
                              "': choose one of mog2, knn, cnt, gsoc, mog2-opencv");
}

Channel parse_channel(const std::string& name) {
  for (Channel c : {Channel::Blue, Channel::Cb, Channel::Luma})
    if (name == to_string(c)) return c;
  throw std::invalid_argument("unknown segmentation channel '" + name +
                              "': choose one of blue, cb, luma");
}

namespace {
template <typename T>
void check(bool ok, const char* field, T value, const char* range) {
  if (ok) return;
  std::ostringstream os;
  os << "segment." << field << " = " << value << ": must be " << range;
  throw std::invalid_argument(os.str());
}
}  // namespace

void Config::validate() const {
  check(proc_width >= 16 && proc_width <= 4096 && proc_width % 2 == 0, "proc_width", proc_width,
        "an even number in 16..4096");
  check(proc_height == 0 || (proc_height >= 16 && proc_height <= 4096 && proc_height % 2 == 0),
        "proc_height", proc_height, "0 (keep aspect) or an even number in 16..4096");
  check(history >= 1 && history <= 100000, "history", history, "in 1..100000");
  check(var_threshold > 0 && var_threshold < 10000, "var_threshold", var_threshold, "in (0, 10000)");
  check(mixtures >= 1 && mixtures <= 8, "mixtures", mixtures, "in 1..8");
  check(learning_rate_idle == -1.0 || (learning_rate_idle >= 0 && learning_rate_idle <= 1),
        "learning_rate_idle", learning_rate_idle, "-1 (automatic) or in 0..1");
  check(learning_rate_recording == -1.0 ||
            (learning_rate_recording >= 0 && learning_rate_recording <= 1),
        "learning_rate_recording", learning_rate_recording, "-1 (automatic) or in 0..1");
  check(warmup_frames >= 0, "warmup_frames", warmup_frames, ">= 0");
  check(open_radius >= 0 && open_radius <= 15, "open_radius", open_radius, "in 0..15");
  check(close_radius >= 0 && close_radius <= 15, "close_radius", close_radius, "in 0..15");
  check(min_area_fraction >= 0 && min_area_fraction < 0.5, "min_area_fraction", min_area_fraction,
        "in 0..0.5");
  check(bubble_max_area_fraction >= 0 && bubble_max_area_fraction <= 1,
        "bubble_max_area_fraction", bubble_max_area_fraction, "in 0..1");
  check(bubble_contrast >= 0 && bubble_contrast <= 255, "bubble_contrast", bubble_contrast,
        "in 0..255");
  check(bubble_pixel_contrast >= 0 && bubble_pixel_contrast <= 255, "bubble_pixel_contrast",
        bubble_pixel_contrast, "in 0..255");
  check(workers >= 0 && workers <= 64, "workers", workers, "in 0..64 (0: one per core)");
  check(model_threads >= 0 && model_threads <= 16, "model_threads", model_threads,
        "in 0..16 (0: two on a multi-core machine)");
  check(queue_capacity >= 2 && queue_capacity <= 4096, "queue_capacity", queue_capacity,
        "in 2..4096");
  check(opencv_threads >= -1 && opencv_threads <= 64, "opencv_threads", opencv_threads,
        "-1 (leave alone) or in 0..64");
  for (size_t i = 1; i < surface.size(); ++i)
    check(surface[i].x > surface[i - 1].x, "surface", "(polyline)",
          "points with strictly increasing x");
  check(surface.size() != 1, "surface", "(one point)", "empty or at least two points");
}

}  // namespace poolcap::segment
