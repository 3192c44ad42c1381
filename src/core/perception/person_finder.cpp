#include "urgr/perception/person_finder.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <sstream>

#include "urgr/common/error.hpp"
#include "urgr/common/stopwatch.hpp"

namespace urgr {
namespace {

template <typename T>
void requireRange(const char* name, T value, T low, T high) {
  if (!(value >= low && value <= high)) {
    std::ostringstream msg;
    msg << "person finder parameter " << name << " must be in [" << low << ", " << high << "], got " << value;
    throw Error(msg.str());
  }
}

}  // namespace

double boxIou(const cv::Rect2f& a, const cv::Rect2f& b) {
  const double inter = (a & b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

namespace {

cv::Point2f centre(const cv::Rect2f& r) { return {r.x + r.width / 2, r.y + r.height / 2}; }

/// A box that ends on a tile's inner edge is a person cut by the tile: a neighbouring tile or the
/// full-frame pass sees them whole, and the cut box would otherwise survive as a second person.
bool cutByRegion(const cv::Rect2f& box, const cv::Rect& region, cv::Size frame) {
  const float margin = 2.0f;
  return (region.x > 0 && box.x <= region.x + margin) || (region.y > 0 && box.y <= region.y + margin) ||
         (region.x + region.width < frame.width && box.x + box.width >= region.x + region.width - margin) ||
         (region.y + region.height < frame.height && box.y + box.height >= region.y + region.height - margin);
}

struct Candidate {
  PersonDetection detection;
  bool window_only;  // found only by the user's window, at its lower threshold
};

/// Greedy merge, best score first: drops a box that overlaps a kept one above `merge_iou` or lies
/// mostly inside it (a zoomed pass may find a part of someone the full pass found whole).
std::vector<Candidate> merge(std::vector<Candidate> boxes, double merge_iou) {
  std::stable_sort(boxes.begin(), boxes.end(),
                   [](const Candidate& a, const Candidate& b) { return a.detection.score > b.detection.score; });
  std::vector<Candidate> kept;
  for (const auto& candidate : boxes) {
    const cv::Rect2f& box = candidate.detection.box;
    bool duplicate = false;
    for (auto& k : kept) {
      const double inter = (box & k.detection.box).area();
      if (boxIou(box, k.detection.box) > merge_iou || inter > 0.8 * std::min(box.area(), k.detection.box.area())) {
        duplicate = true;
        k.window_only = k.window_only && candidate.window_only;
        break;
      }
    }
    if (!duplicate) kept.push_back(candidate);
  }
  return kept;
}

}  // namespace

UserPolicy userPolicyFromName(const std::string& name) {
  if (name == "highest_score") return UserPolicy::HighestScore;
  if (name == "largest_box") return UserPolicy::LargestBox;
  if (name == "gesturing") return UserPolicy::Gesturing;
  throw Error("person finder parameter user_policy must be \"highest_score\", \"largest_box\" or \"gesturing\", got \"" +
              name + "\"");
}

const char* userPolicyName(UserPolicy policy) {
  switch (policy) {
    case UserPolicy::HighestScore: return "highest_score";
    case UserPolicy::LargestBox: return "largest_box";
    case UserPolicy::Gesturing: return "gesturing";
  }
  return "?";
}

void PersonFinderOptions::validate() const {
  requireRange("full_frame_every", full_frame_every, 1, 1000);
  requireRange("gesture_candidates", gesture_candidates, 2, 16);
  requireRange("gesture_handover", gesture_handover, 0.5, 1.0);
  requireRange("user_start_score", user_start_score, 0.0f, 1.0f);
  requireRange("user_min_height_ratio", user_min_height_ratio, 0.0, 10.0);
  requireRange("tile_rows", tile_rows, 1, 8);
  requireRange("tile_cols", tile_cols, 1, 8);
  requireRange("tile_overlap", tile_overlap, 0.0, 0.75);
  requireRange("tiles_per_frame", tiles_per_frame, 0, 64);
  requireRange("tiles_per_frame_tracked", tiles_per_frame_tracked, 0, 64);
  requireRange("window_scale", window_scale, 1.2, 20.0);
  requireRange("min_window_height", min_window_height, 16, 4096);
  requireRange("window_input_size", window_input_size, 0, 4096);
  requireRange("window_score_threshold", window_score_threshold, 0.01f, 1.0f);
  requireRange("merge_iou", merge_iou, 0.05, 1.0);
  requireRange("match_iou", match_iou, 0.01, 1.0);
  requireRange("match_centre", match_centre, 0.0, 5.0);
  requireRange("max_missed", max_missed, 0, 1000);
}

PersonFinder::PersonFinder(PersonDetector& detector, const PersonFinderOptions& options)
    : PersonFinder(
          [&detector](const cv::Mat& bgr, const cv::Rect& region, float score_threshold, int input_size) {
            return detector.detectIn(bgr, region, regionScoreThreshold(score_threshold, detector.scoreThreshold()),
                                     input_size);
          },
          options) {
  if (options_.small_person_search) {
    try {
      detector.prepareInputSize(options_.window_input_size);
    } catch (const Error& e) {
      throw Error(std::string("person finder parameter window_input_size: ") + e.what());
    }
  }
}

PersonFinder::PersonFinder(DetectFn detect, const PersonFinderOptions& options)
    : PersonFinder(detect ? SizedDetectFn([detect](const cv::Mat& bgr, const cv::Rect& region, float score_threshold,
                                                   int) { return detect(bgr, region, score_threshold); })
                          : SizedDetectFn(),
                   options) {}

PersonFinder::PersonFinder(SizedDetectFn detect, const PersonFinderOptions& options)
    : detect_(std::move(detect)), options_(options) {
  options_.validate();
  if (!detect_) throw Error("person finder: no detector given");
  // The rows nearest the frame's middle first: a level camera sees the horizon across the middle of the
  // frame, and a person far enough away to need a zoomed tile stands near it (with the scan started over
  // at each scene cut, the demo clip's 20 and 24 m users were found on the cut frame, against 3-20
  // frames later in row-major order).
  std::vector<int> rows(static_cast<std::size_t>(options_.tile_rows));
  for (int r = 0; r < options_.tile_rows; ++r) rows[static_cast<std::size_t>(r)] = r;
  const double middle = (options_.tile_rows - 1) / 2.0;
  std::stable_sort(rows.begin(), rows.end(), [&](int a, int b) { return std::abs(a - middle) < std::abs(b - middle); });
  for (int r : rows) {
    for (int c = 0; c < options_.tile_cols; ++c) tile_order_.push_back(r * options_.tile_cols + c);
  }
}

void PersonFinder::reset() {
  forgetPeople();
  next_id_ = 0;
}

void PersonFinder::forgetPeople() {
  tracks_.clear();
  user_id_ = -1;
  frame_index_ = 0;  // the next search covers the whole frame
  next_tile_ = 0;    // ... and starts the tiles' scan over, at the middle row
}

cv::Rect2f PersonFinder::predicted(const Track& track) const {
  const float steps = static_cast<float>(track.unseen + 1);
  return {track.box.x + track.velocity.x * steps, track.box.y + track.velocity.y * steps, track.box.width,
          track.box.height};
}

std::vector<PersonFinder::Region> PersonFinder::planRegions(cv::Size frame) {
  const cv::Rect whole(0, 0, frame.width, frame.height);
  const auto user = std::find_if(tracks_.begin(), tracks_.end(), [&](const Track& t) { return t.id == user_id_; });
  const bool tracking = user != tracks_.end();
  bool full_frame = !options_.small_person_search || !tracking || frame_index_ % options_.full_frame_every == 0;
  std::vector<Region> regions;
  if (full_frame) regions.push_back({whole, false, false, 0});
  if (!options_.small_person_search) return regions;

  if (tracking) {
    // Same aspect as the frame, so the zoomed person is distorted as in a full-frame pass.
    const cv::Rect2f box = predicted(*user);
    const double height = std::max<double>(options_.min_window_height, options_.window_scale * box.height);
    const double width = height * frame.width / frame.height;
    if (height < frame.height && width < frame.width) {
      const cv::Point2f c = centre(box);
      const int x = static_cast<int>(std::clamp(c.x - width / 2, 0.0, frame.width - width));
      const int y = static_cast<int>(std::clamp(c.y - height / 2, 0.0, frame.height - height));
      regions.push_back({cv::Rect(x, y, static_cast<int>(width), static_cast<int>(height)), false, true,
                         options_.window_input_size});
    } else if (!full_frame) {
      // A near user: their window would be the frame itself. A plain pass at the detector's own input
      // (at the window's smaller input the 4 m users of the demo clip were found in fewer frames).
      regions.push_back({whole, false, false, 0});
    }
  }
  const int tiles = options_.tile_rows * options_.tile_cols;
  if (tiles == 1) return regions;
  const int scan = std::min(tiles, tracking ? options_.tiles_per_frame_tracked : options_.tiles_per_frame);
  const double tw = frame.width / (options_.tile_cols - (options_.tile_cols - 1) * options_.tile_overlap);
  const double th = frame.height / (options_.tile_rows - (options_.tile_rows - 1) * options_.tile_overlap);
  for (int k = 0; k < scan; ++k) {
    const int tile = tile_order_[static_cast<std::size_t>((next_tile_ + k) % tiles)];
    const int row = tile / options_.tile_cols, col = tile % options_.tile_cols;
    const int x0 = static_cast<int>(std::lround(col * tw * (1 - options_.tile_overlap)));
    const int y0 = static_cast<int>(std::lround(row * th * (1 - options_.tile_overlap)));
    const int x1 = col == options_.tile_cols - 1 ? frame.width : static_cast<int>(std::lround(x0 + tw));
    const int y1 = row == options_.tile_rows - 1 ? frame.height : static_cast<int>(std::lround(y0 + th));
    regions.push_back({cv::Rect(x0, y0, x1 - x0, y1 - y0), true, false, 0});
  }
  next_tile_ = (next_tile_ + scan) % tiles;
  return regions;
}

FoundPeople predictFound(const FoundPeople& searched, int frames_ahead, bool follow_motion) {
  if (frames_ahead < 0) throw Error("person finder: cannot predict " + std::to_string(frames_ahead) + " frames back");
  FoundPeople out;
  out.user_id = searched.user_id;
  out.people_seen = searched.people_seen;
  out.frame = searched.frame;
  out.frames_since_search = searched.frames_since_search + frames_ahead;
  if (out.frames_since_search == 0) {  // the search's own frame: its guess ran on it
    out.people_guessed = searched.people_guessed;
    out.guess_ms = searched.guess_ms;
  }
  const cv::Rect2f whole(0, 0, static_cast<float>(searched.frame.width), static_cast<float>(searched.frame.height));
  const float steps = follow_motion ? static_cast<float>(frames_ahead) : 0.0f;
  for (std::size_t p = 0; p < searched.persons.size(); ++p) {
    TrackedPerson person = searched.persons[p];
    person.box.x += person.velocity.x * steps;
    person.box.y += person.velocity.y * steps;
    if ((person.box & whole).area() <= 0) continue;  // walked out of the picture
    if (static_cast<int>(p) == searched.user) out.user = static_cast<int>(out.persons.size());
    out.persons.push_back(person);
  }
  return out;
}

void PersonFinder::chooseByGesture(const cv::Mat& bgr, const std::vector<PersonDetection>& people,
                                   const std::vector<int>& id_of, const std::vector<bool>& may_lead,
                                   bool user_alive, FoundPeople& out) {
  if (!guess_) throw Error("person finder: user_policy gesturing needs a gesture guess (setGestureGuess)");
  // Who is read: the tracked user when seen on this frame, then the others best score first; only
  // those who may become the user (user_start_score).
  std::vector<std::size_t> order;
  for (std::size_t d = 0; d < people.size(); ++d) {
    if (may_lead[d]) order.push_back(d);
  }
  if (order.size() < 2) {  // nobody to compare: the one who may lead leads (a tracked user stays)
    if (!user_alive) user_id_ = order.empty() ? -1 : id_of[order.front()];
    return;
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const bool user_a = id_of[a] == user_id_, user_b = id_of[b] == user_id_;
    if (user_a != user_b) return user_a;
    return people[a].score > people[b].score;
  });
  const bool user_seen = user_alive && id_of[order.front()] == user_id_;
  if (user_alive && !user_seen) return;  // the user is out of sight for now: nobody to compare with
  order.resize(std::min(order.size(), static_cast<std::size_t>(options_.gesture_candidates)));
  std::vector<PersonDetection> read;
  for (std::size_t d : order) read.push_back(people[d]);
  const auto guess_start = std::chrono::steady_clock::now();
  const std::vector<double> gesturing = guess_(bgr, read);
  out.guess_ms = millisecondsSince(guess_start);
  out.people_guessed = static_cast<int>(read.size());
  if (gesturing.size() != read.size()) {
    throw Error("person finder: the gesture guess gave " + std::to_string(gesturing.size()) + " values for " +
                std::to_string(read.size()) + " people");
  }
  std::size_t best = user_seen ? 1 : 0;  // the best-read other person
  for (std::size_t i = best; i < read.size(); ++i) {
    if (gesturing[i] > gesturing[best]) best = i;
  }
  if (user_seen) {
    // Only a user who is not gesturing hands over, and only to someone clearly gesturing: a bystander's
    // single misread must not take the robot from a user in mid-gesture.
    if (gesturing[0] < 0.5 && gesturing[best] >= options_.gesture_handover) user_id_ = id_of[order[best]];
    return;
  }
  if (gesturing[best] > 0.5) {
    user_id_ = id_of[order[best]];
  } else {
    user_id_ = id_of[order.front()];  // nobody reads as gesturing: the highest score
  }
}

FoundPeople PersonFinder::find(const cv::Mat& bgr, int frames_since_last_find) {
  if (bgr.empty() || bgr.type() != CV_8UC3) throw Error("person finder: expects a non-empty 8-bit 3-channel BGR frame");
  if (frames_since_last_find < 1) {
    throw Error("person finder: frames_since_last_find must be at least 1, got " + std::to_string(frames_since_last_find));
  }
  if (frame_size_ != bgr.size()) {
    reset();  // another camera or resolution: old boxes mean nothing here
    frame_size_ = bgr.size();
  }
  // Unsearched frames in between: every track went that many more frames unseen (not missed: nobody
  // looked), so its prediction and its next velocity update span the whole gap.
  for (Track& track : tracks_) track.unseen += frames_since_last_find - 1;
  FoundPeople out;
  out.frame = bgr.size();
  std::vector<Candidate> all;
  for (const Region& region : planRegions(bgr.size())) {
    out.regions.push_back(region.rect);
    ++out.passes;
    const float threshold = region.window ? options_.window_score_threshold : 0.0f;
    for (const auto& d : detect_(bgr, region.rect, threshold, region.input_size)) {
      if (region.tile && cutByRegion(d.box, region.rect, bgr.size())) continue;
      all.push_back({d, region.window});
    }
  }
  const std::vector<Candidate> candidates = merge(std::move(all), options_.merge_iou);

  // Match detections to tracks: every (track, detection) pair that qualifies, best first. IoU pairs
  // outrank centre-distance pairs, which only rescue small boxes that moved more than their width.
  struct Pair {
    double quality;
    std::size_t track, person;
  };
  std::vector<Pair> pairs;
  for (std::size_t t = 0; t < tracks_.size(); ++t) {
    const cv::Rect2f p = predicted(tracks_[t]);
    for (std::size_t d = 0; d < candidates.size(); ++d) {
      // A weak box of the user's window may only continue the user: it starts or feeds nobody else.
      if (candidates[d].window_only && tracks_[t].id != user_id_) continue;
      const cv::Rect2f& box = candidates[d].detection.box;
      const double overlap = boxIou(p, box);
      if (overlap >= options_.match_iou) {
        pairs.push_back({1.0 + overlap, t, d});
        continue;
      }
      const cv::Point2f delta = centre(p) - centre(box);
      const double distance = std::hypot(delta.x, delta.y);
      const double ratio = box.height / std::max(1.0f, p.height);
      const double limit = options_.match_centre * p.height;
      if (distance <= limit && ratio > 0.67 && ratio < 1.5) pairs.push_back({1.0 - distance / (limit + 1e-9), t, d});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.quality > b.quality; });
  std::vector<int> matched(candidates.size(), -1);
  std::vector<bool> track_used(tracks_.size(), false);
  for (const Pair& pair : pairs) {
    if (track_used[pair.track] || matched[pair.person] >= 0) continue;
    track_used[pair.track] = true;
    matched[pair.person] = static_cast<int>(pair.track);
  }
  std::vector<PersonDetection> people;
  std::vector<int> track_of;
  for (std::size_t d = 0; d < candidates.size(); ++d) {
    if (candidates[d].window_only && matched[d] < 0) continue;
    people.push_back(candidates[d].detection);
    track_of.push_back(matched[d]);
  }

  for (std::size_t t = 0; t < tracks_.size(); ++t) {
    if (track_used[t]) continue;
    Track& track = tracks_[t];
    const cv::Point2f c = centre(predicted(track));
    const bool searched = std::any_of(out.regions.begin(), out.regions.end(), [&](const cv::Rect& r) {
      return c.x >= r.x && c.x < r.x + r.width && c.y >= r.y && c.y < r.y + r.height;
    });
    // missed counts frames, so a lost user is handed over after as long whatever the search rate
    // (counted per search, a stale user track outlived a whole 24-frame scene of the demo at
    // detect_every 3: its window searched the wrong place and the new user could not take over).
    if (searched) {
      track.missed += frames_since_last_find;
      ++track.missed_searches;
    }
    ++track.unseen;
  }
  for (std::size_t d = 0; d < people.size(); ++d) {
    if (track_of[d] >= 0) {
      Track& track = tracks_[static_cast<std::size_t>(track_of[d])];
      const cv::Point2f step = (centre(people[d].box) - centre(track.box)) / static_cast<float>(track.unseen + 1);
      track.velocity = 0.5f * track.velocity + 0.5f * step;
      track.box = people[d].box;
      track.score = people[d].score;
      track.best_score = std::max(track.best_score, track.score);
      ++track.frames_seen;
      track.missed = track.unseen = track.missed_searches = 0;
    } else {
      track_of[d] = static_cast<int>(tracks_.size());
      tracks_.push_back({next_id_++, people[d].box, {0, 0}, people[d].score});
    }
  }
  std::vector<int> id_of(people.size());  // by identity: the cull below moves tracks around
  for (std::size_t d = 0; d < people.size(); ++d) id_of[d] = tracks_[static_cast<std::size_t>(track_of[d])].id;
  // A track dies when missed where we looked, or when unseen for long (outside every region). Never on
  // its first missed search: after a gap of unsearched frames the whole gap counts as missed, and with
  // a search every 10th frame (the asynchronous search) one missed window dropped a 20 m user, who was
  // then searched for again without a window, tile by tile, for ~20 frames.
  const int max_unseen = options_.max_missed * (options_.full_frame_every + 1);
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [&](const Track& t) {
                                 return (t.missed > options_.max_missed && t.missed_searches > 1) || t.unseen > max_unseen;
                               }),
                tracks_.end());

