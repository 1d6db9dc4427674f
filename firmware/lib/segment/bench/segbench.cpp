// poolcap-segbench: CPU cost of the segmentation pipeline on a recorded stream, against its
// floor (a scaled decode of the same frames alone) and a naive OpenCV pipeline (full decode,
// cvtColor, MOG2 at full size), all measured in the same run with getrusage (CPU, not wall).
//
//   poolcap-segbench REC.v4l2rec [--seconds 60] [--fps 120] [--model mog2] [--size 640x360]
//                    [--workers 0] [--naive-frames 300] [--surface-y ROW] [--baseline-only]
//                    [--floor-passes 5] [--paced-passes 3]
//
// The pipeline pass is paced: frame k is submitted at start + k/fps (the recording is looped
// when it is shorter than --seconds), as a camera would deliver it; a refused submit() is a drop.
//
// The floor is measured both ways. Paced (`floor_ms`, what the ratios use): one decode every
// 1/fps, the thread asleep in between, as the pipeline's own decodes run. Back to back
// (`floor_hot_ms`): the decoder never leaves the core. On this project's shared virtual machines
// the same decode costs 25-60 % more CPU paced than back to back (the core goes idle between
// frames and comes back to caches and predictors that other guests used), so a paced pipeline
// against a back-to-back floor would count the machine's idling as our overhead.
#include <poolcap/segment.h>
#include <poolcap/v4l2rec.h>

#include "cleanup.h"
#include "decode.h"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/background_segm.hpp>
#include <turbojpeg.h>

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

namespace seg = poolcap::segment;
using Clock = std::chrono::steady_clock;

namespace {

double cpu_s() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "poolcap-segbench: %s\nusage: poolcap-segbench REC.v4l2rec [--seconds 60] [--fps 120] "
               "[--model mog2|knn|cnt|gsoc] [--size 640x360] [--workers N] [--naive-frames 300]\n"
               "       [--surface-y ROW] [--baseline-only] [--floor-passes N] [--paced-passes N]\n",
               why.c_str());
  std::exit(2);
}

struct Frame {
  seg::Payload payload;
  uint32_t sequence;
};

// Decodes at most this much of the recording per paced pass (a pass is then ~3 s of wall time).
constexpr double kPacedPassSeconds = 3.0;

// The frames a pass decodes and, paced, when: frame k at start + k * period (0: back to back).
struct Pass {
  size_t count;
  double period_s;
  static Pass hot(const std::vector<Frame>& frames) { return {frames.size(), 0.0}; }
  static Pass paced(const std::vector<Frame>& frames, double fps) {
    return {std::min(frames.size(), size_t(kPacedPassSeconds * fps)), 1.0 / fps};
  }
};

// Runs decode(frame) over the pass's frames, sleeping to each one's time when paced; CPU ms per
// frame (getrusage: the sleeping costs nothing, only what the decodes do on waking).
template <class Decode>
double timed_pass(const std::vector<Frame>& frames, Pass pass, Decode&& decode) {
  const auto t0 = Clock::now();
  const double c0 = cpu_s();
  for (size_t k = 0; k < pass.count; ++k) {
    if (pass.period_s > 0)
      std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(pass.period_s * double(k))));
    decode(frames[k]);
  }
  return 1e3 * (cpu_s() - c0) / double(std::max<size_t>(1, pass.count));
}

// Floor: libjpeg-turbo's scaled decode to Y/Cb/Cr planes and nothing else.
double floor_ms(const std::vector<Frame>& frames, int w, int h, cv::Size proc, Pass pass) {
  tjhandle tj = tjInitDecompress();
  cv::Size s = cv::Size(w, h);
  int n = 0;
  tjscalingfactor* sf = tjGetScalingFactors(&n);
  for (int i = 0; i < n; ++i) {
    int sw = TJSCALED(w, sf[i]), sh = TJSCALED(h, sf[i]);
    if (sw <= w && sw >= proc.width && sh >= proc.height && sw * sh < s.area()) s = {sw, sh};
  }
  std::vector<uint8_t> planes[3];
  const double ms = timed_pass(frames, pass, [&](const Frame& f) {
    int jw, jh, ss, cs;
    auto* d = const_cast<uint8_t*>(f.payload->data());
    tjDecompressHeader3(tj, d, f.payload->size(), &jw, &jh, &ss, &cs);
    unsigned char* p[3];
    int strides[3];
    for (int k = 0; k < 3; ++k) {
      planes[k].resize(size_t(tjPlaneSizeYUV(k, s.width, 0, s.height, ss)));
      p[k] = planes[k].data();
      strides[k] = tjPlaneWidth(k, s.width, ss);
    }
    tjDecompressToYUVPlanes(tj, d, f.payload->size(), p, s.width, strides, s.height, 0);
  });
  tjDestroy(tj);
  return ms;
}

