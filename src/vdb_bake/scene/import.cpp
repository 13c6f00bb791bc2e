#include "vdb_bake/scene/import.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "vdb_bake/util/error.h"

namespace fs = std::filesystem;

namespace vdb_bake {

namespace {

// Coordinates beyond this are rejected: products of two of them must stay finite in float
// and the voxel index of any point must fit in int32 at any sane voxel size.
constexpr double kMaxCoordinate = 1e15;

std::string lowerExtension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext;
}

void checkReadable(const std::string& path) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw InputError(path + ": no such file");
    if (fs::is_directory(path, ec)) throw InputError(path + ": is a directory, not a scene file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot open for reading");
    if (fs::file_size(path, ec) == 0) throw InputError(path + ": file is empty");
}

Material convertMaterial(const aiMaterial* am, bool isGltf) {
    Material m;
    aiString name;
    if (am->Get(AI_MATKEY_NAME, name) == AI_SUCCESS) m.name = name.C_Str();
    aiColor4D c;
    bool haveAlbedo = false;
    if (isGltf && am->Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS) {
        m.albedo = glm::vec3(c.r, c.g, c.b);
        haveAlbedo = true;
    }
    if (!haveAlbedo && am->Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS)
        m.albedo = glm::vec3(c.r, c.g, c.b);
    if (am->Get(AI_MATKEY_COLOR_EMISSIVE, c) == AI_SUCCESS) {
        m.emission = glm::vec3(c.r, c.g, c.b);
    }
    return m;
}

void validateMaterial(const std::string& path, const Material& m) {
    for (int k = 0; k < 3; ++k) {
        if (!std::isfinite(m.albedo[k]) || m.albedo[k] < 0.f || m.albedo[k] > 1.f)
            throw InputError(path + ": material '" + m.name + "' has albedo outside [0, 1]");
        if (!std::isfinite(m.emission[k]) || m.emission[k] < 0.f)
            throw InputError(path + ": material '" + m.name +
                             "' has negative or non-finite emission");
    }
}

// Assimp 5.2 does not read KHR_materials_emissive_strength, so it is taken from the glTF JSON
// (the .gltf file itself or the JSON chunk of a .glb). Index i is glTF material i, which is also
// Assimp's material i. Returns an empty vector when the file has no such extension.
std::vector<float> gltfEmissiveStrengths(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::string text;
    if (bytes.size() >= 20 && bytes.compare(0, 4, "glTF") == 0) {
        uint32_t chunkLength = 0, chunkType = 0;
        std::memcpy(&chunkLength, bytes.data() + 12, 4);
        std::memcpy(&chunkType, bytes.data() + 16, 4);
        if (chunkType != 0x4E4F534Au || 20ull + chunkLength > bytes.size())
            throw InputError(path + ": malformed glb (first chunk is not JSON)");
        text = bytes.substr(20, chunkLength);
    } else {
        text = std::move(bytes);
    }
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
    std::vector<float> out;
    if (!j.is_object() || !j.contains("materials") || !j["materials"].is_array()) return out;
    for (const auto& m : j["materials"]) {
        float s = 1.f;
        if (m.is_object() && m.contains("extensions")) {
            const auto& ext = m["extensions"];
            if (ext.is_object() && ext.contains("KHR_materials_emissive_strength")) {
                const auto& e = ext["KHR_materials_emissive_strength"];
                if (e.is_object() && e.contains("emissiveStrength") && e["emissiveStrength"].is_number())
                    s = e["emissiveStrength"].get<float>();
            }
        }
        out.push_back(s);
    }
    return out;
}

