// The 3MF reader (3D Manufacturing Format: a ZIP package of XML model parts), with Debian's lib3mf
// 1.8 and its C interface. Only this file includes lib3mf. Before lib3mf sees the archive, its
// table of contents is read here, so that a ZIP that is not 3MF, a damaged one and one whose model
// would unpack to gigabytes get their own messages.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <Model/COM/NMR_DLLInterfaces.h>

#include "mesh_io_common.hpp"

namespace crdbrd::mesh_io {

namespace {

const std::string kRedo = "; re-export the 3MF file";

/// Model XML that is unpacked at most (lib3mf holds the whole model in memory).
constexpr std::uint64_t kMaxModelBytes = std::uint64_t{1} << 30;
/// Triangles the build may place in all (components can repeat a mesh many times over).
constexpr std::uint64_t kMaxTriangles = 50'000'000;
/// Components inside components, at most (deeper is a cycle or a bomb).
constexpr int kMaxDepth = 32;

// ------------------------------------------------------------------------------------------------
// The ZIP table of contents (central directory), read without lib3mf.

std::uint64_t le(std::string_view d, std::size_t at, int bytes) {
  std::uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(d[at + static_cast<std::size_t>(i)]);
  return v;
}

struct ZipEntry {
  std::string name;
  std::uint64_t size = 0;  // uncompressed, as the directory says
};

std::vector<ZipEntry> zip_directory(std::string_view d, const std::string& path) {
  auto damaged = [&](const std::string& what) {
    fail(ExitCode::bad_format, path, "is a damaged ZIP archive (" + what + "); the file is truncated or corrupt" + kRedo);
  };
  // The end-of-central-directory record: 22 bytes and a comment of up to 65,535 bytes at the end.
  if (d.size() < 22) damaged("too short for a ZIP archive");
  std::size_t eocd = std::string_view::npos;
  const std::size_t lowest = d.size() >= 22 + 65535 ? d.size() - 22 - 65535 : 0;
  for (std::size_t i = d.size() - 22 + 1; i-- > lowest;)
    if (d.compare(i, 4, "PK\x05\x06") == 0) {
      eocd = i;
      break;
    }
  if (eocd == std::string_view::npos) damaged("it has no end-of-archive record");
  std::uint64_t count = le(d, eocd + 10, 2), dir_size = le(d, eocd + 12, 4), dir_at = le(d, eocd + 16, 4);
  if (count == 0xFFFF || dir_size == 0xFFFFFFFF || dir_at == 0xFFFFFFFF) {  // ZIP64
    if (eocd < 20 || d.compare(eocd - 20, 4, "PK\x06\x07") != 0) damaged("its ZIP64 locator is missing");
    const std::uint64_t z = le(d, eocd - 20 + 8, 8);
    if (z > d.size() - 56 || d.compare(z, 4, "PK\x06\x06") != 0) damaged("its ZIP64 end record is missing");
    count = le(d, z + 32, 8);
    dir_size = le(d, z + 40, 8);
    dir_at = le(d, z + 48, 8);
  }
  if (dir_at > d.size() || dir_size > d.size() - dir_at) damaged("its table of contents lies outside the file");
  if (count > dir_size / 46) damaged("its table of contents is too short for the " + group(count) + " entries it declares");
  std::vector<ZipEntry> entries;
  entries.reserve(count);
  std::size_t p = dir_at;
  const std::size_t dir_end = dir_at + dir_size;
  for (std::uint64_t i = 0; i < count; ++i) {
    if (dir_end - p < 46 || d.compare(p, 4, "PK\x01\x02") != 0)
      damaged("entry " + std::to_string(i) + " of its table of contents is unreadable");
    const std::size_t name_len = le(d, p + 28, 2), extra_len = le(d, p + 30, 2), comment_len = le(d, p + 32, 2);
    if (dir_end - p - 46 < name_len + extra_len + comment_len)
      damaged("entry " + std::to_string(i) + " of its table of contents is cut short");
    ZipEntry e{std::string(d.substr(p + 46, name_len)), le(d, p + 24, 4)};
    if (e.size == 0xFFFFFFFF) {  // the real size is in the ZIP64 extra field (id 1), first
      for (std::size_t x = p + 46 + name_len, xe = x + extra_len; x + 4 <= xe;) {
        const std::size_t id = le(d, x, 2), len = le(d, x + 2, 2);
        if (id == 1 && len >= 8 && x + 4 + 8 <= xe) e.size = le(d, x + 4, 8);
        x += 4 + len;
      }
    }
    entries.push_back(std::move(e));
    p += 46 + name_len + extra_len + comment_len;
  }
  return entries;
}

bool ends_with_nocase(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && iequals(s.substr(s.size() - suffix.size()), suffix);
}

/// Refuses a ZIP without a 3D model part, and one whose model parts unpack to too much.
void check_package(std::string_view data, const std::string& path) {
  const std::vector<ZipEntry> entries = zip_directory(data, path);
  std::uint64_t model_bytes = 0;
  bool model = false;
  std::string names;
  for (const ZipEntry& e : entries) {
    if (ends_with_nocase(e.name, ".model")) {
      model = true;
      model_bytes += std::min<std::uint64_t>(e.size, kMaxModelBytes + 1);
    }
    if (names.size() < 80) names += (names.empty() ? "" : ", ") + quoted(e.name);
  }
  if (!model)
    fail(ExitCode::bad_format, path,
         entries.empty()
             ? std::string("is an empty ZIP archive, not a 3MF file; export the mesh as 3MF, OFF, STL, OBJ or PLY")
             : "is a ZIP archive but not a 3MF file: it holds " + count_of(entries.size(), "file") + " (" + names +
                   (entries.size() > 3 ? ", ..." : "") +
                   ") and no 3D model part (3D/3dmodel.model); export the mesh as 3MF, OFF, STL, OBJ or PLY");
  if (model_bytes > kMaxModelBytes)
    fail(ExitCode::bad_format, path,
         "its 3D model parts unpack to more than " + group(kMaxModelBytes >> 20) +
             " MiB of XML, more than crdbrd reads; simplify the mesh (a few million triangles are plenty for "
             "cardboard) and export it again");
}

// ------------------------------------------------------------------------------------------------
// lib3mf

using namespace NMR;

/// Releases a lib3mf object when it goes out of scope.
struct Handle {
  PLib3MFBase* p = nullptr;
  Handle() = default;
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() {
    if (p) lib3mf_release(p);
  }
  PLib3MFBase** out() { return &p; }
};

/// 3x4 affine transform, row-major: p' = M [x y z 1]^T (lib3mf's m_fFields[row][column]).
using Affine = std::array<std::array<double, 4>, 3>;

Affine identity() {
  Affine m{};
  for (int i = 0; i < 3; ++i) m[i][i] = 1;
  return m;
}
Affine from_lib3mf(const MODELTRANSFORM& t) {
  Affine m{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) m[i][j] = t.m_fFields[i][j];
  return m;
}
/// a ∘ b: b is applied first.
Affine compose(const Affine& a, const Affine& b) {
  Affine m{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 4; ++j) {
      double s = j == 3 ? a[i][3] : 0;
      for (int k = 0; k < 3; ++k) s += a[i][k] * b[k][j];
      m[i][j] = s;
    }
  }
  return m;
}
Vec3 apply(const Affine& m, double x, double y, double z) {
  return {m[0][0] * x + m[0][1] * y + m[0][2] * z + m[0][3], m[1][0] * x + m[1][1] * y + m[1][2] * z + m[1][3],
          m[2][0] * x + m[2][1] * y + m[2][2] * z + m[2][3]};
}

struct Unit {
  const char* name;
  double mm;
};
Unit unit_of(DWORD u) {
  switch (u) {
    case MODELUNIT_MICROMETER: return {"micron", 0.001};
    case MODELUNIT_MILLIMETER: return {"millimeter", 1};
    case MODELUNIT_CENTIMETER: return {"centimeter", 10};
    case MODELUNIT_INCH: return {"inch", 25.4};
    case MODELUNIT_FOOT: return {"foot", 304.8};
    case MODELUNIT_METER: return {"meter", 1000};
    default: return {nullptr, 0};
  }
}

const char* type_name(DWORD t) {
  switch (t) {
    case MODELOBJECTTYPE_SUPPORT: return "support";
    case MODELOBJECTTYPE_SOLIDSUPPORT: return "solid support";
    case MODELOBJECTTYPE_SURFACE: return "surface";
    case MODELOBJECTTYPE_OTHER: return "other";
    default: return "model";
  }
}

class Reader3mf {
 public:
  Reader3mf(RawMesh& m, const std::string& path) : m_(m), path_(path) {}

