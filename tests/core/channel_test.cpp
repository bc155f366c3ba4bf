#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "autopilot/core/channel_registry.hpp"

namespace autopilot::core {
namespace {

void EncodeInt(const Message<int>& m, std::vector<std::uint8_t>* out) {
  out->assign(1, static_cast<std::uint8_t>(m.payload));
}

TEST(ChannelTest, LatestKeepsTheNewestAndStampsHeaders) {
  VirtualClock clock(500);
  ChannelRegistry registry(clock);
  auto& ch = registry.AddLatest<int>({"SPEED", "int", 50.0, false});
  EXPECT_EQ(ch.Latest(), nullptr);
  EXPECT_EQ(ch.counters().last_publish_time_us, -1);
  ch.Publish(400, 7);
  clock.AdvanceTo(900);
  const MessagePtr<int> first_seen = ch.Latest();
  ch.Publish(800, 8, /*valid=*/false);
  const MessagePtr<int> m = ch.Latest();
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->payload, 8);
  EXPECT_EQ(m->header.sample_time_us, 800);
  EXPECT_EQ(m->header.publish_time_us, 900);
  EXPECT_EQ(m->header.seq, 1);
  EXPECT_FALSE(m->header.valid);
  // A reader's message never changes under it.
  EXPECT_EQ(first_seen->payload, 7);
  EXPECT_EQ(first_seen->header.seq, 0);
  EXPECT_TRUE(first_seen->header.valid);
  EXPECT_EQ(ch.counters().published, 2);
  EXPECT_EQ(ch.counters().dropped, 0);
}

TEST(ChannelTest, FifoDropsOldestAndCountsUnderOverload) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  auto& fifo = registry.AddFifo<int>({"SCAN", "int", 7.0, false}, 16);
  for (int i = 0; i < 1000; ++i) fifo.Publish(i, i);
  EXPECT_EQ(fifo.counters().published, 1000);
  EXPECT_EQ(fifo.counters().dropped, 984);
  EXPECT_EQ(fifo.size(), 16u);
  for (int i = 984; i < 1000; ++i) {
    auto m = fifo.Pop();
    ASSERT_NE(m, nullptr);
    EXPECT_EQ(m->payload, i);  // the newest survive, in order
  }
  EXPECT_EQ(fifo.Pop(), nullptr);
}

TEST(ChannelTest, FifoUnderConcurrentProducersAccountsForEveryMessage) {
  SteadyClock clock;
  ChannelRegistry registry(clock);
  auto& fifo = registry.AddFifo<int>({"EVENTS", "int", 0.0, false}, 64);
  constexpr int kPerProducer = 20'000;
  std::atomic<bool> producing{true};
  std::int64_t consumed = 0;
  std::thread consumer([&] {
    while (producing.load() || fifo.size() > 0) {
      if (fifo.Pop()) ++consumed;
    }
  });
  std::vector<std::thread> producers;
  for (int p = 0; p < 2; ++p) {
    producers.emplace_back([&] {
      for (int i = 0; i < kPerProducer; ++i) fifo.Publish(clock.NowUs(), i);
    });
  }
  for (auto& t : producers) t.join();
  producing = false;
  consumer.join();
  const ChannelCounters c = fifo.counters();
  EXPECT_EQ(c.published, 2 * kPerProducer);
  EXPECT_EQ(consumed + c.dropped, c.published);
}

TEST(ChannelTest, LatestUnderConcurrentReadersAndWriterIsConsistent) {
  SteadyClock clock;
  ChannelRegistry registry(clock);
  auto& ch = registry.AddLatest<std::vector<int>>({"POSE", "vector", 100.0, false});
  std::atomic<bool> done{false};
  std::atomic<std::int64_t> torn{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r) {
    readers.emplace_back([&] {
      std::int64_t last_seq = -1;
      while (!done.load()) {
        auto m = ch.Latest();
        if (!m) continue;
        // A message is immutable: its payload is filled with its own sequence number.
        for (int v : m->payload) {
          if (v != static_cast<int>(m->header.seq)) ++torn;
        }
        if (m->header.seq < last_seq) ++torn;
        last_seq = m->header.seq;
      }
    });
  }
  for (int i = 0; i < 20'000; ++i) ch.Publish(clock.NowUs(), std::vector<int>(8, i));
  done = true;
  for (auto& t : readers) t.join();
  EXPECT_EQ(torn.load(), 0);
}

TEST(ChannelTest, LoggedChannelsFeedTheTapInPublishOrder) {
  VirtualClock clock;
  ChannelRegistry registry(clock, /*tap_capacity=*/4);
  auto& logged = registry.AddLatest<int>({"A", "int", 0.0, true}, EncodeInt);
  auto& quiet = registry.AddLatest<int>({"B", "int", 0.0, false});
  logged.Publish(0, 1);
  quiet.Publish(0, 2);
  clock.AdvanceTo(10);
  logged.Publish(10, 3);
  std::vector<TapRecord> records;
  ASSERT_EQ(registry.tap().DrainTo(&records), 2u);
  std::vector<std::uint8_t> bytes;
  ASSERT_TRUE(records[1].channel->Encode(records[1].message.get(), &bytes));
  EXPECT_EQ(bytes, std::vector<std::uint8_t>{3});
  EXPECT_EQ(records[1].publish_time_us, 10);
  EXPECT_FALSE(quiet.Encode(records[0].message.get(), &bytes));  // not logged: no encoder
  // A full tap drops its oldest record and counts it.
  for (int i = 0; i < 6; ++i) logged.Publish(10, i);
  records.clear();
  EXPECT_EQ(registry.tap().DrainTo(&records), 4u);
  EXPECT_EQ(registry.tap().dropped(), 2);
}

TEST(ChannelRegistryTest, FindsChannelsByNameAndType) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  registry.AddLatest<int>({"A", "int", 10.0, false});
  registry.AddFifo<double>({"B", "double", 0.0, false}, 4);
  EXPECT_NE(registry.FindLatest<int>("A"), nullptr);
  EXPECT_EQ(registry.FindLatest<double>("A"), nullptr);  // wrong type
  EXPECT_EQ(registry.FindLatest<double>("B"), nullptr);  // wrong kind
  EXPECT_NE(registry.FindFifo<double>("B"), nullptr);
  EXPECT_EQ(registry.Find("C"), nullptr);
  EXPECT_EQ(registry.channels().size(), 2u);
}

TEST(ChannelRegistryDeathTest, DuplicateNameAborts) {
  VirtualClock clock;
  ChannelRegistry registry(clock);
  registry.AddLatest<int>({"A", "int", 10.0, false});
  EXPECT_DEATH(registry.AddLatest<int>({"A", "int", 10.0, false}), "registered twice");
  EXPECT_DEATH(registry.AddLatest<int>({"L", "int", 10.0, true}), "no encoder");
}

}  // namespace
}  // namespace autopilot::core
