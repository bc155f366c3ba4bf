#include "autopilot/core/runner.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <future>
#include <latch>
#include <mutex>
#include <queue>
#include <thread>

namespace autopilot::core {

namespace {

// The first release on the grid release + k * period (k >= 1) at or after `finish_us`; `missed`
// counts the releases in between that never ran.
TimeUs NextRelease(TimeUs release_us, DurationUs period_us, TimeUs finish_us,
                   std::int64_t* missed) {
  const DurationUs behind = finish_us - release_us;
  const std::int64_t k = std::max<std::int64_t>(1, (behind + period_us - 1) / period_us);
  *missed = k - 1;
  return release_us + k * period_us;
}

// Threads get this long after they are all up before the first release, so that activation 0's
// lateness measures the loop, not thread creation.
constexpr DurationUs kStartLeadUs = 10'000;

// The calling thread's CPU time: what a step cost this machine, whichever clock the runner runs on.
std::int64_t ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::chrono::steady_clock::time_point SteadyPoint(TimeUs t_us) {
  // libstdc++'s steady_clock is CLOCK_MONOTONIC, the SteadyClock's source.
  return std::chrono::steady_clock::time_point(std::chrono::microseconds(t_us));
}

}  // namespace

struct Runner::Slot : ChannelListener {
  Slot(Runner* r, std::size_t i) : runner(r), index(i) {}
  void OnPublish() override { runner->OnTrigger(index); }

  Runner* const runner;
  const std::size_t index;
  Task task;
  std::int64_t activations = 0;  // touched only by the thread that steps the task
  std::atomic<TimeUs> in_activation_since{-1};
  std::atomic<TimeUs> last_finish_us{-1};
  // The steady-clock runner's wake-up of this task's thread.
  std::mutex wake_mutex;
  std::condition_variable wake_cv;
  std::int64_t pending = 0;     // guarded by wake_mutex
  TimeUs first_pending_us = 0;  // guarded by wake_mutex: the release of the next activation
};

Runner::Runner(const Clock& clock, ChannelRegistry* registry)
    : clock_(clock), registry_(registry) {}
Runner::~Runner() = default;

Status Runner::AddTask(Task task) {
  AUTOPILOT_RETURN_IF_ERROR(task.spec.Validate());
  if (!task.step) return InvalidArgumentError("task '" + task.spec.name + "' has no step function");
  for (const auto& s : specs_) {
    if (s.name == task.spec.name)
      return AlreadyExistsError("task '" + task.spec.name + "' is in the table twice");
  }
  auto slot = std::make_unique<Slot>(this, slots_.size());
  if (!task.spec.periodic()) {
    ChannelBase* channel =
        registry_ != nullptr ? registry_->Find(task.spec.trigger_channel) : nullptr;
    if (channel == nullptr) {
      return NotFoundError("task '" + task.spec.name + "' is triggered by channel '" +
                           task.spec.trigger_channel + "', which is not registered");
    }
    channel->AddListener(slot.get());
  }
  specs_.push_back(task.spec);
  slot->task = std::move(task);
  slots_.push_back(std::move(slot));
  stats_.push_back(std::make_unique<TaskStats>());
  return Status::Ok();
}

DurationUs Runner::Activate(std::size_t index, TimeUs release_us, TimeUs start_us,
                            const Clock& measure) {
  Slot& slot = *slots_[index];
  TaskContext ctx;
  ctx.now_us = start_us;
  ctx.release_us = release_us;
  ctx.activation = slot.activations++;
  slot.in_activation_since.store(start_us, std::memory_order_release);
  const TimeUs begin_us = measure.NowUs();
  const auto wall_begin = std::chrono::steady_clock::now();
  const std::int64_t cpu_begin_ns = ThreadCpuNs();
  slot.task.step(ctx);
  const std::int64_t cpu_ns = ThreadCpuNs() - cpu_begin_ns;
  stats_[index]->RecordHost(cpu_ns, std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::steady_clock::now() - wall_begin)
                                        .count());
  const TimeUs end_us = measure.NowUs();
  const DurationUs exec_us =
      measure.IsVirtual() ? std::max<DurationUs>(ctx.simulated_cost_us, 0) : end_us - begin_us;
  stats_[index]->RecordActivation(start_us - release_us, exec_us,
                                  exec_us > slot.task.spec.budget_us);
  slot.last_finish_us.store(begin_us + exec_us, std::memory_order_release);
  slot.in_activation_since.store(-1, std::memory_order_release);
  return exec_us;
}

