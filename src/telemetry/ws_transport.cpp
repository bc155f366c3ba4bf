// Built as C++17 (websocketpp 0.8.2 is not C++20 code): see ws_transport.hpp.
#define ASIO_STANDALONE
#include "ws_transport.hpp"

#include <algorithm>
#include <atomic>
#include <map>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

namespace autopilot::telemetry::ws {

using Server = websocketpp::server<websocketpp::config::asio>;

struct Transport::Impl {
  Server server;
  Handlers handlers;
  std::string subprotocol;
  int tick_ms = 10;
  int port = 0;
  std::atomic<bool> stopping{false};
  ConnectionId next_id = 1;
  std::map<ConnectionId, websocketpp::connection_hdl> connections;
  std::map<websocketpp::connection_hdl, ConnectionId, std::owner_less<websocketpp::connection_hdl>>
      ids;

  ConnectionId IdOf(websocketpp::connection_hdl h) const {
    const auto it = ids.find(h);
    return it == ids.end() ? 0 : it->second;
  }

  void Tick() {
    if (stopping.load()) return;
    if (handlers.tick) handlers.tick();
    server.set_timer(tick_ms, [this](const websocketpp::lib::error_code& ec) {
      if (!ec) Tick();
    });
  }
};

Transport::Transport() : impl_(std::make_unique<Impl>()) {}

Transport::~Transport() { Stop(); }

std::string Transport::Listen(const std::string& bind, int port, const std::string& subprotocol,
                              Handlers handlers, int tick_ms) {
  Impl& m = *impl_;
  m.handlers = std::move(handlers);
  m.subprotocol = subprotocol;
  m.tick_ms = std::max(1, tick_ms);
  m.server.clear_access_channels(websocketpp::log::alevel::all);
  m.server.clear_error_channels(websocketpp::log::elevel::all);
  websocketpp::lib::error_code ec;
  m.server.init_asio(ec);
  if (ec) return "websocket: " + ec.message();
  m.server.set_reuse_addr(true);
  m.server.set_validate_handler([&m](websocketpp::connection_hdl h) {
    auto con = m.server.get_con_from_hdl(h);
    for (const std::string& p : con->get_requested_subprotocols()) {
      if (p == m.subprotocol) {
        con->select_subprotocol(p);
        return true;
      }
    }
    return false;  // 400: not a client of this protocol
  });
  m.server.set_open_handler([&m](websocketpp::connection_hdl h) {
    const ConnectionId id = m.next_id++;
    m.connections[id] = h;
    m.ids[h] = id;
    if (m.handlers.open) m.handlers.open(id);
  });
  m.server.set_close_handler([&m](websocketpp::connection_hdl h) {
    const ConnectionId id = m.IdOf(h);
    if (id == 0) return;
    m.connections.erase(id);
    m.ids.erase(h);
    if (m.handlers.close) m.handlers.close(id);
  });
  m.server.set_fail_handler([](websocketpp::connection_hdl) {});
  m.server.set_http_handler([&m](websocketpp::connection_hdl h) {
    auto con = m.server.get_con_from_hdl(h);
    HttpResponse r;
    r.body = "not found\n";
    if (m.handlers.http) {
      HttpRequest q;
      q.method = con->get_request().get_method();
      q.path = con->get_resource();
      q.body = con->get_request_body();
      q.authorization = con->get_request_header("Authorization");
      r = m.handlers.http(q);
    }
    con->set_status(static_cast<websocketpp::http::status_code::value>(r.status));
    con->replace_header("Content-Type", r.content_type);
    con->replace_header("Cache-Control", "no-store");
    con->set_body(r.body);
  });
  m.server.set_message_handler([&m](websocketpp::connection_hdl h, Server::message_ptr msg) {
    const ConnectionId id = m.IdOf(h);
    if (id == 0 || !m.handlers.message) return;
    m.handlers.message(id, msg->get_payload(),
                       msg->get_opcode() == websocketpp::frame::opcode::binary);
  });
  asio::error_code aec;
  const asio::ip::address address = asio::ip::make_address(bind, aec);
  if (aec) return "websocket: bad bind address '" + bind + "': " + aec.message();
  m.server.listen(asio::ip::tcp::endpoint(address, static_cast<unsigned short>(port)), ec);
  if (ec) return "websocket: cannot listen on " + bind + ":" + std::to_string(port) + ": " +
                 ec.message();
  m.server.start_accept(ec);
  if (ec) return "websocket: " + ec.message();
  const auto endpoint = m.server.get_local_endpoint(aec);
  if (aec) return "websocket: " + aec.message();
  m.port = endpoint.port();
  m.Tick();
  return "";
}

void Transport::Run() {
  try {
    impl_->server.run();
  } catch (const std::exception&) {
    // A transport error ends serving; the robot goes on without its viewers.
  }
}

void Transport::Stop() {
  Impl& m = *impl_;
  if (m.stopping.exchange(true)) return;
  m.server.stop();  // io_context::stop: thread-safe
}

int Transport::port() const { return impl_->port; }

bool Transport::Send(ConnectionId id, const void* data, std::size_t size, bool binary) {
  Impl& m = *impl_;
  const auto it = m.connections.find(id);
  if (it == m.connections.end()) return false;
  websocketpp::lib::error_code ec;
  m.server.send(it->second, data, size,
                binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text, ec);
  return !ec;
}

std::size_t Transport::Buffered(ConnectionId id) {
  Impl& m = *impl_;
  const auto it = m.connections.find(id);
  if (it == m.connections.end()) return 0;
  websocketpp::lib::error_code ec;
  auto con = m.server.get_con_from_hdl(it->second, ec);
  return ec ? 0 : con->get_buffered_amount();
}

}  // namespace autopilot::telemetry::ws
