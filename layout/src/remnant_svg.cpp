/// \file remnant_svg.cpp
/// A remnant's closed outlines from an SVG (libxml2 parses the XML). Every shape is taken to mm
/// with y up by its current transformation matrix: the element's and its groups' transform
/// attributes, the root's viewBox -> viewport (width/height) mapping, and the flip of SVG's y
/// axis (y' = page height - y). Curves are flattened in the element's own units, to a tolerance
/// of 0.05 mm divided by the matrix's largest stretch, so the flattened outline is within
/// 0.05 mm in mm too.
#include <libxml/parser.h>
#include <libxml/tree.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>

#include "crdbrd/planner/error.hpp"
#include "remnant_internal.hpp"

namespace crdbrd::layout::detail {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMmPerPx = 25.4 / 96;
constexpr const char* kSvgNamespace = "http://www.w3.org/2000/svg";

/// x' = a x + c y + e, y' = b x + d y + f (SVG's matrix(a b c d e f)).
struct Affine {
  double a = 1, b = 0, c = 0, d = 1, e = 0, f = 0;
  Vec2 apply(Vec2 p) const { return {a * p.x + c * p.y + e, b * p.x + d * p.y + f}; }
  /// This after `inner`: (this * inner)(p) = this(inner(p)).
  Affine operator*(const Affine& m) const {
    return {a * m.a + c * m.b, b * m.a + d * m.b, a * m.c + c * m.d,
            b * m.c + d * m.d, a * m.e + c * m.f + e, b * m.e + d * m.f + f};
  }
  /// The largest factor by which it stretches a length (the largest singular value).
  double stretch() const {
    const double p = a * a + b * b, q = a * c + b * d, r = c * c + d * d;
    const double mean = (p + r) / 2, dev = std::sqrt(std::max(0.0, (p - r) * (p - r) / 4 + q * q));
    return std::sqrt(mean + dev);
  }
};

Affine translation(double x, double y) { return {1, 0, 0, 1, x, y}; }
Affine scaling(double x, double y) { return {x, 0, 0, y, 0, 0}; }

/// A cursor over attribute text: numbers in SVG's grammar ("1.5.5", "-1-2", "1e-3").
class Scanner {
 public:
  explicit Scanner(std::string_view text) : s_(text) {}
  void skip_separators() {
    while (at_ < s_.size() && (std::isspace(static_cast<unsigned char>(s_[at_])) || s_[at_] == ','))
      ++at_;
  }
  void skip_spaces() {
    while (at_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[at_]))) ++at_;
  }
  bool done() {
    skip_separators();
    return at_ >= s_.size();
  }
  char peek() const { return at_ < s_.size() ? s_[at_] : '\0'; }
  char take() { return at_ < s_.size() ? s_[at_++] : '\0'; }
  bool number(double& value) {
    skip_separators();
    std::size_t i = at_;
    if (i < s_.size() && (s_[i] == '+' || s_[i] == '-')) ++i;
    bool digits = false;
    while (i < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i]))) ++i, digits = true;
    if (i < s_.size() && s_[i] == '.') {
      ++i;
      while (i < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i]))) ++i, digits = true;
    }
    if (!digits) return false;
    if (i < s_.size() && (s_[i] == 'e' || s_[i] == 'E')) {
      std::size_t j = i + 1;
      if (j < s_.size() && (s_[j] == '+' || s_[j] == '-')) ++j;
      if (j < s_.size() && std::isdigit(static_cast<unsigned char>(s_[j]))) {
        while (j < s_.size() && std::isdigit(static_cast<unsigned char>(s_[j]))) ++j;
        i = j;
      }
    }
    // strtod on a copy: locale-independent enough for "C"-style numbers, and never past i.
    const std::string text(s_.substr(at_, i - at_));
    char* end = nullptr;
    value = std::strtod(text.c_str(), &end);
    at_ = i;
    return std::isfinite(value);
  }
  /// An arc flag: one '0' or '1' (they need no separator: "a1 1 0 011 1").
  bool flag(bool& value) {
    skip_separators();
    if (peek() != '0' && peek() != '1') return false;
    value = take() == '1';
    return true;
  }
  std::string_view rest() const { return s_.substr(std::min(at_, s_.size())); }
  void advance(std::size_t n) { at_ += n; }

 private:
  std::string_view s_;
  std::size_t at_ = 0;
};

