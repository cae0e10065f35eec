#include "stardag/engine.hpp"

#include <fcntl.h>
#include <mpi.h>
#include <sys/stat.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>

#include "stardag/birth_ids.hpp"
#include "stardag/counter_random.hpp"
#include "stardag/error.hpp"
#include "stardag/ics.hpp"
#include "stardag/io/atomic_file.hpp"
#include "stardag/io/collective.hpp"
#include "stardag/io/ic_reader.hpp"
#include "stardag/io/snapshot_writer.hpp"
#include "stardag/io/statistics.hpp"
#include "stardag/modules/registry.hpp"
#include "stardag/output_directory.hpp"
#include "stardag/particle_exchange.hpp"
#include "stardag/physics/kinematics.hpp"
#include "stardag/simulation.hpp"
#include "stardag/stop_signals.hpp"
#include "stardag/trace_output.hpp"
#include "stardag/units.hpp"

namespace stardag {
namespace {

Units units_from(Config& config) {
  Units units;
  units.length_cm = config.real("units.length_cm");
  units.mass_g = config.real("units.mass_g");
  units.velocity_cm_s = config.real("units.velocity_cm_s");
  if (!config.given("units.gravitational_constant"))
    config.resolve("units.gravitational_constant", units.gravitational_constant_from_cgs());
  units.gravitational_constant = config.real("units.gravitational_constant");
  return units;
}

// Box from the config (one or three values) or else from the IC header.
void resolve_box(Config& config, Header& header) {
  if (config.given("ics.box_size")) {
    const std::vector<double> box = config.real_list("ics.box_size");
    if (box.size() != 1 && box.size() != 3)
      config.fail_value("ics.box_size", "give one value (a cube) or three");
    for (double side : box)
      if (side <= 0.0) config.fail_value("ics.box_size", "box sides must be > 0");
    header.box_size =
        box.size() == 1 ? std::array{box[0], box[0], box[0]} : std::array{box[0], box[1], box[2]};
  } else if (header.has_box()) {
    YAML::Node node;
    if (header.box_size[0] == header.box_size[1] && header.box_size[1] == header.box_size[2]) {
      node = fmt::format("{:.17g}", header.box_size[0]);
    } else {
      for (double side : header.box_size) node.push_back(fmt::format("{:.17g}", side));
    }
    config.resolve("ics.box_size", node);
  } else if (config.boolean("ics.periodic")) {
    fail(
        "{}: ics.box_size is required: the box is periodic and the initial conditions give no "
        "BoxSize",
        config.source());
  }
}

// Particles of a periodic box given outside it (x = 1.5 or -0.3 in a box of 1) are put where
// the drift would put them, into [0, L), so that the start snapshot and the run agree.
void wrap_into_box(Particles& particles, const std::array<double, 3>& box) {
  for (ParticleStore& store : particles.stores) {
    auto x = store.real(Field::coordinates);
    for (std::size_t k = 0; k < x.size(); ++k) x[k] = physics::wrap(x[k], box[k % 3]);
  }
}

// An exact lattice of gas is an equilibrium of the SPH equations, but an unstable one: where a
// rarefaction stretches it, the density responds to stretching at half strength
// (scripts/hydro/lattice_response.py) and the tube's contact keeps a standing pressure jump
// (Sod lattice: left star P +30%). Single-precision codes leave that state through their
// rounding; double precision with exactly symmetric pair sums never does. A displacement of a
// fixed small fraction of the mean spacing, drawn from each particle's ID, lets the gas leave
// it the same way in every run, for any threads and ranks. Collective.
void break_lattice_symmetry(Config& config, Particles& particles, const std::array<double, 3>& box,
                            double already) {
  const double fraction = config.real("ics.symmetry_breaking");
  // A stardag snapshot's gas was displaced by its own run: a run from it starts where that
  // one stood, as a restart would.
  if (!(fraction > 0.0) || already > 0.0 || !config.boolean("hydro.enabled")) return;
  ParticleStore& gas = particles[Species::gas];
  auto x = gas.real(Field::coordinates);
  const auto ids = gas.ids();
  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::numeric_limits<double>::max();
    hi[k] = -std::numeric_limits<double>::max();
  }
  for (std::size_t i = 0; i < gas.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], x[3 * i + k]);
      hi[k] = std::max(hi[k], x[3 * i + k]);
    }
  unsigned long long n = gas.size(), all = 0;
  MPI_Allreduce(&n, &all, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  double all_lo[3], all_hi[3];
  MPI_Allreduce(lo, all_lo, 3, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(hi, all_hi, 3, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  if (all < 2) return;
  // The volume the gas fills: the periodic box, or else the gas's bounding box.
  double volume = 1.0;
  for (int k = 0; k < 3; ++k)
    volume *= box[0] > 0.0 ? box[k] : std::max(all_hi[k] - all_lo[k], 0.0);
  if (!(volume > 0.0)) return;  // a plane or a line of gas: no lattice volume to speak of
  const double spacing = std::cbrt(volume / static_cast<double>(all));
  for (std::size_t i = 0; i < gas.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      double& xk = x[3 * i + k];
      xk +=
          fraction * spacing * (2.0 * counter_uniform(ids[i], static_cast<std::uint64_t>(k)) - 1.0);
      if (box[0] > 0.0) xk = physics::wrap(xk, box[k]);
    }
}

void resolve_physics(Config& config, const Particles& particles) {
  if (!config.given("hydro.enabled")) {
    unsigned long long gas = particles[Species::gas].size(), all_gas = 0;  // every rank's
    MPI_Allreduce(&gas, &all_gas, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
    config.resolve("hydro.enabled", all_gas > 0);
  }
  if (!config.given("gravity.tolerance"))
    config.resolve("gravity.tolerance",
                   config.string("gravity.opening") == "relative" ? 0.005 : 0.7);
  if (config.boolean("gravity.enabled")) {
    for (const char* per_type :
         {"gravity.softening_gas", "gravity.softening_dm", "gravity.softening_stars"}) {
      if (config.given(per_type)) continue;
      config.require("gravity.softening", "when gravity.enabled is true");
      config.resolve(per_type, config.real("gravity.softening"));
    }
  }
}

void resolve_times(Config& config, const Header& header) {
  if (!config.given("time.begin")) config.resolve("time.begin", header.time);
  config.require("time.end", "(the time the run stops)");
  const double begin = config.real("time.begin");
  const double end = config.real("time.end");
  if (!(end > begin))
    config.fail_value("time.end", fmt::format("must be later than time.begin = {}", begin));
  if (!config.given("time.max_step")) config.resolve("time.max_step", (end - begin) / 100.0);
}

// Most snapshots one run may write, the start's included. As time.max_step is bounded below by
// a tick of the timeline (Simulation), so is output.interval, and by this count: a series that
// would not fit in memory, or would outlast any run, is refused before anything is written.
constexpr long long kMaxSnapshots = 1'000'000;

// Snapshot times after the start: output.times, or output.first + k * output.interval, and
// the end of the run.
std::vector<double> output_times(Config& config) {
  const double begin = config.real("time.begin");
  const double end = config.real("time.end");
  std::vector<double> times;
  if (config.given("output.times")) {
    if (config.given("output.interval"))
      config.fail_value("output.interval", "give output.times or output.interval, not both");
    times = config.real_list("output.times");
    for (double t : times)
      if (t < begin || t > end)
        config.fail_value("output.times",
                          fmt::format("{} lies outside the run [{}, {}]", t, begin, end));
  } else if (config.given("output.first") && !config.given("output.interval")) {
    config.fail_value("output.first", "needs output.interval (the time between snapshots)");
  } else if (config.given("output.interval")) {
    const double first = config.given("output.first") ? config.real("output.first") : begin;
    if (first < begin || first > end)
      config.fail_value("output.first", "must lie within [time.begin, time.end]");
    const double interval = config.real("output.interval");
    // Times closer than a tick fall on the same step and cannot be told apart.
    const double tick = Timeline(begin, end).tick_length();
    if (interval < tick)
      config.fail_value("output.interval",
                        fmt::format("is shorter than one tick of the timeline ((time.end - "
                                    "time.begin) / 2^{} = {:.3g})",
                                    kTimelineBits, tick));
    const double count = std::floor((end - first) / interval) + 1.0;
    if (count > static_cast<double>(kMaxSnapshots))
      config.fail_value("output.interval",
                        fmt::format("gives {:.0f} snapshots from output.first to time.end, more "
                                    "than the {} a run may write",
                                    count, kMaxSnapshots));
    // One more than the count allows for its rounding; the bound keeps the loop finite where
    // the end's tolerance is many intervals long.
    for (long long k = 0; k <= static_cast<long long>(count); ++k) {
      const double t = first + static_cast<double>(k) * interval;
      if (t > end * (1.0 + 1e-12)) break;
      times.push_back(std::min(t, end));
    }
  }
  times.push_back(end);
  std::sort(times.begin(), times.end());
  // The start snapshot is always written; drop duplicates of it and of each other.
  std::erase_if(times, [&](double t) { return t <= begin; });
  times.erase(std::unique(times.begin(), times.end()), times.end());
  const auto snapshots = static_cast<long long>(times.size()) + 1;  // and the start's
  if (snapshots > kMaxSnapshots) {
    if (config.given("output.times"))  // the list itself is too long to repeat in the message
      fail("{}: output.times: {} snapshots, more than the {} a run may write", config.source(),
           snapshots, kMaxSnapshots);
    config.fail_value("output.interval", fmt::format("gives {} snapshots, more than the {} a run "
                                                     "may write",
                                                     snapshots, kMaxSnapshots));
  }
  return times;
}

// A relative ics.file is opened from the working directory, not from the config's: the error
// names the key and that directory, as "cannot open ic.hdf5" leaves a user guessing where the
// code looked. O_NONBLOCK: a FIFO given by mistake must not block the open.
void check_ic_file_opens(const Config& config, const std::string& file) {
  const std::string first = io::first_ic_file(file);
  std::string why;
  const int fd = ::open(first.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    why = std::strerror(errno);
  } else {
    struct stat info {};
    if (::fstat(fd, &info) != 0)
      why = std::strerror(errno);
    else if (S_ISDIR(info.st_mode))
      why = "it is a directory";
    else if (!S_ISREG(info.st_mode))
      why = "it is not a regular file";
    ::close(fd);
  }
  if (why.empty()) return;
  const std::filesystem::path path(first);
  std::error_code ec;
  const std::filesystem::path cwd = std::filesystem::current_path(ec);
  if (path.is_absolute() || ec)
    config.fail_value("ics.file", fmt::format("cannot open {}: {}", first, why));
  config.fail_value("ics.file",
                    fmt::format("cannot open {} (relative to the working directory {}): {}",
                                (cwd / path).lexically_normal().string(), cwd.string(), why));
}

int threads_available() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof(set), &set) == 0) return std::max(1, CPU_COUNT(&set));
  return 1;
}

