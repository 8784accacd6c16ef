// Which learner a process follows when announcements of several learner instances arrive on its
// domain (docs/reliability.md, the threat model): one rule for the actors (WeightsInbox) and the
// checkpoint pull, the same precedence the learners use among themselves (LearnerPresence: the
// older learner keeps the domain, a tie goes to the lower instance).
//
// - The first learner heard is followed.
// - Another instance replaces it when the followed one is gone: unheard for kSilenceS, or its
//   announcement writer no longer matched (a restart); of that one and the contenders heard
//   within kSilenceS, the one that precedes the others (followed() says which).
// - While the followed one is alive, another instance is a contender. It is followed instead only
//   if it precedes the followed one and has announced itself persistently (kPersistS, at least
//   kPersistCount announcements, the last within kSilenceS): one forged or stray announcement
//   switches nothing, a learner that started later never takes the actors from the one they
//   follow, and actors that heard an impostor first return to the learner that owns the domain.
// Contenders are kept per instance, at most kMaxContenders (the least recently heard forgotten).
// Without DDS-Security a peer that forges an older start and announces it for ever still wins:
// the threat model says so; with security on it cannot announce at all.
#pragma once

#include "foresightPubSubTypes.h"

#include <cstdint>
#include <map>

namespace foresight::fleet {

/// Whether learner `a` keeps the domain against `b`: the older start; a tie goes to the lower instance.
bool learner_precedes(const foresight::msg::LearnerAnnouncement& a, const foresight::msg::LearnerAnnouncement& b);

class LearnerChoice {
 public:
  static constexpr double kSilenceS = 3.0;   ///< announcements come at 1 Hz; the participants' lease is 3 s
  static constexpr double kPersistS = 3.0;   ///< a contender announcing this long ...
  static constexpr int kPersistCount = 3;    ///< ... at least this often may take over
  static constexpr size_t kMaxContenders = 16;

  enum class Verdict {
    kFirst,      ///< the first learner heard: now followed
    kSame,       ///< the followed learner's own announcement
    kReplaced,   ///< the followed learner was gone: followed() is followed now (this one or a live contender)
    kPrecedes,   ///< a persistent contender that precedes the followed one: followed now
    kContender,  ///< another learner while the followed one is alive: not followed (counted by the caller)
  };

  /// Takes an announcement heard at `now` [s, monotonic] while `writers` announcement writers are
  /// matched (a value <= 1 means the followed learner's writer is gone when another speaks).
  Verdict add(const foresight::msg::LearnerAnnouncement& a, double now, int writers);
  bool following() const { return following_; }
  const foresight::msg::LearnerAnnouncement& followed() const { return followed_; }
  /// Records the followed learner's newest announcement (after the caller's own checks of it).
  void refresh(const foresight::msg::LearnerAnnouncement& a, double now);
  size_t contenders() const { return contenders_.size(); }

 private:
  struct Heard {
    foresight::msg::LearnerAnnouncement announcement;
    double first = 0, last = 0;
    int count = 0;
  };
  void follow(const foresight::msg::LearnerAnnouncement& a, double now);

  bool following_ = false;
  foresight::msg::LearnerAnnouncement followed_;
  double last_heard_ = 0;
  std::map<uint64_t, Heard> contenders_;
};

}  // namespace foresight::fleet
