// A loopback TCP proxy for tests that break a connection mid-stream: it
// forwards every connection to `upstream_port`, counts the bytes sent
// upstream, and closes its first connection (both ways) once `cut_after`
// bytes went up on it; later connections pass untouched. With
// `hold_before_cut`, the first connection stays open that long after its
// last byte went up (the server's reader takes what was sent off the
// connection, however loaded the machine), then is closed. Thread safety:
// the counters may be read from any thread.
#pragma once

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace vopt::testing {

class CutProxy {
 public:
  CutProxy(int upstream_port, uint64_t cut_after,
           std::chrono::milliseconds hold_before_cut = std::chrono::milliseconds(0))
      : upstream_(upstream_port), cut_after_(cut_after), hold_(hold_before_cut) {
    listen_fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a = Loopback(0);
    socklen_t len = sizeof a;
    bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    listen(listen_fd_, 16);
    getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    accept_ = std::thread([this] { AcceptLoop(); });
  }
  ~CutProxy() {
    stop_ = true;
    shutdown(listen_fd_, SHUT_RDWR);
    close(listen_fd_);
    accept_.join();
    {
      std::lock_guard<std::mutex> lock(mu_);
      for (int fd : fds_) shutdown(fd, SHUT_RDWR);
    }
    for (auto& t : pumps_) t.join();
    for (int fd : fds_) close(fd);
  }
  int port() const { return port_; }
  uint64_t bytes_up() const { return up_.load(); }
  int connections() const { return connections_.load(); }
  bool cut() const { return cut_.load(); }

 private:
  static sockaddr_in Loopback(int port) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<uint16_t>(port));
    return a;
  }
  void AcceptLoop() {
    while (!stop_) {
      const int c = accept(listen_fd_, nullptr, nullptr);
      if (c < 0) return;
      const int u = socket(AF_INET, SOCK_STREAM, 0);
      sockaddr_in a = Loopback(upstream_);
      if (connect(u, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        close(c);
        close(u);
        continue;
      }
      const bool first = connections_.fetch_add(1) == 0;
      std::lock_guard<std::mutex> lock(mu_);
      fds_.push_back(c);
      fds_.push_back(u);
      pumps_.emplace_back([this, c, u, first] { Pump(c, u, /*up=*/true, first); });
      pumps_.emplace_back([this, c, u] { Pump(u, c, /*up=*/false, false); });
    }
  }
  // Copies from -> to until either side closes; on the first connection's
  // upstream direction, closes both once cut_after bytes went up.
  void Pump(int from, int to, bool up, bool first) {
    char buf[16384];
    uint64_t sent = 0;
    for (;;) {
      const ssize_t n = read(from, buf, sizeof buf);
      if (n <= 0) break;
      size_t len = static_cast<size_t>(n);
      if (up && first && cut_after_ > 0 && sent + len >= cut_after_) {
        len = static_cast<size_t>(cut_after_ - sent);
        if (len > 0 && send(to, buf, len, MSG_NOSIGNAL) > 0) up_ += len;
        std::this_thread::sleep_for(hold_);
        cut_ = true;
        break;
      }
      if (send(to, buf, len, MSG_NOSIGNAL) != static_cast<ssize_t>(len)) break;  // no SIGPIPE on a closed peer
      sent += len;
      if (up) up_ += len;
    }
    shutdown(from, SHUT_RDWR);
    shutdown(to, SHUT_RDWR);
  }

  const int upstream_;
  const uint64_t cut_after_;
  const std::chrono::milliseconds hold_;
  int listen_fd_ = -1, port_ = 0;
  std::atomic<bool> stop_{false}, cut_{false};
  std::atomic<uint64_t> up_{0};
  std::atomic<int> connections_{0};
  std::thread accept_;
  std::mutex mu_;
  std::vector<int> fds_;
  std::vector<std::thread> pumps_;
};

}  // namespace vopt::testing