std::string attribute(xmlNode* node, const char* name) {
  xmlChar* value = xmlGetProp(node, reinterpret_cast<const xmlChar*>(name));
  if (!value) return {};
  std::string out(reinterpret_cast<const char*>(value));
  xmlFree(value);
  return out;
}

bool has_attribute(xmlNode* node, const char* name) {
  return xmlHasProp(node, reinterpret_cast<const xmlChar*>(name)) != nullptr;
}

/// CSS absolute units in px (SVG user units of an untransformed document); 0: not absolute.
double px_per_unit(std::string_view unit) {
  if (unit.empty() || unit == "px") return 1;
  if (unit == "mm") return 96 / 25.4;
  if (unit == "cm") return 96 / 2.54;
  if (unit == "in") return 96;
  if (unit == "pt") return 96.0 / 72;
  if (unit == "pc") return 16;
  if (unit == "q" || unit == "Q") return 96 / 25.4 / 4;
  return 0;
}

/// A length attribute in user units ("12", "12px", "3mm"); `fallback` when missing or not
/// understood (percentages, em).
double length(xmlNode* node, const char* name, double fallback) {
  const std::string text = attribute(node, name);
  Scanner sc(text);
  double v = 0;
  if (!sc.number(v)) return fallback;
  std::string unit(sc.rest());
  while (!unit.empty() && std::isspace(static_cast<unsigned char>(unit.back()))) unit.pop_back();
  const double k = px_per_unit(unit);
  return k > 0 ? v * k : fallback;
}

/// The root's width or height in mm; nullopt when missing, relative or not a length.
std::optional<double> viewport_mm(xmlNode* root, const char* name) {
  if (!has_attribute(root, name)) return std::nullopt;
  const double px = length(root, name, -1);
  if (!(px > 0)) return std::nullopt;
  return px * kMmPerPx;
}

/// The transform attribute's list; identity for what it cannot read (the rest is dropped).
Affine parse_transform(const std::string& text) {
  Affine m;
  Scanner sc(text);
  while (!sc.done()) {
    std::string word;
    while (std::isalpha(static_cast<unsigned char>(sc.peek()))) word += sc.take();
    sc.skip_spaces();
    if (word.empty() || sc.take() != '(') break;
    double v[6];
    int n = 0;
    while (n < 6 && sc.number(v[n])) ++n;
    sc.skip_separators();
    if (sc.take() != ')') break;
    Affine t;
    const double deg = kPi / 180;
    if (word == "matrix" && n == 6) {
      t = {v[0], v[1], v[2], v[3], v[4], v[5]};
    } else if (word == "translate" && (n == 1 || n == 2)) {
      t = translation(v[0], n == 2 ? v[1] : 0);
    } else if (word == "scale" && (n == 1 || n == 2)) {
      t = scaling(v[0], n == 2 ? v[1] : v[0]);
    } else if (word == "rotate" && (n == 1 || n == 3)) {
      const double c = std::cos(v[0] * deg), s = std::sin(v[0] * deg);
      t = {c, s, -s, c, 0, 0};
      if (n == 3) t = translation(v[1], v[2]) * t * translation(-v[1], -v[2]);
    } else if (word == "skewX" && n == 1) {
      t = {1, 0, std::tan(v[0] * deg), 1, 0, 0};
    } else if (word == "skewY" && n == 1) {
      t = {1, std::tan(v[0] * deg), 0, 1, 0, 0};
    } else {
      break;
    }
    m = m * t;
  }
  return m;
}

struct Subpath {
  std::vector<Vec2> points;
  bool closed = false;
};

/// Appends the cubic Bezier p0..p3 (without p0), chords within tolerance.
void append_cubic(std::vector<Vec2>& out, Vec2 p0, Vec2 p1, Vec2 p2, Vec2 p3, double tolerance) {
  // |B''| <= 6 max(|p0 - 2p1 + p2|, |p1 - 2p2 + p3|); a chord over dt is off by <= |B''| dt^2 / 8.
  const double m = std::max(norm(p0 - 2 * p1 + p2), norm(p1 - 2 * p2 + p3));
  const int n = std::clamp(static_cast<int>(std::ceil(std::sqrt(0.75 * m / tolerance))), 1, 10000);
  for (int i = 1; i <= n; ++i) {
    const double t = static_cast<double>(i) / n, u = 1 - t;
    out.push_back(u * u * u * p0 + 3 * u * u * t * p1 + 3 * u * t * t * p2 + t * t * t * p3);
  }
}

