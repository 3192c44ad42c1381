#include "urgr/perception/pipelined_recognizer.hpp"

#include <utility>

#include <opencv2/core.hpp>

#include "urgr/common/error.hpp"
#include "urgr/common/exception_text.hpp"

namespace urgr {
namespace {

/// cv::setNumThreads() is process-wide: a detector switching it around every pass (threads > 0) would
/// re-create the thread pool under the nets running on the other thread. Both stages use the global
/// setting instead (OpenCV runs a parallel loop that starts while another one runs serially).
RecognizerConfig withGlobalThreads(RecognizerConfig config) {
  config.detector.threads = 0;
  return config;
}

}  // namespace

const Recognition& PipelinedResult::get() const {
  if (!ok()) throw Error("frame " + std::to_string(sequence) + ": " + error);
  return recognition;
}

PipelinedRecognizer::PipelinedRecognizer(const RecognizerConfig& config, ResultCallback on_result)
    : recognizer_(std::make_unique<Recognizer>(withGlobalThreads(config))),
      nets_([this](Recognizer::Located located) { return recognizer_->enhanceAndClassify(std::move(located)); }),
      on_result_(std::move(on_result)),
      schedule_(config.search) {
  if (!on_result_) throw Error("pipelined recognizer: no result callback given");
  scene_cut_ = SceneCutDetector(schedule_.scene_cut_threshold);
  if (schedule_.asynchronous) {
    locate_found_ = [this](const cv::Mat& bgr, const CameraIntrinsics* camera, const FoundPeople& people) {
      return recognizer_->locateFound(bgr, camera, people, &follower_);
    };
    search_ = std::make_unique<AsyncPersonSearch>(
        [this](const cv::Mat& bgr, int frames_since_last_search) { return recognizer_->search(bgr, frames_since_last_search); },
        schedule_.search_nice, [this] { recognizer_->forgetPeople(); });
  } else {
    locate_ = [this](const cv::Mat& bgr, const CameraIntrinsics* camera) { return recognizer_->locate(bgr, camera); };
  }
  worker_ = std::thread(&PipelinedRecognizer::work, this);
}

PipelinedRecognizer::PipelinedRecognizer(SearchStage search, LocateFoundStage locate_found, NetStage nets,
                                         const PersonSearchSchedule& schedule, ResultCallback on_result)
    : locate_found_(std::move(locate_found)), nets_(std::move(nets)), on_result_(std::move(on_result)), schedule_(schedule) {
  schedule_.asynchronous = true;
  schedule_.validate();
  scene_cut_ = SceneCutDetector(schedule_.scene_cut_threshold);
  if (!search || !locate_found_ || !nets_ || !on_result_) {
    throw Error("pipelined recognizer: a stage or the result callback is missing");
  }
  search_ = std::make_unique<AsyncPersonSearch>(std::move(search), schedule_.search_nice);
  worker_ = std::thread(&PipelinedRecognizer::work, this);
}

PipelinedRecognizer::PipelinedRecognizer(LocateStage locate, NetStage nets, ResultCallback on_result)
    : locate_(std::move(locate)), nets_(std::move(nets)), on_result_(std::move(on_result)) {
  if (!locate_ || !nets_ || !on_result_) throw Error("pipelined recognizer: a stage or the result callback is missing");
  worker_ = std::thread(&PipelinedRecognizer::work, this);
}

PipelinedRecognizer::~PipelinedRecognizer() {
  search_.reset();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  worker_.join();
}

void PipelinedRecognizer::rethrowCallbackFailure() {
  if (callback_failure_.empty()) return;
  const std::string failure = std::move(callback_failure_);
  callback_failure_.clear();
  throw Error("pipelined recognizer: the result callback failed: " + failure);
}

std::uint64_t PipelinedRecognizer::submit(const cv::Mat& bgr, const CameraIntrinsics* camera, std::uint64_t tag) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    rethrowCallbackFailure();
  }
  Job job;
  job.submitted = std::chrono::steady_clock::now();
  job.result.tag = tag;
  job.result.sequence = next_sequence_++;
  try {
    job.located = search_ ? locateWithNewestSearch(bgr, camera, job.result.sequence, job.submitted) : locate_(bgr, camera);
  } catch (...) {
    job.result.error = exceptionText(std::current_exception());
  }
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return queue_.empty(); });
  queue_.push_back(std::move(job));
  changed_.notify_all();
  return queue_.back().result.sequence;
}