// Assimp 5.2's PLY reader loops forever on some malformed headers (found by fuzzing: a header
// whose end_header line is broken). Every PLY header is therefore checked here first, against
// the PLY grammar: "ply", one format line, then element/property/comment/obj_info lines, then
// end_header, all within the first 64 KiB; element and property lines have their exact shape
// and unique names (a second 'face' element made Assimp's triangulation abort the process).
// The data of an ASCII PLY file holds numbers only (Assimp reads nan and inf too): any other byte
// is refused here, before Assimp's reader turns it into faces that fail an ai_assert in its
// triangulation and abort the process (found by fuzzing: control bytes in a face list).
void checkPlyAsciiBody(const std::string& path, size_t offset, int firstLine, uint64_t expectedLines) {
    std::ifstream in(path, std::ios::binary);
    in.seekg(std::streamoff(offset));
    static const std::string kAllowed = "0123456789+-.eEnNaAiIfF \t\r\n";
    bool ok[256] = {};
    for (unsigned char ch : kAllowed) ok[ch] = true;
    std::vector<char> buf(1 << 16);
    int line = firstLine;
    uint64_t dataLines = 0;  // lines holding a number
    bool content = false;
    while (in) {
        in.read(buf.data(), std::streamsize(buf.size()));
        const size_t n = size_t(in.gcount());
        for (size_t i = 0; i < n; ++i) {
            const unsigned char ch = static_cast<unsigned char>(buf[i]);
            if (ch == '\n') {
                ++line;
                dataLines += content;
                content = false;
            } else if (ch != ' ' && ch != '\t' && ch != '\r') {
                content = true;
            }
            if (!ok[ch]) {
                char hex[8];
                std::snprintf(hex, sizeof hex, "0x%02x", unsigned(ch));
                throw InputError(path + ": malformed PLY data: line " + std::to_string(line) +
                                 ": byte " + hex + " in an ASCII PLY file (numbers only)");
            }
        }
    }
    dataLines += content;
    // One line per element instance, as every exporter writes them: a count that does not match
    // the data made Assimp's reader build faces past its vertices (fuzzing: an abort in its
    // triangulation, SIGBUS in other steps).
    if (dataLines != expectedLines)
        throw InputError(path + ": malformed PLY data: the header announces " +
                         std::to_string(expectedLines) + " element lines, the file has " +
                         std::to_string(dataLines));
}

bool isPlyType(const std::string& t) {
    static const std::set<std::string> kTypes = {
        "char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8", "uint8",
        "int16", "uint16", "int32", "uint32", "float32", "float64"};
    return kTypes.count(t) > 0;
}

