// Progress reports and stop requests (saddle/progress.hpp).
#include "saddle/progress.hpp"

#include <algorithm>
#include <string>

#include "saddle/error.hpp"

namespace saddle {

bool ProgressPoll::report(double fraction, std::chrono::steady_clock::time_point now) {
  if (stopped()) return false;
  last_ = std::max(last_, fraction);
  next_ = now + std::chrono::milliseconds(10);
  if (progress_(last_)) return true;
  stop_.store(true, std::memory_order_relaxed);
  return false;
}

void ProgressPoll::throw_if_stopped(std::string_view context) const {
  if (stopped())
    throw Error(ErrorCode::cancelled, std::string(context), "cancelled: the progress callback asked to stop");
}

}  // namespace saddle
