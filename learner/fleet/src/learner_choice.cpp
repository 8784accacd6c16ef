#include "foresight/fleet/learner_choice.hpp"

#include <algorithm>

namespace foresight::fleet {

bool learner_precedes(const msg::LearnerAnnouncement& a, const msg::LearnerAnnouncement& b) {
  if (a.started() != b.started()) return a.started() < b.started();  // (a NaN start precedes nothing)
  return a.learner_instance() < b.learner_instance();
}

void LearnerChoice::follow(const msg::LearnerAnnouncement& a, double now) {
  following_ = true;
  followed_ = a;
  last_heard_ = now;
  contenders_.erase(a.learner_instance());
}

void LearnerChoice::refresh(const msg::LearnerAnnouncement& a, double now) {
  if (!following_ || a.learner_instance() != followed_.learner_instance()) return;
  followed_ = a;
  last_heard_ = now;
}

LearnerChoice::Verdict LearnerChoice::add(const msg::LearnerAnnouncement& a, double now, int writers) {
  if (!following_) {
    follow(a, now);
    return Verdict::kFirst;
  }
  if (a.learner_instance() == followed_.learner_instance()) return Verdict::kSame;  // the caller checks, then refresh()
  if (writers <= 1 || now - last_heard_ > kSilenceS) {
    // the followed one is gone: of this one and the contenders heard within the silence, the
    // one that precedes the others (a churn of new instances does not outlast the real learner)
    msg::LearnerAnnouncement next = a;
    for (const auto& [instance, h] : contenders_)
      if (now - h.last <= kSilenceS && learner_precedes(h.announcement, next)) next = h.announcement;
    follow(next, now);
    return Verdict::kReplaced;
  }
  auto it = contenders_.find(a.learner_instance());
  if (it == contenders_.end()) {
    if (contenders_.size() >= kMaxContenders) {  // forget the one heard least recently
      contenders_.erase(std::min_element(contenders_.begin(), contenders_.end(),
                                         [](const auto& x, const auto& y) { return x.second.last < y.second.last; }));
    }
    it = contenders_.emplace(a.learner_instance(), Heard{a, now, now, 0}).first;
  }
  Heard& h = it->second;
  // persistence is unbroken announcing: a gap longer than the silence, or another start time,
  // starts it anew (three announcements long ago and one now switch nothing)
  if (h.count > 0 && (now - h.last > kSilenceS || h.announcement.started() != a.started())) {
    h.count = 0;
    h.first = now;
  }
  h.announcement = a;
  h.last = now;
  ++h.count;
  if (h.count >= kPersistCount && now - h.first >= kPersistS && learner_precedes(a, followed_)) {
    follow(a, now);
    return Verdict::kPrecedes;
  }
  return Verdict::kContender;
}

}  // namespace foresight::fleet
