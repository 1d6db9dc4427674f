// Pipeline: submit() -> workers decode -> reorder buffer -> background model (in order) ->
// clean-up and encoding -> output reorder buffer -> results in submission order.
//
// Only the background model is sequential. It has no thread of its own: the worker that puts
// the next-in-order frame into the reorder buffer runs the model on it (and on any frames that
// were waiting behind it), one worker at a time (`model_busy`), then cleans up and encodes its
// last frame itself. A frame thus usually crosses no thread boundary inside the pipeline (each
// hand-off is a wake-up and a cold cache); cleaning up earlier frames of a burst goes to the
// other workers, which take clean-up jobs before decode jobs so frames leave early.
#include <poolcap/segment.h>

#include <pthread.h>

#include "cleanup.h"
#include "cpu_time.h"
#include "decode.h"
#include "model.h"
#include "reorder.h"
#include "striped_model.h"
#include "surface.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <condition_variable>
#include <ctime>
#include <deque>
#include <mutex>
#include <thread>

namespace poolcap::segment {
namespace {


struct Job {
  Payload payload;
  uint64_t sequence = 0;
  int64_t timestamp_ns = 0;
  uint32_t fourcc = 0;
  int width = 0, height = 0;
  uint64_t index = 0;
  bool recording = false;  // state at submit(): a switch applies from the next frame on
};

struct Decoded {
  uint64_t sequence = 0;
  int64_t timestamp_ns = 0;
  int width = 0, height = 0;
  uint64_t index = 0;
  bool recording = false;
  cv::Mat image;  // processing size, empty on error
  std::string error;
  int first_row = 0;  // rows above it were not decoded (above the water surface)
  Payload payload;    // kept when first_row > 0, for the rare re-decode in model_step
  uint32_t fourcc = 0;
};

// What the worker that ran the model hands on for clean-up and encoding.
struct PostJob {
  Result result;      // sequence, timestamp, index, flags filled in
  cv::Mat image;      // the channel the model saw
  cv::Mat fg;         // raw model output, processing size
  cv::Mat water;      // shared, read-only
  cv::Mat background; // snapshot for the pixel bubble rule (empty when off)
  int top = 0;        // rows above it the model did not see: 0 in fg
};

// Frames averaged before automatic surface detection runs.
constexpr int kSurfaceFrames = 15;

}  // namespace

struct Pipeline::Impl {
  Config cfg;
  cv::Size proc;  // fixed at the first submit()

  mutable std::mutex m;
  std::condition_variable jobs_cv, results_cv;
  std::deque<Job> jobs;
  std::deque<PostJob> post_jobs;
  ReorderBuffer<Decoded> reorder;
  ReorderBuffer<Result> out_reorder;
  std::deque<Result> results;
  std::function<void(Result&&)> callback;
  std::mutex deliver_m;  // serialises delivery so that callbacks run in order, one at a time
  bool stop = false;
  bool recording = false;  // copied into each job
  uint64_t next_index = 0;
  uint64_t taken = 0;  // results polled or handed to the callback
  StageStats st;
  std::vector<cv::Point2f> surface_proc;
  std::atomic<bool> reset{false};
  // First row of the channel anything downstream reads (the model's top minus the clean-up's
  // margin): the decoders skip the inverse DCT above it. 0 until the water line is known.
  std::atomic<int> decode_from{0};

  std::vector<std::thread> workers;
  bool model_busy = false;  // a worker is running the model (guarded by m)

  // model state: touched only by the worker holding model_busy
  std::unique_ptr<StripedModel> model;
  int model_stripes = 1;
  uint64_t frames_seen = 0;
  cv::Size water_for;  // frame size the water mask was made for
  cv::Mat water;
  int model_top = 0;   // first row the model sees: rows above the surface are never foreground
  cv::Mat surface_sum;
  int surface_n = 0;
  bool surface_done = false;
  cv::Mat background;  // CV_32F, for the pixel bubble rule

