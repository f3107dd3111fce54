// wingflock._core: the C++ library as the Python package sees it. The package's Python layer
// (python/wingflock/__init__.py) shapes it into the public API; this file converts, and
// nothing here simulates anything the library does not.
#include "wingflock/batch.hpp"
#include "wingflock/metrics.hpp"
#include "wingflock/reproduce.hpp"
#include "wingflock/run.hpp"
#include "wingflock/run_folder.hpp"
#include "wingflock/scenario_io.hpp"
#include "wingflock/simulation.hpp"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <cmath>
#include <exception>
#include <memory>
#include <string>
#include <thread>
#include <tuple>
#include <utility>
#include <vector>

namespace py = pybind11;
using namespace wingflock;

namespace {

// ---------------------------------------------------------------------------------------------
// Errors: the library's exceptions as the package's own classes (wingflock/_errors.py), with
// their parts as attributes.

py::object error_class(const char* name) { return py::module_::import("wingflock._errors").attr(name); }

void translate_errors(std::exception_ptr p) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const ScenarioError& e) {
    const py::object error = error_class("ScenarioError")(e.what(), e.source, e.line, e.column,
                                                          e.key, e.problem);
    PyErr_SetObject(error.get_type().ptr(), error.ptr());
  } catch (const NumericalError& e) {
    const py::object error = error_class("NumericalError")(e.what(), e.step, e.t, e.uav, e.quantity);
    PyErr_SetObject(error.get_type().ptr(), error.ptr());
  }
}

// ---------------------------------------------------------------------------------------------
// Arrays. Views onto the library's vectors are read-only, and keep their owner alive.

