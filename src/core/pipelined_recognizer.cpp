#include "urgr/pipelined_recognizer.hpp"

#include <utility>

#include <opencv2/core.hpp>

#include "urgr/error.hpp"

namespace urgr {
namespace {

/// The message of whatever a stage threw: urgr::Error, cv::Exception, any std::exception.
std::string describe(std::exception_ptr failure) {
  try {
    std::rethrow_exception(std::move(failure));
  } catch (const cv::Exception& e) {
    return "OpenCV: " + e.msg;
  } catch (const std::exception& e) {
    return e.what();
  } catch (...) {
    return "unknown exception";
  }
}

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
      locate_([this](const cv::Mat& bgr, const CameraIntrinsics* camera) { return recognizer_->locate(bgr, camera); }),
      nets_([this](Recognizer::Located located) { return recognizer_->enhanceAndClassify(std::move(located)); }),
      on_result_(std::move(on_result)) {
  if (!on_result_) throw Error("pipelined recognizer: no result callback given");
  worker_ = std::thread(&PipelinedRecognizer::work, this);
}

PipelinedRecognizer::PipelinedRecognizer(LocateStage locate, NetStage nets, ResultCallback on_result)
    : locate_(std::move(locate)), nets_(std::move(nets)), on_result_(std::move(on_result)) {
  if (!locate_ || !nets_ || !on_result_) throw Error("pipelined recognizer: a stage or the result callback is missing");
  worker_ = std::thread(&PipelinedRecognizer::work, this);
}

PipelinedRecognizer::~PipelinedRecognizer() {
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
    job.located = locate_(bgr, camera);
  } catch (...) {
    job.result.error = describe(std::current_exception());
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
        job.result.error = describe(std::current_exception());
      }
    }
    job.result.latency_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - job.submitted).count();
    std::string failure;
    try {
      on_result_(std::move(job.result));
    } catch (...) {
      failure = describe(std::current_exception());
    }

    lock.lock();
    if (!failure.empty() && callback_failure_.empty()) callback_failure_ = failure;
    busy_ = false;
    changed_.notify_all();
  }
}

}  // namespace urgr
