// saddle CLI — a progress bar on stderr for long reads, extractions, verifications and writes.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "cli_common.hpp"

namespace saddle::cli {

// One frame of the bar: "\r" + "label [#####     ]  45%", at most `columns` - 1 characters
// after the "\r" (a full line would wrap on some terminals and '\r' would stop working).
// `fraction` is clamped to [0, 1]; NaN counts as 0. A label too long for the line is cut at
// the front ("...end/of/path.raw").
std::string render_progress(std::string_view label, double fraction, int columns);

// Draws render_progress() frames on stderr, redrawing in place. It stays silent unless stderr
// is a terminal (logs and pipes get no control characters) and until the work has run for
// half a second (short runs should not flicker; SADDLE_PROGRESS_DELAY=SECONDS changes that
// delay, e.g. 0 to see every bar).
class ProgressBar {
 public:
  ProgressBar(std::string label, bool enabled);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void update(double fraction);
  // For the library's progress options; valid while the bar lives.
  std::function<void(double)> callback() {
    if (!enabled_) return {};
    return [this](double fraction) { update(fraction); };
  }
  // Erases the bar so that the summary line starts on a clean line.
  void finish();

 private:
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  int last_permille_ = -1;
  double last_draw_seconds_ = 0.0;
  double delay_seconds_;
  Stopwatch clock_;
};

}  // namespace saddle::cli
