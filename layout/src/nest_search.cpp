/// \file nest_search.cpp
/// The search over the parts' order and rotations (late-acceptance hill climbing on batches of
/// mutated genomes), and the run that ends it with overlap minimisation on a strip.
#include <algorithm>
#include <numeric>
#include <thread>

#include "nest_internal.hpp"

namespace crdbrd::layout::nest_detail {

Genome Nester::mutate(const Genome& g, std::mt19937_64& rng, std::size_t& first,
                      const Layout* layout) const {
  Genome m = g;
  const std::size_t n = m.order.size();
  first = n;
  auto uni = [&](std::size_t k) { return std::size_t(rng() % k); };
  // Strip: the positions whose part did not fit the target length (the moves that can help most).
  std::vector<std::size_t> unfit;
  if (layout && layout->placed.size() == n)
    for (std::size_t k = 0; k < n; ++k)
      if (layout->placed[k].sheet < 0) unfit.push_back(k);
  // Two items decode alike when they have the same type and the same rotation gene.
  auto same = [&](const Genome& x, std::size_t i, const Genome& y, std::size_t j) {
    const int a = x.order[i], b = y.order[j];
    return item_type_[a] == item_type_[b] && x.rot[a] == y.rot[b];
  };
  for (int attempt = 0; attempt < 20 && first == n; ++attempt) {
  m = g;
  if (!unfit.empty() && uni(100) < kTargeted) {
    // A part that did not fit moves earlier (insert) or takes the place of a smaller placed part.
    const std::size_t i = unfit[uni(unfit.size())];
    if (i > 0) {
      std::size_t j = uni(i);
      if (uni(2) == 0) {
        const int v = m.order[i];
        m.order.erase(m.order.begin() + long(i));
        m.order.insert(m.order.begin() + long(j), v);
      } else {
        std::size_t jj = j;
        for (int t = 0; t < 8; ++t) {
          jj = uni(i);
          if (item_area_[m.order[jj]] < item_area_[m.order[i]]) break;
        }
        std::swap(m.order[i], m.order[jj]);
        j = jj;
      }
      if (uni(4) == 0) {  // and maybe a new rotation for it
        const int item = m.order[j];
        const int R = int(item_orients_[item].size());
        if (R > 1) m.rot[item] = int(uni(std::size_t(R) + 1)) - 1;
      }
      first = 0;
      while (first < n && same(g, first, m, first)) ++first;
      if (first < n) break;
      continue;
    }
  }
  const int moves = 1 + (uni(4) == 0 ? 1 : 0);
  for (int mv = 0; mv < moves; ++mv) {
    const std::size_t kind = uni(10);
    const std::size_t i = uni(n);
    if (kind < 3) {  // rotation of one part
      const int item = m.order[i];
      const int R = int(item_orients_[item].size());
      if (R > 1) {
        int r = int(uni(std::size_t(R) + 1)) - 1;  // -1 .. R-1
        if (r == m.rot[item]) r = r + 1 >= R ? -1 : r + 1;
        m.rot[item] = r;
        first = std::min(first, i);
        continue;
      }
    }
    if (n < 2) continue;
    std::size_t j;
    if (uni(2) == 0) {  // nearby
      const std::size_t d = 1 + uni(std::min<std::size_t>(4, n - 1));
      j = i + d < n ? i + d : (i >= d ? i - d : (i + 1) % n);
    } else {
      j = uni(n);
      if (j == i) j = (i + 1) % n;
    }
    if (kind < 7) std::swap(m.order[i], m.order[j]);
    else {  // move the part at i to position j
      const int v = m.order[i];
      m.order.erase(m.order.begin() + long(i));
      m.order.insert(m.order.begin() + long(j), v);
    }
  }
  // The first position that decodes differently (a swap of two identical parts changes nothing).
  first = 0;
  while (first < n && same(g, first, m, first)) ++first;
  }
  return m;
}

Layout Nester::run(long& evaluations) {
  const auto start = Clock::now();
  const Clock::time_point deadline =
      start + std::chrono::microseconds(long(std::max(0.0, options_.time_limit_s) * 1e6));
  const std::size_t n = items_.size();
  const long max_eval = std::max(1L, options_.max_evaluations);
  int threads = options_.threads > 0 ? options_.threads : int(std::thread::hardware_concurrency());
  threads = std::max(1, threads);

  auto parallel = [&](int count, auto&& f) {
    const int t = std::min(threads, count);
    std::atomic<int> next{0};
    auto work = [&] {
      for (int c = next++; c < count; c = next++) f(c);
    };
    std::vector<std::thread> pool;
    for (int k = 1; k < t; ++k) pool.emplace_back(work);
    work();
    for (auto& th : pool) th.join();
  };

  // Initial orders: decreasing area, decreasing length, decreasing height (bounding boxes).
  auto by = [&](auto key) {
    Genome g;
    g.order.resize(n);
    std::iota(g.order.begin(), g.order.end(), 0);
    g.rot.assign(n, -1);
    std::stable_sort(g.order.begin(), g.order.end(), [&](int a, int b) { return key(a) > key(b); });
    return g;
  };
  auto dims = [&](int i) {
    const Box& b = orients_[item_orients_[i][0]].box;
    return std::pair<double, double>{double(b.maxx - b.minx), double(b.maxy - b.miny)};
  };
  std::vector<Genome> starts{
      by([&](int i) { return item_area_[i]; }),
      by([&](int i) { return std::max(dims(i).first, dims(i).second); }),
      by([&](int i) { return dims(i).second; }),
      by([&](int i) { return dims(i).first; }),
  };
  const int ns = int(std::min<long>(long(starts.size()), max_eval));
  std::vector<Layout> first(ns);
  // The first start always completes (it is the fallback result); the others only in time.
  parallel(ns, [&](int c) {
    first[c].genome = starts[c];
    decode(first[c], nullptr, 0, c == 0 ? nullptr : &deadline);
  });
  evaluations = ns;
  int bi = 0;
  for (int c = 1; c < ns; ++c)
    if (first[c].valid && first[c].score < first[bi].score) bi = c;
  if (!first[bi].valid) return first[bi];  // sheets: the stock cannot hold the parts
  Layout current = first[bi];
  Layout best = current;

  // Strip: search for a layout that fits a target length a little shorter than the best so far
  // (score: area that does not fit, then length); on success the target shrinks again, after a
  // long stall it moves back halfway. Sheets: the score is (sheets, area on the last sheet, ...).
  double shrink = 0.01;
  int stall = 0;
  long since_best = 0;
  auto set_target = [&](cInt target) {
    current.target = target;
    Layout again = current;
    decode(again, nullptr, 0, nullptr);
    ++evaluations;
    current = std::move(again);
  };
  auto best_length = [&] { return cInt(best.score.b); };
  if (strip_ && evaluations < max_eval) set_target(cInt(double(best_length()) * (1 - shrink)));

  // Strip: the last share of the budget goes to overlap minimisation from the best layout.
  const bool om = strip_ && kOmShare > 0 && n > 1;
  const Clock::time_point blf_deadline =
      om ? start + std::chrono::duration_cast<Clock::duration>((deadline - start) * (1 - kOmShare)) : deadline;
  const long blf_max = om ? std::max(1L, long(double(max_eval) * (1 - kOmShare))) : max_eval;
  std::vector<Score> history(kHistory, current.score);
  std::vector<Layout> cand(kBatch);
  std::vector<std::size_t> from(kBatch);
  for (long step = 0; evaluations < blf_max && n > 1; ++step) {
    if (Clock::now() > blf_deadline) break;
    const int K = int(std::min<long>(kBatch, blf_max - evaluations));
    for (int c = 0; c < K; ++c) {
      std::mt19937_64 rng(mix(mix(options_.seed) ^ mix(std::uint64_t(step) * kBatch + std::uint64_t(c))));
      cand[c].genome = mutate(current.genome, rng, from[c], strip_ ? &current : nullptr);
      cand[c].target = current.target;
    }
    Score& h = history[std::size_t(step) % kHistory];
    // Only a candidate <= current or < h can be accepted: the others may stop early.
    const Score bound = current.score < h ? h : current.score;
    parallel(K, [&](int c) {
      if (!decode(cand[c], &current, from[c], &blf_deadline, &bound)) cand[c].valid = false, cand[c].rejected = false;
    });
    int pick = -1;
    for (int c = 0; c < K; ++c) {
      if (!cand[c].valid) continue;
      if (pick < 0 || cand[c].score < cand[pick].score) pick = c;
    }
    bool complete = true;
    for (int c = 0; c < K; ++c) complete = complete && (cand[c].valid || cand[c].rejected);
    if (!complete) break;  // the time limit stopped this step
    evaluations += K;
    if (pick >= 0 && (cand[pick].score <= current.score || cand[pick].score < h)) std::swap(current, cand[pick]);
    if (current.score < h) h = current.score;
    if (++since_best > kKick && evaluations < blf_max) {
      // Stuck: restart from the best layout shaken by a few random moves.
      std::mt19937_64 rng(mix(mix(options_.seed + 1) ^ mix(std::uint64_t(step))));
      const cInt target = strip_ ? cInt(double(best_length()) * (1 - shrink)) : 0;
      Genome g = best.genome;
      std::size_t unused = 0;
      for (std::size_t k = 0; k < 2 + n / 8; ++k) g = mutate(g, rng, unused);
      current.genome = g;
      current.target = target;
      decode(current, nullptr, 0, nullptr);
      ++evaluations;
      std::fill(history.begin(), history.end(), current.score);
      since_best = 0;
      continue;
    }
    if (!strip_) {
      if (current.score < best.score) best = current, since_best = 0;
      continue;
    }
    const bool fits = current.score.a == 0;
    if (fits && current.score.b < best.score.b) {
      best = current;
      best.score.a = 0;
      stall = 0;
      since_best = 0;
    } else if (++stall > kStall) {
      shrink = std::max(shrink / 2, 0.001);
      stall = 0;
    } else {
      continue;
    }
    if (evaluations >= max_eval) break;
    set_target(cInt(double(best_length()) * (1 - shrink)));
    std::fill(history.begin(), history.end(), current.score);
  }
  if (om && evaluations < max_eval && Clock::now() < deadline) {
    long used = 0;
    const Layout res = compress(best, max_eval - evaluations, deadline, mix(mix(options_.seed + 7)),
                                kWorkers, threads, used);
    evaluations += used;
    if (res.valid && res.score.b < best.score.b) best = res;
  }
  return best;
}

}  // namespace crdbrd::layout::nest_detail