// The pipeline's own decode alone: the planes the channel needs (Y and Cb for blue) and, given
// the water line, only the rows below it (FrameDecoder::decode_planes with the first row the
// pipeline sets), back to back, without making the channel. Printed beside the floor: the
// pipeline decodes this way, the floor above is the whole image.
double floor_needed_ms(const std::vector<Frame>& frames, int w, int h, cv::Size proc,
                       seg::Channel channel, int first_row, Pass pass) {
  seg::FrameDecoder dec(channel, proc, true);
  dec.set_first_row(first_row);
  std::string err;
  return timed_pass(frames, pass, [&](const Frame& f) {
    dec.decode_planes(f.payload->data(), f.payload->size(), w, h, err);
  });
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Naive: what a first OpenCV prototype does.
double naive_ms(const std::vector<Frame>& frames, size_t count) {
  auto mog = cv::createBackgroundSubtractorMOG2(500, 16, false);
  cv::Mat bgr, gray, fg;
  const double c0 = cpu_s();
  for (size_t i = 0; i < count; ++i) {
    const auto& f = frames[i % frames.size()];
    bgr = cv::imdecode(cv::Mat(1, int(f.payload->size()), CV_8UC1, const_cast<uint8_t*>(f.payload->data())),
                       cv::IMREAD_COLOR);
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    mog->apply(gray, fg);
  }
  return 1e3 * (cpu_s() - c0) / double(count);
}

}  // namespace

