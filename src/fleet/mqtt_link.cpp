#include "autopilot/fleet/mqtt_link.hpp"

#include <mosquitto.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <mutex>
#include <optional>

#include "autopilot/core/private_file.hpp"

namespace autopilot::fleet {
namespace {

constexpr std::size_t kInboxMessages = 256;
constexpr int kLoopTimeoutMs = 20;

using Clock = std::chrono::steady_clock;

std::once_flag lib_once;

std::chrono::nanoseconds Seconds(double s) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(s));
}

}  // namespace

core::StatusOr<std::unique_ptr<MqttLink>> MqttLink::Start(const MqttOptions& options) {
  if (options.host.empty()) return core::InvalidArgumentError("fleet: no broker host");
  if (options.port <= 0 || options.port > 65535)
    return core::InvalidArgumentError("fleet: broker port " + std::to_string(options.port));
  if (options.ca_file.empty() && !options.insecure) {
    return core::FailedPreconditionError(
        "fleet: no TLS (fleet.ca_file) to the broker; a broker without TLS needs "
        "fleet.insecure = true");
  }
  if (options.cert_file.empty() != options.key_file.empty())
    return core::InvalidArgumentError("fleet: a client certificate needs its key, and a key its certificate");
  if (!(options.reconnect_min_s > 0 && options.reconnect_min_s <= options.reconnect_max_s))
    return core::InvalidArgumentError("fleet: reconnect back-off must be 0 < min <= max");
  std::unique_ptr<MqttLink> link(new MqttLink(options));
  if (!options.credentials_file.empty()) {
    auto text = core::ReadPrivateFile(options.credentials_file, "fleet credentials file", 4096);
    if (!text.ok()) return text.status();
    const std::size_t nl = text->find('\n');
    link->username_ = text->substr(0, nl);
    link->password_ = nl == std::string::npos ? "" : text->substr(nl + 1);
    while (!link->password_.empty() &&
           (link->password_.back() == '\n' || link->password_.back() == '\r')) {
      link->password_.pop_back();
    }
    if (link->username_.empty()) {
      return core::InvalidArgumentError("fleet credentials file " + options.credentials_file +
                                        ": the first line is the username");
    }
  }
  std::call_once(lib_once, [] { mosquitto_lib_init(); });
  link->mosq_ = mosquitto_new(options.client_id.empty() ? nullptr : options.client_id.c_str(),
                              true, link.get());
  if (link->mosq_ == nullptr) return core::UnavailableError("fleet: mosquitto_new failed");
  mosquitto_int_option(link->mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
  mosquitto_connect_callback_set(link->mosq_, &MqttLink::OnConnect);
  mosquitto_disconnect_callback_set(link->mosq_, &MqttLink::OnDisconnect);
  mosquitto_message_callback_set(link->mosq_, &MqttLink::OnMessage);
  mosquitto_log_callback_set(link->mosq_, [](struct mosquitto*, void* self, int level,
                                             const char* text) {
    if ((level & MOSQ_LOG_ERR) == 0 || text == nullptr) return;
    auto* l = static_cast<MqttLink*>(self);
    std::lock_guard<std::mutex> lock(l->mu_);
    l->counters_.last_error = text;
  });
  if (!options.ca_file.empty()) {
    const int rc = mosquitto_tls_set(
        link->mosq_, options.ca_file.c_str(), nullptr,
        options.cert_file.empty() ? nullptr : options.cert_file.c_str(),
        options.key_file.empty() ? nullptr : options.key_file.c_str(), nullptr);
    if (rc != MOSQ_ERR_SUCCESS) {
      return core::InvalidArgumentError("fleet: TLS files (fleet.ca_file, cert_file, key_file): " +
                                        std::string(mosquitto_strerror(rc)));
    }
    mosquitto_tls_opts_set(link->mosq_, 1, "tlsv1.2", nullptr);
  }
  if (!link->username_.empty()) {
    mosquitto_username_pw_set(link->mosq_, link->username_.c_str(),
                              link->password_.empty() ? nullptr : link->password_.c_str());
  }
  if (!options.will_topic.empty()) {
    mosquitto_will_set(link->mosq_, options.will_topic.c_str(),
                       static_cast<int>(options.will_payload.size()),
                       options.will_payload.data(), 1, options.will_retain);
  }
  link->thread_ = std::thread([l = link.get()] { l->Run(); });
  return link;
}

MqttLink::MqttLink(MqttOptions options) : options_(std::move(options)) {}

MqttLink::~MqttLink() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (mosq_ != nullptr) mosquitto_destroy(mosq_);
}

