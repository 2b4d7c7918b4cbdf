// saddle — atomic output files: temporary file in the target's directory, then rename(2).
// See atomic_file.hpp for the guarantee and the deliberate choices.
#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <new>
#include <system_error>
#include <thread>

#include <fmt/format.h>

#include "saddle/error.hpp"
#include "saddle/io.hpp"
#include "saddle/mesh.hpp"

namespace saddle::io {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kBufferSize = std::size_t{1} << 20;
// Every write call hands the kernel at most this many bytes, copied first into a buffer of
// this size that the calling thread reuses. The kernel's copy into the page cache costs far
// more when its source is not in the core's cache: on the 2-vCPU AMD EPYC VM of bench/ (under
// load), 1 GiB written straight from a large array took 1.7-2.6 s of system time, in pieces of
// 256 KiB or in one call alike, and 0.26-0.59 s copied through a 256 KiB buffer (plus 0.07 s of
// user time for the copy); from a reused 4 MiB buffer 1.1-1.2 s, a 1 MiB one 0.9 s, a 256 KiB
// one 0.23 s. The mesh writers hand over 1 to 16 MiB at a time, most of it mesh memory.
constexpr std::size_t kBounceBytes = std::size_t{256} << 10;

// The calling thread's bounce buffer (the streaming writer's background thread has its own).
char* bounce_buffer() {
  thread_local std::unique_ptr<char[]> buffer;
  if (!buffer) buffer = std::make_unique<char[]>(kBounceBytes);
  return buffer.get();
}

// Hands `size` bytes to the file through the thread's bounce buffer, at most kBounceBytes a call:
// put(p, n, at) writes up to n bytes from p, `at` being the bytes of this call already written
// (a write or a pwrite at its offset + at); failed(errno) throws. A zero-byte write makes no
// progress: the disk is full.
template <class Put, class Failed>
void through_bounce(const char* data, std::size_t size, std::size_t& on_disk, Put&& put, Failed&& failed) {
  char* bounce = bounce_buffer();
  for (std::size_t at = 0; at < size;) {
    const std::size_t piece = std::min(size - at, kBounceBytes);
    std::memcpy(bounce, data + at, piece);
    for (std::size_t done = 0; done < piece;) {
      const ssize_t n = put(bounce + done, piece - done, at + done);
      if (n <= 0) {
        const int e = n < 0 ? errno : ENOSPC;
        if (e == EINTR) continue;
        failed(e);
      }
      done += static_cast<std::size_t>(n);
      on_disk += static_cast<std::size_t>(n);
    }
    at += piece;
  }
}

// Linux allows 255 bytes per name; the temporary name adds a prefix and a suffix of at most
// ~40 bytes, so we keep at most this much of the target's own name in it.
constexpr std::size_t kMaxNameInTemporary = 180;

std::string describe(int error_number) { return std::generic_category().message(error_number); }

const char* const kOutputHint =
    "check that the directory exists, that you may write to it, and that the disk has space";

// Distinguishes temporary files of concurrent writers in one process; the pid separates
// processes, and O_EXCL catches anything left over from an earlier crash.
std::atomic<unsigned> temporary_counter{0};

// Temporary files that exist right now, for remove_unfinished_outputs() in a signal handler.
// A signal handler may only touch lock-free atomics and async-signal-safe calls, so this is a
// fixed array of fixed buffers rather than a container. A slot is free (0), reserved by a
// thread that is creating its file (1), listed (2) or claimed by the handler (3). The handler
// may run on any thread (the extractor's workers too) while another creates a file, so it
// waits for reserved slots to settle; the creating thread blocks the signals meanwhile, so the
// handler never waits on its own thread. More than kSlots temporary files at once (never the
// case in the CLI) only means the surplus is not cleaned up on a signal.
constexpr int kSlots = 64;
struct Slot {
  std::atomic<int> state{0};
  char path[PATH_MAX];
};
Slot slots[kSlots];
static_assert(std::atomic<int>::is_always_lock_free);

int reserve_slot() noexcept {
  for (int i = 0; i < kSlots; ++i) {
    int expected = 0;
    if (slots[i].state.compare_exchange_strong(expected, 1)) return i;
  }
  return -1;
}

// Lists the file just created in a reserved slot, or frees the slot when there is no file.
void settle_slot(int slot, const std::string* path) noexcept {
  if (slot < 0) return;
  if (path != nullptr && path->size() < PATH_MAX) {
    std::memcpy(slots[slot].path, path->c_str(), path->size() + 1);
    slots[slot].state.store(2);
  } else {
    slots[slot].state.store(0);
  }
}

void unlist_temporary(int slot) noexcept {
  if (slot < 0) return;
  int expected = 2;
  // Fails only when a handler claimed the slot; it is about to end the process anyway.
  slots[slot].state.compare_exchange_strong(expected, 0);
}

// Blocks the signals a CLI turns into cleanup while a temporary file is created and listed, so
// that no signal falls between the two and strands an unlisted file.
class CleanupSignalsBlocked {
 public:
  CleanupSignalsBlocked() noexcept {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGHUP);
    ::pthread_sigmask(SIG_BLOCK, &set, &old_);
  }
  ~CleanupSignalsBlocked() { ::pthread_sigmask(SIG_SETMASK, &old_, nullptr); }
  CleanupSignalsBlocked(const CleanupSignalsBlocked&) = delete;
  CleanupSignalsBlocked& operator=(const CleanupSignalsBlocked&) = delete;

