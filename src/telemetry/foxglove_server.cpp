#include "autopilot/telemetry/foxglove_server.hpp"

#include <json/reader.h>
#include <json/writer.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "autopilot/core/pi_mutex.hpp"
#include "autopilot/telemetry/lcm_types.hpp"
#include "ws_transport.hpp"

namespace autopilot::telemetry {

core::Status FoxgloveServerOptions::Validate() const {
  if (port < 0 || port > 65535) return core::InvalidArgumentError("foxglove.port: 0..65535");
  if (max_rate_hz < 0.0) return core::InvalidArgumentError("foxglove.max_rate_hz: >= 0");
  if (client_buffer_kib < 1) return core::InvalidArgumentError("foxglove.client_buffer_kib: >= 1");
  if (queue_events < 1) return core::InvalidArgumentError("foxglove queue: >= 1 event");
  if (image_rate_hz < 0.0) return core::InvalidArgumentError("foxglove.image_rate_hz: >= 0");
  return core::Status::Ok();
}

namespace {

constexpr const char* kSubprotocol = "foxglove.websocket.v1";

struct Event {
  std::string channel;
  core::TimeUs time_us = 0;
  std::vector<std::uint8_t> data;
};

struct Topic {
  std::uint32_t id = 0;
  std::string name;
  std::string schema_name;
  std::string schema;  // JSON Schema text
  // The newest message, sent to a new subscriber at once (a route is published once per
  // route: a viewer that connects later still sees it).
  std::string last;
  core::TimeUs last_us = -1;
};

struct ImageFeed {
  FoxgloveImageSource source;
  std::uint32_t channel = 0;
  core::TimeUs last_us = -1;  // the newest image taken
  std::chrono::steady_clock::time_point next_poll{};
};

struct Client {
  std::map<std::uint32_t, std::string> published_topics;          // client channel id -> topic
  std::map<std::uint32_t, std::uint32_t> subscription_of_channel;  // channel id -> subscription
  std::map<std::uint32_t, std::int64_t> last_sent_us;               // channel id -> event time
};

}  // namespace

class FoxgloveServer::Impl {
 public:
  FoxgloveServerOptions options;
  FoxgloveView view;
  FoxgloveClientInput input;
  std::vector<ImageFeed> images;
  ws::Transport transport;
  std::thread thread;

  // Written by Offer (any thread), drained by the server thread.
  core::PiMutex queue_mutex;
  std::deque<Event> queue;
  std::int64_t offered = 0;
  std::int64_t queue_dropped = 0;
  std::atomic<int> connected{0};  // clients now: Offer skips the copy when there are none
  std::set<std::string> latched;  // set at Start, read-only after

  // Server thread only (counters read under counters_mutex).
  std::vector<Topic> topics;  // advertised
  std::map<std::string, std::uint32_t> topic_id;
  std::map<ws::ConnectionId, Client> clients;
  mutable std::mutex counters_mutex;
  FoxgloveServerCounters counters;
  Json::StreamWriterBuilder json;
  std::vector<std::uint8_t> frame;  // reused message-data buffer

  std::string Json(const Json::Value& v) const { return Json::writeString(json, v); }

  void SendText(ws::ConnectionId c, const Json::Value& v) {
    const std::string s = Json(v);
    transport.Send(c, s.data(), s.size(), false);
  }

  void Status(ws::ConnectionId c, int level, const std::string& message) {
    Json::Value v(Json::objectValue);
    v["op"] = "status";
    v["level"] = level;  // 0 info, 1 warning, 2 error
    v["message"] = message;
    SendText(c, v);
  }

  void OnOpen(ws::ConnectionId c) {
    clients[c];
    connected.store(static_cast<int>(clients.size()));
    {
      std::lock_guard<std::mutex> l(counters_mutex);
      ++counters.connections;
      counters.clients = static_cast<std::int64_t>(clients.size());
    }
    Json::Value info(Json::objectValue);
    info["op"] = "serverInfo";
    info["name"] = "autopilot";
    info["capabilities"] = Json::Value(Json::arrayValue);
    if (input) {
      info["capabilities"].append("clientPublish");
      info["supportedEncodings"].append("json");
    }
    info["metadata"]["max_rate_hz"] = std::to_string(options.max_rate_hz);
    info["sessionId"] = std::to_string(
        std::chrono::duration_cast<std::chrono::milliseconds>(
            std::chrono::system_clock::now().time_since_epoch())
            .count());
    SendText(c, info);
    Json::Value adv(Json::objectValue);
    adv["op"] = "advertise";
    adv["channels"] = Json::Value(Json::arrayValue);
    for (const Topic& t : topics) {
      Json::Value ch(Json::objectValue);
      ch["id"] = t.id;
      ch["topic"] = t.name;
      ch["encoding"] = "json";
      ch["schemaName"] = t.schema_name;
      ch["schema"] = t.schema;
      ch["schemaEncoding"] = "jsonschema";
      adv["channels"].append(ch);
    }
    SendText(c, adv);
  }

