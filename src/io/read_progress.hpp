// Progress of read_volume, measured in decoded sample bytes.
//
// The readers share the points where sample bytes arrive (ByteSource::read_exact for stored
// data, Inflater::read_exact for compressed data, the ASCII sample parser), so progress is
// counted there rather than in every reader: the fraction is (sample bytes delivered) /
// (the volume's byte count), which is right for raw, compressed, text and multi-file data
// alike. Header bytes do not count: nothing is counted before make_volume() announces the
// total. The sink is per thread because readers run on the caller's thread.
#pragma once

#include <cstdint>
#include <functional>

namespace saddle::io_detail {

// Installs `callback` as the current thread's sink for the lifetime of the object (nothing
// when the callback is empty). On a normal end it reports 1.0.
class ReadProgressScope {
 public:
  explicit ReadProgressScope(const std::function<void(double)>& callback);
  ~ReadProgressScope();
  ReadProgressScope(const ReadProgressScope&) = delete;
  ReadProgressScope& operator=(const ReadProgressScope&) = delete;
  void finish();  // reports 1.0

 private:
  bool installed_ = false;
};

// Called by make_volume: the sample bytes the read will deliver.
void read_progress_total(std::uint64_t bytes) noexcept;
// Called where sample bytes arrive. Reports at most every 1/1000 of the total.
void read_progress_add(std::uint64_t bytes);

}  // namespace saddle::io_detail
