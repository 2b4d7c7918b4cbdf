// saddle — atomic output files: temporary file in the target's directory, then rename(2).
// See atomic_file.hpp for the guarantee and the deliberate choices.
#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <system_error>

#include <fmt/format.h>

#include "saddle/error.hpp"

namespace saddle::io {
namespace {

namespace fs = std::filesystem;

constexpr std::size_t kBufferSize = std::size_t{1} << 20;
// Linux allows 255 bytes per name; the temporary name adds a prefix and a suffix of at most
// ~40 bytes, so we keep at most this much of the target's own name in it.
constexpr std::size_t kMaxNameInTemporary = 180;

std::string describe(int error_number) { return std::generic_category().message(error_number); }

const char* const kOutputHint =
    "check that the directory exists, that you may write to it, and that the disk has space";

// Distinguishes temporary files of concurrent writers in one process; the pid separates
// processes, and O_EXCL catches anything left over from an earlier crash.
std::atomic<unsigned> temporary_counter{0};

}  // namespace

AtomicFile::AtomicFile(const fs::path& target) : target_(target) {
  if (target.empty() || !target.has_filename()) {
    throw Error(ErrorCode::output, target.string(), "the output path names no file",
                "give a file name, e.g. out/mesh.ply");
  }
  std::error_code ec;
  final_ = target;
  if (fs::is_symlink(fs::symlink_status(target, ec))) {
    fs::path resolved = fs::weakly_canonical(target, ec);
    if (!ec) final_ = resolved;
  }

  const fs::file_status status = fs::status(final_, ec);
  if (fs::exists(status)) {
    if (fs::is_directory(status)) {
      throw Error(ErrorCode::output, target.string(), "the output path is a directory",
                  "give a file name inside it instead");
    }
    if (!fs::is_regular_file(status)) {
      // A device, FIFO or socket cannot be replaced by rename; write straight into it.
      direct_ = true;
      temporary_ = final_;
      fd_ = ::open(final_.c_str(), O_WRONLY | O_CLOEXEC);
      if (fd_ < 0) {
        const int e = errno;
        throw Error(ErrorCode::output, target.string(),
                    fmt::format("cannot open for writing: {}", describe(e)), kOutputHint);
      }
    }
  }

  if (!direct_) {
    const fs::path directory = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
    std::string name = final_.filename().string();
    if (name.size() > kMaxNameInTemporary) name.resize(kMaxNameInTemporary);
    int e = 0;
    for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
      temporary_ = directory / fmt::format(".{}.tmp-{}-{}", name, static_cast<long>(::getpid()),
                                           temporary_counter.fetch_add(1));
      fd_ = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
      e = errno;
      if (fd_ < 0 && e != EEXIST) break;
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
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (!direct_ && !temporary_.empty()) {
    ::unlink(temporary_.c_str());
    temporary_.clear();
  }
}

void AtomicFile::fail(const std::string& problem, int error_number) {
  discard();
  committed_ = true;  // nothing left to clean up
  throw Error(ErrorCode::output, target_.string(),
              fmt::format("{}: {}", problem, describe(error_number)), kOutputHint);
}

void AtomicFile::write_fully(const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd_, data, size);
    if (n <= 0) {
      const int e = n < 0 ? errno : ENOSPC;  // a zero-byte write makes no progress: disk full
      if (e == EINTR) continue;
      fail(fmt::format("writing failed after {} bytes", on_disk_), e);
    }
    data += n;
    size -= static_cast<std::size_t>(n);
    on_disk_ += static_cast<std::size_t>(n);
  }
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

void AtomicFile::commit() {
  if (committed_ || fd_ < 0) {
    throw Error(ErrorCode::internal, target_.string(), "commit called twice or after a failure");
  }
  flush_buffer();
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
