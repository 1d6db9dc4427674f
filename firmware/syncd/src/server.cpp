#include "server.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <vector>

#include "connection_limit.h"
#include "names.h"
#include "range.h"

namespace poolcap::syncd {
namespace {

using httplib::Request;
using httplib::Response;
using nlohmann::json;

constexpr size_t kChunk = 1 << 20;           // read/send granularity for file bodies
constexpr size_t kMaxRequestBody = 16 << 10; // the only body is an acknowledgement

void send_error(Response& res, int status, const std::string& code, const std::string& message) {
  res.status = status;
  res.set_content(json{{"error", code}, {"message", message}}.dump() + "\n", "application/json");
}

void send_json(Response& res, const json& j) {
  res.status = 200;
  res.set_content(j.dump() + "\n", "application/json");
}

// cpp-httplib 0.11 applies Range headers itself, without bounds checks and to every response
// (even a 401 body). We parse Range ourselves in the file handler and hide it from the library
// here: the Request object is a non-const local of the library's request loop, so this is safe.
void hide_ranges_from_library(const Request& req) { const_cast<Request&>(req).ranges.clear(); }

std::string quoted(const std::string& s) { return "\"" + s + "\""; }

}  // namespace

SyncServer::SyncServer(const Options& opts, Store& store, TokenFile& token, Retention& retention,
                       std::string tls_fingerprint)
    : opts_(opts), store_(store), token_(token), retention_(retention),
      fingerprint_(std::move(tls_fingerprint)) {
  device_name_ = opts.device_name;
  if (device_name_.empty()) {
    char host[256] = {};
    ::gethostname(host, sizeof host - 1);
    device_name_ = host;
  }
}

SyncServer::~SyncServer() = default;

bool SyncServer::bind(std::string& error) {
  if (opts_.tls) {
    auto ssl = std::make_unique<httplib::SSLServer>(opts_.cert_path().c_str(), opts_.key_path().c_str());
    if (!ssl->is_valid()) {
      error = "cannot load the TLS certificate " + opts_.cert_path() + " / key " + opts_.key_path();
      return false;
    }
    http_ = std::move(ssl);
  } else {
    http_ = std::make_unique<httplib::Server>();
  }
  const int workers = opts_.max_connections, queued = opts_.max_queued;
  http_->new_task_queue = [workers, queued] { return new BoundedTaskQueue(workers, queued); };
  http_->set_payload_max_length(kMaxRequestBody);
  http_->set_read_timeout(opts_.read_timeout_s, 0);
  http_->set_write_timeout(opts_.write_timeout_s, 0);
  http_->set_keep_alive_timeout(opts_.keep_alive_s);
  http_->set_keep_alive_max_count(1000);
  // Small answers (listing, manifest, ack) leave as two writes, headers then body; with Nagle
  // the body waits for the client's delayed ACK of the headers: 40 ms per request.
  http_->set_tcp_nodelay(true);
  install_routes();
  if (opts_.port == 0) {
    port_ = http_->bind_to_any_port(opts_.listen.c_str());
    if (port_ < 0) port_ = 0;
  } else {
    port_ = http_->bind_to_port(opts_.listen.c_str(), opts_.port) ? opts_.port : 0;
  }
  if (port_ == 0) {
    error = "cannot listen on " + opts_.listen + ":" + std::to_string(opts_.port) + ": " +
            std::strerror(errno);
    return false;
  }
  return true;
}

bool SyncServer::serve() { return http_->listen_after_bind(); }

void SyncServer::stop() {
  if (http_) http_->stop();
}

void SyncServer::install_routes() {
  auto& h = *http_;
  h.set_pre_routing_handler([this](const Request& q, Response& r) { return pre_route(q, r); });
  h.Get("/v1/status", [this](const Request& q, Response& r) { handle_status(q, r); });
  h.Get("/v1/sessions", [this](const Request& q, Response& r) { handle_list(q, r); });
  h.Get(R"(/v1/sessions/([^/]+))", [this](const Request& q, Response& r) { handle_session(q, r); });
  h.Get(R"(/v1/sessions/([^/]+)/manifest)",
        [this](const Request& q, Response& r) { handle_manifest(q, r); });
  h.Get(R"(/v1/sessions/([^/]+)/files/(.+))",
        [this](const Request& q, Response& r) { handle_file(q, r); });
  h.Post(R"(/v1/sessions/([^/]+)/ack)", [this](const Request& q, Response& r) { handle_ack(q, r); });

  h.set_error_handler([this](const Request& q, Response& r) { on_error(q, r); });
  h.set_logger([](const Request& q, const Response& r) {
    if (r.status >= 400 || q.method == "POST")
      std::cerr << q.remote_addr << " " << q.method << " " << q.path << " " << r.status << "\n";
  });
}

httplib::Server::HandlerResponse SyncServer::pre_route(const Request& req, Response& res) {
  hide_ranges_from_library(req);
  if (BoundedTaskQueue::current_connection_refused()) {
    const_cast<Request&>(req).set_header("Connection", "close");
    res.set_header("Retry-After", "2");
    send_error(res, 503, "busy", "too many connections; retry in a moment");
    return httplib::Server::HandlerResponse::Handled;
  }
  if (!authorized(req, res)) return httplib::Server::HandlerResponse::Handled;
  return httplib::Server::HandlerResponse::Unhandled;
}

bool SyncServer::authorized(const Request& req, Response& res) {
  if (token_.check_authorization(req.get_header_value("Authorization"))) return true;
  res.set_header("WWW-Authenticate", "Bearer realm=\"poolcap\"");
  send_error(res, 401, "unauthorized",
             req.has_header("Authorization")
                 ? "wrong sync token: pair again (poolcapctl pair on the device shows the token)"
                 : "missing sync token: pair first (poolcapctl pair on the device shows it)");
  return false;
}

// Every error leaves as JSON with a code and a sentence, unless a handler already wrote one.
void SyncServer::on_error(const Request& req, Response& res) {
  // Whatever the library parsed from Range must not cut this answer's body either.
  hide_ranges_from_library(req);
  if (res.status == 416 && !res.has_header("Content-Range")) {
    // cpp-httplib's own 416 for a Range it cannot parse, made before routing and so before the
    // pre-routing token check (ours always names the size). A request without the token learns
    // nothing, not even that the route exists: it gets the 401 the pre-routing handler gives.
    // With the token the empty 416 stands (the file, and so its size, is not known yet).
    authorized(req, res);
    return;
  }
  if (!res.body.empty() || res.status == 416) return;
  if (res.status == 404) send_error(res, 404, "not_found", "no such resource in the sync API (v1)");
  else if (res.status == 413) send_error(res, 413, "too_large", "request body too large");
  else if (res.status == 414) send_error(res, 414, "uri_too_long", "request URI too long");
  else if (res.status == 400) send_error(res, 400, "bad_request", "malformed request");
}

json SyncServer::summary(const Session& s) {
  const json& m = s.manifest;
  auto field = [&](const char* k) { return m.contains(k) ? m[k] : json(nullptr); };
  auto ack = store_.ack_record(s.name);
  bool acked = ack && ack->manifest_sha256 == s.manifest_sha256;
  return json{{"name", s.name},
              {"id", field("id")},
              {"state", m.value("state", "complete")},
              {"athlete", field("athlete")},
              {"started_utc", field("started_utc")},
              {"duration_s", field("duration_s")},
              {"frames", field("frames")},
              {"files", s.files.size()},
              {"bytes", s.total_bytes},
              {"manifest_sha256", s.manifest_sha256},
              {"acknowledged", acked},
              {"acked_utc", acked ? json(ack->acked_utc) : json(nullptr)}};
}

void SyncServer::handle_status(const Request&, Response& res) {
  auto names = store_.complete_sessions();
  int acked = 0;
  for (const auto& n : names) {
    auto s = store_.load(n);
    auto a = store_.ack_record(n);
    if (s && a && a->manifest_sha256 == s->manifest_sha256) ++acked;
  }
  SpaceInfo sp = store_.space();
  send_json(res, json{{"api", 1},
                      {"device", device_name_},
                      {"version", POOLCAP_VERSION},
                      {"time_utc", utc_now_iso8601()},
                      {"tls", opts_.tls},
                      {"tls_fingerprint", fingerprint_.empty() ? json(nullptr) : json(fingerprint_)},
                      {"sessions", {{"complete", names.size()},
                                    {"acknowledged", acked},
                                    {"unacknowledged", int(names.size()) - acked},
                                    {"recording", store_.incomplete_sessions()}}},
                      {"store", {{"free_bytes", sp.free_bytes},
                                 {"total_bytes", sp.total_bytes},
                                 {"reserve_bytes", retention_.reserve_bytes()}}}});
}

void SyncServer::handle_list(const Request&, Response& res) {
  json list = json::array();
  for (const auto& n : store_.complete_sessions())
    if (auto s = store_.load(n)) list.push_back(summary(*s));
  send_json(res, json{{"sessions", list}});
}

void SyncServer::handle_session(const Request& req, Response& res) {
  const std::string name = req.matches[1];
  if (!valid_session_name(name))
    return send_error(res, 400, "bad_name", "not a session name (YYYYmmddTHHMMSSZ-xxxxxx)");
  auto s = store_.load(name);
  if (!s) return send_error(res, 404, "no_session", "no complete session " + name);
  send_json(res, summary(*s));
}

void SyncServer::handle_manifest(const Request& req, Response& res) {
  const std::string name = req.matches[1];
  if (!valid_session_name(name))
    return send_error(res, 400, "bad_name", "not a session name (YYYYmmddTHHMMSSZ-xxxxxx)");
  auto s = store_.load(name);
  if (!s) return send_error(res, 404, "no_session", "no complete session " + name);
  res.status = 200;
  res.set_header("ETag", quoted(s->manifest_sha256));
  res.set_content(s->manifest_bytes, "application/json");  // verbatim: the client hashes it
}

void SyncServer::handle_file(const Request& req, Response& res) {
  const std::string name = req.matches[1];
  const std::string path = req.matches[2];
  if (!valid_session_name(name))
    return send_error(res, 400, "bad_name", "not a session name (YYYYmmddTHHMMSSZ-xxxxxx)");
  if (!valid_file_path(path))
    return send_error(res, 400, "bad_path", "not a file path of a session");
  auto s = store_.load(name);
  if (!s) return send_error(res, 404, "no_session", "no complete session " + name);
  const FileEntry* entry = s->find_file(path);
  // Only what the manifest lists is served: never the WAL, the ack record or anything else.
  if (!entry) return send_error(res, 404, "no_file", path + " is not listed in the manifest");
  std::shared_ptr<OpenFile> file = store_.open_file(name, path);
  if (!file) {
    if (errno == ELOOP || errno == ENOTDIR || errno == EACCES)
      return send_error(res, 403, "forbidden", path + " is not a regular file inside the session");
    return send_error(res, 404, "no_file", path + ": " + std::strerror(errno));
  }
  const uint64_t size = file->size();
  res.set_header("Accept-Ranges", "bytes");
  res.set_header("ETag", quoted(entry->sha256));  // the content hash: sessions never change
  res.set_header("X-Poolcap-Sha256", entry->sha256);
  ByteRange r{0, size};
  switch (parse_range(req.get_header_value("Range"), size, r)) {
    case RangeResult::unsatisfiable:
      res.status = 416;
      res.set_header("Content-Range", "bytes */" + std::to_string(size));
      return;
    case RangeResult::ok:
      res.status = 206;
      res.set_header("Content-Range", "bytes " + std::to_string(r.first) + "-" +
                                           std::to_string(r.first + r.length - 1) + "/" +
                                           std::to_string(size));
      break;
    case RangeResult::none:
      res.status = 200;
      break;
  }
  if (r.length == 0) {  // an empty file: cpp-httplib sends Content-Length: 0 by itself
    res.set_header("Content-Type", "application/octet-stream");
    return;
  }
  auto buffer = std::make_shared<std::vector<char>>(std::min<uint64_t>(kChunk, r.length));
  const uint64_t base = r.first;
  res.set_content_provider(
      size_t(r.length), "application/octet-stream",
      [file, buffer, base](size_t offset, size_t length, httplib::DataSink& sink) {
        size_t want = std::min(length, buffer->size());
        ssize_t n;
        do {
          n = ::pread(file->fd(), buffer->data(), want, off_t(base + offset));
        } while (n < 0 && errno == EINTR);
        if (n <= 0) return false;  // the file shrank or failed: cut the response, never pad it
        return sink.write(buffer->data(), size_t(n));
      });
}

void SyncServer::handle_ack(const Request& req, Response& res) {
  const std::string name = req.matches[1];
  if (!valid_session_name(name))
    return send_error(res, 400, "bad_name", "not a session name (YYYYmmddTHHMMSSZ-xxxxxx)");
  json body = json::parse(req.body, nullptr, false);
  if (!body.is_object() || !body.contains("manifest_sha256") || !body["manifest_sha256"].is_string() ||
      !valid_sha256_hex(body["manifest_sha256"].get<std::string>()))
    return send_error(res, 400, "bad_body",
                      "expected {\"manifest_sha256\": <64 hex digits of the manifest you verified>}");
  AckRecord rec;
  switch (store_.acknowledge(name, body["manifest_sha256"], req.remote_addr, &rec)) {
    case AckStatus::unknown_session:
      return send_error(res, 404, "no_session", "no complete session " + name);
    case AckStatus::manifest_mismatch:
      return send_error(res, 409, "manifest_mismatch",
                        "the manifest on the device is not the one you verified; fetch it again");
    case AckStatus::io_error:
      return send_error(res, 500, "io_error", "cannot write the acknowledgement record");
    case AckStatus::ok:
      break;
  }
  retention_.poke();  // space may be needed right now
  send_json(res, json{{"name", name}, {"acknowledged", true}, {"acked_utc", rec.acked_utc}});
}

}  // namespace poolcap::syncd
