// The key table: every configuration key, its default, its check, its documentation.
#include "config.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

namespace poolcap::daemon {
namespace {

using Setter = std::function<std::string(Config&, const std::string&)>;  // "" = ok, else what's wrong

struct Key {
  const char* section;
  const char* name;
  const char* def;
  const char* doc;
  Setter set;
};

std::string trim(const std::string& s) {
  size_t a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  size_t b = s.find_last_not_of(" \t\r\n");
  return s.substr(a, b - a + 1);
}

bool parse_long(const std::string& v, long long* out) {
  if (v.empty()) return false;
  char* end = nullptr;
  errno = 0;
  long long x = strtoll(v.c_str(), &end, 10);
  if (errno || *end) return false;
  *out = x;
  return true;
}

bool parse_double(const std::string& v, double* out) {
  if (v.empty()) return false;
  char* end = nullptr;
  errno = 0;
  double x = strtod(v.c_str(), &end);
  if (errno || *end || !std::isfinite(x)) return false;
  *out = x;
  return true;
}

template <class T>
Setter integer(T Config::*field, long long lo, long long hi) {
  return [=](Config& c, const std::string& v) -> std::string {
    long long x;
    if (!parse_long(v, &x)) return "'" + v + "' is not a whole number (expected " + std::to_string(lo) + ".." + std::to_string(hi) + ")";
    if (x < lo || x > hi) return std::to_string(x) + " is out of range (expected " + std::to_string(lo) + ".." + std::to_string(hi) + ")";
    c.*field = T(x);
    return "";
  };
}

Setter real(double Config::*field, double lo, double hi) {
  return [=](Config& c, const std::string& v) -> std::string {
    std::ostringstream range;
    range << "(expected " << lo << ".." << hi << ")";
    double x;
    if (!parse_double(v, &x)) return "'" + v + "' is not a number " + range.str();
    if (x < lo || x > hi) return v + " is out of range " + range.str();
    c.*field = x;
    return "";
  };
}

Setter boolean(bool Config::*field) {
  return [=](Config& c, const std::string& v) -> std::string {
    if (v == "true" || v == "yes" || v == "on" || v == "1") c.*field = true;
    else if (v == "false" || v == "no" || v == "off" || v == "0") c.*field = false;
    else return "'" + v + "' is not a boolean (expected true or false)";
    return "";
  };
}

Setter text(std::string Config::*field, bool allow_empty, bool absolute_path = false) {
  return [=](Config& c, const std::string& v) -> std::string {
    if (!allow_empty && v.empty()) return "must not be empty";
    if (absolute_path && !v.empty() && v[0] != '/') return "'" + v + "' is not an absolute path";
    c.*field = v;
    return "";
  };
}

Setter choice(std::string Config::*field, std::vector<std::string> options) {
  return [=](Config& c, const std::string& v) -> std::string {
    for (auto& o : options)
      if (o == v) {
        c.*field = v;
        return "";
      }
    std::string all;
    for (auto& o : options) all += (all.empty() ? "" : ", ") + o;
    return "'" + v + "' is not one of " + all;
  };
}

// "auto" or a whole number in [lo, hi], stored as -1 for auto.
Setter auto_or(int CaptureSettings::*field, long long lo, long long hi, const char* unit) {
  return [=](Config& c, const std::string& v) -> std::string {
    if (v == "auto") {
      c.camera.*field = -1;
      return "";
    }
    long long x;
    if (!parse_long(v, &x) || x < lo || x > hi)
      return "'" + v + "' is neither 'auto' nor a whole number of " + unit + " in " + std::to_string(lo) + ".." + std::to_string(hi);
    c.camera.*field = int(x);
    return "";
  };
}

std::string parse_size(const std::string& v, int* w, int* h, int min_side, int max_side) {
  auto x = v.find('x');
  long long a, b;
  if (x == std::string::npos || !parse_long(v.substr(0, x), &a) || !parse_long(v.substr(x + 1), &b))
    return "'" + v + "' is not a size WIDTHxHEIGHT (e.g. 640x360)";
  if (a < min_side || b < min_side || a > max_side || b > max_side)
    return "'" + v + "': each side must be in " + std::to_string(min_side) + ".." + std::to_string(max_side);
  *w = int(a);
  *h = int(b);
  return "";
}

const std::vector<Key>& keys() {
  static const std::vector<Key> k = {
    // [camera]
    {"camera", "backend", "v4l2", "v4l2 (UVC and other V4L2 cameras) or libcamera (CSI cameras)",
     choice(&Config::camera_backend, {"v4l2", "libcamera"})},
    {"camera", "device", "/dev/video0", "V4L2 device node (a udev by-id link is steadier than videoN)",
     [](Config& c, const std::string& v) -> std::string {
       if (v.empty() || v[0] != '/') return "'" + v + "' is not an absolute device path";
       c.camera.device = v;
       return "";
     }},
    {"camera", "format", "MJPG", "MJPG (compressed, the only way to 720p120 over USB 2) or YUYV",
     [](Config& c, const std::string& v) -> std::string {
       if (v != "MJPG" && v != "YUYV") return "'" + v + "' is not one of MJPG, YUYV";
       c.camera.fourcc = v;
       return "";
     }},
    {"camera", "size", "1280x720", "capture size WIDTHxHEIGHT; the camera must offer it in this format",
     [](Config& c, const std::string& v) -> std::string {
       int w, h;
       auto e = parse_size(v, &w, &h, 16, 8192);
       if (e.empty()) c.camera.width = uint32_t(w), c.camera.height = uint32_t(h);
       return e;
     }},
    {"camera", "fps", "120", "frame rate set with VIDIOC_S_PARM; the daemon refuses a camera that runs slower",
     [](Config& c, const std::string& v) -> std::string {
       double x;
       if (!parse_double(v, &x) || x < 1 || x > 1000) return "'" + v + "' is not a frame rate in 1..1000";
       c.camera.fps = x;
       return "";
     }},
    {"camera", "buffers", "auto", "buffers queued to the driver, or auto: 250 ms of frames (30 at 120 fps)",
     [](Config& c, const std::string& v) -> std::string {
       if (v == "auto") {
         c.camera.buffers = 0;
         return "";
       }
       long long x;
       if (!parse_long(v, &x) || x < 2 || x > 32) return "'" + v + "' is not auto or a whole number in 2..32";
       c.camera.buffers = unsigned(x);
       return "";
     }},
    {"camera", "exposure_us", "auto", "shutter time in µs or auto; under water 1000 or less keeps hands sharp",
     auto_or(&CaptureSettings::exposure_us, 1, 1000000, "µs")},
    {"camera", "gain", "auto", "analogue gain in camera units (libcamera: x100, 100 = unity) or auto",
     auto_or(&CaptureSettings::gain, 0, 100000, "gain units")},
    {"camera", "white_balance_k", "auto", "white balance colour temperature in kelvin or auto",
     auto_or(&CaptureSettings::white_balance_k, 1000, 20000, "kelvin")},
    {"camera", "retry_ms", "500", "how often a missing or vanished camera is looked for (ms)",
     integer(&Config::camera_retry_ms, 50, 60000)},
    // [processing]
    {"processing", "model", "mog2", "background model: mog2 (thesis), knn, cnt, gsoc; mog2-opencv = OpenCV's MOG2 (same masks, 3x the CPU)",
     choice(&Config::model, {"mog2", "knn", "cnt", "gsoc", "mog2-opencv"})},
    {"processing", "channel", "blue", "channel the model sees: blue (thesis), cb or luma",
     choice(&Config::channel, {"blue", "cb", "luma"})},
    {"processing", "size", "640x360", "mask size WIDTHxHEIGHT (MJPEG is decoded at this scale directly)",
     [](Config& c, const std::string& v) { return parse_size(v, &c.proc_width, &c.proc_height, 16, 4096); }},
    {"processing", "surface", "", "water line as camera pixels 'x,y x,y ...' (x ascending); above it is background",
     [](Config& c, const std::string& v) -> std::string {
       c.surface.clear();
       std::istringstream in(v);
       std::string pt;
       while (in >> pt) {
         auto comma = pt.find(',');
         double x, y;
         if (comma == std::string::npos || !parse_double(pt.substr(0, comma), &x) || !parse_double(pt.substr(comma + 1), &y))
           return "'" + pt + "' is not a point x,y";
         if (!c.surface.empty() && x <= c.surface.back().first) return "points must have ascending x ('" + pt + "')";
         c.surface.emplace_back(float(x), float(y));
       }
       if (c.surface.size() == 1) return "a water line needs at least two points";
       return "";
     }},
    {"processing", "auto_surface", "false", "detect a horizontal water line from the first idle frames",
     boolean(&Config::auto_surface)},
    {"processing", "history", "500", "frames of history of the background model", integer(&Config::history, 1, 100000)},
    {"processing", "var_threshold", "16", "MOG2 squared Mahalanobis threshold (KNN: 25x this)",
     real(&Config::var_threshold, 0.1, 10000)},
    {"processing", "mixtures", "3", "MOG2 Gaussians per pixel (1..8; OpenCV's default is 5)",
     integer(&Config::mixtures, 1, 8)},
    {"processing", "learning_rate_idle", "-1", "learning rate while idle, -1 = automatic (1/history)",
     real(&Config::learning_rate_idle, -1, 1)},
    {"processing", "learning_rate_recording", "0.0005", "slower learning while recording, so a resting swimmer stays foreground",
     real(&Config::learning_rate_recording, -1, 1)},
    {"processing", "warmup_frames", "30", "frames before masks are trusted (flagged warmup before)",
     integer(&Config::warmup_frames, 0, 100000)},
    {"processing", "open_radius", "1", "morphological opening radius (px at processing size)", integer(&Config::open_radius, 0, 50)},
    {"processing", "close_radius", "2", "morphological closing radius (px at processing size)", integer(&Config::close_radius, 0, 50)},
    {"processing", "min_area_fraction", "0.0004", "components smaller than this share of the frame are removed",
     real(&Config::min_area_fraction, 0, 0.5)},
    {"processing", "keep_largest_only", "false", "keep only the largest component (one swimmer in view)",
     boolean(&Config::keep_largest_only)},
    {"processing", "remove_bubbles", "true", "remove small bright blobs (bubbles) by the rules of lib/segment",
     boolean(&Config::remove_bubbles)},
    {"processing", "bubble_max_area_fraction", "0.01", "largest blob (share of frame) the bubble rule may remove",
     real(&Config::bubble_max_area_fraction, 0, 0.5)},
    {"processing", "bubble_contrast", "4", "how much brighter than its surroundings a bubble is (grey levels)",
     real(&Config::bubble_contrast, 0, 255)},
    {"processing", "workers", "0", "decode threads, 0 = one per CPU", integer(&Config::workers, 0, 64)},
    {"processing", "model_threads", "0", "stripes the background model runs on in parallel, 0 = automatic (1 for mog2 and cnt, which need a fraction of a core)",
     integer(&Config::model_threads, 0, 16)},
    {"processing", "queue_capacity", "32", "frames waiting for masks; more are stored unsegmented (flagged): bounds the loss on power cut",
     integer(&Config::queue_capacity, 4, 4096)},
    {"processing", "mask_zstd", "false", "compress mask run lengths with zstd when smaller", boolean(&Config::mask_zstd)},
    // [recording]
    {"recording", "pre_trigger_s", "2.0", "seconds before the button press that go into the session",
     real(&Config::pre_trigger_s, 0, 30)},
    {"recording", "key_frame_interval_s", "2.0", "one colour key frame per this many seconds (the fullest view)",
     real(&Config::key_frame_interval_s, 0.1, 3600)},
    {"recording", "raw_stream", "false", "also keep the camera's bytes as raw.v4l2rec (about 10 MB/s at 720p120)",
     boolean(&Config::raw_stream)},
    {"recording", "resume_after_camera_loss", "true", "start a new session when a camera lost while recording returns",
     boolean(&Config::resume_after_camera_loss)},
    {"recording", "athletes", "", "comma-separated athlete/lane tags; NEXT on the box steps through them",
     [](Config& c, const std::string& v) -> std::string {
       c.athletes.clear();
       std::istringstream in(v);
       std::string a;
       while (std::getline(in, a, ',')) {
         a = trim(a);
         if (!a.empty()) c.athletes.push_back(a);
       }
       return "";
     }},
    {"recording", "max_session_s", "3600", "a session longer than this is closed and a new one started",
     real(&Config::max_session_s, 1, 86400)},
    // [store]
    {"store", "root", "/var/lib/poolcapd/sessions", "session directories live here (poolcap-syncd serves them)",
     text(&Config::store_root, false, true)},
    {"store", "commit_interval_ms", "100", "commit frames at least this often (ms, at most 250): bounds loss on power cut",
     integer(&Config::commit_interval_ms, 1, 250)},
    {"store", "synchronous", "full", "full: fsync every commit (survives power loss); normal: survives a crash only",
     [](Config& c, const std::string& v) -> std::string {
       if (v == "full") c.synchronous_full = true;
       else if (v == "normal") c.synchronous_full = false;
       else return "'" + v + "' is not one of full, normal";
       return "";
     }},
    {"store", "reserve_mb", "256", "recording stops cleanly when free space falls below this (MiB)",
     integer(&Config::reserve_mb, 1, 1 << 20)},
    // [daemon]
    {"daemon", "state_dir", "/var/lib/poolcapd", "state directory (sync-token lives here)", text(&Config::state_dir, false, true)},
    {"daemon", "control_socket", "/run/poolcapd/control.sock", "Unix socket for poolcapctl (JSON lines)",
     text(&Config::control_socket, false, true)},
    {"daemon", "device_id", "", "name of this device in sessions; empty = /etc/machine-id", text(&Config::device_id, true)},
    {"daemon", "load_warn", "0.85", "warn when the pipeline uses more than this share of all CPUs",
     real(&Config::load_warn, 0.1, 1.0)},
    {"daemon", "status_interval_ms", "1000", "how often status (sd_notify STATUS, LEDs, load) is refreshed",
     integer(&Config::status_interval_ms, 100, 60000)},
    // [trigger]
    {"trigger", "serial_box", "", "serial port of the button box (e.g. /dev/poolcap-box), empty = none",
     text(&Config::serial_box, true, true)},
    {"trigger", "gpio", "false", "a local push button and LED on GPIO", boolean(&Config::gpio_enabled)},
    {"trigger", "gpio_chip", "gpiochip0", "GPIO chip of the button and LED", text(&Config::gpio_chip, false)},
    {"trigger", "gpio_button_line", "17", "button line (BCM number, to ground)", integer(&Config::gpio_button_line, 0, 511)},
    {"trigger", "gpio_led_line", "27", "LED line (BCM number), -1 = none", integer(&Config::gpio_led_line, -1, 511)},
  };
  return k;
}

const Key* find_key(const std::string& section, const std::string& name) {
  for (auto& k : keys())
    if (section == k.section && name == k.name) return &k;
  return nullptr;
}

}  // namespace

Config parse_config(const std::string& text_in, const std::string& origin) {
  Config c;
  for (auto& k : keys()) {
    std::string e = k.set(c, k.def);
    if (!e.empty()) throw ConfigError(std::string("built-in default ") + k.section + "." + k.name + ": " + e);
  }
  std::istringstream in(text_in);
  std::string line, section;
  std::set<std::string> seen;
  for (int n = 1; std::getline(in, line); ++n) {
    std::string where = origin + ":" + std::to_string(n) + ": ";
    std::string t = trim(line);
    if (t.empty() || t[0] == '#' || t[0] == ';') continue;
    if (t[0] == '[') {
      if (t.back() != ']') throw ConfigError(where + "'" + t + "' is not a [section] header");
      section = trim(t.substr(1, t.size() - 2));
      bool known = false;
      for (auto& k : keys()) known |= section == k.section;
      if (!known) throw ConfigError(where + "unknown section [" + section + "]");
      continue;
    }
    auto eq = t.find('=');
    if (eq == std::string::npos) throw ConfigError(where + "'" + t + "' is not 'key = value'");
    std::string key = trim(t.substr(0, eq));
    std::string value = trim(t.substr(eq + 1));
    // Inline comments after whitespace: "fps = 120   # comment".
    for (size_t i = 1; i < value.size(); ++i)
      if ((value[i] == '#' || value[i] == ';') && (value[i - 1] == ' ' || value[i - 1] == '\t')) {
        value = trim(value.substr(0, i));
        break;
      }
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"') value = value.substr(1, value.size() - 2);
    if (section.empty()) throw ConfigError(where + key + ": key outside any [section]");
    const Key* k = find_key(section, key);
    if (!k) throw ConfigError(where + section + "." + key + ": unknown key (a typo? see poolcapd.conf for every key)");
    if (!seen.insert(section + "." + key).second) throw ConfigError(where + section + "." + key + ": given twice");
    std::string e = k->set(c, value);
    if (!e.empty()) throw ConfigError(where + section + "." + key + ": " + e);
  }
  // Checks across keys.
  if (c.proc_width > int(c.camera.width) || c.proc_height > int(c.camera.height))
    throw ConfigError(origin + ": processing.size: larger than camera.size (masks are never upscaled)");
  if (c.camera.exposure_us > 0 && c.camera.exposure_us > int(1e6 / c.camera.fps))
    throw ConfigError(origin + ": camera.exposure_us: " + std::to_string(c.camera.exposure_us) +
                      " µs is longer than one frame at camera.fps");
  // The reserve is checked ten times a second: it must hold what arrives meanwhile, and the close.
  if (c.raw_stream && c.reserve_mb < 16)
    throw ConfigError(origin + ": store.reserve_mb: at least 16 with recording.raw_stream (it writes ~10 MB/s at 720p120)");
  if (c.pre_trigger_s * c.camera.fps > 20000)
    throw ConfigError(origin + ": recording.pre_trigger_s: too many frames to hold in memory at this camera.fps");
  return c;
}

Config load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot read the configuration file (" + std::string(strerror(errno)) + ")");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path);
}

std::string default_config_text() {
  std::ostringstream o;
  std::string section;
  for (auto& k : keys()) {
    if (section != k.section) {
      section = k.section;
      o << (o.tellp() > 0 ? "\n" : "") << "[" << section << "]\n";
    }
    o << "# " << k.doc << "\n#" << k.name << " = " << k.def << "\n";
  }
  return o.str();
}

std::vector<std::string> config_keys() {
  std::vector<std::string> out;
  for (auto& k : keys()) out.push_back(std::string(k.section) + "." + k.name);
  return out;
}

}  // namespace poolcap::daemon
