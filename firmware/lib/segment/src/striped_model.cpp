#include "striped_model.h"

#include "cpu_time.h"

namespace poolcap::segment {
namespace {

// `out` is a view into the caller's full mask, of the image's size: the models write into it in
// place (their create() is a no-op on a matching view); copied only if a model reallocated.
void apply_into(BackgroundModel& model, const cv::Mat& image, const cv::Mat& out, double lr) {
  cv::Mat fg = out;
  model.apply(image, fg, lr);
  if (fg.data != out.data) fg.copyTo(out);
}
}  // namespace

// One helper thread per extra stripe, handed one frame at a time.
struct StripedModel::Helper {
  BackgroundModel* model = nullptr;
  std::mutex m;
  std::condition_variable cv;
  bool has_job = false, done = false, stop = false;
  cv::Mat in, out;
  double lr = -1;
  uint64_t cpu = 0;
  std::thread t;

  explicit Helper(BackgroundModel* mdl) : model(mdl), t([this] { loop(); }) {}
  ~Helper() {
    {
      std::lock_guard<std::mutex> lk(m);
      stop = true;
    }
    cv.notify_all();
    t.join();
  }
  void start(const cv::Mat& image, cv::Mat fg, double rate) {
    std::lock_guard<std::mutex> lk(m);
    in = image;
    out = fg;
    lr = rate;
    has_job = true;
    done = false;
    cv.notify_all();
  }
  uint64_t wait() {
    std::unique_lock<std::mutex> lk(m);
    cv.wait(lk, [&] { return done; });
    return cpu;
  }
  void loop() {
    std::unique_lock<std::mutex> lk(m);
    for (;;) {
      cv.wait(lk, [&] { return stop || has_job; });
      if (stop) return;
      has_job = false;
      lk.unlock();
      const uint64_t t0 = thread_cpu_ns();
      apply_into(*model, in, out, lr);
      const uint64_t used = thread_cpu_ns() - t0;
      lk.lock();
      cpu = used;
      done = true;
      cv.notify_all();
    }
  }
};

StripedModel::StripedModel(const Config& cfg, int stripes) {
  if (cfg.model == Model::GSOC) stripes = 1;
  stripes = std::max(1, stripes);
  for (int i = 0; i < stripes; ++i) models_.push_back(make_model(cfg));
  for (int i = 1; i < stripes; ++i) helpers_.push_back(std::make_unique<Helper>(models_[size_t(i)].get()));
}

StripedModel::~StripedModel() = default;

uint64_t StripedModel::apply(const cv::Mat& image, cv::Mat& fg, double lr) {
  const int n = stripes();
  fg.create(image.size(), CV_8UC1);
  auto rows = [&](int i) { return cv::Range(image.rows * i / n, image.rows * (i + 1) / n); };
  for (int i = 1; i < n; ++i)
    helpers_[size_t(i - 1)]->start(image.rowRange(rows(i)), fg.rowRange(rows(i)), lr);
  const uint64_t t0 = thread_cpu_ns();
  apply_into(*models_[0], image.rowRange(rows(0)), fg.rowRange(rows(0)), lr);
  uint64_t cpu = thread_cpu_ns() - t0;
  for (auto& h : helpers_) cpu += h->wait();
  return cpu;
}

}  // namespace poolcap::segment
