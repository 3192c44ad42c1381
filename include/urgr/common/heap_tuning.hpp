// Keeping freed memory in the process heap. glibc gives large freed blocks (an image, a net's blob)
// back to the kernel, and every later allocation of that size page-faults its memory in again: that
// was ~15 ms of every 416-pixel detector pass (resize + convert of one frame: 18 ms with fresh
// buffers, 3 ms with reused ones; a whole pass 102 -> 79 ms). RSS then stays at its peak instead of
// shrinking, so blocks of kHeapBlockLimitBytes and more (no 640x480 frame, blob or layer comes near
// it; an oversized camera frame or message does) still come from mmap and go back to the kernel when
// freed: one huge input must not leave the process hundreds of MB larger for the rest of its run.
#pragma once

#include <cstddef>

namespace urgr {

/// Blocks at least this large are mapped on their own and unmapped when freed (glibc's upper limit
/// for the mmap threshold on 64-bit).
constexpr std::size_t kHeapBlockLimitBytes = 32u * 1024u * 1024u;

/// Process-wide: allocations below kHeapBlockLimitBytes come from the heap and freed memory is not
/// trimmed. Call once at start-up of an executable that runs the nets; returns false when the C
/// library refused.
bool keepFreedMemoryInHeap();

}  // namespace urgr
