#include "stardag/tasks/messages.hpp"

#include <algorithm>
#include <chrono>
#include <climits>
#include <stdexcept>
#include <utility>

#include "stardag/error.hpp"

#ifdef __linux__
#include <sys/prctl.h>
#endif

namespace stardag::tasks {
namespace {

std::string mpi_error_string(int code) {
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  if (MPI_Error_string(code, text, &length) != MPI_SUCCESS)
    return "MPI error " + std::to_string(code);
  return std::string(text, static_cast<std::size_t>(length));
}

const char* thread_level_name(int level) {
  switch (level) {
    case MPI_THREAD_SINGLE:
      return "MPI_THREAD_SINGLE";
    case MPI_THREAD_FUNNELED:
      return "MPI_THREAD_FUNNELED";
    case MPI_THREAD_SERIALIZED:
      return "MPI_THREAD_SERIALIZED";
    default:
      return "MPI_THREAD_MULTIPLE";
  }
}

}  // namespace

struct MessageThread::Message {
  bool receive;
  int peer;
  int tag;
  char* data;
  std::size_t bytes;
  Done done;
  std::size_t chunks_left = 0;

  std::string describe() const {
    return std::string("the message ") + (receive ? "from" : "to") + " rank " +
           std::to_string(peer) + " (tag " + std::to_string(tag) + ", " + std::to_string(bytes) +
           " bytes)";
  }
};

MessageThread::MessageThread(MPI_Comm comm, std::size_t max_chunk_bytes)
    : max_chunk_bytes_(max_chunk_bytes) {
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) fail("the MPI message thread needs MPI to be initialised first");
  int level = MPI_THREAD_SINGLE;
  MPI_Query_thread(&level);
  if (level < MPI_THREAD_SERIALIZED) {
    fail(
        "MPI provides only {}; the message thread needs MPI_THREAD_SERIALIZED or "
        "MPI_THREAD_MULTIPLE (an MPI library built with thread support)",
        thread_level_name(level));
  }
  if (max_chunk_bytes_ == 0 || max_chunk_bytes_ > static_cast<std::size_t>(INT_MAX))
    throw std::invalid_argument("MessageThread: max_chunk_bytes must be in [1, INT_MAX]");
  MPI_Comm_dup(comm, &comm_);
  MPI_Comm_set_errhandler(comm_, MPI_ERRORS_RETURN);
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &ranks_);
  int* tag_ub = nullptr;
  int flag = 0;
  MPI_Comm_get_attr(comm_, MPI_TAG_UB, &tag_ub, &flag);
  if (flag && tag_ub) tag_ub_ = *tag_ub;
  thread_ = std::thread([this] { loop(); });
}

MessageThread::~MessageThread() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  thread_.join();
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) MPI_Comm_free(&comm_);
}

void MessageThread::send(int peer, int tag, const void* data, std::size_t bytes, Done done) {
  // MPI never writes through a send buffer; Message keeps one pointer type for both ways.
  post(peer, tag, static_cast<char*>(const_cast<void*>(data)), bytes, false, std::move(done));
}

void MessageThread::receive(int peer, int tag, void* data, std::size_t bytes, Done done) {
  post(peer, tag, static_cast<char*>(data), bytes, true, std::move(done));
}

void MessageThread::post(int peer, int tag, char* data, std::size_t bytes, bool receive,
                         Done done) {
  if (peer < 0 || peer >= ranks_) {
    throw std::invalid_argument("MessageThread: peer " + std::to_string(peer) +
                                " is not a rank of " + std::to_string(ranks_));
  }
  if (tag < 0 || tag > tag_ub_) {
    throw std::invalid_argument("MessageThread: tag " + std::to_string(tag) + " not in [0, " +
                                std::to_string(tag_ub_) + "]");
  }
  if (data == nullptr && bytes > 0)
    throw std::invalid_argument("MessageThread: a null buffer for " + std::to_string(bytes) +
                                " bytes");
  auto message =
      std::make_unique<Message>(Message{receive, peer, tag, data, bytes, std::move(done)});
  pending_.fetch_add(1, std::memory_order_relaxed);
  bool wake = false;
  {
    std::lock_guard lock(mutex_);
    incoming_.push_back(std::move(message));
    wake = waiting_;
  }
  // While it polls the thread looks at incoming_ anyway: no system call then.
  if (wake) wake_.notify_one();
}

std::string MessageThread::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

void MessageThread::report(const std::string& what) {
  std::lock_guard lock(mutex_);
  if (error_.empty()) error_ = "rank " + std::to_string(rank_) + ": " + what;
  failed_.store(true, std::memory_order_release);
}

