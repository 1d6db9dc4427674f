// poolcapctl — talk to poolcapd over its control socket (JSON lines).
//   poolcapctl [--socket PATH] [--json] status|start [--athlete NAME]|stop|mark [LABEL]|list|pair
//   poolcapctl config-check [FILE]    validate a configuration file here (no daemon needed)
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>

#include <nlohmann/json.hpp>

#include "config.h"
#include "segmenter.h"

using nlohmann::json;

static int usage() {
  std::fprintf(stderr,
               "usage: poolcapctl [--socket PATH] [--json] COMMAND\n"
               "commands:\n"
               "  status                  state, fps in/out, drops, CPU per stage, disk, session\n"
               "  start [--athlete NAME]  start recording (the pre-trigger seconds are included)\n"
               "  stop                    stop and close the session\n"
               "  mark [LABEL]            put a mark on the session's timeline\n"
               "  list                    sessions in the store\n"
               "  pair                    show the sync token for the laptop\n"
               "  config-check [FILE]     validate FILE here, or (no FILE) the daemon's own configuration\n");
  return 2;
}

static int request(const std::string& socket_path, const json& req, json* reply) {
  int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, socket_path.c_str(), sizeof addr.sun_path - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    std::fprintf(stderr, "poolcapctl: cannot connect to %s: %s (is poolcapd running?)\n", socket_path.c_str(), strerror(errno));
    ::close(fd);
    return 3;
  }
  std::string line = req.dump() + "\n";
  if (::send(fd, line.data(), line.size(), MSG_NOSIGNAL) != ssize_t(line.size())) {
    std::fprintf(stderr, "poolcapctl: send to %s: %s\n", socket_path.c_str(), strerror(errno));
    ::close(fd);
    return 3;
  }
  std::string in;
  // stop waits for the session to close (final commit, checksums): allow a minute.
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    int r = ::poll(&p, 1, 60000);
    if (r <= 0) {
      std::fprintf(stderr, "poolcapctl: no reply from poolcapd within 60 s\n");
      ::close(fd);
      return 3;
    }
    char buf[65536];
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) {
      std::fprintf(stderr, "poolcapctl: poolcapd closed the connection\n");
      ::close(fd);
      return 3;
    }
    in.append(buf, size_t(n));
    auto nl = in.find('\n');
    if (nl != std::string::npos) {
      ::close(fd);
      try {
        *reply = json::parse(in.substr(0, nl));
      } catch (const std::exception& e) {
        std::fprintf(stderr, "poolcapctl: bad reply: %s\n", e.what());
        return 3;
      }
      return 0;
    }
  }
}

static void print_human(const std::string& cmd, const json& r) {
  if (cmd == "status") {
    std::printf("state:      %s\n", r.value("state", "").c_str());
    auto c = r["camera"];
    if (c.value("ok", false))
      std::printf("camera:     %s %s %ux%u at %.2f fps\n", c.value("card", "").c_str(), c.value("format", "").c_str(),
                  c.value("width", 0u), c.value("height", 0u), c.value("fps", 0.0));
    else
      std::printf("camera:     missing (%s)\n", c.value("error", "").c_str());
    std::printf("fps:        %.1f in, %.1f out\n", r.value("fps_in", 0.0), r.value("fps_out", 0.0));
    std::printf("drops:      %llu (corrupt %llu)\n", (unsigned long long)r.value("drops", 0ull),
                (unsigned long long)r.value("corrupt", 0ull));
    auto cpu = r["cpu"];
    std::printf("cpu:        load %.2f, model thread %.0f%%", cpu.value("load", 0.0), 100 * cpu.value("model_thread_busy", 0.0));
    std::printf("; ms/frame:");
    for (auto& [k, v] : cpu["ms_per_frame"].items()) std::printf(" %s %.2f", k.c_str(), v.get<double>());
    std::printf("\n");
    if (!cpu.value("headroom", true)) std::printf("WARNING:    %s\n", cpu.value("warning", "").c_str());
    auto d = r["disk"];
    std::printf("disk:       %.0f MiB free (reserve %.0f MiB)%s\n", d.value("free_bytes", 0.0) / 1048576.0,
                d.value("reserve_bytes", 0.0) / 1048576.0, d.value("low", false) ? " LOW" : "");
    std::printf("synced:     %s\n", r.value("synced", false) ? "yes, every session acknowledged by the laptop"
                                                               : "no, sessions wait for the laptop");
    if (r["session"].is_object())
      std::printf("session:    %s, %llu frames, %llu dropped\n", r["session"].value("name", "").c_str(),
                  (unsigned long long)r["session"].value("frames", 0ull), (unsigned long long)r["session"].value("drops", 0ull));
  } else if (cmd == "list") {
    for (auto& s : r["sessions"])
      std::printf("%s  %-9s %7d frames %8.1f s  %s\n", s.value("name", "").c_str(), s.value("state", "").c_str(),
                  s.value("frames", 0), s.value("duration_s", 0.0), s.value("athlete", "").c_str());
  } else if (cmd == "pair") {
    std::printf("device:     %s\ntoken:      %s\n", r.value("device_id", "").c_str(), r.value("token", "").c_str());
  } else if (cmd == "start") {
    std::printf("recording: %s\n", r.value("session", "").c_str());
  } else if (cmd == "stop") {
    std::printf("closed: %s (%d frames, %s)\n", r.value("session", "").c_str(), r.value("frames", 0), r.value("state", "").c_str());
  } else {
    std::printf("%s\n", r.dump().c_str());
  }
}

int main(int argc, char** argv) {
  std::string socket_path = "/run/poolcapd/control.sock";
  if (const char* env = getenv("POOLCAPD_SOCKET")) socket_path = env;
  bool as_json = false;
  int i = 1;
  for (; i < argc && argv[i][0] == '-'; ++i) {
    std::string a = argv[i];
    if (a == "--socket" && i + 1 < argc) socket_path = argv[++i];
    else if (a == "--json") as_json = true;
    else return usage();
  }
  if (i >= argc) return usage();
  std::string cmd = argv[i++];
  json req = {{"cmd", cmd}};
  if (cmd == "config-check" && i < argc) {
    // With a FILE: checked here, no daemon needed. Without: the daemon re-reads its own file.
    std::string path = argv[i];
    try {
      auto c = poolcap::daemon::load_config(path);
      poolcap::daemon::segment_config(c);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "poolcapctl: %s\n", e.what());
      return 1;
    }
    std::printf("%s: ok\n", path.c_str());
    return 0;
  } else if (cmd == "start") {
    for (; i < argc; ++i) {
      if (std::string(argv[i]) == "--athlete" && i + 1 < argc) req["athlete"] = argv[++i];
      else return usage();
    }
  } else if (cmd == "mark") {
    if (i < argc) req["label"] = argv[i++];
  } else if (cmd != "status" && cmd != "stop" && cmd != "list" && cmd != "pair" && cmd != "config-check") {
    return usage();
  }
  json reply;
  int rc = request(socket_path, req, &reply);
  if (rc) return rc;
  if (as_json) std::printf("%s\n", reply.dump().c_str());
  if (!reply.value("ok", false)) {
    std::fprintf(stderr, "poolcapctl %s: %s\n", cmd.c_str(), reply.value("error", "failed").c_str());
    return 1;
  }
  if (!as_json) print_human(cmd, reply);
  return 0;
}
