#pragma once
// A mutex with priority inheritance: a low-priority thread holding it (telemetry draining the log
// tap) runs at the priority of the highest waiter (the drive gate), so a middle-priority task can
// not block the waiter indefinitely. Drop-in for std::mutex with std::lock_guard/unique_lock (not
// with std::condition_variable).

#include <pthread.h>

#include <cstdio>
#include <cstdlib>

namespace autopilot::core {

class PiMutex {
 public:
  PiMutex() {
    pthread_mutexattr_t attr;
    pthread_mutexattr_init(&attr);
    pthread_mutexattr_setprotocol(&attr, PTHREAD_PRIO_INHERIT);
    if (pthread_mutex_init(&mutex_, &attr) != 0) {
      std::fprintf(stderr, "fatal: cannot create a priority-inheritance mutex\n");
      std::abort();
    }
    pthread_mutexattr_destroy(&attr);
  }
  ~PiMutex() { pthread_mutex_destroy(&mutex_); }
  PiMutex(const PiMutex&) = delete;
  PiMutex& operator=(const PiMutex&) = delete;

  void lock() { pthread_mutex_lock(&mutex_); }
  void unlock() { pthread_mutex_unlock(&mutex_); }
  bool try_lock() { return pthread_mutex_trylock(&mutex_) == 0; }

 private:
  pthread_mutex_t mutex_;
};

}  // namespace autopilot::core
