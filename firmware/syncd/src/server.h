// The sync HTTP API (firmware/docs/sync-api.yaml) over a Store.
#pragma once

#include <memory>
#include <string>

#include <httplib.h>

#include "options.h"
#include "retention.h"
#include "store.h"
#include "token.h"

namespace poolcap::syncd {

class SyncServer {
 public:
  SyncServer(const Options& opts, Store& store, TokenFile& token, Retention& retention,
             std::string tls_fingerprint);
  ~SyncServer();

  // Binds the listening socket; false with a message on error. Port 0 picks a free one.
  bool bind(std::string& error);
  int port() const { return port_; }
  // Serves until stop(); returns false if the server failed.
  bool serve();
  void stop();

 private:
  void install_routes();
  httplib::Server::HandlerResponse pre_route(const httplib::Request& req, httplib::Response& res);
  void on_error(const httplib::Request& req, httplib::Response& res);
  // True when the request carries the sync token; otherwise writes the 401.
  bool authorized(const httplib::Request& req, httplib::Response& res);
  void handle_status(const httplib::Request& req, httplib::Response& res);
  void handle_list(const httplib::Request& req, httplib::Response& res);
  void handle_session(const httplib::Request& req, httplib::Response& res);
  void handle_manifest(const httplib::Request& req, httplib::Response& res);
  void handle_file(const httplib::Request& req, httplib::Response& res);
  void handle_ack(const httplib::Request& req, httplib::Response& res);

  nlohmann::json summary(const Session& s);

  const Options& opts_;
  Store& store_;
  TokenFile& token_;
  Retention& retention_;
  std::string fingerprint_;
  std::string device_name_;
  std::unique_ptr<httplib::Server> http_;
  int port_ = 0;
};

}  // namespace poolcap::syncd
