// Keeping freed memory in the process heap. glibc gives large freed blocks (an image, a net's blob)
// back to the kernel, and every later allocation of that size page-faults its memory in again: on
// these machines that was ~15 ms of every 416-pixel detector pass (resize + convert of one frame:
// 18 ms with fresh buffers, 3 ms with reused ones; a whole pass 102 -> 79 ms). training/ found the
// same for PyTorch (training/README.md). RSS then stays at its peak instead of shrinking.
#pragma once

namespace urgr {

/// Process-wide: large allocations come from the heap and freed memory is not trimmed. Call once at
/// start-up of an executable that runs the nets; returns false when the C library refused.
bool keepFreedMemoryInHeap();

}  // namespace urgr
