#include "vdb_bake/export/usd_export.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <set>
#include <string_view>

#include <glm/glm.hpp>

#include "vdb_bake/util/openvdb.h"

#include "vdb_bake/cache/display_grids.h"
#include "vdb_bake/util/error.h"
#include "vdb_bake/vdbio/metadata_keys.h"
#include "vdb_bake/vdbio/vdb_file.h"

namespace vdb_bake {

namespace {

namespace fs = std::filesystem;

// The density grid has one name in every style (docs/CACHE_FORMAT.md, "Display grids"); the
// other two are named by the file's metadata (vdbio/metadata_keys.h).
constexpr const char* kDensityGrid = "density";

// The prims every stage has (usd_export.h lists the layout).
constexpr const char* kLooks = "/World/Looks";
constexpr const char* kVolume = "/World/Bake";

// Length of the next UTF-8 sequence at s[i] (1-4), or 0 when the bytes there are not UTF-8
// (an overlong form, a surrogate, beyond U+10FFFF, a truncated sequence).
size_t utf8Length(std::string_view s, size_t i) {
    const auto b = [&](size_t k) { return static_cast<unsigned char>(s[k]); };
    const unsigned char c = b(i);
    if (c < 0x80) return 1;
    size_t n = 0;
    uint32_t cp = 0;
    if ((c & 0xe0) == 0xc0)
        n = 2, cp = c & 0x1f;
    else if ((c & 0xf0) == 0xe0)
        n = 3, cp = c & 0x0f;
    else if ((c & 0xf8) == 0xf0)
        n = 4, cp = c & 0x07;
    else
        return 0;
    if (i + n > s.size()) return 0;
    for (size_t k = 1; k < n; ++k) {
        if ((b(i + k) & 0xc0) != 0x80) return 0;
        cp = (cp << 6) | (b(i + k) & 0x3f);
    }
    static constexpr uint32_t kMin[5] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < kMin[n] || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff)) return 0;
    return n;
}

bool isControl(unsigned char c) {
    return c < 0x20 || c == 0x7f;
}

// A float as the shortest text that reads back as the same float ("0.8", "555", "1e-05").
void appendNumber(std::string& out, float v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}
void appendNumber(std::string& out, double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
}
void appendTuple(std::string& out, const glm::vec3& v) {
    out += '(';
    appendNumber(out, v.x);
    out += ", ";
    appendNumber(out, v.y);
    out += ", ";
    appendNumber(out, v.z);
    out += ')';
}
void appendTuple(std::string& out, const glm::vec2& v) {
    out += '(';
    appendNumber(out, v.x);
    out += ", ";
    appendNumber(out, v.y);
    out += ')';
}

