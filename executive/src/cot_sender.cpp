// Cursor on Target over UDP, with Boost.Asio.
#include "cot_sender.hpp"

#include <sar/db/export.hpp>
#include <sar/geo/error.hpp>

#include <boost/asio.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>

namespace sar::executive {

namespace asio = boost::asio;

struct CotSender::Socket {
  asio::io_context io;
  asio::ip::udp::socket socket{io};
  asio::ip::udp::endpoint to;
};

CotSender::CotSender(const std::string& url, const std::string& flag, double start_utc_s, double same_body_m)
    : socket_(std::make_unique<Socket>()), start_utc_s_(start_utc_s), same_body_m_(same_body_m) {
  const std::string scheme = "udp://";
  if (url.rfind(scheme, 0) != 0) throw InputError(flag + " " + url + ": expected udp://HOST:PORT");
  const std::string rest = url.substr(scheme.size());
  const std::size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0) throw InputError(flag + " " + url + ": expected udp://HOST:PORT");
  std::string host = rest.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);  // [::1]
  else if (host.find_first_of(":[]") != std::string::npos)  // udp://::1:4242: which colon is the port's?
    throw InputError(flag + " " + url + ": an IPv6 address goes in brackets, udp://[ADDRESS]:PORT");
  const std::string port_text = rest.substr(colon + 1);
  int port = 0;
  const auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (ec != std::errc() || end != port_text.data() + port_text.size() || port < 1 || port > 65535)
    throw InputError(flag + " " + url + ": the port must be 1..65535");
  boost::system::error_code error;
  asio::ip::udp::resolver resolver(socket_->io);
  const auto found = resolver.resolve(asio::ip::udp::v4(), host, port_text, error);
  if (error || found.empty()) {
    const auto found6 = resolver.resolve(asio::ip::udp::v6(), host, port_text, error);
    if (error || found6.empty()) throw InputError(flag + " " + url + ": cannot resolve '" + host + "'");
    socket_->to = *found6.begin();
  } else {
    socket_->to = *found.begin();
  }
  socket_->socket.open(socket_->to.protocol(), error);
  if (error) throw InputError(flag + " " + url + ": cannot open a UDP socket (" + error.message() + ")");
}

CotSender::~CotSender() = default;

std::string CotSender::send(const db::Location& body, const std::string& uid_prefix, double t_s) {
  std::lock_guard lock(mutex_);
  std::string uid = uid_prefix + "-body-" + std::to_string(body.id);
  const auto same = std::find_if(sent_bodies_.begin(), sent_bodies_.end(), [&](const Sent& s) {
    return std::hypot(s.north_m - body.north_m, s.east_m - body.east_m) <= same_body_m_;
  });
  if (same != sent_bodies_.end())
    uid = same->uid;
  else
    sent_bodies_.push_back({body.north_m, body.east_m, uid});
  const std::string event = db::to_cot(body, uid, start_utc_s_ + t_s);
  boost::system::error_code error;
  socket_->socket.send_to(asio::buffer(event), socket_->to, 0, error);
  if (error) return error.message();
  ++sent_;
  return {};
}

}  // namespace sar::executive