  /// Fails with lib3mf's own message for the last call on `obj`.
  [[noreturn]] void failed(PLib3MFBase* obj, const std::string& doing) {
    DWORD code = 0;
    LPCSTR msg = nullptr;
    if (obj) lib3mf_getlasterror(obj, &code, &msg);
    char hex[16];
    std::snprintf(hex, sizeof hex, "0x%X", static_cast<unsigned>(code));
    fail(ExitCode::bad_format, path_,
         "cannot " + doing + ": lib3mf says \"" + std::string(msg && *msg ? msg : "unknown error") + "\" (error " +
             hex + "); the file is damaged or uses 3MF features crdbrd cannot read" + kRedo);
  }
  void check(HRESULT r, PLib3MFBase* obj, const std::string& doing) {
    if (r != LIB3MF_OK) failed(obj, doing);
  }

  /// Appends `obj` (a mesh, or components of meshes) placed by `where`, in model units.
  void add_object(PLib3MFBase* obj, const Affine& where, int depth) {
    if (depth > kMaxDepth)
      fail(ExitCode::bad_format, path_,
           "its components nest more than " + std::to_string(kMaxDepth) + " levels deep (an object that contains itself?)" +
               kRedo);
    BOOL is_mesh = 0, is_components = 0;
    check(lib3mf_object_ismeshobject(obj, &is_mesh), obj, "read an object");
    check(lib3mf_object_iscomponentsobject(obj, &is_components), obj, "read an object");
    if (is_mesh) {
      add_mesh(obj, where);
    } else if (is_components) {
      DWORD n = 0;
      check(lib3mf_componentsobject_getcomponentcount(obj, &n), obj, "read a components object");
      for (DWORD i = 0; i < n; ++i) {
        Handle comp, child;
        check(lib3mf_componentsobject_getcomponent(obj, i, comp.out()), obj, "read a component");
        check(lib3mf_component_getobjectresource(comp.p, child.out()), comp.p, "read a component's object");
        BOOL has = 0;
        check(lib3mf_component_hastransform(comp.p, &has), comp.p, "read a component's transform");
        Affine t = identity();
        if (has) {
          MODELTRANSFORM mt{};
          check(lib3mf_component_gettransform(comp.p, &mt), comp.p, "read a component's transform");
          t = from_lib3mf(mt);
        }
        add_object(child.p, compose(where, t), depth + 1);
      }
    }
  }

