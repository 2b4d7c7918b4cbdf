// saddle — sorting more records than memory holds (private to src/io): runs sorted within a
// byte budget are written to an unnamed temporary file and merged. The STL pass reader welds
// corners with it (mesh_stl.cpp).
#pragma once

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <iterator>
#include <memory>
#include <string>
#include <system_error>
#include <type_traits>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <fcntl.h>
#include <unistd.h>

#include "saddle/error.hpp"

namespace saddle::io {

// A temporary file, unlinked as soon as it is created (no exit leaves it behind), written at
// its end and read at offsets. Errors are Error(output) naming the directory and `purpose`.
class TempFile {
 public:
  TempFile(std::string directory, std::string purpose) : directory_(std::move(directory)), purpose_(std::move(purpose)) {
    std::string pattern = (std::filesystem::path(directory_) / "saddle-temp-XXXXXX").string();
    fd_ = ::mkstemp(pattern.data());
    if (fd_ < 0) {
      throw Error(ErrorCode::output, directory_,
                  fmt::format("cannot create the temporary file for {}: {}", purpose_,
                              std::system_category().message(errno)),
                  "set TMPDIR to a writable directory");
    }
    ::unlink(pattern.c_str());
  }
  ~TempFile() { ::close(fd_); }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;

  std::uint64_t size() const noexcept { return size_; }
  void append(const void* data, std::size_t n) {
    const char* p = static_cast<const char*>(data);
    while (n > 0) {
      const ssize_t wrote = ::pwrite(fd_, p, n, static_cast<off_t>(size_));
      if (wrote < 0 && errno == EINTR) continue;
      if (wrote <= 0) {
        const bool full = wrote < 0 && (errno == ENOSPC || errno == EDQUOT);
        throw Error(ErrorCode::output, directory_,
                    full ? fmt::format("the disk is full: {} needs more temporary file here", purpose_)
                         : fmt::format("writing the temporary file for {} failed: {}", purpose_,
                                       std::system_category().message(errno)),
                    "set TMPDIR to a directory with more free space");
      }
      p += wrote;
      size_ += static_cast<std::uint64_t>(wrote);
      n -= static_cast<std::size_t>(wrote);
    }
  }
  void read_at(std::uint64_t offset, void* data, std::size_t n) const {
    char* p = static_cast<char*>(data);
    while (n > 0) {
      const ssize_t got = ::pread(fd_, p, n, static_cast<off_t>(offset));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) {
        throw Error(ErrorCode::output, directory_,
                    fmt::format("reading the temporary file for {} back failed: {}", purpose_,
                                got == 0 ? std::string("it is shorter than written")
                                         : std::system_category().message(errno)));
      }
      p += got;
      offset += static_cast<std::uint64_t>(got);
      n -= static_cast<std::size_t>(got);
    }
  }

 private:
  std::string directory_, purpose_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
};

// Sorts the records add()ed by `Less` (a strict total order: ties are never equal records of
// different content, so the order is deterministic) and hands them out in that order once,
// through each(). Holds at most `budget_bytes` of records (at least 4096 records): a sorter
// whose records fit never touches the disk; otherwise each full buffer is sorted and written
// as a run of a TempFile in `directory`, and each() merges the runs through one read buffer
// each (half the budget shared among them, 64 KiB at least; more runs than that allows are
// merged in rounds, into longer runs).
template <class Record, class Less>
class ExternalSorter {
  static_assert(std::is_trivially_copyable_v<Record>);

 public:
  ExternalSorter(std::uint64_t budget_bytes, std::string directory, std::string purpose)
      : capacity_(std::max<std::size_t>(4096, static_cast<std::size_t>(budget_bytes / sizeof(Record)))),
        budget_(std::max<std::uint64_t>(budget_bytes, 4096 * sizeof(Record))),
        directory_(std::move(directory)),
        purpose_(std::move(purpose)) {}

  void add(const Record& record) {
    if (buffer_.size() == capacity_) spill();
    if (buffer_.capacity() == 0) buffer_.reserve(capacity_);
    buffer_.push_back(record);
    ++count_;
  }
  std::uint64_t size() const noexcept { return count_; }