std::string Runner::NotAliveReason(std::size_t i, TimeUs start, TimeUs now) const {
  const TaskSpec& spec = specs_[i];
  const TimeUs since = slots_[i]->in_activation_since.load(std::memory_order_acquire);
  const DurationUs hang_after = std::max<DurationUs>(10 * spec.budget_us, kUsPerSecond);
  if (since >= 0 && now - since > hang_after) {
    return "task " + spec.name + " stuck in one activation for " +
           std::to_string(ToSeconds(now - since)) + " s";
  }
  if (spec.periodic()) {
    const DurationUs silent_after = std::max<DurationUs>(10 * spec.period_us, kUsPerSecond);
    const TimeUs last = slots_[i]->last_finish_us.load(std::memory_order_acquire);
    const TimeUs ref = last >= 0 ? last : start;
    if (now - ref > silent_after) {
      return "task " + spec.name + " has not completed an activation for " +
             std::to_string(ToSeconds(now - ref)) + " s";
    }
  }
  return "";
}

Status Runner::CheckAlive() const {
  const TimeUs start = start_time_us();
  if (start < 0) return FailedPreconditionError("runner not started");
  const TimeUs now = clock_.NowUs();
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    std::string reason = NotAliveReason(i, start, now);
    if (!reason.empty()) return UnavailableError(std::move(reason));
  }
  return Status::Ok();
}

std::vector<std::string> Runner::StoppedTasks() const {
  std::vector<std::string> out;
  const TimeUs start = start_time_us();
  if (start < 0) return out;
  const TimeUs now = clock_.NowUs();
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    if (!NotAliveReason(i, start, now).empty()) out.push_back(specs_[i].name);
  }
  return out;
}

class RealtimeRunner::Impl {
 public:
  std::atomic<bool> stop{false};
  std::mutex run_mutex;
  std::condition_variable run_cv;
  mutable std::mutex warnings_mutex;
  std::vector<std::string> warnings;

  void Warn(std::string w) {
    std::lock_guard lock(warnings_mutex);
    warnings.push_back(std::move(w));
  }
};

RealtimeRunner::RealtimeRunner(const SteadyClock& clock, ChannelRegistry* registry)
    : Runner(clock, registry), impl_(std::make_unique<Impl>()) {}

RealtimeRunner::~RealtimeRunner() = default;

std::vector<std::string> RealtimeRunner::scheduling_warnings() const {
  std::lock_guard lock(impl_->warnings_mutex);
  return impl_->warnings;
}

void RealtimeRunner::OnTrigger(std::size_t index) {
  Slot& slot = *slots_[index];
  std::lock_guard lock(slot.wake_mutex);
  // Publishes during an activation coalesce into one more; it was released by the first.
  if (slot.pending++ == 0) slot.first_pending_us = clock_.NowUs();
  slot.wake_cv.notify_one();
}

void RealtimeRunner::RequestStop() {
  {
    std::lock_guard lock(impl_->run_mutex);
    impl_->stop.store(true, std::memory_order_release);
  }
  impl_->run_cv.notify_all();
  for (auto& slot : slots_) {
    std::lock_guard lock(slot->wake_mutex);
    slot->wake_cv.notify_all();
  }
}