int main(int argc, char** argv) {
  std::string path, model = "mog2";
  double seconds = 60, fps = 120;
  int pw = 640, ph = 360, workers = 0;
  size_t naive_frames = 300;
  double surface_y = -1;  // horizontal water line in camera pixels (-1: none)
  int floor_passes = 5, paced_passes = 3;
  bool baseline_only = false;  // floor and naive only (the daemon bench measures the pipeline)
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) usage(a + " needs a value");
      return argv[++i];
    };
    if (a == "--seconds") seconds = std::atof(val().c_str());
    else if (a == "--fps") fps = std::atof(val().c_str());
    else if (a == "--model") model = val();
    else if (a == "--workers") workers = std::atoi(val().c_str());
    else if (a == "--naive-frames") naive_frames = size_t(std::atol(val().c_str()));
    else if (a == "--surface-y") surface_y = std::atof(val().c_str());
    else if (a == "--baseline-only") baseline_only = true;
    else if (a == "--floor-passes") floor_passes = std::atoi(val().c_str());
    else if (a == "--paced-passes") paced_passes = std::atoi(val().c_str());
    else if (a == "--size") {
      std::string v = val();
      if (std::sscanf(v.c_str(), "%dx%d", &pw, &ph) != 2) usage("--size " + v + ": write WxH");
    } else if (a[0] == '-') usage("unknown option " + a);
    else path = a;
  }
  if (path.empty()) usage("no recording given");
  if (seconds <= 0 || fps <= 0) usage("--seconds and --fps must be > 0");
  try {
    seg::Config cfg;
    cfg.model = seg::parse_model(model);
    cfg.proc_width = pw;
    cfg.proc_height = ph;
    cfg.workers = workers;
    cfg.encode = true;

    poolcap::v4l2rec::Reader rec(path);
    const auto fmt = rec.info().format;
    std::vector<Frame> frames;
    poolcap::v4l2rec::BufferView b;
    while (rec.next(b))
      frames.push_back({std::make_shared<const std::vector<uint8_t>>(b.data, b.data + b.bytesused), b.sequence});
    if (frames.empty()) throw std::runtime_error(path + ": no frames");
    if (surface_y >= 0) cfg.surface = {{0.f, float(surface_y)}, {float(fmt.width - 1), float(surface_y)}};
    if (fmt.fourcc != seg::kFourccMJPG && fmt.fourcc != seg::kFourccJPEG)
      throw std::runtime_error(path + ": the benchmark needs an MJPEG recording");

    cv::setNumThreads(1);  // the same for every pass; the pipeline does its own threading
    // The floor is the median of several passes over the frames: on a shared machine one pass
    // can land on a busy moment and flatter (or hurt) every ratio computed from it.
    // The first row the pipeline decodes for this water line (Pipeline::Impl::set_water).
    int first_row = 0;
    if (surface_y >= 0) {
      const int ph_eff = ph > 0 ? ph : int(pw * double(fmt.height) / fmt.width);
      const int top = std::clamp(int(std::floor(surface_y * ph_eff / fmt.height)) - 2, 0, ph_eff - 16);
      first_row = std::max(0, top - seg::Cleaner::margin(cfg));
    }
    const int W = int(fmt.width), H = int(fmt.height);
    std::vector<double> hot, hot_needed, paced, paced_needed;
    for (int k = 0; k < std::max(1, floor_passes); ++k) {  // interleaved: the same moments
      hot.push_back(floor_ms(frames, W, H, {pw, ph}, Pass::hot(frames)));
      hot_needed.push_back(floor_needed_ms(frames, W, H, {pw, ph}, cfg.channel, first_row, Pass::hot(frames)));
    }
    for (int k = 0; k < std::max(1, paced_passes); ++k) {
      paced.push_back(floor_ms(frames, W, H, {pw, ph}, Pass::paced(frames, fps)));
      paced_needed.push_back(
          floor_needed_ms(frames, W, H, {pw, ph}, cfg.channel, first_row, Pass::paced(frames, fps)));
    }
    const double floor = median(paced), floor_hot = median(hot);
    const double naive = naive_ms(frames, std::max<size_t>(naive_frames, 1));
    if (baseline_only) {
      std::printf("baseline: floor_ms=%.3f floor_min_ms=%.3f floor_max_ms=%.3f floor_hot_ms=%.3f "
                  "floor_needed_ms=%.3f floor_needed_hot_ms=%.3f needed_from_row=%d naive_ms=%.3f "
                  "paced_fps=%.0f frames=%zu source=%ux%u\n",
                  floor, *std::min_element(paced.begin(), paced.end()),
                  *std::max_element(paced.begin(), paced.end()), floor_hot, median(paced_needed),
                  median(hot_needed), first_row, naive, fps, frames.size(), fmt.width, fmt.height);
      return 0;
    }

    // Paced pipeline pass.
    seg::Pipeline pipe(cfg);
    size_t out = 0, submitted = 0, dropped = 0, errors = 0;
    pipe.set_callback([&](seg::Result&& r) {
      ++out;  // the model thread is the only writer
      if (r.flags & seg::kFlagDecodeError) ++errors;
    });
    const size_t total = size_t(seconds * fps + 0.5);
    const double c0 = cpu_s();
    const auto t0 = Clock::now();
    const auto period = std::chrono::duration<double>(1.0 / fps);
    size_t late = 0;
    for (size_t k = 0; k < total; ++k) {
      auto due = t0 + std::chrono::duration_cast<Clock::duration>(period * double(k));
      if (Clock::now() > due + std::chrono::milliseconds(5)) ++late;
      std::this_thread::sleep_until(due);
      const Frame& f = frames[k % frames.size()];
      // A camera hands over a fresh buffer per frame: copy, as the capture thread would.
      auto payload = std::make_shared<const std::vector<uint8_t>>(*f.payload);
      if (k == total / 10) pipe.set_recording(true);
      if (pipe.submit(std::move(payload), k, int64_t(k * 1e9 / fps), fmt.fourcc, int(fmt.width), int(fmt.height)))
        ++submitted;
      else
        ++dropped;
    }
    const double in_s = std::chrono::duration<double>(Clock::now() - t0).count();
    pipe.drain();
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    const double cpu = cpu_s() - c0;
    const auto st = pipe.stats();
    // per frame that went through the pipeline (a dropped frame costs only its copy)
    const double ours = 1e3 * cpu / double(std::max<size_t>(1, out));
    const double n = double(std::max<size_t>(1, st.completed));
    std::printf("stages: decode_ms=%.3f model_ms=%.3f cleanup_ms=%.3f encode_ms=%.3f floor_ms=%.3f "
                "floor_hot_ms=%.3f naive_ms=%.3f late=%zu decode_errors=%zu\n",
                1e-6 * double(st.decode_ns) / n, 1e-6 * double(st.model_ns) / n, 1e-6 * double(st.cleanup_ns) / n,
                1e-6 * double(st.encode_ns) / n, floor, floor_hot, naive, late, errors);
    std::printf("capture: fps_in=%.1f fps_out=%.1f dropped=%zu cpu_ms_per_frame=%.3f floor_ratio=%.2f "
                "floor_ratio_hot=%.2f naive_ratio=%.2f model=%s size=%dx%d source=%ux%u@%.0f seconds=%.0f surface_y=%.0f\n",
                double(submitted + dropped) / in_s, double(out) / wall, dropped, ours, ours / floor,
                ours / floor_hot, naive / ours, model.c_str(), pw, ph, fmt.width, fmt.height, fps, seconds, surface_y);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "poolcap-segbench: %s\n", e.what());
    return 2;
  }
}
