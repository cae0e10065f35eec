#include "stardag/tasks/step_graph.hpp"

#include <vector>

namespace stardag::tasks {

void build_step_graph(TaskGraph& graph, int cells, const StepGraphOptions& options,
                      const BodyFactory& make_body, const MessageFactory& make_message) {
  const auto task = [&](TaskKind kind, int cell) {
    return graph.add(kind, cell, make_body(kind, cell));
  };
  const auto is_local = [&](int c) {
    return options.local.empty() || options.local[static_cast<std::size_t>(c)] != 0;
  };
  const int top = options.gravity ? task(TaskKind::gravity_top, -1) : -1;
  // SPH reads neighbouring cells, whose reach is known only once h is: hubs join the cells
  // between the phases (drifted, ghosted, time_stepped, limited).
  const bool hydro = options.hydro;
  const int drifted = hydro ? graph.add_hub(TaskKind::drifted) : -1;
  const int ghosted = hydro ? graph.add_hub(TaskKind::ghosted) : -1;
  const int time_stepped = hydro ? graph.add_hub(TaskKind::time_stepped) : -1;
  const int limited = hydro ? graph.add_hub(TaskKind::limited) : -1;
  std::vector<int> drift_of(static_cast<std::size_t>(cells), -1),
      ghost_of(static_cast<std::size_t>(cells), -1),
      time_step_of(static_cast<std::size_t>(cells), -1),
      tree_of(static_cast<std::size_t>(cells), -1);
  for (int c = 0; c < cells; ++c) {
    if (!is_local(c)) {
      if (options.gravity) {
        tree_of[static_cast<std::size_t>(c)] = task(TaskKind::gravity_tree, c);
        graph.depend(tree_of[static_cast<std::size_t>(c)], top);
      }
      continue;
    }
    const int drift = task(TaskKind::drift, c);
    const int kick2 = task(TaskKind::kick2, c);
    const int statistics = task(TaskKind::statistics, c);
    const int time_step = task(TaskKind::time_step, c);
    const int kick1 = task(TaskKind::kick1, c);
    drift_of[static_cast<std::size_t>(c)] = drift;
    time_step_of[static_cast<std::size_t>(c)] = time_step;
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
      ghost_of[static_cast<std::size_t>(c)] = ghost;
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
  for (const PeerExchange& peer : options.peers) {
    // One phase of the exchange: a send after the producers of the data it carries, a
    // receive (posted as the step starts), and the import of what arrived before `consumer`.
    const auto phase = [&](TaskKind send_kind, TaskKind receive_kind, TaskKind import_kind,
                           const std::vector<int>& producer_of, int consumer,
                           int send_done_before) {
      const int send = graph.add_message(send_kind, peer.peer, make_message(send_kind, peer.peer));
      for (int c : peer.send_cells) graph.depend(producer_of[static_cast<std::size_t>(c)], send);
      // The send packs its data when it starts; the data's later writers wait for it.
      if (send_done_before >= 0) graph.depend(send, send_done_before);
      const int receive =
          graph.add_message(receive_kind, peer.peer, make_message(receive_kind, peer.peer));
      const int import = task(import_kind, peer.peer);
      graph.depend(receive, import);
      if (consumer >= 0) graph.depend(import, consumer);
      return import;
    };
    const int positions = phase(TaskKind::send_positions, TaskKind::receive_positions,
                                TaskKind::import_positions, drift_of, drifted, ghosted);
    if (options.gravity)
      for (int c : peer.receive_cells)
        graph.depend(positions, tree_of[static_cast<std::size_t>(c)]);
    if (hydro) {
      // The imports of one peer in order: the positions import remakes the copies' chunks,
      // whose reach the densities import sets and whose bins the bins import notes.
      const int densities = phase(TaskKind::send_densities, TaskKind::receive_densities,
                                  TaskKind::import_densities, ghost_of, ghosted, time_stepped);
      graph.depend(positions, densities);
      const int bins = phase(TaskKind::send_bins, TaskKind::receive_bins, TaskKind::import_bins,
                             time_step_of, time_stepped, limited);
      graph.depend(densities, bins);
    }
  }
}

}  // namespace stardag::tasks
