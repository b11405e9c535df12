// Test helpers for grasp label's server: a server on a loopback port chosen at run time, run on a
// thread, its log lines kept; and a raw HTTP exchange (bytes as given: encoded paths, malformed requests).
#pragma once
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "label/server.h"

namespace grasp::testing {

// Whether `answer` holds a whole response: the header and Content-Length bytes of body.
inline bool complete(const std::string& answer) {
  const size_t end = answer.find("\r\n\r\n");
  if (end == std::string::npos) return false;
  const std::string head = answer.substr(0, end);
  const size_t at = head.find("Content-Length: ");
  const size_t length = at == std::string::npos ? 0 : std::stoul(head.substr(at + 16));
  return answer.size() >= end + 4 + length;
}

// Sends `request` to 127.0.0.1:port as it is and returns the answer, read until it is whole or the
// server closes ("" when it cannot connect). The socket is not half-closed first: the server takes a
// closed read side for a client gone and would not answer.
inline std::string raw_http(int port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return "";
  }
  timeval tv{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  for (size_t sent = 0; sent < request.size();) {
    const ssize_t n = ::send(fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server may answer (413) and close before reading it all
    sent += static_cast<size_t>(n);
  }
  std::string answer;
  char buf[65536];
  for (ssize_t n; !complete(answer) && (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) answer.append(buf, static_cast<size_t>(n));
  ::close(fd);
  return answer;
}

// The status code of a raw answer (0 when there is none).
inline int status_of(const std::string& answer) {
  return answer.rfind("HTTP/1.1 ", 0) == 0 && answer.size() >= 12 ? std::stoi(answer.substr(9, 3)) : 0;
}

// The body of a raw answer.
inline std::string body_of(const std::string& answer) {
  const size_t at = answer.find("\r\n\r\n");
  return at == std::string::npos ? "" : answer.substr(at + 4);
}

// A LabelServer serving on a thread until destroyed; its log lines are kept.
class RunningServer {
 public:
  explicit RunningServer(label::ServerOptions options) {
    options.port = 0;
    options.log = [this](const std::string& line) {
      std::lock_guard<std::mutex> lock(mutex_);
      lines_.push_back(line);
    };
    server_ = std::make_unique<label::LabelServer>(std::move(options));
    port_ = server_->bind();
    thread_ = std::thread([this] { server_->run(); });
    // Serving once an answer comes (stop() needs the loop to have started).
    for (int i = 0; i < 500 && status_of(raw_http(port_, "GET /nothing HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")) == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    log_of_at_least(1);  // the probe's 404, logged after it was answered
    std::lock_guard<std::mutex> lock(mutex_);
    lines_.clear();
  }
  ~RunningServer() {
    server_->stop();
    thread_.join();
  }

  int port() const { return port_; }
  std::vector<std::string> log() {
    std::lock_guard<std::mutex> lock(mutex_);
    return lines_;
  }
  // The log once it has at least `n` lines (the server logs after it has answered), waiting up to 5 s.
  std::vector<std::string> log_of_at_least(size_t n) {
    for (int i = 0; i < 500 && log().size() < n; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    return log();
  }
  // GET/PUT `target` ("/api/labels?id=01/pcd0100") with a loopback Host and `body`; the raw answer.
  std::string request(const std::string& method, const std::string& target, const std::string& body = "",
                      const std::string& more_headers = "") const {
    return raw_http(port_, method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port_) +
                               "\r\nConnection: close\r\n" + more_headers +
                               (body.empty() && method == "GET" ? "" : "Content-Type: application/json\r\nContent-Length: " +
                                                                           std::to_string(body.size()) + "\r\n") +
                               "\r\n" + body);
  }

 private:
  std::unique_ptr<label::LabelServer> server_;
  int port_ = 0;
  std::thread thread_;
  std::mutex mutex_;
  std::vector<std::string> lines_;
};

}  // namespace grasp::testing
