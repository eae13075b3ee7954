/// \file remnant_dxf.cpp
/// A remnant's closed outlines from a DXF, read by dxflib (DL_Dxf::in into a DL_CreationAdapter).
/// Closed polylines, circles and full ellipses are outlines as they are; LINEs, ARCs, partial
/// ellipses and open polylines are pieces, chained end to end (ends within 0.01 mm) into closed
/// loops; a chain that does not close is an open stroke and ignored.
///
/// dxflib reports an LWPOLYLINE as addPolyline + addVertex per vertex, and a POLYLINE as
/// addPolyline, then one VERTEX entity each, then endSequence: a polyline is finished when the
/// next entity, block or sequence end comes, or the file ends.
#include <dxflib/dl_creationadapter.h>
#include <dxflib/dl_dxf.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "remnant_internal.hpp"

namespace crdbrd::layout::detail {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// $INSUNITS -> mm per drawing unit; 0 when crdbrd does not take that unit.
double mm_per_unit(int insunits) {
  switch (insunits) {
    case 0: return 1;  // unitless: mm, crdbrd's unit (and LibreCAD's default)
    case 1: return 25.4;
    case 2: return 304.8;
    case 4: return 1;
    case 5: return 10;
    case 6: return 1000;
    default: return 0;
  }
}

class Collector final : public DL_CreationAdapter {
 public:
  std::vector<std::vector<Vec2>> closed;  ///< drawing units
  std::vector<std::vector<Vec2>> pieces;  ///< open, drawing units
  int insunits = 0;
  bool has_limits = false;
  Vec2 limmin{}, limmax{};
  bool crdbrd_layers = false;  ///< a layer "cut-outer": a sheet file crdbrd wrote
  int splines = 0, inserts = 0;
  long things = 0;  ///< header variables, layers and entities seen: 0 means it is no DXF


  void setVariableInt(const std::string& key, int value, int) override {
    ++things;
    if (key == "$INSUNITS") insunits = value;
  }
  void setVariableVector(const std::string& key, double x, double y, double, int) override {
    ++things;
    if (key == "$LIMMIN") limmin = {x, y}, has_limits = true;
    if (key == "$LIMMAX") limmax = {x, y}, has_limits = true;
  }
  void addLayer(const DL_LayerData& data) override {
    ++things;
    if (data.name == "cut-outer") crdbrd_layers = true;
  }
  void addBlock(const DL_BlockData&) override {
    finish_polyline();
    in_block_ = true;
  }
  void endBlock() override {
    finish_polyline();
    in_block_ = false;
  }

