#include "stardag/tasks/task_kinds.hpp"

#include <algorithm>
#include <atomic>
#include <optional>
#include <stdexcept>

namespace stardag::tasks {
namespace {

// One row of the step's listing: one of the engine's kinds, or a named point where the
// modules' kinds go.
struct StepEntry {
  std::string_view point;  // non-empty: a point
  KindSpec kind;           // otherwise
};

constexpr std::string_view kPoints[] = {"after_drifts", "before_kick2", "after_kick2",
                                        "after_time_steps", "before_kick1"};

// The step, in order. This listing and the modules' declarations are all there is to it.
std::vector<StepEntry> engine_step() {
  const auto kind = [](KindSpec spec) { return StepEntry{{}, std::move(spec)}; };
  const auto point = [](std::string_view name) { return StepEntry{name, {}}; };
  return {
      kind({.name = "sort",
            .description = "Peano-Hilbert keys, sort of the particles and the cell tree",
            .point = "",
            .per = Per::step,
            .reads_all = kPositions,
            .writes = kPositions | kVelocities}),
      kind({.name = "drift",
            .description = "drift the cell's particles to the current time; predict the gas's "
                           "velocities, entropies, densities and smoothing lengths",
            .reads =
                kVelocities | kAccelerations | kTimeBins | kEntropies | kHydroForces | kDensities,
            .writes = kPositions | kPredictedVelocities | kPredictedEntropies | kDensities |
                      kCellBoxes | kStartBins,
            .costs_particles = true}),
      kind({.name = "send_positions",
            .description = "message to a rank: the drifted positions, predicted velocities and "
                           "time bins of the cells it holds copies of",
            .per = Per::peer,
            .message = true,
            .reads_all = kPositions | kPredictedVelocities | kTimeBins,
            .after = {"drift"}}),
      kind({.name = "receive_positions",
            .description =
                "message from a rank: positions and predicted velocities of the copies of its "
                "cells",
            .per = Per::peer,
            .message = true}),
      kind({.name = "import_positions",
            .description = "the received positions, predicted velocities and bins into the "
                           "copies; their gas boxes and start bins (their reach starts anew)",
            .per = Per::peer,
            .writes = kPositions | kPredictedVelocities | kTimeBins | kStartBins | kCellBoxes |
                      kCellReach,
            .after = {"receive_positions"}}),
      point("after_drifts"),
      point("before_kick2"),
      kind({.name = "kick2",
            .description = "closing half kick of the cell's active particles",
            .reads = kAccelerations | kHydroForces | kTimeBins,
            .writes = kVelocities | kEntropies,
            .after = {"drift"},  // kick2 overwrites the velocities drift reads
            .costs_particles = true}),
      point("after_kick2"),
      kind({.name = "statistics",
            .description = "energies, momentum and mass of the cell at the synchronised time; "
                           "the gas's internal energies",
            .reads = kPositions | kVelocities | kAccelerations | kTimeBins | kPotentials |
                     kHydroForces | kEntropies | kDensities,
            .writes = kCellSums | kInternalEnergy,
            .after = {"kick2"},  // at the synchronised velocities
            .costs_particles = true}),
      kind({.name = "time_step",
            .description = "new time steps of the cell's active particles (gravity, Courant, "
                           "largest step)",
            .reads = kAccelerations | kVelocities | kTimeBins | kHydroForces | kDensities,
            .writes = kTimeBins,
            .after = {"statistics"},  // new bins change the prediction statistics uses
            .costs_particles = true}),
      point("after_time_steps"),
      point("before_kick1"),
      kind({.name = "kick1",
            .description =
                "opening half kick of the cell's active particles; the limiter's wake-ups",
            .reads = kAccelerations | kHydroForces | kTimeBins | kWakeUps,
            .writes = kVelocities | kEntropies | kTimeBins,
            .after = {"time_step"},  // kick1 kicks by the new step
            .costs_particles = true}),
  };
}

[[noreturn]] void internal(const std::string& what) {
  throw std::logic_error("internal: task kinds: " + what);
}

}  // namespace

KindTable::KindTable(std::span<const ModuleKinds> modules) {
  for (const ModuleKinds& m : modules) {
    if (std::find(modules_.begin(), modules_.end(), m.module) != modules_.end())
      internal("module " + m.module + " is registered twice");
    modules_.push_back(m.module);
    for (const KindSpec& spec : m.kinds)
      if (std::find(std::begin(kPoints), std::end(kPoints), spec.point) == std::end(kPoints))
        internal("kind " + spec.name + " of module " + m.module + " attaches to unknown point '" +
                 spec.point + "'");
  }
  // Rows in step order: the engine's kinds, each point expanded to its modules' kinds.
  std::vector<std::pair<const KindSpec*, int>> rows;
  static const std::vector<StepEntry> step = engine_step();
  for (const StepEntry& entry : step) {
    if (entry.point.empty()) {
      rows.emplace_back(&entry.kind, -1);
      continue;
    }
    for (std::size_t m = 0; m < modules.size(); ++m)
      for (const KindSpec& spec : modules[m].kinds)
        if (spec.point == entry.point) rows.emplace_back(&spec, static_cast<int>(m));
  }
  for (const auto& [spec, module] : rows) {
    if (has(spec->name)) internal("kind " + spec->name + " is declared twice");
    TaskKindInfo info;
    info.kind = static_cast<TaskKind>(kinds_.size());
    info.name = spec->name;
    info.description = spec->description;
    info.point = spec->point;
    info.phase = static_cast<int>(kinds_.size());
    info.per = spec->per;
    info.implicit = spec->per == Per::hub;
    info.message = spec->message;
    info.on_copies = spec->on_copies;
    info.costs_particles = spec->costs_particles;
    info.module = module;
    info.reads = spec->reads;
    info.reads_all = spec->reads_all;
    info.writes = spec->writes;
    info.max_writes_all = spec->max_writes_all;
    if (info.message && info.per != Per::peer)
      internal("message kind " + info.name + " not per peer");
    kinds_.push_back(std::move(info));
  }
  for (const auto& [spec, module] : rows) {
    const TaskKind self = find(spec->name);
    const auto order = [&](const std::string& other, bool other_first) {
      if (!has(other)) internal("kind " + spec->name + " is ordered against unknown kind " + other);
      const TaskKind o = find(other);
      const TaskKind before = other_first ? o : self, after = other_first ? self : o;
      if (info(before).phase >= info(after).phase)
        internal("kind " + info(after).name + " (at its point of the step) cannot follow " +
                 info(before).name + ", which comes later in the step");
      orderings_.emplace_back(before, after);
    };
    for (const std::string& other : spec->after) order(other, true);
    for (const std::string& other : spec->before) order(other, false);
  }
  engine_ = {find("sort"),
             find("drift"),
             find("send_positions"),
             find("receive_positions"),
             find("import_positions"),
             find("kick2"),
             find("statistics"),
             find("time_step"),
             find("kick1")};
}

TaskKind KindTable::find(std::string_view name) const {
  for (const TaskKindInfo& k : kinds_)
    if (k.name == name) return k.kind;
  internal("no kind named " + std::string(name));
}

bool KindTable::has(std::string_view name) const {
  return std::any_of(kinds_.begin(), kinds_.end(),
                     [&](const TaskKindInfo& k) { return k.name == name; });
}

namespace {
std::atomic<const KindTable*> installed{nullptr};
}

void install_kind_table(const KindTable& table) { installed.store(&table); }

const KindTable& kind_table() {
  const KindTable* table = installed.load();
  if (!table) internal("no kinds table installed (the engine installs it: stardag::step_kinds())");
  return *table;
}

}  // namespace stardag::tasks