void PipelinedRecognizer::flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return queue_.empty() && !busy_; });
  rethrowCallbackFailure();
}

void PipelinedRecognizer::reset() {
  flush();
  if (search_) search_->clear();  // first: a search running now would track on into the new sequence
  if (recognizer_) recognizer_->reset();
  forgetFollowing();
  scene_cut_.reset();
  first_after_cut_ = 0;
  forget_on_offer_ = false;
}

void PipelinedRecognizer::forgetFollowing() {
  follower_.reset();
  recent_poses_.clear();
  anchored_search_ = 0;
  last_offered_.reset();
}

std::optional<AsyncPersonSearch::Stats> PipelinedRecognizer::searchStats() const {
  if (!search_) return std::nullopt;
  return search_->stats();
}

Recognizer::Located PipelinedRecognizer::locateWithNewestSearch(const cv::Mat& bgr, const CameraIntrinsics* camera,
                                                                std::uint64_t sequence,
                                                                std::chrono::steady_clock::time_point now) {
  const bool cut = scene_cut_.isCut(bgr);
  if (cut) {
    // Every search so far, and any running, saw another picture: none is used from here on, and the
    // search forgets the people it tracked before it searches this frame (offered below: nothing is
    // usable, so it is due). The frames until that search ends have no user, rather than wait for it
    // (a looped clip's cuts had stalled the camera's frames for the search's ~200 ms each).
    first_after_cut_ = sequence;
    forget_on_offer_ = true;
    forgetFollowing();
  }
  AsyncPersonSearch::Completed newest = search_->newest();
  const auto failed = [&](const AsyncPersonSearch::Completed& search) {
    reported_failure_ = search.id;
    return Error("person search on frame " + std::to_string(search.frame) + " failed: " + search.error);
  };
  if (newest.id != 0 && !newest.ok() && newest.id != reported_failure_) throw failed(newest);
  const auto usable = [&](const AsyncPersonSearch::Completed& search) {
    const double age_ms = std::chrono::duration<double, std::milli>(now - search.offered).count();
    return search.id != 0 && search.ok() && age_ms <= 1000.0 * schedule_.max_age_s && search.people.frame == bgr.size() &&
           search.frame >= first_after_cut_;
  };
  bool searched_now = false;
  if (!usable(newest) && search_->idle() && (!cut || newest.id == 0)) {
    // Nothing usable, and the search has nothing to do: the first frame, a camera slower than the
    // search, or a gap in the frames. This frame's own search costs only latency here, and gives it
    // a user where the rule above would give none. Not at a cut after the first frame: the camera's next
    // frames would be dropped while this one waited, and they learn the new scene's user no later
    // without the wait.
    locate_found_(bgr, camera, FoundPeople{});  // a bad frame throws here and never reaches the search
    newest = search_->searchAndWait(bgr, sequence, now, forget_on_offer_);
    forget_on_offer_ = false;
    if (!newest.ok()) throw failed(newest);
    searched_now = true;
  }
  FoundPeople people;  // nobody, unless the newest search is usable
  people.frame = bgr.size();
  if (newest.id != 0) people.frames_since_search = static_cast<int>(sequence - newest.frame);
  const bool fresh = usable(newest);
  if (fresh) {
    people = predictFound(newest.people, static_cast<int>(sequence - newest.frame), schedule_.predict_motion);
    if (schedule_.follow_pose && anchored_search_ == newest.id) followUser(follower_, people);
  }
  Recognizer::Located located = locate_found_(bgr, camera, people);  // throws on a bad frame: it is not searched
  located.result.search_stale = !fresh;
  located.result.scene_cut = cut;
  if (newest.id != 0) located.result.search_age_ms = std::chrono::duration<double, std::milli>(now - newest.offered).count();
  const bool lost = schedule_.follow_pose && !learnFollow(located.result, fresh ? &newest : nullptr, sequence);
  // detect_every N: while the newest search has the user, a frame for the search only every Nth frame,
  // so that it leaves CPU to the nets; without a user, or when the pose lost them, every frame, so that
  // the user is found again at once. And whatever N says, early enough that the next search (taking
  // about as long as the newest did, with a margin) ends before the newest is too old to use: at 30
  // frames/s, N = 10 and a search of 200 ms on a loaded machine, the user had been dropped for 3-5
  // frames of every 10.
  const bool user_tracked = fresh && newest.people.user >= 0;
  const bool ageing = user_tracked && search_->idle() &&
                      located.result.search_age_ms + 1.5 * newest.duration_ms >= 1000.0 * schedule_.max_age_s;
  const bool due = !user_tracked || lost || ageing || !last_offered_ ||
                   sequence - *last_offered_ >= static_cast<std::uint64_t>(schedule_.detect_every);
  if (!searched_now && due) {
    search_->offer(bgr, sequence, now, forget_on_offer_);
    forget_on_offer_ = false;
  }
  if (searched_now || due) {
    last_offered_ = sequence;
    // Only a frame handed to the search can be a search's frame: its pose anchors that search later.
    constexpr std::size_t kKeptPoses = 8;
    if (schedule_.follow_pose) {
      recent_poses_.emplace_back(sequence, located.result.pose);
      if (recent_poses_.size() > kKeptPoses) recent_poses_.pop_front();
    }
  }
  return located;
}

