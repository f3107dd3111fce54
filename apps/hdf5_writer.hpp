#pragma once
/// The entry point of libwingflock_h5writer.so (apps/hdf5_writer.cpp): write_sweep_hdf5 behind
/// a plain function, loaded by `wingflock sweep` only when it writes results.h5. Both sides
/// are built together, so C++ types cross it.

#include "wingflock/sweep.hpp"

#include <string>
#include <vector>

extern "C" {
/// 0 on success; otherwise 1 with the message in *error.
int wingflock_write_sweep_hdf5(const char* path, const wingflock::SweepPlan* plan,
                               const std::vector<wingflock::SweepPlan::Row>* rows, std::string* error);
}
