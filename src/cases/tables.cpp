// The case tables compiled into the library (generated at build time by saddle_gen_tables).
#include <cstdint>

#include "cases/triangulation.hpp"

namespace saddle::cases {
namespace {
#include "case_tables.inc"
}  // namespace

const Tables& Tables::get() {
  static const Tables tables(kInfo, kEntries, sizeof(kEntries) / sizeof(kEntries[0]), kPool, kMasks, kApart, kMc, kGreedy,
                             kFallbacks);
  return tables;
}

}  // namespace saddle::cases
