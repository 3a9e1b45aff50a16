// POSIX serial port (termios, 8N1, raw) with poll-based timeouts; also works on pseudo-terminals.
#pragma once
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>

namespace hec::hw {

/// An I/O failure of the serial link (device vanished, write failed, ...), naming the device.
class SerialError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// An open serial device. RAII: closes the descriptor on destruction. Move-only.
class SerialPort {
 public:
  SerialPort() = default;
  /// Opens `path` (e.g. /dev/ttyUSB0 or a pty slave) at `baud`, 8N1, raw, no flow control.
  /// Throws SerialError naming the path on failure.
  static SerialPort open(const std::string& path, int baud = 9600);
  /// Takes ownership of an already-open descriptor (configures it raw if it is a terminal).
  static SerialPort adopt(int fd, std::string name, int baud = 9600);
  SerialPort(SerialPort&& o) noexcept;
  SerialPort& operator=(SerialPort&& o) noexcept;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;
  ~SerialPort();

  bool is_open() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  const std::string& name() const { return name_; }
  /// Reads what is available, waiting at most `timeout`; returns 0 on timeout. Throws
  /// SerialError when the device is gone (hang-up, EIO) or reading fails.
  std::size_t read_some(std::span<std::uint8_t> out, std::chrono::milliseconds timeout);
  /// Writes all bytes or throws SerialError (also on timeout).
  void write_all(std::span<const std::uint8_t> bytes,
                 std::chrono::milliseconds timeout = std::chrono::milliseconds(1000));
  /// Discards unread input and unwritten output.
  void flush();
  void close();

 private:
  int fd_ = -1;
  std::string name_;
};

/// A pseudo-terminal pair: the master side (the simulated robot) and the slave path.
struct PtyPair {
  SerialPort master;       ///< the robot side
  std::string slave_path;  ///< what a client opens, e.g. /dev/pts/3
};
/// Opens a new pseudo-terminal master (raw) and returns it with its slave's path.
PtyPair open_pty();

/// Maps a baud rate in bit/s to the termios constant; throws std::invalid_argument if unsupported.
unsigned baud_constant(int baud);

}  // namespace hec::hw