  const bool user_alive = std::any_of(tracks_.begin(), tracks_.end(), [&](const Track& t) { return t.id == user_id_; });
  // Who may become the user: those whose best box reached user_start_score and whose box on this
  // frame has a person's shape (user_min_height_ratio). The tracked user stays whatever their box.
  std::vector<bool> may_lead(people.size());
  for (std::size_t d = 0; d < people.size(); ++d) {
    const auto track = std::find_if(tracks_.begin(), tracks_.end(), [&](const Track& t) { return t.id == id_of[d]; });
    const cv::Rect2f& box = people[d].box;
    may_lead[d] = id_of[d] == user_id_ || (track->best_score >= options_.user_start_score &&
                                           box.height >= options_.user_min_height_ratio * box.width);
  }
  if (options_.policy == UserPolicy::Gesturing && people.size() > 1) {
    chooseByGesture(bgr, people, id_of, may_lead, user_alive, out);
  } else if (!user_alive) {
    user_id_ = -1;
    double best = -1;
    for (std::size_t d = 0; d < people.size(); ++d) {
      if (!may_lead[d]) continue;
      const double merit = options_.policy == UserPolicy::LargestBox ? people[d].box.area() : people[d].score;
      if (merit > best) {
        best = merit;
        user_id_ = id_of[d];
      }
    }
  }

  for (std::size_t d = 0; d < people.size(); ++d) {
    const auto track = std::find_if(tracks_.begin(), tracks_.end(), [&](const Track& t) { return t.id == id_of[d]; });
    out.persons.push_back({id_of[d], people[d].box, people[d].score, track->frames_seen, track->velocity});
    if (id_of[d] == user_id_) out.user = static_cast<int>(d);
  }
  out.user_id = user_id_;
  out.people_seen = next_id_;
  ++frame_index_;
  return out;
}

}  // namespace urgr
