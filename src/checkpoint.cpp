#include "checkpoint.hpp"

#include <algorithm>
#include <cstring>
#include <type_traits>

namespace wingflock::detail {

namespace {

constexpr std::string_view magic = "WFCHECK\n";

static_assert(std::is_trivially_copyable_v<VehicleState> && sizeof(VehicleState) == 6 * sizeof(double));
static_assert(std::is_trivially_copyable_v<RunMetrics>);

class Writer {
 public:
  template <class T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&value), sizeof value);
  }
  template <class T>
  void put_all(const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    put(static_cast<std::uint64_t>(values.size()));
    if (!values.empty()) bytes_.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
  }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

class Reader {
 public:
  explicit Reader(std::string_view bytes) : bytes_(bytes) {}
  template <class T>
  T get() {
    T value;
    take(&value, sizeof value);
    return value;
  }
  template <class T>
  std::vector<T> get_all(std::uint64_t most) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto count = get<std::uint64_t>();
    if (count > most) throw CheckpointFormatError("a count of " + std::to_string(count) + " where at most " + std::to_string(most) + " fit");
    std::vector<T> values(count);
    take(values.data(), count * sizeof(T));
    return values;
  }
  [[nodiscard]] std::size_t left() const { return bytes_.size() - at_; }

 private:
  void take(void* out, std::size_t size) {
    if (size > left()) throw CheckpointFormatError("the file is cut short");
    if (size == 0) return;  // an empty vector's data() may be null, which memcpy must not get
    std::memcpy(out, bytes_.data() + at_, size);
    at_ += size;
  }
  std::string_view bytes_;
  std::size_t at_ = 0;
};

}  // namespace

std::uint64_t fnv1a(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ull;
  }
  return h;
}

std::string encode_checkpoint(const CheckpointFile& file) {
  const SwarmState& s = file.run.state;
  const RunMetricsAccumulator::Sums& m = file.run.metrics;
  Writer w;
  w.bytes().append(magic);
  w.put(CheckpointFile::version);
  w.put(file.scenario_key);
  w.put(file.every);
  w.put(static_cast<std::int64_t>(s.initial_size()));
  w.put(static_cast<std::int64_t>(s.uav.size()));
  w.put(s.step);
  w.put(s.t);
  w.put_all(s.uav);
  w.put_all(s.nu);
  w.put_all(s.id);
  std::vector<float> anchor;  // flat: Eigen's vectors are not trivially copyable
  anchor.reserve(3 * s.anchor.size());
  for (const Eigen::Vector3f& a : s.anchor) anchor.insert(anchor.end(), {a.x(), a.y(), a.z()});
  w.put_all(anchor);
  w.put(s.anchor_key);
  w.put(s.seed);
  w.put_all(s.wind.filter);
  w.put_all(s.failures.at);
  w.put_all(s.failures.mode);
  w.put_all(s.failures.held);
  w.put_all(s.comms.gps_bias);
  w.put(static_cast<std::uint64_t>(s.comms.sent.size()));
  for (const Broadcast& b : s.comms.sent) {
    w.put(b.step);
    w.put_all(b.q);
    w.put_all(b.p);
    w.put_all(b.from.offsets);
    w.put_all(b.from.indices);
    w.put_all(b.arrives);
  }
  w.put(m.sum);
  w.put(m.degree_sum);
  w.put(m.lambda2_steps);
  w.put(m.connected_steps);
  std::vector<std::int32_t> pairs;  // flat: std::pair is not trivially copyable
  for (const auto& [i, j] : m.pairs) pairs.insert(pairs.end(), {i, j});
  w.put_all(pairs);
  w.put(static_cast<std::uint64_t>(m.incursions.size()));
  for (const ObstacleIncursions& o : m.incursions) {
    w.put(o.obstacle);
    w.put(o.uav_steps);
    w.put(o.deepest);
    w.put(o.first_t);
    w.put_all(o.uavs);
  }
  w.put(file.timeseries_bytes);
  w.put(file.states_bytes);
  w.put(fnv1a(w.bytes()));
  return std::move(w.bytes());
}