  void addLine(const DL_LineData& d) override {
    if (!take_entity()) return;
    pieces.push_back({{d.x1, d.y1}, {d.x2, d.y2}});  // LINE is in world coordinates
  }
  void addArc(const DL_ArcData& d) override {
    if (!take_entity() || !(d.radius > 0)) return;
    double a1 = d.angle1 * kPi / 180, a2 = d.angle2 * kPi / 180;
    double sweep = a2 - a1;
    while (sweep <= 0) sweep += 2 * kPi;
    while (sweep > 2 * kPi) sweep -= 2 * kPi;
    std::vector<Vec2> pts{{d.cx + d.radius * std::cos(a1), d.cy + d.radius * std::sin(a1)}};
    append_elliptic_arc(pts, {d.cx, d.cy}, d.radius, d.radius, 0, a1, sweep, tolerance());
    for (Vec2& p : pts) p = ocs(p);
    pieces.push_back(std::move(pts));
  }
  void addCircle(const DL_CircleData& d) override {
    if (!take_entity() || !(d.radius > 0)) return;
    std::vector<Vec2> pts{{d.cx + d.radius, d.cy}};
    append_elliptic_arc(pts, {d.cx, d.cy}, d.radius, d.radius, 0, 0, 2 * kPi, tolerance());
    pts.pop_back();
    for (Vec2& p : pts) p = ocs(p);
    closed.push_back(std::move(pts));
  }
  void addEllipse(const DL_EllipseData& d) override {
    if (!take_entity()) return;
    // Major axis (mx, my) from the centre; minor = ratio * major; parameters in radians.
    const double rx = std::hypot(d.mx, d.my), ry = rx * d.ratio;
    if (!(rx > 0 && ry > 0)) return;
    const double rotation = std::atan2(d.my, d.mx);
    double sweep = d.angle2 - d.angle1;
    while (sweep <= 1e-12) sweep += 2 * kPi;
    while (sweep > 2 * kPi + 1e-12) sweep -= 2 * kPi;
    const bool full = std::fabs(sweep - 2 * kPi) < 1e-9;
    const double c = std::cos(rotation), s = std::sin(rotation);
    const double x = rx * std::cos(d.angle1), y = ry * std::sin(d.angle1);
    std::vector<Vec2> pts{{d.cx + c * x - s * y, d.cy + s * x + c * y}};
    append_elliptic_arc(pts, {d.cx, d.cy}, rx, ry, rotation, d.angle1, sweep, tolerance());
    if (full) {
      pts.pop_back();
      closed.push_back(std::move(pts));
    } else {
      pieces.push_back(std::move(pts));
    }
  }
  void addPolyline(const DL_PolylineData& d) override {
    if (!take_entity()) return;
    // 16: polygon mesh, 64: polyface mesh; not outlines.
    if (d.flags & (16 | 64)) return;
    in_polyline_ = true;
    polyline_closed_ = (d.flags & 1) != 0;
    vertices_.clear();
    bulges_.clear();
    polyline_mirrored_ = mirrored();
  }
  void addVertex(const DL_VertexData& d) override {
    if (!in_polyline_) return;
    vertices_.push_back({d.x, d.y});
    bulges_.push_back(d.bulge);
  }
  void endSequence() override { finish_polyline(); }
  void addSpline(const DL_SplineData&) override {
    if (take_entity()) ++splines;
  }
  void addInsert(const DL_InsertData&) override {
    if (take_entity()) ++inserts;
  }
  void addText(const DL_TextData&) override { take_entity(); }
  void addMText(const DL_MTextData&) override { take_entity(); }
  void addPoint(const DL_PointData&) override { take_entity(); }
  void addSolid(const DL_SolidData&) override { take_entity(); }
  void addHatch(const DL_HatchData&) override { take_entity(); }

  void finish_polyline() {
    if (!in_polyline_) return;
    in_polyline_ = false;
    const std::size_t n = vertices_.size();
    if (n < 2) return;
    std::vector<Vec2> pts{vertices_[0]};
    const std::size_t segments = polyline_closed_ ? n : n - 1;
    for (std::size_t i = 0; i < segments; ++i) {
      const Vec2 a = vertices_[i], b = vertices_[(i + 1) % n];
      append_bulge(pts, a, b, bulges_[i]);
    }
    if (polyline_mirrored_)
      for (Vec2& p : pts) p.x = -p.x;
    if (polyline_closed_) {
      pts.pop_back();  // the first vertex again
      closed.push_back(std::move(pts));
    } else {
      pieces.push_back(std::move(pts));
    }
  }

 private:
  double tolerance() const {
    const double k = mm_per_unit(insunits);
    return kRemnantFlatten_mm / (k > 0 ? k : 1);
  }
  /// Whether the entity goes in (model space), finishing a pending polyline first.
  bool take_entity() {
    ++things;
    finish_polyline();
    return !in_block_;
  }
  /// An extrusion of (0, 0, -1) mirrors the object coordinate system's x (AutoCAD's arbitrary
  /// axis rule for a downward normal); other tilted extrusions are not drawn in the plane.
  bool mirrored() { return getExtrusion() && getExtrusion()->getDirection()[2] < 0; }
  Vec2 ocs(Vec2 p) { return mirrored() ? Vec2{-p.x, p.y} : p; }

  /// The segment a -> b with bulge tan(sweep / 4) (> 0 counter-clockwise), without a.
  void append_bulge(std::vector<Vec2>& out, Vec2 a, Vec2 b, double bulge) {
    const double d = norm(b - a);
    if (std::fabs(bulge) < 1e-9 || d < 1e-12) {
      out.push_back(b);
      return;
    }
    const double sweep = 4 * std::atan(bulge);
    const Vec2 mid = (a + b) / 2, left = perp(b - a) / d;
    const Vec2 centre = mid + left * (d / 2 * (1 - bulge * bulge) / (2 * bulge));
    const double r = norm(a - centre);
    const double start = std::atan2(a.y - centre.y, a.x - centre.x);
    append_elliptic_arc(out, centre, r, r, 0, start, sweep, tolerance());
    out.back() = b;
  }

