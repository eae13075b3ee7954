// What load_mesh does after a reader: welds coincident vertices, drops repeated and duplicate
// triangles, checks it is a closed orientable 2-manifold, keeps the largest component, orients it
// outward and scales it.
#include <algorithm>
#include <bit>
#include <cerrno>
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

double signed_volume6(const std::vector<Vec3>& v, const Tri& t, Vec3 o) {
  return dot(v[t[0]] - o, cross(v[t[1]] - o, v[t[2]] - o));
}

}  // namespace

Mesh finish(RawMesh raw, const std::string& path, const MeshLoadOptions& options, MeshReport& rep) {
  const bool is_stl = raw.format.starts_with("stl");
  rep.format = raw.format;
  rep.file_vertices = raw.vertices.size();
  rep.file_triangles = raw.triangles.size();
  const std::size_t nv = raw.vertices.size();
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

  // Edges: half-edge 3t+k runs from corner k of triangle t to corner k+1. Group the half-edges by
  // their lower vertex, then by their upper vertex within each group.
  const std::size_t nt = T.size();
  std::vector<std::uint32_t> lo(3 * nt), up(3 * nt);
  for (std::size_t t = 0; t < nt; ++t)
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t a = T[t][k], b = T[t][(k + 1) % 3];
      lo[3 * t + k] = std::min(a, b);
      up[3 * t + k] = std::max(a, b);
    }
  auto upper = [&](std::uint32_t he) { return up[he]; };
  group_by(nv, 3 * nt, [&](std::size_t he) { return lo[he]; }, start, bucket);
  std::vector<std::uint32_t> opposite(3 * nt, kNone);
  std::size_t boundary = 0, nonmanifold = 0;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> boundary_edges;
  std::pair<std::uint32_t, std::uint32_t> nonmanifold_example{0, 0};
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
        ++boundary;
        boundary_edges.push_back({a, u});
      } else if (uses == 2) {
        opposite[i[0]] = i[1];
        opposite[i[1]] = i[0];
      } else if (nonmanifold++ == 0) {
        nonmanifold_example = {a, u};
      }
      i = j;
    }
  }
  if (boundary > 0 || nonmanifold > 0) {
    auto edge_at = [&](std::pair<std::uint32_t, std::uint32_t> e) {
      return "between " + fmt_point(V[e.first]) + " and " + fmt_point(V[e.second]);
    };
    std::string msg;
    if (boundary > 0) {
      UnionFind holes(nv);
      for (auto [a, b] : boundary_edges) holes.unite(a, b);
      std::vector<char> seen(nv, 0);
      std::size_t loops = 0;
      for (auto [a, b] : boundary_edges) {
        const std::uint32_t r = holes.find(a);
        if (!seen[r]) {
          seen[r] = 1;
          ++loops;
        }
      }
      msg = "the mesh is not closed: it has " + count_of(boundary, "boundary edge") + " around " +
            count_of(loops, "hole") + " (e.g. the edge " + edge_at(boundary_edges.front()) + ")";
    }
    if (nonmanifold > 0) {
      msg += (msg.empty() ? "the mesh has " : "; it also has ") + count_of(nonmanifold, "non-manifold edge") +
             " shared by more than two triangles (e.g. the edge " + edge_at(nonmanifold_example) + ")";
    }
    msg += boundary > 0
               ? "; crdbrd needs a closed (watertight) surface: close the holes first, e.g. with MeshLab "
                 "'Close Holes' or Blender 'Fill Holes' (3D-Print Toolbox), and re-export"
               : "; crdbrd needs each edge shared by exactly two triangles: repair the mesh, e.g. with "
                 "MeshLab 'Repair non Manifold Edges' or Blender's 3D-Print Toolbox, and re-export";
    fail(ExitCode::bad_mesh, path, msg);
  }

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
  const Vec3 origin = V[T[0][0]];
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
      const double v6 = signed_volume6(V, T[t], origin);
      cc.volume6 += flip[t] ? -v6 : v6;
      cc.flipped += flip[t];
    }
  }
  rep.components = comps.size();
  std::size_t best = 0;
  for (std::size_t c = 1; c < comps.size(); ++c) {
    const double a = std::abs(comps[c].volume6), b = std::abs(comps[best].volume6);
    if (a > b || (a == b && comps[c].triangles > comps[best].triangles)) best = c;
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
  const std::size_t unused = nv - welded - used_vertices;

  // Degenerate triangles, flatness.
  std::size_t degenerate = 0;
  for (const Tri& t : mesh.triangles) {
    const Vec3 a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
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
  if (!(volume6 / 6 > 1e-12 * size.x * size.y * size.z))
    fail(ExitCode::bad_mesh, path,
         "the mesh encloses no volume (its surface folds back onto itself); crdbrd needs the surface of a solid");

  // Warnings, in the order things were done.
  auto& W = rep.warnings;
  if (welded > 0 && !is_stl) W.push_back("merged " + count_of(welded, "duplicate vertex") + " with equal coordinates");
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
  rep.flipped = outward_flip;
  rep.dropped_triangles = repeated + duplicates + (nt - kept.triangles);
  rep.degenerate_triangles = degenerate;

  // Units and placement.
  double s = 1;
  if (options.size_mm > 0) s = options.size_mm / longest;
  if (options.scale > 0) s = options.scale;
  Vec3 shift{0, 0, 0};
  if (options.center) shift = -(s * box.center());
  for (Vec3& v : mesh.vertices) v = s * v + shift;
  rep.transform = {s, 0, 0, shift.x, 0, s, 0, shift.y, 0, 0, s, shift.z, 0, 0, 0, 1};
  return mesh;
}

}  // namespace crdbrd::mesh_io