void MessageThread::loop() {
#ifdef __linux__
  // The default timer slack (50 us) would stretch each 20 us nap to about 70 us.
  prctl(PR_SET_TIMERSLACK, 1000UL, 0UL, 0UL, 0UL);
#endif
  using Clock = std::chrono::steady_clock;
  // After any activity the thread polls and yields for a moment (a reply is often close);
  // then it naps between polls, each nap twice the last up to kLongestNap, leaving the cores
  // to the workers: on a rank whose workers fill its cores, frequent wake-ups cost more in
  // stolen time (Sedov 32^3 on 2 ranks x 1 thread: 5.0 s with 20 us naps, 3.3 s with 200 us)
  // than the latency a late poll adds.
  constexpr auto kSpin = std::chrono::microseconds(5);
  constexpr auto kFirstNap = std::chrono::microseconds(20);
  constexpr auto kLongestNap = std::chrono::microseconds(320);
  std::vector<std::unique_ptr<Message>> posts;
  auto last_activity = Clock::now();
  auto nap = kFirstNap;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      if (incoming_.empty()) {
        if (requests_.empty()) {
          // Idle: no MPI call until a message is handed over, so the main thread has MPI to
          // itself between graph runs.
          if (stop_) return;
          waiting_ = true;
          wake_.wait(lock, [this] { return stop_ || !incoming_.empty(); });
          waiting_ = false;
          if (incoming_.empty()) return;
        } else if (Clock::now() - last_activity > kSpin) {
          waiting_ = true;
          wake_.wait_for(lock, nap, [this] { return !incoming_.empty(); });
          waiting_ = false;
          nap = std::min(2 * nap, std::chrono::duration_cast<decltype(nap)>(kLongestNap));
        }
      }
      posts.swap(incoming_);
    }
    const bool posted = !posts.empty();
    for (auto& message : posts) start(std::move(message));
    posts.clear();
    if (progress() || posted) {
      last_activity = Clock::now();
      nap = kFirstNap;
    } else if (Clock::now() - last_activity <= kSpin) {
      std::this_thread::yield();
    }
  }
}

void MessageThread::start(std::unique_ptr<Message> owned) {
  Message* message = owned.release();  // owned by its chunks until the last completes
  const std::size_t bytes = message->bytes;
  const std::size_t chunks = bytes == 0 ? 1 : (bytes + max_chunk_bytes_ - 1) / max_chunk_bytes_;
  message->chunks_left = chunks;
  for (std::size_t k = 0; k < chunks; ++k) {
    const std::size_t offset = k * max_chunk_bytes_;
    const std::size_t length = std::min(max_chunk_bytes_, bytes - offset);
    char* const data = message->data == nullptr ? nullptr : message->data + offset;
    const int count = static_cast<int>(length);
    MPI_Request request = MPI_REQUEST_NULL;
    const int code =
        message->receive
            ? MPI_Irecv(data, count, MPI_BYTE, message->peer, message->tag, comm_, &request)
            : MPI_Isend(data, count, MPI_BYTE, message->peer, message->tag, comm_, &request);
    if (code == MPI_SUCCESS) {
      requests_.push_back(request);
      chunks_.push_back({message, length});
      continue;
    }
    report(message->describe() + ": " + mpi_error_string(code));
    if (--message->chunks_left == 0) finish(message);
  }
}

void MessageThread::finish(Message* message) {
  std::unique_ptr<Message> owned(message);
  // Before done: a graph released by the last done sees no message pending.
  pending_.fetch_sub(1, std::memory_order_release);
  if (!owned->done) return;
  try {
    owned->done();
  } catch (const std::exception& e) {
    report(owned->describe() + ": its completion callback threw: " + e.what());
  } catch (...) {
    report(owned->describe() + ": its completion callback threw");
  }
}

bool MessageThread::progress() {
  if (requests_.empty()) return false;
  const int n = static_cast<int>(requests_.size());
  indices_.resize(requests_.size());
  statuses_.resize(requests_.size());
  int completed = 0;
  const int code = MPI_Testsome(n, requests_.data(), &completed, indices_.data(), statuses_.data());
  if (code != MPI_SUCCESS && code != MPI_ERR_IN_STATUS) {
    // Nothing can be said of any request: end them all, so that no node waits for ever.
    report("MPI_Testsome failed (" + mpi_error_string(code) + "); " + std::to_string(n) +
           " requests abandoned");
    for (Chunk& chunk : chunks_)
      if (--chunk.message->chunks_left == 0) finished_.push_back(chunk.message);
    requests_.clear();
    chunks_.clear();
  } else {
    if (completed == MPI_UNDEFINED || completed == 0) return false;
    for (int k = 0; k < completed; ++k) {
      const std::size_t i = static_cast<std::size_t>(indices_[static_cast<std::size_t>(k)]);
      const MPI_Status& status = statuses_[static_cast<std::size_t>(k)];
      Chunk& chunk = chunks_[i];
      const int error = code == MPI_ERR_IN_STATUS ? status.MPI_ERROR : MPI_SUCCESS;
      if (error != MPI_SUCCESS) {
        int error_class = error;
        MPI_Error_class(error, &error_class);
        report(chunk.message->describe() +
               (error_class == MPI_ERR_TRUNCATE ? ": the message that arrived is longer ("
                                                : ": failed (") +
               mpi_error_string(error) + ")");
        // A request that completed in error is not freed by MPI_Testsome.
        if (requests_[i] != MPI_REQUEST_NULL) MPI_Request_free(&requests_[i]);
      } else if (chunk.message->receive) {
        int count = 0;
        MPI_Get_count(&status, MPI_BYTE, &count);
        if (static_cast<std::size_t>(count) != chunk.bytes) {
          report(chunk.message->describe() + ": " + std::to_string(count) +
                 " bytes arrived where " + std::to_string(chunk.bytes) + " were expected");
        }
      }
      if (--chunk.message->chunks_left == 0) finished_.push_back(chunk.message);
      chunk.message = nullptr;
    }
    std::size_t kept = 0;
    for (std::size_t i = 0; i < chunks_.size(); ++i) {
      if (chunks_[i].message == nullptr) continue;
      requests_[kept] = requests_[i];
      chunks_[kept] = chunks_[i];
      ++kept;
    }
    requests_.resize(kept);
    chunks_.resize(kept);
  }
  for (Message* message : finished_) finish(message);
  finished_.clear();
  return true;
}

}  // namespace stardag::tasks
