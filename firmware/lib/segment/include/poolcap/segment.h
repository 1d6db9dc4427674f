// poolcap segmentation: scaled decode -> background model -> mask clean-up -> mask encoding.
//
// The one header poolcapd (and poolcap-segeval) use. Stable: fields may be added, none removed.
//
//   poolcap::segment::Config cfg;                  // defaults = the thesis (MOG2, blue channel)
//   cfg.surface = {{0, 180}, {1279, 176}};         // water line in camera-frame pixels
//   poolcap::segment::Pipeline seg(cfg);
//   seg.submit(payload, seq, ts_ns, V4L2_PIX_FMT_MJPEG, 1280, 720);   // never blocks
//   while (auto r = seg.poll_result()) store(*r);  // results come in submission order
//
// Threads: submit() and poll_result() may be called from different threads. Decoding, the
// background model, clean-up and encoding run on `workers` threads; the model sees frames
// strictly in submission order (a reorder buffer; the worker that completes the next-in-order
// frame runs the model, one at a time, optionally split over `model_threads` stripes). A second
// reorder buffer puts the cleaned-up results back in order before they are delivered.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace poolcap::segment {

// MOG2: Zivkovic's mixture, our vectorised implementation (same masks as OpenCV's, 3x cheaper);
// MOG2_OPENCV: OpenCV's own implementation of it, kept as the reference.
enum class Model { MOG2, KNN, CNT, GSOC, MOG2_OPENCV };
enum class Channel { Blue, Cb, Luma };

// Names as used in config files and tool options: "mog2", "knn", "cnt", "gsoc", "mog2-opencv";
// "blue", "cb", "luma". parse_* throws std::invalid_argument naming the value and the choices.
const char* to_string(Model m);
const char* to_string(Channel c);
Model parse_model(const std::string& name);
Channel parse_channel(const std::string& name);

// Frame formats submit() accepts (the V4L2 fourcc values; no need to include videodev2.h).
constexpr uint32_t kFourccMJPG = 0x47504A4D;  // 'M','J','P','G'
constexpr uint32_t kFourccJPEG = 0x4745504A;  // 'J','P','E','G' (some UVC cameras)
constexpr uint32_t kFourccYUYV = 0x56595559;  // 'Y','U','Y','V'

// Result flags (bit set).
enum Flag : uint32_t {
  kFlagDecodeError = 1u << 0,  // payload could not be decoded (corrupt/truncated JPEG, bad size):
                               // no mask, the model did not see the frame
  kFlagWarmup = 1u << 1,       // the model has seen fewer than `warmup_frames` frames: mask unreliable
  kFlagEmpty = 1u << 2,        // no foreground after clean-up
  kFlagBubblesRemoved = 1u << 3,  // at least one blob was removed by the bubble rules
};

struct Config {
  // --- background model -------------------------------------------------------------
  Model model = Model::MOG2;
  Channel channel = Channel::Blue;   // the thesis: blue, where the swimmer contrasts most
  int history = 500;                 // MOG2/KNN history (frames); CNT: max pixel stability
  double var_threshold = 16.0;       // MOG2: Mahalanobis distance^2; KNN: dist2Threshold = 25x this
  int mixtures = 3;                  // MOG2: Gaussians per pixel (Zivkovic's K; OpenCV's default 5:
                                     // the same F on the crawl scenes, 30 % more model CPU)
  double learning_rate_idle = -1.0;  // -1: the model's automatic rate (1/min(n, history))
  double learning_rate_recording = 0.0005;  // slowed while recording (set_recording(true))
  int warmup_frames = 30;            // results before this are flagged kFlagWarmup

  // --- processing size ----------------------------------------------------------------
  // Masks are made at this size. 0 for height: keep the camera's aspect ratio.
  int proc_width = 640;
  int proc_height = 360;

  // --- water surface ------------------------------------------------------------------
  // Polyline in camera-frame pixels (x ascending); everything above it is background.
  // Empty: no surface (whole frame is water) unless auto_surface.
  std::vector<cv::Point2f> surface;
  bool auto_surface = false;  // detect a horizontal surface line once from the first idle frames
                              // (rule: README "Automatic surface"); ignored if `surface` is set

  // --- clean-up (all sizes relative to the processing size, so they hold at any size) ---
  int open_radius = 1;              // morphological opening (removes speckle), pixels at proc size
  int close_radius = 2;             // closing (fills pin holes in the body)
  double min_area_fraction = 0.0004;  // components smaller than this fraction of the frame: removed
  bool keep_largest_only = false;     // keep only the largest component (single swimmer)
  // Bubble rule: a component that is (a) not the largest, (b) smaller than bubble_max_area_fraction
  // and (c) brighter than its surroundings' ring by bubble_contrast grey levels is removed.
  bool remove_bubbles = true;
  double bubble_max_area_fraction = 0.01;
  double bubble_contrast = 4.0;  // grey levels; a dark swimmer is darker than its ring
  // Pixel rule (off by default): foreground pixels brighter than the background estimate by
  // bubble_pixel_contrast are dropped (a dark swimmer on the blue channel is never brighter).
  bool bubble_pixel_rule = false;
  double bubble_pixel_contrast = 25.0;

