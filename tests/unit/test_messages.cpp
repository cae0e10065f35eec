// MPI messages as nodes of the task graph: the message thread (MessageThread) and the
// message nodes of TaskGraph. Run on 1, 2 and 3 ranks (mpi.messages.npN); on one rank every
// message goes to the rank itself.
#include <gtest/gtest.h>
#include <mpi.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "stardag/tasks/messages.hpp"
#include "stardag/tasks/profiler.hpp"
#include "stardag/tasks/task_graph.hpp"

namespace {
// Counts the message thread's polls (PMPI interposition), to see it quiet between runs.
std::atomic<long> testsome_calls{0};
}  // namespace

extern "C" int MPI_Testsome(int incount, MPI_Request requests[], int* outcount, int indices[],
                            MPI_Status statuses[]) {
  testsome_calls.fetch_add(1, std::memory_order_relaxed);
  return PMPI_Testsome(incount, requests, outcount, indices, statuses);
}

namespace stardag::tasks {
namespace {

using namespace std::chrono_literals;

int world_size() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

// Calls functions later, each on a thread of its own, as the message thread would.
class Later {
 public:
  ~Later() { join(); }
  void call(std::chrono::microseconds delay, std::function<void()> f) {
    std::lock_guard lock(mutex_);
    threads_.emplace_back([delay, f = std::move(f)] {
      std::this_thread::sleep_for(delay);
      f();
    });
  }
  void join() {
    std::lock_guard lock(mutex_);
    for (std::thread& t : threads_) t.join();
    threads_.clear();
  }

 private:
  std::mutex mutex_;
  std::vector<std::thread> threads_;
};

// Waits (without MPI calls on this thread) until `done` holds, at most 30 s.
bool wait_until(const std::function<bool()>& done) {
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(100us);
  }
  return true;
}

double payload(int origin, int run, std::size_t i) {
  return 1e6 * origin + 1e3 * run + static_cast<double>(i);
}

// --- Message nodes without MPI: done() comes from threads of the test's own ------------------

TEST(MessageNodes, WaitForAllPredecessorsAndReleaseSuccessorsOnlyOnDone) {
  Profiler profiler;
  TaskGraph g(profiler);
  Later later;
  std::atomic<int> before{0};
  std::atomic<bool> first_done{false}, second_done{false};
  std::atomic<int> bad{0}, ran_after{0};
  std::vector<int> producers;
  for (int i = 0; i < 3; ++i) {
    producers.push_back(g.add(::stardag::test_kinds::kind("drift"), i, [&, i] {
      if (i == 0) std::this_thread::sleep_for(2ms);  // the last predecessor to finish
      ++before;
      return std::uint64_t{1};
    }));
  }
  const int first =
      g.add_message(::stardag::test_kinds::kind("kick1"), 0, [&](TaskGraph::Done done) {
        if (before.load() != 3) ++bad;
        later.call(3ms, [&, done] {
          first_done = true;
          done();
        });
        return std::uint64_t{5};
      });
  for (int p : producers) g.depend(p, first);
  // Message after message, and a message with a predecessor but no successor.
  const int second =
      g.add_message(::stardag::test_kinds::kind("kick1"), 1, [&](TaskGraph::Done done) {
        if (!first_done.load()) ++bad;
        later.call(1ms, [&, done] {
          second_done = true;
          done();
        });
        return std::uint64_t{0};
      });
  g.depend(first, second);
  const int after = g.add(::stardag::test_kinds::kind("drift"), 9, [&] {
    if (!first_done.load() || !second_done.load()) ++bad;
    ++ran_after;
    return std::uint64_t{1};
  });
  g.depend(second, after);
  g.depend(producers[1], after);
  for (int run = 0; run < 60; ++run) {  // the async nodes re-arm like the continue_nodes
    before = 0;
    first_done = second_done = false;
    g.run();
    later.join();
    ASSERT_EQ(bad.load(), 0) << "run " << run;
    ASSERT_EQ(ran_after.load(), run + 1);
  }
  EXPECT_EQ(g.size(), 6u);
  EXPECT_EQ(g.record().edges.size(), 6u);  // as declared: none of the inner join edges
}

TEST(MessageNodes, AStartMayCallDoneItselfAndALaterCallIsIgnored) {
  Profiler profiler;
  TaskGraph g(profiler);
  std::atomic<int> successor_runs{0};
  TaskGraph::Done kept;
  const int message =
      g.add_message(::stardag::test_kinds::kind("kick1"), 0, [&](TaskGraph::Done done) {
        done();
        done();  // repeated: ignored
        kept = done;
        return std::uint64_t{3};
      });
  const int next = g.add(::stardag::test_kinds::kind("drift"), 0, [&] {
    ++successor_runs;
    return std::uint64_t{1};
  });
  g.depend(message, next);
  for (int run = 0; run < 50; ++run) {
    profiler.begin_step(run, 1, 0);
    g.run();
    const StepTrace& trace = profiler.end_step();
    kept();  // a done of a finished run: ignored by the next
    ASSERT_EQ(successor_runs.load(), run + 1);
    ASSERT_EQ(trace.events.size(), 2u);
    for (const TaskEvent& e : trace.events) {
      EXPECT_LE(e.start_ns, e.end_ns);
      if (e.node == message) {
        EXPECT_EQ(e.particles, 3u);
      }
    }
  }
}

TEST(MessageNodes, StillStartAfterATaskFailedAndTheRunRethrows) {
  Profiler profiler;
  TaskGraph g(profiler);
  Later later;
  std::atomic<int> starts{0}, skipped_body_ran{0};
  const int bad = g.add(::stardag::test_kinds::kind("drift"), 0,
                        []() -> std::uint64_t { throw std::runtime_error("cell 0 failed"); });
  const int message =
      g.add_message(::stardag::test_kinds::kind("kick1"), 0, [&](TaskGraph::Done done) {
        ++starts;
        later.call(1ms, done);
        return std::uint64_t{1};
      });
  g.depend(bad, message);
  const int next = g.add(::stardag::test_kinds::kind("drift"), 1, [&] {
    ++skipped_body_ran;
    return std::uint64_t{1};
  });
  g.depend(message, next);
  for (int run = 0; run < 50; ++run) {
    EXPECT_THROW(g.run(), std::runtime_error);
    later.join();
  }
  EXPECT_EQ(starts.load(), 50);
  EXPECT_EQ(skipped_body_ran.load(), 0);
}

TEST(MessageNodes, AStartThatThrowsEndsTheRunWithItsError) {
  Profiler profiler;
  TaskGraph g(profiler);
  std::atomic<int> after{0};
  const int message = g.add_message(
      ::stardag::test_kinds::kind("kick1"), 0,
      [](TaskGraph::Done) -> std::uint64_t { throw std::runtime_error("cannot pack"); });
  const int next = g.add(::stardag::test_kinds::kind("drift"), 0, [&] {
    ++after;
    return std::uint64_t{1};
  });
  g.depend(message, next);
  for (int run = 0; run < 3; ++run) {
    try {
      g.run();
      ADD_FAILURE() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "cannot pack");
    }
  }
  EXPECT_EQ(after.load(), 0);
}