// The .usda's text, written to the output's temporary file in chunks (a refined mesh of
// millions of triangles is hundreds of MB of text; it is never held whole).
class UsdaWriter {
public:
    UsdaWriter(AtomicOutput& out, const Interrupter* interrupter)
        : mOut(out), mInterrupter(interrupter) {
        mFd = ::open(out.tempPath().c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
        if (mFd < 0) throw InputError(out.finalPath() + ": cannot write: " + std::strerror(errno));
        mBuf.reserve(kChunk + 4096);
    }
    ~UsdaWriter() {
        if (mFd >= 0) ::close(mFd);
    }
    UsdaWriter(const UsdaWriter&) = delete;
    UsdaWriter& operator=(const UsdaWriter&) = delete;

    std::string& buf() { return mBuf; }
    // Flushes the buffer once it holds a chunk; called between array elements.
    void maybeFlush() {
        if (mBuf.size() >= kChunk) flush();
    }
    uint64_t close() {
        flush();
        const int fd = mFd;
        mFd = -1;
        if (::close(fd) != 0)
            throw InputError(mOut.finalPath() + ": cannot write: " + std::strerror(errno));
        return mBytes;
    }

private:
    static constexpr size_t kChunk = size_t(1) << 20;
    void flush() {
        if (mInterrupter) mInterrupter->check();
        writeAll(mFd, mBuf.data(), mBuf.size(), mOut.finalPath());
        mBytes += mBuf.size();
        mBuf.clear();
    }
    AtomicOutput& mOut;
    const Interrupter* mInterrupter;
    int mFd = -1;
    std::string mBuf;
    uint64_t mBytes = 0;
};

// An array attribute written element by element: `TYPE NAME = [e0, e1, ...]`, with the
// interpolation metadata when given.
template <typename Fn>
void writeArray(UsdaWriter& w, const std::string& indent, const std::string& decl, size_t count,
                Fn&& element, const char* interpolation = nullptr) {
    std::string& b = w.buf();
    b += indent + decl + " = [";
    for (size_t i = 0; i < count; ++i) {
        if (i) b += ", ";
        element(b, i);
        w.maybeFlush();
    }
    b += ']';
    if (interpolation) {
        b += " (\n" + indent + "    interpolation = \"" + interpolation + "\"\n" + indent + ")";
    }
    b += '\n';
}

const char* wrapToken(TextureRef::Wrap wrap) {
    switch (wrap) {
        case TextureRef::Wrap::Clamp:
            return "clamp";
        case TextureRef::Wrap::Mirror:
            return "mirror";
        case TextureRef::Wrap::Repeat:
            break;
    }
    return "repeat";
}

// vdb_bake decodes integer images as sRGB and float images as linear (docs/SCENE_FORMAT.md,
// "Colour space"); the extension tells which a texture file is.
const char* sourceColorSpace(const std::string& file) {
    std::string ext = fs::path(file).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext == ".exr" || ext == ".hdr" || ext == ".pfm" ? "raw" : "sRGB";
}

void checkFinite(const glm::vec3& v, const char* what, size_t index) {
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
        throw UsageError(std::string("USD export: ") + what + " " + std::to_string(index) +
                         " is not finite");
}

void checkMesh(const UsdMeshArrays& mesh, size_t materialCount) {
    const size_t tris = mesh.triangles.size;
    if (mesh.positions.size > size_t(std::numeric_limits<int32_t>::max()) ||
        tris > size_t(std::numeric_limits<int32_t>::max()) / 3)
        throw UsageError("USD export: " + std::to_string(tris) + " triangles, " +
                         std::to_string(mesh.positions.size) +
                         " points: more than USD's int indices hold");
    if (mesh.triangleMaterial.size != tris)
        throw UsageError("USD export: " + std::to_string(mesh.triangleMaterial.size) +
                         " triangle materials for " + std::to_string(tris) + " triangles");
    const auto corners = [&](size_t n, const char* what) {
        if (n != 0 && n != 3 * tris)
            throw UsageError(std::string("USD export: ") + std::to_string(n) + " " + what +
                             " for " + std::to_string(tris) + " triangles (3 per triangle)");
    };
    corners(mesh.cornerUV.size, "corner UVs");
    corners(mesh.cornerLight.size, "corner lights");
    corners(mesh.cornerAlbedo.size, "corner albedos");
    if (!mesh.cornerAlbedo.empty() && mesh.cornerLight.empty())
        throw UsageError("USD export: corner albedos given without corner lights");
    for (size_t i = 0; i < mesh.positions.size; ++i) checkFinite(mesh.positions[i], "point", i);
    for (size_t t = 0; t < tris; ++t) {
        for (uint32_t v : mesh.triangles[t])
            if (v >= mesh.positions.size)
                throw UsageError("USD export: triangle " + std::to_string(t) +
                                 " references point " + std::to_string(v) + " of " +
                                 std::to_string(mesh.positions.size));
        if (mesh.triangleMaterial[t] >= materialCount)
            throw UsageError("USD export: triangle " + std::to_string(t) + " has material " +
                             std::to_string(mesh.triangleMaterial[t]) + " of " +
                             std::to_string(materialCount));
    }
    for (size_t i = 0; i < mesh.cornerUV.size; ++i) {
        const glm::vec2 uv = mesh.cornerUV[i];
        if (std::isinf(uv.x) || std::isinf(uv.y))
            throw UsageError("USD export: corner UV " + std::to_string(i) + " is infinite");
    }
    for (size_t i = 0; i < mesh.cornerLight.size; ++i)
        checkFinite(mesh.cornerLight[i], "corner light", i);
    for (size_t i = 0; i < mesh.cornerAlbedo.size; ++i)
        checkFinite(mesh.cornerAlbedo[i], "corner albedo", i);
}

// A material's prims under /World/Looks/NAME.
struct MaterialPlan {
    std::string name;         // prim name
    std::string path;         // /World/Looks/NAME
    std::string textureFile;  // asset literal of the base-colour texture, or empty
};

void writeMaterial(std::string& b, const Material& m, const MaterialPlan& plan) {
    const std::string shader = plan.path + "/PreviewSurface";
    b += "        def Material \"" + plan.name + "\" (\n";
    b += "            customData = {\n";
    // customData key paths are ':'-separated dictionaries: vdb_bake:name is vdb_bake { name }.
    b += "                dictionary vdb_bake = {\n";
    b += "                    string name = " + usdQuotedString(m.name) + "\n";
    b += "                }\n";
    b += "            }\n";
    b += "        )\n        {\n";
    b += "            token outputs:surface.connect = <" + shader + ".outputs:surface>\n\n";
    b += "            def Shader \"PreviewSurface\"\n            {\n";
    b += "                uniform token info:id = \"UsdPreviewSurface\"\n";
    if (plan.textureFile.empty()) {
        b += "                color3f inputs:diffuseColor = ";
        appendTuple(b, m.albedo);
        b += '\n';
    } else {
        b += "                color3f inputs:diffuseColor.connect = <" + plan.path +
             "/BaseColor.outputs:rgb>\n";
    }
    b += "                color3f inputs:emissiveColor = ";
    appendTuple(b, m.emission);
    b += '\n';
    if (m.isLambert()) {
        // A Lambert surface has no specular layer: the specular workflow with a black F0 is
        // exactly that (the metallic workflow always adds a 4 % dielectric highlight).
        b += "                color3f inputs:specularColor = (0, 0, 0)\n";
        b += "                int inputs:useSpecularWorkflow = 1\n";
    } else {
        b += "                float inputs:ior = ";
        appendNumber(b, m.ior);
        b += "\n                float inputs:metallic = ";
        appendNumber(b, m.metallic);
        b += '\n';
    }
    b += "                float inputs:roughness = ";
    appendNumber(b, m.isLambert() ? 1.0f : m.roughness);
    b += "\n                token outputs:surface\n            }\n";
    if (!plan.textureFile.empty()) {
        b += "\n            def Shader \"BaseColor\"\n            {\n";
        b += "                uniform token info:id = \"UsdUVTexture\"\n";
        b += "                asset inputs:file = " + plan.textureFile + "\n";
        b += "                float4 inputs:scale = (";
        appendNumber(b, m.albedo.x);
        b += ", ";
        appendNumber(b, m.albedo.y);
        b += ", ";
        appendNumber(b, m.albedo.z);
        b += ", 1)\n";
        b += std::string("                token inputs:sourceColorSpace = \"") +
             sourceColorSpace(m.albedoTexture.file) + "\"\n";
        b += "                float2 inputs:st.connect = <" + plan.path +
             "/TexCoord.outputs:result>\n";
        b += std::string("                token inputs:wrapS = \"") +
             wrapToken(m.albedoTexture.wrapS) + "\"\n";
        b += std::string("                token inputs:wrapT = \"") +
             wrapToken(m.albedoTexture.wrapT) + "\"\n";
        b += "                float3 outputs:rgb\n            }\n";
        b += "\n            def Shader \"TexCoord\"\n            {\n";
        b += "                uniform token info:id = \"UsdPrimvarReader_float2\"\n";
        b += "                string inputs:varname = \"st\"\n";
        b += "                float2 outputs:result\n            }\n";
    }
    b += "        }\n";
}

}  // namespace