  void OnClose(ws::ConnectionId c) {
    clients.erase(c);
    connected.store(static_cast<int>(clients.size()));
    std::lock_guard<std::mutex> l(counters_mutex);
    counters.clients = static_cast<std::int64_t>(clients.size());
  }

  void Refused(ws::ConnectionId c, const std::string& why) {
    Status(c, 2, why);
    std::lock_guard<std::mutex> l(counters_mutex);
    ++counters.client_refused;
  }

  // Client Message Data: 0x01, uint32 client channel id, payload.
  void OnClientData(ws::ConnectionId c, const std::string& payload) {
    if (!input) return Refused(c, "client publishing is not supported by this server");
    if (payload.size() < 5 || static_cast<std::uint8_t>(payload[0]) != 0x01) {
      return Refused(c, "unknown binary message");
    }
    std::uint32_t id = 0;
    for (std::size_t i = 4; i-- > 0;) id = (id << 8) | static_cast<std::uint8_t>(payload[1 + i]);
    const Client& client = clients[c];
    const auto topic = client.published_topics.find(id);
    if (topic == client.published_topics.end()) {
      return Refused(c, "message on client channel " + std::to_string(id) + ", not advertised");
    }
    Json::Value msg;
    std::string errors;
    std::istringstream in(payload.substr(5));
    if (!Json::parseFromStream(Json::CharReaderBuilder(), in, &msg, &errors) || !msg.isObject()) {
      return Refused(c, topic->second + ": not a JSON object: " + errors);
    }
    const std::string why = input(topic->second, msg);
    if (!why.empty()) return Refused(c, topic->second + ": " + why);
    std::lock_guard<std::mutex> l(counters_mutex);
    ++counters.client_messages;
  }

  void OnMessage(ws::ConnectionId c, const std::string& payload, bool binary) {
    if (binary) return OnClientData(c, payload);
    Json::Value msg;
    std::string errors;
    std::istringstream in(payload);
    if (!Json::parseFromStream(Json::CharReaderBuilder(), in, &msg, &errors) || !msg.isObject()) {
      Status(c, 2, "not a JSON object: " + errors);
      return;
    }
    Client& client = clients[c];
    const std::string op = msg["op"].asString();
    if (op == "subscribe") {
      for (const Json::Value& s : msg["subscriptions"]) {
        const std::uint32_t id = s["id"].asUInt();
        const std::uint32_t channel = s["channelId"].asUInt();
        if (channel == 0 || channel > topics.size()) {
          Status(c, 1, "subscribe: no channel " + std::to_string(channel));
          continue;
        }
        bool reused = false;
        for (const auto& [ch, sub] : client.subscription_of_channel) reused |= sub == id;
        if (reused) {
          Status(c, 1, "subscribe: subscription id " + std::to_string(id) + " is in use");
          continue;
        }
        client.subscription_of_channel[channel] = id;
        const Topic& t = topics[channel - 1U];
        if (t.last_us >= 0) SendData(c, id, t.last_us, t.last);
      }
    } else if (op == "unsubscribe") {
      for (const Json::Value& s : msg["subscriptionIds"]) {
        for (auto it = client.subscription_of_channel.begin();
             it != client.subscription_of_channel.end();) {
          it = it->second == s.asUInt() ? client.subscription_of_channel.erase(it) : std::next(it);
        }
      }
    } else if (op == "advertise" && input) {  // Client Advertise
      for (const Json::Value& ch : msg["channels"]) {
        if (ch["encoding"].asString() != "json") {
          Status(c, 2, "advertise: " + ch["topic"].asString() + ": only json is supported");
          continue;
        }
        client.published_topics[ch["id"].asUInt()] = ch["topic"].asString();
      }
    } else if (op == "unadvertise" && input) {
      for (const Json::Value& id : msg["channelIds"]) client.published_topics.erase(id.asUInt());
    } else {
      Status(c, 1, "unsupported op '" + op + "'");
    }
  }