bool PipelinedRecognizer::learnFollow(const Recognition& seen, const AsyncPersonSearch::Completed* search,
                                      std::uint64_t sequence) {
  if (!seen.user_found()) return true;
  if (search != nullptr && search->id != anchored_search_) {
    // A new search: its user's box, with the pose read on the frame it searched (this one, or one of
    // the last offered to it, if still kept).
    anchored_search_ = search->id;
    follower_.reset();
    const FoundPeople& found = search->people;
    if (found.user < 0 || found.user_id != seen.user_id) return true;
    const Pose* pose = search->frame == sequence ? &seen.pose : nullptr;
    for (const auto& [frame, kept] : recent_poses_) {
      if (frame == search->frame) pose = &kept;
    }
    if (pose != nullptr) follower_.anchor(found.user_id, found.persons[static_cast<std::size_t>(found.user)].box, *pose);
  }
  return !follower_.anchored() || follower_.advance(seen.user_id, seen.pose);
}

void PipelinedRecognizer::work() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return !queue_.empty() || stopping_; });
    if (queue_.empty()) return;  // stopping, and every frame delivered
    Job job = std::move(queue_.front());
    queue_.pop_front();
    busy_ = true;
    changed_.notify_all();  // submit() may queue the next frame while this one runs
    lock.unlock();

    if (job.result.ok()) {
      try {
        job.result.recognition = nets_(std::move(job.located));
      } catch (...) {
        job.result.error = exceptionText(std::current_exception());
      }
    }
    job.result.latency_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - job.submitted).count();
    std::string failure;
    try {
      on_result_(std::move(job.result));
    } catch (...) {
      failure = exceptionText(std::current_exception());
    }

    lock.lock();
    if (!failure.empty() && callback_failure_.empty()) callback_failure_ = failure;
    busy_ = false;
    changed_.notify_all();
  }
}

}  // namespace urgr
