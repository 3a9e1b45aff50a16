#include "hw/serial/serial_port.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <fmt/core.h>
#include <poll.h>
#include <stdexcept>
#include <termios.h>
#include <unistd.h>
#include <utility>

namespace hec::hw {

namespace {
std::string errno_text() { return std::strerror(errno); }

void configure_raw(int fd, const std::string& name, int baud) {
  if (!::isatty(fd)) return;  // plain files / pipes in tests: nothing to configure
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) throw SerialError(fmt::format("{}: tcgetattr failed: {}", name, errno_text()));
  ::cfmakeraw(&tio);
  tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CSTOPB | CRTSCTS);
  tio.c_cflag |= CS8 | CLOCAL | CREAD;
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  const auto speed = static_cast<speed_t>(baud_constant(baud));
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(fd, TCSANOW, &tio) != 0)
    throw SerialError(fmt::format("{}: tcsetattr failed: {}", name, errno_text()));
}
}  // namespace

unsigned baud_constant(int baud) {
  switch (baud) {
    case 1200:
      return B1200;
    case 2400:
      return B2400;
    case 4800:
      return B4800;
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    default:
      throw std::invalid_argument(fmt::format("unsupported baud rate {}", baud));
  }
}

SerialPort SerialPort::open(const std::string& path, int baud) {
  baud_constant(baud);  // validate before touching the device
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw SerialError(fmt::format("{}: cannot open: {}", path, errno_text()));
  return adopt(fd, path, baud);
}

SerialPort SerialPort::adopt(int fd, std::string name, int baud) {
  SerialPort p;
  p.fd_ = fd;
  p.name_ = std::move(name);
  configure_raw(fd, p.name_, baud);  // on throw, p's destructor closes fd
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags >= 0) ::fcntl(fd, F_SETFL, flags | O_NONBLOCK);
  return p;
}

SerialPort::SerialPort(SerialPort&& o) noexcept : fd_(std::exchange(o.fd_, -1)), name_(std::move(o.name_)) {}
SerialPort& SerialPort::operator=(SerialPort&& o) noexcept {
  if (this != &o) {
    close();
    fd_ = std::exchange(o.fd_, -1);
    name_ = std::move(o.name_);
  }
  return *this;
}
SerialPort::~SerialPort() { close(); }

void SerialPort::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::size_t SerialPort::read_some(std::span<std::uint8_t> out, std::chrono::milliseconds timeout) {
  if (fd_ < 0) throw SerialError(fmt::format("{}: port is not open", name_));
  pollfd p{fd_, POLLIN, 0};
  int r;
  do {
    r = ::poll(&p, 1, static_cast<int>(timeout.count()));
  } while (r < 0 && errno == EINTR);
  if (r < 0) throw SerialError(fmt::format("{}: poll failed: {}", name_, errno_text()));
  if (r == 0) return 0;
  if ((p.revents & POLLIN) == 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
    throw SerialError(fmt::format("{}: device hung up or vanished", name_));
  }
  ssize_t n;
  do {
    n = ::read(fd_, out.data(), out.size());
  } while (n < 0 && errno == EINTR);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
    throw SerialError(fmt::format("{}: read failed: {}", name_, errno_text()));
  }
  if (n == 0) throw SerialError(fmt::format("{}: end of file (device vanished)", name_));
  return static_cast<std::size_t>(n);
}

void SerialPort::write_all(std::span<const std::uint8_t> bytes, std::chrono::milliseconds timeout) {
  if (fd_ < 0) throw SerialError(fmt::format("{}: port is not open", name_));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
      throw SerialError(fmt::format("{}: write failed: {}", name_, errno_text()));
    }
    pollfd p{fd_, POLLOUT, 0};
    const int r = ::poll(&p, 1, static_cast<int>(timeout.count()));
    if (r == 0) throw SerialError(fmt::format("{}: write timed out", name_));
    if (r < 0 && errno != EINTR) throw SerialError(fmt::format("{}: poll failed: {}", name_, errno_text()));
    if (r > 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
      throw SerialError(fmt::format("{}: device hung up or vanished", name_));
    }
  }
}

void SerialPort::flush() {
  if (fd_ >= 0 && ::isatty(fd_)) ::tcflush(fd_, TCIOFLUSH);
}

PtyPair open_pty() {
  const int fd = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) throw SerialError(fmt::format("posix_openpt failed: {}", errno_text()));
  if (::grantpt(fd) != 0 || ::unlockpt(fd) != 0) {
    const std::string e = errno_text();
    ::close(fd);
    throw SerialError(fmt::format("grantpt/unlockpt failed: {}", e));
  }
  char name[128];
  if (::ptsname_r(fd, name, sizeof name) != 0) {
    const std::string e = errno_text();
    ::close(fd);
    throw SerialError(fmt::format("ptsname failed: {}", e));
  }
  PtyPair pair{SerialPort::adopt(fd, "pty master", 9600), name};
  return pair;
}

}  // namespace hec::hw