void RealtimeRunner::Run(DurationUs duration_us) {
  Impl& impl = *impl_;
  // A stop requested before Run (a signal during start-up) is kept: Run returns at once.
  if (impl.stop.load(std::memory_order_acquire)) return;
  std::latch ready(static_cast<std::ptrdiff_t>(slots_.size()) + 1);
  std::promise<TimeUs> start_promise;
  std::shared_future<TimeUs> start_future = start_promise.get_future().share();
  std::vector<std::thread> threads;
  threads.reserve(slots_.size());
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    threads.emplace_back([this, i, &ready, start_future] {
      ApplyScheduling(i);
      ready.count_down();
      TaskThread(i, start_future.get());
    });
  }
  ready.arrive_and_wait();
  const TimeUs start = clock_.NowUs() + kStartLeadUs;
  start_time_us_.store(start, std::memory_order_release);
  start_promise.set_value(start);
  {
    std::unique_lock lock(impl.run_mutex);
    const auto stopped = [&] { return impl.stop.load(std::memory_order_acquire); };
    if (duration_us > 0) {
      impl.run_cv.wait_until(lock, SteadyPoint(start + duration_us), stopped);
    } else {
      impl.run_cv.wait(lock, stopped);
    }
  }
  RequestStop();
  for (auto& t : threads) t.join();
}

void RealtimeRunner::ApplyScheduling(std::size_t i) {
  const TaskSpec& spec = specs_[i];
  pthread_setname_np(pthread_self(), spec.name.substr(0, 15).c_str());
  // Linux lets a normal thread's timed waits end up to 50 us late (timer slack) to batch
  // wake-ups; a fixed-rate loop wants its deadline, so ask for 1 us.
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  if (spec.priority > 0) {
    sched_param param{};
    param.sched_priority = spec.priority;
    if (const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param); err != 0) {
      impl_->Warn("task " + spec.name + ": SCHED_FIFO " + std::to_string(spec.priority) +
                  " refused: " + std::strerror(err));
    }
  }
  if (spec.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(spec.cpu), &set);
    if (const int err = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); err != 0) {
      impl_->Warn("task " + spec.name + ": pinning to CPU " + std::to_string(spec.cpu) +
                  " refused: " + std::strerror(err));
    }
  }
}

void RealtimeRunner::TaskThread(std::size_t i, TimeUs start) {
  const TaskSpec& spec = specs_[i];
  Slot& slot = *slots_[i];
  const auto stopped = [&] { return impl_->stop.load(std::memory_order_acquire); };
  TimeUs release = start;
  while (true) {
    {
      std::unique_lock lock(slot.wake_mutex);
      if (spec.periodic()) {
        // Absolute deadline: the grid start + k * period, never "period after the last wake".
        slot.wake_cv.wait_until(lock, SteadyPoint(release), stopped);
      } else {
        slot.wake_cv.wait(lock, [&] { return stopped() || slot.pending > 0; });
        slot.pending = 0;
        release = slot.first_pending_us;
      }
    }
    if (stopped()) break;
    const TimeUs woke = clock_.NowUs();
    const DurationUs exec = Activate(i, release, woke, clock_);
    if (spec.periodic()) {
      std::int64_t missed = 0;
      release = NextRelease(release, spec.period_us, woke + exec, &missed);
      if (missed > 0) stats_[i]->RecordMissed(missed);
    }
  }
}

class VirtualRunner::Impl {
 public:
  struct Event {
    TimeUs time_us;     // when it runs
    TimeUs release_us;  // when it was due (a trigger: the publish)
    int priority;
    std::size_t index;
    std::uint64_t order;
  };
  struct Later {
    bool operator()(const Event& a, const Event& b) const {
      if (a.time_us != b.time_us) return a.time_us > b.time_us;
      if (a.priority != b.priority) return a.priority < b.priority;
      if (a.index != b.index) return a.index > b.index;
      return a.order > b.order;
    }
  };

  std::priority_queue<Event, std::vector<Event>, Later> queue;
  std::uint64_t next_order = 0;
  std::vector<bool> trigger_pending;
  std::vector<TimeUs> busy_until_us;
  bool running = false;
  std::thread::id thread;  // the one thread that steps the runner

