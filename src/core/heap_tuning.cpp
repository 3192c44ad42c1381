#include "urgr/heap_tuning.hpp"

#include <malloc.h>

#include <climits>

namespace urgr {

bool keepFreedMemoryInHeap() {
  // No mmap'ed blocks (they are unmapped on free) and no trimming of the heap's top.
  return mallopt(M_MMAP_MAX, 0) == 1 && mallopt(M_TRIM_THRESHOLD, INT_MAX) == 1;
}

}  // namespace urgr
