#pragma once
// A Foxglove WebSocket server (subprotocol foxglove.websocket.v1, websocketpp on standalone
// asio) in the autopilot: Foxglove, Lichtblick and any client of that protocol connect to
// ws://bind:port and see every logged LCM channel as JSON (schema = the LCM type's JSON Schema,
// LcmTypes) and the robot in Foxglove's well-known schemas (FoxgloveView: /gnss, /estimate, /tf,
// /scan, /costmap, /route, /local_path, /robot, /log), and camera images as
// foxglove.CompressedImage when the start-up hands it image sources (the frames are not LCM
// messages: the server asks a source for its newest frame, on its own thread, only while a
// client is subscribed and at most image_rate_hz, so an unwatched camera costs nothing).
//
// The telemetry task hands it each encoded event (Offer: a copy into a bounded queue under a
// short lock; when the queue is full the oldest event is dropped and counted), so a fixed-rate
// task never waits on the network. The server's own thread decodes, throttles per client and
// topic (max_rate_hz) and sends; a client whose socket has more than client_buffer_kib unsent
// loses messages (counted) instead of growing the process or slowing anyone else. A new
// subscriber gets the topic's newest message at once; while nobody is connected only the
// latched channels are kept, so an idle server costs next to nothing.
//
// Thread safety: Offer() and counters() from any thread; Start/destructor from one.
// Clients may publish (clientPublish, JSON) when Start() is given an input: the operator's
// e-stop and signed commands go through it to the same channels and checks as over LCM.
//
// Edges: Start() fails with a readable message when the address cannot be bound; a client
// message that is not JSON, an unknown op, a subscription to an unknown channel or a reused
// subscription id get a status message (warning or error) and are otherwise ignored.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/telemetry/foxglove_view.hpp"

namespace autopilot::telemetry {

struct FoxgloveServerOptions {
  bool enabled = false;
  std::string bind = "127.0.0.1";  // "0.0.0.0" to serve other hosts
  int port = 8765;                 // 0: any free port (port() says which)
  double max_rate_hz = 20.0;       // per client and topic; 0 = every message
  int client_buffer_kib = 4096;    // unsent bytes a client may have before it loses messages
  int queue_events = 8192;         // events waiting for the server thread
  double image_rate_hz = 2.0;      // camera images per topic; 0 = none
  core::Status Validate() const;
};

struct FoxgloveServerCounters {
  std::int64_t offered = 0;         // events handed over by telemetry
  std::int64_t queue_dropped = 0;   // lost because the server thread fell behind
  std::int64_t sent = 0;            // messages sent to clients
  std::int64_t client_dropped = 0;  // not sent: the client's buffer was full
  std::int64_t throttled = 0;       // not sent: above max_rate_hz for that client and topic
  std::int64_t connections = 0;     // clients connected since start
  std::int64_t clients = 0;         // connected now
  std::int64_t client_messages = 0;  // published by clients and taken
  std::int64_t client_refused = 0;   // published by clients and refused (malformed, refused)
  std::int64_t images = 0;           // camera images taken from the sources
};

// An LCM channel to advertise.
struct FoxgloveChannel {
  std::string name;
  std::string type;      // e.g. "autopilot.scan_t"
  bool latched = false;  // published now and then (a route): kept for viewers that come later
};

// What a client publishes (capability clientPublish, JSON): the topic it advertised and the
// decoded message. Returns "" when taken, else why not (sent back to the client as a status).
// Called on the server thread.
using FoxgloveClientInput =
    std::function<std::string(const std::string& topic, const Json::Value& message)>;

// Plain HTTP on the server's port (a web page beside the WebSocket), on the server thread.
struct WebRequest {
  std::string method;  // "GET", "POST"
  std::string path;    // with the query
  std::string body;
  std::string authorization;  // the Authorization header
};
struct WebResponse {
  int status = 404;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
};

// An encoded camera image.
struct FoxgloveImage {
  core::TimeUs time_us = 0;  // exposure
  std::string format;        // "jpeg", "png"
  std::vector<std::uint8_t> data;
};
// A camera topic (foxglove.CompressedImage): `latest(after_us)` gives the newest image taken
// after `after_us`, or nullopt when there is none; called on the server thread.
struct FoxgloveImageSource {
  std::string topic;     // "/camera/image"
  std::string frame_id;  // "camera_optical"
  std::function<std::optional<FoxgloveImage>(core::TimeUs after_us)> latest;
};

struct FoxgloveServerHooks {
  FoxgloveClientInput input;                          // null: clients may not publish
  std::function<WebResponse(const WebRequest&)> web;  // null: HTTP requests get 404
  std::vector<FoxgloveImageSource> images;            // camera topics
};

class FoxgloveServer {
 public:
  static core::StatusOr<std::unique_ptr<FoxgloveServer>> Start(
      const FoxgloveServerOptions& options, const std::vector<FoxgloveChannel>& channels,
      const FoxgloveView::Options& view = {}, FoxgloveServerHooks hooks = {});
  ~FoxgloveServer();
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  // One encoded LCM event (fingerprint first), stamped `time_us`.
  void Offer(const std::string& channel, core::TimeUs time_us,
             const std::vector<std::uint8_t>& data);
  int port() const;
  std::string url() const;  // ws://bind:port
  FoxgloveServerCounters counters() const;

  class Impl;

 private:
  explicit FoxgloveServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::telemetry