  void add_mesh(PLib3MFBase* obj, const Affine& where) {
    DWORD nv = 0, nt = 0;
    check(lib3mf_meshobject_getvertexcount(obj, &nv), obj, "read a mesh");
    check(lib3mf_meshobject_gettrianglecount(obj, &nt), obj, "read a mesh");
    if (nt == 0) return;
    meshes_ += 1;
    if (m_.triangles.size() + std::uint64_t{nt} > kMaxTriangles || m_.vertices.size() + std::uint64_t{nv} > kNone - 1)
      fail(ExitCode::bad_format, path_,
           "its build places more than " + count_of(kMaxTriangles, "triangle") +
               " (its components repeat meshes), more than crdbrd reads; simplify the model" + kRedo);
    vbuf_.resize(nv);
    tbuf_.resize(nt);
    DWORD got = 0;
    check(lib3mf_meshobject_getvertices(obj, vbuf_.data(), nv, &got), obj, "read a mesh's vertices");
    check(lib3mf_meshobject_gettriangleindices(obj, tbuf_.data(), nt, &got), obj, "read a mesh's triangles");
    const auto base = static_cast<std::uint32_t>(m_.vertices.size());
    for (const MODELMESHVERTEX& v : vbuf_) {
      const Vec3 p = apply(where, v.m_fPosition[0], v.m_fPosition[1], v.m_fPosition[2]);
      if (!finite(p))
        fail(ExitCode::bad_format, path_, "a vertex has a non-finite coordinate " + fmt_point(p) + kRedo);
      m_.vertices.push_back(p);
    }
    for (const MODELMESHTRIANGLE& t : tbuf_) {
      for (DWORD i : t.m_nIndices)
        if (i >= nv)
          fail(ExitCode::bad_format, path_,
               "a triangle refers to vertex " + std::to_string(i) + " of a mesh with " + count_of(nv, "vertex") + kRedo);
      m_.triangles.push_back({base + t.m_nIndices[0], base + t.m_nIndices[1], base + t.m_nIndices[2]});
    }
  }

