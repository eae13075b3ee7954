/// \file assembly_check.cpp
/// Independent assembly check of crdbrd designs. See assembly_check.hpp for the overview.
///
/// Geometry conventions
///  * A piece's board is B = { o + s*u + t*v + w*n : (s,t) in M, |w| <= h }, M = outline minus
///    holes (even-odd over all rings), h = thickness/2.
///  * A piece k with direction D (3D: ds*u + dt*v) occupies B_k - lambda*D at time lambda >= 0
///    and reaches its place at lambda = 0. Because D lies in the piece's plane, the region swept
///    by the board is itself a board: the 2D region SW = { p : p + lambda*D in M, lambda >= 0 }
///    extruded by the same thickness. "Piece k never overlaps an earlier piece j on its way in
///    (final position included)" is therefore exactly "board(SW_k) and B_j do not overlap".
///
/// Collision test of two non-parallel boards A (possibly swept) and B
///  * The slabs |w_A| <= h, |w_B| <= h intersect in a prism around L = plane_A ∩ plane_B. Every
///    line parallel to L inside that prism is given by its offsets (w_A, w_B); along such a line
///    the material of A (or of SW_A) and of B are finite unions of intervals, computed exactly
///    from the polygon edges (scan-line crossings; for the sweep, the projection along D of the
///    boundary edges that lie ahead on the ray). The boards overlap iff some line has overlapping
///    intervals.
///  * Exact along L, sampled across it: lines are taken on a grid of the prism's cross-section
///    (spacing 0.2 mm), on its whole boundary (the parallelogram's edges and corners, where the
///    extreme penetrations are), and at the offsets of polygon vertices that fall inside the
///    prism (features narrower than the grid).
///  * Tolerance: the slabs are shrunk by penetration_tol (so a face may sink that far into the
///    other board) and an overlap along L must exceed penetration_tol. Touching is fine.
/// Parallel (or nearly, sin < 1e-3) boards: if their slabs overlap by more than the tolerance,
///    an exact 2D test of the regions on lines parallel to D (where the sweep of a line is a
///    half-line), sampled every 0.2 mm across D and at every vertex, and eroded across D by the
///    tolerance (three lines tol/2 apart must all show an overlap longer than the tolerance).
///
/// Other semantics
///  * Joint (check 4): contact = the two boards, with slabs widened by d = 0.05 + |clearance|,
///    have material within d of each other on some line parallel to L; the joint length is the
///    longest stretch of L over which they are in such contact (slit walls against faces, slit
///    ends against each other). A notch that opens into air (the outline recedes beside it)
///    does not count, even though the slits span more mouth to mouth.
///  * Slit mouth (check 6): the planner puts the mouth where the slit's centre line leaves the
///    uncut contour, which the cut outline no longer holds; checked: the notch does not go on
///    beyond the mouth (material on both sides just outside it), and a slit is not entirely
///    outside its piece. Width: >= (thickness + clearance) / sin(angle to the partner) - 1e-6,
///    which is thickness + clearance for perpendicular boards. For oblique boards this is only
///    the footprint on the mid-plane; the exact clearance over the whole thickness is
///    thickness * (1 + |cos|) / sin, and the collision test is what enforces it.
///  * Mesh (check 5): samples on the mid-plane (contour vertices moved 0.05 mm inward, interior
///    grid every >= 2.5 mm, <= 2000 per piece) are tested against the mesh's exact cross-section
///    with that plane (even-odd); samples outside it are measured in 3D (CGAL AABB tree) and
///    fail if farther than 0.1 mm (gather > 0: gather + 0.5 mm) and 3D ray casting agrees.
#include "assembly_check.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <unordered_map>
#include <utility>

#include <nlohmann/json.hpp>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/intersections.h>

namespace assembly_check {

using nlohmann::json;

const char* kind_name(Kind kind) {
  switch (kind) {
    case Kind::Format: return "format";
    case Kind::NotConnected: return "not-connected";
    case Kind::Collision: return "collision";
    case Kind::PivotNotTouching: return "pivot-not-touching";
    case Kind::MissingSlit: return "missing-slit";
    case Kind::JointTooShort: return "joint-too-short";
    case Kind::SlitEndsApart: return "slit-ends-apart";
    case Kind::BadSlit: return "bad-slit";
    case Kind::OutsideMesh: return "outside-mesh";
    case Kind::MeshError: return "mesh-error";
  }
  return "?";
}

bool Result::has(Kind kind) const {
  return std::any_of(details.begin(), details.end(), [&](const Failure& f) { return f.kind == kind; });
}

bool Result::has(Kind kind, int a, int b) const {
  for (const Failure& f : details) {
    if (f.kind != kind) continue;
    bool ha = std::find(f.pieces.begin(), f.pieces.end(), a) != f.pieces.end();
    bool hb = b == 0 || std::find(f.pieces.begin(), f.pieces.end(), b) != f.pieces.end();
    if (ha && hb) return true;
  }
  return false;
}

std::size_t Result::count(Kind kind) const {
  return static_cast<std::size_t>(
      std::count_if(details.begin(), details.end(), [&](const Failure& f) { return f.kind == kind; }));
}

namespace {

constexpr double kInf = 1e18;
constexpr double kUnitTol = 1e-6;      // orthonormality and unit direction
constexpr double kParallelSin = 1e-3;  // below this the parallel-board test is used
constexpr double kLineSpacing = 0.2;   // mm between sample lines across the joint prism

// ---------------------------------------------------------------------------------------------
// small vector math

struct V2 {
  double x = 0, y = 0;
};
V2 operator+(V2 a, V2 b) { return {a.x + b.x, a.y + b.y}; }
V2 operator-(V2 a, V2 b) { return {a.x - b.x, a.y - b.y}; }
V2 operator*(V2 a, double k) { return {a.x * k, a.y * k}; }
double dot(V2 a, V2 b) { return a.x * b.x + a.y * b.y; }
double cross(V2 a, V2 b) { return a.x * b.y - a.y * b.x; }
double norm(V2 a) { return std::sqrt(dot(a, a)); }

struct V3 {
  double x = 0, y = 0, z = 0;
};
V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 operator*(V3 a, double k) { return {a.x * k, a.y * k, a.z * k}; }
double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
double norm(V3 a) { return std::sqrt(dot(a, a)); }

std::string num(double v, int prec = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}
std::string pt(V3 p) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f, %.2f)", p.x, p.y, p.z);
  return buf;
}
std::string pt(V2 p) {
  char buf[120];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f)", p.x, p.y);
  return buf;
}

using Iv = std::pair<double, double>;
using Ivs = std::vector<Iv>;

void merge_ivs(Ivs& v) {
  if (v.empty()) return;
  std::sort(v.begin(), v.end());
  std::size_t k = 0;
  for (std::size_t i = 1; i < v.size(); ++i) {
    if (v[i].first <= v[k].second) {
      v[k].second = std::max(v[k].second, v[i].second);
    } else {
      v[++k] = v[i];
    }
  }
  v.resize(k + 1);
}

/// Longest common piece of two sorted, disjoint interval lists; `where` = its midpoint.
double max_overlap(const Ivs& a, const Ivs& b, double& where) {
  double best = -kInf;
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    double lo = std::max(a[i].first, b[j].first), hi = std::min(a[i].second, b[j].second);
    if (hi - lo > best) {
      best = hi - lo;
      where = 0.5 * (lo + hi);
    }
    if (a[i].second < b[j].second) ++i; else ++j;
  }
  return best;
}

void intersect_ivs(const Ivs& a, const Ivs& b, Ivs& out) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    double lo = std::max(a[i].first, b[j].first), hi = std::min(a[i].second, b[j].second);
    if (lo <= hi) out.push_back({lo, hi});
    if (a[i].second < b[j].second) ++i; else ++j;
  }
}

/// Even-odd crossings of a line r = R with edges given as (r1,z1,r2,z2) -> material intervals.
struct EdgeRZ {
  double r1, z1, r2, z2;
};

void scan_line(const std::vector<EdgeRZ>& edges, double R, std::vector<double>& tmp, Ivs& out) {
  tmp.clear();
  out.clear();
  for (const EdgeRZ& e : edges) {
    if ((e.r1 > R) != (e.r2 > R)) {
      double t = (R - e.r1) / (e.r2 - e.r1);
      tmp.push_back(e.z1 + t * (e.z2 - e.z1));
    }
  }
  std::sort(tmp.begin(), tmp.end());
  for (std::size_t i = 0; i + 1 < tmp.size(); i += 2) out.push_back({tmp[i], tmp[i + 1]});
}

// ---------------------------------------------------------------------------------------------
// the design

struct Slit {
  int partner = 0;
  V2 mouth, end;
  double width = 0;
};

struct Piece {
  int index = 0;  // position in the file
  int id = 0, step = 0;
  bool id_ok = false, step_ok = false;
  std::optional<int> pivot;
  bool pivot_ok = true;  // pivot field parsable
  V3 o, u, v, n;
  bool frame_ok = false;
  std::optional<V2> dir;
  bool dir_ok = true;
  std::vector<std::vector<V2>> rings;  // [0] outline, then holes (cleaned)
  bool rings_ok = false;
  std::vector<Slit> slits;
  std::string name;  // "piece 7"

  // derived
  std::vector<std::array<V2, 2>> edges;  // all ring edges
  V2 lo2{kInf, kInf}, hi2{-kInf, -kInf};
  V3 lo3, hi3;
  V3 D3;
  double area = 0;  // signed area of the material (outline - holes) as given
  int pos = -1;     // position in assembly order
  bool usable() const { return frame_ok && rings_ok; }
};

struct Design {
  double thickness = 3, clearance = 0, gather = 0, min_connection = 6;
  std::string mesh;
  std::size_t triangles = 0;
  bool has_triangles = false;
  std::array<double, 16> T{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  std::vector<Piece> pieces;
  std::unordered_map<int, int> by_id;  // id -> index in pieces (first occurrence)
  std::vector<int> order;              // usable pieces with valid steps, by step
  bool fatal = false;                  // nothing geometric can be checked
};

class Sink {
 public:
  void add(Kind k, std::vector<int> ids, std::string msg) {
    items.push_back({k, std::move(ids), std::move(msg)});
  }
  std::vector<Failure> items;
};

bool get_num(const json& j, double& out) {
  if (!j.is_number()) return false;
  out = j.get<double>();
  return std::isfinite(out);
}

bool get_int(const json& j, int& out) {
  if (j.is_number_integer()) {
    auto v = j.get<long long>();
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) return false;
    out = static_cast<int>(v);
    return true;
  }
  if (j.is_number_float()) {
    double d = j.get<double>();
    if (!std::isfinite(d) || d != std::floor(d) || std::fabs(d) > 2e9) return false;
    out = static_cast<int>(d);
    return true;
  }
  return false;
}

bool get_v2(const json& j, V2& out) {
  if (!j.is_array() || j.size() != 2) return false;
  return get_num(j[0], out.x) && get_num(j[1], out.y);
}

bool get_v3(const json& j, V3& out) {
  if (!j.is_array() || j.size() != 3) return false;
  return get_num(j[0], out.x) && get_num(j[1], out.y) && get_num(j[2], out.z);
}

