#include "stardag/tasks/step_graph.hpp"

#include <vector>

namespace stardag::tasks {

void build_step_graph(TaskGraph& graph, int cells, const StepGraphOptions& options,
                      const BodyFactory& make_body) {
  const auto task = [&](TaskKind kind, int cell) {
    return graph.add(kind, cell, make_body(kind, cell));
  };
  const int top = options.gravity ? task(TaskKind::gravity_top, -1) : -1;
  // SPH reads neighbouring cells, whose reach is known only once h is: hubs join the cells
  // between the phases (drifted, ghosted, time_stepped, limited).
  const bool hydro = options.hydro;
  const int drifted = hydro ? graph.add_hub(TaskKind::drifted) : -1;
  const int ghosted = hydro ? graph.add_hub(TaskKind::ghosted) : -1;
  const int time_stepped = hydro ? graph.add_hub(TaskKind::time_stepped) : -1;
  const int limited = hydro ? graph.add_hub(TaskKind::limited) : -1;
  for (int c = 0; c < cells; ++c) {
    const int drift = task(TaskKind::drift, c);
    const int kick2 = task(TaskKind::kick2, c);
    const int statistics = task(TaskKind::statistics, c);
    const int time_step = task(TaskKind::time_step, c);
    const int kick1 = task(TaskKind::kick1, c);
    graph.depend(drift, kick2);  // kick2 overwrites the velocities drift reads
    if (options.gravity) {
      const int tree = task(TaskKind::gravity_tree, c);
      const int walk = task(TaskKind::gravity, c);
      graph.depend(drift, tree);  // the tree of the drifted positions
      graph.depend(tree, top);
      graph.depend(top, walk);    // every walk reads every cell, through the top tree
      graph.depend(walk, kick2);  // kick2 uses the new accelerations
    }
    if (hydro) {
      const int density = task(TaskKind::density, c);
      const int ghost = task(TaskKind::ghost, c);
      const int force = task(TaskKind::force, c);
      const int limiter = task(TaskKind::limiter, c);
      graph.depend(drift, drifted);  // density reads the drifted neighbours
      graph.depend(drifted, density);
      graph.depend(density, ghost);  // ghost finishes what density left unconverged
      graph.depend(ghost, ghosted);  // force reads every neighbour's final density
      graph.depend(ghosted, force);
      graph.depend(force, kick2);             // kick2 uses the SPH accelerations and entropy rates
      graph.depend(time_step, time_stepped);  // the limiter reads neighbours' new bins
      graph.depend(time_stepped, limiter);
      graph.depend(limiter, limited);  // kick1 changes bins other limiters read
      graph.depend(limited, kick1);
    }
    graph.depend(kick2, statistics);      // statistics at the synchronised velocities
    graph.depend(statistics, time_step);  // new bins change the prediction statistics uses
    graph.depend(time_step, kick1);       // kick1 kicks by the new step
  }
}

}  // namespace stardag::tasks