bool MqttLink::Publish(MqttMessage message) {
  std::lock_guard<std::mutex> lock(mu_);
  bool kept = true;
  while (outbox_.size() >= std::max<std::size_t>(1, options_.outbox_messages)) {
    outbox_.pop_front();
    ++counters_.dropped;
    kept = false;
  }
  outbox_.push_back(std::move(message));
  return kept;
}

std::vector<MqttMessage> MqttLink::Take() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<MqttMessage> out(std::make_move_iterator(inbox_.begin()),
                               std::make_move_iterator(inbox_.end()));
  inbox_.clear();
  return out;
}

MqttCounters MqttLink::counters() const {
  std::lock_guard<std::mutex> lock(mu_);
  return counters_;
}

void MqttLink::Close(const MqttMessage& last, double timeout_s) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closing_ = last;
    close_timeout_s_ = timeout_s;
  }
  const auto until = Clock::now() + Seconds(timeout_s + 0.5);
  while (!closed_.load() && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  stop_ = true;
}

void MqttLink::OnConnect(struct mosquitto* m, void* self, int rc) {
  auto* l = static_cast<MqttLink*>(self);
  l->connack_ = true;
  if (rc != 0) {
    std::lock_guard<std::mutex> lock(l->mu_);
    ++l->counters_.connect_failures;
    l->counters_.last_error = std::string("connection refused: ") + mosquitto_connack_string(rc);
    return;
  }
  for (const std::string& topic : l->options_.subscriptions)
    mosquitto_subscribe(m, nullptr, topic.c_str(), 1);
  {
    std::lock_guard<std::mutex> lock(l->mu_);
    ++l->counters_.connects;
    l->counters_.last_error.clear();
  }
  l->connected_ = true;
}

void MqttLink::OnDisconnect(struct mosquitto*, void* self, int rc) {
  auto* l = static_cast<MqttLink*>(self);
  // rc 0: our own DISCONNECT (a clean stop), not a session lost.
  if (l->connected_.exchange(false) && rc != 0) {
    std::lock_guard<std::mutex> lock(l->mu_);
    ++l->counters_.disconnects;
  }
}

void MqttLink::OnMessage(struct mosquitto*, void* self, const struct mosquitto_message* msg) {
  auto* l = static_cast<MqttLink*>(self);
  std::lock_guard<std::mutex> lock(l->mu_);
  ++l->counters_.received;
  if (l->inbox_.size() >= kInboxMessages) {
    ++l->counters_.inbox_dropped;
    return;
  }
  MqttMessage m;
  m.topic = msg->topic != nullptr ? msg->topic : "";
  if (msg->payload != nullptr && msg->payloadlen > 0)
    m.payload.assign(static_cast<const char*>(msg->payload), static_cast<std::size_t>(msg->payloadlen));
  m.qos = msg->qos;
  m.retain = msg->retain;
  l->inbox_.push_back(std::move(m));
}

bool MqttLink::Connect() {
  connack_ = false;
  const int rc = mosquitto_connect(mosq_, options_.host.c_str(), options_.port,
                                   options_.keepalive_s);
  if (rc == MOSQ_ERR_SUCCESS) return true;
  std::lock_guard<std::mutex> lock(mu_);
  ++counters_.connect_failures;
  counters_.last_error = std::string("cannot connect to ") + options_.host + ":" +
                         std::to_string(options_.port) + ": " +
                         (rc == MOSQ_ERR_ERRNO ? std::strerror(errno) : mosquitto_strerror(rc));
  return false;
}