double signed_area(const std::vector<V2>& r) {
  double a = 0;
  for (std::size_t i = 0, n = r.size(); i < n; ++i) a += cross(r[i], r[(i + 1) % n]);
  return 0.5 * a;
}

std::vector<V2> clean_ring(const std::vector<V2>& in) {
  std::vector<V2> out;
  for (const V2& p : in) {
    if (!out.empty() && std::fabs(p.x - out.back().x) < 1e-12 && std::fabs(p.y - out.back().y) < 1e-12)
      continue;
    out.push_back(p);
  }
  while (out.size() > 1 && std::fabs(out.front().x - out.back().x) < 1e-12 &&
         std::fabs(out.front().y - out.back().y) < 1e-12)
    out.pop_back();
  return out;
}

/// Parses one ring; false (with a reason) if malformed.
bool parse_ring(const json& j, std::vector<V2>& ring, std::string& why) {
  if (!j.is_array()) {
    why = "is not an array";
    return false;
  }
  std::vector<V2> raw;
  for (std::size_t i = 0; i < j.size(); ++i) {
    V2 p;
    if (!get_v2(j[i], p)) {
      why = "point " + std::to_string(i) + " is not two finite numbers";
      return false;
    }
    raw.push_back(p);
  }
  if (raw.size() < 3) {
    why = "has " + std::to_string(raw.size()) + " points (needs >= 3)";
    return false;
  }
  ring = clean_ring(raw);
  if (ring.size() < 3) {
    why = "has fewer than 3 distinct points";
    return false;
  }
  return true;
}

void parse_design(const json& j, Design& D, Sink& sink, std::vector<std::string>& notes) {
  if (!j.is_object()) {
    sink.add(Kind::Format, {}, "design is not a JSON object");
    D.fatal = true;
    return;
  }
  if (!j.contains("format") || !j["format"].is_string() || j["format"].get<std::string>() != "crdbrd.design")
    sink.add(Kind::Format, {}, "\"format\" is not \"crdbrd.design\"");
  {
    int ver = 0;
    if (!j.contains("version") || !get_int(j["version"], ver) || ver != 1)
      sink.add(Kind::Format, {}, "\"version\" is not 1");
  }
  if (j.contains("units") && (!j["units"].is_string() || j["units"].get<std::string>() != "mm"))
    sink.add(Kind::Format, {}, "\"units\" is not \"mm\"");
  if (!j.contains("thickness") || !get_num(j["thickness"], D.thickness) || D.thickness <= 0) {
    sink.add(Kind::Format, {}, "\"thickness\" missing or not a positive number");
    D.thickness = 3;
    D.fatal = true;
  }
  if (j.contains("clearance") && !j["clearance"].is_null() && !get_num(j["clearance"], D.clearance)) {
    sink.add(Kind::Format, {}, "\"clearance\" is not a finite number");
    D.clearance = 0;
  }
  if (j.contains("gather") && !j["gather"].is_null() && (!get_num(j["gather"], D.gather) || D.gather < 0)) {
    sink.add(Kind::Format, {}, "\"gather\" is not a non-negative number");
    D.gather = 0;
  }
  D.min_connection = 2 * D.thickness;
  if (j.contains("min_connection") && !j["min_connection"].is_null()) {
    if (!get_num(j["min_connection"], D.min_connection) || D.min_connection < 0) {
      sink.add(Kind::Format, {}, "\"min_connection\" is not a non-negative number");
      D.min_connection = 2 * D.thickness;
    }
  } else {
    notes.push_back("no min_connection in the file: using 2*thickness = " + num(2 * D.thickness, 2) + " mm");
  }
  if (j.contains("source") && !j["source"].is_null()) {
    const json& s = j["source"];
    if (!s.is_object()) {
      sink.add(Kind::Format, {}, "\"source\" is not an object");
    } else {
      if (s.contains("mesh") && !s["mesh"].is_null()) {
        if (s["mesh"].is_string()) D.mesh = s["mesh"].get<std::string>();
        else sink.add(Kind::Format, {}, "\"source.mesh\" is not a string");
      }
      if (s.contains("triangles") && !s["triangles"].is_null()) {
        int t = 0;
        if (get_int(s["triangles"], t) && t >= 0) {
          D.triangles = static_cast<std::size_t>(t);
          D.has_triangles = true;
        } else {
          sink.add(Kind::Format, {}, "\"source.triangles\" is not a non-negative integer");
        }
      }
      if (s.contains("transform") && !s["transform"].is_null()) {
        const json& t = s["transform"];
        bool good = t.is_array() && t.size() == 16;
        for (std::size_t i = 0; good && i < 16; ++i) good = get_num(t[i], D.T[i]);
        if (!good) {
          sink.add(Kind::Format, {}, "\"source.transform\" is not 16 finite numbers");
          D.T = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        }
      }
    }
  }
  if (!j.contains("pieces") || !j["pieces"].is_array()) {
    sink.add(Kind::Format, {}, "\"pieces\" missing or not an array");
    D.fatal = true;
    return;
  }
  const json& jp = j["pieces"];
  if (jp.empty()) {
    sink.add(Kind::Format, {}, "no pieces");
    D.fatal = true;
    return;
  }
  for (std::size_t i = 0; i < jp.size(); ++i) {
    Piece P;
    P.index = static_cast<int>(i);
    const json& q = jp[i];
    P.name = "piece #" + std::to_string(i);
    if (!q.is_object()) {
      sink.add(Kind::Format, {}, P.name + " is not an object");
      D.pieces.push_back(P);
      continue;
    }
    P.id_ok = q.contains("id") && get_int(q["id"], P.id);
    if (P.id_ok) P.name = "piece " + std::to_string(P.id);
    else sink.add(Kind::Format, {}, P.name + ": \"id\" missing or not an integer");
    std::vector<int> me = P.id_ok ? std::vector<int>{P.id} : std::vector<int>{};
    P.step_ok = q.contains("step") && get_int(q["step"], P.step) && P.step >= 1;
    if (!P.step_ok) sink.add(Kind::Format, me, P.name + ": \"step\" missing or not an integer >= 1");
    if (q.contains("pivot") && !q["pivot"].is_null()) {
      int pv = 0;
      if (get_int(q["pivot"], pv)) P.pivot = pv;
      else {
        P.pivot_ok = false;
        sink.add(Kind::Format, me, P.name + ": \"pivot\" is neither null nor an integer");
      }
    } else if (!q.contains("pivot")) {
      notes.push_back(P.name + ": no \"pivot\" field, taken as null");
    }
    // frame
    bool f = q.contains("origin") && get_v3(q["origin"], P.o) && q.contains("u") && get_v3(q["u"], P.u) &&
             q.contains("v") && get_v3(q["v"], P.v) && q.contains("normal") && get_v3(q["normal"], P.n);
    if (!f) {
      sink.add(Kind::Format, me, P.name + ": origin/u/v/normal missing or not 3 finite numbers");
    } else {
      double eu = std::fabs(norm(P.u) - 1), ev = std::fabs(norm(P.v) - 1), euv = std::fabs(dot(P.u, P.v));
      double en = norm(P.n - cross(P.u, P.v));
      double worst = std::max({eu, ev, euv, en});
      if (worst > kUnitTol) {
        sink.add(Kind::Format, me,
                 P.name + ": u, v, normal are not orthonormal with normal = u x v (deviation " +
                     std::to_string(worst) + ")");
      }
      if (worst < 1e-3) {  // close enough to use; normalise for the geometry
        P.u = P.u * (1 / norm(P.u));
        P.v = P.v - P.u * dot(P.u, P.v);
        P.v = P.v * (1 / norm(P.v));
        P.n = cross(P.u, P.v);
        P.frame_ok = true;
      }
    }
    // direction
    if (q.contains("direction") && !q["direction"].is_null()) {
      V2 d;
      if (!get_v2(q["direction"], d)) {
        P.dir_ok = false;
        sink.add(Kind::Format, me, P.name + ": \"direction\" is neither null nor two finite numbers");
      } else {
        double len = norm(d);
        if (std::fabs(len - 1) > kUnitTol) {
          sink.add(Kind::Format, me, P.name + ": \"direction\" is not unit length (|d| = " + num(len, 9) + ")");
        }
        if (len > 1e-9) P.dir = d * (1 / len);
        else P.dir_ok = false;
      }
    }
    // rings
    P.rings_ok = true;
    if (!q.contains("outline")) {
      sink.add(Kind::Format, me, P.name + ": no \"outline\"");
      P.rings_ok = false;
    } else {
      std::vector<V2> r;
      std::string why;
      if (!parse_ring(q["outline"], r, why)) {
        sink.add(Kind::Format, me, P.name + ": outline " + why);
        P.rings_ok = false;
      } else {
        P.rings.push_back(std::move(r));
      }
    }
    if (q.contains("holes") && !q["holes"].is_null()) {
      if (!q["holes"].is_array()) {
        sink.add(Kind::Format, me, P.name + ": \"holes\" is not an array");
        P.rings_ok = false;
      } else {
        for (std::size_t h = 0; h < q["holes"].size(); ++h) {
          std::vector<V2> r;
          std::string why;
          if (!parse_ring(q["holes"][h], r, why)) {
            sink.add(Kind::Format, me, P.name + ": hole " + std::to_string(h) + " " + why);
            P.rings_ok = false;
          } else {
            P.rings.push_back(std::move(r));
          }
        }
      }
    }
    if (P.rings.empty()) P.rings_ok = false;
    // slits
    if (q.contains("slits") && !q["slits"].is_null()) {
      if (!q["slits"].is_array()) {
        sink.add(Kind::Format, me, P.name + ": \"slits\" is not an array");
      } else {
        for (std::size_t k = 0; k < q["slits"].size(); ++k) {
          const json& js = q["slits"][k];
          Slit s;
          bool good = js.is_object() && js.contains("partner") && get_int(js["partner"], s.partner) &&
                      js.contains("mouth") && get_v2(js["mouth"], s.mouth) && js.contains("end") &&
                      get_v2(js["end"], s.end) && js.contains("width") && get_num(js["width"], s.width);
          if (!good) {
            sink.add(Kind::Format, me,
                     P.name + ": slit " + std::to_string(k) + " lacks partner/mouth/end/width or has non-finite values");
          } else {
            P.slits.push_back(s);
          }
        }
      }
    }
    D.pieces.push_back(std::move(P));
  }

  // ids, steps, pivots, roots
  std::map<int, int> step_owner;
  for (Piece& P : D.pieces) {
    if (P.id_ok) {
      auto [it, fresh] = D.by_id.emplace(P.id, P.index);
      if (!fresh) sink.add(Kind::Format, {P.id}, "id " + std::to_string(P.id) + " is used by more than one piece");
    }
    if (P.step_ok) {
      auto [it, fresh] = step_owner.emplace(P.step, P.index);
      if (!fresh) {
        const Piece& other = D.pieces[static_cast<std::size_t>(it->second)];
        sink.add(Kind::Format, {P.id, other.id},
                 P.name + " and " + other.name + " share step " + std::to_string(P.step) +
                     " (the assembly order is ambiguous)");
      }
    }
  }
  int roots = 0;
  int min_step = std::numeric_limits<int>::max();
  for (const Piece& P : D.pieces)
    if (P.step_ok) min_step = std::min(min_step, P.step);
  std::vector<std::string> root_names;
  for (Piece& P : D.pieces) {
    if (!P.pivot_ok) continue;
    if (!P.pivot) {
      ++roots;
      root_names.push_back(P.name);
      if (P.step_ok && P.step != 1)
        sink.add(Kind::Format, {P.id}, P.name + " has no pivot but is at step " + std::to_string(P.step) + ", not 1");
      if (P.dir) notes.push_back(P.name + " (first piece) has a direction; it is not used");
      continue;
    }
    if (*P.pivot == P.id) {
      sink.add(Kind::Format, {P.id}, P.name + " is its own pivot");
      continue;
    }
    auto it = D.by_id.find(*P.pivot);
    if (it == D.by_id.end()) {
      sink.add(Kind::Format, {P.id}, P.name + ": pivot " + std::to_string(*P.pivot) + " does not exist");
      continue;
    }
    const Piece& pv = D.pieces[static_cast<std::size_t>(it->second)];
    if (P.step_ok && pv.step_ok && pv.step >= P.step)
      sink.add(Kind::Format, {P.id, pv.id},
               P.name + " (step " + std::to_string(P.step) + ") pivots on " + pv.name + " at a later or equal step " +
                   std::to_string(pv.step));
    if (!P.dir && P.dir_ok)
      sink.add(Kind::Format, {P.id}, P.name + " has a pivot but no insertion direction");
  }
  if (roots == 0) {
    sink.add(Kind::Format, {}, "no piece without pivot: there is no first piece");
  } else if (roots > 1) {
    std::string list;
    for (const std::string& r : root_names) list += (list.empty() ? "" : ", ") + r;
    sink.add(Kind::Format, {}, std::to_string(roots) + " pieces without pivot (" + list +
                                   "): several separate sculptures, not one assembly");
  }
  if (min_step != std::numeric_limits<int>::max() && min_step != 1)
    sink.add(Kind::Format, {}, "steps start at " + std::to_string(min_step) + ", not 1");

  // derived geometry and the assembly order
  const double h = 0.5 * D.thickness;
  for (Piece& P : D.pieces) {
    if (!P.usable()) continue;
    for (const auto& r : P.rings) {
      for (std::size_t k = 0, m = r.size(); k < m; ++k) {
        P.edges.push_back({r[k], r[(k + 1) % m]});
        P.lo2 = {std::min(P.lo2.x, r[k].x), std::min(P.lo2.y, r[k].y)};
        P.hi2 = {std::max(P.hi2.x, r[k].x), std::max(P.hi2.y, r[k].y)};
      }
      P.area += signed_area(r);
    }
    V3 lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
    for (const auto& r : P.rings)
      for (const V2& p : r) {
        V3 X = P.o + P.u * p.x + P.v * p.y;
        lo = {std::min(lo.x, X.x), std::min(lo.y, X.y), std::min(lo.z, X.z)};
        hi = {std::max(hi.x, X.x), std::max(hi.y, X.y), std::max(hi.z, X.z)};
      }
    V3 e{h * std::fabs(P.n.x) + 1e-9, h * std::fabs(P.n.y) + 1e-9, h * std::fabs(P.n.z) + 1e-9};
    P.lo3 = lo - e;
    P.hi3 = hi + e;
    if (P.dir) P.D3 = P.u * P.dir->x + P.v * P.dir->y;
  }
  for (Piece& P : D.pieces)
    if (P.usable() && P.step_ok && P.id_ok) D.order.push_back(P.index);
  std::stable_sort(D.order.begin(), D.order.end(), [&](int a, int b) {
    return D.pieces[static_cast<std::size_t>(a)].step < D.pieces[static_cast<std::size_t>(b)].step;
  });
  for (std::size_t k = 0; k < D.order.size(); ++k) D.pieces[static_cast<std::size_t>(D.order[k])].pos = static_cast<int>(k);
}