UsdMeshArrays usdMeshOfScene(const Scene& scene) {
    static_assert(sizeof(std::array<glm::vec2, 3>) == 3 * sizeof(glm::vec2),
                  "a triangle's UVs are three consecutive vec2");
    UsdMeshArrays m;
    m.positions = scene.positions;
    m.triangles = scene.triangles;
    m.triangleMaterial = scene.triangleMaterial;
    if (!scene.triangleUV.empty())
        m.cornerUV =
            ArrayView<glm::vec2>(scene.triangleUV.front().data(), 3 * scene.triangleUV.size());
    return m;
}

UsdVolumeSource usdVolumeOfBake(const std::string& vdbPath) {
    CheckedVdbFile file(vdbPath);
    const openvdb::MetaMap& meta = file.metadata();
    const auto stringMeta = [&](const char* key) -> std::string {
        const auto m = meta[key];
        const auto s = openvdb::DynamicPtrCast<const openvdb::StringMetadata>(m);
        return s ? s->value() : std::string();
    };
    const std::string emission = stringMeta(metaKey::kEmissionGrid);
    const std::string color = stringMeta(metaKey::kColorGrid);
    if (color.empty() || emission.empty())
        throw InputError(vdbPath + ": has no display grids (metadata '" + metaKey::kColorGrid +
                         "' and '" + metaKey::kEmissionGrid +
                         "' name none: not a vdb_bake cache of cache_format 2, or a kd-tree "
                         "photon map); export a bake of the octree backend");
    const auto grids = file.gridMetadata();
    const auto find = [&](const std::string& name, const char* valueType) {
        for (const auto& g : *grids) {
            if (g->getName() != name) continue;
            if (g->valueType() != valueType)
                throw InputError(vdbPath + ": display grid '" + name + "' has type " +
                                 g->valueType() + " (expected " + valueType + ")");
            return;
        }
        throw InputError(vdbPath + ": display grid '" + name + "' is missing");
    };
    UsdVolumeSource v;
    v.vdbPath = vdbPath;
    find(kDensityGrid, "float");
    v.fields.push_back({kDensityGrid, false, ""});
    find(emission, "vec3s");
    v.fields.push_back({emission, true, "Color"});
    find(color, "vec3s");
    v.fields.push_back({color, true, "Color"});
    return v;
}

