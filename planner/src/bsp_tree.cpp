#include "crdbrd/planner/bsp_tree.hpp"

#include <cmath>

#include "crdbrd/planner/planner.hpp"

namespace crdbrd {
namespace {

constexpr double kParallelDir = 1e-6;  // |sin| between a crossing line and d below which they are parallel

Board fragment_board(const BspNode& n) {
  Board b;
  b.id = n.board;
  b.frame = n.frame;
  b.material = n.fragment;
  return b;
}

// Side of the node's plane a parallel polygon's plane lies on: +1 front (or on it), -1 back.
int parallel_side(const BspNode& node, const PlaneFrame& polygon) {
  return node.frame.plane().signed_distance(polygon.origin) >= 0 ? 1 : -1;
}

}  // namespace

BspFilterResult BspTree::filter(const BspQuery& q) const {
  BspFilterResult out;
  filter_node(root_, q.part, q, out);
  return out;
}

void BspTree::filter_node(int index, Region part, const BspQuery& q, BspFilterResult& out) const {
  if (part.empty()) return;
  if (index < 0) {
    out.kept = out.kept.empty() ? part : unite(out.kept, part);
    return;
  }
  const BspNode& n = nodes_[index];
  const CrossingLine L = crossing_line(q.frame, n.frame.plane());
  const Vec2 d2 = q.frame.direction_to_2d(q.d);
  if (L.parallel) {
    // A parallel plane cannot clip across the polygon; a near one is a blocker the sweep test
    // handles. The polygon lies on one side.
    const int side = parallel_side(n, q.frame);
    Region fp = footprint(fragment_board(n), q.frame, q.thickness_mm, q.gap_mm);
    out.decisions.push_back({index, intersection(fp, part).empty() ? InsertionRule::pass : InsertionRule::clip});
    filter_node(side > 0 ? n.front : n.back, std::move(part), q, out);
    return;
  }
  InsertionRule rule;
  if (n.board == q.pivot || std::fabs(cross(L.dir, d2)) < kParallelDir) {
    rule = InsertionRule::attach;
  } else {
    Region fp = footprint(fragment_board(n), q.frame, q.thickness_mm, q.gap_mm);
    rule = intersection(fp, part).empty() ? InsertionRule::pass : InsertionRule::clip;
    if (rule == InsertionRule::clip && q.mode == ClipMode::exact) {
      part = difference(part, sweep_shadow(fp, d2, 2 * region_radius(part, L.origin) + 2 * region_radius(fp, L.origin) + 1));
    }
  }
  out.decisions.push_back({index, rule});
  if (rule == InsertionRule::clip && q.mode == ClipMode::half_space) {
    // Keep the half-space containing c, moved off the plane by the board's crossing half-width.
    const Vec2 c2 = q.frame.to_2d(q.c);
    const double side = dot(c2 - L.origin, L.toward_front) >= 0 ? 1.0 : -1.0;
    const double hw = crossing_half_width(q.thickness_mm, L.sin_angle) + q.gap_mm;
    const ClipLine cl{L.origin + (side * hw) * L.toward_front, side * L.toward_front, n.board};
    out.clip_lines.push_back(cl);
    part = clip_half_plane(part, cl.point, cl.normal);
    filter_node(side > 0 ? n.front : n.back, std::move(part), q, out);
    return;
  }
  filter_node(n.front, clip_half_plane(part, L.origin, L.toward_front), q, out);
  filter_node(n.back, clip_half_plane(part, L.origin, -L.toward_front), q, out);
}

void BspTree::insert(const Board& board) { root_ = insert_node(root_, board.material, board); }

int BspTree::insert_node(int index, const Region& part, const Board& board) {
  if (part.empty()) return index;
  if (index < 0) {
    BspNode n;
    n.board = board.id;
    n.frame = board.frame;
    n.fragment = part;
    n.c = board.pivot_point;
    n.d = board.direction ? board.frame.u * board.direction->x + board.frame.v * board.direction->y : Vec3{};
    nodes_.push_back(std::move(n));
    return static_cast<int>(nodes_.size()) - 1;
  }
  const CrossingLine L = crossing_line(board.frame, nodes_[index].frame.plane());
  if (L.parallel) {
    const bool front = parallel_side(nodes_[index], board.frame) > 0;
    const int child = insert_node(front ? nodes_[index].front : nodes_[index].back, part, board);
    (front ? nodes_[index].front : nodes_[index].back) = child;
    return index;
  }
  const int f = insert_node(nodes_[index].front, clip_half_plane(part, L.origin, L.toward_front), board);
  nodes_[index].front = f;
  const int b = insert_node(nodes_[index].back, clip_half_plane(part, L.origin, -L.toward_front), board);
  nodes_[index].back = b;
  return index;
}

void BspTree::cut(int board, const Region& cut) {
  for (BspNode& n : nodes_)
    if (n.board == board) n.fragment = difference(n.fragment, cut);
}

}  // namespace crdbrd