  void read(std::string_view data) {
    Handle model, reader, items;
    if (lib3mf_createmodel(model.out()) != LIB3MF_OK)
      fail(ExitCode::bad_format, path_, "lib3mf could not start (out of memory?)");
    check(lib3mf_model_queryreader(model.p, MODELREADERCLASS_3MF, reader.out()), model.p, "read 3MF");
    // lib3mf only reads the buffer; its interface just lacks the const.
    auto* bytes = reinterpret_cast<BYTE*>(const_cast<char*>(data.data()));
    check(lib3mf_reader_readfrombuffer(reader.p, bytes, data.size()), reader.p, "read the 3MF package");
    DWORD lib_warnings = 0;
    if (lib3mf_reader_getwarningcount(reader.p, &lib_warnings) == LIB3MF_OK && lib_warnings > 0) {
      char text[256] = "";
      DWORD code = 0;
      ULONG needed = 0;
      lib3mf_reader_getwarningutf8(reader.p, 0, &code, text, sizeof text, &needed);
      m_.warnings.push_back("lib3mf reported " + count_of(lib_warnings, "warning") + " while reading the package" +
                            (text[0] ? std::string(", the first: \"") + text + "\"" : std::string()));
    }

    DWORD unit_code = 0;
    check(lib3mf_model_getunit(model.p, &unit_code), model.p, "read the model's unit");
    const Unit unit = unit_of(unit_code);
    if (!unit.name)
      fail(ExitCode::bad_format, path_, "the model's unit (code " + std::to_string(unit_code) + ") is unknown" + kRedo);

    check(lib3mf_model_getbuilditems(model.p, items.out()), model.p, "read the build items");
    std::size_t item_count = 0;
    std::vector<std::string> skipped;
    for (;;) {
      BOOL more = 0;
      check(lib3mf_builditemiterator_movenext(items.p, &more), items.p, "read the build items");
      if (!more) break;
      ++item_count;
      Handle item, obj;
      check(lib3mf_builditemiterator_getcurrent(items.p, item.out()), items.p, "read a build item");
      check(lib3mf_builditem_getobjectresource(item.p, obj.out()), item.p, "read a build item's object");
      DWORD type = 0;
      check(lib3mf_object_gettype(obj.p, &type), obj.p, "read an object's type");
      if (type != MODELOBJECTTYPE_MODEL) {  // supports, surfaces: not part of the shape
        skipped.push_back(type_name(type));
        continue;
      }
      BOOL has = 0;
      check(lib3mf_builditem_hasobjecttransform(item.p, &has), item.p, "read a build item's transform");
      Affine where = identity();
      if (has) {
        MODELTRANSFORM mt{};
        check(lib3mf_builditem_getobjecttransform(item.p, &mt), item.p, "read a build item's transform");
        where = from_lib3mf(mt);
      }
      add_object(obj.p, where, 0);
    }
    if (item_count == 0)
      fail(ExitCode::bad_format, path_,
           "the 3MF model's build is empty (no build items): there is nothing to read; place the object on the "
           "build plate and export it again");
    if (m_.triangles.empty())
      fail(ExitCode::bad_format, path_,
           "the 3MF model's build holds no mesh with triangles" +
               (skipped.empty() ? std::string() : " (only " + count_of(skipped.size(), "object") + " of type " + skipped[0] + ")") +
               "; export the mesh itself" + kRedo);
    if (!skipped.empty())
      m_.warnings.push_back("skipped " + count_of(skipped.size(), "build item") + " whose object is not a model (" +
                            skipped[0] + (skipped.size() > 1 ? ", ..." : "") + ")");
    if (meshes_ > 1)
      m_.warnings.push_back("merged the " + group(meshes_) + " meshes placed by the 3MF build into one");
    if (unit.mm != 1) {
      for (Vec3& v : m_.vertices) v = v * unit.mm;
      m_.warnings.push_back(std::string("units: ") + unit.name + ", converted to mm");
    }
  }

 private:
  RawMesh& m_;
  const std::string& path_;
  std::size_t meshes_ = 0;
  std::vector<MODELMESHVERTEX> vbuf_;
  std::vector<MODELMESHTRIANGLE> tbuf_;
};

}  // namespace

bool looks_zip(std::string_view data) {
  return data.starts_with("PK\x03\x04") || data.starts_with("PK\x05\x06");
}

RawMesh read_3mf(std::string_view data, const std::string& path) {
  if (!looks_zip(data))
    fail(ExitCode::bad_format, path,
         "is not a ZIP archive, so not a 3MF file (a 3MF file is a ZIP package) although its name says so; "
         "the file is damaged or is not 3MF" + kRedo);
  check_package(data, path);
  RawMesh m;
  m.format = "3mf";
  try {
    Reader3mf(m, path).read(data);
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    fail(ExitCode::bad_format, path, "out of memory while reading the 3MF model; simplify the mesh" + kRedo);
  } catch (const std::exception& e) {
    fail(ExitCode::bad_format, path, std::string("cannot read the 3MF package: ") + e.what() + kRedo);
  }
  return m;
}

}  // namespace crdbrd::mesh_io
