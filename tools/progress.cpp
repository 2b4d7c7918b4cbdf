#include "progress.hpp"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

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

double quiet_seconds() {
  const char* text = std::getenv("SADDLE_PROGRESS_DELAY");
  if (!text || !*text) return kQuietSeconds;
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  return *end == '\0' && std::isfinite(value) && value >= 0.0 ? value : kQuietSeconds;
}

double clamp_fraction(double fraction) {
  return std::clamp(std::isfinite(fraction) ? fraction : 0.0, 0.0, 1.0);
}

}  // namespace

std::string render_progress(std::string_view label, double fraction, int columns) {
  const double clamped = clamp_fraction(fraction);
  // A long label (a deep input path) keeps its end, where the file name is.
  constexpr int kMinWidth = 10;
  const int room = std::max(columns - 1 - 8 - kMinWidth, 4);
  std::string shortened;
  if (static_cast<int>(label.size()) > room) {
    shortened = "..." + std::string(label.substr(label.size() - static_cast<std::size_t>(room - 3)));
    label = shortened;
  }
  // " [" + bar + "] " + "100%" around the label.
  const int reserved = static_cast<int>(label.size()) + 8;
  const int width = std::clamp(columns - reserved - 1, kMinWidth, 50);
  const int filled = static_cast<int>(clamped * width);
  return fmt::format("\r{} [{}{}] {:3d}%", label, std::string(static_cast<std::size_t>(filled), '#'),
                     std::string(static_cast<std::size_t>(width - filled), ' '),
                     static_cast<int>(clamped * 1000.0) / 10);
}

ProgressBar::ProgressBar(std::string label, bool enabled)
    : label_(std::move(label)),
      enabled_(enabled && ::isatty(STDERR_FILENO) == 1),
      delay_seconds_(enabled_ ? quiet_seconds() : kQuietSeconds) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(double fraction) {
  if (!enabled_) return;
  const double now = clock_.seconds();
  if (now < delay_seconds_) return;
  const int permille = static_cast<int>(clamp_fraction(fraction) * 1000.0);
  if (drawn_ && (permille == last_permille_ || now - last_draw_seconds_ < kRedrawSeconds)) return;
  print_err(render_progress(label_, fraction, terminal_columns()));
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
