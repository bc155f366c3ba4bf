#pragma once
// The process's contact with its supervisor: SIGINT/SIGTERM turned into an orderly stop (a
// second signal, or a stop still running after 2 s, exits at once), and systemd's notify
// protocol (READY once start-up checks pass, WATCHDOG only while every task is alive, STOPPING).
// Without systemd (no NOTIFY_SOCKET) the notifications are no-ops.

#include <atomic>
#include <functional>
#include <string>
#include <thread>

#include "autopilot/core/status.hpp"

namespace autopilot::app {

// Blocks SIGINT and SIGTERM in the calling thread (call it in main before starting threads, so
// every thread inherits the mask) and watches them from its own thread.
class ServiceWatcher {
 public:
  struct Callbacks {
    std::function<void(int signal)> on_signal;  // first SIGINT/SIGTERM
    std::function<bool()> ready;                // start-up done?
    std::function<core::Status()> alive;        // every task alive?
  };

  explicit ServiceWatcher(Callbacks callbacks);
  ~ServiceWatcher();  // stops the watching thread; STOPPING=1 unless a signal already said it
  ServiceWatcher(const ServiceWatcher&) = delete;
  ServiceWatcher& operator=(const ServiceWatcher&) = delete;

 private:
  void Loop();

  Callbacks callbacks_;
  std::atomic<bool> done_{false};
  bool signalled_ = false;  // written by the watching thread; read after it joined
  std::thread thread_;
};

}  // namespace autopilot::app
