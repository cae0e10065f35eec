#include "stardag/tasks/step_graph.hpp"

#include <vector>

namespace stardag::tasks {
namespace {

// The nodes of one kind: per cell (-1 where it has none), per peer, or one.
struct KindNodes {
  bool present = false;
  std::vector<int> of_cell;
  std::vector<int> of_peer;
  int single = -1;
};

}  // namespace

void build_step_graph(TaskGraph& graph, int cells, const KindTable& kinds,
                      const StepGraphOptions& options, const BodyFactory& make_body,
                      const MessageFactory& make_message) {
  const auto is_local = [&](int c) {
    return options.local.empty() || options.local[static_cast<std::size_t>(c)] != 0;
  };
  const auto module_on = [&](int module) {
    return module < 0 || (static_cast<std::size_t>(module) < options.modules_on.size() &&
                          options.modules_on[static_cast<std::size_t>(module)] != 0);
  };
  std::vector<KindNodes> nodes(kinds.size());
  for (const TaskKindInfo& info : kinds.all()) {
    if (info.kind == kinds.engine().sort || !module_on(info.module)) continue;
    KindNodes& n = nodes[static_cast<std::size_t>(info.kind)];
    n.present = true;
    switch (info.per) {
      case Per::cell:
        n.of_cell.assign(static_cast<std::size_t>(cells), -1);
        for (int c = 0; c < cells; ++c)
          if (is_local(c) || info.on_copies)
            n.of_cell[static_cast<std::size_t>(c)] =
                graph.add(info.kind, c, make_body(info.kind, c));
        break;
      case Per::hub:
        n.single = graph.add_hub(info.kind);
        break;
      case Per::step:
        n.single = graph.add(info.kind, -1, make_body(info.kind, -1));
        break;
      case Per::peer:
        for (const PeerExchange& peer : options.peers)
          n.of_peer.push_back(
              info.message
                  ? graph.add_message(info.kind, peer.peer, make_message(info.kind, peer.peer))
                  : graph.add(info.kind, peer.peer, make_body(info.kind, peer.peer)));
        break;
    }
  }
  const auto cell_node = [&](const KindNodes& n, int c) {
    return n.of_cell[static_cast<std::size_t>(c)];
  };
  for (const auto& [from, to] : kinds.orderings()) {
    const KindNodes& a = nodes[static_cast<std::size_t>(from)];
    const KindNodes& b = nodes[static_cast<std::size_t>(to)];
    if (!a.present || !b.present) continue;
    const Per pa = kinds.info(from).per, pb = kinds.info(to).per;
    const bool a_single = pa == Per::hub || pa == Per::step;
    const bool b_single = pb == Per::hub || pb == Per::step;
    const auto depend = [&](int x, int y) {
      if (x >= 0 && y >= 0) graph.depend(x, y);
    };
    if (pa == Per::cell && pb == Per::cell) {
      for (int c = 0; c < cells; ++c) depend(cell_node(a, c), cell_node(b, c));
    } else if (pa == Per::cell && b_single) {
      for (int c = 0; c < cells; ++c) depend(cell_node(a, c), b.single);
    } else if (a_single && pb == Per::cell) {
      for (int c = 0; c < cells; ++c) depend(a.single, cell_node(b, c));
    } else if (a_single && b_single) {
      depend(a.single, b.single);
    } else if (pa == Per::cell && pb == Per::peer) {  // a send after the cells it carries
      for (std::size_t p = 0; p < options.peers.size(); ++p)
        for (int c : options.peers[p].send_cells) depend(cell_node(a, c), b.of_peer[p]);
    } else if (pa == Per::peer && pb == Per::cell) {  // the copies after their import
      for (std::size_t p = 0; p < options.peers.size(); ++p)
        for (int c : options.peers[p].receive_cells) depend(a.of_peer[p], cell_node(b, c));
    } else if (pa == Per::peer && pb == Per::peer) {  // the same peer's
      for (std::size_t p = 0; p < options.peers.size(); ++p) depend(a.of_peer[p], b.of_peer[p]);
    } else if (pa == Per::peer) {
      for (int x : a.of_peer) depend(x, b.single);
    } else {
      for (int y : b.of_peer) depend(a.single, y);
    }
  }
}

}  // namespace stardag::tasks
