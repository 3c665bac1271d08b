// A minimal HTTP/1.0 endpoint that answers every GET with the Prometheus text
// exposition produced by a callback. One thread; one request per connection.
#ifndef SCOE_SERVER_METRICS_HTTP_H_
#define SCOE_SERVER_METRICS_HTTP_H_

#include <atomic>
#include <functional>
#include <string>
#include <thread>

#include "absl/status/status.h"

namespace scoe {

class MetricsHttp final {
 public:
  explicit MetricsHttp(std::function<std::string()> body)
      : body_(std::move(body)) {}
  ~MetricsHttp() { Stop(); }
  MetricsHttp(const MetricsHttp&) = delete;
  MetricsHttp& operator=(const MetricsHttp&) = delete;

  // `addr` is HOST:PORT (IPv4 or a name; port 0 picks a free one).
  absl::Status Start(const std::string& addr);
  int port() const { return port_; }
  void Stop();

 private:
  void Loop();
  std::function<std::string()> body_;
  int fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_METRICS_HTTP_H_