// ---------------------------------------------------------------------------------------------
// 2D polygon helpers

/// Even-odd point-in-material over all rings.
bool in_material(const Piece& P, V2 q) {
  bool in = false;
  for (const auto& e : P.edges) {
    const V2 &a = e[0], &b = e[1];
    if ((a.y > q.y) != (b.y > q.y)) {
      double x = a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y);
      if (x > q.x) in = !in;
    }
  }
  return in;
}

bool in_ring(const std::vector<V2>& r, V2 q) {
  bool in = false;
  for (std::size_t i = 0, n = r.size(); i < n; ++i) {
    const V2 &a = r[i], &b = r[(i + 1) % n];
    if ((a.y > q.y) != (b.y > q.y)) {
      double x = a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y);
      if (x > q.x) in = !in;
    }
  }
  return in;
}

double seg_dist(V2 p, V2 a, V2 b) {
  V2 ab = b - a;
  double L = dot(ab, ab);
  double t = L > 0 ? std::clamp(dot(p - a, ab) / L, 0.0, 1.0) : 0.0;
  return norm(p - (a + ab * t));
}

double dist_to_contour(const Piece& P, V2 q) {
  double d = kInf;
  for (const auto& e : P.edges) d = std::min(d, seg_dist(q, e[0], e[1]));
  return d;
}

// ---------------------------------------------------------------------------------------------
// check 2: one connected part

using K = CGAL::Exact_predicates_inexact_constructions_kernel;

void check_topology(const Piece& P, Sink& sink) {
  std::vector<int> me{P.id};
  const auto& outline = P.rings[0];
  double a0 = signed_area(outline);
  if (std::fabs(a0) < 1e-9) {
    sink.add(Kind::NotConnected, me, P.name + ": outline has zero area");
    return;
  }
  if (a0 < 0) sink.add(Kind::Format, me, P.name + ": outline is clockwise (must be counter-clockwise)");
  for (std::size_t h = 1; h < P.rings.size(); ++h)
    if (signed_area(P.rings[h]) > 0)
      sink.add(Kind::Format, me, P.name + ": hole " + std::to_string(h - 1) + " is counter-clockwise (must be clockwise)");

  // all edges, bucketed in a uniform grid; exact segment intersection predicates
  struct E {
    int ring, idx;
    V2 a, b;
  };
  std::vector<E> edges;
  for (std::size_t r = 0; r < P.rings.size(); ++r) {
    const auto& ring = P.rings[r];
    for (std::size_t k = 0, n = ring.size(); k < n; ++k)
      edges.push_back({static_cast<int>(r), static_cast<int>(k), ring[k], ring[(k + 1) % n]});
  }
  const std::size_t ne = edges.size();
  int g = std::clamp(static_cast<int>(std::sqrt(static_cast<double>(ne))), 1, 512);
  double w = std::max(P.hi2.x - P.lo2.x, 1e-9), hgt = std::max(P.hi2.y - P.lo2.y, 1e-9);
  auto cx = [&](double x) { return std::clamp(static_cast<int>((x - P.lo2.x) / w * g), 0, g - 1); };
  auto cy = [&](double y) { return std::clamp(static_cast<int>((y - P.lo2.y) / hgt * g), 0, g - 1); };
  std::vector<std::vector<int>> cells(static_cast<std::size_t>(g * g));
  for (std::size_t i = 0; i < ne; ++i) {
    const E& e = edges[i];
    int x0 = cx(std::min(e.a.x, e.b.x)), x1 = cx(std::max(e.a.x, e.b.x));
    int y0 = cy(std::min(e.a.y, e.b.y)), y1 = cy(std::max(e.a.y, e.b.y));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) cells[static_cast<std::size_t>(y * g + x)].push_back(static_cast<int>(i));
  }
  // ring pairs found intersecting: key (min ring, max ring)
  std::map<std::pair<int, int>, V2> hits;
  for (int y = 0; y < g; ++y)
    for (int x = 0; x < g; ++x) {
      const auto& c = cells[static_cast<std::size_t>(y * g + x)];
      for (std::size_t i = 0; i < c.size(); ++i)
        for (std::size_t j = i + 1; j < c.size(); ++j) {
          const E& e1 = edges[static_cast<std::size_t>(c[i])];
          const E& e2 = edges[static_cast<std::size_t>(c[j])];
          // test each pair once: in the cell of the lower corner of the boxes' intersection
          double ox = std::max(std::min(e1.a.x, e1.b.x), std::min(e2.a.x, e2.b.x));
          double oy = std::max(std::min(e1.a.y, e1.b.y), std::min(e2.a.y, e2.b.y));
          if (ox > std::min(std::max(e1.a.x, e1.b.x), std::max(e2.a.x, e2.b.x)) ||
              oy > std::min(std::max(e1.a.y, e1.b.y), std::max(e2.a.y, e2.b.y)))
            continue;  // boxes disjoint
          if (cx(ox) != x || cy(oy) != y) continue;
          std::pair<int, int> key{std::min(e1.ring, e2.ring), std::max(e1.ring, e2.ring)};
          if (hits.count(key)) continue;
          K::Point_2 a1(e1.a.x, e1.a.y), b1(e1.b.x, e1.b.y), a2(e2.a.x, e2.a.y), b2(e2.b.x, e2.b.y);
          bool bad = false;
          if (e1.ring == e2.ring) {
            int n = static_cast<int>(P.rings[static_cast<std::size_t>(e1.ring)].size());
            bool next = (e1.idx + 1) % n == e2.idx, prev = (e2.idx + 1) % n == e1.idx;
            if (next || prev) {
              // adjacent edges share a vertex: bad only if they fold back onto each other
              K::Point_2 sh = next ? b1 : a1, p1 = next ? a1 : b1, p2 = next ? b2 : a2;
              bool fold = CGAL::orientation(p1, sh, p2) == CGAL::COLLINEAR &&
                          (p1.x() - sh.x()) * (p2.x() - sh.x()) + (p1.y() - sh.y()) * (p2.y() - sh.y()) > 0;
              if (next && prev) fold = true;  // a 2-edge ring cannot happen (>= 3 points), be safe
              bad = fold;
            } else {
              bad = CGAL::do_intersect(K::Segment_2(a1, b1), K::Segment_2(a2, b2));
            }
          } else {
            bad = CGAL::do_intersect(K::Segment_2(a1, b1), K::Segment_2(a2, b2));
          }
          if (bad) hits[key] = {ox, oy};
        }
    }
  for (const auto& [key, where] : hits) {
    auto [r1, r2] = key;
    if (r1 == 0 && r2 == 0)
      sink.add(Kind::NotConnected, me, P.name + ": outline self-intersects or touches itself near " + pt(where));
    else if (r1 == r2)
      sink.add(Kind::NotConnected, me,
               P.name + ": hole " + std::to_string(r1 - 1) + " self-intersects near " + pt(where));
    else if (r1 == 0)
      sink.add(Kind::NotConnected, me,
               P.name + ": hole " + std::to_string(r2 - 1) + " touches or crosses the outline near " + pt(where));
    else
      sink.add(Kind::NotConnected, me,
               P.name + ": holes " + std::to_string(r1 - 1) + " and " + std::to_string(r2 - 1) +
                   " touch or overlap near " + pt(where));
  }
  // containment: holes strictly inside the outline and not inside each other
  for (std::size_t h = 1; h < P.rings.size(); ++h) {
    if (hits.count({0, static_cast<int>(h)})) continue;
    if (!in_ring(outline, P.rings[h][0]))
      sink.add(Kind::NotConnected, me, P.name + ": hole " + std::to_string(h - 1) + " lies outside the outline");
    for (std::size_t k = 1; k < P.rings.size(); ++k) {
      if (k == h || hits.count({std::min<int>(static_cast<int>(h), static_cast<int>(k)),
                                std::max<int>(static_cast<int>(h), static_cast<int>(k))}))
        continue;
      if (in_ring(P.rings[k], P.rings[h][0]))
        sink.add(Kind::NotConnected, me,
                 P.name + ": hole " + std::to_string(h - 1) + " lies inside hole " + std::to_string(k - 1) +
                     " (an island: the piece is in two parts)");
    }
  }
}