std::string usdPrimName(const std::string& name) {
    std::string out;
    out.reserve(name.size() + 1);
    for (unsigned char c : name) out += std::isalnum(c) && c < 0x80 ? char(c) : '_';
    if (out.empty() || std::isdigit(static_cast<unsigned char>(out[0]))) out.insert(0, "_");
    return out;
}

std::vector<std::string> uniqueUsdPrimNames(const std::vector<std::string>& names,
                                            const std::vector<std::string>& reserved) {
    std::set<std::string> taken(reserved.begin(), reserved.end());
    std::vector<std::string> out;
    out.reserve(names.size());
    for (const std::string& n : names) {
        const std::string base = usdPrimName(n);
        std::string name = base;
        for (size_t k = 2; taken.count(name); ++k) name = base + "_" + std::to_string(k);
        taken.insert(name);
        out.push_back(name);
    }
    return out;
}

std::string usdQuotedString(const std::string& text) {
    static constexpr char kHex[] = "0123456789abcdef";
    std::string out = "\"";
    for (size_t i = 0; i < text.size();) {
        const auto c = static_cast<unsigned char>(text[i]);
        const size_t n = utf8Length(text, i);
        if (n > 1) {
            out.append(text, i, n);
            i += n;
            continue;
        }
        ++i;
        switch (c) {
            case '\\':
                out += "\\\\";
                continue;
            case '"':
                out += "\\\"";
                continue;
            case '\n':
                out += "\\n";
                continue;
            case '\t':
                out += "\\t";
                continue;
            case '\r':
                out += "\\r";
                continue;
            default:
                break;
        }
        if (n == 0 || isControl(c)) {
            out += "\\x";
            out += kHex[c >> 4];
            out += kHex[c & 15];
        } else {
            out += char(c);
        }
    }
    return out + "\"";
}

