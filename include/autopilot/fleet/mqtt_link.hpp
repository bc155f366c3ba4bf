#pragma once
// The robot's MQTT client (libmosquitto, MQTT 3.1.1) on a thread of its own, so that the network
// never touches a fixed-rate task: Publish() only queues into a bounded outbox (the oldest
// message dropped and counted when it is full, so a broker outage carries the newest state), and
// Take() hands over what arrived. The thread connects, subscribes, sends the outbox and
// reconnects with exponential back-off; the last will is set at each connect.
// Security: TLS with a CA file (and a client certificate) unless `insecure`; without a CA the
// link is refused at Start() unless insecure = true. Credentials: a file (mode 0600, see
// core::ReadPrivateFile) holding "username" and "password" on two lines.
// Thread-safety: every public method may be called from any thread.

#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "autopilot/core/status.hpp"

struct mosquitto;
struct mosquitto_message;

namespace autopilot::fleet {

struct MqttOptions {
  std::string host = "127.0.0.1";
  int port = 8883;
  std::string client_id;         // "" = the library's random one
  std::string ca_file;           // TLS: the broker's CA
  std::string cert_file;         // TLS client certificate ("" = none)
  std::string key_file;          // its key
  std::string credentials_file;  // "username\npassword", mode 0600 ("" = none)
  bool insecure = false;         // allow a broker without TLS
  int keepalive_s = 15;
  double reconnect_min_s = 0.5;
  double reconnect_max_s = 8.0;
  std::size_t outbox_messages = 256;
  std::vector<std::string> subscriptions;  // QoS 1
  std::string will_topic;                  // "" = no last will
  std::string will_payload;
  bool will_retain = true;
};

struct MqttMessage {
  std::string topic;
  std::string payload;
  int qos = 0;
  bool retain = false;
};

struct MqttCounters {
  std::int64_t connects = 0;          // sessions established (CONNACK accepted)
  std::int64_t connect_failures = 0;  // TCP, TLS or CONNACK refusals
  std::int64_t disconnects = 0;       // sessions lost
  std::int64_t published = 0;         // handed to the library while connected
  std::int64_t dropped = 0;           // pushed out of the full outbox
  std::int64_t received = 0;
  std::int64_t inbox_dropped = 0;     // arrived while the inbox was full
  std::string last_error;             // "connection refused: not authorised", "" = none
};

class MqttLink {
 public:
  static core::StatusOr<std::unique_ptr<MqttLink>> Start(const MqttOptions& options);
  ~MqttLink();  // publishes nothing more, disconnects cleanly, joins the thread

  // Queues a message; never waits for the network. False when it pushed an older one out.
  bool Publish(MqttMessage message);
  // Messages received since the last call, oldest first.
  std::vector<MqttMessage> Take();
  // Sends `last` (e.g. connection OFFLINE) and disconnects, waiting at most `timeout_s`; the
  // thread then stops. For a graceful stop, before the destructor.
  void Close(const MqttMessage& last, double timeout_s);

  bool connected() const { return connected_.load(); }
  MqttCounters counters() const;

 private:
  explicit MqttLink(MqttOptions options);
  void Run();
  bool Connect();
  void Drain();
  static void OnConnect(struct mosquitto* m, void* self, int rc);
  static void OnDisconnect(struct mosquitto* m, void* self, int rc);
  static void OnMessage(struct mosquitto* m, void* self, const struct mosquitto_message* msg);

  MqttOptions options_;
  std::string username_, password_;
  struct mosquitto* mosq_ = nullptr;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> connected_{false};
  bool session_ = false;  // the thread's view: a TCP session is up (CONNACK or not)
  bool connack_ = false;  // the broker answered this session's CONNECT
  mutable std::mutex mu_;
  std::deque<MqttMessage> outbox_;
  std::deque<MqttMessage> inbox_;
  MqttCounters counters_;
  std::optional<MqttMessage> closing_;
  double close_timeout_s_ = 0.0;
  std::atomic<bool> closed_{false};
};

}  // namespace autopilot::fleet
