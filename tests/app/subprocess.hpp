#pragma once
// Runs a program for the system tests: arguments in, exit status and captured output out.

#include <string>
#include <vector>

namespace autopilot::testing {

struct ProcessResult {
  int exit_code = -1;  // -1 when killed by a signal
  std::string out;
  std::string err;
};

class Subprocess {
 public:
  explicit Subprocess(const std::vector<std::string>& argv);  // starts it
  ~Subprocess();
  void Signal(int sig);
  // Waits up to `timeout_s`; kills it (SIGKILL) and returns exit_code -1 past that.
  ProcessResult Wait(double timeout_s);
  int pid() const { return pid_; }

 private:
  int pid_ = -1;
  int out_fd_ = -1;
  int err_fd_ = -1;
  bool waited_ = false;
};

inline ProcessResult RunProgram(const std::vector<std::string>& argv, double timeout_s = 60.0) {
  return Subprocess(argv).Wait(timeout_s);
}

}  // namespace autopilot::testing
