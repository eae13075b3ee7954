// Tests of 3MF input (planner/src/mesh_3mf.cpp). The packages are built here: model XML written
// by the test and stored in a ZIP archive by a small writer below (independent of lib3mf), and,
// for the round trip of a real mesh, by lib3mf's own writer (deflate-compressed, as other programs
// write 3MF).
#include <gtest/gtest.h>
#include <unistd.h>

#include <Model/COM/NMR_DLLInterfaces.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "crdbrd/planner/error.hpp"
#include "crdbrd/planner/mesh.hpp"
#include "mesh_file_test.hpp"
#include "test_support.hpp"

namespace crdbrd {
namespace {

namespace fs = std::filesystem;
using mesh_test::has_warning;
using mesh_test::in_file_units;

// ------------------------------------------------------------------------------------------------
// A ZIP archive of stored (uncompressed) files.

std::uint32_t crc32(const std::string& s) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : s) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

std::string zip(const std::vector<std::pair<std::string, std::string>>& files) {
  std::string out, dir;
  auto le = [](std::string& o, std::uint64_t v, int bytes) {
    for (int i = 0; i < bytes; ++i) o += static_cast<char>((v >> (8 * i)) & 0xFF);
  };
  for (const auto& [name, data] : files) {
    const std::uint64_t offset = out.size();
    const std::uint32_t crc = crc32(data);
    le(out, 0x04034b50, 4);
    le(out, 20, 2), le(out, 0, 2), le(out, 0, 2), le(out, 0, 2), le(out, 0x21, 2);  // version, flags, stored, time, date
    le(out, crc, 4), le(out, data.size(), 4), le(out, data.size(), 4);
    le(out, name.size(), 2), le(out, 0, 2);
    out += name + data;
    le(dir, 0x02014b50, 4);
    le(dir, 20, 2), le(dir, 20, 2), le(dir, 0, 2), le(dir, 0, 2), le(dir, 0, 2), le(dir, 0x21, 2);
    le(dir, crc, 4), le(dir, data.size(), 4), le(dir, data.size(), 4);
    le(dir, name.size(), 2), le(dir, 0, 2), le(dir, 0, 2), le(dir, 0, 2), le(dir, 0, 2), le(dir, 0, 4);
    le(dir, offset, 4);
    dir += name;
  }
  const std::uint64_t dir_at = out.size();
  out += dir;
  le(out, 0x06054b50, 4);
  le(out, 0, 2), le(out, 0, 2), le(out, files.size(), 2), le(out, files.size(), 2);
  le(out, dir.size(), 4), le(out, dir_at, 4), le(out, 0, 2);
  return out;
}

// ------------------------------------------------------------------------------------------------
// 3MF model XML

const char* kContentTypes =
    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    "<Types xmlns=\"http://schemas.openxmlformats.org/package/2006/content-types\">"
    "<Default Extension=\"rels\" ContentType=\"application/vnd.openxmlformats-package.relationships+xml\"/>"
    "<Default Extension=\"model\" ContentType=\"application/vnd.ms-package.3dmanufacturing-3dmodel+xml\"/></Types>";
const char* kRels =
    "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    "<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\">"
    "<Relationship Target=\"/3D/3dmodel.model\" Id=\"rel0\" "
    "Type=\"http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel\"/></Relationships>";

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

/// <object> with a mesh.
std::string mesh_object(int id, const std::vector<Vec3>& v, const std::vector<std::array<std::uint32_t, 3>>& t,
                        const std::string& type = "model") {
  std::string s = "<object id=\"" + std::to_string(id) + "\" type=\"" + type + "\"><mesh><vertices>";
  for (const Vec3& p : v) s += "<vertex x=\"" + num(p.x) + "\" y=\"" + num(p.y) + "\" z=\"" + num(p.z) + "\"/>";
  s += "</vertices><triangles>";
  for (const auto& f : t)
    s += "<triangle v1=\"" + std::to_string(f[0]) + "\" v2=\"" + std::to_string(f[1]) + "\" v3=\"" + std::to_string(f[2]) + "\"/>";
  return s + "</triangles></mesh></object>";
}

std::string tetra_object(int id, const std::string& type = "model") {
  return mesh_object(id, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}, type);
}

/// The cube [lo, lo + side]^3 as 12 outward triangles.
std::string cube_object(int id, Vec3 lo, double side) {
  std::vector<Vec3> v;
  for (int i = 0; i < 8; ++i)
    v.push_back({lo.x + side * (i & 1), lo.y + side * ((i >> 1) & 1), lo.z + side * ((i >> 2) & 1)});
  std::vector<std::array<std::uint32_t, 3>> t;
  for (auto q : std::vector<std::array<std::uint32_t, 4>>{{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}}) {
    t.push_back({q[0], q[1], q[2]});
    t.push_back({q[0], q[2], q[3]});
  }
  return mesh_object(id, v, t);
}