 private:
  sigset_t old_{};
};

bool under_proc(const fs::path& directory) {
  char real[PATH_MAX];
  if (::realpath(directory.empty() ? "." : directory.c_str(), real) == nullptr) return false;
  return std::strcmp(real, "/proc") == 0 || std::strncmp(real, "/proc/", 6) == 0;
}

}  // namespace
}  // namespace saddle::io

namespace saddle {

namespace fs = std::filesystem;

OutputDestination resolve_output(const fs::path& path) {
  constexpr int kMaxLinks = 40;  // Linux's own limit (ELOOP)
  OutputDestination out;
  fs::path p = path;
  for (int links = 0;; ++links) {
    struct stat own {};
    if (::lstat(p.c_str(), &own) != 0) {
      out.file = p;  // missing (or unreachable: creating the temporary file will say why)
      return out;
    }
    if (!S_ISLNK(own.st_mode)) {
      out.file = p;
      out.exists = true;
      out.in_place = !S_ISREG(own.st_mode) && !S_ISDIR(own.st_mode);
      return out;
    }
    // /dev/stdout -> /proc/self/fd/1 -> "pipe:[42]" or the file the shell opened: the bytes
    // must go to what the descriptor refers to, so the name is opened as it is.
    if (io::under_proc(p.parent_path())) {
      struct stat target {};
      out.file = path;
      out.exists = ::stat(path.c_str(), &target) == 0;
      out.in_place = true;
      return out;
    }
    if (links == kMaxLinks) {
      throw Error(ErrorCode::output, path.string(),
                  fmt::format("more than {} symbolic links to follow (a link loop?)", kMaxLinks),
                  "point the link at a file");
    }
    std::error_code ec;
    const fs::path next = fs::read_symlink(p, ec);
    if (ec) {
      throw Error(ErrorCode::output, path.string(),
                  fmt::format("cannot read the symbolic link '{}': {}", p.string(), ec.message()));
    }
    p = next.is_absolute() ? next : p.parent_path() / next;
  }
}

void remove_unfinished_outputs() noexcept {
  for (io::Slot& slot : io::slots) {
    // A reserved slot settles within one open(2) on another thread; bounded anyway, so that a
    // thread stopped in the middle cannot hang the handler.
    for (long spins = 0; slot.state.load() == 1 && spins < 100000000L; ++spins) {
    }
    int expected = 2;
    if (slot.state.compare_exchange_strong(expected, 3)) ::unlink(slot.path);
  }
}

}  // namespace saddle