std::string usdAssetLiteral(const std::string& assetPath, const std::string& what) {
    for (size_t i = 0; i < assetPath.size();) {
        const size_t n = utf8Length(assetPath, i);
        if (n == 0)
            throw UsageError(what + " '" + conciseMessage(assetPath) +
                             "': not UTF-8, which a USD asset path must be");
        if (isControl(static_cast<unsigned char>(assetPath[i])))
            throw UsageError(what + " '" + conciseMessage(assetPath) +
                             "': holds a control character, which a USD asset path cannot");
        i += n;
    }
    if (assetPath.find("@@@") != std::string::npos)
        throw UsageError(what + " '" + assetPath +
                         "': holds \"@@@\", which a USD asset path cannot");
    if (assetPath.find('@') == std::string::npos) return "@" + assetPath + "@";
    return "@@@" + assetPath + "@@@";
}

std::string usdRelativeAssetPath(const std::string& target, const std::string& usdaPath) {
    std::error_code ec;
    const fs::path t = fs::weakly_canonical(fs::absolute(target), ec);
    const fs::path dir = fs::weakly_canonical(fs::absolute(usdaPath).parent_path(), ec);
    const fs::path rel = t.lexically_relative(dir);
    if (rel.empty()) return t.generic_string();
    const std::string s = rel.generic_string();
    if (s == ".." || s.rfind("../", 0) == 0) return s;
    return "./" + s;
}

