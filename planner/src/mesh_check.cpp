// What load_mesh does after a reader: welds coincident vertices, drops repeated and duplicate
// triangles, checks it is a closed orientable 2-manifold, keeps the largest component, orients it
// outward and scales it.
#include <algorithm>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numeric>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "mesh_io_common.hpp"
#include "mesh_repair.hpp"

namespace crdbrd::mesh_io {

namespace {


/// Counting sort: start[k]..start[k+1] in `items` are the i < n with key(i) == k, in order.
template <class Key>
void group_by(std::size_t nkeys, std::size_t n, Key key, std::vector<std::uint32_t>& start,
              std::vector<std::uint32_t>& items) {
  start.assign(nkeys + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++start[key(i) + 1];
  for (std::size_t k = 0; k < nkeys; ++k) start[k + 1] += start[k];
  items.resize(n);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < n; ++i) items[fill[key(i)]++] = static_cast<std::uint32_t>(i);
}

/// Sorts a range that is usually tiny (the triangles or edges around one vertex).
template <class Less>
void sort_small(std::uint32_t* b, std::uint32_t* e, Less less) {
  if (e - b > 32) {
    std::sort(b, e, less);
    return;
  }
  for (std::uint32_t* i = b + 1; i < e; ++i)
    for (std::uint32_t* j = i; j > b && less(*j, *(j - 1)); --j) std::swap(*j, *(j - 1));
}

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  bool unite(std::uint32_t a, std::uint32_t b) {
    a = find(a), b = find(b);
    if (a == b) return false;
    parent[std::max(a, b)] = std::min(a, b);
    return true;
  }
};

/// A hole is repaired only if it is tiny: at most this many boundary edges, and its patch covers at
/// most this share of the surface (docs/architecture.md, "Input meshes").
constexpr std::size_t kMaxHoleEdges = 2000;
constexpr double kMaxHoleShare = 0.01;
/// A surface with crossing triangle pairs on at least this share of its triangles is crumpled, not a
/// solid with local overlaps from modelling (CGAL's man.off, the worst of those, has 2.4 %): it is
/// refused unless --allow-self-intersections. Below it, the mesh is planned with a warning.
constexpr double kCrumpledShare = 0.05;
/// Bound of the self-intersection search: candidate pairs (bounding boxes that overlap) per triangle.
constexpr std::size_t kSelfIntersectionCandidatesPerTriangle = 32;  // CGAL's meshes: 6-7
/// Sizes after scaling that make no sense for a model cut from sheets.
constexpr double kMaxSizeMm = 1e6, kMinSizeMm = 1e-3;

/// Coordinates relative to the bounding box: centre at the origin, longest side 1, so that
/// volumes and areas neither overflow nor underflow whatever the file's unit.
struct Normaliser {
  Vec3 centre{0, 0, 0};
  double inv = 1;  ///< 1 / longest side
  Vec3 operator()(Vec3 p) const { return inv * (p - centre); }
};

/// The bounding box of the vertices the triangles use.
BBox3 used_bounds(const std::vector<Vec3>& V, const std::vector<Tri>& T) {
  BBox3 box;
  for (const Tri& t : T)
    for (std::uint32_t i : t) box.add(V[i]);
  return box;
}

/// Surface area in units of unit^2 (computed on normalised coordinates).
double surface_area_of(const std::vector<Vec3>& V, const std::vector<Tri>& T, double unit) {
  const double inv = unit > 0 ? 1 / unit : 1;
  double a = 0;
  for (const Tri& t : T) {
    const Vec3 p = inv * V[t[0]], q = inv * V[t[1]], r = inv * V[t[2]];
    a += norm(cross(q - p, r - p));
  }
  return 0.5 * a;
}

double signed_volume6(const std::vector<Vec3>& v, const Tri& t, const Normaliser& n) {
  const Vec3 a = n(v[t[0]]), b = n(v[t[1]]), c = n(v[t[2]]);
  return dot(a, cross(b, c));
}

/// Half-edge 3t+k runs from corner k of triangle t to corner k+1; opposite[h] is its partner when
/// the edge has exactly two triangles.
struct EdgeScan {
  std::vector<std::uint32_t> opposite;
  std::size_t boundary = 0, nonmanifold = 0;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> boundary_edges;
  std::pair<std::uint32_t, std::uint32_t> nonmanifold_example{0, 0};
};

/// Groups the half-edges by their lower vertex, then by their upper vertex within each group.
EdgeScan scan_edges(const std::vector<Tri>& T, std::size_t nv) {
  const std::size_t nt = T.size();
  std::vector<std::uint32_t> lo(3 * nt), up(3 * nt), start, bucket;
  for (std::size_t t = 0; t < nt; ++t)
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t a = T[t][k], b = T[t][(k + 1) % 3];
      lo[3 * t + k] = std::min(a, b);
      up[3 * t + k] = std::max(a, b);
    }
  auto upper = [&](std::uint32_t he) { return up[he]; };
  group_by(nv, 3 * nt, [&](std::size_t he) { return lo[he]; }, start, bucket);
  EdgeScan E;
  E.opposite.assign(3 * nt, kNone);
  for (std::uint32_t a = 0; a < nv; ++a) {
    std::uint32_t* b = bucket.data() + start[a];
    std::uint32_t* e = bucket.data() + start[a + 1];
    sort_small(b, e, [&](std::uint32_t x, std::uint32_t y) {
      const std::uint32_t ux = upper(x), uy = upper(y);
      return ux != uy ? ux < uy : x < y;
    });
    for (std::uint32_t* i = b; i < e;) {
      std::uint32_t* j = i + 1;
      const std::uint32_t u = upper(*i);
      while (j < e && upper(*j) == u) ++j;
      const std::size_t uses = static_cast<std::size_t>(j - i);
      if (uses == 1) {
        ++E.boundary;
        E.boundary_edges.push_back({a, u});
      } else if (uses == 2) {
        E.opposite[i[0]] = i[1];
        E.opposite[i[1]] = i[0];
      } else if (E.nonmanifold++ == 0) {
        E.nonmanifold_example = {a, u};
      }
      i = j;
    }
  }
  return E;
}

