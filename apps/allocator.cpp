// jemalloc's options for the programs CMake links against it (WINGFLOCK_JEMALLOC): every extent
// it maps on transparent huge pages.
//
// On virtual machines a fresh 4 KiB page can cost over 10 us to fault in. A 10^6-UAV run's
// large, short-lived buffers (the setup, the sparse lambda2 sample's factorisation and Lanczos
// basis) are fresh pages each time under glibc's malloc, which returns them to the kernel;
// jemalloc on huge pages faults far fewer in and keeps freed memory a while for the next
// allocation (docs/performance.md). The simulation's results do not depend on the allocator.
//
// jemalloc reads this string at start-up; MALLOC_CONF in the environment still overrides it.
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "thp:always,metadata_thp:auto";
}