  // --- threads and queues -------------------------------------------------------------
  int workers = 0;            // decode threads; 0: hardware_concurrency (min 1)
  int model_threads = 0;      // horizontal stripes the model runs on in parallel, one thread
                              // each (exact for mog2/cnt, knn equal in
                              // distribution; gsoc: always 1); 0: 1 for mog2 and cnt (a
                              // fraction of a core), min(2, cores) for the others
  size_t queue_capacity = 64;  // frames waiting for decode + in the reorder buffer
  bool encode = true;         // fill Result::encoded (the store's mask bytes)
  bool zstd = false;          // let the encoder compress run lengths with zstd when smaller
  // A JPEG that decodes with a libjpeg warning (e.g. truncated, corrupt entropy data) is a decode
  // error by default: a half-grey frame would teach the model a false background.
  bool accept_jpeg_warnings = false;
  int opencv_threads = 1;     // cv::setNumThreads() at construction; 1 keeps CPU counters exact
                              // (-1: leave OpenCV's setting alone)

  // Throws std::invalid_argument naming the field when a value is out of range.
  void validate() const;
};

struct Result {
  uint64_t sequence = 0;      // as submitted (the driver's sequence)
  int64_t timestamp_ns = 0;   // as submitted
  uint64_t index = 0;         // submission number (0, 1, 2, ...) of accepted frames
  uint32_t flags = 0;         // Flag bits
  cv::Mat mask;               // CV_8UC1 proc size, 0/255; empty on kFlagDecodeError
  double fg_fraction = 0.0;   // foreground pixels / all pixels
  cv::Rect bbox;              // bounding box of the mask at proc size (empty if none)
  std::vector<uint8_t> encoded;  // encode_mask(mask) when Config::encode
  std::string error;          // why, when kFlagDecodeError
};

// Per-stage CPU time (thread CPU time, CLOCK_THREAD_CPUTIME_ID), cumulative since construction.
struct StageStats {
  uint64_t submitted = 0;     // accepted by submit()
  uint64_t rejected = 0;      // refused by submit() (queue full / bad format)
  uint64_t completed = 0;     // results delivered
  uint64_t decode_errors = 0;
  uint64_t decode_ns = 0;     // sum over decode workers
  uint64_t model_ns = 0;      // background model (the one sequential stage)
  uint64_t cleanup_ns = 0;    // surface, morphology, components, bubbles (on the workers)
  uint64_t encode_ns = 0;     // mask encoding
  size_t queued = 0;          // now waiting (decode queue + reorder buffer + result queue)
};

using Payload = std::shared_ptr<const std::vector<uint8_t>>;

class Pipeline {
 public:
  explicit Pipeline(Config cfg);  // validates; throws std::invalid_argument
  ~Pipeline();                    // stops threads; undelivered results are discarded
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  // Non-blocking. False when the queue is full or fourcc is unsupported (counted in `rejected`);
  // the caller counts that frame as not segmented. The payload is held until decoded.
  bool submit(Payload payload, uint64_t sequence, int64_t timestamp_ns, uint32_t fourcc,
              int width, int height);

  // Next result in submission order, if ready. Not to be mixed with a callback.
  std::optional<Result> poll_result();
  // Blocks up to timeout_ms for the next result.
  std::optional<Result> wait_result(int timeout_ms);
  // Alternative to polling: called for each result in order, one call at a time, on one of the
  // pipeline's threads. Set before the first submit(). Must be quick (hand the result on) and
  // must not throw.
  void set_callback(std::function<void(Result&&)> cb);

  // Blocks until every accepted frame has a result (queued for poll or delivered).
  void drain();

  // Recording slows learning (Config::learning_rate_recording); idle learns fast. Applies to
  // frames submitted after the call. During warm-up the idle rate is used regardless.
  void set_recording(bool recording);
  // Forget the background (e.g. after the camera was re-opened or moved).
  void reset_model();

  StageStats stats() const;
  const Config& config() const;
  // Surface line in processing-size pixels, once known (configured or detected); empty before.
  std::vector<cv::Point2f> surface_proc() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- mask encoding (firmware/docs/mask-encoding.md) ---------------------------------------
// Lossless: run lengths of the row-major 0/non-0 mask as LEB128 varints, optionally zstd.
std::vector<uint8_t> encode_mask(const cv::Mat& mask, bool allow_zstd = false);
// Throws MaskFormatError naming what is wrong.
cv::Mat decode_mask(const uint8_t* data, size_t size);
inline cv::Mat decode_mask(const std::vector<uint8_t>& b) { return decode_mask(b.data(), b.size()); }

struct MaskFormatError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace poolcap::segment
