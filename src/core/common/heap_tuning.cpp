#include "urgr/common/heap_tuning.hpp"

#include <malloc.h>

#include <climits>

namespace urgr {

bool keepFreedMemoryInHeap() {
  // A fixed mmap threshold (which also stops glibc from raising it after each free) and no trimming
  // of the heap's top.
  return mallopt(M_MMAP_THRESHOLD, static_cast<int>(kHeapBlockLimitBytes)) == 1 &&
         mallopt(M_TRIM_THRESHOLD, INT_MAX) == 1;
}

}  // namespace urgr