namespace saddle::io {

// The queue of write_in_background(): kSlots buffers of kSlotBytes used in turn. The caller
// fills the slot after the last queued one and queues it; the thread writes the oldest, in one
// call. Only the thread touches the descriptor and on_disk_ while it runs. A slot is larger
// than the bounce buffer of the plain writes: the thread's copy reads bytes another core wrote
// whatever the size, and each slot costs a hand-over (writing the 386 MB PLY of
// bench/README.md's gyroid 512³ under load took about 5,000 futex calls with 256 KiB slots,
// about 1,500 with 1 MiB slots).
struct AtomicFile::Background {
  static constexpr int kSlots = 4;
  static constexpr std::size_t kSlotBytes = std::size_t{1} << 20;
  Background() { detail::advise_huge_pages(memory.get(), kSlots * kSlotBytes); }
  std::unique_ptr<char[]> memory{new char[kSlots * kSlotBytes]};
  std::size_t size[kSlots] = {};
  int first = 0;         // the oldest queued slot
  int queued = 0;        // slots queued and not yet written
  bool stop = false;     // no more slots will come
  // Who waits for the other, so that a slot is handed over without a wake-up call when no one
  // sleeps (most of the time one side is busy).
  bool thread_waits = false, caller_waits = false;
  bool abandon = false;  // drop what is queued (the file is being discarded)
  int error = 0;         // errno of the failed write; nothing more is written after it
  std::size_t error_at = 0;  // on_disk_ when it failed
  std::mutex mutex;
  std::condition_variable changed;
  std::thread thread;
  char* slot(int i) noexcept { return memory.get() + static_cast<std::size_t>(i) * kSlotBytes; }
  // The caller's wait, `lock` held on `mutex`, until at most `most` slots are queued or the
  // writing thread has failed: that failure's errno (0 if none) and, in `at`, the bytes on disk
  // before it.
  int wait_until_queued_at_most(std::unique_lock<std::mutex>& lock, int most, std::size_t& at) {
    while (queued > most && error == 0) {
      caller_waits = true;
      changed.wait(lock);
      caller_waits = false;
    }
    at = error_at;
    return error;
  }
};

void AtomicFile::write_in_background() {
  if (background_ || fd_ < 0 || committed_) return;
  // Without the memory or a thread (a thread or address-space limit) the writes stay on the
  // caller, as they always could.
  try {
    background_ = std::make_unique<Background>();
  } catch (const std::bad_alloc&) {
    return;
  }
  try {
    background_->thread = std::thread([this] { write_loop(); });
  } catch (const std::system_error&) {
    background_.reset();
  }
}

void AtomicFile::write_loop() noexcept {
  Background& b = *background_;
  std::unique_lock<std::mutex> lock(b.mutex);
  for (;;) {
    while (b.queued == 0 && !b.stop) {
      b.thread_waits = true;
      b.changed.wait(lock);
      b.thread_waits = false;
    }
    if (b.queued == 0 || b.abandon) return;
    const int i = b.first;
    const std::size_t size = b.size[i];
    const bool write_it = b.error == 0;
    lock.unlock();
    int error = 0;
    for (std::size_t done = 0; write_it && done < size;) {
      const ssize_t n = ::write(fd_, b.slot(i) + done, size - done);
      if (n <= 0) {
        const int e = n < 0 ? errno : ENOSPC;  // a zero-byte write makes no progress: disk full
        if (e == EINTR) continue;
        error = e;
        break;
      }
      done += static_cast<std::size_t>(n);
      on_disk_ += static_cast<std::size_t>(n);
    }
    lock.lock();
    if (error != 0 && b.error == 0) {
      b.error = error;
      b.error_at = on_disk_;
    }
    b.first = (b.first + 1) % Background::kSlots;
    --b.queued;
    if (b.caller_waits) b.changed.notify_all();
  }
}

void AtomicFile::queue_fully(const char* data, std::size_t size) {
  Background& b = *background_;
  while (size > 0) {
    const std::size_t piece = std::min(size, Background::kSlotBytes);
    int i = 0;
    {
      std::unique_lock<std::mutex> lock(b.mutex);
      std::size_t at = 0;
      if (const int e = b.wait_until_queued_at_most(lock, Background::kSlots - 1, at)) {
        lock.unlock();
        fail(fmt::format("writing failed after {} bytes", at), e);
      }
      i = (b.first + b.queued) % Background::kSlots;
    }
    // The slot after the queued ones is the caller's until it is queued.
    std::memcpy(b.slot(i), data, piece);
    bool wake = false;
    {
      const std::lock_guard<std::mutex> lock(b.mutex);
      b.size[i] = piece;
      ++b.queued;
      wake = b.thread_waits;
    }
    if (wake) b.changed.notify_all();
    data += piece;
    size -= piece;
  }
}

void AtomicFile::drain() {
  if (!background_) return;
  Background& b = *background_;
  std::unique_lock<std::mutex> lock(b.mutex);
  std::size_t at = 0;
  if (const int e = b.wait_until_queued_at_most(lock, 0, at)) {
    lock.unlock();
    fail(fmt::format("writing failed after {} bytes", at), e);
  }
}

void AtomicFile::stop_background(bool abandon) noexcept {
  if (!background_) return;
  {
    const std::lock_guard<std::mutex> lock(background_->mutex);
    background_->stop = true;
    background_->abandon = abandon;
  }
  background_->changed.notify_all();
  background_->thread.join();
  background_.reset();
}

AtomicFile::AtomicFile(int fd, std::string name)
    : target_(std::move(name)), final_(target_), temporary_(target_), fd_(fd), direct_(true),
      borrowed_(true) {
  buffer_ = std::make_unique<char[]>(kBufferSize);
}

AtomicFile::AtomicFile(const fs::path& target) : target_(target) {
  if (target.empty() || !target.has_filename()) {
    throw Error(ErrorCode::output, target.string(), "the output path names no file",
                "give a file name, e.g. out/mesh.ply");
  }
  const OutputDestination destination = resolve_output(target);
  final_ = destination.file;

  std::error_code ec;
  const fs::file_status status = fs::status(final_, ec);
  if (destination.exists && fs::is_directory(status)) {
    throw Error(ErrorCode::output, target.string(), "the output path is a directory",
                "give a file name inside it instead");
  }
  if (destination.in_place) {
    // A device, FIFO or socket cannot be replaced by rename; write straight into it. A
    // regular file reached through /proc is one the shell opened (`--stats /dev/stdout >
    // s.json`): append, as the shell's own descriptor would.
    direct_ = true;
    temporary_ = final_;
    const int append = fs::is_regular_file(status) ? O_APPEND : 0;
    fd_ = ::open(final_.c_str(), O_WRONLY | O_CLOEXEC | append);
    if (fd_ < 0) {
      const int e = errno;
      throw Error(ErrorCode::output, target.string(),
                  fmt::format("cannot open for writing: {}", describe(e)), kOutputHint);
    }
  } else {
    const fs::path directory = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
    std::string name = final_.filename().string();
    if (name.size() > kMaxNameInTemporary) name.resize(kMaxNameInTemporary);
    int e = 0;
    {
      const CleanupSignalsBlocked blocked;
      const int slot = reserve_slot();
      for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
        temporary_ = directory / fmt::format(".{}.tmp-{}-{}", name, static_cast<long>(::getpid()),
                                             temporary_counter.fetch_add(1));
        // Readable too, so that a section written at an offset can be moved within it.
        fd_ = ::open(temporary_.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        e = errno;
        if (fd_ < 0 && e != EEXIST) break;
      }
      const std::string listed = temporary_.string();
      settle_slot(slot, fd_ >= 0 ? &listed : nullptr);
      if (fd_ >= 0) slot_ = slot;
    }
    if (fd_ < 0) {
      throw Error(ErrorCode::output, target.string(),
                  fmt::format("cannot create a temporary file in '{}': {}", directory.string(),
                              describe(e)),
                  kOutputHint);
    }
    // A replaced file keeps its permission bits: rewriting a private (0600) mesh must not
    // make it world-readable. Best effort: a failure here leaves the umask's default.
    if (fs::is_regular_file(status)) {
      struct stat existing {};
      if (::stat(final_.c_str(), &existing) == 0) ::fchmod(fd_, existing.st_mode & 07777);
    }
  }
  buffer_ = std::make_unique<char[]>(kBufferSize);
}

AtomicFile::~AtomicFile() {
  if (!committed_) discard();
}

void AtomicFile::discard() noexcept {
  stop_background(true);  // before the descriptor closes under the thread
  if (fd_ >= 0) {
    if (!borrowed_) ::close(fd_);
    fd_ = -1;
  }
  if (!direct_ && !temporary_.empty()) {
    ::unlink(temporary_.c_str());
    unlist_temporary(slot_);
    slot_ = -1;
    temporary_.clear();
  }
}

void AtomicFile::fail(const std::string& problem, int error_number) {
  discard();
  committed_ = true;  // nothing left to clean up
  // Standard output has no directory to check: name what can be wrong with where it goes.
  const char* hint = !borrowed_              ? kOutputHint
                     : error_number == EPIPE ? "the program reading standard output stopped before the end"
                                             : "check the disk space of the file it is redirected to";
  throw Error(ErrorCode::output, target_.string(),
              fmt::format("{}: {}", problem, describe(error_number)), hint);
}

void AtomicFile::write_fully(const char* data, std::size_t size) {
  if (background_) {
    queue_fully(data, size);
    return;
  }
  through_bounce(
      data, size, on_disk_, [&](const char* p, std::size_t n, std::size_t) { return ::write(fd_, p, n); },
      [&](int e) { fail(fmt::format("writing failed after {} bytes", on_disk_), e); });
}

void AtomicFile::flush_buffer() {
  const std::size_t pending = buffered_;
  buffered_ = 0;
  write_fully(buffer_.get(), pending);
}

void AtomicFile::write(const void* data, std::size_t size) {
  if (committed_ || fd_ < 0) {
    throw Error(ErrorCode::internal, target_.string(), "write after commit or failure");
  }
  // An empty array's data() may be null, which memcpy must never see, even for 0 bytes.
  if (size == 0) return;
  const char* bytes = static_cast<const char*>(data);
  total_ += size;
  if (observer_) observer_(total_);
  if (size >= kBufferSize / 2) {
    flush_buffer();
    write_fully(bytes, size);
    return;
  }
  if (buffered_ + size > kBufferSize) flush_buffer();
  std::memcpy(buffer_.get() + buffered_, bytes, size);
  buffered_ += size;
}

void AtomicFile::write_at(const void* data, std::size_t size, std::uint64_t offset) {
  if (committed_ || fd_ < 0 || !positional()) {
    throw Error(ErrorCode::internal, target_.string(), "positional write after commit or failure, or to a stream");
  }
  drain();  // the file's bytes in order: the queued appends first
  const char* bytes = static_cast<const char*>(data);
  total_ += size;
  through_bounce(
      bytes, size, on_disk_,
      [&](const char* p, std::size_t n, std::size_t at) { return ::pwrite(fd_, p, n, static_cast<off_t>(offset + at)); },
      [&](int e) { fail(fmt::format("writing failed after {} bytes", on_disk_), e); });
  if (observer_) observer_(total_);
}

void AtomicFile::move_range(std::uint64_t from, std::uint64_t to, std::uint64_t size) {
  if (committed_ || fd_ < 0 || !positional()) {
    throw Error(ErrorCode::internal, target_.string(), "move within a file after commit or failure, or in a stream");
  }
  flush();  // the buffer carries the pieces below
  if (from == to || size == 0) return;
  // Moving up, the last piece goes first, so that no piece overwrites bytes still to move.
  const std::uint64_t step = kBufferSize;
  const bool up = to > from;
  for (std::uint64_t done = 0; done < size;) {
    const std::uint64_t n = std::min(step, size - done);
    const std::uint64_t at = up ? size - done - n : done;
    std::size_t got = 0;
    while (got < n) {
      const ssize_t r = ::pread(fd_, buffer_.get() + got, n - got, static_cast<off_t>(from + at + got));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        const int e = r < 0 ? errno : EIO;
        fail(fmt::format("reading back the file at byte {} failed", from + at + got), e);
      }
      got += static_cast<std::size_t>(r);
    }
    const std::size_t before = total_;
    write_at(buffer_.get(), n, to + at);
    total_ = before;
    done += n;
  }
}