// --- The message thread, on every rank -------------------------------------------------------

TEST(MessageThread, RejectsPeersAndTagsOutOfRange) {
  MessageThread messages(MPI_COMM_WORLD);
  char byte = 0;
  EXPECT_THROW(messages.send(messages.ranks(), 0, &byte, 1, [] {}), std::invalid_argument);
  EXPECT_THROW(messages.receive(-1, 0, &byte, 1, [] {}), std::invalid_argument);
  EXPECT_THROW(messages.send(0, -1, &byte, 1, [] {}), std::invalid_argument);
  EXPECT_THROW(messages.send(0, 0, nullptr, 1, [] {}), std::invalid_argument);
  EXPECT_EQ(messages.pending(), 0u);
  EXPECT_FALSE(messages.failed());
}

TEST(MessageThread, SelfMessagesWorkIncludingEmptyOnes) {
  MessageThread messages(MPI_COMM_WORLD);
  const int me = messages.rank();
  std::vector<int> out(100), in(100, -1);
  for (int i = 0; i < 100; ++i) out[static_cast<std::size_t>(i)] = 7 * i + me;
  std::atomic<int> done{0};
  // The receive handed over after the send: MPI matches them all the same.
  messages.send(me, 5, out.data(), out.size() * sizeof(int), [&] { ++done; });
  messages.receive(me, 5, in.data(), in.size() * sizeof(int), [&] { ++done; });
  messages.receive(me, 6, nullptr, 0, [&] { ++done; });
  messages.send(me, 6, nullptr, 0, [&] { ++done; });
  ASSERT_TRUE(wait_until([&] { return done.load() == 4; }));
  EXPECT_EQ(in, out);
  EXPECT_EQ(messages.pending(), 0u);
  EXPECT_FALSE(messages.failed()) << messages.error();
}