void append_quadratic(std::vector<Vec2>& out, Vec2 p0, Vec2 p1, Vec2 p2, double tolerance) {
  const double m = norm(p0 - 2 * p1 + p2);  // |B''| = 2m
  const int n = std::clamp(static_cast<int>(std::ceil(std::sqrt(m / (4 * tolerance)))), 1, 10000);
  for (int i = 1; i <= n; ++i) {
    const double t = static_cast<double>(i) / n, u = 1 - t;
    out.push_back(u * u * p0 + 2 * u * t * p1 + t * t * p2);
  }
}

double vector_angle(Vec2 u, Vec2 v) { return std::atan2(cross(u, v), dot(u, v)); }

/// SVG's endpoint arc (the spec's implementation notes, F.6.5/F.6.6) from p0 to p1.
void append_svg_arc(std::vector<Vec2>& out, Vec2 p0, double rx, double ry, double rotation_deg,
                    bool large, bool sweep, Vec2 p1, double tolerance) {
  if (norm(p1 - p0) < 1e-12) return;
  rx = std::fabs(rx), ry = std::fabs(ry);
  if (rx < 1e-12 || ry < 1e-12) {
    out.push_back(p1);
    return;
  }
  const double phi = rotation_deg * kPi / 180, c = std::cos(phi), s = std::sin(phi);
  const Vec2 h = (p0 - p1) / 2;
  const Vec2 q{c * h.x + s * h.y, -s * h.x + c * h.y};
  const double lambda = q.x * q.x / (rx * rx) + q.y * q.y / (ry * ry);
  if (lambda > 1) rx *= std::sqrt(lambda), ry *= std::sqrt(lambda);
  const double num = rx * rx * ry * ry - rx * rx * q.y * q.y - ry * ry * q.x * q.x;
  const double den = rx * rx * q.y * q.y + ry * ry * q.x * q.x;
  double k = den > 0 ? std::sqrt(std::max(0.0, num / den)) : 0;
  if (large == sweep) k = -k;
  const Vec2 cq{k * rx * q.y / ry, -k * ry * q.x / rx};
  const Vec2 mid = (p0 + p1) / 2;
  const Vec2 centre{c * cq.x - s * cq.y + mid.x, s * cq.x + c * cq.y + mid.y};
  const Vec2 u{(q.x - cq.x) / rx, (q.y - cq.y) / ry};
  const Vec2 v{(-q.x - cq.x) / rx, (-q.y - cq.y) / ry};
  const double start = vector_angle({1, 0}, u);
  double delta = vector_angle(u, v);
  if (!sweep && delta > 0) delta -= 2 * kPi;
  if (sweep && delta < 0) delta += 2 * kPi;
  append_elliptic_arc(out, centre, rx, ry, phi, start, delta, tolerance);
  out.back() = p1;  // exactly where the next command starts
}