void checkPlyHeader(const std::string& path) {
    constexpr size_t kMaxHeader = 64 * 1024;
    std::ifstream in(path, std::ios::binary);
    std::string head(kMaxHeader, '\0');
    in.read(head.data(), std::streamsize(head.size()));
    head.resize(size_t(in.gcount()));
    auto bad = [&](int line, const std::string& why) {
        throw InputError(path + ": malformed PLY header: line " + std::to_string(line) + ": " + why);
    };
    size_t pos = 0;
    bool haveFormat = false, ascii = false;
    uint64_t elementLines = 0;  // sum of the element counts
    std::set<std::string> elements, properties;  // names so far; properties of the current element
    for (int line = 1;; ++line) {
        const size_t nl = head.find('\n', pos);
        if (nl == std::string::npos)
            throw InputError(path + ": malformed PLY header: no end_header line in the first 64 KiB");
        std::string text = head.substr(pos, nl - pos);
        pos = nl + 1;
        if (!text.empty() && text.back() == '\r') text.pop_back();
        std::istringstream words(text);
        std::string key;
        words >> key;
        const bool freeText = key == "comment" || key == "obj_info";  // may hold UTF-8
        for (unsigned char ch : text)
            if ((ch < 0x20 && ch != '\t') || ch == 0x7f) bad(line, "control character");
            else if (ch > 0x7f && !freeText) bad(line, "non-ASCII byte");
        if (line == 1) {
            if (text != "ply") bad(1, "the file must start with a 'ply' line");
            continue;
        }
        if (key == "end_header") {
            if (!haveFormat) bad(line, "end_header before the format line");
            if (ascii) checkPlyAsciiBody(path, pos, line + 1, elementLines);
            return;
        }
        if (key == "format") {
            std::string kind, version;
            words >> kind >> version;
            if (kind != "ascii" && kind != "binary_little_endian" && kind != "binary_big_endian")
                bad(line, "unknown format '" + kind + "'");
            if (version != "1.0") bad(line, "unsupported PLY version '" + version + "'");
            haveFormat = true;
            ascii = kind == "ascii";
        } else if (key == "element") {
            std::string name, count, extra;
            words >> name >> count >> extra;
            if (name.empty() || count.empty() || !extra.empty() ||
                count.find_first_not_of("0123456789") != std::string::npos || count.size() > 12)
                bad(line, "expected 'element NAME COUNT'");
            if (!elements.insert(name).second) bad(line, "element '" + name.substr(0, 40) + "' appears twice");
            elementLines += std::stoull(count);
            properties.clear();
        } else if (key == "property") {
            std::string type, name, extra;
            words >> type;
            if (elements.empty()) bad(line, "property before any element");
            if (type == "list") {
                std::string countType, itemType;
                words >> countType >> itemType >> name >> extra;
                if (!isPlyType(countType) || !isPlyType(itemType) || name.empty() || !extra.empty())
                    bad(line, "expected 'property list COUNT_TYPE ITEM_TYPE NAME'");
            } else {
                words >> name >> extra;
                if (!isPlyType(type) || name.empty() || !extra.empty()) bad(line, "expected 'property TYPE NAME'");
            }
            if (!properties.insert(name).second) bad(line, "property '" + name.substr(0, 40) + "' appears twice");
        } else if (key != "comment" && key != "obj_info") {
            bad(line, "unknown keyword '" + key.substr(0, 40) + "'");
        }
    }
}

// The first bytes of @p path (up to @p n).
std::string fileHead(const std::string& path, size_t n) {
    std::ifstream in(path, std::ios::binary);
    std::string head(n, '\0');
    in.read(head.data(), std::streamsize(n));
    head.resize(size_t(in.gcount()));
    return head;
}

// When no importer claims a file by its extension (a .glb without the binary glTF magic, a .gltf
// that is not JSON), Assimp 5.2 tries every importer on the content, so a PLY header reaches the
// PLY reader whatever the file is called (found by fuzzing: a PLY named .glb hung it like the
// header below). So: a .glb must start with the 'glTF' magic, and any file that starts like a PLY
// file ("ply", as Assimp's PLY reader requires) gets the PLY header check.
void checkFormatMatchesExtension(const std::string& path) {
    const std::string ext = lowerExtension(path);
    const std::string head = fileHead(path, 4);
    if (ext == ".glb" && head != "glTF")
        throw InputError(path + ": not a binary glTF file (it does not start with the 'glTF' magic)");
    std::string magic = head.substr(0, 3);
    for (char& ch : magic) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    if (ext == ".ply" || magic == "ply") checkPlyHeader(path);
}

}  // namespace

bool isMeshExtension(const std::string& path) {
    std::string ext = lowerExtension(path);
    return ext == ".obj" || ext == ".ply" || ext == ".gltf" || ext == ".glb";
}