// ---------------------------------------------------------------------------------------------
// pair geometry

struct PairAxes {
  V3 l, mA, mB, p0;
  double c = 0, s = 0;
};

/// Axes of the crossing of two non-parallel planes; false if (nearly) parallel.
bool pair_axes(const Piece& A, const Piece& B, PairAxes& ax) {
  V3 cr = cross(A.n, B.n);
  double s = norm(cr);
  if (s < kParallelSin) return false;
  ax.s = s;
  ax.c = dot(A.n, B.n);
  ax.l = cr * (1 / s);
  ax.mA = cross(A.n, ax.l);
  ax.mB = cross(B.n, ax.l);
  double d1 = dot(A.n, A.o), d2 = dot(B.n, B.o);
  ax.p0 = (A.n * (d1 - d2 * ax.c) + B.n * (d2 - d1 * ax.c)) * (1 / (s * s));
  return true;
}

enum class LineMode { Static, SweepAlong, SweepOblique };

/// A piece seen on lines parallel to L: edges in (r, z) coordinates (z common to both pieces).
struct LineSource {
  std::vector<EdgeRZ> near;
  LineMode mode = LineMode::Static;
  bool toward_minus = false;  // SweepAlong: the sweep of [a,b] is (-inf, b] (else [a, inf))
  double k = 0;               // SweepOblique: z shift per unit r along the ray (d_par / d_perp)
  int sigma = 1;              // SweepOblique: the ray goes towards sigma * r
  double Rref = 0;
  Ivs far0;  // SweepOblique: projections of the edges beyond the sampled range, onto r = Rref

  void build(const Piece& P, V2 er, V2 ez, double z0, double Rlo, double Rhi) {
    near.clear();
    far0.clear();
    Rref = sigma > 0 ? Rhi : Rlo;
    for (const auto& e : P.edges) {
      double r1 = dot(er, e[0]), z1 = z0 + dot(ez, e[0]);
      double r2 = dot(er, e[1]), z2 = z0 + dot(ez, e[1]);
      double rmin = std::min(r1, r2), rmax = std::max(r1, r2);
      if (mode == LineMode::SweepOblique) {
        bool far = sigma > 0 ? rmin > Rhi : rmax < Rlo;
        if (far) {
          double p1 = z1 - (r1 - Rref) * k, p2 = z2 - (r2 - Rref) * k;
          far0.push_back({std::min(p1, p2), std::max(p1, p2)});
          continue;
        }
        bool behind = sigma > 0 ? rmax < Rlo : rmin > Rhi;
        if (behind) continue;
      } else if (rmax < Rlo || rmin > Rhi) {
        continue;
      }
      near.push_back({r1, z1, r2, z2});
    }
    merge_ivs(far0);
  }

  void eval(double R, std::vector<double>& tmp, Ivs& out) const {
    if (mode == LineMode::Static) {
      scan_line(near, R, tmp, out);
      return;
    }
    if (mode == LineMode::SweepAlong) {
      scan_line(near, R, tmp, out);
      if (!out.empty()) {
        Iv iv = toward_minus ? Iv{-kInf, out.back().second} : Iv{out.front().first, kInf};
        out.assign(1, iv);
      }
      return;
    }
    out.clear();
    for (const EdgeRZ& e : near) {
      double f1 = sigma * (e.r1 - R), f2 = sigma * (e.r2 - R);
      if (f1 < 0 && f2 < 0) continue;
      double ra = e.r1, za = e.z1, rb = e.r2, zb = e.z2;
      if (f1 < 0 || f2 < 0) {
        double t = (R - e.r1) / (e.r2 - e.r1);
        double zc = e.z1 + t * (e.z2 - e.z1);
        if (f1 < 0) { ra = R; za = zc; } else { rb = R; zb = zc; }
      }
      double p1 = za - (ra - R) * k, p2 = zb - (rb - R) * k;
      out.push_back({std::min(p1, p2), std::max(p1, p2)});
    }
    double shift = (R - Rref) * k;
    for (const Iv& iv : far0) out.push_back({iv.first + shift, iv.second + shift});
    merge_ivs(out);
  }
};

/// Sample lines of the cross-section { |w_A| <= hq, |w_B| <= hq } of the two slabs.
/// A point (a, b) of the cross-section (a = w_A, b = offset along m_A) is on A's line
/// r_A = rA0 + b and on B's line r_B = rB0 + a*s + b*c.
struct Samples {
  std::vector<double> RA, RB;
  std::vector<std::pair<int, int>> pairs;
};

std::vector<double> grid_points(double lo, double hi, double spacing, int max_n) {
  std::vector<double> g;
  if (hi - lo < 1e-12) {
    g.push_back(0.5 * (lo + hi));
    return g;
  }
  int n = std::clamp(static_cast<int>(std::ceil((hi - lo) / spacing)), 1, max_n);
  for (int i = 0; i <= n; ++i) g.push_back(lo + (hi - lo) * i / n);
  return g;
}

void add_events(std::vector<double>& g, const std::vector<double>& ev, double lo, double hi, std::size_t cap) {
  std::vector<double> in;
  for (double e : ev)
    for (double d : {-1e-4, 1e-4})
      if (e + d > lo && e + d < hi) in.push_back(e + d);
  std::sort(in.begin(), in.end());
  in.erase(std::unique(in.begin(), in.end()), in.end());
  if (in.size() > cap) {
    std::vector<double> sub;
    for (std::size_t i = 0; i < cap; ++i) sub.push_back(in[i * in.size() / cap]);
    in.swap(sub);
  }
  g.insert(g.end(), in.begin(), in.end());
}

void make_samples(double c, double s, double hq, double rA0, double rB0, double bclip_lo, double bclip_hi,
                  double rclip_lo, double rclip_hi, const std::vector<double>& evA, const std::vector<double>& evB,
                  double spacing, int max_grid, Samples& S) {
  S.RA.clear();
  S.RB.clear();
  S.pairs.clear();
  double bx = hq * (1 + std::fabs(c)) / s;
  double blo = std::max(-bx, bclip_lo), bhi = std::min(bx, bclip_hi);
  if (blo > bhi) return;
  double rq_lo = kInf, rq_hi = -kInf;
  for (double sa : {-1.0, 1.0})
    for (double sw : {-1.0, 1.0}) {
      double a = sa * hq, b = (a * c - sw * hq) / s, r = rB0 + a * s + b * c;
      rq_lo = std::min(rq_lo, r);
      rq_hi = std::max(rq_hi, r);
    }
  double rlo = std::max(rq_lo, rclip_lo), rhi = std::min(rq_hi, rclip_hi);
  if (rlo > rhi) return;

  std::vector<double> bg = grid_points(blo, bhi, spacing, max_grid);
  std::vector<double> evAb;
  for (double e : evA) evAb.push_back(e - rA0);
  add_events(bg, evAb, blo, bhi, 48);
  std::vector<double> rg = grid_points(rlo, rhi, spacing, max_grid);
  add_events(rg, evB, rlo, rhi, 48);
  std::sort(rg.begin(), rg.end());
  S.RB = rg;
  auto pushA = [&](double b) {
    S.RA.push_back(rA0 + b);
    return static_cast<int>(S.RA.size() - 1);
  };
  auto pushB = [&](double r) {
    S.RB.push_back(r);
    return static_cast<int>(S.RB.size() - 1);
  };
  // A lines of the grid, with their whole valid range of B lines
  for (double b : bg) {
    double a_lo = -hq, a_hi = hq;
    if (std::fabs(c) > 1e-12) {
      double x1 = (b * s - hq) / c, x2 = (b * s + hq) / c;
      if (x1 > x2) std::swap(x1, x2);
      a_lo = std::max(a_lo, x1);
      a_hi = std::min(a_hi, x2);
    } else if (std::fabs(b * s) > hq * (1 + 1e-12)) {
      continue;
    }
    a_lo = std::max(a_lo, (rlo - rB0 - b * c) / s);
    a_hi = std::min(a_hi, (rhi - rB0 - b * c) / s);
    if (a_lo > a_hi) {
      if (a_lo - a_hi > 1e-9) continue;
      a_hi = a_lo;
    }
    int ia = pushA(b);
    double r1 = rB0 + a_lo * s + b * c, r2 = rB0 + a_hi * s + b * c;
    S.pairs.push_back({ia, pushB(r1)});
    if (a_hi > a_lo) S.pairs.push_back({ia, pushB(r2)});
    auto it = std::upper_bound(rg.begin(), rg.end(), r1);
    for (; it != rg.end() && *it < r2; ++it) S.pairs.push_back({ia, static_cast<int>(it - rg.begin())});
  }
  // B lines of the grid, at both ends of their valid range of A lines
  for (std::size_t j = 0; j < rg.size(); ++j) {
    double r = rg[j];
    double lo = c * (r - rB0) - hq * s, hi = c * (r - rB0) + hq * s;
    if (std::fabs(c) > 1e-12) {
      double x1 = (r - rB0 - hq * s) / c, x2 = (r - rB0 + hq * s) / c;
      if (x1 > x2) std::swap(x1, x2);
      lo = std::max(lo, x1);
      hi = std::min(hi, x2);
    } else if (std::fabs(r - rB0) > hq * s * (1 + 1e-12)) {
      continue;
    }
    lo = std::max(lo, blo);
    hi = std::min(hi, bhi);
    if (lo > hi) {
      if (lo - hi > 1e-9) continue;
      hi = lo;
    }
    S.pairs.push_back({pushA(lo), static_cast<int>(j)});
    if (hi > lo) S.pairs.push_back({pushA(hi), static_cast<int>(j)});
  }
}

struct Scratch {
  LineSource la, lb;
  Samples samples;
  std::vector<Ivs> ia, ib;
  std::vector<double> tmp;
  Ivs iv;
};

/// Collision of A's board (swept along A's direction if `sweep`) with B's board.
struct PairHit {
  bool hit = false;
  double overlap = 0;  // longest overlap found along a line (mm)
  V3 where;
  bool parallel = false;
};