  void Push(TimeUs t, TimeUs release, int priority, std::size_t index) {
    queue.push(Event{t, release, priority, index, next_order++});
  }
};

VirtualRunner::VirtualRunner(VirtualClock* clock, ChannelRegistry* registry)
    : Runner(*clock, registry), vclock_(clock), impl_(std::make_unique<Impl>()) {}

VirtualRunner::~VirtualRunner() = default;

void VirtualRunner::Run(DurationUs duration_us) {
  Impl& impl = *impl_;
  impl = Impl{};
  // A stop requested before Run (a signal during start-up) is kept: Run returns at once.
  if (stop_.load(std::memory_order_acquire)) return;
  impl.thread = std::this_thread::get_id();
  const TimeUs start = vclock_->NowUs();
  start_time_us_.store(start, std::memory_order_release);
  impl.trigger_pending.assign(slots_.size(), false);
  impl.busy_until_us.assign(slots_.size(), start);

  for (std::size_t i = 0; i < slots_.size(); ++i) {
    if (specs_[i].periodic()) impl.Push(start, start, specs_[i].priority, i);
  }
  impl.running = true;

  const TimeUs end = duration_us > 0 ? start + duration_us : -1;
  const auto wall_start = std::chrono::steady_clock::now();
  while (!stop_.load(std::memory_order_acquire) && !impl.queue.empty()) {
    const Impl::Event ev = impl.queue.top();
    if (end >= 0 && ev.time_us >= end) break;
    impl.queue.pop();
    if (speed_ > 0.0) {
      // Pacing against the steady clock; the virtual clock itself is never slept on.
      const auto due = wall_start + std::chrono::microseconds(static_cast<std::int64_t>(
                                        static_cast<double>(ev.time_us - start) / speed_));
      while (!stop_.load(std::memory_order_acquire) && std::chrono::steady_clock::now() < due) {
        std::this_thread::sleep_until(
            std::min(due, std::chrono::steady_clock::now() + std::chrono::milliseconds(50)));
      }
      if (stop_.load(std::memory_order_acquire)) break;
    }
    vclock_->AdvanceTo(ev.time_us);
    const TaskSpec& spec = specs_[ev.index];
    // A trigger task is released at the publish, which may be before it got the CPU.
    const TimeUs release = ev.release_us;
    if (!spec.periodic()) impl.trigger_pending[ev.index] = false;
    const DurationUs cost = Activate(ev.index, release, ev.time_us, *vclock_);
    const TimeUs finish = ev.time_us + cost;
    impl.busy_until_us[ev.index] = finish;
    if (spec.periodic()) {
      std::int64_t missed = 0;
      const TimeUs next = NextRelease(release, spec.period_us, finish, &missed);
      if (missed > 0) stats_[ev.index]->RecordMissed(missed);
      impl.Push(next, next, spec.priority, ev.index);
    }
  }
  impl.running = false;
  if (end >= 0 && !stop_.load(std::memory_order_acquire) && vclock_->NowUs() < end)
    vclock_->AdvanceTo(end);
}

void VirtualRunner::OnTrigger(std::size_t index) {
  // Released at the current virtual time, or when its previous activation is modelled to end.
  Impl& impl = *impl_;
  if (!impl.running) return;
  if (std::this_thread::get_id() != impl.thread) {
    // Another thread stepping into the event queue would break determinism (and the heap).
    std::fprintf(stderr,
                 "fatal: trigger of task %s published from outside the virtual runner's thread\n",
                 specs_[index].name.c_str());
    std::abort();
  }
  if (impl.trigger_pending[index]) return;
  impl.trigger_pending[index] = true;
  const TimeUs now = vclock_->NowUs();
  impl.Push(std::max(now, impl.busy_until_us[index]), now, specs_[index].priority, index);
}

}  // namespace autopilot::core
