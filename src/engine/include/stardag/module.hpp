#pragma once
// The seam through which a physics family joins the step (gravity and SPH now; cosmology's
// mesh, cooling, star formation, winds and enrichment next). A module is one class behind this
// interface plus its task kinds (tasks::ModuleKinds: where they attach in the step, what they
// read and write) and one line in src/modules/registry.cpp; see docs/modules.md.
//
// The engine calls a module at fixed places: outside the graph (where collectives are
// allowed) after each rebuild and before each step's graph runs; inside its own tasks of a
// cell (the drift, the statistics, the time steps, the opening kicks), where the module may
// touch only that cell's particles; and for the bodies of the module's own kinds.
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "stardag/cells.hpp"
#include "stardag/diagnostics.hpp"
#include "stardag/integrator.hpp"
#include "stardag/particles.hpp"
#include "stardag/tasks/task_graph.hpp"
#include "stardag/timeline.hpp"

namespace stardag {

// Births (docs/engine.md, "Births"): a task of top-level cell c records the particles born of
// its cell's particles in the cell's own list, so it writes nothing outside its cell. After the
// step's graph the engine applies the records in cell order, then record order, so the result
// is the same for any number of threads: it appends each child to its species' store (a copy
// of the parent's position, velocity, time bin and step, so the two are synchronised, with
// StellarFormationTime = now and InitialMass = its mass), takes its mass from the parent, and
// removes wholly converted parents; then it rebuilds (re-keys, re-sorts, new cells, every
// module's on_rebuild) before any further use of the cells.
struct BirthRecord {
  Species parent_species = Species::gas;
  std::size_t parent = 0;  // index in the parent's store (a particle of the recording cell)
  Species child_species = Species::stars;
  double mass = 0.0;  // moved from the parent to the child (ignored for a conversion)
  // The child's spawn number n >= 1 (its ID is child_id(parent's ID, n): the module counts the
  // parent's spawns, e.g. in Field::spawn_count); 0: the whole parent becomes a particle of
  // child_species with its own ID and mass, and leaves its store.
  std::int64_t spawn = 0;
};

class Births {
 public:
  // Only from a task of `cell` (per top-level cell of this rank).
  void record(int cell, const BirthRecord& birth) {
    per_cell_[static_cast<std::size_t>(cell)].push_back(birth);
  }
  // The engine's side: one list per top-level cell, emptied after each step.
  std::vector<std::vector<BirthRecord>>& per_cell() { return per_cell_; }
  const std::vector<std::vector<BirthRecord>>& per_cell() const { return per_cell_; }

 private:
  std::vector<std::vector<BirthRecord>> per_cell_;
};

// The engine's state a module reads (and, for its own cell's particles, writes). The references
// stay valid for the run; what they refer to changes at rebuilds and steps.
struct ModuleContext {
  Particles& particles;  // this rank's particles and the copies of others', sorted into cells
  const CellTree& cells;
  const Integrator& integrator;  // now, which particles are active, predictions, kicks
  const Timeline& timeline;
  const std::vector<Tick>& cell_next_tick;    // per top-level cell: the next tick a step ends
  const long long& steps;                     // steps completed (0 during the first)
  const std::array<double, 3>& periodic_box;  // zero for open boundaries
  Births& births;                             // see BirthRecord
};

// What a rebuild made: the new cells and which of them are this rank's.
struct RebuildInfo {
  const CellTree& cells;
  const IntegerFrame& frame;
  const std::vector<char>& local;  // per top-level cell: this rank's (1) or a copy (0)
  int ranks = 1;
};

// One column of what a halo exchange carries per particle: `components` values per particle,
// from a real column or bit-cast from an integer one (exactly one of the two is set).
struct HaloColumn {
  std::span<double> reals{};
  std::span<std::int64_t> integers{};
  int components = 1;
};

class Module {
 public:
  virtual ~Module() = default;
  // Its name in the kinds table (ModuleKinds::module) and in messages.
  virtual std::string_view name() const = 0;
  // Outside the graph (collectives allowed).
  virtual void on_rebuild(const RebuildInfo& rebuild) = 0;
  virtual void begin_step(Tick /*now*/) {}

  // The body of a task of one of the module's kinds: `cell` is the top-level cell (per cell),
  // the peer's rank (per peer) or -1 (one per step). Null for a kind whose body the engine
  // supplies (the imports of the halo exchange).
  virtual tasks::TaskGraph::Body make_body(tasks::TaskKind kind, std::string_view kind_name,
                                           int cell) = 0;

  // The halo exchange named `phase` ("positions", sent after the drifts, or the name X of one
  // of the module's send_X / receive_X / import_X kinds): the columns of species s its copies
  // need, after the engine's (the positions' coordinates and masses) and earlier modules'.
  // Asked when the buffers are sized (after a rebuild) and at every pack and unpack.
  virtual void halo_columns(std::string_view /*phase*/, Species /*s*/,
                            std::vector<HaloColumn>& /*columns*/) {}
  // After that exchange wrote the copies of species s in the top-level cell `cell`.
  virtual void after_import(std::string_view /*phase*/, Species /*s*/, int /*cell*/) {}

  // Inside the engine's tasks of one cell.
  // drift(cell), after its particles drifted by `dt` (0 at the first step): the particles the
  // module touched (for the nominal work).
  virtual std::uint64_t after_drift(int /*cell*/, double /*dt*/) { return 0; }
  // statistics(cell): the module's figures of the cell's particles; its own columns (below)
  // go to totals.module[statistics_offset + k].
  virtual void add_statistics(int /*cell*/, Totals& /*totals*/) {}
  // Its columns of statistics.csv (after the engine's), each a sum over cells and ranks of
  // what add_statistics puts there. The engine sets statistics_offset.
  virtual std::vector<std::string> statistics_columns() const { return {}; }
  int statistics_offset = 0;
  // time_step(cell): the longest step the module allows particle i (active, of this cell).
  virtual double max_step(const ParticleStore& /*store*/, std::size_t /*i*/) const {
    return std::numeric_limits<double>::infinity();
  }
  // time_step(cell), after the new steps (also in a cell where none ended).
  virtual void after_time_steps(int /*cell*/) {}
  // kick1(cell), before the opening kicks: steps the module shortened (the limiter's
  // wake-ups). `changed`: some particle's bin or step start changed; returns whether some
  // particle's step now starts now (it then needs its opening kick).
  virtual bool before_opening_kicks(int /*cell*/, bool& changed) {
    changed = false;
    return false;
  }
};

}  // namespace stardag