/// The path's subpaths in its own units; on an error in the data, what came before it (as SVG
/// renderers do).
std::vector<Subpath> parse_path(const std::string& d, double tolerance) {
  std::vector<Subpath> out;
  Scanner sc(d);
  Vec2 cur{}, start{}, last_control{};
  char previous = 0, command = 0;
  auto ensure_subpath = [&] {
    if (out.empty() || out.back().closed || out.back().points.empty()) {
      if (out.empty() || !out.back().points.empty()) out.push_back({});
      out.back().points.push_back(cur);
      start = cur;
    }
  };
  while (!sc.done()) {
    if (std::isalpha(static_cast<unsigned char>(sc.peek()))) {
      command = sc.take();
    } else if (command == 0 || command == 'z' || command == 'Z') {
      break;  // numbers with no command
    } else if (command == 'M') {
      command = 'L';  // further pairs after a moveto are linetos
    } else if (command == 'm') {
      command = 'l';
    }
    const bool rel = std::islower(static_cast<unsigned char>(command));
    const Vec2 base = rel ? cur : Vec2{};
    double v[7];
    auto read = [&](int n) {
      for (int i = 0; i < n; ++i)
        if (!sc.number(v[i])) return false;
      return true;
    };
    const char upper = static_cast<char>(std::toupper(static_cast<unsigned char>(command)));
    Vec2 control = cur;  // no control point unless a curve sets one
    switch (upper) {
      case 'M': {
        if (!read(2)) return out;
        cur = base + Vec2{v[0], v[1]};
        out.push_back({});
        out.back().points.push_back(cur);
        start = cur;
        break;
      }
      case 'L':
      case 'H':
      case 'V': {
        if (!read(upper == 'L' ? 2 : 1)) return out;
        ensure_subpath();
        if (upper == 'L') cur = base + Vec2{v[0], v[1]};
        if (upper == 'H') cur.x = (rel ? cur.x : 0) + v[0];
        if (upper == 'V') cur.y = (rel ? cur.y : 0) + v[0];
        out.back().points.push_back(cur);
        break;
      }
      case 'C':
      case 'S': {
        Vec2 c1;
        if (upper == 'C') {
          if (!read(6)) return out;
          c1 = base + Vec2{v[0], v[1]};
        } else {
          if (!read(4)) return out;
          const char p = static_cast<char>(std::toupper(static_cast<unsigned char>(previous)));
          c1 = (p == 'C' || p == 'S') ? 2 * cur - last_control : cur;
          v[4] = v[2], v[5] = v[3], v[2] = v[0], v[3] = v[1];
        }
        ensure_subpath();
        const Vec2 c2 = base + Vec2{v[2], v[3]}, end = base + Vec2{v[4], v[5]};
        append_cubic(out.back().points, cur, c1, c2, end, tolerance);
        control = c2;
        cur = end;
        break;
      }
      case 'Q':
      case 'T': {
        Vec2 c1;
        if (upper == 'Q') {
          if (!read(4)) return out;
          c1 = base + Vec2{v[0], v[1]};
        } else {
          if (!read(2)) return out;
          const char p = static_cast<char>(std::toupper(static_cast<unsigned char>(previous)));
          c1 = (p == 'Q' || p == 'T') ? 2 * cur - last_control : cur;
          v[2] = v[0], v[3] = v[1];
        }
        ensure_subpath();
        const Vec2 end = base + Vec2{v[2], v[3]};
        append_quadratic(out.back().points, cur, c1, end, tolerance);
        control = c1;
        cur = end;
        break;
      }
      case 'A': {
        bool large = false, sweep = false;
        if (!sc.number(v[0]) || !sc.number(v[1]) || !sc.number(v[2]) || !sc.flag(large) ||
            !sc.flag(sweep) || !sc.number(v[3]) || !sc.number(v[4]))
          return out;
        ensure_subpath();
        const Vec2 end = base + Vec2{v[3], v[4]};
        append_svg_arc(out.back().points, cur, v[0], v[1], v[2], large, sweep, end, tolerance);
        cur = end;
        break;
      }
      case 'Z': {
        if (!out.empty() && !out.back().closed) {
          out.back().closed = true;
          cur = start;
        }
        break;
      }
      default:
        return out;  // not a path command
    }
    last_control = control;
    previous = command;
  }
  return out;
}

std::vector<Vec2> parse_points(const std::string& text) {
  std::vector<Vec2> out;
  Scanner sc(text);
  double x = 0, y = 0;
  while (sc.number(x) && sc.number(y)) out.push_back({x, y});
  return out;
}

Subpath ellipse_subpath(Vec2 centre, double rx, double ry, double tolerance) {
  Subpath sp;
  sp.points.push_back(centre + Vec2{rx, 0});
  append_elliptic_arc(sp.points, centre, rx, ry, 0, 0, 2 * kPi, tolerance);
  sp.points.pop_back();  // the start again
  sp.closed = true;
  return sp;
}