void AtomicFile::copy_from(const fs::path& source, std::uint64_t size, std::uint64_t offset) {
  if (committed_ || fd_ < 0 || !positional()) {
    throw Error(ErrorCode::internal, target_.string(), "positional copy after commit or failure, or to a stream");
  }
  flush();  // the buffer carries the pieces of the fallback
  const int in = ::open(source.c_str(), O_RDONLY | O_CLOEXEC);
  if (in < 0) {
    const int e = errno;
    fail(fmt::format("cannot read back '{}'", source.string()), e);
  }
  loff_t in_at = 0, out_at = static_cast<loff_t>(offset);
  std::uint64_t left = size;
  // copy_file_range moves the bytes inside the kernel (no copy through this process); a file
  // system or kernel without it, or two file systems, take the buffered loop below.
  while (left > 0) {
    const ssize_t n = ::copy_file_range(in, &in_at, fd_, &out_at, static_cast<std::size_t>(std::min<std::uint64_t>(left, std::uint64_t{1} << 30)), 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = n < 0 ? errno : 0;
      if (e == ENOSPC || e == EFBIG || e == EIO || e == EDQUOT) {
        ::close(in);
        fail(fmt::format("writing failed after {} bytes", on_disk_), e);
      }
      break;  // not supported here (EXDEV, EINVAL, ENOSYS, EOPNOTSUPP) or an early end: buffered
    }
    left -= static_cast<std::uint64_t>(n);
    on_disk_ += static_cast<std::size_t>(n);
  }
  total_ += size - left;
  while (left > 0) {
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, kBufferSize));
    const ssize_t r = ::pread(in, buffer_.get(), n, in_at);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) {
      const int e = r < 0 ? errno : EIO;  // the source is shorter than it was written
      ::close(in);
      fail(fmt::format("cannot read back '{}'", source.string()), e);
    }
    try {
      write_at(buffer_.get(), static_cast<std::size_t>(r), static_cast<std::uint64_t>(out_at));
    } catch (...) {
      ::close(in);
      throw;
    }
    in_at += r;
    out_at += r;
    left -= static_cast<std::uint64_t>(r);
  }
  ::close(in);
}