  // Message Data: 0x01, uint32 subscription, uint64 ns, payload (little-endian).
  bool SendData(ws::ConnectionId c, std::uint32_t subscription, core::TimeUs t_us,
                const std::string& text) {
    frame.assign(13 + text.size(), 0);
    frame[0] = 0x01;
    for (int i = 0; i < 4; ++i)
      frame[1 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(subscription >> (8 * i));
    const auto ns = static_cast<std::uint64_t>(std::max<core::TimeUs>(0, t_us)) * 1000U;
    for (int i = 0; i < 8; ++i)
      frame[5 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(ns >> (8 * i));
    std::copy(text.begin(), text.end(), frame.begin() + 13);
    return transport.Send(c, frame.data(), frame.size(), true);
  }

  bool AnySubscriber(std::uint32_t channel) const {
    for (const auto& [c, client] : clients) {
      if (client.subscription_of_channel.count(channel) != 0) return true;
    }
    return false;
  }

  void Deliver(std::uint32_t channel, core::TimeUs t_us, std::string text) {
    Topic& topic = topics[channel - 1U];
    topic.last_us = t_us;
    topic.last = std::move(text);
    const std::string& msg = topic.last;
    const auto min_gap_us =
        options.max_rate_hz > 0.0 ? static_cast<std::int64_t>(1e6 / options.max_rate_hz) : 0;
    std::int64_t sent = 0, dropped = 0, throttled = 0;
    for (auto& [c, client] : clients) {
      const auto sub = client.subscription_of_channel.find(channel);
      if (sub == client.subscription_of_channel.end()) continue;
      const auto last = client.last_sent_us.find(channel);
      if (last != client.last_sent_us.end() && t_us >= last->second &&
          t_us - last->second < min_gap_us) {
        ++throttled;
        continue;
      }
      if (transport.Buffered(c) > static_cast<std::size_t>(options.client_buffer_kib) * 1024U) {
        ++dropped;
        continue;
      }
      if (SendData(c, sub->second, t_us, msg)) ++sent;
      client.last_sent_us[channel] = t_us;
    }
    std::lock_guard<std::mutex> l(counters_mutex);
    counters.sent += sent;
    counters.client_dropped += dropped;
    counters.throttled += throttled;
  }

  void Process(const Event& e) {
    const auto lcm_topic = topic_id.find(e.channel);
    auto decoded = LcmTypes::Project().Decode(e.data);
    if (!decoded.ok()) return;  // not a type we know: nothing to show
    // Every message is kept as its topic's newest (for later subscribers), sent where asked.
    if (lcm_topic != topic_id.end()) Deliver(lcm_topic->second, e.time_us, Json(*decoded));
    for (const FoxgloveMessage& m : view.From(e.channel, *decoded)) {
      const auto t = topic_id.find(m.topic);
      if (t != topic_id.end()) Deliver(t->second, e.time_us, Json(m.message));
    }
  }

  void Tick() {
    std::deque<Event> batch;
    {
      std::lock_guard<core::PiMutex> l(queue_mutex);
      batch.swap(queue);
    }
    for (const Event& e : batch) Process(e);
    PollImages();
  }

  // Each camera topic somebody watches, at most image_rate_hz (wall clock: what a viewer sees).
  void PollImages() {
    if (images.empty() || options.image_rate_hz <= 0.0) return;
    const auto now = std::chrono::steady_clock::now();
    const auto gap = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(1.0 / options.image_rate_hz));
    for (ImageFeed& feed : images) {
      if (now < feed.next_poll || !AnySubscriber(feed.channel)) continue;
      feed.next_poll = now + gap;
      std::optional<FoxgloveImage> image = feed.source.latest(feed.last_us);
      if (!image || image->data.empty()) continue;
      feed.last_us = image->time_us;
      {
        std::lock_guard<std::mutex> l(counters_mutex);
        ++counters.images;
      }
      Deliver(feed.channel, image->time_us,
              Json(FoxgloveView::CompressedImage(image->time_us, feed.source.frame_id,
                                                 image->format, image->data)));
    }
  }
};

FoxgloveServer::FoxgloveServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

FoxgloveServer::~FoxgloveServer() {
  impl_->transport.Stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

core::StatusOr<std::unique_ptr<FoxgloveServer>> FoxgloveServer::Start(
    const FoxgloveServerOptions& options,
    const std::vector<FoxgloveChannel>& channels, const FoxgloveView::Options& view,
    FoxgloveServerHooks hooks) {
  if (auto s = options.Validate(); !s.ok()) return s;
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->view = FoxgloveView(view);
  impl->input = std::move(hooks.input);
  impl->json["indentation"] = "";
  impl->json["emitUTF8"] = true;
  const LcmTypes& types = LcmTypes::Project();
  auto add = [&](const std::string& name, const std::string& schema_name, const Json::Value& s) {
    Topic t;
    t.id = static_cast<std::uint32_t>(impl->topics.size() + 1);
    t.name = name;
    t.schema_name = schema_name;
    t.schema = impl->Json(s);
    impl->topic_id[name] = t.id;
    impl->topics.push_back(std::move(t));
  };
  for (const FoxgloveChannel& c : channels) {
    const LcmStruct* s = types.Find(c.type);
    if (s == nullptr) continue;  // not an LCM type (frames, bytes): not advertised
    add(c.name, c.type, types.JsonSchema(*s));
    if (c.latched) impl->latched.insert(c.name);
  }
  for (const auto& [topic, schema] : FoxgloveView::Topics()) {
    add(topic, schema, FoxgloveView::Schema(schema));
  }
  for (FoxgloveImageSource& source : hooks.images) {
    if (!source.latest || impl->topic_id.count(source.topic) != 0) continue;
    add(source.topic, "foxglove.CompressedImage",
        FoxgloveView::Schema("foxglove.CompressedImage"));
    const std::uint32_t id = impl->topic_id[source.topic];
    impl->images.push_back({std::move(source), id});
  }
  Impl* m = impl.get();
  ws::Handlers h;
  h.open = [m](ws::ConnectionId c) { m->OnOpen(c); };
  h.close = [m](ws::ConnectionId c) { m->OnClose(c); };
  h.message = [m](ws::ConnectionId c, const std::string& p, bool b) { m->OnMessage(c, p, b); };
  h.tick = [m] { m->Tick(); };
  if (hooks.web) {
    h.http = [web = std::move(hooks.web)](const ws::HttpRequest& q) {
      const WebResponse r = web({q.method, q.path, q.body, q.authorization});
      return ws::HttpResponse{r.status, r.content_type, r.body};
    };
  }
  const std::string err = impl->transport.Listen(options.bind, options.port, kSubprotocol, h, 10);
  if (!err.empty()) return core::UnavailableError("foxglove server: " + err);
  impl->thread = std::thread([m] { m->transport.Run(); });
  return std::unique_ptr<FoxgloveServer>(new FoxgloveServer(std::move(impl)));
}

void FoxgloveServer::Offer(const std::string& channel, core::TimeUs time_us,
                           const std::vector<std::uint8_t>& data) {
  if (impl_->connected.load(std::memory_order_relaxed) == 0 &&
      impl_->latched.count(channel) == 0) {
    return;  // nobody to show it to, and not one to keep
  }
  Event e{channel, time_us, data};  // the copy outside the lock
  std::lock_guard<core::PiMutex> l(impl_->queue_mutex);
  ++impl_->offered;
  if (impl_->queue.size() >= static_cast<std::size_t>(impl_->options.queue_events)) {
    impl_->queue.pop_front();
    ++impl_->queue_dropped;
  }
  impl_->queue.push_back(std::move(e));
}

int FoxgloveServer::port() const { return impl_->transport.port(); }

std::string FoxgloveServer::url() const {
  return "ws://" + impl_->options.bind + ":" + std::to_string(port());
}

FoxgloveServerCounters FoxgloveServer::counters() const {
  FoxgloveServerCounters c;
  {
    std::lock_guard<std::mutex> l(impl_->counters_mutex);
    c = impl_->counters;
  }
  std::lock_guard<core::PiMutex> l(impl_->queue_mutex);
  c.offered = impl_->offered;
  c.queue_dropped = impl_->queue_dropped;
  return c;
}

}  // namespace autopilot::telemetry
