// saddle — writing an output file so that readers never see it half-written.
//
// Follows the POSIX rename(2) guarantee: renaming a file within one file system replaces the
// target in one step, so a reader (or a crash) sees either the old file or the complete new
// one. We write into a uniquely named temporary file in the target's directory (the same file
// system, so rename cannot degrade into a copy), check every write and the close, and rename
// it over the target only when all of it succeeded. Any failure throws
// Error(ErrorCode::output) and removes the temporary file, so an existing target is left
// exactly as it was and no partial file is left behind.
//
// Deliberate choices:
// - No fsync: the guarantee is against failed writes and concurrent readers, not against power
//   loss; fsync on every output would cost seconds on large meshes for a risk the tool does
//   not promise to handle.
// - A target that is a symbolic link is resolved first (resolve_output in saddle/io.hpp), so
//   the file it points to is replaced, the temporary file lies in that file's directory, and
//   the link survives (what a user who linked `latest.ply` expects). A dangling link creates
//   the file it names.
// - A target that exists and is not a regular file (a character device such as /dev/null or
//   /dev/full, a FIFO, a terminal) cannot be replaced by rename; it is opened and written
//   directly. So is anything reached through a /proc magic link (/dev/stdout, /dev/fd/N):
//   renaming over the resolved name would replace a file the shell opened, or the link itself.
//   Write errors are still checked and reported; atomicity does not apply there.
// - Every temporary file is listed, while it exists, in a fixed-size registry that
//   remove_unfinished_outputs() (saddle/io.hpp) empties from a signal handler, so an
//   interrupted run leaves no temporary file behind.
// - The temporary file is created with O_EXCL and mode 0666 filtered by the umask, so a new
//   file gets the permissions an ordinary new file would; a replaced file keeps its own.
//
// Usage, for any writer in saddle (mesh files, JSON reports, ...):
//
//   write_file_atomically(path, [&](AtomicFile& out) {
//     out.write(header);
//     out.write(bytes.data(), bytes.size());
//   });
//
// or, with the contents already in memory, write_file_atomically(path, contents).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

namespace saddle::io {

class AtomicFile {
 public:
  // Creates the temporary file next to `target` (or opens a non-regular target directly).
  // Throws Error(output) naming `target` when that is impossible.
  explicit AtomicFile(const std::filesystem::path& target);
  // Writes to an already open descriptor (standard output) that stays open: commit() only
  // flushes. `name` stands for the target in error messages ("standard output").
  AtomicFile(int fd, std::string name);
  // Removes the temporary file unless commit() succeeded. Never throws.
  ~AtomicFile();

  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Appends bytes. Small writes are gathered in an internal buffer (1 MiB); large ones go to
  // the file directly. Every write call is made from a small buffer the thread reuses (256 KiB,
  // atomic_file.cpp says why), into which the bytes are copied first, or after
  // write_in_background() from the queue's buffers. Throws Error(output) on any write failure
  // (full disk, file size limit, I/O error).
  void write(const void* data, std::size_t size);
  void write(std::string_view text) { write(text.data(), text.size()); }

  // Hands every byte accepted so far to the kernel, so that the temporary file can be read
  // back (a streaming writer's spool). Throws Error(output) as write() does.
  void flush() {
    flush_buffer();
    drain();
  }

  // From now on the write calls of write() run on a thread of their own, while the caller goes
  // on encoding: write() copies the bytes into one of a few small buffers (kBounceBytes each,
  // atomic_file.cpp) and returns, and the thread hands the full ones to the kernel in order.
  // A write error is reported (as Error(output), the same message) by the next write(),
  // flush() or commit(). The positional calls below, flush() and commit() wait for the queued
  // bytes first. Does nothing when no thread can be started (the writes stay on the caller).
  void write_in_background();

  // Positional writing, for writers that place sections at offsets they compute (the streaming
  // mesh writer, mesh_stream.hpp). Only a temporary file can be written at offsets: a device,
  // a FIFO or a borrowed descriptor (positional() false) takes appended bytes only. These
  // bypass the buffer and do not move the append position; they count in bytes_written().
  bool positional() const noexcept { return !direct_ && !borrowed_; }
  // Writes `size` bytes at byte `offset` of the file. Throws Error(output) as write() does.
  void write_at(const void* data, std::size_t size, std::uint64_t offset);
  // Moves bytes [from, from + size) of the file to [to, to + size) (the ranges may overlap).
  void move_range(std::uint64_t from, std::uint64_t to, std::uint64_t size);
  // Copies the first `size` bytes of the file `source` to byte `offset` of this one, in the
  // kernel where it can (copy_file_range), else through a buffer. Throws Error(output).
  void copy_from(const std::filesystem::path& source, std::uint64_t size, std::uint64_t offset);
  // Cuts the file (or extends it with zeros) to `size` bytes. Throws Error(output).
  void truncate(std::uint64_t size);

  // Flushes, closes (checking the close, which is where NFS reports errors) and renames the
  // temporary file over the target. Throws Error(output) and removes the temporary file on
  // failure. After commit() the object may only be destroyed.
  void commit();

  // The path the user asked for, as given (used in error messages).
  const std::filesystem::path& target() const noexcept { return target_; }
  // Where the bytes go until commit(): the temporary file, or the target itself when it is
  // not a regular file.
  const std::filesystem::path& temporary() const noexcept { return temporary_; }

  // Bytes accepted by write() so far.
  std::size_t bytes_written() const noexcept { return total_; }
  // Called with bytes_written() after every write() (for progress reports); may be empty.
  void set_observer(std::function<void(std::size_t)> observer) { observer_ = std::move(observer); }

 private:
  struct Background;
  void flush_buffer();
  void write_fully(const char* data, std::size_t size);
  void queue_fully(const char* data, std::size_t size);
  // Waits until the background thread has written every queued byte; reports its error.
  void drain();
  // Ends the background thread (after the queued bytes unless `abandon`), back to plain writes.
  void stop_background(bool abandon) noexcept;
  void write_loop() noexcept;
  [[noreturn]] void fail(const std::string& problem, int error_number);
  void discard() noexcept;

  std::filesystem::path target_;     // as given
  std::filesystem::path final_;      // the target with symbolic links resolved
  std::filesystem::path temporary_;  // where we write
  int fd_ = -1;
  bool direct_ = false;     // writing straight into a non-regular target
  bool borrowed_ = false;   // fd_ belongs to the caller: never closed here
  int slot_ = -1;           // the temporary file's entry in the signal-time registry
  bool committed_ = false;
  std::unique_ptr<char[]> buffer_;
  std::size_t buffered_ = 0;
  std::size_t total_ = 0;    // accepted by write()
  std::size_t on_disk_ = 0;  // handed to the kernel successfully
  std::function<void(std::size_t)> observer_;
  std::unique_ptr<Background> background_;  // set by write_in_background()
};

// Runs `produce` on an AtomicFile for `target`, then commits. If `produce` throws (anything),
// the temporary file is removed and the exception propagates unchanged.
void write_file_atomically(const std::filesystem::path& target,
                           const std::function<void(AtomicFile&)>& produce);

// Writes `contents` as the whole of `target`, atomically.
void write_file_atomically(const std::filesystem::path& target, std::string_view contents);

}  // namespace saddle::io
