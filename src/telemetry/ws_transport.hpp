#pragma once
// The WebSocket transport of the Foxglove server: websocketpp (standalone asio) behind an
// interface of standard types only. websocketpp 0.8.2 (Debian 12) does not compile as C++20, so
// ws_transport.cpp alone is built as C++17 and this header must stay C++17.
//
// Thread safety: Listen, then Run on the server thread; Stop from any thread; Send, Buffered and
// Close only from the handlers (the server thread).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace autopilot::telemetry::ws {

using ConnectionId = std::uint64_t;

// A plain HTTP request on the same port (not a WebSocket upgrade).
struct HttpRequest {
  std::string method;  // "GET", "POST", ...
  std::string path;    // the resource, query included ("/api/site?x=1")
  std::string body;
  std::string authorization;  // the Authorization header, "" when absent
};
struct HttpResponse {
  int status = 404;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
};

struct Handlers {
  std::function<void(ConnectionId)> open;
  std::function<void(ConnectionId)> close;
  std::function<void(ConnectionId, const std::string& payload, bool binary)> message;
  std::function<void()> tick;  // every tick_ms on the server thread
  std::function<HttpResponse(const HttpRequest&)> http;  // null: every HTTP request is a 404
};

class Transport {
 public:
  Transport();
  ~Transport();
  // Binds bind:port (0 = any free port) and accepts clients that ask for `subprotocol`; "" on
  // success, else why not.
  std::string Listen(const std::string& bind, int port, const std::string& subprotocol,
                     Handlers handlers, int tick_ms);
  void Run();   // serves until Stop()
  void Stop();  // any thread; Run() returns soon after
  int port() const;

  bool Send(ConnectionId id, const void* data, std::size_t size, bool binary);
  std::size_t Buffered(ConnectionId id);  // bytes queued to the client, not yet sent

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace autopilot::telemetry::ws
