#pragma once
/// The MPI calls `wingflock sweep` makes, behind a plain C table: they live in
/// libwingflock_mpi.so (apps/mpi_transport.cpp), which the program loads only when it runs
/// under mpirun. Linking MPI into the program itself would add its libraries' loading (about
/// 3 ms here) to the start of every `wingflock` process.

#include <cstddef>

extern "C" {

struct WingflockMpi {
  int (*init)(int* argc, char*** argv);  ///< MPI_Init; 0 on success
  int (*rank)();
  int (*size)();
  /// Sends `size` bytes with `tag` to rank `to` (blocking).
  void (*send)(int to, int tag, const char* data, std::size_t size);
  /// Waits for a message (or, with wait = 0, looks for one); fills its source, tag and size
  /// and returns 1, or returns 0 where none is waiting.
  int (*probe)(int wait, int* source, int* tag, std::size_t* size);
  /// Receives the message probe found.
  void (*recv)(int source, int tag, char* data, std::size_t size);
  void (*finalize)();
  void (*abort)(int code);
};

/// The table, from the plugin.
const WingflockMpi* wingflock_mpi();
}
