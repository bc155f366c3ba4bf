#include "service.hpp"

#include <signal.h>
#include <systemd/sd-daemon.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>

namespace autopilot::app {

namespace {

// An orderly stop takes well under a second; past this a task is stuck (a blocking read) and the
// process exits rather than wait for systemd's SIGKILL.
constexpr std::chrono::milliseconds kStopDeadline{2000};

sigset_t StopSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}
}  // namespace

ServiceWatcher::ServiceWatcher(Callbacks callbacks) : callbacks_(std::move(callbacks)) {
  const sigset_t set = StopSignals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  thread_ = std::thread([this] { Loop(); });
}

ServiceWatcher::~ServiceWatcher() {
  done_.store(true);
  thread_.join();
  if (!signalled_) sd_notify(0, "STOPPING=1");
}

void ServiceWatcher::Loop() {
  const sigset_t set = StopSignals();
  std::uint64_t watchdog_us = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_us) > 0;
  bool ready_sent = false;
  std::string last_failure;
  auto next_ping = std::chrono::steady_clock::now();
  auto stop_asked = std::chrono::steady_clock::time_point{};
  while (!done_.load()) {
    const timespec tick{0, 50'000'000};  // 50 ms: a stop request is seen well within 1 s
    const int sig = sigtimedwait(&set, nullptr, &tick);
    if (sig > 0 && signalled_) {
      // A second signal: the user or systemd insists. Leave now; the firmware's own timeout
      // stops the motor.
      std::fprintf(stderr, "autopilot: second signal, exiting without an orderly stop\n");
      std::_Exit(130);
    }
    if (sig > 0) {
      signalled_ = true;
      stop_asked = std::chrono::steady_clock::now();
      sd_notify(0, "STOPPING=1");
      if (callbacks_.on_signal) callbacks_.on_signal(sig);
    }
    if (signalled_ && std::chrono::steady_clock::now() - stop_asked > kStopDeadline) {
      const core::Status alive = callbacks_.alive ? callbacks_.alive() : core::Status::Ok();
      std::fprintf(stderr, "autopilot: orderly stop took over %.1f s (%s), exiting\n",
                   std::chrono::duration<double>(kStopDeadline).count(),
                   alive.ok() ? "no task reported stuck" : alive.message().c_str());
      std::_Exit(3);
    }
    if (!ready_sent && callbacks_.ready && callbacks_.ready()) {
      sd_notify(0, "READY=1\nSTATUS=running");
      ready_sent = true;
    }
    if (!watchdog || !ready_sent || signalled_) continue;
    const auto now = std::chrono::steady_clock::now();
    if (now < next_ping) continue;
    // Pings at half the watchdog interval, and only while every task is alive: a hung task
    // lets systemd's watchdog fire and restart the service.
    const core::Status alive = callbacks_.alive ? callbacks_.alive() : core::Status::Ok();
    if (alive.ok()) {
      sd_notify(0, "WATCHDOG=1");
      last_failure.clear();
    } else if (alive.message() != last_failure) {
      last_failure = alive.message();
      sd_notifyf(0, "STATUS=not alive: %s", last_failure.c_str());
      std::fprintf(stderr, "autopilot: watchdog withheld: %s\n", last_failure.c_str());
    }
    next_ping = now + std::chrono::microseconds(watchdog_us / 2);
  }
}

}  // namespace autopilot::app
