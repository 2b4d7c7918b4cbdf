// saddle CLI — a progress bar on stderr for long extractions.
#pragma once

#include <string>

#include "cli_common.hpp"

namespace saddle::cli {

// Draws "label [#####     ]  45%" on stderr, redrawing in place. It stays silent unless
// stderr is a terminal (logs and pipes get no control characters) and until the work has run
// for half a second (short runs should not flicker).
class ProgressBar {
 public:
  ProgressBar(std::string label, bool enabled);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void update(double fraction);
  // Erases the bar so that the summary line starts on a clean line.
  void finish();

 private:
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  int last_permille_ = -1;
  double last_draw_seconds_ = 0.0;
  Stopwatch clock_;
};

}  // namespace saddle::cli