  // Calls visit(record) for every record, in order; the sorter is empty afterwards.
  template <class Visit>
  void each(Visit&& visit) {
    std::sort(buffer_.begin(), buffer_.end(), Less{});
    if (runs_.empty()) {
      for (const Record& record : buffer_) visit(record);
      release();
      return;
    }
    if (!buffer_.empty()) spill();
    release();
    // At most `fan_in` runs are merged at once, so that their read buffers (64 KiB at least)
    // stay within the budget: more runs are first merged, fan_in at a time, into longer runs
    // at the end of the file.
    const std::size_t fan_in = std::max<std::size_t>(2, static_cast<std::size_t>(budget_ / 2 / (std::size_t{64} << 10)));
    while (runs_.size() > fan_in) {
      std::vector<Run> group(std::make_move_iterator(runs_.begin()),
                             std::make_move_iterator(runs_.begin() + static_cast<std::ptrdiff_t>(fan_in)));
      runs_.erase(runs_.begin(), runs_.begin() + static_cast<std::ptrdiff_t>(fan_in));
      std::vector<Record> out;
      out.reserve(std::max<std::size_t>(1, static_cast<std::size_t>(budget_ / 2 / sizeof(Record))));
      const std::uint64_t at = file_->size();
      merge(group, [&](const Record& record) {
        out.push_back(record);
        if (out.size() == out.capacity()) {
          file_->append(out.data(), out.size() * sizeof(Record));
          out.clear();
        }
      });
      file_->append(out.data(), out.size() * sizeof(Record));
      runs_.push_back({at, file_->size(), {}, 0});
    }
    merge(runs_, visit);
    runs_.clear();
    file_.reset();
    count_ = 0;
  }

 private:
  struct Run {
    std::uint64_t at, end;  // byte offsets of the records still unread
    std::vector<Record> buffer;
    std::size_t next = 0;
  };

  void release() {
    std::vector<Record>().swap(buffer_);
  }
  void spill() {
    if (!file_) file_ = std::make_unique<TempFile>(directory_, purpose_);
    std::sort(buffer_.begin(), buffer_.end(), Less{});
    const std::uint64_t at = file_->size();
    file_->append(buffer_.data(), buffer_.size() * sizeof(Record));
    runs_.push_back({at, file_->size(), {}, 0});
    buffer_.clear();
  }
  bool refill(Run& run) {
    if (run.at == run.end) return false;
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(run.buffer.capacity(), (run.end - run.at) / sizeof(Record)));
    run.buffer.resize(n);
    file_->read_at(run.at, run.buffer.data(), n * sizeof(Record));
    run.at += n * sizeof(Record);
    run.next = 0;
    return true;
  }
  // Merges `runs` (their records read through a buffer each, half the budget shared among
  // them) into visit(record), in order.
  template <class Visit>
  void merge(std::vector<Run>& runs, Visit&& visit) {
    const std::size_t per_run = std::max<std::size_t>(
        (std::size_t{64} << 10) / sizeof(Record) + 1, static_cast<std::size_t>(budget_ / 2 / sizeof(Record) / runs.size()));
    for (Run& run : runs) {
      run.buffer.reserve(per_run);
      refill(run);
    }
    // A binary heap of the runs by their next record (the least on top).
    std::vector<std::size_t> heap;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      if (!runs[i].buffer.empty()) heap.push_back(i);
    }
    const auto greater = [&](std::size_t a, std::size_t b) {
      return Less{}(runs[b].buffer[runs[b].next], runs[a].buffer[runs[a].next]);
    };
    std::make_heap(heap.begin(), heap.end(), greater);
    while (!heap.empty()) {
      std::pop_heap(heap.begin(), heap.end(), greater);
      Run& run = runs[heap.back()];
      visit(run.buffer[run.next]);
      if (++run.next == run.buffer.size() && !refill(run)) {
        heap.pop_back();
        continue;
      }
      std::push_heap(heap.begin(), heap.end(), greater);
    }
  }

  std::size_t capacity_;
  std::uint64_t budget_;
  std::string directory_, purpose_;
  std::vector<Record> buffer_;
  std::vector<Run> runs_;
  std::unique_ptr<TempFile> file_;
  std::uint64_t count_ = 0;
};

}  // namespace saddle::io
