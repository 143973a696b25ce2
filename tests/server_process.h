// A vopt-server executable run as a child process by a test: started with
// the arguments given, its output to a log file, waited for (its
// --port-file) or SIGKILLed. Not thread safe: one owner.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace vopt::testing {

class ServerProcess {
 public:
  // Starts `binary` with `args`, stdout and stderr appended to `log`.
  // False (with *error) when it cannot be spawned.
  bool Start(const std::string& binary, const std::vector<std::string>& args, const std::string& log,
             std::string* error) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<std::string> all = {binary};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int rc = posix_spawn(&pid_, binary.c_str(), &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) {
      *error = "posix_spawn " + binary + ": " + std::to_string(rc);
      pid_ = -1;
      return false;
    }
    return true;
  }

  // The address in `port_file` once the server wrote it (it does when
  // serving); empty if the process exited first or `timeout` passed.
  std::string WaitForAddress(const std::string& port_file, std::chrono::milliseconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      std::ifstream in(port_file);
      std::string address;
      if (in && std::getline(in, address) && !address.empty()) return address;
      if (Exited()) return "";
      std::this_thread::sleep_for(std::chrono::milliseconds(2));  // polling the file: no event to wait on
    }
    return "";
  }

  // True once the child has exited (reaped).
  bool Exited() {
    if (pid_ <= 0) return true;
    int status = 0;
    if (waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      status_ = status;
      return true;
    }
    return false;
  }
  // The wait status of a child that Exited() reaped (-1: not reaped, or killed by Kill()).
  int exit_status() const { return status_; }

  void Kill() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  pid_t pid() const { return pid_; }
  ~ServerProcess() { Kill(); }

 private:
  pid_t pid_ = -1;
  int status_ = -1;
};

// The last `bytes` of a log file, for failure messages.
inline std::string LogTail(const std::string& path, size_t bytes = 3000) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string s = ss.str();
  return s.size() > bytes ? s.substr(s.size() - bytes) : s;
}

}  // namespace vopt::testing
