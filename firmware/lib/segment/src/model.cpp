// The background models. Each adapter maps Config onto the OpenCV constructor and hides
// the models' quirks (shadow value 127, CNT's frame-count learning, GSOC's colour input).
#include "model.h"

#include "cnt_simd.h"
#include "mog2_simd.h"

#include <opencv2/bgsegm.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>

#include <algorithm>
#include <cmath>

namespace poolcap::segment {
namespace {

// MOG2 and KNN share OpenCV's learning-rate semantics.
class OpenCvModel : public BackgroundModel {
 public:
  OpenCvModel(cv::Ptr<cv::BackgroundSubtractor> m, const char* name) : m_(std::move(m)), name_(name) {}
  void apply(const cv::Mat& image, cv::Mat& fg, double lr) override {
    m_->apply(image, fg, lr);
    // Detect-shadows is off, but a threshold keeps this correct if someone turns it on.
    cv::threshold(fg, fg, 200, 255, cv::THRESH_BINARY);
  }
  const char* name() const override { return name_; }

 private:
  cv::Ptr<cv::BackgroundSubtractor> m_;
  const char* name_;
};

// MOG2, our vectorised implementation of the same model (mog2_simd.h): writes 0/255 itself.
class SimdMog2Model : public BackgroundModel {
 public:
  explicit SimdMog2Model(const Config& cfg) : m_(params(cfg)) {}
  void apply(const cv::Mat& image, cv::Mat& fg, double lr) override { m_.apply(image, fg, lr); }
  const char* name() const override { return "mog2"; }

 private:
  static Mog2Params params(const Config& cfg) {
    Mog2Params p;  // the rest: OpenCV's defaults
    p.history = cfg.history;
    p.var_threshold = float(cfg.var_threshold);
    p.mixtures = cfg.mixtures;
    return p;
  }
  Mog2Simd m_;
};

// CNT counts how many consecutive frames a pixel stayed stable and has no learning rate: the
// recording/idle switch does not apply to it; how fast it absorbs a still swimmer is bounded by
// maxPixelStability (= Config::history frames). Our vectorised CNT (cnt_simd.h): the masks of
// opencv-contrib's BackgroundSubtractorCNT(15, true, history), at a fraction of its CPU.
class CntModel : public BackgroundModel {
 public:
  explicit CntModel(const Config& cfg) : m_(/*minPixelStability=*/15, /*maxPixelStability=*/std::max(cfg.history, 16)) {}
  void apply(const cv::Mat& image, cv::Mat& fg, double) override { m_.apply(image, fg); }
  const char* name() const override { return "cnt"; }

 private:
  CntSimd m_;
};

// GSOC wants a colour image; the single channel is replicated (cheap at processing size).
class GsocModel : public BackgroundModel {
 public:
  GsocModel() : m_(cv::bgsegm::createBackgroundSubtractorGSOC()) {}
  void apply(const cv::Mat& image, cv::Mat& fg, double lr) override {
    cv::cvtColor(image, bgr_, cv::COLOR_GRAY2BGR);
    m_->apply(bgr_, fg, lr);
    cv::threshold(fg, fg, 200, 255, cv::THRESH_BINARY);
  }
  const char* name() const override { return "gsoc"; }

 private:
  cv::Ptr<cv::bgsegm::BackgroundSubtractorGSOC> m_;
  cv::Mat bgr_;
};

}  // namespace

std::unique_ptr<BackgroundModel> make_model(const Config& cfg) {
  switch (cfg.model) {
    case Model::MOG2:
      return std::make_unique<SimdMog2Model>(cfg);
    case Model::MOG2_OPENCV: {  // the reference implementation, same parameters
      auto m = cv::createBackgroundSubtractorMOG2(cfg.history, cfg.var_threshold, false);
      m->setNMixtures(cfg.mixtures);
      return std::make_unique<OpenCvModel>(m, "mog2-opencv");
    }
    case Model::KNN:
      // KNN's dist2Threshold is a squared grey-level distance (default 400 = 20^2); MOG2's
      // var_threshold 16 = 4 sigma^2. 25x keeps the two comparable on the same config.
      return std::make_unique<OpenCvModel>(
          cv::createBackgroundSubtractorKNN(cfg.history, 25.0 * cfg.var_threshold, false), "knn");
    case Model::CNT:
      return std::make_unique<CntModel>(cfg);
    case Model::GSOC:
      return std::make_unique<GsocModel>();
  }
  throw std::invalid_argument("unknown model");
}

}  // namespace poolcap::segment
