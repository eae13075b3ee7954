#pragma once
/// \file nest_separate.hpp
/// The separation machinery of overlap minimisation, shared by the strip (nest_overlap.cpp) and the
/// sheets (nest_bins.cpp): parts placed with overlap in one or more containers are moved, one
/// overlapping part at a time, to the position of least weighted loss, until no two overlap
/// (guided local search, after Egeblad, Imamichi and Gardeyn & Wauters' sparrow).
///  - Containers ("bins") are usable rectangles side by side on one x axis, each at least the
///    widest part apart, so one index by x serves them all; parts in different bins never meet.
///  - Loss of an overlapping pair: (penetration depth + 1 % of the larger diameter) times the
///    geometric mean of the two parts' sizes (sqrt of area): a tiny overlap is never free, and an
///    overlap with a large part costs more than one with a small part that can move away.
///  - A move samples positions over a container (a random one, or the part's home bin) and around
///    the part, over its allowed rotations, refines the best few by coordinate descent and takes
///    the least loss; pairs that stay overlapping weigh more and more.
///  - Fixed slots (a remnant's keep-out regions) take part in the loss but never move.
///  - Each pass runs `workers` workers from the same state, on up to `threads` threads, and keeps
///    the one with the least weighted loss (ties: the first): deterministic whatever the threads.
#include <barrier>
#include <thread>

#include "nest_internal.hpp"

namespace crdbrd::layout::nest_detail {

/// A part's (or keep-out region's) place: orient, bin, reference position (grid units, on the
/// bins' common x axis).
struct Spot {
  int o = 0, b = 0;
  cInt x = 0, y = 0;
};
using State = std::vector<Spot>;

/// One slot of the state: a part (item >= 0) or a fixed keep-out region (item -1).
struct Slot {
  int item = -1;
  std::vector<int> orients;  // allowed orients (a fixed slot: its one orient)
  double area = 0;           // grid units squared
  bool fixed = false;
  int home = -1;             // >= 0: container samples only in this bin
};

/// A separation worker's copy of the state, with its pair losses (ov, n x n), the index of its
/// slots by x (xs) and its own random draws.
struct Work {
  State s;
  std::vector<double> ov;
  std::vector<std::pair<cInt, std::size_t>> xs;
  std::mt19937_64 rng;
  long moves = 0;
};

class Separator {
 public:
  Separator(Nester& nester, std::vector<Slot> slots, std::vector<Rect> bins, std::uint64_t seed,
            int workers, int threads);
  ~Separator();
  Separator(const Separator&) = delete;
  Separator& operator=(const Separator&) = delete;

  std::size_t size() const { return slots_.size(); }
  const Slot& slot(std::size_t i) const { return slots_[i]; }
  /// The usable rectangles, absolute grid units; the caller may shrink them between calls.
  std::vector<Rect>& bins() { return bins_; }
  /// Moves made so far (each counts as one evaluation).
  long used() const { return used_; }
  std::mt19937_64& rng() { return rng_; }

  /// Inner-fit ranges of orient o in bin b.
  std::pair<cInt, cInt> xr(int o, int b) const;
  std::pair<cInt, cInt> yr(int o, int b) const;
  void clamp_in(Spot& p) const;
  /// The largest right edge / top edge (true boxes) of the movable slots in bin b (-1: all).
  cInt right(const State& s, int b = -1) const;
  cInt top(const State& s, int b = -1) const;

  void recompute_all(Work& k);
  void index_all(Work& k);
  double total(const Work& k) const;
  void reset_weights();
  /// Drives the loss of m to zero; false if it could not within the limits (m is then the
  /// least-loss state found). The weights carry over between calls.
  bool separate(Work& m, int no_improve_limit, int strike_limit, long limit, Clock::time_point until);
  /// Moves slot i to its position of least weighted loss (also used to insert a part).
  void move_item(Work& k, std::size_t i);
  /// Two large parts of different shapes trade places (and bins); the parts lying on them move
  /// along.
  void disrupt(State& s);
  /// No overlap at all (exact on the NFPs) and every movable slot inside its bin.
  bool feasible(const State& s);

 private:
  double loss(std::size_t i, std::size_t j, double d) const {
    return d > 0 ? (d + eps_[i * n_ + j]) * pen_[i * n_ + j] : 0.0;
  }
  bool apart(int oi, int bi, cInt xi, cInt yi, const Spot& pj) const;
  double pair_loss(const State& s, std::size_t i, std::size_t j);
  void recompute_row(Work& k, std::size_t i);
  double weighted_total(const Work& k) const;
  void index_move(Work& k, std::size_t i, const Spot& to);
  double cost(const Work& k, std::size_t i, int o, int b, cInt x, cInt y, double cutoff);
  void pass(Work& k);
  void team_pass(Work& m);
  bool covers(const State& s, std::size_t i, cInt px, cInt py) const;
  cInt left_key(const Spot& p) const { return p.x + nester_.orients_[p.o].nbox.minx; }
  bool out_of_budget(long limit, Clock::time_point until) const {
    return used_ >= limit || Clock::now() > until;
  }

  Nester& nester_;
  std::vector<Slot> slots_;
  std::vector<Rect> bins_;
  std::size_t n_ = 0;
  std::vector<double> size_, diam_, min_dim_, eps_, pen_, w_;
  std::vector<std::size_t> large_;
  cInt widest_ = 0;
  long used_ = 0;
  std::mt19937_64 rng_;
  // The team of workers and the helper threads that run them, woken per pass.
  std::vector<Work> team_;
  int nt_ = 1;
  std::atomic<std::size_t> next_{0};
  bool stop_ = false;
  std::barrier<> gate_;
  std::vector<std::jthread> helpers_;
};

}  // namespace crdbrd::layout::nest_detail