std::string model(const std::string& unit, const std::string& resources, const std::string& build) {
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"" + unit +
         "\" xml:lang=\"en-US\" xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\"><resources>" +
         resources + "</resources><build>" + build + "</build></model>";
}

std::string package(const std::string& model_xml) {
  return zip({{"[Content_Types].xml", kContentTypes}, {"_rels/.rels", kRels}, {"3D/3dmodel.model", model_xml}});
}

class Mesh3mf : public mesh_test::MeshFileTest {};

/// The message of the bad-format error loading `path` throws.
std::string error_of(const std::string& path) { return mesh_test::load_error(path, ExitCode::bad_format); }

#define EXPECT_CONTAINS(haystack, needle) EXPECT_NE((haystack).find(needle), std::string::npos) << (haystack)

void expect_vec(Vec3 a, Vec3 b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

// ------------------------------------------------------------------------------------------------

TEST_F(Mesh3mf, InchesAndABuildTransform) {
  // x' = 2x + 10 (3MF writes the matrix by rows of the transposed: m00 m01 m02 ... m30 m31 m32).
  const std::string xml = model("inch", tetra_object(1), "<item objectid=\"1\" transform=\"2 0 0 0 1 0 0 0 1 10 0 0\"/>");
  MeshReport r;
  const Mesh m = load_mesh(write("tetra.3mf", package(xml)), in_file_units(), &r);
  EXPECT_EQ(r.format, "3mf");
  EXPECT_EQ(m.triangles.size(), 4u);
  EXPECT_TRUE(has_warning(r, "units: inch, converted to mm"));
  const double in = 25.4;
  expect_vec(m.bounds().min, {10 * in, 0, 0}, 1e-9);
  expect_vec(m.bounds().max, {12 * in, in, in}, 1e-9);
  EXPECT_NEAR(m.volume(), 2.0 / 6 * in * in * in, 1e-6);
}

TEST_F(Mesh3mf, EveryUnit) {
  for (auto [unit, mm] : std::vector<std::pair<std::string, double>>{
           {"micron", 0.001}, {"millimeter", 1}, {"centimeter", 10}, {"inch", 25.4}, {"foot", 304.8}, {"meter", 1000}}) {
    MeshReport r;
    const Mesh m = load_mesh(write("cube.3mf", package(model(unit, cube_object(1, {0, 0, 0}, 2), "<item objectid=\"1\"/>"))),
                             in_file_units(), &r);
    EXPECT_NEAR(m.bounds().max.x, 2 * mm, 1e-9 * mm) << unit;
    EXPECT_NEAR(m.volume(), 8 * mm * mm * mm, 1e-9 * mm * mm * mm) << unit;
    EXPECT_EQ(has_warning(r, "units: " + unit + ", converted to mm"), unit != "millimeter") << unit;
  }
}

TEST_F(Mesh3mf, ComponentsComposeWithTheBuildTransformAndItemsAreMerged) {
  // Object 2 holds the tetrahedron rotated 90 degrees about z (x -> y, y -> -x), then moved by
  // (0, 5, 0); its build item moves it by (1, 0, 0): the rotation comes first.
  const std::string comps =
      "<object id=\"2\" type=\"model\"><components>"
      "<component objectid=\"1\" transform=\"0 1 0 -1 0 0 0 0 1 0 5 0\"/></components></object>";
  std::string xml = model("millimeter", tetra_object(1) + comps, "<item objectid=\"2\" transform=\"1 0 0 0 1 0 0 0 1 1 0 0\"/>");
  MeshReport r;
  Mesh m = load_mesh(write("comp.3mf", package(xml)), in_file_units(), &r);
  expect_vec(m.bounds().min, {0, 5, 0}, 1e-9);
  expect_vec(m.bounds().max, {1, 6, 1}, 1e-9);
  EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-9);
  EXPECT_FALSE(r.flipped);
  // A second build item (a bigger cube, away from it): both are read, the largest is kept.
  xml = model("millimeter", tetra_object(1) + comps + cube_object(3, {20, 0, 0}, 2),
              "<item objectid=\"2\"/><item objectid=\"3\"/>");
  m = load_mesh(write("two.3mf", package(xml)), in_file_units(), &r);
  EXPECT_EQ(r.file_triangles, 16u);
  EXPECT_EQ(r.components, 2u);
  EXPECT_TRUE(has_warning(r, "merged the 2 meshes placed by the 3MF build into one"));
  EXPECT_NEAR(m.volume(), 8, 1e-9);
  EXPECT_EQ(m.bounds().min.x, 20);
}