/// "between (x, y, z) and (x, y, z)": where the edge from vertex e.first to e.second is.
std::string edge_at(const std::vector<Vec3>& V, std::pair<std::uint32_t, std::uint32_t> e) {
  return "between " + fmt_point(V[e.first]) + " and " + fmt_point(V[e.second]);
}

/// "the mesh is not closed: it has 4 boundary edges around 1 hole (e.g. the edge between ...)".
std::string describe_defects(const EdgeScan& E, const std::vector<Vec3>& V, std::size_t nv) {
  std::string msg;
  if (E.boundary > 0) {
    UnionFind holes(nv);
    for (auto [a, b] : E.boundary_edges) holes.unite(a, b);
    std::vector<char> seen(nv, 0);
    std::size_t loops = 0;
    for (auto [a, b] : E.boundary_edges) {
      const std::uint32_t r = holes.find(a);
      if (!seen[r]) {
        seen[r] = 1;
        ++loops;
      }
    }
    msg = "the mesh is not closed: it has " + count_of(E.boundary, "boundary edge") + " around " +
          count_of(loops, "hole") + " (e.g. the edge " + edge_at(V, E.boundary_edges.front()) + ")";
  }
  if (E.nonmanifold > 0)
    msg += (msg.empty() ? "the mesh has " : "; it also has ") + count_of(E.nonmanifold, "non-manifold edge") +
           " shared by more than two triangles (e.g. the edge " + edge_at(V, E.nonmanifold_example) + ")";
  return msg;
}

}  // namespace

