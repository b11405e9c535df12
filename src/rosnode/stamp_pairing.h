// Approximate-time pairing of two message streams (colour, depth) by their header stamps: each arrival
// pairs with the buffered message of the other stream nearest in time, if within the slop.
#pragma once
#include <cmath>
#include <cstddef>
#include <deque>
#include <optional>
#include <utility>

namespace grasp::rosnode {

// A: first stream's payload, B: second's (e.g. a message pointer plus its arrival time). Not
// thread-safe (the node calls it under its lock). Pairs come out in increasing stamp order: a message
// older than the last pair's is dropped, so no message is used twice and time never runs backwards;
// a stamp more than `reset_after_s` older than the last pair (a restarted bag, a simulated clock)
// starts pairing afresh.
template <class A, class B>
class StampPairer {
 public:
  struct Pair {
    double stamp_a = 0, stamp_b = 0;
    A a;
    B b;
  };

  explicit StampPairer(double slop_s, size_t keep = 8, double reset_after_s = 1.0)
      : slop_(slop_s), keep_(keep < 1 ? 1 : keep), reset_after_(reset_after_s) {}

  std::optional<Pair> add_a(double stamp, A a) {
    if (!accept(stamp)) return std::nullopt;
    const auto hit = nearest(b_, stamp);
    if (!hit) return push(a_, stamp, std::move(a)), std::nullopt;
    Pair p{stamp, b_[*hit].first, std::move(a), std::move(b_[*hit].second)};
    emit(p.stamp_a, p.stamp_b);
    return p;
  }

  std::optional<Pair> add_b(double stamp, B b) {
    if (!accept(stamp)) return std::nullopt;
    const auto hit = nearest(a_, stamp);
    if (!hit) return push(b_, stamp, std::move(b)), std::nullopt;
    Pair p{a_[*hit].first, stamp, std::move(a_[*hit].second), std::move(b)};
    emit(p.stamp_a, p.stamp_b);
    return p;
  }

  size_t buffered_a() const { return a_.size(); }
  size_t buffered_b() const { return b_.size(); }
  double slop() const { return slop_; }

 private:
  template <class T>
  using Buffer = std::deque<std::pair<double, T>>;

  // False for a message at or before the last pair (it could only pair backwards in time).
  bool accept(double stamp) {
    if (!std::isfinite(stamp)) return false;
    if (last_ && stamp < *last_ - reset_after_) {
      a_.clear(), b_.clear(), last_.reset();
    }
    return !last_ || stamp > *last_;
  }

  template <class T>
  std::optional<size_t> nearest(const Buffer<T>& buf, double stamp) const {
    std::optional<size_t> best;
    for (size_t i = 0; i < buf.size(); ++i) {
      const double d = std::fabs(buf[i].first - stamp);
      if (d <= slop_ && (!best || d < std::fabs(buf[*best].first - stamp))) best = i;
    }
    return best;
  }

  template <class T>
  void push(Buffer<T>& buf, double stamp, T v) {
    buf.emplace_back(stamp, std::move(v));
    while (buf.size() > keep_) buf.pop_front();
  }

  // Forgets every buffered message at or before the pair's newer stamp.
  void emit(double stamp_a, double stamp_b) {
    const double newest = stamp_a > stamp_b ? stamp_a : stamp_b;
    last_ = newest;
    const auto drop = [newest](auto& buf) {
      for (auto it = buf.begin(); it != buf.end();) {
        if (it->first <= newest)
          it = buf.erase(it);
        else
          ++it;
      }
    };
    drop(a_);
    drop(b_);
  }

  double slop_;
  size_t keep_;
  double reset_after_;
  Buffer<A> a_;
  Buffer<B> b_;
  std::optional<double> last_;
};

}  // namespace grasp::rosnode