CheckpointFile decode_checkpoint(std::string_view bytes) {
  if (bytes.size() < magic.size() + sizeof(std::uint32_t) || bytes.substr(0, magic.size()) != magic) {
    throw CheckpointFormatError("not a wingflock checkpoint");
  }
  if (bytes.size() < magic.size() + sizeof(std::uint32_t) + sizeof(std::uint64_t)) {
    throw CheckpointFormatError("the file is cut short");
  }
  Reader r(bytes.substr(magic.size()));
  const auto version = r.get<std::uint32_t>();
  if (version != CheckpointFile::version) {
    throw CheckpointFormatError("version " + std::to_string(version) + ", where this wingflock reads version " +
                                std::to_string(CheckpointFile::version));
  }
  const std::string_view body = bytes.substr(0, bytes.size() - sizeof(std::uint64_t));
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + body.size(), sizeof stored);
  if (stored != fnv1a(body)) throw CheckpointFormatError("its checksum does not match (cut short or altered)");

  CheckpointFile file;
  SwarmState& s = file.run.state;
  RunMetricsAccumulator::Sums& m = file.run.metrics;
  file.scenario_key = r.get<std::uint64_t>();
  file.every = r.get<std::int64_t>();
  const auto initial = r.get<std::int64_t>();
  const auto n = r.get<std::int64_t>();
  if (n < 0 || initial < n) throw CheckpointFormatError("a negative swarm size, or more UAVs than it started with");
  const auto most = static_cast<std::uint64_t>(initial);  // arrays by UAV id
  const auto flying = static_cast<std::uint64_t>(n);      // arrays by slot
  s.step = r.get<std::int64_t>();
  s.t = r.get<double>();
  s.uav = r.get_all<VehicleState>(flying);
  s.nu = r.get_all<double>(flying);
  s.id = r.get_all<std::int32_t>(flying);
  const auto anchor = r.get_all<float>(3 * flying);
  if (anchor.size() % 3 != 0) throw CheckpointFormatError("a third of an anchor");
  for (std::size_t k = 0; k < anchor.size(); k += 3) s.anchor.emplace_back(anchor[k], anchor[k + 1], anchor[k + 2]);
  s.anchor_key = r.get<std::uint64_t>();
  s.seed = r.get<std::uint64_t>();
  s.wind.filter = r.get_all<double>(5 * most);
  s.failures.at = r.get_all<double>(most);
  s.failures.mode = r.get_all<FailureMode>(most);
  s.failures.held = r.get_all<Command>(most);
  if (s.failures.mode.size() != s.failures.at.size() || s.failures.held.size() != s.failures.at.size() ||
      (!s.failures.at.empty() && s.failures.at.size() != most) ||
      std::any_of(s.failures.mode.begin(), s.failures.mode.end(),
                  [](FailureMode mode) {
                    return mode != FailureMode::silent && mode != FailureMode::frozen && mode != FailureMode::lost;
                  })) {
    throw CheckpointFormatError("failures for another swarm size");
  }
  if (!s.wind.filter.empty() && s.wind.filter.size() != 5 * most) {
    throw CheckpointFormatError("turbulence filters for another swarm size");
  }
  s.comms.gps_bias = r.get_all<double>(3 * most);
  const auto broadcasts = r.get<std::uint64_t>();
  if (broadcasts > r.left()) throw CheckpointFormatError("a count of " + std::to_string(broadcasts) + " broadcasts");
  for (std::uint64_t k = 0; k < broadcasts; ++k) {
    Broadcast b;
    b.step = r.get<std::int64_t>();
    b.q = r.get_all<double>(3 * most);
    b.p = r.get_all<double>(3 * most);
    b.from.offsets = r.get_all<std::int64_t>(most + 1);
    b.from.indices = r.get_all<std::int32_t>(r.left() / sizeof(std::int32_t));
    b.arrives = r.get_all<std::int32_t>(r.left() / sizeof(std::int32_t));
    const bool rows_fit = b.from.offsets.size() == most + 1 && b.from.offsets.front() == 0 &&
                          std::is_sorted(b.from.offsets.begin(), b.from.offsets.end()) &&
                          static_cast<std::uint64_t>(b.from.offsets.back()) == b.from.indices.size();
    const bool ids_fit = std::all_of(b.from.indices.begin(), b.from.indices.end(),
                                     [&](std::int32_t j) { return j >= 0 && static_cast<std::uint64_t>(j) < most; });
    if (b.q.size() != 3 * most || b.p.size() != 3 * most || !rows_fit || !ids_fit ||
        b.arrives.size() != b.from.indices.size()) {
      throw CheckpointFormatError("a broadcast of another swarm");
    }
    s.comms.sent.push_back(std::move(b));
  }
  if (!s.comms.gps_bias.empty() && s.comms.gps_bias.size() != 3 * most) {
    throw CheckpointFormatError("GPS biases for another swarm size");
  }
  if (s.uav.size() != flying || s.nu.size() != flying || (!s.id.empty() && s.id.size() != flying) ||
      (!s.anchor.empty() && s.anchor.size() != flying) || s.initial_size() != most) {
    throw CheckpointFormatError("states for another swarm size");
  }
  try {
    (void)uav_slots(s);  // the ids are distinct UAVs of the swarm
  } catch (const std::invalid_argument& e) {
    throw CheckpointFormatError(e.what());
  }
  m.sum = r.get<RunMetrics>();
  m.degree_sum = r.get<double>();
  m.lambda2_steps = r.get<std::int64_t>();
  m.connected_steps = r.get<std::int64_t>();
  const auto pairs = r.get_all<std::int32_t>(r.left() / sizeof(std::int32_t));
  if (pairs.size() % 2 != 0) throw CheckpointFormatError("half a colliding pair");
  for (std::size_t k = 0; k < pairs.size(); k += 2) m.pairs.emplace_back(pairs[k], pairs[k + 1]);
  const auto entered = r.get<std::uint64_t>();
  if (entered > r.left()) throw CheckpointFormatError("a count of " + std::to_string(entered) + " obstacles entered");
  for (std::uint64_t k = 0; k < entered; ++k) {
    ObstacleIncursions o;
    o.obstacle = r.get<std::int32_t>();
    o.uav_steps = r.get<std::int64_t>();
    o.deepest = r.get<double>();
    o.first_t = r.get<double>();
    o.uavs = r.get_all<std::int32_t>(most);
    m.incursions.push_back(std::move(o));
  }
  file.timeseries_bytes = r.get<std::uint64_t>();
  file.states_bytes = r.get<std::uint64_t>();
  if (r.left() != sizeof(std::uint64_t)) throw CheckpointFormatError("bytes left over after its end");
  return file;
}

}  // namespace wingflock::detail