/// A read-only array of doubles over memory that `owner` keeps alive.
py::array view(std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides, const void* first,
               py::handle owner) {
  py::array a(py::dtype::of<double>(), std::move(shape), std::move(strides),
              static_cast<const double*>(first), owner);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

/// (n, 3) doubles over n structs of three doubles (Eigen 3-vectors, commands).
template <class T>
py::array triples_view(const std::vector<T>& v, py::handle owner) {
  static_assert(sizeof(T) == 3 * sizeof(double));
  return view({static_cast<py::ssize_t>(v.size()), 3},
              {static_cast<py::ssize_t>(sizeof(T)), sizeof(double)}, v.data(), owner);
}
template <class T>
py::array triples_view(std::span<const T> v, py::handle owner) {
  static_assert(sizeof(T) == 3 * sizeof(double));
  return view({static_cast<py::ssize_t>(v.size()), 3},
              {static_cast<py::ssize_t>(sizeof(T)), sizeof(double)}, v.data(), owner);
}

/// (n,) doubles: one field of a vector of structs.
template <class T>
py::array field_view(const std::vector<T>& v, const double T::*field, py::handle owner) {
  const double* first = v.empty() ? nullptr : &(v.front().*field);
  return view({static_cast<py::ssize_t>(v.size())}, {static_cast<py::ssize_t>(sizeof(T))}, first, owner);
}

template <class T>
py::array_t<T> copy_of(std::span<const T> v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::array_t<double> copy_of(const Vec3& v) {
  py::array_t<double> a(3);
  for (int k = 0; k < 3; ++k) a.mutable_data()[k] = v[k];
  return a;
}

py::dict obstacle_dict(const Obstacle& o) {
  py::dict d;
  if (const auto* s = std::get_if<Sphere>(&o)) {
    d["shape"] = "sphere";
    d["center"] = copy_of(s->center);
    d["radius"] = s->radius;
  } else {
    const auto& c = std::get<Cylinder>(o);
    d["shape"] = "cylinder";
    d["axis"] = py::make_tuple(c.axis.x(), c.axis.y());
    d["radius"] = c.radius;
    d["bottom"] = c.bottom ? py::object(py::float_(*c.bottom)) : py::object(py::none());
    d["top"] = c.top ? py::object(py::float_(*c.top)) : py::object(py::none());
  }
  return d;
}

// ---------------------------------------------------------------------------------------------
// A flocking law written in Python: a callable asked once a step with the swarm's arrays.

class PythonLaw final : public SwarmLaw {
 public:
  PythonLaw(py::object fn, std::string name, const Scenario& scenario)
      : fn_(std::move(fn)), name_(std::move(name)) {
    py::list obstacles;
    for (const Obstacle& o : scenario.obstacles) obstacles.append(obstacle_dict(o));
    obstacles_ = obstacles;
  }
  ~PythonLaw() override {
    py::gil_scoped_acquire gil;  // the last copy of a scenario may go on any thread
    fn_ = py::object();
    obstacles_ = py::object();
  }

  std::string name() const override { return name_; }

  void accelerate(const SwarmInputs& in, std::span<Vec3> u) const override {
    py::gil_scoped_acquire gil;
    const std::size_t n = u.size();
    // The views are valid for the call only (the workspace's arrays): an owner that owns
    // nothing keeps numpy from copying them.
    static int nothing = 0;
    const py::capsule unowned(&nothing, [](void*) {});
    py::dict swarm;
    swarm["t"] = in.t;
    swarm["step"] = in.step;
    swarm["positions"] = triples_view(in.kin.q, unowned);
    swarm["velocities"] = triples_view(in.kin.p, unowned);
    swarm["indptr"] = copy_of<std::int64_t>(in.graph.offsets);
    swarm["indices"] = copy_of<std::int32_t>(in.graph.indices);
    if (in.id.empty()) {
      py::array_t<std::int32_t> ids(static_cast<py::ssize_t>(n));
      for (std::size_t k = 0; k < n; ++k) ids.mutable_data()[k] = static_cast<std::int32_t>(k);
      swarm["ids"] = ids;
    } else {
      swarm["ids"] = copy_of<std::int32_t>(in.id);
    }
    swarm["leader_position"] = copy_of(in.leader.q);
    swarm["leader_velocity"] = copy_of(in.leader.p);
    swarm["obstacles"] = obstacles_;
    try {
      const py::object returned = fn_(swarm);
      const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(returned);
      if (!a || a.ndim() != 2 || a.shape(0) != static_cast<py::ssize_t>(n) || a.shape(1) != 3) {
        throw py::value_error(shape_message(returned, n));
      }
      const double* data = a.data();
      for (std::size_t i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
          if (!std::isfinite(data[3 * i + static_cast<std::size_t>(k)])) {
            throw py::value_error("the controller returned a non-finite acceleration for the UAV "
                                  "in slot " + std::to_string(i) + " (UAV " +
                                  std::to_string(in.id.empty() ? i : static_cast<std::size_t>(in.id[i])) +
                                  "), component " + std::to_string(k));
          }
        }
        u[i] = Vec3(data[3 * i], data[3 * i + 1], data[3 * i + 2]);
      }
    } catch (py::error_already_set& e) {
      fail(e, in);
    } catch (const py::builtin_exception& e) {
      e.set_error();
      py::error_already_set raised;
      fail(raised, in);
    }
  }

 private:
  static std::string shape_message(const py::object& returned, std::size_t n) {
    std::string shape = "not an array of numbers";
    if (py::isinstance<py::array>(returned)) shape = py::str(returned.attr("shape"));
    return "the controller returned " + shape + " (expected an array of shape (" + std::to_string(n) +
           ", 3): one acceleration a UAV, in m/s^2)";
  }

  /// Raises ControllerError naming the step, chained to what the controller raised (its
  /// traceback included), and leaves the step through the library unchanged.
  [[noreturn]] void fail(py::error_already_set& e, const SwarmInputs& in) const {
    const std::string message = "the controller `" + name_ + "` failed at step " +
                                std::to_string(in.step) + " (t = " + py::str(py::float_(in.t)).cast<std::string>() +
                                " s)";
    py::raise_from(e, error_class("ControllerError").ptr(), message.c_str());
    throw py::error_already_set();
  }

  py::object fn_;
  std::string name_;
  py::object obstacles_;
};

/// The scenario with the Python law attached, where one is given.
Scenario with_law(const Scenario& scenario, const py::object& law, const std::string& name) {
  Scenario sc = scenario;
  if (!law.is_none()) {
    sc.control.flocking = &external_law();
    sc.control.external = std::make_shared<PythonLaw>(law, name, scenario);
  }
  return sc;
}

// ---------------------------------------------------------------------------------------------
// Whole runs: computed without the GIL, converted with it.

struct RunOutput {
  std::string summary;                 // summary.json's text
  std::vector<StepMetrics> series;
  std::vector<double> snapshot_t;      // (snapshots)
  std::vector<StateRow> rows;          // (snapshots x n_uav), UAV order
  std::vector<RunWarning> warnings;
  std::uint64_t state_hash = 0;
  double wall_time_s = 0.0;
};

RunOutput run_one(const Scenario& sc, bool measure_beside) {
  RunOutput out;
  const OutputParams& o = sc.output;
  if (records_snapshot(sc, 0)) {  // room for every snapshot: no copy while the run goes
    const auto snapshots = static_cast<std::size_t>(sc.simulation.steps() / o.states_every + 2);
    out.snapshot_t.reserve(snapshots);
    out.rows.reserve(snapshots * static_cast<std::size_t>(sc.swarm.n_uav));
  }
  RunHooks hooks;
  hooks.measure_beside = measure_beside;
  hooks.on_snapshot = [&, ws = make_workspace(sc), rows = std::vector<StateRow>()](const SwarmState& s) mutable {
    if (!records_snapshot(sc, s.step)) return;
    state_rows(sc, s, ws, rows);
    out.snapshot_t.push_back(s.t);
    out.rows.insert(out.rows.end(), rows.begin(), rows.end());
  };
  RunResult result = simulate(sc, hooks);
  out.summary = summary_json(sc, result);
  out.series = std::move(result.series);
  out.warnings = run_warnings(sc, result);
  out.state_hash = result.state_hash;
  out.wall_time_s = result.wall_time_s;
  return out;
}

py::dict to_python(const Scenario& sc, RunOutput&& out) {
  py::dict d;
  d["summary"] = out.summary;
  py::dict series;
  for (const SeriesColumn& c : timeseries_columns()) {
    py::array_t<double> a(static_cast<py::ssize_t>(out.series.size()));
    double* data = a.mutable_data();
    for (std::size_t k = 0; k < out.series.size(); ++k) data[k] = c.value(out.series[k]);
    series[c.name] = a;
  }
  d["series"] = series;
  const auto snapshots = static_cast<py::ssize_t>(out.snapshot_t.size());
  const auto n_uav = static_cast<py::ssize_t>(sc.swarm.n_uav);
  py::dict states;
  states["t"] = copy_of<double>(out.snapshot_t);
  const auto column = [&](auto get) {
    py::array_t<double> a({snapshots, n_uav});
    double* data = a.mutable_data();
    for (std::size_t k = 0; k < out.rows.size(); ++k) data[k] = get(out.rows[k]);
    return a;
  };
  states["x"] = column([](const StateRow& r) { return r.uav.x; });
  states["y"] = column([](const StateRow& r) { return r.uav.y; });
  states["h"] = column([](const StateRow& r) { return r.uav.h; });
  states["V"] = column([](const StateRow& r) { return r.uav.V; });
  states["psi"] = column([](const StateRow& r) { return r.uav.psi; });
  states["hdot"] = column([](const StateRow& r) { return r.uav.hdot; });
  states["V_c"] = column([](const StateRow& r) { return r.command.V_c; });
  states["psi_c"] = column([](const StateRow& r) { return r.command.psi_c; });
  states["h_c"] = column([](const StateRow& r) { return r.command.h_c; });
  states["nu"] = column([](const StateRow& r) { return r.nu; });
  d["states"] = states;
  py::list warnings;
  for (const RunWarning& w : out.warnings) warnings.append(py::make_tuple(w.kind, w.message));
  d["warnings"] = warnings;
  d["state_hash"] = out.state_hash;
  d["wall_time_s"] = out.wall_time_s;
  return d;
}

py::dict run(const Scenario& scenario, const py::object& law, const std::string& law_name) {
  const Scenario sc = with_law(scenario, law, law_name);
  validate_scenario(sc);
  RunOutput out;
  {
    py::gil_scoped_release release;
    out = run_one(sc, true);
  }
  return to_python(sc, std::move(out));
}

/// Runs every job on `threads` threads (0: one a core) without the GIL; results by job.
py::list run_many(const std::vector<Scenario>& scenarios, const std::vector<py::object>& laws,
                  const std::vector<std::string>& law_names, unsigned threads) {
  std::vector<Scenario> jobs;
  for (std::size_t k = 0; k < scenarios.size(); ++k) {
    jobs.push_back(with_law(scenarios[k], laws[k], law_names[k]));
    validate_scenario(jobs.back());
  }
  std::vector<RunOutput> outputs(jobs.size());
  std::vector<std::exception_ptr> errors(jobs.size());
  {
    py::gil_scoped_release release;
    if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
    threads = std::min<unsigned>(threads, static_cast<unsigned>(std::max<std::size_t>(1, jobs.size())));
    std::atomic<std::size_t> next{0};
    const auto work = [&] {
      for (std::size_t k; (k = next.fetch_add(1)) < jobs.size();) {
        try {
          outputs[k] = run_one(jobs[k], false);  // the runs already share the cores
        } catch (...) {
          errors[k] = std::current_exception();
          next = jobs.size();  // no new job: the first error is the batch's
        }
      }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (std::thread& t : pool) t.join();
  }
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  py::list results;
  for (std::size_t k = 0; k < jobs.size(); ++k) results.append(to_python(jobs[k], std::move(outputs[k])));
  return results;
}

// ---------------------------------------------------------------------------------------------
// Step by step.

py::dict metrics_dict(const StepMetrics& m) {
  py::dict d;
  for (const SeriesColumn& c : timeseries_columns()) d[c.name] = c.value(m);
  return d;
}

/// A swarm stepped from Python. The observation (positions, velocities, commands, ... in UAV
/// order) lives in buffers of its own, refreshed after each step once anything has looked at
/// it, so that the arrays handed out stay valid and at the same address.
class Simulation {
 public:
  Simulation(const Scenario& scenario, std::uint64_t seed, const py::object& law,
             const std::string& law_name)
      : sc_(with_law(scenario, law, law_name)), python_law_(!law.is_none()) {
    validate_scenario(sc_);
    state_ = initial_state(sc_, seed);
    ws_ = make_workspace(sc_);
    observe_ws_ = make_workspace(sc_);
  }

  void step(std::int64_t n) {
    if (n < 0) throw py::value_error("step: n must be >= 0, not " + std::to_string(n));
    if (python_law_) {
      for (std::int64_t k = 0; k < n; ++k) step_once();
    } else {
      py::gil_scoped_release release;
      for (std::int64_t k = 0; k < n; ++k) step_once();
    }
    if (observed_) observe();
  }

  double t() const { return state_.t; }
  std::int64_t step_index() const { return state_.step; }
  std::int64_t n_uav() const { return static_cast<std::int64_t>(state_.uav.size()); }

  /// The observation's buffers, refreshed now and after every later step: the sensing, and
  /// the commands once they have been asked for.
  const Workspace& observed(bool with_commands = false) {
    if (!observed_ || (with_commands && !commands_observed_)) {
      observed_ = true;
      commands_observed_ = commands_observed_ || with_commands;
      observe();
    }
    return observe_ws_;
  }
  const std::vector<VehicleState>& observed_states() {
    (void)observed();
    return observe_state_.uav;
  }

  py::tuple graph() {
    const Workspace& ws = observed();
    return py::make_tuple(copy_of<std::int64_t>(ws.graph.offsets.empty() ? rows_.offsets : ws.graph.offsets),
                          copy_of<std::int32_t>(ws.graph.offsets.empty() ? rows_.indices : ws.graph.indices));
  }

  py::object metrics() {
    if (!stepped_) return py::none();
    // The step just taken: its snapshot's sensing is still in the workspace, the states it
    // started from in ws.next.
    const StepMetrics m = measure_step(sc_, view_of_step(ws_, state_.t - sc_.simulation.dt, state_.uav),
                                       scratch_);
    return metrics_dict(m);
  }

  SwarmState state() const { return state_; }
  void set_state(const SwarmState& s) {
    if (s.initial_size() != static_cast<std::size_t>(sc_.swarm.n_uav)) {
      throw py::value_error("set_state: a state of " + std::to_string(s.initial_size()) +
                            " UAVs for a simulation of " + std::to_string(sc_.swarm.n_uav) + " UAVs");
    }
    (void)uav_slots(s);  // the ids are distinct UAVs of the swarm
    state_ = s;
    stepped_ = false;
    if (observed_) observe();
  }

  const Scenario& scenario() const { return sc_; }

 private:
  void step_once() {
    wingflock::step(sc_, state_, ws_);
    stepped_ = true;
  }

  /// The current snapshot in UAV order into the observation's own buffers, sensed and (once
  /// asked for) commanded as the next step will: bit for bit where the slots are the UAVs
  /// (below 256). Commanding calls the flocking law, a Python controller too: it is not
  /// called for the sensing alone.
  void observe() {
    observe_state_.step = state_.step;
    observe_state_.t = state_.t;
    observe_state_.uav.clear();
    observe_state_.nu.clear();
    for (const std::int32_t k : uav_slots(state_)) {
      if (k < 0) continue;  // lost: the UAVs left, in id order
      observe_state_.uav.push_back(state_.uav[static_cast<std::size_t>(k)]);
      observe_state_.nu.push_back(state_.nu[static_cast<std::size_t>(k)]);
    }
    if (commands_observed_) {
      compute_commands(sc_, observe_state_, observe_ws_);
    } else {
      sense_snapshot(sc_, observe_state_, observe_ws_);
    }
    if (observe_ws_.graph.offsets.empty()) graph_from_bits(observe_ws_.graph_bits, rows_);
  }

  Scenario sc_;
  bool python_law_;
  SwarmState state_;
  Workspace ws_;
  MeasureScratch scratch_;
  bool stepped_ = false;
  bool observed_ = false;
  bool commands_observed_ = false;
  SwarmState observe_state_;
  Workspace observe_ws_;
  NeighborGraph rows_;  // the graph as rows where the observation's sensing left bits
};

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "wingflock's C++ core; use the `wingflock` package";
  py::register_exception_translator(translate_errors);

  py::class_<Scenario>(m, "Scenario")
      .def("to_yaml", [](const Scenario& s) { return to_yaml(s); })
      .def_property_readonly("name", [](const Scenario& s) { return s.name; })
      .def_property_readonly("n_uav", [](const Scenario& s) { return s.swarm.n_uav; })
      .def_property_readonly("seed", [](const Scenario& s) { return s.simulation.seed; })
      .def_property_readonly("dt", [](const Scenario& s) { return s.simulation.dt; })
      .def_property_readonly("steps", [](const Scenario& s) { return s.simulation.steps(); })
      .def_property_readonly("variant", [](const Scenario& s) { return variant_name(s.control); })
      .def(py::pickle([](const Scenario& s) { return to_yaml(s); },
                      [](const std::string& yaml) { return load_scenario_text(yaml, "pickled scenario"); }));

  py::class_<SwarmState>(m, "State")
      .def_property_readonly("step", [](const SwarmState& s) { return s.step; })
      .def_property_readonly("t", [](const SwarmState& s) { return s.t; })
      .def_property_readonly("hash", [](const SwarmState& s) { return hash_state(s); });

  // Overrides as (path, YAML value, what gave it: "" for `--set path=value`).
  using Overrides = std::vector<std::tuple<std::string, std::string, std::string>>;
  const auto overrides_of = [](const Overrides& items) {
    std::vector<Override> out;
    for (const auto& [path, value, flag] : items) out.push_back({path, value, flag});
    return out;
  };
  m.def("load_scenario_file", [overrides_of](const std::string& path, const Overrides& o) {
    return load_scenario_file(path, overrides_of(o));
  });
  m.def("load_scenario_text",
        [overrides_of](const std::string& text, const std::string& origin, const Overrides& o) {
          return load_scenario_text(text, origin, overrides_of(o));
        });
  m.def("parse_override", [](const std::string& text) {
    const Override o = parse_override(text);
    return std::make_pair(o.path, o.value);
  });
  m.def("method_overrides", [](const std::string& method) {
    std::vector<std::pair<std::string, std::string>> out;
    for (const Override& o : method_overrides(method)) out.emplace_back(o.path, o.value);
    return out;
  });
  m.def("laws", [] {
    py::list out;
    for (const LawInfo& law : laws()) {
      py::list parameters;
      for (const LawParameter& p : law.parameters) {
        parameters.append(py::dict(py::arg("key") = p.key, py::arg("expected") = p.expected,
                                   py::arg("default") = p.default_value, py::arg("unit") = p.unit,
                                   py::arg("doc") = p.doc));
      }
      out.append(py::dict(py::arg("name") = law.name,
                          py::arg("kind") = law.kind == LawKind::flocking ? "flocking" : "avoidance",
                          py::arg("summary") = law.summary, py::arg("parameters") = parameters));
    }
    return out;
  });
  m.def("paper_table3", [] {
    py::list out;
    for (const PaperCell& c : paper_table3()) {
      out.append(py::dict(py::arg("case") = c.scenario, py::arg("method") = c.method,
                          py::arg("kappa_bar") = c.kappa_bar, py::arg("e_q_bar") = c.e_q_bar,
                          py::arg("e_h_bar") = c.e_h_bar, py::arg("Lambda") = c.Lambda));
    }
    return out;
  });
  m.def("timeseries_columns", [] {
    py::list names;
    for (const SeriesColumn& c : timeseries_columns()) names.append(c.name);
    return names;
  });
  m.def("run", &run);
  m.def("run_many", &run_many);

  py::class_<Simulation>(m, "Simulation")
      .def(py::init<const Scenario&, std::uint64_t, const py::object&, const std::string&>())
      .def("step", &Simulation::step)
      .def_property_readonly("t", &Simulation::t)
      .def_property_readonly("step_index", &Simulation::step_index)
      .def_property_readonly("n_uav", &Simulation::n_uav)
      .def_property_readonly("scenario", &Simulation::scenario)
      .def_property_readonly("positions", [](py::object self) {
        return triples_view(self.cast<Simulation&>().observed().q, self);
      })
      .def_property_readonly("velocities", [](py::object self) {
        return triples_view(self.cast<Simulation&>().observed().p, self);
      })
      .def_property_readonly("headings", [](py::object self) {
        return field_view(self.cast<Simulation&>().observed_states(), &VehicleState::psi, self);
      })
      .def_property_readonly("airspeeds", [](py::object self) {
        return field_view(self.cast<Simulation&>().observed_states(), &VehicleState::V, self);
      })
      .def_property_readonly("climb_rates", [](py::object self) {
        return field_view(self.cast<Simulation&>().observed_states(), &VehicleState::hdot, self);
      })
      .def_property_readonly("commands", [](py::object self) {
        return triples_view(self.cast<Simulation&>().observed(true).command, self);
      })
      .def_property_readonly("leader", [](py::object self) {
        const LeaderSample& l = self.cast<Simulation&>().observed().leader;
        return py::make_tuple(copy_of(l.q), copy_of(l.p));
      })
      .def("graph", &Simulation::graph)
      .def("metrics", &Simulation::metrics)
      .def("state", &Simulation::state)
      .def("set_state", &Simulation::set_state);
}
