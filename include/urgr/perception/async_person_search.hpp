// The person search on its own thread: it takes 1-2.3 detector passes of 60-80 ms, far
// longer than a 33 ms camera frame, so it runs at its own pace on the newest frame offered to it
// (a frame still waiting when a newer one comes is dropped, never queued) while every frame is
// located with the newest completed search. PipelinedRecognizer's asynchronous mode runs it.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "urgr/perception/person_finder.hpp"

namespace urgr {

class AsyncPersonSearch {
 public:
  using Clock = std::chrono::steady_clock;
  /// The search of one frame; `frames_since_last_search` counts the frames offered since the last
  /// searched one (PersonFinder::find). Called on the search thread only, one frame at a time.
  using SearchFn = std::function<FoundPeople(const cv::Mat& bgr, int frames_since_last_search)>;

  struct Completed {
    std::uint64_t id = 0;      // 1, 2, ... in completion order; 0: no search has completed yet
    std::uint64_t frame = 0;   // the caller's number of the frame searched
    Clock::time_point offered; // when that frame was offered
    FoundPeople people;        // meaningful when ok()
    std::string error;         // what the search threw; empty when it succeeded
    double duration_ms = 0;    // how long the search ran
    bool ok() const { return error.empty(); }
  };

  struct Stats {
    std::uint64_t offered = 0, searched = 0, failed = 0;  // searched includes the failed ones
    std::vector<double> search_ms;                        // the latest searches' durations (at most
                                                          // kKeptDurations: a node runs for days)
    std::vector<double> guess_ms;  // beside search_ms: each search's gesture guess (user_policy
  };                               // gesturing; part of its duration), 0 where the guess did not run
  static constexpr std::size_t kKeptDurations = 4096;

  /// Forgets the people the search tracks (a scene cut); called on the search thread, between searches.
  using ForgetFn = std::function<void()>;

  /// Starts the search thread. Throws urgr::Error when `search` is empty. `nice` > 0 lowers the
  /// search thread's scheduling priority (Linux: the thread's own nice value, raised by that much) so
  /// that the frame's own path (crop, pose, the nets) runs first when both want a core; where the
  /// system refuses, the thread runs at the process's priority. `forget` (may be empty) runs before
  /// the search of a frame offered with `forget_first`.
  explicit AsyncPersonSearch(SearchFn search, int nice = 0, ForgetFn forget = {});
  /// Lets a search in progress finish (a frame still waiting is dropped), then stops the thread.
  ~AsyncPersonSearch();
  AsyncPersonSearch(const AsyncPersonSearch&) = delete;
  AsyncPersonSearch& operator=(const AsyncPersonSearch&) = delete;

  /// Hands frame number `frame` (increasing) to the search, copied: the caller may reuse its buffer.
  /// A frame offered earlier and not yet taken by the search thread is dropped. `forget_first`: the
  /// people tracked are forgotten before this frame's search (or a newer one's, if this one is
  /// dropped), which then starts a new sequence (frames_since_last_search 1).
  void offer(const cv::Mat& bgr, std::uint64_t frame, Clock::time_point offered, bool forget_first = false);
  /// The newest completed search.
  Completed newest() const;
  /// No frame waiting, no search running.
  bool idle() const;
  /// offer(), then waits for that frame's search and returns it. Call it only when idle() (from the
  /// one thread that offers frames, so nothing can slip in between).
  Completed searchAndWait(const cv::Mat& bgr, std::uint64_t frame, Clock::time_point offered,
                          bool forget_first = false);
  /// Waits until the search thread has taken and finished every frame offered so far.
  void waitIdle();
  /// waitIdle(), then forgets every search (the next one starts a new sequence).
  void clear();
  Stats stats() const;

 private:
  void work();

  SearchFn search_;
  int nice_ = 0;
  ForgetFn forget_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  struct Waiting {
    cv::Mat bgr;
    std::uint64_t frame;
    Clock::time_point offered;
    bool forget_first;
  };
  std::optional<Waiting> waiting_;            // the newest frame offered, not yet taken
  std::optional<std::uint64_t> last_searched_;  // number of the frame the previous search ran on
  bool searching_ = false;
  bool stopping_ = false;
  Completed newest_;
  Stats stats_;
  std::thread thread_;  // last: starts once everything above exists
};

}  // namespace urgr