Subpath rect_subpath(double x, double y, double w, double h, double rx, double ry,
                     double tolerance) {
  Subpath sp;
  sp.closed = true;
  if (rx <= 0 || ry <= 0) {
    sp.points = {{x, y}, {x + w, y}, {x + w, y + h}, {x, y + h}};
    return sp;
  }
  rx = std::min(rx, w / 2), ry = std::min(ry, h / 2);
  // Corners counter-clockwise in SVG's numbers: (x+w, y) corner centre first, quarter arcs.
  const Vec2 centres[4] = {{x + w - rx, y + ry}, {x + w - rx, y + h - ry}, {x + rx, y + h - ry},
                           {x + rx, y + ry}};
  const double starts[4] = {-kPi / 2, 0, kPi / 2, kPi};
  for (int i = 0; i < 4; ++i) {
    sp.points.push_back(centres[i] + Vec2{rx * std::cos(starts[i]), ry * std::sin(starts[i])});
    append_elliptic_arc(sp.points, centres[i], rx, ry, 0, starts[i], kPi / 2, tolerance);
  }
  return sp;
}

bool hidden(xmlNode* node) {
  if (attribute(node, "display") == "none") return true;
  std::string style = attribute(node, "style");
  style.erase(std::remove_if(style.begin(), style.end(),
                             [](char c) { return std::isspace(static_cast<unsigned char>(c)); }),
              style.end());
  return style.find("display:none") != std::string::npos;
}

bool is_svg_element(xmlNode* node) {
  return node->type == XML_ELEMENT_NODE &&
         (!node->ns || std::strcmp(reinterpret_cast<const char*>(node->ns->href), kSvgNamespace) == 0);
}

struct Walker {
  RemnantOutlines result;
  bool crdbrd_groups = false;  ///< a <g id="cut-outer">: a sheet file crdbrd wrote

  void add(const std::vector<Subpath>& subpaths, const Affine& m) {
    for (const Subpath& sp : subpaths) {
      std::vector<Vec2> pts;
      pts.reserve(sp.points.size() + 1);
      for (const Vec2& p : sp.points) pts.push_back(m.apply(p));
      if (sp.closed && !pts.empty()) pts.push_back(pts.front());
      if (auto ring = close_if_ends_meet(std::move(pts), kRemnantJoin_mm))
        result.rings.push_back(std::move(*ring));
    }
  }

  void visit(xmlNode* node, const Affine& parent) {
    for (xmlNode* child = node->children; child; child = child->next) {
      if (!is_svg_element(child) || hidden(child)) continue;
      const std::string name = reinterpret_cast<const char*>(child->name);
      const Affine m = parent * parse_transform(attribute(child, "transform"));
      const double tolerance = kRemnantFlatten_mm / std::max(m.stretch(), 1e-12);
      if (name == "g" || name == "a" || name == "switch" || name == "svg") {
        if (name == "g" && attribute(child, "id") == "cut-outer") crdbrd_groups = true;
        Affine inner = m;
        if (name == "svg") inner = m * translation(length(child, "x", 0), length(child, "y", 0));
        visit(child, inner);
      } else if (name == "path") {
        add(parse_path(attribute(child, "d"), tolerance), m);
      } else if (name == "polygon" || name == "polyline") {
        Subpath sp;
        sp.points = parse_points(attribute(child, "points"));
        sp.closed = name == "polygon";
        add({sp}, m);
      } else if (name == "rect") {
        const double w = length(child, "width", 0), h = length(child, "height", 0);
        if (!(w > 0 && h > 0)) continue;
        double rx = length(child, "rx", -1), ry = length(child, "ry", -1);
        if (rx < 0) rx = ry;
        if (ry < 0) ry = rx;
        add({rect_subpath(length(child, "x", 0), length(child, "y", 0), w, h, rx, ry, tolerance)},
            m);
      } else if (name == "circle" || name == "ellipse") {
        const double rx = length(child, name == "circle" ? "r" : "rx", 0);
        const double ry = name == "circle" ? rx : length(child, "ry", 0);
        if (!(rx > 0 && ry > 0)) continue;
        add({ellipse_subpath({length(child, "cx", 0), length(child, "cy", 0)}, rx, ry, tolerance)},
            m);
      }
      // Everything else (line, text, use, defs, symbol, clipPath, mask, marker, pattern,
      // metadata, foreign elements) draws no outline of the board.
    }
  }
};

