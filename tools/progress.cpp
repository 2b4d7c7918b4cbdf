#include "progress.hpp"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <fmt/format.h>

#include "console.hpp"

namespace saddle::cli {

namespace {

constexpr double kQuietSeconds = 0.5;   // no bar for work that finishes sooner
constexpr double kRedrawSeconds = 0.1;  // at most ten redraws a second

int terminal_columns() {
  winsize size{};
  if (::ioctl(STDERR_FILENO, TIOCGWINSZ, &size) == 0 && size.ws_col > 0) return size.ws_col;
  return 80;
}

}  // namespace

ProgressBar::ProgressBar(std::string label, bool enabled)
    : label_(std::move(label)), enabled_(enabled && ::isatty(STDERR_FILENO) == 1) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(double fraction) {
  if (!enabled_) return;
  const double now = clock_.seconds();
  if (now < kQuietSeconds) return;
  const double clamped = std::clamp(std::isfinite(fraction) ? fraction : 0.0, 0.0, 1.0);
  const int permille = static_cast<int>(clamped * 1000.0);
  if (drawn_ && (permille == last_permille_ || now - last_draw_seconds_ < kRedrawSeconds)) return;

  // "label [" + bar + "] 100%" must fit one line, or the terminal wraps and '\r' stops working.
  const int reserved = static_cast<int>(label_.size()) + 8;
  const int width = std::clamp(terminal_columns() - reserved - 1, 10, 50);
  const int filled = static_cast<int>(clamped * width);
  eprint("\r{} [{}{}] {:3d}%", label_,
         std::string(static_cast<std::size_t>(filled), '#'),
         std::string(static_cast<std::size_t>(width - filled), ' '), permille / 10);
  drawn_ = true;
  last_permille_ = permille;
  last_draw_seconds_ = now;
}

void ProgressBar::finish() {
  if (!drawn_) return;
  print_err("\r\033[K");
  drawn_ = false;
}

}  // namespace saddle::cli
