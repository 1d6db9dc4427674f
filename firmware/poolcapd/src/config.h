// poolcapd's configuration: one INI file, every key in one table (config.cpp) with its default,
// its range and one line of documentation. The shipped poolcapd.conf lists them all, commented out.
// A bad value is an error naming the file, line and key; the daemon refuses to start on it.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "poolcap/capture.h"

namespace poolcap::daemon {

struct Config {
  CaptureSettings camera;            // [camera]
  std::string camera_backend = "v4l2";
  int camera_retry_ms = 500;         // how often a missing camera is looked for

  // [processing] — passed to poolcap::segment::Config
  std::string model = "mog2";
  std::string channel = "blue";
  int proc_width = 640, proc_height = 360;
  std::vector<std::pair<float, float>> surface;  // water line, camera pixels
  bool auto_surface = false;
  int history = 500;
  double var_threshold = 16.0;
  int mixtures = 3;  // MOG2 Gaussians per pixel: 3 scores as 5 on the crawl scene, 30 % cheaper (lib/segment README)
  double learning_rate_idle = -1.0;
  double learning_rate_recording = 0.0005;
  int warmup_frames = 30;
  int open_radius = 1, close_radius = 2;
  double min_area_fraction = 0.0004;
  bool keep_largest_only = false;
  bool remove_bubbles = true;
  double bubble_max_area_fraction = 0.01;
  double bubble_contrast = 4.0;  // bubbles are 7–17 grey levels brighter than their ring on blue (lib/segment README)
  int workers = 0;
  int model_threads = 0;
  int queue_capacity = 32;
  bool mask_zstd = false;

  // [recording]
  double pre_trigger_s = 2.0;
  double key_frame_interval_s = 2.0;
  bool raw_stream = false;
  bool resume_after_camera_loss = true;
  std::vector<std::string> athletes;  // NEXT on the box cycles through these
  double max_session_s = 3600.0;

  // [store]
  std::string store_root = "/var/lib/poolcapd/sessions";
  int commit_interval_ms = 100;
  bool synchronous_full = true;
  uint64_t reserve_mb = 256;

  // [daemon]
  std::string state_dir = "/var/lib/poolcapd";
  std::string control_socket = "/run/poolcapd/control.sock";
  std::string device_id;             // empty: the machine id
  double load_warn = 0.85;           // warn when the pipeline uses more than this share of the CPUs
  int status_interval_ms = 1000;

  // [trigger]
  std::string serial_box;            // serial port of the button box, empty: none
  bool gpio_enabled = false;
  std::string gpio_chip = "gpiochip0";
  int gpio_button_line = 17;
  int gpio_led_line = 27;
};

struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Parses the file. Throws ConfigError "FILE:LINE: section.key: what is wrong (what is expected)".
Config load_config(const std::string& path);
Config parse_config(const std::string& text, const std::string& origin);

// The documented defaults, as the shipped poolcapd.conf should list them (one per key).
std::string default_config_text();
// Every key as "section.key".
std::vector<std::string> config_keys();

}  // namespace poolcap::daemon
