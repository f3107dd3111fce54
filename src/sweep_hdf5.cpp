// results.h5 of a sweep, by HDF5's C API (Debian's libhdf5-dev).
#include "wingflock/sweep.hpp"

#include "wingflock/run_folder.hpp"

#include <fmt/format.h>
#include <hdf5.h>

#include <cstdlib>
#include <string>
#include <vector>

namespace wingflock {

namespace {

/// Closes an HDF5 handle at scope's end.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t), const std::string& what) : id_(id), close_(close) {
    if (id_ < 0) throw OutputError(what);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { close_(id_); }
  operator hid_t() const { return id_; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

void check(herr_t status, const std::string& what) {
  if (status < 0) throw OutputError(what);
}

/// A property list for datasets or groups without modification times, so that the same sweep
/// writes the same bytes.
hid_t no_times(hid_t cls) {
  const hid_t p = H5Pcreate(cls);
  if (p >= 0 && H5Pset_obj_track_times(p, 0) < 0) {
    H5Pclose(p);
    return -1;
  }
  return p;
}

/// The variable-length UTF-8 string type, for datasets and attributes of text.
hid_t utf8_type() {
  const hid_t type = H5Tcopy(H5T_C_S1);
  if (type >= 0 && (H5Tset_size(type, H5T_VARIABLE) < 0 || H5Tset_cset(type, H5T_CSET_UTF8) < 0)) {
    H5Tclose(type);
    return -1;
  }
  return type;
}

/// A one-dimensional dataset `name` of `values`, stored as `file_type`, given as `memory_type`.
template <class T>
void write_column(hid_t parent, const char* name, const std::vector<T>& values, hid_t file_type,
                  hid_t memory_type, const std::string& where) {
  const hsize_t n = values.size();
  Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose, where);
  const Handle dcpl(no_times(H5P_DATASET_CREATE), H5Pclose, where);
  Handle set(H5Dcreate2(parent, name, file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT), H5Dclose, where);
  if (n > 0) check(H5Dwrite(set, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), where);
}

void write_strings(hid_t parent, const char* name, const std::vector<std::string>& values,
                   const std::string& where) {
  const Handle type(utf8_type(), H5Tclose, where);
  std::vector<const char*> pointers;
  for (const std::string& v : values) pointers.push_back(v.c_str());
  write_column(parent, name, pointers, type, type, where);
}

void write_string_attribute(hid_t parent, const char* name, const std::string& value, const std::string& where) {
  const Handle type(utf8_type(), H5Tclose, where);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose, where);
  Handle attr(H5Acreate2(parent, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose, where);
  const char* text = value.c_str();
  check(H5Awrite(attr, type, &text), where);
}

/// A field as a number, or false where it is not one; empty is NaN.
bool as_number(const std::string& s, double& v) {
  if (s.empty()) {
    v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  char* end = nullptr;
  v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

}  // namespace

void write_sweep_hdf5(const std::filesystem::path& path, const SweepPlan& plan,
                      const std::vector<SweepPlan::Row>& rows_in) {
  const std::string where = path.string() + ": cannot write the HDF5 file";
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors become OutputError, not printouts
  std::vector<SweepPlan::Row> rows = rows_in;
  std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  const std::vector<std::string> columns = split_sweep_row(plan.header());
  std::vector<std::vector<std::string>> fields;
  for (const auto& r : rows) fields.push_back(split_sweep_row(r.text));

  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose, where);
  write_string_attribute(file, "sweep", plan.spec().text, where);
  const Handle gcpl(no_times(H5P_GROUP_CREATE), H5Pclose, where);
  {
    Handle results(H5Gcreate2(file, "results", H5P_DEFAULT, gcpl, H5P_DEFAULT), H5Gclose, where);
    std::string order;
    for (const std::string& c : columns) {
      if (!order.empty()) order += ',';
      order += c;
    }
    write_string_attribute(results, "columns", order, where);
    for (std::size_t c = 0; c < columns.size(); ++c) {
      std::vector<double> numbers;
      std::vector<std::int64_t> integers;
      bool numeric = true, integral = true;
      for (const auto& f : fields) {
        double v = 0.0;
        numeric = numeric && c < f.size() && as_number(f[c], v);
        integral = integral && numeric && !f[c].empty() && f[c].find_first_of(".eE") == std::string::npos;
        numbers.push_back(v);
        integers.push_back(integral ? std::strtoll(f[c].c_str(), nullptr, 10) : 0);
      }
      if (integral && !fields.empty()) {
        write_column(results, columns[c].c_str(), integers, H5T_STD_I64LE, H5T_NATIVE_INT64, where);
      } else if (numeric) {
        write_column(results, columns[c].c_str(), numbers, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, where);
      } else {
        std::vector<std::string> text;
        for (const auto& f : fields) text.push_back(c < f.size() ? f[c] : "");
        write_strings(results, columns[c].c_str(), text, where);
      }
    }
  }
  Handle cells(H5Gcreate2(file, "cells", H5P_DEFAULT, gcpl, H5P_DEFAULT), H5Gclose, where);
  std::vector<std::string> scenarios;
  const auto seeds = static_cast<std::int64_t>(plan.spec().seeds.size());
  for (std::int64_t first = 0; first < plan.runs(); first += seeds) scenarios.push_back(to_yaml(plan.scenario(first)));
  write_strings(cells, "scenario", scenarios, where);
}

}  // namespace wingflock