UsdExportStats writeUsdStage(const std::string& usdaPath, const UsdMeshArrays& mesh,
                             const std::vector<Material>& materials, const UsdVolumeSource& volume,
                             const UsdExportOptions& options, const Interrupter* interrupter,
                             OutputGroup* group) {
    if (interrupter) interrupter->check();
    checkMesh(mesh, materials.size());
    if (!std::isfinite(options.metersPerUnit) || options.metersPerUnit <= 0)
        throw UsageError("USD export: metersPerUnit must be a finite number > 0");
    if (volume.fields.empty()) throw UsageError("USD export: the volume has no fields");
    UsdExportStats stats;
    const size_t tris = mesh.triangles.size;

    // The materials some triangle uses, in index order: only they are written (an importer's
    // unused default material is not); subsets only when there are several.
    std::vector<std::vector<uint32_t>> facesOf(materials.size());
    for (size_t t = 0; t < tris; ++t) facesOf[mesh.triangleMaterial[t]].push_back(uint32_t(t));
    std::vector<size_t> used;
    for (size_t i = 0; i < materials.size(); ++i)
        if (!facesOf[i].empty()) used.push_back(i);

    // Names and asset paths first: a path that cannot be written refuses before any file.
    std::vector<std::string> materialNames;
    for (const Material& m : materials) materialNames.push_back(m.name);
    const std::vector<std::string> primNames = uniqueUsdPrimNames(materialNames);
    // Prim names from every material, so a material's name does not depend on which are used.
    std::vector<MaterialPlan> plans(materials.size());
    for (size_t i = 0; i < materials.size(); ++i) {
        plans[i].name = primNames[i];
        plans[i].path = std::string(kLooks) + "/" + primNames[i];
    }
    for (size_t i : used) {
        const Material& m = materials[i];
        if (m.isTextured()) {
            if (m.albedoTexture.embedded) {
                stats.notes.push_back("material '" + m.name + "': its base-colour texture " +
                                      m.albedoTexture.file +
                                      " is embedded in the scene file; the USD material has "
                                      "its albedo factor only");
            } else {
                plans[i].textureFile =
                    usdAssetLiteral(usdRelativeAssetPath(m.albedoTexture.file, usdaPath),
                                    "texture of material '" + m.name + "'");
                ++stats.textures;
            }
        }
        if (m.hasMetallicRoughnessMap())
            stats.notes.push_back("material '" + m.name +
                                  "': its metallic-roughness map is not written (the USD "
                                  "material has the factors)");
        if (m.hasEmissionMap())
            stats.notes.push_back("material '" + m.name +
                                  "': its emission texture is not written (the USD material "
                                  "has the emission factor)");
    }
    const std::string vdbAsset =
        usdAssetLiteral(usdRelativeAssetPath(volume.vdbPath, usdaPath), "bake file");
    std::vector<std::string> gridNames;
    for (const UsdVolumeField& f : volume.fields) gridNames.push_back(f.gridName);
    const std::vector<std::string> fieldPrims = uniqueUsdPrimNames(gridNames);

    writeOutput(usdaPath, interrupter, group, [&](AtomicOutput& out) {
        UsdaWriter w(out, interrupter);
        std::string& b = w.buf();
        b += "#usda 1.0\n(\n    defaultPrim = \"World\"\n";
        b += "    doc = " +
             usdQuotedString(
                 "vdb_bake USD export" +
                 (options.sceneFile.empty() ? std::string() : " of scene " + options.sceneFile) +
                 "; volume fields from " + volume.vdbPath) +
             "\n";
        b += "    metersPerUnit = ";
        appendNumber(b, options.metersPerUnit);
        // vdb_bake's scene space is Y-up (JSON scenes, glTF, the add-on's scenes).
        b += "\n    upAxis = \"Y\"\n)\n\n";
        b += "def Xform \"World\"\n{\n";

        b += "    def Scope \"Looks\"\n    {\n";
        for (size_t i : used) {
            if (i != used.front()) b += '\n';
            writeMaterial(b, materials[i], plans[i]);
            w.maybeFlush();
        }
        b += "    }\n\n";
        stats.materials = used.size();

        // The mesh.
        const bool subsets = used.size() > 1;
        b += "    def Mesh \"Scene\" (\n        prepend apiSchemas = [\"MaterialBindingAPI\"]\n"
             "    )\n    {\n";
        b += "        uniform bool doubleSided = 1\n";
        if (mesh.positions.size > 0) {
            glm::vec3 lo(std::numeric_limits<float>::max()), hi(-lo);
            for (size_t i = 0; i < mesh.positions.size; ++i) {
                lo = glm::min(lo, mesh.positions[i]);
                hi = glm::max(hi, mesh.positions[i]);
            }
            b += "        float3[] extent = [";
            appendTuple(b, lo);
            b += ", ";
            appendTuple(b, hi);
            b += "]\n";
        }
        writeArray(w, "        ", "int[] faceVertexCounts", tris,
                   [](std::string& s, size_t) { s += '3'; });
        writeArray(
            w, "        ", "int[] faceVertexIndices", 3 * tris,
            [&](std::string& s, size_t i) { s += std::to_string(mesh.triangles[i / 3][i % 3]); });
        if (!subsets && !used.empty())
            b += "        rel material:binding = <" + plans[used[0]].path + ">\n";
        // The geometric normal of each triangle at its three corners: vdb_bake shades flat.
        std::vector<glm::vec3> normals(tris);
        for (size_t t = 0; t < tris; ++t) {
            const auto& tri = mesh.triangles[t];
            const glm::dvec3 p0(mesh.positions[tri[0]]), p1(mesh.positions[tri[1]]),
                p2(mesh.positions[tri[2]]);
            const glm::dvec3 n = glm::cross(p1 - p0, p2 - p0);
            const double len = glm::length(n);
            // A degenerate triangle (no area) gets any unit normal: it covers nothing.
            normals[t] = len > 0 && std::isfinite(len) ? glm::vec3(n / len) : glm::vec3(0, 1, 0);
        }
        writeArray(
            w, "        ", "normal3f[] normals", 3 * tris,
            [&](std::string& s, size_t i) { appendTuple(s, normals[i / 3]); }, "faceVarying");
        b += "        uniform token orientation = \"rightHanded\"\n";
        writeArray(w, "        ", "point3f[] points", mesh.positions.size,
                   [&](std::string& s, size_t i) { appendTuple(s, mesh.positions[i]); });
        if (!mesh.cornerLight.empty()) {
            writeArray(
                w, "        ", "color3f[] primvars:displayColor", 3 * tris,
                [&](std::string& s, size_t i) {
                    const glm::vec3 albedo = mesh.cornerAlbedo.empty()
                                                 ? materials[mesh.triangleMaterial[i / 3]].albedo
                                                 : mesh.cornerAlbedo[i];
                    appendTuple(s, albedo * mesh.cornerLight[i]);
                },
                "faceVarying");
        }
        if (!mesh.cornerUV.empty()) {
            writeArray(
                w, "        ", "texCoord2f[] primvars:st", 3 * tris,
                [&](std::string& s, size_t i) {
                    glm::vec2 uv = mesh.cornerUV[i];
                    if (std::isnan(uv.x) || std::isnan(uv.y)) uv = glm::vec2(0.f);
                    appendTuple(s, uv);
                },
                "faceVarying");
        }
        if (!mesh.cornerLight.empty()) {
            writeArray(
                w, "        ", "color3f[] primvars:vdb_bake:light", 3 * tris,
                [&](std::string& s, size_t i) { appendTuple(s, mesh.cornerLight[i]); },
                "faceVarying");
        }
        b += "        uniform token subdivisionScheme = \"none\"\n";
        if (subsets) {
            // Every triangle has exactly one material: the subsets are a partition.
            b += "        uniform token subsetFamily:materialBind:familyType = \"partition\"\n";
            for (size_t i : used) {
                b += "\n        def GeomSubset \"" + plans[i].name +
                     "\" (\n            prepend apiSchemas = [\"MaterialBindingAPI\"]\n"
                     "        )\n        {\n";
                b += "            uniform token elementType = \"face\"\n";
                b += "            uniform token familyName = \"materialBind\"\n";
                writeArray(w, "            ", "int[] indices", facesOf[i].size(),
                           [&](std::string& s, size_t k) { s += std::to_string(facesOf[i][k]); });
                b += "            rel material:binding = <" + plans[i].path + ">\n";
                b += "        }\n";
                ++stats.subsets;
            }
        }
        b += "    }\n\n";

        // The volume: the bake's display grids, read from the .vdb by the client.
        b += "    def Volume \"Bake\"\n    {\n";
        for (size_t i = 0; i < volume.fields.size(); ++i)
            b += "        rel field:" + fieldPrims[i] + " = <" + kVolume + "/" + fieldPrims[i] +
                 ">\n";
        for (size_t i = 0; i < volume.fields.size(); ++i) {
            const UsdVolumeField& f = volume.fields[i];
            b += "\n        def OpenVDBAsset \"" + fieldPrims[i] + "\"\n        {\n";
            b += std::string("            token fieldDataType = \"") +
                 (f.vector ? "float3" : "float") + "\"\n";
            b += "            token fieldName = " + usdQuotedString(f.gridName) + "\n";
            b += "            asset filePath = " + vdbAsset + "\n";
            if (f.vector && !f.roleHint.empty())
                b += "            token vectorDataRoleHint = " + usdQuotedString(f.roleHint) + "\n";
            b += "        }\n";
        }
        b += "    }\n}\n";
        stats.bytes = w.close();
        out.finish(stats.bytes);
    });
    stats.points = mesh.positions.size;
    stats.triangles = tris;
    stats.fields = volume.fields.size();
    return stats;
}

}  // namespace vdb_bake
