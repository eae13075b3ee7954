/// \file nest_decode.cpp
/// Bottom-left fill: a genome (order and rotations) decoded into a layout, each part at the
/// bottom-left-most feasible position on the first sheet where it fits.
#include <algorithm>

#include "nest_internal.hpp"

namespace crdbrd::layout::nest_detail {

// The bottom-left-most feasible reference position of orient o among the parts on a sheet.
// `lower`: no feasible position lies left of it (the feasible set only shrinks as parts are
// added, so a decode passes back what it learnt); updated on return.
bool Nester::best_position(int o, const std::vector<const Placed*>& on_sheet, const Rect& usable,
                           IntPoint& pos, cInt& lower) {
  const Orient& ori = orients_[o];
  if (!fits(ori, usable)) return false;
  // True inner-fit rectangle [x0, x1] x [y0, y1] (may be empty by rounding: x1 = x0 - 1).
  const cInt x0 = usable.x0 - ori.box.minx, x1 = std::max(x0, usable.x1 - ori.box.maxx);
  const cInt y0 = usable.y0 - ori.box.miny, y1 = std::max(y0, usable.y1 - ori.box.maxy);
  if (on_sheet.empty()) {
    pos = {x0, y0};
    return true;
  }
  struct Near {
    const Nfp* nfp;
    cInt dx, dy;
  };
  std::vector<Near> near;
  near.reserve(on_sheet.size());
  for (const Placed* p : on_sheet) {
    const Nfp& n = nfp(p->orient, o);
    if (n.box.maxx + p->x <= x0 - kEps || n.box.minx + p->x >= x1 + kEps ||
        n.box.maxy + p->y <= y0 - kEps || n.box.miny + p->y >= y1 + kEps)
      continue;
    near.push_back({&n, p->x, p->y});
  }
  // Scan windows of x from the left: the first window with a feasible point holds the answer.
  // Each difference only takes the NFPs that reach into its window (far cheaper on long strips).
  const cInt step = std::max<cInt>(2 * (ori.box.maxx - ori.box.minx), 64 * kEps);
  cInt a = std::clamp(lower, x0, x1);
  bool found = false;
  Paths clip, feasible;
  for (;;) {
    const cInt b = std::min(x1, a + step);
    const Box win{a - kEps, y0 - kEps, b + kEps, y1 + kEps};
    clip.clear();
    for (const Near& q : near) {
      const Nfp& n = *q.nfp;
      if (n.box.maxx + q.dx <= win.minx || n.box.minx + q.dx >= win.maxx ||
          n.box.maxy + q.dy <= win.miny || n.box.miny + q.dy >= win.maxy)
        continue;
      for (const Path& path : n.paths) append_cropped(clip, path, q.dx, q.dy, win);
    }
    if (clip.empty()) {
      pos = {win.minx, win.miny};
      found = true;
    } else {
      CL::Clipper c;
      c.AddPath(Path{{win.minx, win.miny}, {win.maxx, win.miny}, {win.maxx, win.maxy}, {win.minx, win.maxy}},
                CL::ptSubject, true);
      c.AddPaths(clip, CL::ptClip, true);
      feasible.clear();
      c.Execute(CL::ctDifference, feasible, CL::pftNonZero, CL::pftNonZero);
      for (const Path& path : feasible)
        for (const IntPoint& v : path)
          if (!found || v.X < pos.X || (v.X == pos.X && v.Y < pos.Y)) pos = v, found = true;
    }
    if (found || b >= x1) break;
    a = b;
  }
  lower = found ? pos.X - kEps : x1;
  if (!found) return false;
  pos.X = std::clamp(pos.X, x0, x1);
  pos.Y = std::clamp(pos.Y, y0, y1);
  return true;
}

// reject_above (strip only): once the area that does not fit the target exceeds its, the score
// can only be worse; the decode stops there (true, with rejected set and valid not).
bool Nester::decode(Layout& out, const Layout* base, std::size_t from,
                    const Clock::time_point* deadline, const Score* reject_above) {
  const std::size_t n = items_.size();
  out.placed.clear();
  out.deferred.clear();
  out.valid = false;
  out.rejected = false;
  if (base) {
    out.placed.assign(base->placed.begin(), base->placed.begin() + long(from));
    // The prefix decodes alike, but identical parts may have swapped: take the genome's ids.
    for (std::size_t k = 0; k < from; ++k) out.placed[k].item = out.genome.order[k];
  } else {
    from = 0;
  }
  const cInt xmax = strip_ && out.target > 0 ? out.target : W_;
  std::vector<std::vector<const Placed*>> sheets;
  std::vector<double> used;
  out.placed.reserve(n);
  out.deferred.reserve(n);
  // Sheets: a sheet opens with its kind's keep-out regions on it.
  auto keep_out = [&](std::size_t s) {
    std::vector<const Placed*> on;
    if (strip_ || s >= seq_.size()) return on;
    for (const Placed& k : kinds_[std::size_t(seq_[s])].keep_out) on.push_back(&k);
    return on;
  };
  auto open_sheet = [&] {
    sheets.push_back(keep_out(sheets.size()));
    used.push_back(0);
  };
  auto usable = [&](std::size_t s, cInt bound) {
    return strip_ ? strip_rect(bound) : kinds_[std::size_t(seq_[s])].usable;
  };
  for (const Placed& p : out.placed) {
    if (p.sheet < 0) continue;
    while (p.sheet >= int(sheets.size())) open_sheet();
    sheets[p.sheet].push_back(&p);
    used[p.sheet] += item_area_[p.item];
  }
  if (sheets.empty() && (strip_ || !seq_.empty())) open_sheet();
  // Per sheet and orient: no feasible position left of this x (see best_position).
  std::vector<std::vector<cInt>> lower;
  const std::size_t O = orients_.size();
  if (strip_) {
    // The prefix is the base's: so are its lower bounds (the feasible sets only shrink).
    out.lower.resize(n * O);
    if (base && base->lower.size() == n * O && from < n) {
      std::copy(base->lower.begin(), base->lower.begin() + long(from * O), out.lower.begin());
      lower.emplace_back(base->lower.begin() + long(from * O), base->lower.begin() + long((from + 1) * O));
    }
  }
  // Places `item` on the first sheet where it fits; false if none (strip: within xmax).
  auto place = [&](int item, cInt bound, Placed& best) {
    std::vector<int> choices;
    if (out.genome.rot[item] < 0) choices = item_orients_[item];
    else choices = {item_orients_[item][out.genome.rot[item]]};
    bool found = false;
    std::pair<cInt, cInt> best_key;
    for (int pass = 0; pass < 2 && !found; ++pass) {
      if (pass == 1) {  // the chosen rotation cannot fit at all (another one can): try all
        bool any = false;
        for (int o : choices)
          for (std::size_t s = 0; s < (strip_ ? 1 : kinds_.size()) && !any; ++s)
            any = fits(orients_[o], strip_ ? strip_rect(bound) : kinds_[s].usable);
        if (any || choices.size() == item_orients_[item].size()) break;
        choices = item_orients_[item];
      }
      for (std::size_t s = 0; s <= sheets.size() && !found; ++s) {
        if (strip_ && s > 0) break;
        if (!strip_ && s >= seq_.size()) break;  // no more stock
        const double on_area = s < used.size() ? used[s] : 0;
        if (!strip_ && on_area + item_area_[item] > kinds_[std::size_t(seq_[s])].usable_area * 1.0001) continue;
        const std::vector<const Placed*> fresh = s < sheets.size() ? std::vector<const Placed*>{} : keep_out(s);
        const auto& on = s < sheets.size() ? sheets[s] : fresh;
        const Rect rect = usable(s, bound);
        if (lower.size() <= s) lower.resize(s + 1, std::vector<cInt>(orients_.size(), -(cInt(1) << 60)));
        for (int o : choices) {
          IntPoint pos;
          if (!best_position(o, on, rect, pos, lower[s][std::size_t(o)])) continue;
          const std::pair<cInt, cInt> key{pos.X + orients_[o].box.minx, pos.Y + orients_[o].box.miny};
          if (!found || key < best_key) {
            best_key = key;
            best = {item, o, int(s), pos.X, pos.Y};
            found = true;
          }
        }
      }
    }
    return found;
  };
  auto commit = [&](const Placed& p) {
    while (p.sheet >= int(sheets.size())) open_sheet();
    sheets[p.sheet].push_back(&p);
    used[p.sheet] += item_area_[p.item];
  };
  // The area that did not fit so far, summed in the order the score sums it (same rounding).
  double unfit = 0;
  for (const Placed& p : out.placed)
    if (p.sheet < 0) unfit += item_area_[p.item];
  const bool may_reject = strip_ && reject_above;
  for (std::size_t k = from; k < n; ++k) {
    if (deadline && Clock::now() > *deadline) return false;
    const int item = out.genome.order[k];
    if (strip_) {
      if (lower.empty()) lower.emplace_back(O, -(cInt(1) << 60));
      std::copy(lower[0].begin(), lower[0].end(), out.lower.begin() + long(k * O));
    }
    Placed best;
    if (place(item, xmax, best)) {
      out.placed.push_back(best);
      commit(out.placed.back());
    } else {
      if (!strip_ && !allow_unplaced_) return false;  // the stock cannot hold the parts
      Placed d;
      d.item = item;
      d.sheet = -1;
      out.placed.push_back(d);
      unfit += item_area_[item];
      if (may_reject && unfit > reject_above->a) {
        out.rejected = true;
        return true;
      }
    }
  }
  // Strip: what did not fit the target length goes into the unbounded strip, in order.
  for (const Placed& p : out.placed) {
    if (p.sheet >= 0 || !strip_) continue;
    if (deadline && Clock::now() > *deadline) return false;
    Placed best;
    if (!place(p.item, W_, best)) return false;
    out.deferred.push_back(best);
    commit(out.deferred.back());
  }
  // Score.
  Score sc;
  if (strip_) {
    sc.sheets = 1;
    for (const auto* list : {&out.placed, &out.deferred})
      for (const Placed& p : *list) {
        if (p.sheet < 0) {
          sc.a += item_area_[p.item];
          continue;
        }
        sc.b = std::max(sc.b, double(p.x + orients_[p.orient].box.maxx));
      }
  } else {
    sc.sheets = int(sheets.size());
    for (std::size_t s = 0; s < sheets.size(); ++s) {
      const Kind& k = kinds_[std::size_t(seq_[s])];
      sc.stock += k.board_area;
    }
    for (const Placed& p : out.placed) {
      if (p.sheet < 0) {  // unplaced (allow_unplaced_): counts as a sheet's worth of stock each
        sc.stock += double(W_) * double(H_);
        continue;
      }
      const double right = double(p.x + orients_[p.orient].box.maxx);
      if (p.sheet == sc.sheets - 1) sc.a += item_area_[p.item];
      sc.b += double(p.sheet) * double(W_) + right;
    }
  }
  out.score = sc;
  out.valid = true;
  return true;
}

}  // namespace crdbrd::layout::nest_detail
