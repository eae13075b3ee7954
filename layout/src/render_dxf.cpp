/// \file render_dxf.cpp
/// One DXF (AutoCAD 2000, ASCII) per sheet through dxflib. dxflib's DL_WriterA writes to a file;
/// StringWriter overrides its group-code primitives so the bytes go into a string instead (no file
/// is opened), with locale-independent numbers.
#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string>

#include <dxflib/dl_dxf.h>
#include <dxflib/dl_writer_ascii.h>

#include "crdbrd/layout/render.hpp"

namespace crdbrd::layout {
namespace {

class StringWriter final : public DL_WriterA {
 public:
  // An empty file name: the std::ofstream inside DL_WriterA stays closed and is never written.
  StringWriter() : DL_WriterA("", DL_Codes::AC1015) {}

  void dxfReal(int gc, double value) const override {
    if (!std::isfinite(value)) value = 0;
    if (std::fabs(value) < 1e-9) value = 0;
    char buffer[64];
    auto [end, ec] =
        std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::fixed, 6);
    std::string_view text = ec == std::errc{} ? std::string_view(buffer, end - buffer) : "0.0";
    if (text.find('.') != std::string_view::npos) {
      while (text.back() == '0') text.remove_suffix(1);
      if (text.back() == '.') text.remove_suffix(1);
    }
    code(gc);
    out_ += text;
    if (text.find('.') == std::string_view::npos) out_ += ".0";
    out_ += '\n';
  }
  void dxfInt(int gc, int value) const override {
    code(gc);
    out_ += std::to_string(value);
    out_ += '\n';
  }
  void dxfHex(int gc, int value) const override {
    char buffer[32];
    auto [end, ec] =
        std::to_chars(buffer, buffer + sizeof buffer, static_cast<unsigned>(value), 16);
    code(gc);
    for (char* p = buffer; p != end; ++p)
      out_ += (*p >= 'a' && *p <= 'f') ? static_cast<char>(*p - 'a' + 'A') : *p;
    out_ += '\n';
  }
  void dxfString(int gc, const char* value) const override {
    code(gc);
    out_ += value ? value : "";
    out_ += '\n';
  }
  void dxfString(int gc, const std::string& value) const override {
    code(gc);
    out_ += value;
    out_ += '\n';
  }

  std::string take() { return std::move(out_); }

 private:
  void code(int gc) const {
    // Right-aligned group codes, as AutoCAD writes them (readers accept either).
    std::string text = std::to_string(gc);
    if (text.size() < 3) out_.append(3 - text.size(), ' ');
    out_ += text;
    out_ += '\n';
  }
  mutable std::string out_;
};

}  // namespace

std::string sheet_dxf(const Layout& layout, int sheet) {
  if (sheet < 0 || sheet >= static_cast<int>(layout.sheets.size()))
    throw std::out_of_range("sheet_dxf: no sheet " + std::to_string(sheet));
  const Sheet& s = layout.sheets[static_cast<std::size_t>(sheet)];

  DL_Dxf dxf;
  StringWriter dw;

  // HEADER: dxflib writes $ACADVER and $HANDSEED; the rest is ours.
  dxf.writeHeader(dw);
  dw.dxfString(9, "$INSUNITS");
  dw.dxfInt(70, 4);  // millimetres
  dw.dxfString(9, "$MEASUREMENT");
  dw.dxfInt(70, 1);  // metric
  dw.dxfString(9, "$LUNITS");
  dw.dxfInt(70, 2);  // decimal
  dw.dxfString(9, "$EXTMIN");
  dw.coord(10, 0.0, 0.0, 0.0);
  dw.dxfString(9, "$EXTMAX");
  dw.coord(10, s.width_mm, s.height_mm, 0.0);
  dw.dxfString(9, "$LIMMIN");
  dw.coord(10, 0.0, 0.0);
  dw.dxfString(9, "$LIMMAX");
  dw.coord(10, s.width_mm, s.height_mm);
  dw.sectionEnd();

  // TABLES
  dw.sectionTables();
  dxf.writeVPort(dw);

  dw.tableLinetypes(3);
  dxf.writeLinetype(dw, DL_LinetypeData("BYBLOCK", "", 0, 0, 0.0));
  dxf.writeLinetype(dw, DL_LinetypeData("BYLAYER", "", 0, 0, 0.0));
  dxf.writeLinetype(dw, DL_LinetypeData("CONTINUOUS", "Solid line", 0, 0, 0.0));
  dw.tableEnd();

  dw.tableLayers(4);
  dxf.writeLayer(dw, DL_LayerData("0", 0), DL_Attributes("", 7, -3, "CONTINUOUS", 1.0));
  for (Operation op : kOperations)
    dxf.writeLayer(dw, DL_LayerData(operation_name(op), 0),
                   DL_Attributes("", operation_colour(op).aci, -3, "CONTINUOUS", 1.0));
  dw.tableEnd();

  dw.tableStyle(1);
  dxf.writeStyle(dw, DL_StyleData("Standard", 0, 0.0, 1.0, 0.0, 0, 2.5, "txt", ""));
  dw.tableEnd();

  dxf.writeView(dw);
  dxf.writeUcs(dw);

  dw.tableAppid(1);
  dxf.writeAppid(dw, "ACAD");
  dw.tableEnd();

  dxf.writeDimStyle(dw, 2.5, 0.625, 0.625, 0.625, 2.5);
  dxf.writeBlockRecord(dw);
  dw.tableEnd();
  dw.sectionEnd();

  // BLOCKS: the model and paper space blocks R2000 requires.
  dw.sectionBlocks();
  dxf.writeBlock(dw, DL_BlockData("*Model_Space", 0, 0.0, 0.0, 0.0));
  dxf.writeEndBlock(dw, "*Model_Space");
  dxf.writeBlock(dw, DL_BlockData("*Paper_Space", 0, 0.0, 0.0, 0.0));
  dxf.writeEndBlock(dw, "*Paper_Space");
  dxf.writeBlock(dw, DL_BlockData("*Paper_Space0", 0, 0.0, 0.0, 0.0));
  dxf.writeEndBlock(dw, "*Paper_Space0");
  dw.sectionEnd();

  // ENTITIES: per operation (the order a job runs them), one LWPOLYLINE per path; colour and
  // linetype BYLAYER, so the layer decides.
  dw.sectionEntities();
  for (Operation op : kOperations) {
    const DL_Attributes attributes(operation_name(op), 256, -1, "BYLAYER", 1.0);
    for (const SheetPath& path : s.paths) {
      if (path.operation != op || path.line.points.size() < 2) continue;
      const auto& pts = path.line.points;
      dxf.writePolyline(dw,
                        DL_PolylineData(static_cast<int>(pts.size()), 0, 0,
                                        path.line.closed ? 1 : 0),
                        attributes);
      for (const Vec2& p : pts) dxf.writeVertex(dw, DL_VertexData(p.x, p.y, 0.0, 0.0));
      dxf.writePolylineEnd(dw);
    }
  }
  dw.sectionEnd();

  dxf.writeObjects(dw);
  dxf.writeObjectsEnd(dw);
  dw.dxfEOF();
  return dw.take();
}

}  // namespace crdbrd::layout
