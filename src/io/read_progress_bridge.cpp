// A reader module's read progress (reader_module.hpp): the sink of read_progress.hpp is the
// loading library's, per thread, so a module forwards to it instead of linking its own copy,
// which would count bytes no callback ever sees.
#include "io/read_progress.hpp"
#include "io/reader_module.hpp"

namespace saddle::io_detail {

const ReaderModuleHost* module::host = nullptr;

void read_progress_total(std::uint64_t bytes) noexcept { module::host->progress_total(bytes); }

void read_progress_add(std::uint64_t bytes) {
  if (const std::exception_ptr e = module::host->progress_add(bytes)) std::rethrow_exception(e);
}

}  // namespace saddle::io_detail
