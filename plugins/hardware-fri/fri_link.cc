#include "fri_link.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <stdexcept>

namespace cranio::fri {
namespace {

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

FriLink::FriLink(const std::string& address, uint16_t port, FriClient client)
    : client_(std::move(client)) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  if (::inet_pton(AF_INET, address.c_str(), &a.sin_addr) != 1)
    throw std::runtime_error("fri: '" + address + "' is not an IPv4 address");
  if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    if (fd_ >= 0) ::close(fd_);
    throw std::runtime_error("fri: cannot bind UDP " + address + ":" + std::to_string(port));
  }
  socklen_t len = sizeof a;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
  thread_ = std::thread([this] { run(); });
}

FriLink::~FriLink() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  ::close(fd_);
}

bool FriLink::try_status(ClientStatus* out) const {
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return false;
  *out = client_.status();
  return true;
}

bool FriLink::try_set_target(const Joints& q) {
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return false;
  client_.set_target(q);
  return true;
}

void FriLink::run() {
  char buf[2048];
  while (!stop_) {
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, 2);  // wake at least every 2 ms for the watchdog
    if (ready > 0) {
      sockaddr_in from{};
      socklen_t len = sizeof from;
      const ssize_t n =
          ::recvfrom(fd_, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &len);
      if (n <= 0) continue;
      std::optional<std::string> reply;
      {
        std::lock_guard lock(mutex_);
        if (hold_requested_.exchange(false)) client_.hold("safe stop requested by the host");
        reply = client_.on_datagram(std::string_view(buf, size_t(n)), now_s());
      }
      // Reply to whoever sent it (the controller), as the protocol has it.
      if (reply)
        ::sendto(fd_, reply->data(), reply->size(), 0, reinterpret_cast<sockaddr*>(&from), len);
    }
    std::lock_guard lock(mutex_);
    client_.check(now_s());
  }
}

}  // namespace cranio::fri
