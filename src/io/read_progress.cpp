#include "io/read_progress.hpp"

#include <algorithm>

namespace saddle::io_detail {

namespace {

struct Sink {
  const std::function<void(double)>* callback = nullptr;
  std::uint64_t total = 0, done = 0, next_report = 0;
  double last = 0.0;
};

thread_local Sink* current = nullptr;

void report(Sink& sink, double fraction) {
  // Monotone by construction: callers draw bars that must never move backwards.
  fraction = std::clamp(fraction, sink.last, 1.0);
  sink.last = fraction;
  (*sink.callback)(fraction);
}

}  // namespace

ReadProgressScope::ReadProgressScope(const std::function<void(double)>& callback) {
  if (!callback || current) return;  // a nested read_volume reports through the outer one
  current = new Sink{&callback};
  installed_ = true;
  report(*current, 0.0);
}

ReadProgressScope::~ReadProgressScope() {
  if (!installed_) return;
  delete current;
  current = nullptr;
}

void ReadProgressScope::finish() {
  if (installed_) report(*current, 1.0);
}

void read_progress_total(std::uint64_t bytes) noexcept {
  if (!current) return;
  current->total = bytes;
  current->done = 0;
  current->next_report = 0;
}

void read_progress_add(std::uint64_t bytes) {
  Sink* sink = current;
  if (!sink || sink->total == 0) return;
  sink->done += bytes;
  if (sink->done < sink->next_report) return;
  sink->next_report = sink->done + sink->total / 1000;
  report(*sink, static_cast<double>(std::min(sink->done, sink->total)) / static_cast<double>(sink->total));
}

}  // namespace saddle::io_detail