Mesh finish(RawMesh raw, const std::string& path, const MeshLoadOptions& options, MeshReport& rep) {
  const bool is_stl = raw.format.starts_with("stl");
  rep.format = raw.format;
  rep.file_vertices = raw.vertices.size();
  rep.file_triangles = raw.triangles.size();
  const std::size_t nv_file = raw.vertices.size();
  std::size_t nv = nv_file;  // grows when the repair duplicates vertices
  std::vector<Vec3>& V = raw.vertices;
  std::vector<Tri>& T = raw.triangles;

  if (T.empty()) {
    if (nv > 0)
      fail(ExitCode::bad_mesh, path,
           "has " + count_of(nv, "vertex") + " but no triangles: it is a point cloud, not a surface; "
           "reconstruct a closed surface first (e.g. MeshLab 'Screened Poisson Surface Reconstruction')");
    fail(ExitCode::bad_mesh, path, "contains no triangles; export the mesh with its faces");
  }

  // Weld vertices with exactly equal coordinates: each maps to the lowest-numbered equal one.
  std::vector<std::uint32_t> rep_of(nv);
  {
    std::size_t cap = 16;
    while (cap < 2 * nv) cap <<= 1;
    std::vector<std::uint32_t> table(cap, kNone);
    auto mix = [](double d) {
      d += 0.0;  // -0.0 -> +0.0, which compares equal
      std::uint64_t h = std::bit_cast<std::uint64_t>(d);
      h ^= h >> 33;
      h *= 0xff51afd7ed558ccdULL;
      h ^= h >> 33;
      return h;
    };
    for (std::uint32_t i = 0; i < nv; ++i) {
      const Vec3 p = V[i];
      std::uint64_t h = mix(p.x) * 0x9E3779B97F4A7C15ULL + mix(p.y);
      h = h * 0x9E3779B97F4A7C15ULL + mix(p.z);
      h ^= h >> 29;
      for (std::size_t slot = h & (cap - 1);; slot = (slot + 1) & (cap - 1)) {
        const std::uint32_t j = table[slot];
        if (j == kNone) {
          table[slot] = i;
          rep_of[i] = i;
          break;
        }
        if (V[j] == p) {
          rep_of[i] = j;
          break;
        }
      }
    }
  }
  std::size_t welded = 0;
  for (std::size_t i = 0; i < nv; ++i) welded += rep_of[i] != i;
  for (Tri& t : T)
    for (auto& idx : t) idx = rep_of[idx];

  // Drop triangles that use a vertex twice.
  std::size_t repeated = 0;
  std::string repeated_example;
  {
    std::size_t w = 0;
    for (std::size_t i = 0; i < T.size(); ++i) {
      const Tri& t = T[i];
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
        if (repeated++ == 0)
          repeated_example = "triangle " + std::to_string(i) +
                             (is_stl ? ", whose corners coincide"
                                     : ": vertices " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " +
                                           std::to_string(t[2]));
        continue;
      }
      T[w++] = t;
    }
    T.resize(w);
  }
  // Drop exact duplicates (same corners in the same cyclic order), keeping the first.
  std::vector<std::uint32_t> start, bucket;
  std::size_t duplicates = 0;
  {
    auto rotated = [&](std::uint32_t t) {
      Tri k = T[t];
      std::rotate(k.begin(), std::min_element(k.begin(), k.end()), k.end());
      return k;
    };
    group_by(nv, T.size(), [&](std::size_t t) { return *std::min_element(T[t].begin(), T[t].end()); }, start, bucket);
    std::vector<char> drop(T.size(), 0);
    auto less = [&](std::uint32_t x, std::uint32_t y) {
      const Tri kx = rotated(x), ky = rotated(y);
      return kx != ky ? kx < ky : x < y;
    };
    for (std::size_t a = 0; a < nv; ++a) {
      std::uint32_t* b = bucket.data() + start[a];
      std::uint32_t* e = bucket.data() + start[a + 1];
      sort_small(b, e, less);
      for (std::uint32_t* i = b + 1; i < e; ++i)
        if (rotated(*i) == rotated(*(i - 1))) {
          drop[*i] = 1;
          ++duplicates;
        }
    }
    if (duplicates > 0) {
      std::size_t w = 0;
      for (std::size_t i = 0; i < T.size(); ++i)
        if (!drop[i]) T[w++] = T[i];
      T.resize(w);
    }
  }
  if (T.empty())
    fail(ExitCode::bad_mesh, path,
         "every triangle uses a vertex twice, so no triangles are left; re-export the mesh");

  // Edges: is every edge shared by exactly two triangles? If not, CGAL repairs what it can
  // (mesh_repair.cpp) and the result is checked again in the same way.
  // Every later measure is taken relative to the bounding box, so that the file's unit does not
  // matter (1e-100 or 1e100); only a box whose size itself overflows cannot be used.
  Normaliser normalise;
  double unit = 1;
  {
    const BBox3 box = used_bounds(V, T);
    const Vec3 size = box.size();
    unit = std::max({size.x, size.y, size.z});
    if (!std::isfinite(unit) || !std::isfinite(box.center().x) || !std::isfinite(box.center().y) ||
        !std::isfinite(box.center().z))
      fail(ExitCode::bad_mesh, path,
           "the coordinates are too large to be used: the bounding box from " + fmt_point(box.min) + " to " +
               fmt_point(box.max) + " has no finite size in double precision; re-export the mesh in a smaller unit "
               "(e.g. millimetres)");
    normalise.centre = box.center();
    normalise.inv = unit > 0 ? 1 / unit : 1;
    if (!(unit > 0)) unit = 1;
  }
  EdgeScan E = scan_edges(T, nv);
  SoupRepair fix;
  double repair_area = 1;  // the surface area before the repair, in units of unit^2
  std::size_t repaired_nonmanifold = 0, holes_filled = 0;
  std::string nonmanifold_where;
  if (E.boundary > 0 || E.nonmanifold > 0) {
    const std::string found = describe_defects(E, V, nv);
    const std::string fix_advice =
        E.boundary > 0 ? "; crdbrd needs a closed (watertight) surface: close the holes first, e.g. with MeshLab "
                         "'Close Holes' or Blender 'Fill Holes' (3D-Print Toolbox), and re-export"
                       : "; crdbrd needs each edge shared by exactly two triangles: repair the mesh, e.g. with "
                         "MeshLab 'Repair non Manifold Edges' or Blender's 3D-Print Toolbox, and re-export";
    repair_area = surface_area_of(V, T, unit);
    const double area_before = repair_area;
    repaired_nonmanifold = E.nonmanifold;
    if (E.nonmanifold > 0) nonmanifold_where = edge_at(V, E.nonmanifold_example);
    fix = repair_soup(V, T, kMaxHoleEdges);
    // Holes left open, or filled with a patch that is not tiny: refused as before, with the reason.
    const RepairedHole* worst = nullptr;
    for (const RepairedHole& h : fix.holes) {
      const bool too_big = !h.filled || h.patch_area / (unit * unit) > kMaxHoleShare * area_before;
      if (too_big && (!worst || (!h.filled && worst->filled) ||
                      (h.filled == worst->filled && (h.filled ? h.patch_area > worst->patch_area : h.edges > worst->edges))))
        worst = &h;
    }
    if (worst) {
      std::string why;
      if (!worst->filled && worst->edges > kMaxHoleEdges)
        why = "a hole with " + count_of(worst->edges, "edge") + " around " + fmt_point(worst->at) +
              " is not small: crdbrd fills only holes of at most " + group(kMaxHoleEdges) + " edges whose patch covers at most " +
              fmt_num(100 * kMaxHoleShare) + " % of the surface";
      else if (!worst->filled)
        why = "the hole with " + count_of(worst->edges, "edge") + " around " + fmt_point(worst->at) + " could not be triangulated";
      else
        why = "the hole with " + count_of(worst->edges, "edge") + " around " + fmt_point(worst->at) +
              " is not small: its patch would cover " + fmt_num(100 * worst->patch_area / (unit * unit) / area_before) +
              " % of the surface; crdbrd fills only holes up to " + fmt_num(100 * kMaxHoleShare) + " % by itself";
      fail(ExitCode::bad_mesh, path, found + "; " + why + fix_advice);
    }
    for (const RepairedHole& h : fix.holes) holes_filled += h.filled;
    nv = V.size();
    E = scan_edges(T, nv);
    if (E.boundary > 0 || E.nonmanifold > 0)
      fail(ExitCode::bad_mesh, path,
           found + "; crdbrd's repair (cutting non-manifold edges apart, filling small holes) left " +
               describe_defects(E, V, nv) + fix_advice);
  }
  const std::size_t nt = T.size();
  const std::vector<std::uint32_t>& opposite = E.opposite;

  // Components (edge-connected) and a consistent orientation of each, by breadth-first search.
  std::vector<std::uint32_t> comp(nt, kNone);
  std::vector<char> flip(nt, 0);
  struct Component {
    std::size_t triangles = 0, flipped = 0;
    double volume6 = 0;
    std::uint32_t seed = 0;
  };
  std::vector<Component> comps;
  std::vector<std::uint32_t> queue;
  queue.reserve(nt);
  for (std::uint32_t s = 0; s < nt; ++s) {
    if (comp[s] != kNone) continue;
    const auto c = static_cast<std::uint32_t>(comps.size());
    comps.push_back({});
    comps.back().seed = s;
    comp[s] = c;
    queue.clear();
    queue.push_back(s);
    for (std::size_t qi = 0; qi < queue.size(); ++qi) {
      const std::uint32_t t = queue[qi];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t o = opposite[3 * t + k];
        const std::uint32_t u = o / 3;
        // Same direction of the shared edge in both triangles means one of them must be flipped.
        const bool same_dir = T[t][k] == T[u][o % 3];
        const char want = static_cast<char>(flip[t] ^ (same_dir ? 1 : 0));
        if (comp[u] == kNone) {
          comp[u] = c;
          flip[u] = want;
          queue.push_back(u);
        } else if (flip[u] != want) {
          fail(ExitCode::bad_mesh, path,
               "the surface is not orientable (like a Moebius strip or Klein bottle): it has no inside "
               "and outside; crdbrd needs the surface of a solid");
        }
      }
    }
    Component& cc = comps.back();
    cc.triangles = queue.size();
    for (std::uint32_t t : queue) {
      const double v6 = signed_volume6(V, T[t], normalise);
      cc.volume6 += flip[t] ? -v6 : v6;
      cc.flipped += flip[t];
    }
  }
  rep.components = comps.size();
  std::size_t best = 0;
  for (std::size_t c = 1; c < comps.size(); ++c) {
    // Volumes within rounding (normalised coordinates) are a tie, broken by the triangle count.
    const double a = std::abs(comps[c].volume6), b = std::abs(comps[best].volume6);
    const bool tie = std::abs(a - b) <= 1e-9 * std::max(a, b);
    if ((!tie && a > b) || (tie && comps[c].triangles > comps[best].triangles)) best = c;
  }
  Component& kept = comps[best];
  // Report as re-oriented whichever side is the minority.
  bool invert = kept.flipped * 2 > kept.triangles;
  std::size_t reoriented = invert ? kept.triangles - kept.flipped : kept.flipped;
  double volume6 = invert ? -kept.volume6 : kept.volume6;
  const bool outward_flip = volume6 < 0;
  if (outward_flip) {
    invert = !invert;
    volume6 = -volume6;
  }

  // Build the kept mesh: vertices in file order, only those used.
  Mesh mesh;
  mesh.triangles.reserve(kept.triangles);
  std::vector<std::uint32_t> new_index(nv, kNone);
  for (std::uint32_t t = 0; t < nt; ++t)
    if (comp[t] == best)
      for (std::uint32_t idx : T[t]) new_index[idx] = 0;
  for (std::size_t i = 0; i < nv; ++i)
    if (new_index[i] != kNone) {
      new_index[i] = static_cast<std::uint32_t>(mesh.vertices.size());
      mesh.vertices.push_back(V[i]);
    }
  mesh.triangles.reserve(kept.triangles);
  for (std::uint32_t t = 0; t < nt; ++t) {
    if (comp[t] != best) continue;
    Tri tri{new_index[T[t][0]], new_index[T[t][1]], new_index[T[t][2]]};
    if ((flip[t] != 0) != invert) std::swap(tri[1], tri[2]);
    mesh.triangles.push_back(tri);
  }
  std::size_t used_vertices = 0;
  {
    std::vector<char> used(nv, 0);
    for (const Tri& t : T)
      for (std::uint32_t idx : t) used[idx] = 1;
    for (char u : used) used_vertices += u;
  }
  // Vertices the repair duplicated are used but were not in the file.
  const std::size_t file_used = used_vertices - std::min(used_vertices, fix.split_vertices);
  const std::size_t unused = nv_file - welded - std::min(nv_file - welded, file_used);

  // Degenerate triangles, flatness.
  std::size_t degenerate = 0;
  for (const Tri& t : mesh.triangles) {
    const Vec3 a = normalise(mesh.vertices[t[0]]), b = normalise(mesh.vertices[t[1]]), c = normalise(mesh.vertices[t[2]]);
    const double longest2 = std::max({dot(b - a, b - a), dot(c - b, c - b), dot(a - c, a - c)});
    if (norm(cross(b - a, c - a)) <= 1e-12 * longest2) ++degenerate;
  }
  if (degenerate == mesh.triangles.size())
    fail(ExitCode::bad_mesh, path,
         "all " + count_of(degenerate, "triangle") + " have zero area, so the mesh encloses nothing; re-export the mesh");
  const BBox3 box = mesh.bounds();
  const Vec3 size = box.size();
  const double longest = std::max({size.x, size.y, size.z});
  for (int i = 0; i < 3; ++i)
    if (!(size[i] > 1e-12 * longest))
      fail(ExitCode::bad_mesh, path,
           std::string("the mesh is flat: its bounding box has zero extent along ") + "xyz"[i] +
               "; crdbrd needs the surface of a solid");
  // volume6 is in normalised coordinates (longest side of all used vertices = 1), so is this.
  const Vec3 nsize = normalise.inv * size;
  if (!(volume6 / 6 > 1e-12 * nsize.x * nsize.y * nsize.z))
    fail(ExitCode::bad_mesh, path,
         "the mesh encloses no volume (its surface folds back onto itself); crdbrd needs the surface of a solid");

  // Self-intersections (CGAL, mesh_repair.cpp) of the kept surface, in file coordinates, counted
  // one past the crumpled limit (so "at least" is only said of a crumpled surface).
  const auto crumpled_pairs =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(kCrumpledShare * static_cast<double>(mesh.triangles.size()))));
  const auto si_start = std::chrono::steady_clock::now();
  // Candidates (box-overlapping pairs) are 6-7 per triangle on CGAL's meshes; fans and slivers
  // make them grow with the square of the triangles, so the search stops at a linear bound.
  const std::size_t max_candidates = kSelfIntersectionCandidatesPerTriangle * mesh.triangles.size() + (1u << 20);
  const SelfIntersections si =
      find_self_intersections(mesh.vertices, mesh.triangles, crumpled_pairs + 1, max_candidates);
  rep.self_intersection_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - si_start).count();
  const char* const kSelfIntersectionFix =
      "MeshLab ('Select Self Intersecting Faces', 'Delete Selected Faces', then 'Close Holes') or Blender (3D-Print "
      "Toolbox 'Intersections' shows them; a voxel Remesh or a Boolean union of the overlapping parts removes them) "
      "and re-export";
  std::string si_text;
  const bool crumpled = si.pairs >= crumpled_pairs;
  if (si.pairs > 0) {
    si_text = "the surface intersects itself: " + std::string(si.at_least ? "at least " : "") +
              count_of(si.pairs, "pair") + " of triangles cross each other (e.g. at " +
              fmt_point(si.example) + " in file coordinates)";
    if (crumpled && !options.allow_self_intersections)
      fail(ExitCode::bad_mesh, path,
           si_text + ", on " + fmt_num(100 * kCrumpledShare) + " % or more of its " +
               count_of(mesh.triangles.size(), "triangle") +
               ": the surface is crumpled, not a solid with a few local overlaps; crdbrd needs the surface of a solid "
               "that does not pass through itself: repair it, e.g. with " + kSelfIntersectionFix +
               "; or plan it as it is with --allow-self-intersections (where the surface overlaps itself, slices "
               "follow the union of the overlapping parts)");
    rep.self_intersections = si.pairs;
    rep.self_intersections_at_least = si.at_least;
    rep.self_intersection_at = si.example;
  }
  rep.self_intersection_check_complete = !si.stopped_early;
  rep.self_intersection_candidates = si.candidates;

  // Warnings, in the order things were done.
  auto& W = rep.warnings;
  if (welded > 0 && !is_stl) W.push_back("merged " + count_of(welded, "duplicate vertex") + " with equal coordinates");
  if (repaired_nonmanifold > 0)
    W.push_back("repaired " + count_of(repaired_nonmanifold, "non-manifold edge") +
                " shared by more than two triangles (e.g. the edge " + nonmanifold_where +
                "): cut the surface apart there (" + count_of(fix.split_vertices, "vertex") + " duplicated)");
  else if (fix.split_vertices > 0)
    W.push_back("cut the surface apart at " + count_of(fix.split_vertices, "non-manifold vertex") + " (duplicated)");
  if (holes_filled > 0) {
    const RepairedHole* largest = nullptr;
    std::size_t edges = 0;
    for (const RepairedHole& h : fix.holes)
      if (h.filled) {
        edges += h.edges;
        if (!largest || h.patch_area > largest->patch_area) largest = &h;
      }
    W.push_back("filled " + count_of(holes_filled, "small hole") + " (" + count_of(edges, "boundary edge") + ") with " +
                count_of(fix.added_triangles, "triangle") + "; the largest, around " + fmt_point(largest->at) +
                ", covers " + fmt_num(100 * largest->patch_area / (unit * unit) / repair_area) + " % of the surface");
  }
  if (unused > 0) W.push_back("ignored " + count_of(unused, "vertex") + " not used by any triangle");
  if (repeated > 0)
    W.push_back("dropped " + count_of(repeated, "triangle") + " with a repeated vertex (e.g. " + repeated_example + ")");
  if (duplicates > 0) W.push_back("dropped " + count_of(duplicates, "duplicate triangle"));
  if (comps.size() > 1) {
    const std::size_t others = comps.size() - 1;
    W.push_back("kept the largest of " + group(comps.size()) + " components (" + group(kept.triangles) + " of " +
                count_of(nt, "triangle") + "); dropped " + group(others) +
                (others == 1 ? " smaller one" : " smaller ones"));
  }
  if (reoriented > 0)
    W.push_back("re-oriented " + group(reoriented) + " of " + count_of(kept.triangles, "triangle") +
                " that faced the other way from their neighbours (inconsistent orientation)");
  if (outward_flip) W.push_back("the triangles faced inward; reversed all of them to face outward");
  if (degenerate > 0)
    W.push_back("kept " + count_of(degenerate, "zero-area triangle") + " (harmless for slicing)");
  if (si.pairs > 0)
    W.push_back(si_text + (crumpled ? "; planned anyway (--allow-self-intersections)" : "") +
                ": planned from the solid's winding-number interior, so where the surface overlaps itself, slices "
                "follow the union of the overlapping parts; check the result there, or repair the mesh, e.g. with " +
                kSelfIntersectionFix);
  if (si.stopped_early)
    W.push_back("the self-intersection check stopped after " + count_of(si.candidates, "pair") +
                " of triangles whose bounding boxes overlap, " +
                (si.pairs > 0 ? "having found the crossings above" : std::string("having found no crossing")) +
                ": long, thin triangles (faces fanned from one corner, slivers) make it grow with the square of "
                "their number; if the surface does cross itself, slices follow the union of the overlapping parts "
                "(re-meshing it into well-shaped triangles, e.g. MeshLab 'Remeshing: Isotropic Explicit Remeshing', "
                "makes the check complete)");
  rep.nonmanifold_edges_repaired = repaired_nonmanifold;
  rep.split_vertices = fix.split_vertices;
  rep.holes_filled = holes_filled;
  rep.hole_triangles = fix.added_triangles;
  rep.flipped = outward_flip;
  rep.dropped_triangles = repeated + duplicates + (nt - kept.triangles);
  rep.degenerate_triangles = degenerate;

  // Units and placement.
  double s = 1;
  if (options.size_mm > 0) s = options.size_mm / longest;
  if (options.scale > 0) s = options.scale;
  const double size_mm = s * longest;
  const char* const kSizeFix = "; give the size you want with --size MM (or a --scale that turns the file's unit "
                               "into millimetres)";
  if (!std::isfinite(s) || !std::isfinite(size_mm))
    fail(ExitCode::bad_mesh, path,
         "the coordinates cannot be scaled to millimetres: the largest side (" + fmt_num(longest) + " file units) times " +
             fmt_num(s) + " is not a finite number" + kSizeFix);
  if (size_mm > kMaxSizeMm || size_mm < kMinSizeMm)
    fail(ExitCode::bad_mesh, path,
         "after scaling, the mesh would be " + fmt_num(size_mm) + " mm across (" + fmt_num(longest) + " file units times " +
             fmt_num(s) + "), which is " + (size_mm > kMaxSizeMm ? "larger than 1 km" : "smaller than 1 µm") + kSizeFix);
  Vec3 shift{0, 0, 0};
  if (options.center) shift = -(s * box.center());
  for (Vec3& v : mesh.vertices) {
    v = s * v + shift;
    if (!finite(v))
      fail(ExitCode::bad_mesh, path,
           "the coordinates are too large to be used: scaling them by " + fmt_num(s) + " overflows" + kSizeFix);
  }
  rep.transform = {s, 0, 0, shift.x, 0, s, 0, shift.y, 0, 0, s, shift.z, 0, 0, 0, 1};
  return mesh;
}

}  // namespace crdbrd::mesh_io