void AtomicFile::truncate(std::uint64_t size) {
  if (committed_ || fd_ < 0 || !positional()) {
    throw Error(ErrorCode::internal, target_.string(), "truncating after commit or failure, or a stream");
  }
  flush();
  if (::ftruncate(fd_, static_cast<off_t>(size)) != 0) {
    const int e = errno;
    fail(fmt::format("cannot set the file's size to {} bytes", size), e);
  }
}

void AtomicFile::commit() {
  if (committed_ || fd_ < 0) {
    throw Error(ErrorCode::internal, target_.string(), "commit called twice or after a failure");
  }
  flush();
  stop_background(false);  // nothing queued any more
  if (borrowed_) {
    fd_ = -1;
    committed_ = true;
    return;
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    const int e = errno;
    fail("closing the file failed", e);
  }
  if (!direct_ && ::rename(temporary_.c_str(), final_.c_str()) != 0) {
    const int e = errno;
    fail(fmt::format("cannot rename the temporary file '{}' over the target",
                     temporary_.filename().string()),
         e);
  }
  unlist_temporary(slot_);
  slot_ = -1;
  committed_ = true;
}

void write_file_atomically(const fs::path& target,
                           const std::function<void(AtomicFile&)>& produce) {
  AtomicFile file(target);
  produce(file);
  file.commit();
}

void write_file_atomically(const fs::path& target, std::string_view contents) {
  AtomicFile file(target);
  file.write(contents);
  file.commit();
}

}  // namespace saddle::io

namespace saddle {

void write_text_file(const std::filesystem::path& path, std::string_view contents) {
  io::write_file_atomically(path, contents);
}

}  // namespace saddle
