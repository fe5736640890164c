// Entry point of the `tress` command; everything is in reyes/cli*.cpp. It also sets glibc's
// allocator up for a renderer: by default glibc hands the top of a heap back to the kernel once
// 128 KB of it are free and serves large blocks with their own mmap, so the per-band bucket
// lists, shaded grids and scratch arrays that are freed and allocated again band after band are
// page-faulted (and zeroed by the kernel) each time: ~0.2-0.3 CPU-s of system time on the
// 100k-strand pipeline frame. Keeping freed memory for reuse costs a little peak RSS (measured
// +0-15 MB of ~330 MB there, fragmentation), nothing of what is live at once.
#include "reyes/cli.h"

#include <malloc.h>

int main(int argc, char** argv) {
    // Trim only beyond 1 GB free; blocks up to 32 MB (glibc's largest setting) from the heap.
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    return tress::cli::run(argc, argv);
}
