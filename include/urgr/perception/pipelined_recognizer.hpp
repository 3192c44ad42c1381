// The Recognizer spread over two threads: the person search of frame t+1 runs in the caller's thread
// while HQ-Net + GViT of frame t run on a worker, so the two largest stages use both cores (each net on
// one OpenCV thread is as fast as on two at these sizes: training/MODEL_CHOICES.md). Results come out
// in submission order, each with the caller's tag, and every submitted frame gets exactly one result:
// a recognition, or the error of the stage that failed on it.
//
// Asynchronous search (config.search.asynchronous): the person search leaves the frame's path and
// runs on a third thread (AsyncPersonSearch) on the newest frame; submit() locates each frame with the
// newest completed search's boxes predicted forward to it (predictFound) and crops it, the worker runs
// the nets. While a search runs, a frame whose newest search is older than search.max_age_s, failed,
// or lost the user has no user: gesture NONE, as when nobody is there, so the behaviour layer stops
// the robot. With no search running and none usable, the frame waits for its own search.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "urgr/perception/async_person_search.hpp"
#include "urgr/perception/recognizer.hpp"
#include "urgr/perception/scene_cut.hpp"
#include "urgr/perception/user_follower.hpp"

namespace urgr {

struct PipelinedResult {
  std::uint64_t sequence = 0;  // 0, 1, 2, ... in submit() order
  std::uint64_t tag = 0;       // the caller's, e.g. the image stamp
  Recognition recognition;     // meaningful when ok()
  std::string error;           // what the failing stage threw; empty when ok()
  double latency_ms = 0;       // submit() call to delivery

  bool ok() const { return error.empty(); }
  /// The recognition; throws urgr::Error with the stage's message when that frame failed.
  const Recognition& get() const;
};

class PipelinedRecognizer {
 public:
  using ResultCallback = std::function<void(PipelinedResult&& result)>;
  using LocateStage = std::function<Recognizer::Located(const cv::Mat& bgr, const CameraIntrinsics* camera)>;
  using NetStage = std::function<Recognition(Recognizer::Located located)>;
  using SearchStage = AsyncPersonSearch::SearchFn;
  using LocateFoundStage =
      std::function<Recognizer::Located(const cv::Mat& bgr, const CameraIntrinsics* camera, const FoundPeople& people)>;

  /// Loads the models as Recognizer does (throws urgr::Error naming the file). `on_result` runs on
  /// the worker thread, one call at a time, in submission order. config.detector.threads is ignored:
  /// both stages run on the process-wide cv::setNumThreads() (1 spreads the stages best over 2 cores).
  PipelinedRecognizer(const RecognizerConfig& config, ResultCallback on_result);
  /// The two stages given directly (tests inject slow or failing stages).
  PipelinedRecognizer(LocateStage locate, NetStage nets, ResultCallback on_result);
  /// The asynchronous search with its stages given directly (tests): `search` on the search thread,
  /// `locate_found` (the frame checks and the crop: Recognizer::locateFound) in submit(), `nets` on
  /// the worker. Throws urgr::Error on an invalid schedule or a missing stage.
  PipelinedRecognizer(SearchStage search, LocateFoundStage locate_found, NetStage nets,
                      const PersonSearchSchedule& schedule, ResultCallback on_result);
  /// Stops the search (a search in progress finishes), delivers every frame still in flight, then
  /// stops the worker.
  ~PipelinedRecognizer();
  PipelinedRecognizer(const PipelinedRecognizer&) = delete;
  PipelinedRecognizer& operator=(const PipelinedRecognizer&) = delete;

  /// Locates the user in `bgr` now, in this thread, and queues the nets for the worker; blocks while
  /// the worker has not yet taken the previous frame (at most two frames in flight). A bad frame is
  /// not thrown here: its result carries the error, in its place. Throws urgr::Error when the result
  /// callback threw on an earlier frame (that frame's result was not delivered).
  /// Asynchronous search: the frame is located with the newest completed search (it does not wait for
  /// a search in progress) and then offered to the search; a search that threw is the error of the
  /// first frame located after it. When no search is usable (none yet, too old, failed) and none is
  /// running, the frame waits for its own search instead (the first frame, a slow camera): one
  /// search's latency, and a user on single images.
  std::uint64_t submit(const cv::Mat& bgr, const CameraIntrinsics* camera = nullptr, std::uint64_t tag = 0);

  /// Waits until every submitted frame has been delivered. Throws as submit().
  void flush();

  /// flush(), waits for the search, then forgets tracked people, the user and every search: for
  /// unrelated images or after a camera jump.
  void reset();

  /// Asynchronous search: frames offered, searches run and failed, their durations (nullopt otherwise).
  std::optional<AsyncPersonSearch::Stats> searchStats() const;

  /// The sequential recognizer behind the stages (null when built from stage functions). Reset
  /// through reset() above, which also forgets the asynchronous search.
  Recognizer* recognizer() { return recognizer_.get(); }

 private:
  struct Job {
    PipelinedResult result;
    Recognizer::Located located;
    std::chrono::steady_clock::time_point submitted;
  };
  void work();
  void rethrowCallbackFailure();
  /// submit()'s locate stage in the asynchronous mode: the newest search predicted to this frame.
  Recognizer::Located locateWithNewestSearch(const cv::Mat& bgr, const CameraIntrinsics* camera,
                                             std::uint64_t sequence, std::chrono::steady_clock::time_point now);
  /// After a frame located with the newest search `search` (null: none usable): anchors the follower
  /// to a search it has not seen, then follows the pose to the next frame's box. False when the
  /// follower was anchored and the pose lost the user on this frame.
  bool learnFollow(const Recognition& seen, const AsyncPersonSearch::Completed* search, std::uint64_t sequence);
  void forgetFollowing();  // the follower and the record of the frames offered to the search

  std::unique_ptr<Recognizer> recognizer_;
  LocateStage locate_;        // synchronous: the whole locate() in submit()
  LocateFoundStage locate_found_;  // asynchronous: the crop in submit(), the search in search_
  NetStage nets_;
  ResultCallback on_result_;
  PersonSearchSchedule schedule_;
  std::uint64_t reported_failure_ = 0;  // id of the newest failed search already given to a frame
  // Asynchronous search with schedule_.follow_pose: the user's box follows the pose between searches;
  // a search is anchored with the pose read on its own frame (kept for the last frames offered to it).
  UserFollower follower_;
  std::deque<std::pair<std::uint64_t, Pose>> recent_poses_;
  std::uint64_t anchored_search_ = 0;   // id of the search the follower is anchored to
  std::optional<std::uint64_t> last_offered_;  // the frame last offered to the search (detect_every)
  SceneCutDetector scene_cut_;  // asynchronous: a frame unlike the one before (below)
  std::uint64_t first_after_cut_ = 0;  // only a search of this frame or a later one is used
  bool forget_on_offer_ = false;       // the next frame offered to the search forgets the people first

  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Job> queue_;   // located frames waiting for the nets (at most one)
  bool busy_ = false;       // the worker is running the nets or the callback
  bool stopping_ = false;
  std::string callback_failure_;
  std::uint64_t next_sequence_ = 0;
  std::thread worker_;      // starts once everything above exists
  std::unique_ptr<AsyncPersonSearch> search_;  // asynchronous mode; stopped first, it calls recognizer_
};

}  // namespace urgr