  bool in_block_ = false;
  bool in_polyline_ = false, polyline_closed_ = false, polyline_mirrored_ = false;
  std::vector<Vec2> vertices_;
  std::vector<double> bulges_;
};

/// Chains open pieces whose ends meet within join into closed rings; open chains are dropped.
std::vector<Ring> chain_pieces(std::vector<std::vector<Vec2>> pieces, double join) {
  std::vector<Ring> rings;
  std::vector<bool> used(pieces.size(), false);
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    if (used[i] || pieces[i].size() < 2) continue;
    used[i] = true;
    std::vector<Vec2> chain = pieces[i];
    while (chain.size() < 3 || norm(chain.back() - chain.front()) > join) {
      const Vec2 end = chain.back();
      std::size_t best = pieces.size();
      bool reverse = false;
      double best_d = join;
      for (std::size_t j = 0; j < pieces.size(); ++j) {
        if (used[j] || pieces[j].size() < 2) continue;
        const double df = norm(pieces[j].front() - end), db = norm(pieces[j].back() - end);
        if (df <= best_d) best = j, best_d = df, reverse = false;
        if (db < best_d) best = j, best_d = db, reverse = true;
      }
      if (best == pieces.size()) break;
      used[best] = true;
      std::vector<Vec2>& next = pieces[best];
      if (reverse) std::reverse(next.begin(), next.end());
      chain.insert(chain.end(), next.begin() + 1, next.end());
    }
    if (auto ring = close_if_ends_meet(std::move(chain), join)) rings.push_back(std::move(*ring));
  }
  return rings;
}

}  // namespace

RemnantOutlines read_dxf_outlines(const std::string& path) {
  {
    // dxflib reads ASCII DXF only.
    char head[18] = {};
    std::ifstream in(path, std::ios::binary);
    in.read(head, sizeof head);
    if (std::string_view(head, static_cast<std::size_t>(in.gcount())) == "AutoCAD Binary DXF")
      throw Error(ExitCode::bad_format, "cannot read the remnant " + path +
                                            ": it is a binary DXF; save it again as an ASCII DXF");
  }
  Collector collector;
  DL_Dxf dxf;
  bool ok = false;
  try {
    ok = dxf.in(path, &collector);
  } catch (const std::exception& e) {
    throw Error(ExitCode::bad_format, "cannot read the remnant " + path + ": not a readable DXF (" +
                                          e.what() + "); save it again as an ASCII DXF");
  }
  if (!ok)
    throw Error(ExitCode::file_unreadable,
                "cannot read the remnant " + path + ": the file cannot be opened; check its path");
  collector.finish_polyline();
  if (collector.things == 0)
    throw Error(ExitCode::bad_format,
                "cannot read the remnant " + path +
                    ": no DXF drawing in it (no header, layers or entities); give an ASCII DXF "
                    "of the remnant's outline");

  const double k = mm_per_unit(collector.insunits);
  if (k == 0)
    throw Error(ExitCode::bad_format,
                "cannot read the remnant " + path + ": its units ($INSUNITS " +
                    std::to_string(collector.insunits) +
                    ") are not ones crdbrd reads; save it in millimetres ($INSUNITS 4), "
                    "centimetres (5), metres (6), inches (1) or feet (2)");
  auto to_mm = [k](std::vector<Vec2>& pts) {
    for (Vec2& p : pts) p = p * k;
  };
  for (auto& pts : collector.closed) to_mm(pts);
  for (auto& pts : collector.pieces) to_mm(pts);

  RemnantOutlines out;
  for (auto& pts : collector.closed) out.rings.push_back(std::move(pts));
  for (Ring& ring : chain_pieces(std::move(collector.pieces), kRemnantJoin_mm))
    out.rings.push_back(std::move(ring));
  if (collector.crdbrd_layers && collector.has_limits && collector.limmax.x > collector.limmin.x &&
      collector.limmax.y > collector.limmin.y)
    out.page = Box{collector.limmin.x * k, collector.limmin.y * k, collector.limmax.x * k,
                   collector.limmax.y * k};
  return out;
}

}  // namespace crdbrd::layout::detail
