#include "urgr/perception/async_person_search.hpp"

#include <algorithm>
#include <cerrno>
#include <limits>
#include <string>
#include <utility>

#ifdef __linux__
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

#include "urgr/common/error.hpp"
#include "urgr/common/exception_text.hpp"

namespace urgr {

AsyncPersonSearch::AsyncPersonSearch(SearchFn search, int nice, ForgetFn forget)
    : search_(std::move(search)), nice_(nice), forget_(std::move(forget)) {
  if (!search_) throw Error("asynchronous person search: no search function given");
  if (nice < 0 || nice > 19) throw Error("asynchronous person search: nice must be in [0, 19], got " + std::to_string(nice));
  thread_ = std::thread(&AsyncPersonSearch::work, this);
}

AsyncPersonSearch::~AsyncPersonSearch() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    waiting_.reset();
  }
  changed_.notify_all();
  thread_.join();
}

void AsyncPersonSearch::offer(const cv::Mat& bgr, std::uint64_t frame, Clock::time_point offered, bool forget_first) {
  Waiting next{bgr.clone(), frame, offered, forget_first};  // outside the lock: ~0.3 ms for 640x480
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (waiting_ && waiting_->forget_first) next.forget_first = true;  // a dropped frame's request stands
    waiting_ = std::move(next);
    ++stats_.offered;
  }
  changed_.notify_all();
}

AsyncPersonSearch::Completed AsyncPersonSearch::newest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return newest_;
}

bool AsyncPersonSearch::idle() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !waiting_ && !searching_;
}

AsyncPersonSearch::Completed AsyncPersonSearch::searchAndWait(const cv::Mat& bgr, std::uint64_t frame,
                                                              Clock::time_point offered, bool forget_first) {
  offer(bgr, frame, offered, forget_first);
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return newest_.id != 0 && newest_.frame == frame; });
  return newest_;
}

void AsyncPersonSearch::waitIdle() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return !waiting_ && !searching_; });
}

void AsyncPersonSearch::clear() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return !waiting_ && !searching_; });
  newest_ = Completed{};
  last_searched_.reset();
}

AsyncPersonSearch::Stats AsyncPersonSearch::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void AsyncPersonSearch::work() {
#ifdef __linux__
  if (nice_ > 0) {
    // Linux gives each thread its own nice value (setpriority on the thread id); the change only ever
    // lowers the priority, which needs no privilege.
    const auto thread_id = static_cast<id_t>(syscall(SYS_gettid));
    errno = 0;
    const int current = getpriority(PRIO_PROCESS, thread_id);
    if (errno == 0) setpriority(PRIO_PROCESS, thread_id, std::min(19, current + nice_));
  }
#endif
  std::unique_lock<std::mutex> lock(mutex_);
  std::uint64_t completed = 0;
  for (;;) {
    changed_.wait(lock, [&] { return waiting_ || stopping_; });
    if (stopping_) return;
    Waiting frame = std::move(*waiting_);
    waiting_.reset();
    if (frame.forget_first) last_searched_.reset();
    const std::uint64_t gap = last_searched_ ? frame.frame - *last_searched_ : 1;
    last_searched_ = frame.frame;
    searching_ = true;
    lock.unlock();

    Completed result;
    result.frame = frame.frame;
    result.offered = frame.offered;
    const auto start = Clock::now();
    try {
      if (frame.forget_first && forget_) forget_();
      result.people = search_(frame.bgr, static_cast<int>(std::min<std::uint64_t>(gap, std::numeric_limits<int>::max())));
    } catch (...) {
      result.error = exceptionText(std::current_exception());
    }
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    result.duration_ms = ms;

    lock.lock();
    result.id = ++completed;
    newest_ = std::move(result);
    ++stats_.searched;
    if (!newest_.ok()) ++stats_.failed;
    if (stats_.search_ms.size() >= kKeptDurations) {
      stats_.search_ms.erase(stats_.search_ms.begin());
      stats_.guess_ms.erase(stats_.guess_ms.begin());
    }
    stats_.search_ms.push_back(ms);
    stats_.guess_ms.push_back(newest_.people.guess_ms);  // 0 without a guess; a failed search has no people
    searching_ = false;
    changed_.notify_all();
  }
}

}  // namespace urgr