  void worker_loop();
  void run_model(Cleaner& cleaner);
  void post_process(PostJob& post, Cleaner& cleaner);
  PostJob model_step(Decoded&& d);
  void update_water(const Decoded& d);
  void set_water(const std::vector<cv::Point2f>& line);
  void deliver(uint64_t index, Result&& r);
};

Pipeline::Pipeline(Config cfg) : impl_(std::make_unique<Impl>()) {
  cfg.validate();
  auto& I = *impl_;
  I.cfg = std::move(cfg);
  if (I.cfg.opencv_threads >= 0) cv::setNumThreads(I.cfg.opencv_threads);
  int n = I.cfg.workers > 0 ? I.cfg.workers : int(std::thread::hardware_concurrency());
  n = std::max(1, n);
  const int cores = std::max(1, int(std::thread::hardware_concurrency()));
  // MOG2 and CNT need a fraction of a core per frame (README "Cost"): one thread, no hand-offs.
  // KNN and GSOC cost several times more: split over two cores when there are.
  const bool cheap = I.cfg.model == Model::MOG2 || I.cfg.model == Model::CNT;
  I.model_stripes = I.cfg.model_threads > 0 ? I.cfg.model_threads : cheap ? 1 : std::min(2, cores);
  I.model = std::make_unique<StripedModel>(I.cfg, I.model_stripes);
  for (int i = 0; i < n; ++i)
    I.workers.emplace_back([this] {
      pthread_setname_np(pthread_self(), "seg-worker");  // for top -H and perf
      impl_->worker_loop();
    });
}

Pipeline::~Pipeline() {
  {
    std::lock_guard<std::mutex> lk(impl_->m);
    impl_->stop = true;
  }
  impl_->jobs_cv.notify_all();
  impl_->results_cv.notify_all();
  for (auto& t : impl_->workers) t.join();
}

bool Pipeline::submit(Payload payload, uint64_t sequence, int64_t timestamp_ns, uint32_t fourcc,
                      int width, int height) {
  auto& I = *impl_;
  std::lock_guard<std::mutex> lk(I.m);
  const bool known = fourcc == kFourccMJPG || fourcc == kFourccJPEG || fourcc == kFourccYUYV;
  if (!known || !payload || width <= 0 || height <= 0 ||
      I.next_index - I.taken >= I.cfg.queue_capacity) {
    ++I.st.rejected;
    return false;
  }
  if (I.proc.area() == 0) {
    int h = I.cfg.proc_height;
    if (h == 0) h = std::max(16, 2 * int(0.5 * I.cfg.proc_width * height / double(width) + 0.5));
    I.proc = cv::Size(I.cfg.proc_width, h);
  }
  I.jobs.push_back(Job{std::move(payload), sequence, timestamp_ns, fourcc, width, height,
                       I.next_index++, I.recording});
  ++I.st.submitted;
  I.jobs_cv.notify_one();
  return true;
}

// Hands finished results out in order. Whoever completes the next-in-order frame delivers it and
// any that were waiting behind it.
void Pipeline::Impl::deliver(uint64_t index, Result&& r) {
  std::lock_guard<std::mutex> dl(deliver_m);
  std::vector<Result> ready;
  std::function<void(Result&&)> cb;
  {
    std::lock_guard<std::mutex> lk(m);
    out_reorder.put(index, std::move(r));
    while (auto x = out_reorder.pop_next()) ready.push_back(std::move(*x));
    cb = callback;
    st.completed += ready.size();
    for (const auto& x : ready)
      if (x.flags & kFlagDecodeError) ++st.decode_errors;
    if (!cb)
      for (auto& x : ready) results.push_back(std::move(x));
  }
  if (cb) {
    for (auto& x : ready) cb(std::move(x));
    std::lock_guard<std::mutex> lk(m);
    taken += ready.size();
  }
  if (!ready.empty()) results_cv.notify_all();
}

void Pipeline::Impl::worker_loop() {
  std::unique_ptr<FrameDecoder> dec;
  Cleaner cleaner(cfg);
  for (;;) {
    Job job;
    PostJob post;
    bool is_post = false;
    {
      std::unique_lock<std::mutex> lk(m);
      jobs_cv.wait(lk, [&] { return stop || !jobs.empty() || !post_jobs.empty(); });
      if (stop) return;
      if (!post_jobs.empty()) {
        post = std::move(post_jobs.front());
        post_jobs.pop_front();
        is_post = true;
      } else {
        job = std::move(jobs.front());
        jobs.pop_front();
        if (!dec) dec = std::make_unique<FrameDecoder>(cfg.channel, proc, cfg.accept_jpeg_warnings);
      }
    }
    if (is_post) {
      post_process(post, cleaner);
      continue;
    }
    const uint64_t t0 = thread_cpu_ns();
    Decoded d{job.sequence, job.timestamp_ns, job.width, job.height, job.index, job.recording,
              {}, {}, decode_from.load(std::memory_order_relaxed)};
    dec->set_first_row(d.first_row);
    try {
      if (!dec->decode(job.payload->data(), job.payload->size(), job.fourcc, job.width,
                       job.height, d.image, d.error))
        d.image.release();
    } catch (const std::exception& e) {  // OpenCV or allocation failure: this frame only
      d.image.release();
      d.error = std::string("decode: ") + e.what();
    }
    if (d.first_row > 0 && !d.image.empty()) {
      d.payload = job.payload;
      d.fourcc = job.fourcc;
    }
    job.payload.reset();  // hand the camera buffer back as early as possible
    const uint64_t cpu = thread_cpu_ns() - t0;
    {
      std::lock_guard<std::mutex> lk(m);
      reorder.put(d.index, std::move(d));
      st.decode_ns += cpu;
      if (model_busy || !reorder.ready()) continue;  // another worker models; or a gap before us
      model_busy = true;
    }
    run_model(cleaner);
  }
}

// Called with model_busy taken. Models every frame that is next in order, hands all but the last
// to the other workers for clean-up, and cleans up the last one here.
void Pipeline::Impl::run_model(Cleaner& cleaner) {
  std::optional<PostJob> mine;
  for (;;) {
    Decoded d;
    {
      std::lock_guard<std::mutex> lk(m);
      if (stop || !reorder.ready()) {
        model_busy = false;
        break;
      }
      d = std::move(*reorder.pop_next());
    }
    if (d.image.empty()) {  // decode error: no model step, straight out (in order)
      Result r;
      r.sequence = d.sequence;
      r.timestamp_ns = d.timestamp_ns;
      r.index = d.index;
      r.flags = kFlagDecodeError;
      r.error = d.error;
      deliver(r.index, std::move(r));
      continue;
    }
    PostJob pj = model_step(std::move(d));
    std::lock_guard<std::mutex> lk(m);
    if (mine) {  // the frame before this one: to whichever worker is free
      post_jobs.push_back(std::move(*mine));
      jobs_cv.notify_one();
    }
    mine = std::move(pj);
  }
  if (mine) post_process(*mine, cleaner);
}

void Pipeline::Impl::post_process(PostJob& post, Cleaner& cleaner) {
  const uint64_t t0 = thread_cpu_ns();
  Result& r = post.result;
  CleanupReport rep = cleaner.run(post.fg, post.image, post.water, post.background, post.top);
  r.mask = post.fg;
  r.fg_fraction = rep.fg_fraction;
  r.bbox = rep.bbox;
  if (rep.bbox.area() == 0) r.flags |= kFlagEmpty;
  if (rep.removed_bubbles > 0) r.flags |= kFlagBubblesRemoved;
  const uint64_t t1 = thread_cpu_ns();
  if (cfg.encode) r.encoded = encode_mask(r.mask, cfg.zstd);
  const uint64_t t2 = thread_cpu_ns();
  {
    std::lock_guard<std::mutex> lk(m);
    st.cleanup_ns += t1 - t0;
    st.encode_ns += t2 - t1;
  }
  const uint64_t index = r.index;
  deliver(index, std::move(r));
}

void Pipeline::Impl::set_water(const std::vector<cv::Point2f>& line) {
  water = water_mask(line, proc);
  float top = float(proc.height);
  for (const auto& p : line) top = std::min(top, p.y);
  // The model only needs the rows that can hold foreground (a small margin for the line's
  // anti-aliased edge). A smaller model is reset: it has to learn again.
  int new_top = std::clamp(int(std::floor(top)) - 2, 0, proc.height - 16);
  if (new_top != model_top) {
    model_top = new_top;
    model = std::make_unique<StripedModel>(cfg, model_stripes);
    frames_seen = 0;
    background.release();
  }
  // Rows the model, the clean-up and the pixel bubble rule never read need no decoding. (Frames
  // already decoded with an older value are handled in model_step.)
  decode_from.store(std::max(0, model_top - Cleaner::margin(cfg)), std::memory_order_relaxed);
  std::lock_guard<std::mutex> lk(m);
  surface_proc = line;
}

void Pipeline::Impl::update_water(const Decoded& d) {
  const cv::Size frame(d.width, d.height);
  if (!cfg.surface.empty()) {
    if (water_for == frame) return;
    water_for = frame;
    set_water(scale_polyline(cfg.surface, frame, proc));
    return;
  }
  if (!cfg.auto_surface || surface_done || d.recording) return;
  // Average the first idle frames, so a swimmer passing by does not move the line.
  if (surface_sum.empty()) surface_sum = cv::Mat::zeros(proc, CV_32F);
  cv::accumulate(d.image, surface_sum);
  if (++surface_n < kSurfaceFrames) return;
  surface_done = true;
  cv::Mat mean = surface_sum / double(surface_n);
  surface_sum.release();
  auto line = detect_surface(mean);
  if (!line.empty()) set_water(line);  // none found: the whole frame is water
}

PostJob Pipeline::Impl::model_step(Decoded&& d) {
  PostJob pj;
  Result& r = pj.result;
  r.sequence = d.sequence;
  r.timestamp_ns = d.timestamp_ns;
  r.index = d.index;
  uint64_t t0 = thread_cpu_ns();
  if (reset.exchange(false)) {
    model = std::make_unique<StripedModel>(cfg, model_stripes);
    frames_seen = 0;
    background.release();
  }
  update_water(d);
  if (d.first_row > std::max(0, model_top - Cleaner::margin(cfg)) && d.payload) {
    // Decoded for a lower water line than the one now set (it moved up while the frame was in
    // flight; in practice the line is set once, and frames before that are decoded whole).
    FrameDecoder whole(cfg.channel, proc, true);
    std::string err;
    whole.decode(d.payload->data(), d.payload->size(), d.fourcc, d.width, d.height, d.image, err);
  }
  d.payload.reset();
  // A model that has not learnt the pool yet learns at the idle rate even while recording
  // (recording may start right after the camera opened); then recording slows it down.
  const bool rec = d.recording && frames_seen >= uint64_t(cfg.warmup_frames);
  const double lr = rec ? cfg.learning_rate_recording : cfg.learning_rate_idle;
  pj.fg.create(proc, CV_8UC1);  // a fresh mask per frame: the result owns it
  pj.fg.rowRange(0, model_top).setTo(0);  // the model writes the rest
  cv::Mat roi_fg = pj.fg.rowRange(model_top, proc.height);
  const uint64_t t_apply = thread_cpu_ns();
  // The stripes' CPU (this thread's and the helpers') replaces this thread's share of the call.
  const uint64_t stripes_cpu = model->apply(d.image.rowRange(model_top, proc.height), roi_fg, lr);
  t0 += (thread_cpu_ns() - t_apply);
  t0 -= stripes_cpu;
  ++frames_seen;
  if (frames_seen <= uint64_t(cfg.warmup_frames)) r.flags |= kFlagWarmup;
  if (cfg.bubble_pixel_rule) {
    // Our own slow background estimate, updated where the model saw background.
    if (background.empty()) d.image.convertTo(background, CV_32F);
    else cv::accumulateWeighted(d.image, background, rec ? 0.002 : 0.05, pj.fg == 0);
    pj.background = background.clone();
  }
  pj.image = std::move(d.image);
  pj.water = water;
  pj.top = model_top;
  const uint64_t t1 = thread_cpu_ns();
  std::lock_guard<std::mutex> lk(m);
  st.model_ns += t1 - t0;
  return pj;
}

std::optional<Result> Pipeline::poll_result() {
  std::lock_guard<std::mutex> lk(impl_->m);
  if (impl_->results.empty()) return std::nullopt;
  Result r = std::move(impl_->results.front());
  impl_->results.pop_front();
  ++impl_->taken;
  return r;
}

std::optional<Result> Pipeline::wait_result(int timeout_ms) {
  std::unique_lock<std::mutex> lk(impl_->m);
  impl_->results_cv.wait_for(lk, std::chrono::milliseconds(timeout_ms),
                             [&] { return impl_->stop || !impl_->results.empty(); });
  if (impl_->results.empty()) return std::nullopt;
  Result r = std::move(impl_->results.front());
  impl_->results.pop_front();
  ++impl_->taken;
  return r;
}

void Pipeline::set_callback(std::function<void(Result&&)> cb) {
  std::lock_guard<std::mutex> lk(impl_->m);
  impl_->callback = std::move(cb);
}

void Pipeline::drain() {
  std::unique_lock<std::mutex> lk(impl_->m);
  // Every frame done and its result either handed to the callback or waiting to be polled: a
  // result counts as completed when it is ready, before deliver() runs the callback outside the
  // lock, so waiting for `completed` alone could return before the last callback had run.
  impl_->results_cv.wait(lk, [&] {
    return impl_->st.completed == impl_->st.submitted &&
           impl_->taken + impl_->results.size() == impl_->st.completed;
  });
}

void Pipeline::set_recording(bool recording) {
  std::lock_guard<std::mutex> lk(impl_->m);
  impl_->recording = recording;
}

void Pipeline::reset_model() { impl_->reset.store(true); }

StageStats Pipeline::stats() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  StageStats s = impl_->st;
  s.queued = size_t(impl_->next_index - impl_->taken);
  return s;
}

const Config& Pipeline::config() const { return impl_->cfg; }

std::vector<cv::Point2f> Pipeline::surface_proc() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->surface_proc;
}

}  // namespace poolcap::segment