void piece_r_range(const Piece& P, V2 er, double& lo, double& hi) {
  lo = kInf;
  hi = -kInf;
  for (const auto& e : P.edges) {
    double r = dot(er, e[0]);
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
}

void piece_events(const Piece& P, V2 er, double lo, double hi, std::vector<double>& ev) {
  ev.clear();
  for (const auto& e : P.edges) {
    double r = dot(er, e[0]);
    if (r >= lo - 1e-3 && r <= hi + 1e-3) ev.push_back(r);
  }
}

PairHit collide_nonparallel(const Piece& A, const Piece& B, const PairAxes& ax, bool sweep, double h, double tol,
                            Scratch& S, std::size_t& lines) {
  PairHit res;
  double hq = std::max(h - tol, 0.25 * h);
  V2 erA{dot(ax.mA, A.u), dot(ax.mA, A.v)}, ezA{dot(ax.l, A.u), dot(ax.l, A.v)};
  V2 erB{dot(ax.mB, B.u), dot(ax.mB, B.v)}, ezB{dot(ax.l, B.u), dot(ax.l, B.v)};
  double zA0 = dot(ax.l, A.o), zB0 = dot(ax.l, B.o);
  double rA0 = dot(ax.mA, ax.p0 - A.o), rB0 = dot(ax.mB, ax.p0 - B.o);

  double rAmin, rAmax, rBmin, rBmax;
  piece_r_range(A, erA, rAmin, rAmax);
  piece_r_range(B, erB, rBmin, rBmax);
  LineMode mode = LineMode::Static;
  double dperp = 0, dpar = 0;
  double sa_lo = rAmin, sa_hi = rAmax;  // r range of A's (swept) region
  if (sweep && A.dir) {
    dperp = dot(ax.mA, A.D3);
    dpar = dot(ax.l, A.D3);
    if (std::fabs(dperp) < 1e-9) {
      mode = LineMode::SweepAlong;
    } else {
      mode = LineMode::SweepOblique;
      if (dperp > 0) sa_lo = -kInf; else sa_hi = kInf;
    }
  }
  std::vector<double> evA, evB;
  double bx = hq * (1 + std::fabs(ax.c)) / ax.s;
  piece_events(A, erA, rA0 - bx, rA0 + bx, evA);
  piece_events(B, erB, rB0 - bx, rB0 + bx, evB);  // |r_B - rB0| <= bx over the cross-section
  int max_grid = 400;
  make_samples(ax.c, ax.s, hq, rA0, rB0, sa_lo - rA0, sa_hi - rA0, rBmin, rBmax, evA, evB, kLineSpacing, max_grid,
               S.samples);
  const Samples& sm = S.samples;
  if (sm.pairs.empty()) return res;
  double Rlo = kInf, Rhi = -kInf;
  for (double r : sm.RA) { Rlo = std::min(Rlo, r); Rhi = std::max(Rhi, r); }
  S.la.mode = mode;
  S.la.toward_minus = dpar > 0;
  S.la.sigma = dperp > 0 ? 1 : -1;
  S.la.k = mode == LineMode::SweepOblique ? dpar / dperp : 0;
  S.la.build(A, erA, ezA, zA0, Rlo, Rhi);
  double Qlo = kInf, Qhi = -kInf;
  for (double r : sm.RB) { Qlo = std::min(Qlo, r); Qhi = std::max(Qhi, r); }
  S.lb.mode = LineMode::Static;
  S.lb.build(B, erB, ezB, zB0, Qlo, Qhi);
  S.ia.resize(sm.RA.size());
  S.ib.resize(sm.RB.size());
  for (std::size_t i = 0; i < sm.RA.size(); ++i) S.la.eval(sm.RA[i], S.tmp, S.ia[i]);
  for (std::size_t i = 0; i < sm.RB.size(); ++i) S.lb.eval(sm.RB[i], S.tmp, S.ib[i]);
  lines += sm.RA.size() + sm.RB.size();
  double best = -kInf, best_z = 0;
  int best_p = -1;
  for (std::size_t p = 0; p < sm.pairs.size(); ++p) {
    const auto& [i, j] = sm.pairs[p];
    const Ivs& a = S.ia[static_cast<std::size_t>(i)];
    const Ivs& b = S.ib[static_cast<std::size_t>(j)];
    if (a.empty() || b.empty()) continue;
    double where = 0;
    double ov = max_overlap(a, b, where);
    if (ov > best) {
      best = ov;
      best_z = where;
      best_p = static_cast<int>(p);
    }
  }
  if (best_p >= 0 && best > tol) {
    res.hit = true;
    res.overlap = best;
    const auto& [i, j] = sm.pairs[static_cast<std::size_t>(best_p)];
    double b = sm.RA[static_cast<std::size_t>(i)] - rA0;
    double a = (sm.RB[static_cast<std::size_t>(j)] - rB0 - b * ax.c) / ax.s;
    res.where = ax.p0 + A.n * a + ax.mA * b + ax.l * (best_z - dot(ax.l, ax.p0));
  }
  return res;
}

/// Parallel (or nearly parallel) boards: slab overlap, then a 2D test on lines parallel to D.
PairHit collide_parallel(const Piece& A, const Piece& B, bool sweep, double h, double tol, std::size_t& lines) {
  PairHit res;
  res.parallel = true;
  // B's contour in A's frame, and its offsets from A's mid-plane
  double wmin = kInf, wmax = -kInf;
  std::vector<std::array<V2, 2>> be;
  be.reserve(B.edges.size());
  auto to_a = [&](V2 p, double& w) {
    V3 X = B.o + B.u * p.x + B.v * p.y - A.o;
    w = dot(A.n, X);
    return V2{dot(A.u, X), dot(A.v, X)};
  };
  for (const auto& e : B.edges) {
    double w1, w2;
    V2 p = to_a(e[0], w1), q = to_a(e[1], w2);
    wmin = std::min(wmin, w1);
    wmax = std::max(wmax, w1);
    be.push_back({p, q});
  }
  double wov = std::min(h, wmax + h) - std::max(-h, wmin - h);
  if (wov <= tol) return res;
  V2 D = (sweep && A.dir) ? *A.dir : V2{1, 0};
  V2 Dp{-D.y, D.x};
  struct E {
    double c1, a1, c2, a2;
  };
  std::vector<E> ea, eb;
  double ca_lo = kInf, ca_hi = -kInf, cb_lo = kInf, cb_hi = -kInf;
  for (const auto& e : A.edges) {
    E x{dot(Dp, e[0]), dot(D, e[0]), dot(Dp, e[1]), dot(D, e[1])};
    ca_lo = std::min(ca_lo, x.c1);
    ca_hi = std::max(ca_hi, x.c1);
    ea.push_back(x);
  }
  for (const auto& e : be) {
    E x{dot(Dp, e[0]), dot(D, e[0]), dot(Dp, e[1]), dot(D, e[1])};
    cb_lo = std::min(cb_lo, x.c1);
    cb_hi = std::max(cb_hi, x.c1);
    eb.push_back(x);
  }
  double lo = std::max(ca_lo, cb_lo), hi = std::min(ca_hi, cb_hi);
  if (hi - lo <= tol) return res;
  const double e3 = 0.5 * tol;
  std::vector<double> centers = grid_points(lo + e3, hi - e3, kLineSpacing, 4000);
  std::vector<double> ev;
  for (const E& x : ea) ev.push_back(x.c1);
  for (const E& x : eb) ev.push_back(x.c1);
  add_events(centers, ev, lo + e3, hi - e3, 2000);
  std::vector<double> cs;
  for (double c : centers) {
    cs.push_back(c - e3);
    cs.push_back(c);
    cs.push_back(c + e3);
  }
  std::sort(cs.begin(), cs.end());
  cs.erase(std::unique(cs.begin(), cs.end()), cs.end());
  std::vector<std::vector<double>> xa(cs.size()), xb(cs.size());
  auto fill = [&](const std::vector<E>& es, std::vector<std::vector<double>>& xs) {
    for (const E& x : es) {
      double c1 = x.c1, a1 = x.a1, c2 = x.c2, a2 = x.a2;
      if (c1 == c2) continue;
      if (c1 > c2) { std::swap(c1, c2); std::swap(a1, a2); }
      // crossing iff c1 <= C < c2 (same half-open rule as scan_line)
      auto b = std::lower_bound(cs.begin(), cs.end(), c1), en = std::lower_bound(cs.begin(), cs.end(), c2);
      for (auto it = b; it != en; ++it) {
        double t = (*it - c1) / (c2 - c1);
        xs[static_cast<std::size_t>(it - cs.begin())].push_back(a1 + t * (a2 - a1));
      }
    }
  };
  fill(ea, xa);
  fill(eb, xb);
  lines += 2 * cs.size();
  std::vector<double> ovl(cs.size(), -kInf), wh(cs.size(), 0);
  Ivs ia, ib;
  for (std::size_t i = 0; i < cs.size(); ++i) {
    auto& a = xa[i];
    auto& b = xb[i];
    if (a.size() < 2 || b.size() < 2) continue;
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    ia.clear();
    ib.clear();
    for (std::size_t k = 0; k + 1 < a.size(); k += 2) ia.push_back({a[k], a[k + 1]});
    for (std::size_t k = 0; k + 1 < b.size(); k += 2) ib.push_back({b[k], b[k + 1]});
    if (sweep && A.dir) ia.assign(1, {-kInf, ia.back().second});
    ovl[i] = max_overlap(ia, ib, wh[i]);
  }
  auto at = [&](double c) {
    auto it = std::lower_bound(cs.begin(), cs.end(), c);
    return static_cast<std::size_t>(it - cs.begin());
  };
  double best = -kInf;
  V2 best_p;
  for (double c : centers) {
    std::size_t i0 = at(c - e3), i1 = at(c), i2 = at(c + e3);
    double m = std::min({ovl[i0], ovl[i1], ovl[i2]});
    if (m > best) {
      best = m;
      best_p = Dp * c + D * wh[i1];
    }
  }
  if (best > tol) {
    res.hit = true;
    res.overlap = best;
    res.where = A.o + A.u * best_p.x + A.v * best_p.y;
  }
  return res;
}

PairHit collide(const Piece& A, const Piece& B, bool sweep, double h, double tol, Scratch& S, std::size_t& lines) {
  PairAxes ax;
  if (!pair_axes(A, B, ax)) return collide_parallel(A, B, sweep, h, tol, lines);
  return collide_nonparallel(A, B, ax, sweep, h, tol, S, lines);
}

/// Can A, sliding from far away along +D to its place, meet B at all? (bounding boxes)
bool sweep_boxes_meet(const Piece& A, const Piece& B, bool sweep) {
  V3 lo = A.lo3 - B.hi3, hi = A.hi3 - B.lo3;  // A - B: lambda*D must fall in here
  double t0 = 0, t1 = sweep ? kInf : 0;
  const double d[3] = {A.D3.x, A.D3.y, A.D3.z};
  const double l[3] = {lo.x, lo.y, lo.z}, u[3] = {hi.x, hi.y, hi.z};
  for (int i = 0; i < 3; ++i) {
    double di = sweep ? d[i] : 0;
    if (std::fabs(di) < 1e-15) {
      if (l[i] > 0 || u[i] < 0) return false;
      continue;
    }
    double a = l[i] / di, b = u[i] / di;
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// check 4: joint contact and length

struct Contact {
  bool touching = false;
  double length = 0;  // longest contact along L (mm)
  double z_lo = 0, z_hi = 0;
};

Contact joint_contact(const Piece& A, const Piece& B, const PairAxes& ax, double h, double delta, Scratch& S,
                      std::size_t& lines) {
  Contact res;
  double he = h + delta;
  V2 erA{dot(ax.mA, A.u), dot(ax.mA, A.v)}, ezA{dot(ax.l, A.u), dot(ax.l, A.v)};
  V2 erB{dot(ax.mB, B.u), dot(ax.mB, B.v)}, ezB{dot(ax.l, B.u), dot(ax.l, B.v)};
  double zA0 = dot(ax.l, A.o), zB0 = dot(ax.l, B.o);
  double rA0 = dot(ax.mA, ax.p0 - A.o), rB0 = dot(ax.mB, ax.p0 - B.o);
  double rAmin, rAmax, rBmin, rBmax;
  piece_r_range(A, erA, rAmin, rAmax);
  piece_r_range(B, erB, rBmin, rBmax);
  std::vector<double> evA, evB;
  double bx = he * (1 + std::fabs(ax.c)) / ax.s;
  piece_events(A, erA, rA0 - bx, rA0 + bx, evA);
  piece_events(B, erB, rB0 - bx, rB0 + bx, evB);
  make_samples(ax.c, ax.s, he, rA0, rB0, rAmin - rA0, rAmax - rA0, rBmin, rBmax, evA, evB, kLineSpacing, 400,
               S.samples);
  const Samples& sm = S.samples;
  if (sm.pairs.empty()) return res;
  double Rlo = kInf, Rhi = -kInf, Qlo = kInf, Qhi = -kInf;
  for (double r : sm.RA) { Rlo = std::min(Rlo, r); Rhi = std::max(Rhi, r); }
  for (double r : sm.RB) { Qlo = std::min(Qlo, r); Qhi = std::max(Qhi, r); }
  S.la.mode = LineMode::Static;
  S.la.build(A, erA, ezA, zA0, Rlo, Rhi);
  S.lb.mode = LineMode::Static;
  S.lb.build(B, erB, ezB, zB0, Qlo, Qhi);
  S.ia.resize(sm.RA.size());
  S.ib.resize(sm.RB.size());
  auto dilate = [&](Ivs& v) {
    for (Iv& x : v) { x.first -= 0.5 * delta; x.second += 0.5 * delta; }
    merge_ivs(v);
  };
  for (std::size_t i = 0; i < sm.RA.size(); ++i) { S.la.eval(sm.RA[i], S.tmp, S.ia[i]); dilate(S.ia[i]); }
  for (std::size_t i = 0; i < sm.RB.size(); ++i) { S.lb.eval(sm.RB[i], S.tmp, S.ib[i]); dilate(S.ib[i]); }
  lines += sm.RA.size() + sm.RB.size();
  Ivs all;
  for (const auto& [i, j] : sm.pairs) intersect_ivs(S.ia[static_cast<std::size_t>(i)], S.ib[static_cast<std::size_t>(j)], all);
  if (all.empty()) return res;
  merge_ivs(all);
  res.touching = true;
  for (const Iv& x : all) {
    double len = x.second - x.first - delta;
    if (len > res.length || res.length == 0) {
      res.length = std::max(0.0, len);
      res.z_lo = x.first + 0.5 * delta;
      res.z_hi = x.second - 0.5 * delta;
    }
  }
  return res;
}

const Piece* find_piece(const Design& D, int id) {
  auto it = D.by_id.find(id);
  if (it == D.by_id.end()) return nullptr;
  return &D.pieces[static_cast<std::size_t>(it->second)];
}

V3 to3(const Piece& P, V2 p) { return P.o + P.u * p.x + P.v * p.y; }

void check_joints(const Design& D, Sink& sink, Result& R, const Options& opt) {
  const double h = 0.5 * D.thickness;
  const double delta = opt.contact_tol + std::fabs(D.clearance);
  Scratch S;
  for (int idx : D.order) {
    const Piece& A = D.pieces[static_cast<std::size_t>(idx)];
    if (!A.pivot) continue;
    const Piece* Bp = find_piece(D, *A.pivot);
    if (!Bp || !Bp->usable()) continue;
    const Piece& B = *Bp;
    ++R.joints_checked;
    std::vector<int> ids{A.id, B.id};
    const Slit* sa = nullptr;
    const Slit* sb = nullptr;
    double best_end = kInf;
    for (const Slit& x : A.slits)
      if (x.partner == B.id) {
        if (!sa) sa = &x;
        for (const Slit& y : B.slits)
          if (y.partner == A.id) {
            double d = norm(to3(A, x.end) - to3(B, y.end));
            if (d < best_end) { best_end = d; sa = &x; sb = &y; }
          }
      }
    if (!sb)
      for (const Slit& y : B.slits)
        if (y.partner == A.id) { sb = &y; break; }
    if (!sa) sink.add(Kind::MissingSlit, ids, A.name + " has no slit towards its pivot " + B.name);
    if (!sb) sink.add(Kind::MissingSlit, ids, "pivot " + B.name + " has no slit towards " + A.name);
    if (sa && sb && best_end > opt.slit_end_tol)
      sink.add(Kind::SlitEndsApart, ids,
               "the slit ends of " + A.name + " and its pivot " + B.name + " are " + num(best_end) +
                   " mm apart (max " + num(opt.slit_end_tol, 2) + ")");
    PairAxes ax;
    if (!pair_axes(A, B, ax)) {
      sink.add(Kind::PivotNotTouching, ids, A.name + " is parallel to its pivot " + B.name + ": no crossing joint");
      continue;
    }
    Contact c = joint_contact(A, B, ax, h, delta, S, R.lines_evaluated);
    if (!c.touching) {
      sink.add(Kind::PivotNotTouching, ids,
               A.name + " does not touch its pivot " + B.name + " along their crossing line (no contact within " +
                   num(delta, 2) + " mm)");
      continue;
    }
    if (c.length < D.min_connection - opt.joint_tol) {
      std::string span;
      if (sa && sb)
        span = " (their slits span " + num(norm(to3(A, sa->mouth) - to3(B, sb->mouth)), 2) +
               " mm mouth to mouth; the rest is not in contact)";
      sink.add(Kind::JointTooShort, ids,
               "joint of " + A.name + " with its pivot " + B.name + ": the boards are in contact over " +
                   num(c.length, 2) + " mm along their crossing line, less than min_connection " +
                   num(D.min_connection, 2) + " mm" + span);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// check 6: slits

void check_slits(const Design& D, Sink& sink, const Options& opt) {
  for (const Piece& P : D.pieces) {
    if (!P.usable()) continue;
    for (std::size_t k = 0; k < P.slits.size(); ++k) {
      const Slit& s = P.slits[k];
      std::string nm = P.name + " slit " + std::to_string(k) + " (towards " + std::to_string(s.partner) + ")";
      const Piece* Q = find_piece(D, s.partner);
      std::vector<int> ids{P.id, s.partner};
      if (!Q || s.partner == P.id) {
        sink.add(Kind::BadSlit, ids, nm + ": partner is not another piece of the design");
        continue;
      }
      V2 axis = s.end - s.mouth;
      double len = norm(axis);
      if (len < 1e-9) {
        sink.add(Kind::BadSlit, ids, nm + ": mouth and end coincide");
        continue;
      }
      if (Q->usable()) {
        double sn = norm(cross(P.n, Q->n));
        if (sn < kParallelSin) {
          sink.add(Kind::BadSlit, ids, nm + ": partner is parallel to the piece");
        } else {
          double need = (D.thickness + D.clearance) / sn;
          if (s.width < need - 1e-6)
            sink.add(Kind::BadSlit, ids,
                     nm + ": width " + num(s.width, 4) + " < (thickness + clearance)/sin(angle) = " + num(need, 4));
        }
      } else if (s.width < D.thickness + D.clearance - 1e-6) {
        sink.add(Kind::BadSlit, ids, nm + ": width " + num(s.width, 4) + " < thickness + clearance");
      }
      // The mouth is where the slit's centre line leaves the contour as it was before the notch
      // was cut (the planner's walls may start further in, where that contour recedes). The cut
      // outline no longer holds that contour, so what is checked is that the notch does not go on
      // beyond the mouth: just outside it there must not be material on both sides of the slit.
      {
        V2 d = axis * (1 / len), sd{-d.y, d.x};
        double e = std::max(opt.mouth_tol, 0.05);
        // material along the lines just outside both notch walls, in (lateral, axial) coordinates
        std::vector<EdgeRZ> es;
        for (const auto& ed : P.edges)
          es.push_back({dot(ed[0] - s.mouth, sd), dot(ed[0] - s.mouth, d), dot(ed[1] - s.mouth, sd), dot(ed[1] - s.mouth, d)});
        std::vector<double> tmp;
        Ivs iv;
        double beyond = kInf;  // how far the material beside the notch goes on past the mouth (min of both sides)
        for (double sg : {1.0, -1.0}) {
          scan_line(es, sg * (0.5 * s.width + e), tmp, iv);
          double ext = 0;
          for (const Iv& x : iv)
            if (x.first <= -e && x.second >= -e) ext = -x.first;
          beyond = std::min(beyond, ext);
        }
        if (beyond > e)
          sink.add(Kind::BadSlit, ids,
                   nm + ": mouth " + pt(s.mouth) + " is not on the contour: the notch continues " + num(beyond, 2) +
                       " mm beyond it (material on both sides)");
        // a slit entirely outside the piece: a stale record
        bool touches = false;
        for (double f = 0; f <= 1.0001 && !touches; f += 0.05) touches = in_ring(P.rings[0], s.mouth + axis * f);
        if (!touches && dist_to_contour(P, s.mouth) > 0.5 * s.width + opt.mouth_tol &&
            dist_to_contour(P, s.end) > 0.5 * s.width + opt.mouth_tol) {
          sink.add(Kind::BadSlit, ids,
                   nm + ": lies entirely outside the piece (" + num(std::min(dist_to_contour(P, s.mouth), dist_to_contour(P, s.end)), 2) +
                       " mm from its contour): no notch is cut for it");
          continue;
        }
      }
      // the notch must actually be cut: no material inside the slit's rectangle
      V2 dir = axis * (1 / len), side{-dir.y, dir.x};
      bool cut = true;
      V2 bad;
      for (double f : {0.2, 0.5, 0.8})
        for (double l : {-0.3, 0.0, 0.3}) {
          V2 q = s.mouth + axis * f + side * (l * s.width);
          if (cut && in_material(P, q)) { cut = false; bad = q; }
        }
      if (!cut) sink.add(Kind::BadSlit, ids, nm + ": not cut into the outline (material at " + pt(bad) + ")");
    }
  }
}

// ---------------------------------------------------------------------------------------------
// check 3: collisions (threads over moving pieces)

void check_collisions(const Design& D, Sink& sink, Result& R, const Options& opt) {
  const double h = 0.5 * D.thickness;
  const double tol = opt.penetration_tol + std::max(0.0, -D.clearance);
  const std::size_t n = D.order.size();
  struct Out {
    std::vector<Failure> f;
    std::size_t pairs = 0, checked = 0, lines = 0;
  };
  std::vector<Out> outs(n);
  std::atomic<std::size_t> next{1};
  auto work = [&]() {
    Scratch S;
    for (;;) {
      std::size_t k = next.fetch_add(1);
      if (k >= n) break;
      const Piece& A = D.pieces[static_cast<std::size_t>(D.order[k])];
      Out& o = outs[k];
      bool sweep = A.dir.has_value() && A.pivot.has_value();
      for (std::size_t j = 0; j < k; ++j) {
        const Piece& B = D.pieces[static_cast<std::size_t>(D.order[j])];
        ++o.pairs;
        if (!sweep_boxes_meet(A, B, sweep)) continue;
        ++o.checked;
        PairHit hit = collide(A, B, sweep, h, tol, S, o.lines);
        if (!hit.hit) continue;
        PairHit fin = sweep ? collide(A, B, false, h, tol, S, o.lines) : hit;
        std::string msg = A.name + " (step " + std::to_string(A.step) + ") ";
        if (fin.hit)
          msg += "overlaps " + B.name + " (step " + std::to_string(B.step) + ") in the final assembly: " +
                 num(fin.overlap, 2) + " mm " + (fin.parallel ? "of overlap (parallel boards)" : "along their crossing line") +
                 " near " + pt(fin.where);
        else
          msg += "hits " + B.name + " (step " + std::to_string(B.step) + ") while sliding in along its direction: " +
                 num(hit.overlap, 2) + " mm " + (hit.parallel ? "of overlap (parallel boards)" : "along their crossing line") +
                 " near " + pt(hit.where);
        o.f.push_back({Kind::Collision, {A.id, B.id}, msg});
      }
    }
  };
  unsigned nt = opt.threads ? opt.threads : std::min(8u, std::max(1u, std::thread::hardware_concurrency()));
  if (n < 8) nt = 1;
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < nt; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  for (Out& o : outs) {
    for (Failure& f : o.f) sink.items.push_back(std::move(f));
    R.pairs_total += o.pairs;
    R.collisions_checked += o.checked;
    R.lines_evaluated += o.lines;
  }
}

// ---------------------------------------------------------------------------------------------
// check 5: inside the mesh

struct Mesh {
  std::vector<V3> v;
  std::vector<std::array<int, 3>> f;
};

bool read_off(const std::string& path, Mesh& M, std::string& err) {
  std::ifstream in(path);
  if (!in) {
    err = "cannot open";
    return false;
  }
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (line.find_first_not_of(" \t\r\n") == std::string::npos) continue;
    lines.push_back(line);
  }
  if (lines.empty()) {
    err = "empty file";
    return false;
  }
  std::istringstream hs(lines[0]);
  std::string head;
  hs >> head;
  if (head.size() < 3 || head.substr(head.size() - 3) != "OFF" || head.find("4") != std::string::npos ||
      head.find('n') == 0) {
    err = "not an OFF file (header '" + head + "')";
    return false;
  }
  std::size_t li = 0;
  long nv = -1, nf = -1;
  if (!(hs >> nv >> nf)) {
    li = 1;
    if (lines.size() < 2) { err = "no counts"; return false; }
    std::istringstream cs(lines[1]);
    if (!(cs >> nv >> nf)) { err = "bad counts line"; return false; }
  }
  if (nv < 0 || nf < 0 || lines.size() < li + 1 + static_cast<std::size_t>(nv) + static_cast<std::size_t>(nf)) {
    err = "truncated file or bad counts (binary OFF is not supported)";
    return false;
  }
  for (long i = 0; i < nv; ++i) {
    std::istringstream vs(lines[li + 1 + static_cast<std::size_t>(i)]);
    V3 p;
    if (!(vs >> p.x >> p.y >> p.z)) { err = "bad vertex line " + std::to_string(i); return false; }
    M.v.push_back(p);
  }
  for (long i = 0; i < nf; ++i) {
    std::istringstream fs(lines[li + 1 + static_cast<std::size_t>(nv + i)]);
    int k = 0;
    if (!(fs >> k) || k < 3) { err = "bad face line " + std::to_string(i); return false; }
    std::vector<int> idx(static_cast<std::size_t>(k));
    for (int& x : idx)
      if (!(fs >> x) || x < 0 || x >= nv) { err = "bad index in face " + std::to_string(i); return false; }
    for (int t = 1; t + 1 < k; ++t) M.f.push_back({idx[0], idx[static_cast<std::size_t>(t)], idx[static_cast<std::size_t>(t + 1)]});
  }
  return true;
}

bool read_stl(const std::string& path, Mesh& M, std::string& err) {
  std::ifstream in(path, std::ios::binary);
  if (!in) { err = "cannot open"; return false; }
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::map<std::array<double, 3>, int> ids;
  auto vid = [&](double x, double y, double z) {
    std::array<double, 3> key{x, y, z};
    auto [it, fresh] = ids.emplace(key, static_cast<int>(M.v.size()));
    if (fresh) M.v.push_back({x, y, z});
    return it->second;
  };
  bool binary = true;
  if (data.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, data.data() + 80, 4);
    binary = data.size() == 84 + 50ull * n;
  } else {
    binary = false;
  }
  if (binary) {
    std::uint32_t n = 0;
    std::memcpy(&n, data.data() + 80, 4);
    for (std::uint32_t i = 0; i < n; ++i) {
      const char* p = data.data() + 84 + 50ull * i + 12;
      std::array<int, 3> f{};
      for (int k = 0; k < 3; ++k) {
        float xyz[3];
        std::memcpy(xyz, p + 12 * k, 12);
        f[static_cast<std::size_t>(k)] = vid(xyz[0], xyz[1], xyz[2]);
      }
      M.f.push_back(f);
    }
    return true;
  }
  std::istringstream s(data);
  std::string tok;
  std::vector<int> cur;
  while (s >> tok) {
    if (tok == "vertex") {
      double x, y, z;
      if (!(s >> x >> y >> z)) { err = "bad vertex"; return false; }
      cur.push_back(vid(x, y, z));
    } else if (tok == "endfacet") {
      if (cur.size() == 3) M.f.push_back({cur[0], cur[1], cur[2]});
      cur.clear();
    }
  }
  if (M.f.empty()) { err = "no facets"; return false; }
  return true;
}

bool read_mesh(const std::string& path, Mesh& M, std::string& err) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if (ext == ".stl") return read_stl(path, M, err);
  return read_off(path, M, err);
}

using Tri = K::Triangle_3;
using TriIt = std::vector<Tri>::const_iterator;
using Prim = CGAL::AABB_triangle_primitive<K, TriIt>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Prim>>;

/// The mesh's cross-section with a piece's mid-plane, for exact inside tests on it by winding
/// number: each segment is oriented by its triangle's normal, and a point is inside where the
/// winding number is not zero. For a self-intersecting mesh (cow.off overlaps itself) that is
/// the union of the overlapping parts, as a solid modeller reads it; parity would call the
/// overlap "outside".
struct Slice {
  std::vector<std::array<V2, 2>> segs;  // oriented: material on the left of s[0] -> s[1] (or right, if the mesh faces inward)
  double tlo = 0, tspan = 1;
  int nb = 1;
  std::vector<std::vector<int>> bins;

  void build(const Mesh& M, const Piece& P) {
    segs.clear();
    std::vector<double> d(M.v.size());
    for (std::size_t i = 0; i < M.v.size(); ++i) d[i] = dot(P.n, M.v[i] - P.o);
    auto cut3 = [&](int i, int j) {  // canonical: same point for both triangles of an edge
      if (i > j) std::swap(i, j);
      double di = d[static_cast<std::size_t>(i)], dj = d[static_cast<std::size_t>(j)];
      double t = di / (di - dj);
      return M.v[static_cast<std::size_t>(i)] + (M.v[static_cast<std::size_t>(j)] - M.v[static_cast<std::size_t>(i)]) * t;
    };
    auto to2 = [&](V3 X) {
      X = X - P.o;
      return V2{dot(P.u, X), dot(P.v, X)};
    };
    for (const auto& f : M.f) {
      bool s0 = d[static_cast<std::size_t>(f[0])] >= 0, s1 = d[static_cast<std::size_t>(f[1])] >= 0,
           s2 = d[static_cast<std::size_t>(f[2])] >= 0;
      if (s0 == s1 && s1 == s2) continue;
      std::array<V3, 2> seg;
      int k = 0;
      if (s0 != s1) seg[static_cast<std::size_t>(k++)] = cut3(f[0], f[1]);
      if (s1 != s2) seg[static_cast<std::size_t>(k++)] = cut3(f[1], f[2]);
      if (s2 != s0 && k < 2) seg[static_cast<std::size_t>(k++)] = cut3(f[2], f[0]);
      const V3 &a = M.v[static_cast<std::size_t>(f[0])], &b = M.v[static_cast<std::size_t>(f[1])],
               &c = M.v[static_cast<std::size_t>(f[2])];
      const V3 normal = cross(b - a, c - a);
      // Material lies left of the segment when it runs along plane_normal x triangle_normal.
      if (dot(seg[1] - seg[0], cross(P.n, normal)) < 0) std::swap(seg[0], seg[1]);
      segs.push_back({to2(seg[0]), to2(seg[1])});
    }
    double lo = kInf, hi = -kInf;
    for (const auto& s : segs) {
      lo = std::min({lo, s[0].y, s[1].y});
      hi = std::max({hi, s[0].y, s[1].y});
    }
    nb = std::clamp(static_cast<int>(segs.size() / 4), 1, 512);
    tlo = lo;
    tspan = std::max(hi - lo, 1e-9);
    bins.assign(static_cast<std::size_t>(nb), {});
    for (std::size_t i = 0; i < segs.size(); ++i) {
      int b0 = bin(std::min(segs[i][0].y, segs[i][1].y)), b1 = bin(std::max(segs[i][0].y, segs[i][1].y));
      for (int b = b0; b <= b1; ++b) bins[static_cast<std::size_t>(b)].push_back(static_cast<int>(i));
    }
  }
  int bin(double t) const { return std::clamp(static_cast<int>((t - tlo) / tspan * nb), 0, nb - 1); }
  bool inside(V2 q) const {
    if (segs.empty() || q.y < tlo || q.y > tlo + tspan) return false;
    int winding = 0;
    for (int i : bins[static_cast<std::size_t>(bin(q.y))]) {
      const V2 &a = segs[static_cast<std::size_t>(i)][0], &b = segs[static_cast<std::size_t>(i)][1];
      if ((a.y > q.y) != (b.y > q.y)) {
        double x = a.x + (q.y - a.y) * (b.x - a.x) / (b.y - a.y);
        if (x > q.x) winding += b.y > a.y ? 1 : -1;
      }
    }
    return winding != 0;
  }
};

/// Samples of a piece's material on its mid-plane: contour vertices moved inward, interior grid.
std::vector<V2> piece_samples(const Piece& P, const Options& opt) {
  std::vector<V2> out;
  const std::size_t cap = std::max<std::size_t>(opt.max_samples_per_piece, 16);
  std::size_t nverts = 0;
  for (const auto& r : P.rings) nverts += r.size();
  std::size_t stride = std::max<std::size_t>(1, (nverts + cap / 2 - 1) / (cap / 2));
  std::size_t counter = 0;
  for (std::size_t ri = 0; ri < P.rings.size(); ++ri) {
    const auto& r = P.rings[ri];
    double sgn = signed_area(r) >= 0 ? 1.0 : -1.0;  // left of edges is inside the ring if CCW
    bool hole = ri > 0;
    // material side: inside the outline, outside holes
    double side = hole ? -sgn : sgn;
    for (std::size_t i = 0, n = r.size(); i < n; ++i) {
      if (counter++ % stride) continue;
      V2 p = r[i], a = r[(i + n - 1) % n], b = r[(i + 1) % n];
      V2 e1 = p - a, e2 = b - p;
      double l1 = norm(e1), l2 = norm(e2);
      if (l1 < 1e-12 || l2 < 1e-12) continue;
      V2 n1 = V2{-e1.y, e1.x} * (side / l1), n2 = V2{-e2.y, e2.x} * (side / l2);
      V2 bis = n1 + n2;
      double lb = norm(bis);
      bis = lb > 1e-9 ? bis * (1 / lb) : n1;
      V2 q = p + bis * opt.inward_offset;
      if (in_material(P, q)) out.push_back(q);
    }
  }
  double area = std::fabs(P.area);
  double g = std::max(opt.sample_spacing, std::sqrt(area / static_cast<double>(cap / 2)));
  std::vector<EdgeRZ> es;  // rows: r = t, z = s
  for (const auto& e : P.edges) es.push_back({e[0].y, e[0].x, e[1].y, e[1].x});
  std::vector<double> tmp;
  Ivs iv;
  int rows = std::max(1, static_cast<int>(std::ceil((P.hi2.y - P.lo2.y) / g)));
  double gy = (P.hi2.y - P.lo2.y) / rows;
  for (int k = 0; k < rows; ++k) {
    double t = P.lo2.y + (k + 0.5) * gy;
    scan_line(es, t, tmp, iv);
    for (const Iv& x : iv) {
      double len = x.second - x.first;
      if (len <= 2 * opt.inward_offset) continue;
      int m = std::max(1, static_cast<int>(std::floor(len / g)));
      double step = len / m;
      for (int j = 0; j < m; ++j) out.push_back({x.first + (j + 0.5) * step, t});
    }
  }
  return out;
}

void check_mesh(const Design& D, const std::string& path, Sink& sink, Result& R, const Options& opt) {
  Mesh M;
  std::string err;
  if (!read_mesh(path, M, err) || M.f.empty()) {
    sink.add(Kind::MeshError, {}, "cannot read mesh '" + path + "': " + (err.empty() ? "no faces" : err));
    return;
  }
  R.mesh_checked = true;
  R.mesh_path = path;
  if (D.has_triangles && D.triangles != M.f.size())
    R.notes.push_back("mesh has " + std::to_string(M.f.size()) + " triangles, the design says " +
                      std::to_string(D.triangles) + " (another mesh?)");
  const auto& T = D.T;
  for (V3& p : M.v) {
    double x = T[0] * p.x + T[1] * p.y + T[2] * p.z + T[3];
    double y = T[4] * p.x + T[5] * p.y + T[6] * p.z + T[7];
    double z = T[8] * p.x + T[9] * p.y + T[10] * p.z + T[11];
    double w = T[12] * p.x + T[13] * p.y + T[14] * p.z + T[15];
    if (std::fabs(w) < 1e-300) w = 1;
    p = {x / w, y / w, z / w};
  }
  {
    std::map<std::pair<int, int>, int> ec;
    for (const auto& f : M.f)
      for (int k = 0; k < 3; ++k) {
        int a = f[static_cast<std::size_t>(k)], b = f[static_cast<std::size_t>((k + 1) % 3)];
        ++ec[{std::min(a, b), std::max(a, b)}];
      }
    std::size_t odd = 0;
    for (const auto& [e, c] : ec) odd += c % 2;
    if (odd) R.notes.push_back("mesh is not closed (" + std::to_string(odd) + " boundary edges): inside tests are unreliable");
  }
  std::vector<Tri> tris;
  for (const auto& f : M.f) {
    K::Point_3 a(M.v[static_cast<std::size_t>(f[0])].x, M.v[static_cast<std::size_t>(f[0])].y, M.v[static_cast<std::size_t>(f[0])].z);
    K::Point_3 b(M.v[static_cast<std::size_t>(f[1])].x, M.v[static_cast<std::size_t>(f[1])].y, M.v[static_cast<std::size_t>(f[1])].z);
    K::Point_3 c(M.v[static_cast<std::size_t>(f[2])].x, M.v[static_cast<std::size_t>(f[2])].y, M.v[static_cast<std::size_t>(f[2])].z);
    if (!CGAL::collinear(a, b, c)) tris.emplace_back(a, b, c);
  }
  if (tris.empty()) {
    sink.add(Kind::MeshError, {}, "mesh '" + path + "' has no non-degenerate triangles");
    return;
  }
  Tree tree(tris.begin(), tris.end());
  tree.accelerate_distance_queries();
  const double tol = D.gather > 0 ? D.gather + 0.5 : opt.mesh_tol;
  if (D.gather > 0)
    R.notes.push_back("gather = " + num(D.gather, 2) + " mm: pieces may leave the mesh by up to gather + 0.5 mm");
  const K::Vector_3 rays[3] = {K::Vector_3(0.5377, 0.8273, 0.1622), K::Vector_3(-0.3119, 0.2217, 0.9239),
                               K::Vector_3(0.7071, -0.6124, -0.3536)};
  std::size_t disagree = 0;
  Slice slice;
  for (int idx : D.order) {
    const Piece& P = D.pieces[static_cast<std::size_t>(idx)];
    slice.build(M, P);
    std::vector<V2> samples = piece_samples(P, opt);
    std::size_t outside = 0;
    double worst = 0;
    V3 worst_p;
    for (V2 q : samples) {
      ++R.samples_tested;
      if (slice.inside(q)) continue;
      V3 X = to3(P, q);
      K::Point_3 x(X.x, X.y, X.z);
      double d = std::sqrt(CGAL::to_double(tree.squared_distance(x)));
      if (d <= tol) continue;
      int votes = 0;
      for (const auto& r : rays) votes += tree.number_of_intersected_primitives(K::Ray_3(x, r)) % 2;
      if (votes >= 2) {  // 3D ray casting says inside: trust it, but remember
        ++disagree;
        continue;
      }
      ++outside;
      if (d > worst) { worst = d; worst_p = X; }
    }
    R.samples_outside += outside;
    if (outside)
      sink.add(Kind::OutsideMesh, {P.id},
               P.name + ": " + std::to_string(outside) + " of " + std::to_string(samples.size()) +
                   " samples lie outside the mesh (worst " + num(worst, 2) + " mm from the surface at " + pt(worst_p) +
                   ", tolerance " + num(tol, 2) + " mm)");
  }
  if (disagree)
    R.notes.push_back(std::to_string(disagree) + " samples: plane-section and 3D ray tests disagreed (taken as inside)");
}

Result run(const json& j, const std::string& mesh_arg, const std::string& base_dir, const Options& opt,
           Sink sink = {}) {
  auto t0 = std::chrono::steady_clock::now();
  Result R;
  Design D;
  if (sink.items.empty()) parse_design(j, D, sink, R.notes);
  else D.fatal = true;
  R.pieces = D.pieces.size();
  if (!D.fatal) {
    for (const Piece& P : D.pieces)
      if (P.usable()) check_topology(P, sink);
      else if (P.id_ok) R.notes.push_back(P.name + ": unusable geometry, skipped by the geometric checks");
    check_slits(D, sink, opt);
    check_joints(D, sink, R, opt);
    check_collisions(D, sink, R, opt);
    // mesh
    std::string mesh = mesh_arg;
    if (mesh.empty() && !D.mesh.empty()) {
      namespace fs = std::filesystem;
      std::error_code ec;
      if (fs::exists(D.mesh, ec)) mesh = D.mesh;
      else if (!base_dir.empty() && fs::path(D.mesh).is_relative() && fs::exists(fs::path(base_dir) / D.mesh, ec))
        mesh = (fs::path(base_dir) / D.mesh).string();
      else R.notes.push_back("mesh '" + D.mesh + "' not found: inside-mesh check skipped");
    }
    if (!opt.check_mesh) {
      if (!mesh.empty()) R.notes.push_back("inside-mesh check disabled");
    } else if (!mesh.empty()) {
      check_mesh(D, mesh, sink, R, opt);
    } else if (D.mesh.empty()) {
      R.notes.push_back("no mesh given: inside-mesh check skipped");
    }
  }
  R.details = std::move(sink.items);
  for (const Failure& f : R.details) R.failures.push_back(std::string("[") + kind_name(f.kind) + "] " + f.message);
  R.ok = R.details.empty();
  R.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return R;
}

}  // namespace

Result check_design_json(const nlohmann::json& design, const std::string& mesh_path_or_empty, const Options& options) {
  return run(design, mesh_path_or_empty, "", options);
}

Result check_design_file(const std::string& design_path, const std::string& mesh_path_or_empty,
                         const Options& options) {
  std::ifstream in(design_path);
  Sink sink;
  json j;
  if (!in) {
    sink.add(Kind::Format, {}, "cannot open design file '" + design_path + "'");
  } else {
    try {
      in >> j;
    } catch (const std::exception& e) {
      sink.add(Kind::Format, {}, "design file '" + design_path + "' is not valid JSON: " + e.what());
    }
  }
  std::string base = std::filesystem::path(design_path).parent_path().string();
  return run(j, mesh_path_or_empty, base, options, std::move(sink));
}

std::string report(const Result& r, std::size_t max_failures) {
  std::ostringstream o;
  o << (r.ok ? "OK" : "FAILED") << ": " << r.pieces << " pieces, " << r.details.size() << " failure(s)\n";
  o << "  collision pairs: " << r.pairs_total << " (" << r.collisions_checked << " past box culling), "
    << "joints: " << r.joints_checked << ", sample lines: " << r.lines_evaluated << "\n";
  if (r.mesh_checked)
    o << "  mesh: " << r.mesh_path << ", " << r.samples_tested << " samples, " << r.samples_outside << " outside\n";
  else
    o << "  mesh: not checked\n";
  o << "  time: " << num(r.seconds, 3) << " s\n";
  for (std::size_t i = 0; i < r.failures.size() && i < max_failures; ++i) o << "  " << r.failures[i] << "\n";
  if (r.failures.size() > max_failures) o << "  ... " << (r.failures.size() - max_failures) << " more\n";
  for (const std::string& n : r.notes) o << "  note: " << n << "\n";
  return o.str();
}

}  // namespace assembly_check
