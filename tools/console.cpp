#include "console.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <system_error>

#include "saddle/error.hpp"
#include "saddle/io.hpp"

namespace saddle::cli {

namespace {

bool stdout_closed = false;

bool is_open(int fd) { return ::fcntl(fd, F_GETFD) != -1 || errno != EBADF; }

// Writes all bytes; returns 0 or the errno of the failed write.
int write_all(int fd, std::string_view text) noexcept {
  const char* data = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return n < 0 ? errno : ENOSPC;
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  return 0;
}

// One message per signal, as constants: the handler may not format or allocate.
constexpr std::string_view kInterrupted[] = {
    "saddle: interrupted by SIGHUP; unfinished output files were removed\n",
    "saddle: interrupted by SIGINT; unfinished output files were removed\n",
    "saddle: interrupted by SIGTERM; unfinished output files were removed\n",
};

extern "C" void on_cleanup_signal(int signal_number) {
  remove_unfinished_outputs();
  const std::string_view message = signal_number == SIGHUP  ? kInterrupted[0]
                                   : signal_number == SIGINT ? kInterrupted[1]
                                                             : kInterrupted[2];
  // Result ignored: nothing can be done about a failing stderr here.
  [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, message.data(), message.size());
  ::_exit(128 + signal_number);
}

}  // namespace

void prepare_standard_streams() noexcept {
  for (int fd = 0; fd <= 2; ++fd) {
    if (is_open(fd)) continue;
    if (fd == STDOUT_FILENO) stdout_closed = true;
    // open() returns the lowest free descriptor, which is `fd` since the lower ones are open.
    const int opened = ::open("/dev/null", fd == STDIN_FILENO ? O_RDONLY : O_WRONLY);
    if (opened >= 0 && opened != fd) {
      ::dup2(opened, fd);
      ::close(opened);
    }
  }
}

void install_signal_cleanup() noexcept {
  for (const int signal_number : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction old {};
    if (::sigaction(signal_number, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    struct sigaction action {};
    action.sa_handler = on_cleanup_signal;
    sigfillset(&action.sa_mask);  // a second signal waits: one cleanup, one message
    ::sigaction(signal_number, &action, nullptr);
  }
}

void require_stdout_open() {
  if (stdout_closed) {
    throw Error(ErrorCode::output, "standard output", "it is closed",
                "redirect it to a file, e.g. > out.txt");
  }
}

void print_out(std::string_view text) {
  require_stdout_open();
  if (const int e = write_all(STDOUT_FILENO, text); e != 0) {
    throw Error(ErrorCode::output, "standard output",
                "writing failed: " + std::generic_category().message(e),
                "check the disk space of the file it is redirected to");
  }
}

void print_err(std::string_view text) noexcept { write_all(STDERR_FILENO, text); }

}  // namespace saddle::cli