Scene importMesh(const std::string& path, const glm::dmat4& transform) {
    checkReadable(path);
    if (!isMeshExtension(path))
        throw InputError(path + ": unsupported format '" + lowerExtension(path) +
                         "' (supported: .obj, .ply, .gltf, .glb, .json)");
    const bool isGltf = lowerExtension(path) == ".gltf" || lowerExtension(path) == ".glb";
    checkFormatMatchesExtension(path);

    Assimp::Importer importer;
    // Keep points and lines out of the mesh list; we only want triangles.
    importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
    const unsigned flags = aiProcess_Triangulate | aiProcess_PreTransformVertices |
                           aiProcess_SortByPType | aiProcess_ValidateDataStructure;
    const aiScene* as = importer.ReadFile(path, flags);
    if (!as) {
        std::string why = importer.GetErrorString();
        why = conciseMessage(why);
        if (why.empty()) why = "unknown import error";
        throw InputError(path + ": cannot import: " + why);
    }
    if (as->mFlags & AI_SCENE_FLAGS_INCOMPLETE)
        throw InputError(path + ": file is incomplete or malformed");

    Scene scene;
    scene.sourcePath = path;
    for (unsigned i = 0; i < as->mNumMaterials; ++i) {
        scene.materials.push_back(convertMaterial(as->mMaterials[i], isGltf));
        validateMaterial(path, scene.materials.back());
    }
    if (isGltf) {
        const std::vector<float> strength = gltfEmissiveStrengths(path);
        for (size_t i = 0; i < strength.size() && i < scene.materials.size(); ++i) {
            if (!std::isfinite(strength[i]) || strength[i] < 0.f)
                throw InputError(path + ": material " + std::to_string(i) +
                                 ": emissiveStrength must be a finite number >= 0");
            scene.materials[i].emission *= strength[i];
        }
    }
    if (scene.materials.empty()) scene.materials.push_back(Material{"default"});

    size_t vertexCounter = 0;
    for (unsigned mi = 0; mi < as->mNumMeshes; ++mi) {
        const aiMesh* mesh = as->mMeshes[mi];
        if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
        const uint32_t base = static_cast<uint32_t>(scene.positions.size());
        for (unsigned v = 0; v < mesh->mNumVertices; ++v, ++vertexCounter) {
            glm::dvec4 p(mesh->mVertices[v].x, mesh->mVertices[v].y, mesh->mVertices[v].z, 1.0);
            glm::dvec4 w = transform * p;
            for (int k = 0; k < 3; ++k) {
                if (!std::isfinite(p[k]) || !std::isfinite(w[k]))
                    throw InputError(path + ": vertex " + std::to_string(vertexCounter + 1) +
                                     " has a non-finite coordinate");
                if (std::abs(w[k]) > kMaxCoordinate)
                    throw InputError(path + ": vertex " + std::to_string(vertexCounter + 1) +
                                     " has a coordinate beyond 1e15");
            }
            scene.positions.emplace_back(float(w.x), float(w.y), float(w.z));
        }
        uint32_t mat = mesh->mMaterialIndex < scene.materials.size() ? mesh->mMaterialIndex : 0;
        for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
            const aiFace& face = mesh->mFaces[f];
            if (face.mNumIndices != 3) continue;
            std::array<uint32_t, 3> t{};
            for (int k = 0; k < 3; ++k) {
                if (face.mIndices[k] >= mesh->mNumVertices)
                    throw InputError(path + ": face " + std::to_string(f + 1) +
                                     " references vertex " + std::to_string(face.mIndices[k] + 1) +
                                     " of " + std::to_string(mesh->mNumVertices));
                t[k] = base + face.mIndices[k];
            }
            glm::dvec3 a(scene.positions[t[0]]), b(scene.positions[t[1]]), c(scene.positions[t[2]]);
            if (glm::length(glm::cross(b - a, c - a)) == 0.0) {
                ++scene.skippedDegenerate;
                continue;
            }
            scene.triangles.push_back(t);
            scene.triangleMaterial.push_back(mat);
        }
    }
    return scene;
}

Scene loadScene(const std::string& path) {
    checkReadable(path);
    Scene scene;
    if (lowerExtension(path) == ".json")
        scene = loadSceneJson(path);
    else
        scene = importMesh(path);
    scene.sourcePath = path;
    if (scene.triangles.empty()) {
        std::string why = scene.skippedDegenerate
                              ? " (all " + std::to_string(scene.skippedDegenerate) +
                                    " triangles are degenerate)"
                              : "";
        throw InputError(path + ": scene has no triangles" + why);
    }
    return scene;
}

}  // namespace vdb_bake
