// Cursor on Target over UDP: each body sent to a TAK device (ATAK, WinTAK) the moment it is
// confirmed. The events themselves are db::to_cot's.
#pragma once

#include <sar/db/database.hpp>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace sar::executive {

class CotSender {
 public:
  /// `url` is udp://HOST:PORT (an IPv4 or IPv6 address, or a name); sar::InputError naming
  /// `flag` when it is not, or when HOST does not resolve.
  /// Confirmations within `same_body_m` of one already sent (another vehicle's, another pass's)
  /// update that body's event (its uid) instead of adding a marker: one body, one marker.
  CotSender(const std::string& url, const std::string& flag, double start_utc_s, double same_body_m);
  ~CotSender();
  CotSender(const CotSender&) = delete;
  CotSender& operator=(const CotSender&) = delete;

  /// Sends one event for `body` (uid "<uid_prefix>-body-<id>", or that of the body already sent
  /// there), dated `t_s` mission seconds after the start; from any thread. A network error is
  /// returned as text (a lost datagram must not stop a search), else "".
  std::string send(const db::Location& body, const std::string& uid_prefix, double t_s);

  [[nodiscard]] int sent() const { return sent_; }

 private:
  struct Socket;
  std::unique_ptr<Socket> socket_;
  double start_utc_s_, same_body_m_;
  struct Sent {
    double north_m, east_m;
    std::string uid;
  };
  std::vector<Sent> sent_bodies_;
  std::mutex mutex_;
  int sent_ = 0;
};

}  // namespace sar::executive