void MqttLink::Drain() {
  std::deque<MqttMessage> batch;
  {
    std::lock_guard<std::mutex> lock(mu_);
    batch.swap(outbox_);
  }
  while (!batch.empty()) {
    const MqttMessage& m = batch.front();
    const int rc = mosquitto_publish(mosq_, nullptr, m.topic.c_str(),
                                     static_cast<int>(m.payload.size()), m.payload.data(), m.qos,
                                     m.retain);
    if (rc == MOSQ_ERR_NO_CONN || rc == MOSQ_ERR_CONN_LOST) break;  // kept for the next session
    std::lock_guard<std::mutex> lock(mu_);
    if (rc == MOSQ_ERR_SUCCESS) {
      ++counters_.published;
    } else {  // this message can never go (a bad topic, too large): dropped, said why
      ++counters_.dropped;
      counters_.last_error = "cannot publish on " + m.topic + ": " + mosquitto_strerror(rc);
    }
    batch.pop_front();
  }
  if (!batch.empty()) {
    std::lock_guard<std::mutex> lock(mu_);
    // Older than anything queued meanwhile: they go first, within the outbox's bound.
    while (!batch.empty()) {
      if (outbox_.size() >= std::max<std::size_t>(1, options_.outbox_messages)) {
        ++counters_.dropped;
      } else {
        outbox_.push_front(std::move(batch.back()));
      }
      batch.pop_back();
    }
  }
}

void MqttLink::Run() {
  auto backoff = Seconds(options_.reconnect_min_s);
  auto next_try = Clock::now();
  std::optional<Clock::time_point> closing_until;
  while (!stop_.load()) {
    std::optional<MqttMessage> closing;
    {
      std::lock_guard<std::mutex> lock(mu_);
      closing = closing_;
    }
    if (closing && !closing_until) closing_until = Clock::now() + Seconds(close_timeout_s_);
    if (closing_until && Clock::now() >= *closing_until) break;
    if (!session_) {
      if (closing && !connected_) break;
      const auto now = Clock::now();
      if (now < next_try) {
        std::this_thread::sleep_for(
            std::min<Clock::duration>(next_try - now, std::chrono::milliseconds(50)));
        continue;
      }
      if (!Connect()) {
        next_try = Clock::now() + backoff;
        backoff = std::min(backoff * 2, Seconds(options_.reconnect_max_s));
        continue;
      }
      session_ = true;
    }
    const int rc = mosquitto_loop(mosq_, kLoopTimeoutMs, 1);
    if (rc != MOSQ_ERR_SUCCESS) {
      if (connected_.exchange(false)) {
        std::lock_guard<std::mutex> lock(mu_);
        ++counters_.disconnects;
      } else if (!connack_) {
        // TCP up, then TLS or the broker ended it before answering (the log says why).
        std::lock_guard<std::mutex> lock(mu_);
        ++counters_.connect_failures;
        if (counters_.last_error.empty())
          counters_.last_error = std::string("session lost before CONNACK: ") + mosquitto_strerror(rc);
      }
      mosquitto_disconnect(mosq_);
      session_ = false;
      next_try = Clock::now() + backoff;
      backoff = std::min(backoff * 2, Seconds(options_.reconnect_max_s));
      continue;
    }
    if (!connected_) continue;
    backoff = Seconds(options_.reconnect_min_s);
    if (closing) {
      // The last word only (what is still queued is older than it), written out before the
      // DISCONNECT, and the DISCONNECT written before the socket closes: else the broker
      // would publish the last will after it.
      mosquitto_publish(mosq_, nullptr, closing->topic.c_str(),
                        static_cast<int>(closing->payload.size()), closing->payload.data(),
                        closing->qos, closing->retain);
      const auto flush = [this](std::chrono::milliseconds limit) {
        const auto until = Clock::now() + limit;
        while (Clock::now() < until && mosquitto_want_write(mosq_))
          mosquitto_loop(mosq_, kLoopTimeoutMs, 1);
      };
      flush(std::chrono::milliseconds(500));
      mosquitto_disconnect(mosq_);
      flush(std::chrono::milliseconds(200));
      mosquitto_loop(mosq_, kLoopTimeoutMs, 1);
      connected_ = false;
      break;
    }
    Drain();
  }
  if (session_ && connected_) {
    mosquitto_disconnect(mosq_);
    mosquitto_loop(mosq_, kLoopTimeoutMs, 1);
  }
  connected_ = false;
  closed_ = true;
}

}  // namespace autopilot::fleet
