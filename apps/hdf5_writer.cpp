// libwingflock_h5writer.so: results.h5 of a sweep (write_sweep_hdf5, src/sweep_hdf5.cpp), in a
// plugin that `wingflock sweep` loads when it writes one. Linked into the program, HDF5 and
// the libraries it brings (curl, crypto, ...: 33 of them) would add about 9 ms to the start of
// every `wingflock` process (measured here: 15.5 ms against 6.3 ms for `--version`).
#include "hdf5_writer.hpp"

#include "wingflock/sweep.hpp"

#include <exception>

extern "C" int wingflock_write_sweep_hdf5(const char* path, const wingflock::SweepPlan* plan,
                                          const std::vector<wingflock::SweepPlan::Row>* rows,
                                          std::string* error) {
  try {
    wingflock::write_sweep_hdf5(path, *plan, *rows);
    return 0;
  } catch (const std::exception& e) {
    *error = e.what();
    return 1;
  }
}
