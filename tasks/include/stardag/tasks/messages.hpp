#pragma once
// Asynchronous point-to-point messages for the step's task graph. One thread per process
// drives MPI: tasks hand it a buffer and a callback and return at once (no task ever blocks
// in MPI); it posts MPI_Isend / MPI_Irecv, polls them with MPI_Testsome and calls the
// callback when a message has completed, which releases the graph node waiting for it
// (TaskGraph::add_message).
//
// Between graph runs the thread makes no MPI call at all (it sleeps on a condition variable
// while nothing is in flight), so the main thread may call collectives then. MPI must be
// initialised with MPI_THREAD_SERIALIZED or more (MPI_THREAD_MULTIPLE if tasks call MPI).
//
//   MessageThread messages(MPI_COMM_WORLD);  // collective: every rank constructs one
//   messages.send(peer, tag, out.data(), out.size(), done);     // from a task, returns at once
//   messages.receive(peer, tag, in.data(), in.size(), done);    // `in` must not move until done
//   ... after the graph has run: if (messages.failed()) fail("{}", messages.error());
#include <mpi.h>

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace stardag::tasks {

class MessageThread {
 public:
  using Done = std::function<void()>;
  // MPI counts are ints: longer messages travel as several messages of at most this size.
  static constexpr std::size_t kMaxChunkBytes = std::size_t{1} << 30;

  // Collective over `comm`: the thread works on a duplicate of it, so its messages never
  // match anyone else's and its errors are returned (MPI_ERRORS_RETURN) instead of aborting.
  // Throws stardag::Error when MPI lacks the thread support. `max_chunk_bytes` is for tests.
  explicit MessageThread(MPI_Comm comm, std::size_t max_chunk_bytes = kMaxChunkBytes);
  // Lets the messages in flight complete (they point into their callers' buffers), then
  // stops the thread and frees the communicator: call it before MPI_Finalize.
  ~MessageThread();
  MessageThread(const MessageThread&) = delete;
  MessageThread& operator=(const MessageThread&) = delete;

  // Thread-safe and never block. `data` must stay valid (and, for a receive, untouched)
  // until `done` has been called, on the message thread. Messages between the same two
  // ranks with the same tag match in the order they were handed over (MPI's order).
  // A receive expects exactly `bytes`: a message of another size is an error, reported by
  // failed() / error(); done is called all the same so that nothing waits for ever, and the
  // buffer holds what arrived. `peer` may be this rank. Both throw std::invalid_argument on a
  // peer or tag out of range.
  void send(int peer, int tag, const void* data, std::size_t bytes, Done done);
  void receive(int peer, int tag, void* data, std::size_t bytes, Done done);

  // Messages handed over and not yet done (zero between graph runs).
  std::size_t pending() const { return pending_.load(std::memory_order_acquire); }
  // Whether a message has failed (wrong size, MPI error) since construction, and the first
  // such error, naming this rank, the peer and the tag.
  bool failed() const { return failed_.load(std::memory_order_acquire); }
  std::string error() const;

  int rank() const { return rank_; }
  int ranks() const { return ranks_; }

 private:
  struct Message;
  void post(int peer, int tag, char* data, std::size_t bytes, bool receive, Done done);
  void loop();
  void start(std::unique_ptr<Message> message);
  bool progress();                // true when a request completed
  void finish(Message* message);  // calls done and frees the message
  void report(const std::string& what);

  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0, ranks_ = 1, tag_ub_ = 32767;
  std::size_t max_chunk_bytes_;

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<std::unique_ptr<Message>> incoming_;  // handed over, not yet posted
  bool waiting_ = false;                            // the thread sleeps on wake_
  bool stop_ = false;
  std::atomic<std::size_t> pending_{0};
  std::atomic<bool> failed_{false};
  std::string error_;  // guarded by mutex_

  // The message thread's own: posted requests and the message chunk each belongs to.
  struct Chunk {
    Message* message;
    std::size_t bytes;
  };
  std::vector<MPI_Request> requests_;
  std::vector<Chunk> chunks_;
  std::vector<int> indices_;  // MPI_Testsome's outputs, kept to poll without allocating
  std::vector<MPI_Status> statuses_;
  std::vector<Message*> finished_;

  std::thread thread_;  // last: starts once everything above is ready
};

}  // namespace stardag::tasks
