// libwingflock_mpi.so: the MPI calls of `wingflock sweep` (apps/mpi_transport.hpp).
#include "mpi_transport.hpp"

#include <mpi.h>

#include <climits>

namespace {

int init(int* argc, char*** argv) { return MPI_Init(argc, argv) == MPI_SUCCESS ? 0 : 1; }

int rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

int size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

void send(int to, int tag, const char* data, std::size_t bytes) {
  // Rows and batches are small; a message past INT_MAX bytes is a bug, which MPI reports.
  MPI_Send(data, static_cast<int>(bytes < INT_MAX ? bytes : INT_MAX), MPI_CHAR, to, tag, MPI_COMM_WORLD);
}

int probe(int wait, int* source, int* tag, std::size_t* bytes) {
  MPI_Status status;
  int found = 1;
  if (wait) {
    MPI_Probe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &status);
  } else {
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &found, &status);
  }
  if (!found) return 0;
  int count = 0;
  MPI_Get_count(&status, MPI_CHAR, &count);
  *source = status.MPI_SOURCE;
  *tag = status.MPI_TAG;
  *bytes = static_cast<std::size_t>(count);
  return 1;
}

void recv(int source, int tag, char* data, std::size_t bytes) {
  MPI_Recv(data, static_cast<int>(bytes), MPI_CHAR, source, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
}

void finalize() { MPI_Finalize(); }

void abort(int code) { MPI_Abort(MPI_COMM_WORLD, code); }

constexpr WingflockMpi table{init, rank, size, send, probe, recv, finalize, abort};

}  // namespace

extern "C" const WingflockMpi* wingflock_mpi() { return &table; }
