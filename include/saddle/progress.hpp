// saddle — progress callbacks that can ask the work to stop.
//
// A Progress holds either a `void(double)` callable (it only watches) or a `bool(double)` one
// (returning false asks the work to stop). Extraction, verification and the Extractor's octree
// build call it on the calling thread with non-decreasing fractions in [0, 1], at least every
// 20 ms or so while the calling thread works (at most about every 10 ms), and at the end of
// each stage; a run that completes ends with exactly 1. After a callback returns false the
// work stops within about 0.1 s (workers check a flag per cell layer, brick layer or chunk)
// and the call throws Error(ErrorCode::cancelled); nothing is returned, nothing is left
// half-built, and the callback is not called again.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <string_view>
#include <thread>
#include <type_traits>
#include <utility>

namespace saddle {

class Progress {
 public:
  Progress() = default;
  Progress(std::nullptr_t) {}
  // Any callable taking a double. One returning bool may stop the work (false = stop); any
  // other return type is ignored. An empty std::function or a null function pointer gives an
  // empty Progress.
  template <class F, class = std::enable_if_t<!std::is_same_v<std::decay_t<F>, Progress> &&
                                              std::is_invocable_v<std::decay_t<F>&, double>>>
  Progress(F&& f) {
    using D = std::decay_t<F>;
    if constexpr (std::is_constructible_v<bool, const D&>) {
      if (!static_cast<bool>(f)) return;
    }
    if constexpr (std::is_same_v<std::invoke_result_t<D&, double>, bool>) {
      fn_ = std::forward<F>(f);
    } else {
      fn_ = [g = D(std::forward<F>(f))](double fraction) mutable {
        g(fraction);
        return true;
      };
    }
  }

  explicit operator bool() const noexcept { return static_cast<bool>(fn_); }
  // Reports `fraction`; false when the callback asked to stop. An empty Progress returns true.
  bool operator()(double fraction) const { return fn_ ? fn_(fraction) : true; }

 private:
  std::function<bool(double)> fn_;
};

// The calling thread's side of a Progress during one long call: reports at most every 10 ms,
// keeps the fractions non-decreasing, and turns a "stop" answer into a flag that worker
// threads read. saddle's entry points use it; it is public so that code running its own long
// loops over saddle's calls (and require_finite's polling form) can share one callback.
class ProgressPoll {
 public:
  // Must be constructed on the calling thread: only that thread ever calls `progress`.
  explicit ProgressPoll(const Progress& progress) : progress_(progress), owner_(std::this_thread::get_id()) {}
  ProgressPoll(const ProgressPoll&) = delete;
  ProgressPoll& operator=(const ProgressPoll&) = delete;

  // Any thread, between units of work: false once a stop was requested. On the calling
  // thread it also reports `fraction` when 10 ms have passed since the last report, so a
  // worker pool keeps the callback alive as long as the caller takes part in the work. Free
  // (one branch) when there is no callback.
  bool poll(double fraction) {
    if (!progress_) return true;
    if (stop_.load(std::memory_order_relaxed)) return false;
    if (std::this_thread::get_id() != owner_) return true;
    const auto now = std::chrono::steady_clock::now();
    if (now < next_) return true;
    return report(fraction, now);
  }
  // The calling thread, at the end of a stage: reports `fraction` now.
  bool report(double fraction) { return !progress_ || report(fraction, std::chrono::steady_clock::now()); }

  bool stopped() const noexcept { return stop_.load(std::memory_order_relaxed); }
  double last() const noexcept { return last_; }
  // For stages that cannot count their own work: the fraction the stage ends at. in_stage()
  // then creeps toward it (a 32nd of the rest per report), so that callers who expect every
  // report to move see it move, and it never reaches the end before the stage does.
  void set_stage_end(double end) noexcept { stage_end_ = end; }
  double in_stage() const noexcept { return stage_end_ > last_ ? last_ + (stage_end_ - last_) / 32 : last_; }
  // Throws Error(cancelled) naming `context` once a stop was requested.
  void throw_if_stopped(std::string_view context) const;

 private:
  bool report(double fraction, std::chrono::steady_clock::time_point now);

  const Progress& progress_;
  std::thread::id owner_;
  std::chrono::steady_clock::time_point next_{};
  double last_ = 0.0;
  double stage_end_ = 0.0;
  std::atomic<bool> stop_{false};
};

}  // namespace saddle