TEST_F(Mesh3mf, DetectedByContentWhateverTheName) {
  MeshReport r;
  const Mesh m = load_mesh(write("model.bin", package(model("millimeter", tetra_object(1), "<item objectid=\"1\"/>"))),
                           in_file_units(), &r);
  EXPECT_EQ(r.format, "3mf");
  EXPECT_NEAR(m.volume(), 1.0 / 6, 1e-9);
}

TEST_F(Mesh3mf, DamagedAndWrongFiles) {
  const std::string good = package(model("millimeter", tetra_object(1), "<item objectid=\"1\"/>"));
  // Cut short: the table of contents at the end is gone.
  EXPECT_CONTAINS(error_of(write("cut.3mf", good.substr(0, good.size() / 2))),
                  "is a damaged ZIP archive (it has no end-of-archive record)");
  // The model part overwritten in the middle: lib3mf's own complaint, with the advice.
  std::string bad = good;
  const std::size_t at = bad.find("<triangles>");
  ASSERT_NE(at, std::string::npos);
  bad.replace(at, 11, "<<<<<<<<<<<");
  const std::string msg = error_of(write("bad.3mf", bad));
  EXPECT_CONTAINS(msg, "cannot read the 3MF package: lib3mf says");
  EXPECT_CONTAINS(msg, "re-export the 3MF file");
  // A ZIP that is not 3MF.
  EXPECT_CONTAINS(error_of(write("notes.zip", zip({{"readme.txt", "hello"}, {"data.csv", "1,2"}}))),
                  "is a ZIP archive but not a 3MF file: it holds 2 files ('readme.txt', 'data.csv') and no 3D model part");
  EXPECT_CONTAINS(error_of(write("empty.3mf", zip({}))), "is an empty ZIP archive, not a 3MF file");
  // Named .3mf but not a ZIP at all.
  EXPECT_CONTAINS(error_of(write("text.3mf", "this is not a zip archive at all\n")),
                  "is not a ZIP archive, so not a 3MF file");
  // No mesh to read: an empty build, a build of support only.
  EXPECT_CONTAINS(error_of(write("nobuild.3mf", package(model("millimeter", tetra_object(1), "")))),
                  "build is empty (no build items)");
  EXPECT_CONTAINS(error_of(write("support.3mf", package(model("millimeter", tetra_object(1, "support"),
                                                               "<item objectid=\"1\"/>")))),
                  "holds no mesh with triangles (only 1 object of type support)");
  EXPECT_CONTAINS(error_of(write("nomesh.3mf", package(model("millimeter", "", "")))), "build is empty");
}

// A CGAL mesh written as 3MF by lib3mf's writer (deflate-compressed) has the OFF's volume.
TEST_F(Mesh3mf, RoundTripOfARealMeshThroughLib3mfsWriter) {
  const std::string off = test_support::data_file("elephant.off");
  if (off.empty()) GTEST_SKIP() << "CRDBRD_TEST_DATA not set";
  MeshReport off_report;
  const Mesh src = load_mesh(off, in_file_units(), &off_report);
  using namespace NMR;
  PLib3MFModel* model = nullptr;
  ASSERT_EQ(lib3mf_createmodel(&model), LIB3MF_OK);
  PLib3MFModelMeshObject* mesh = nullptr;
  ASSERT_EQ(lib3mf_model_addmeshobject(model, &mesh), LIB3MF_OK);
  std::vector<MODELMESHVERTEX> v;
  for (const Vec3& p : src.vertices)
    v.push_back({{static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)}});
  std::vector<MODELMESHTRIANGLE> t;
  for (const auto& f : src.triangles) t.push_back({{f[0], f[1], f[2]}});
  ASSERT_EQ(lib3mf_meshobject_setgeometry(mesh, v.data(), static_cast<DWORD>(v.size()), t.data(), static_cast<DWORD>(t.size())),
            LIB3MF_OK);
  PLib3MFModelBuildItem* item = nullptr;
  ASSERT_EQ(lib3mf_model_addbuilditem(model, mesh, nullptr, &item), LIB3MF_OK);
  PLib3MFModelWriter* writer = nullptr;
  ASSERT_EQ(lib3mf_model_querywriter(model, "3mf", &writer), LIB3MF_OK);
  const std::string path = (dir_ / "elephant.3mf").string();
  ASSERT_EQ(lib3mf_writer_writetofileutf8(writer, path.c_str()), LIB3MF_OK);
  for (PLib3MFBase* p : {writer, item, mesh, model}) lib3mf_release(p);

  MeshReport r;
  const Mesh back = load_mesh(path, in_file_units(), &r);
  EXPECT_EQ(r.format, "3mf");
  EXPECT_EQ(back.triangles.size(), src.triangles.size());
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_NEAR(back.volume(), src.volume(), 1e-5 * std::abs(src.volume()));  // float coordinates
}

}  // namespace
}  // namespace crdbrd