TEST(MessageThread, LongMessagesTravelInChunks) {
  // Chunks of 1000 bytes stand in for the INT_MAX limit of an MPI count.
  MessageThread messages(MPI_COMM_WORLD, 1000);
  const int next = (messages.rank() + 1) % messages.ranks();
  const int prev = (messages.rank() + messages.ranks() - 1) % messages.ranks();
  std::vector<unsigned char> out(10007), in(10007, 0);
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<unsigned char>((i * 31 + static_cast<std::size_t>(messages.rank())) % 251);
  std::atomic<int> done{0};
  messages.receive(prev, 1, in.data(), in.size(), [&] { ++done; });
  messages.send(next, 1, out.data(), out.size(), [&] { ++done; });
  ASSERT_TRUE(wait_until([&] { return done.load() == 2; }));
  for (std::size_t i = 0; i < in.size(); ++i) {
    ASSERT_EQ(in[i], static_cast<unsigned char>((i * 31 + static_cast<std::size_t>(prev)) % 251))
        << "byte " << i;
  }
  EXPECT_FALSE(messages.failed()) << messages.error();
}

TEST(MessageThread, AMessageLongerThanExpectedIsReportedNotAHang) {
  MessageThread messages(MPI_COMM_WORLD);
  const int next = (messages.rank() + 1) % messages.ranks();
  const int prev = (messages.rank() + messages.ranks() - 1) % messages.ranks();
  std::vector<char> out(16, 'x'), in(8, 0);
  std::atomic<int> done{0};
  messages.send(next, 3, out.data(), out.size(), [&] { ++done; });
  messages.receive(prev, 3, in.data(), in.size(), [&] { ++done; });
  ASSERT_TRUE(wait_until([&] { return done.load() == 2; }));
  EXPECT_TRUE(messages.failed());
  const std::string error = messages.error();
  EXPECT_NE(error.find("rank " + std::to_string(messages.rank()) + ": "), std::string::npos)
      << error;
  EXPECT_NE(error.find("from rank " + std::to_string(prev) + " (tag 3, 8 bytes)"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("longer"), std::string::npos) << error;
  EXPECT_EQ(messages.pending(), 0u);
  MPI_Barrier(MPI_COMM_WORLD);
}

TEST(MessageThread, AMessageShorterThanExpectedEndsTheGraphAndIsReported) {
  MessageThread messages(MPI_COMM_WORLD);
  const int next = (messages.rank() + 1) % messages.ranks();
  const int prev = (messages.rank() + messages.ranks() - 1) % messages.ranks();
  std::vector<char> out(4, 'y'), in(8, 0);
  Profiler profiler;
  TaskGraph g(profiler);
  bool consumed = false;
  const int send =
      g.add_message(::stardag::test_kinds::kind("kick1"), 0, [&](TaskGraph::Done done) {
        messages.send(next, 4, out.data(), out.size(), std::move(done));
        return std::uint64_t{1};
      });
  const int receive =
      g.add_message(::stardag::test_kinds::kind("kick1"), 1, [&](TaskGraph::Done done) {
        messages.receive(prev, 4, in.data(), in.size(), std::move(done));
        return std::uint64_t{2};
      });
  const int consume = g.add(::stardag::test_kinds::kind("drift"), 0, [&] {
    consumed = true;
    return std::uint64_t{1};
  });
  g.depend(receive, consume);
  (void)send;
  g.run();  // returns: the receive is done, in error
  EXPECT_TRUE(consumed);
  EXPECT_TRUE(messages.failed());
  EXPECT_NE(messages.error().find("4 bytes arrived where 8 were expected"), std::string::npos)
      << messages.error();
  EXPECT_EQ(std::string(in.data(), 4), "yyyy");  // what arrived
  MPI_Barrier(MPI_COMM_WORLD);
}

// --- Message nodes over MPI ------------------------------------------------------------------

// Each rank sends a buffer to rank + 1 and relays what it receives from rank - 1 on to
// rank + 1; a local task runs meanwhile and a consumer checks both buffers.
struct Ring {
  Ring(MessageThread& m, TaskGraph& g, int fail_rank = -1, int fail_run = -1)
      : messages(m), graph(g), fail_rank_(fail_rank), fail_run_(fail_run) {
    me = messages.rank();
    ranks = messages.ranks();
    next = (me + 1) % ranks;
    prev = (me + ranks - 1) % ranks;
    out.resize(kSmall);
    in.resize(kSmall);
    big_out.resize(kBig);
    big_in.resize(kBig);
    relayed.resize(kSmall);
    const int produce = graph.add(::stardag::test_kinds::kind("drift"), 0, [this] {
      if (me == fail_rank_ && run == fail_run_) throw std::runtime_error("produce failed");
      if (run % 7 == 3) std::this_thread::sleep_for(2ms);  // a late sender
      std::this_thread::sleep_for(produce_delay);
      for (std::size_t i = 0; i < kSmall; ++i) out[i] = payload(me, run, i);
      for (std::size_t i = 0; i < kBig; ++i) big_out[i] = payload(me, run, i);
      return std::uint64_t{kSmall};
    });
    const int send = message(::stardag::test_kinds::kind("kick1"), 0, [this](TaskGraph::Done done) {
      messages.send(next, 1, out.data(), kSmall * sizeof(double), std::move(done));
      return std::uint64_t{kSmall};
    });
    const int send_big =
        message(::stardag::test_kinds::kind("kick1"), 1, [this](TaskGraph::Done done) {
          messages.send(next, 2, big_out.data(), kBig * sizeof(double), std::move(done));
          return std::uint64_t{kBig};
        });
    graph.depend(produce, send);
    graph.depend(produce, send_big);
    // Receives have no predecessors: posted as the run starts.
    receive = message(::stardag::test_kinds::kind("kick1"), 2, [this](TaskGraph::Done done) {
      messages.receive(prev, 1, in.data(), kSmall * sizeof(double), std::move(done));
      return std::uint64_t{kSmall};
    });
    const int receive_big =
        message(::stardag::test_kinds::kind("kick1"), 3, [this](TaskGraph::Done done) {
          messages.receive(prev, 2, big_in.data(), kBig * sizeof(double), std::move(done));
          return std::uint64_t{kBig};
        });
    // Message after message: the relay sends what the receive brought.
    const int relay =
        message(::stardag::test_kinds::kind("kick1"), 4, [this](TaskGraph::Done done) {
          messages.send(next, 3, in.data(), kSmall * sizeof(double), std::move(done));
          return std::uint64_t{kSmall};
        });
    graph.depend(receive, relay);
    const int receive_relayed =
        message(::stardag::test_kinds::kind("kick1"), 5, [this](TaskGraph::Done done) {
          messages.receive(prev, 3, relayed.data(), kSmall * sizeof(double), std::move(done));
          return std::uint64_t{kSmall};
        });
    work = graph.add(::stardag::test_kinds::kind("drift"), 1, [this] {
      double sum = 0.0;
      for (int i = 0; i < 200000; ++i) sum += 1.0 / (1.0 + i);
      work_sum = sum;
      return std::uint64_t{1};
    });
    const int consume = graph.add(::stardag::test_kinds::kind("drift"), 2, [this] {
      const int prev2 = (me + 2 * ranks - 2) % ranks;
      for (std::size_t i = 0; i < kSmall; ++i) {
        if (in[i] != payload(prev, run, i)) ++wrong;
        if (relayed[i] != payload(prev2, run, i)) ++wrong;
      }
      for (std::size_t i = 0; i < kBig; ++i)
        if (big_in[i] != payload(prev, run, i)) ++wrong;
      ++consumed;
      return std::uint64_t{kSmall};
    });
    graph.depend(receive, consume);
    graph.depend(receive_big, consume);
    graph.depend(receive_relayed, consume);
    graph.depend(work, consume);
    graph.depend(produce, consume);
  }

  int message(TaskKind kind, int cell, TaskGraph::Start start) {
    const int id = graph.add_message(kind, cell, std::move(start));
    message_nodes.push_back(id);
    return id;
  }

  static constexpr std::size_t kSmall = 128;       // 1 KiB: sent eagerly
  static constexpr std::size_t kBig = 256 * 1024;  // 2 MiB: rendezvous, needs progress
  MessageThread& messages;
  TaskGraph& graph;
  int me = 0, ranks = 1, next = 0, prev = 0;
  int run = 0;
  std::chrono::microseconds produce_delay{0};
  int receive = -1, work = -1;
  std::vector<int> message_nodes;
  std::vector<double> out, in, big_out, big_in, relayed;
  double work_sum = 0.0;
  std::atomic<int> wrong{0}, consumed{0};
  int fail_rank_, fail_run_;
};

TEST(MessageGraph, RingExchangeRunFiftyTimesWithChangingPayloads) {
  MessageThread messages(MPI_COMM_WORLD);
  Profiler profiler;
  TaskGraph g(profiler);
  Ring ring(messages, g);
  for (int run = 0; run < 50; ++run) {
    ring.run = run;
    g.run();
    ASSERT_EQ(ring.consumed.load(), run + 1);
    ASSERT_EQ(ring.wrong.load(), 0) << "run " << run;
    ASSERT_EQ(messages.pending(), 0u);
    // The main thread's own collective between runs, while the message thread is idle.
    long sum = 0, one = 1;
    MPI_Allreduce(&one, &sum, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
    ASSERT_EQ(sum, world_size());
  }
  EXPECT_FALSE(messages.failed()) << messages.error();
}

TEST(MessageGraph, TheMessageThreadMakesNoMpiCallBetweenRuns) {
  MessageThread messages(MPI_COMM_WORLD);
  Profiler profiler;
  TaskGraph g(profiler);
  Ring ring(messages, g);
  for (int run = 0; run < 3; ++run) {
    ring.run = run;
    g.run();
    const long polls = testsome_calls.load();
    std::this_thread::sleep_for(20ms);
    EXPECT_EQ(testsome_calls.load(), polls) << "the idle message thread polled MPI";
    MPI_Barrier(MPI_COMM_WORLD);
  }
  EXPECT_EQ(ring.wrong.load(), 0);
}

TEST(MessageGraph, ATaskThatThrowsOnOneRankFailsThatRankOnlyAndNobodyHangs) {
  MessageThread messages(MPI_COMM_WORLD);
  Profiler profiler;
  TaskGraph g(profiler);
  const int fail_rank = messages.ranks() - 1, fail_run = 3;
  Ring ring(messages, g, fail_rank, fail_run);
  int throws = 0;
  for (int run = 0; run < 8; ++run) {
    ring.run = run;
    const int wrong_before = ring.wrong.load();
    try {
      g.run();
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "produce failed");
      EXPECT_EQ(run, fail_run);
      ++throws;
    }
    EXPECT_EQ(messages.pending(), 0u);
    // The failing rank sent its stale buffer: its neighbours' checks of that run fail; all
    // the runs after it must be right again (every message matched its own receive).
    if (run == fail_run) ring.wrong = wrong_before;
    EXPECT_EQ(ring.wrong.load(), wrong_before) << "run " << run;
  }
  EXPECT_EQ(throws, messages.rank() == fail_rank ? 1 : 0);
  int total = 0;
  MPI_Allreduce(&throws, &total, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(total, 1);
  // The failing rank skipped its consumer in that run only.
  EXPECT_EQ(ring.consumed.load(), messages.rank() == fail_rank ? 7 : 8);
  EXPECT_FALSE(messages.failed()) << messages.error();
}

TEST(MessageGraph, MessageEventsAreSpansOnTheMessageThreadsRow) {
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 2);
  MessageThread messages(MPI_COMM_WORLD);
  Profiler profiler;
  TaskGraph g(profiler);
  Ring ring(messages, g);
  // The receives start as the run does, long before their senders have produced: their
  // done comes from the message thread.
  ring.produce_delay = 20ms;
  for (int run = 0; run < 3; ++run) {
    ring.run = run;
    profiler.begin_step(run, 2, messages.rank());
    g.run();
    const StepTrace& trace = profiler.end_step();
    EXPECT_EQ(trace.events.size(), g.size());  // every task and message left one event
    std::set<std::int32_t> worker_threads;
    std::vector<TaskEvent> by_node(g.size());
    for (const TaskEvent& e : trace.events) {
      if (e.node < 0 || e.node >= static_cast<int>(g.size())) continue;
      by_node[static_cast<std::size_t>(e.node)] = e;
      if (std::count(ring.message_nodes.begin(), ring.message_nodes.end(), e.node) == 0)
        worker_threads.insert(e.thread);
    }
    for (int id : ring.message_nodes) {
      const TaskEvent& e = by_node[static_cast<std::size_t>(id)];
      EXPECT_EQ(e.node, id);
      EXPECT_LE(e.start_ns, e.end_ns);
      EXPECT_GT(e.particles, 0u);
    }
    const TaskEvent& receive = by_node[static_cast<std::size_t>(ring.receive)];
    EXPECT_EQ(worker_threads.count(receive.thread), 0u) << "receive on a worker's row";
    EXPECT_GE(receive.thread, 0);
    EXPECT_EQ(receive.particles, Ring::kSmall);
    EXPECT_EQ(ring.wrong.load(), 0);
    MPI_Barrier(MPI_COMM_WORLD);
  }
}

// Ping-pong of 1 KiB between ranks 0 and 1 through message nodes, against blocking MPI on
// the main thread. Prints the figures; asserts only that everything arrived.
TEST(MessageGraph, PingPongLatency) {
  MessageThread messages(MPI_COMM_WORLD);
  const int me = messages.rank();
  if (messages.ranks() < 2) GTEST_SKIP() << "needs two ranks";
  if (me > 1) {
    MPI_Comm unused;
    MPI_Comm_split(MPI_COMM_WORLD, MPI_UNDEFINED, me, &unused);
    MPI_Barrier(MPI_COMM_WORLD);
    return;
  }
  const int other = 1 - me;
  constexpr int kRounds = 200;
  constexpr int kBytes = 1024;
  std::vector<char> out(std::size_t{kBytes}, static_cast<char>(me)), in(std::size_t{kBytes}, 0);
  Profiler profiler;
  TaskGraph g(profiler);
  std::atomic<int> arrived{0};
  int previous = -1;
  for (int k = 0; k < kRounds; ++k) {
    const auto send = [&](TaskGraph::Done done) {
      messages.send(other, 10, out.data(), kBytes, std::move(done));
      return std::uint64_t{1};
    };
    const auto receive = [&](TaskGraph::Done done) {
      messages.receive(other, 10, in.data(), kBytes, [&, done] {
        ++arrived;
        done();
      });
      return std::uint64_t{1};
    };
    // Rank 0 sends, then waits for the reply; rank 1 replies to each message.
    const int r = g.add_message(::stardag::test_kinds::kind("kick1"), 2 * k, receive);
    const int s = g.add_message(::stardag::test_kinds::kind("kick1"), 2 * k + 1, send);
    if (me == 0) {
      if (previous >= 0) {
        g.depend(previous, s);
        g.depend(previous, r);
      }
    } else {
      if (previous >= 0) g.depend(previous, r);
      g.depend(r, s);
    }
    previous = r;
  }
  double best_graph = 1e30;
  for (int repeat = 0; repeat < 5; ++repeat) {
    const double t0 = MPI_Wtime();
    g.run();
    best_graph = std::min(best_graph, MPI_Wtime() - t0);
  }
  EXPECT_EQ(arrived.load(), 5 * kRounds);
  EXPECT_FALSE(messages.failed()) << messages.error();

  // Ranks 0 and 1 only: a communicator of the two.
  MPI_Comm comm;
  MPI_Comm_split(MPI_COMM_WORLD, 0, me, &comm);
  double best_mpi = 1e30;
  for (int repeat = 0; repeat < 5; ++repeat) {
    const double t0 = MPI_Wtime();
    for (int k = 0; k < kRounds; ++k) {
      if (me == 0) {
        MPI_Send(out.data(), int{kBytes}, MPI_BYTE, other, 0, comm);
        MPI_Recv(in.data(), int{kBytes}, MPI_BYTE, other, 0, comm, MPI_STATUS_IGNORE);
      } else {
        MPI_Recv(in.data(), int{kBytes}, MPI_BYTE, other, 0, comm, MPI_STATUS_IGNORE);
        MPI_Send(out.data(), int{kBytes}, MPI_BYTE, other, 0, comm);
      }
    }
    best_mpi = std::min(best_mpi, MPI_Wtime() - t0);
  }
  MPI_Comm_free(&comm);
  if (me == 0) {
    std::printf(
        "[ ping-pong ] 1 KiB, %d round trips: message nodes %.1f us per round trip, "
        "blocking MPI %.1f us\n",
        kRounds, 1e6 * best_graph / kRounds, 1e6 * best_mpi / kRounds);
  }
  RecordProperty("graph_round_trip_us", std::to_string(1e6 * best_graph / kRounds));
  RecordProperty("mpi_round_trip_us", std::to_string(1e6 * best_mpi / kRounds));
  MPI_Barrier(MPI_COMM_WORLD);
}

}  // namespace
}  // namespace stardag::tasks

// MPI with threads: the message thread calls MPI beside the main thread.
int main(int argc, char** argv) {
  int provided = MPI_THREAD_SINGLE;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_MULTIPLE, &provided);
  if (provided < MPI_THREAD_SERIALIZED) {
    std::fprintf(stderr, "test_messages: MPI without thread support\n");
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  ::testing::InitGoogleTest(&argc, argv);
  const int result = RUN_ALL_TESTS();
  MPI_Finalize();
  return result;
}