/// The root's user units -> mm, y up; sets page to the viewport when the root says its size.
Affine root_transform(xmlNode* root, std::optional<Box>& page) {
  const std::optional<double> width = viewport_mm(root, "width"), height = viewport_mm(root, "height");
  std::vector<double> vb;
  {
    const std::string view_box = attribute(root, "viewBox");
    Scanner sc(view_box);
    double v = 0;
    while (vb.size() < 4 && sc.number(v)) vb.push_back(v);
  }
  const bool has_view_box = vb.size() == 4 && vb[2] > 0 && vb[3] > 0;
  // The viewport in mm: as given, else the viewBox's size in px, else unknown.
  double vw = width.value_or(has_view_box ? vb[2] * kMmPerPx : 0);
  double vh = height.value_or(has_view_box ? vb[3] * kMmPerPx : 0);
  if (width && !height && has_view_box) vh = *width * vb[3] / vb[2];
  if (height && !width && has_view_box) vw = *height * vb[2] / vb[3];

  Affine to_mm = scaling(kMmPerPx, kMmPerPx);  // user unit = px
  if (has_view_box) {
    double sx = vw / vb[2], sy = vh / vb[3];
    double tx = 0, ty = 0;
    std::string aspect = attribute(root, "preserveAspectRatio");
    if (aspect.rfind("defer", 0) == 0) aspect = aspect.substr(std::min(aspect.size(), std::size_t{6}));
    if (aspect.find("none") == std::string::npos) {
      const bool slice = aspect.find("slice") != std::string::npos;
      const double s = slice ? std::max(sx, sy) : std::min(sx, sy);
      const double spare_x = vw - vb[2] * s, spare_y = vh - vb[3] * s;
      const bool x_min = aspect.find("xMin") != std::string::npos;
      const bool x_max = aspect.find("xMax") != std::string::npos;
      const bool y_min = aspect.find("YMin") != std::string::npos;
      const bool y_max = aspect.find("YMax") != std::string::npos;
      tx = x_min ? 0 : x_max ? spare_x : spare_x / 2;
      ty = y_min ? 0 : y_max ? spare_y : spare_y / 2;
      sx = sy = s;
    }
    to_mm = translation(tx, ty) * scaling(sx, sy) * translation(-vb[0], -vb[1]);
  }
  if (vw > 0 && vh > 0) page = Box{0, 0, vw, vh};
  // SVG's y points down: y up = viewport height - y (or -y with no known height).
  const Affine flip{1, 0, 0, -1, 0, vh > 0 ? vh : 0};
  return flip * to_mm;
}

struct DocFree {
  void operator()(xmlDoc* doc) const { xmlFreeDoc(doc); }
};

}  // namespace

RemnantOutlines read_svg_outlines(const std::string& path) {
  // No network, no external entities or DTDs, libxml2's default size limits, no chatter on stderr.
  const int flags = XML_PARSE_NONET | XML_PARSE_NOERROR | XML_PARSE_NOWARNING;
  xmlResetLastError();
  std::unique_ptr<xmlDoc, DocFree> doc(xmlReadFile(path.c_str(), nullptr, flags));
  if (!doc) {
    std::string why = "it is not well-formed XML";
    if (const xmlError* e = xmlGetLastError(); e && e->message) {
      std::string message = e->message;
      while (!message.empty() && std::isspace(static_cast<unsigned char>(message.back())))
        message.pop_back();
      why = "it is not well-formed XML (line " + std::to_string(e->line) + ": " + message + ")";
    }
    throw Error(ExitCode::bad_format, "cannot read the remnant " + path + ": " + why +
                                          "; give an SVG file (save it again from your drawing "
                                          "program as plain SVG)");
  }
  xmlNode* root = xmlDocGetRootElement(doc.get());
  if (!root || !is_svg_element(root) ||
      std::strcmp(reinterpret_cast<const char*>(root->name), "svg") != 0)
    throw Error(ExitCode::bad_format,
                "cannot read the remnant " + path + ": its root element is <" +
                    (root ? reinterpret_cast<const char*>(root->name) : "nothing") +
                    ">, not an SVG's <svg>; give an SVG file of the remnant's outline");
  Walker walker;
  std::optional<Box> page;
  walker.visit(root, root_transform(root, page));
  if (walker.crdbrd_groups) walker.result.page = page;
  return std::move(walker.result);
}

}  // namespace crdbrd::layout::detail