class SnapshotSeries {
 public:
  SnapshotSeries(std::filesystem::path directory, io::SnapshotOptions options)
      : directory_(std::move(directory)), options_(std::move(options)) {}
  void write(const SnapshotColumns& snapshot) {
    const auto path = directory_ / fmt::format("snapshot_{:04d}.hdf5", count_++);
    io::write_snapshot(path.string(), snapshot, options_);
  }

 private:
  std::filesystem::path directory_;
  io::SnapshotOptions options_;
  int count_ = 0;
};

std::string format_duration(double seconds) {
  if (seconds < 120) return fmt::format("{:.1f} s", seconds);
  if (seconds < 7200) return fmt::format("{:.1f} min", seconds / 60);
  return fmt::format("{:.1f} h", seconds / 3600);
}

// The figures a scaling or performance experiment wants from a run, on rank 0.
void print_run_summary(const Simulation& simulation, int threads, double seconds) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const HydroCellWork& local = simulation.hydro_work();
  unsigned long long mine[4] = {local.density_evaluations, local.density_pairs, local.force_pairs,
                                local.iterations_in_ghost};
  unsigned long long all[4];
  MPI_Reduce(mine, all, 4, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
  std::vector<double> kind_seconds(simulation.kind_seconds().size());
  MPI_Reduce(simulation.kind_seconds().data(), kind_seconds.data(),
             static_cast<int>(kind_seconds.size()), MPI_DOUBLE, MPI_SUM, 0, MPI_COMM_WORLD);
  unsigned long long copies = simulation.copies(), all_copies = 0;
  MPI_Reduce(&copies, &all_copies, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
  double rebuild = simulation.rebuild_seconds(), slowest_rebuild = 0.0;
  MPI_Reduce(&rebuild, &slowest_rebuild, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
  if (rank != 0) return;
  const double cores = static_cast<double>(threads) * ranks;
  const double updates = static_cast<double>(simulation.updates());
  fmt::print("run: {} steps, {:.4g} s wall, {:.4g} particle updates ({:.4g} per second per core)\n",
             simulation.steps(), seconds, updates, updates / seconds / cores);
  if (simulation.hydro() != nullptr)
    fmt::print(
        "sph: {} density loops, {:.4g} density and {:.4g} force neighbour pairs "
        "({:.4g} pairs per second per core); {} of the loops in ghosts\n",
        all[0], static_cast<double>(all[1]), static_cast<double>(all[2]),
        static_cast<double>(all[1] + all[2]) / seconds / cores, all[3]);
  // Per module that is on, the core seconds of its kinds per cell, in step order.
  const tasks::KindTable& kinds = simulation.kinds();
  for (std::size_t m = 0; m < kinds.modules().size(); ++m) {
    if (!simulation.module_on(m)) continue;
    std::string line;
    for (const tasks::TaskKindInfo& info : kinds.all()) {
      if (info.module != static_cast<int>(m) || info.per != tasks::Per::cell) continue;
      line += fmt::format("{}{} {:.4g}", line.empty() ? "" : ", ", info.name,
                          kind_seconds[static_cast<std::size_t>(info.kind)]);
    }
    if (!line.empty()) fmt::print("{} tasks (core seconds): {}\n", kinds.modules()[m], line);
  }
  fmt::print(
      "domains: {} ranks, {} rebuilds ({:.3g} s), {} decompositions, imbalance {:.3g} at the last "
      "rebuild, {} halo copies\n",
      ranks, simulation.rebuilds(), slowest_rebuild, simulation.rebalances(),
      simulation.imbalance(), all_copies);
}

// io::check_particles sees one rank's share only: IDs that two ranks' shares both hold are
// found here, each ID sent to the rank its hash picks, so the check costs one all-to-all and
// no rank needs every ID. Collective; every rank fails alike, naming the smallest such ID.
void check_ids_unique_over_ranks(const Snapshot& snapshot, const std::string& source) {
  int ranks = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  if (ranks == 1) return;
  const auto owner = [ranks](std::uint64_t id) {  // mix64 spreads runs of consecutive IDs
    return static_cast<int>(mix64(id) % static_cast<std::uint64_t>(ranks));
  };
  std::vector<std::vector<std::uint64_t>> outgoing(static_cast<std::size_t>(ranks));
  for (const ParticleStore& store : snapshot.particles.stores)
    for (std::uint64_t id : store.ids())
      outgoing[static_cast<std::size_t>(owner(id))].push_back(id);
  std::vector<std::uint64_t> incoming = exchange_values(outgoing, MPI_COMM_WORLD);
  std::sort(incoming.begin(), incoming.end());
  std::uint64_t duplicate = std::numeric_limits<std::uint64_t>::max(), smallest = 0;
  const auto repeated = std::adjacent_find(incoming.begin(), incoming.end());
  if (repeated != incoming.end()) duplicate = *repeated;
  MPI_Allreduce(&duplicate, &smallest, 1, MPI_UINT64_T, MPI_MIN, MPI_COMM_WORLD);
  if (smallest != std::numeric_limits<std::uint64_t>::max())
    fail(
        "{}: ParticleIDs are not unique: ID {} is used by two particles (read by different "
        "ranks)",
        source, smallest);
}

// births_possible (stardag/modules/registry.hpp): a module that is on may spawn particles
// during the run; then the ICs' IDs must leave room for the children's (stardag/birth_ids.hpp).

// The largest particle ID over every rank's share. Collective.
std::uint64_t largest_id_over_ranks(const Particles& particles) {
  std::uint64_t mine = largest_id(particles), largest = 0;
  MPI_Allreduce(&mine, &largest, 1, MPI_UINT64_T, MPI_MAX, MPI_COMM_WORLD);
  return largest;
}

// The line a run stopped by a signal ends with: where it stopped and what it kept.
std::string stop_message(int signal, const StepReport& report, std::size_t later_snapshots,
                         const std::filesystem::path& directory, bool statistics, double end) {
  std::string kept =
      later_snapshots == 0
          ? std::string("snapshot_0000.hdf5")
          : fmt::format("snapshot_0000.hdf5 to snapshot_{:04d}.hdf5", later_snapshots);
  if (statistics) kept += " and statistics.csv";
  return fmt::format(
      "stardag: stopped by {} after step {} (t = {:.6g}): {} in {} hold the run so far; "
      "t = {:.6g} to {:.6g} was not run (restart files are not implemented yet)",
      signal_name(signal), report.step, report.time, kept, directory.string(), report.time, end);
}

}  // namespace

Snapshot load_initial_conditions(Config& config, io::Share share) {
  const bool from_file = config.given("ics.file");
  const bool generated = config.given("ics.generator");
  if (from_file && generated)
    fail("{}: ics.file and ics.generator are both given: choose one", config.source());
  if (!from_file && !generated)
    fail("{}: ics.file is required (or ics.generator for a built-in problem)", config.source());
  Snapshot snapshot;
  std::string source;
  if (generated) {
    resolve_generator_defaults(config);
    snapshot = generate_ics(config);
    io::keep_share(snapshot, share);
    source = "generator " + config.string("ics.generator");
  } else {
    source = config.string("ics.file");
    check_ic_file_opens(config, source);
    snapshot = io::read_ics(source, io::parse_ic_format(config.string("ics.format")), share);
  }
  io::check_particles(snapshot, source);
  check_ids_unique_over_ranks(snapshot, from_file ? "file " + source : source);
  // Every rank fails alike, naming the largest ID, whatever the shares.
  if (births_possible(config))
    check_ids_leave_room_for_births(largest_id_over_ranks(snapshot.particles),
                                    from_file ? "file " + source : source);
  unsigned long long mine = snapshot.particles.total(), all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (all == 0) fail("{}: the initial conditions hold no particles", source);
  // A snapshot of an open run carries the box it was set up in; restarted from it, the run
  // stays open unless the config says otherwise.
  if (!config.given("ics.periodic") && snapshot.header.periodic)
    config.resolve("ics.periodic", *snapshot.header.periodic);
  resolve_box(config, snapshot.header);
  if (config.boolean("ics.periodic")) wrap_into_box(snapshot.particles, snapshot.header.box_size);
  resolve_times(config, snapshot.header);
  resolve_physics(config, snapshot.particles);
  break_lattice_symmetry(
      config, snapshot.particles,
      config.boolean("ics.periodic") ? snapshot.header.box_size : std::array<double, 3>{},
      snapshot.header.symmetry_breaking);
  snapshot.header.time = config.real("time.begin");
  // Open runs keep their box in the header too: snapshots carry it as BoxSize, as Gadget-2
  // writes it, which is the domain [0, BoxSize) yt shows (BoxSize 0 makes yt guess one from
  // the particles, cutting off the outermost). The box is not used by the run.
  return snapshot;
}

void run(const RunOptions& options) {
  if (options.restart) fail("--restart: restart files are not implemented yet");
  const int threads = options.threads > 0 ? options.threads : threads_available();
  tbb::global_control thread_limit(tbb::global_control::max_allowed_parallelism, threads);

  // From here a stop signal ends the run cleanly: before the first step with nothing written
  // but used_config.yaml, else after the step under way and its outputs.
  const StopSignals stop_signals;
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  std::vector<std::string> overrides = options.overrides;
  if (options.overwrite) overrides.push_back("output.overwrite=true");
  Config config = Config::from_file(options.config_path, overrides);
  const Units units = units_from(config);

  // Each rank reads (or generates and keeps) a share; the first rebuild moves the particles
  // to their domains.
  int ranks = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  Snapshot snapshot = load_initial_conditions(config, io::Share{rank, ranks});
  const std::vector<double> outputs = output_times(config);

  // Locked for the run; an earlier run's files are refused (or removed with --overwrite)
  // before anything is written.
  const OutputDirectory output(config.string("output.directory"),
                               config.boolean("output.overwrite"));
  const std::filesystem::path& out_dir = output.path();
  // Written by rank 0 alone, which may fail there alone (a full disk): on_rank_zero stops the
  // other ranks with it rather than leave them waiting in the next collective call.
  io::on_rank_zero(MPI_COMM_WORLD, [&] {
    io::write_text_file(out_dir / "used_config.yaml", config.resolved_yaml());
  });

  io::SnapshotOptions snapshot_options;
  snapshot_options.units = units;
  snapshot_options.accelerations = config.boolean("output.accelerations");
  // With births the stars' formation times, initial masses and metallicities (the gas's
  // cooling columns are freed: Simulation::Simulation).
  snapshot_options.physics = births_possible(config);
  snapshot_options.parameters = config.resolved_flat();
  SnapshotSeries snapshots(out_dir, snapshot_options);
  const double begin = config.real("time.begin");
  const double end = config.real("time.end");

  Simulation simulation(config, std::move(snapshot), threads);
  const bool write_statistics = config.boolean("output.statistics");
  std::optional<io::StatisticsWriter> statistics;  // on rank 0
  if (write_statistics)
    io::on_rank_zero(MPI_COMM_WORLD, [&] {
      statistics.emplace((out_dir / "statistics.csv").string(), simulation.statistics_columns());
    });
  TaskTraceOutput traces(out_dir / "tasks", config.every("output.task_trace"));
  const Timeline& timeline = simulation.timeline();
  // The start snapshot holds the initial conditions as given, with the accelerations of the
  // first force computation: what that step may change is kept until it is written.
  Snapshot first = simulation.start_columns(snapshot_options.physics);
  bool first_written = false;
  if (const int signal = StopSignals::received_on_any_rank())
    throw Stopped(signal, fmt::format("stardag: stopped by {} before the first step: no snapshot "
                                      "was written",
                                      signal_name(signal)));

  const auto run_start = std::chrono::steady_clock::now();
  std::size_t next_output = 0;
  while (true) {
    // The next step ends where some particle's step ends, or at the next output time.
    Tick target = simulation.next_tick();
    if (next_output < outputs.size())
      target = std::min(target, timeline.tick_of(outputs[next_output]));
    const bool traced = traces.due(simulation.steps());
    const StepReport report = simulation.step_to(target, traced);
    if (traced) io::agree(MPI_COMM_WORLD, [&] { traces.write(simulation, report.step); });
    if (!first_written) {
      // ... and the densities and smoothing lengths of the first density loop.
      snapshots.write(simulation.first_snapshot(first));
      first = Snapshot{};  // not kept for the run
      first_written = true;
    }
    if (write_statistics)
      io::on_rank_zero(MPI_COMM_WORLD, [&] {
        const auto& module = report.totals.module;
        statistics->write(
            {report.step, report.time, report.dt, report.totals.e_kin, report.totals.e_therm,
             report.totals.e_pot, report.totals.momentum, report.totals.mass, report.active,
             report.wall_seconds,
             std::vector<double>(module.begin(),
                                 module.begin() + static_cast<std::ptrdiff_t>(
                                                      simulation.statistics_columns().size()))});
      });
    while (next_output < outputs.size() &&
           timeline.tick_of(outputs[next_output]) <= simulation.now()) {
      LiveSnapshot out = simulation.snapshot_now();
      out.set_time(outputs[next_output]);  // the tick is this time to rounding
      snapshots.write(out);
      ++next_output;
    }
    if (rank == 0) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
      const double done = (report.time - begin) / (end - begin);
      fmt::print(
          "step {:6d}  t = {:<12.6g} dt = {:<11.4g} active = {:<9d} wall = {:.3g} s  "
          "left ~ {}\n",
          report.step, report.time, report.dt, report.active, report.wall_seconds,
          done > 0 ? format_duration(elapsed * (1 - done) / done) : std::string("?"));
      std::fflush(stdout);
    }
    if (simulation.finished()) break;
    if (const int signal = StopSignals::received_on_any_rank())
      throw Stopped(signal,
                    stop_message(signal, report, next_output, out_dir, write_statistics, end));
  }
  print_run_summary(
      simulation, threads,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count());
}

}  // namespace stardag
