// jemalloc's options for the programs CMake links against it (WINGFLOCK_JEMALLOC): every extent
// it maps on transparent huge pages.
//
// On the project's VM a fresh 4 KiB page costs about 13 us to fault in (1 GiB: 3.5 s; on
// madvised huge pages 0.06 s). A 10^6-UAV run's large, short-lived buffers (the setup, the
// sparse lambda2 sample's factorisation and Lanczos basis) are fresh pages each time under
// glibc's malloc: 500 000 faults in an 80-step run with two lambda2 samples
// (docs/performance.md, "A run's steps, one after another"). jemalloc on huge pages also
// keeps freed memory a while for the next allocation. The simulation's results do not depend
// on the allocator.
//
// jemalloc reads this string at start-up; MALLOC_CONF in the environment still overrides it.
extern "C" {
extern const char* malloc_conf;
const char* malloc_conf = "thp:always,metadata_thp:auto";
}
