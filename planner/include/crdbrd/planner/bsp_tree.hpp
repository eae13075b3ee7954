#pragma once
/// \file bsp_tree.hpp
/// §4.2 the extended BSP tree of a cardboard model. Every node holds one board's plane, the part
/// of that board inside the node's cell, and the board's pivot point c and insertion direction d.
/// A new polygon is pushed down the tree; at each node one of the paper's three rules applies:
///  1. attach — the node is the pivot polygon, or the new polygon meets it along a segment
///     parallel to d: the polygon goes on into both half-spaces unclipped (the two get slits);
///  2. pass   — the polygon does not meet the node's part: both half-spaces, unclipped;
///  3. clip   — otherwise only the half-space containing c survives (ClipMode::half_space), or
///     only the sweep shadow of the node's part is removed (ClipMode::exact).
#include <functional>
#include <vector>

#include "crdbrd/planner/board.hpp"
#include "crdbrd/planner/geometry.hpp"
#include "crdbrd/planner/polygon.hpp"

namespace crdbrd {

enum class ClipMode;  // planner.hpp

enum class InsertionRule { attach, pass, clip };

struct BspNode {
  int board = -1;        ///< id of the board this node belongs to
  PlaneFrame frame;      ///< the board's frame (its plane)
  Region fragment;       ///< the board's material inside this node's cell, board's (s,t)
  Vec3 c, d;             ///< the board's pivot point and insertion direction (3D; d = 0 for the first)
  int front = -1, back = -1;  ///< child node indices; -1 = empty cell
};

/// A line along which the half-space rule clipped, in the new polygon's (s,t): kept side is
/// dot(x - point, normal) >= 0.
struct ClipLine {
  Vec2 point, normal;
  int board = -1;
};

struct BspQuery {
  PlaneFrame frame;      ///< the new polygon's frame
  Region part;           ///< the new polygon, frame's (s,t)
  int pivot = -1;        ///< pivot board id
  Vec3 c, d;             ///< pivot point and unit insertion direction (3D)
  double thickness_mm = 3, gap_mm = 0;
  ClipMode mode;
};

struct BspFilterResult {
  Region kept;                        ///< union of the parts that reached a leaf
  std::vector<ClipLine> clip_lines;   ///< half-space clips applied (§4.3 clip path)
  std::vector<std::pair<int, InsertionRule>> decisions;  ///< (node index, rule) in visit order
};

class BspTree {
 public:
  bool empty() const { return nodes_.empty(); }
  const std::vector<BspNode>& nodes() const { return nodes_; }

  /// Pushes a new polygon down the tree and applies the three rules (does not modify the tree).
  BspFilterResult filter(const BspQuery& query) const;

  /// Adds a board: its material is split by the planes on its way and stored in new leaves.
  void insert(const Board& board);

  /// A board lost material (a slit `cut` in its (s,t)): its fragments lose it too.
  void cut(int board, const Region& cut);

 private:
  void filter_node(int node, Region part, const BspQuery& q, BspFilterResult& out) const;
  int insert_node(int node, const Region& part, const Board& board);
  std::vector<BspNode> nodes_;
  int root_ = -1;
};

}  // namespace crdbrd
