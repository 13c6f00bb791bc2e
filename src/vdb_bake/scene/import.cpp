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

#include <assimp/BaseImporter.h>
#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "vdb_bake/scene/gltf_lights.h"
#include "vdb_bake/scene/ply.h"
#include "vdb_bake/scene/texture.h"
#include "vdb_bake/util/error.h"

namespace fs = std::filesystem;

namespace vdb_bake {

namespace {

std::string lowerExtension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext;
}

void checkReadable(const std::string& path) {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw InputError(path + ": no such file");
    if (fs::is_directory(path, ec)) throw InputError(path + ": is a directory, not a scene file");
    // A device has no size to bound the reads by (/dev/zero would be read until memory ran
    // out). A FIFO is read for a JSON scene only (`bake <(make_scene)`), whose reader streams.
    const fs::file_status st = fs::status(path, ec);
    const bool fifo = st.type() == fs::file_type::fifo;
    if (st.type() != fs::file_type::regular && !(fifo && lowerExtension(path) == ".json"))
        throw InputError(path + ": not a regular file (a device, FIFO or socket); scene and mesh "
                                "files must be regular files");
    if (fifo) return;  // opening it would wait for a writer; the JSON reader does that
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot open for reading");
    if (fs::file_size(path, ec) == 0) throw InputError(path + ": file is empty");
}

TextureRef::Wrap wrapMode(aiTextureMapMode m) {
    switch (m) {
        case aiTextureMapMode_Clamp: return TextureRef::Wrap::Clamp;
        case aiTextureMapMode_Mirror: return TextureRef::Wrap::Mirror;
        default: return TextureRef::Wrap::Repeat;
    }
}

// The base-colour texture of @p am (glTF baseColorTexture, OBJ/MTL map_Kd), if any, with the
// UV set it reads (@p uvSet). A file is read now (its content hash, and a missing file fails
// at import); an embedded image ("*N", a .glb's or a data URI's) is copied from Assimp.
TextureRef convertTexture(const std::string& path, const aiScene* as, const aiMaterial* am,
                          const std::string& materialName, bool isGltf, unsigned& uvSet) {
    TextureRef ref;
    uvSet = 0;
    aiTextureType type = aiTextureType_NONE;
    for (aiTextureType t : {aiTextureType_BASE_COLOR, aiTextureType_DIFFUSE})
        if (am->GetTextureCount(t) > 0) {
            type = t;
            break;
        }
    if (type == aiTextureType_NONE) return ref;
    aiString texPath;
    aiTextureMapping mapping = aiTextureMapping_UV;
    unsigned uvIndex = 0;
    aiTextureMapMode modes[2] = {aiTextureMapMode_Wrap, aiTextureMapMode_Wrap};
    if (am->GetTexture(type, 0, &texPath, &mapping, &uvIndex, nullptr, nullptr, modes) != AI_SUCCESS)
        return ref;
    const std::string where = path + ": material '" + materialName + "': " +
                              (isGltf ? "baseColorTexture" : "map_Kd") + " '" + texPath.C_Str() + "': ";
    if (mapping != aiTextureMapping_UV)
        throw InputError(where + "only UV-mapped textures are supported");
    aiUVTransform transform;
    if (am->Get(AI_MATKEY_UVTRANSFORM(type, 0), transform) == AI_SUCCESS)
        throw InputError(where + "KHR_texture_transform (a UV offset, scale or rotation) is not "
                                 "supported; bake the transform into the mesh's UVs");
    uvSet = uvIndex;
    ref.wrapS = wrapMode(modes[0]);
    ref.wrapT = wrapMode(modes[1]);
    const std::string name = texPath.C_Str();
    if (const aiTexture* tex = as->GetEmbeddedTexture(name.c_str())) {
        if (tex->mHeight != 0)
            throw InputError(where + "uncompressed embedded textures are not supported (only "
                                     "PNG or JPEG bytes)");
        const auto* bytes = reinterpret_cast<const char*>(tex->pcData);
        ref.embedded = std::make_shared<const std::string>(bytes, size_t(tex->mWidth));
        ref.formatHint = tex->achFormatHint;
        if (ref.formatHint.empty() || ref.formatHint == "jpeg") ref.formatHint = "jpg";
        // A name for OIIO's cache and for messages; the extension picks OIIO's reader.
        const int index = as->GetEmbeddedTextureAndIndex(name.c_str()).second;
        ref.file = path + ":texture" + std::to_string(index) + "." + ref.formatHint;
        ref.contentHash = hashBytes(ref.embedded->data(), ref.embedded->size());
        return ref;
    }
    if (!name.empty() && name[0] == '*')
        throw InputError(where + "the file has no embedded texture " + name);
    // Relative to the mesh file's folder (where Assimp found the .mtl).
    fs::path file = name;
    if (file.is_relative()) file = fs::path(path).parent_path() / file;
    TextureRef fromFile = textureFile(file.lexically_normal().string(), where);
    fromFile.wrapS = ref.wrapS;
    fromFile.wrapT = ref.wrapT;
    return fromFile;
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

}  // namespace

void validateMaterial(const std::string& path, const Material& m) {
    for (int k = 0; k < 3; ++k) {
        if (!std::isfinite(m.albedo[k]) || m.albedo[k] < 0.f || m.albedo[k] > 1.f)
            throw InputError(path + ": material '" + m.name + "' has albedo outside [0, 1]");
        if (!std::isfinite(m.emission[k]) || m.emission[k] < 0.f)
            throw InputError(path + ": material '" + m.name +
                             "' has negative or non-finite emission");
    }
}

namespace {

// Assimp 5.2 does not read KHR_materials_emissive_strength, so it is taken from the glTF JSON
// (the .gltf file itself or the JSON chunk of a .glb). Index i is glTF material i, which is also
// Assimp's material i. Returns an empty vector when the file has no such extension.
std::vector<float> gltfEmissiveStrengths(const std::string& path) {
    const std::string text = gltfJsonText(path);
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

// The first bytes of @p path (up to @p n).
std::string fileHead(const std::string& path, size_t n) {
    std::ifstream in(path, std::ios::binary);
    std::string head(n, '\0');
    in.read(head.data(), std::streamsize(n));
    head.resize(size_t(in.gcount()));
    return head;
}

// When no importer claims a file by its extension (a .glb without the binary glTF magic, a .gltf
// that is not JSON), Assimp 5.2 tries every importer it has on the content (found by fuzzing: a
// PLY named .glb reached Assimp's PLY reader and hung it). So a .glb must start with the 'glTF'
// magic, Assimp keeps only its OBJ and glTF importers (keepOnlyObjAndGltf), and a file that starts
// like a PLY file ("ply") is read as PLY, by vdb_bake's own reader, whatever it is called.
bool isPlyFile(const std::string& path) {
    const std::string ext = lowerExtension(path);
    const std::string head = fileHead(path, 4);
    if (ext == ".glb" && head != "glTF")
        throw InputError(path + ": not a binary glTF file (it does not start with the 'glTF' magic)");
    std::string magic = head.substr(0, 3);
    for (char& ch : magic) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return ext == ".ply" || magic == "ply";
}

void keepOnlyObjAndGltf(Assimp::Importer& importer) {
    std::vector<Assimp::BaseImporter*> others;
    for (size_t i = 0; i < importer.GetImporterCount(); ++i) {
        Assimp::BaseImporter* imp = importer.GetImporter(i);
        std::set<std::string> ext;
        imp->GetExtensionList(ext);
        if (!ext.count("obj") && !ext.count("gltf") && !ext.count("glb")) others.push_back(imp);
    }
    for (Assimp::BaseImporter* imp : others) {
        importer.UnregisterLoader(imp);
        delete imp;  // UnregisterLoader hands the importer back to its caller
    }
}

/// Checks and transforms one mesh's vertices and appends its non-degenerate triangles.
/// @p uvs: one per vertex (kept per triangle corner in Scene::triangleUV), or null.
void appendMesh(Scene& scene, const std::string& path, const std::vector<glm::dvec3>& vertices,
                const std::vector<std::array<uint32_t, 3>>& triangles, uint32_t material,
                const glm::dmat4& transform, size_t& vertexCounter,
                const std::vector<glm::vec2>* uvs = nullptr) {
    const bool keepUV = uvs || !scene.triangleUV.empty();
    if (keepUV) {
        const float nan = std::nanf("");
        scene.triangleUV.resize(scene.triangles.size(), {glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)});
    }
    const uint32_t base = static_cast<uint32_t>(scene.positions.size());
    for (const glm::dvec3& v : vertices) {
        ++vertexCounter;
        const glm::dvec4 w = transform * glm::dvec4(v, 1.0);
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(v[k]) || !std::isfinite(w[k]))
                throw InputError(path + ": vertex " + std::to_string(vertexCounter) + " has a non-finite coordinate");
            if (std::abs(w[k]) > kMaxWorldCoordinate)
                throw InputError(path + ": vertex " + std::to_string(vertexCounter) +
                                 " has a coordinate beyond " + kMaxWorldCoordinateText);
        }
        scene.positions.emplace_back(float(w.x), float(w.y), float(w.z));
    }
    for (const auto& tri : triangles) {
        const std::array<uint32_t, 3> t{base + tri[0], base + tri[1], base + tri[2]};
        const glm::dvec3 a(scene.positions[t[0]]), b(scene.positions[t[1]]), c(scene.positions[t[2]]);
        if (glm::length(glm::cross(b - a, c - a)) == 0.0) {
            ++scene.skippedDegenerate;
            continue;
        }
        scene.triangles.push_back(t);
        scene.triangleMaterial.push_back(material);
        if (keepUV) {
            const float nan = std::nanf("");
            std::array<glm::vec2, 3> uv{glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)};
            if (uvs)
                for (int k = 0; k < 3; ++k) uv[size_t(k)] = (*uvs)[tri[size_t(k)]];
            scene.triangleUV.push_back(uv);
        }
    }
}

}  // namespace

bool isMeshExtension(const std::string& path) {
    std::string ext = lowerExtension(path);
    return ext == ".obj" || ext == ".ply" || ext == ".gltf" || ext == ".glb";
}

// A binary glTF's container (12-byte header, then chunks of length, type, data) checked against the
// file before Assimp reads it: Assimp 5.2 allocates a chunk's length as the file states it (found
// by fuzzing: an 869-byte .glb whose JSON chunk claimed 1.7 GB took 2 GB of memory and 8 s).
void checkGlbContainer(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    auto u32 = [&](size_t at) {
        uint32_t v = 0;
        std::memcpy(&v, bytes.data() + at, 4);
        return v;
    };
    const std::string where = path + ": malformed glb: ";
    if (bytes.size() < 12) throw InputError(where + "the file is shorter than the 12-byte header");
    if (u32(4) != 2) throw InputError(where + "version " + std::to_string(u32(4)) + ", vdb_bake reads glTF 2.0");
    if (u32(8) != bytes.size())
        throw InputError(where + "the header says " + std::to_string(u32(8)) + " bytes, the file has " +
                         std::to_string(bytes.size()));
    size_t at = 12;
    for (int chunk = 0; at < bytes.size(); ++chunk) {
        if (bytes.size() - at < 8)
            throw InputError(where + "chunk " + std::to_string(chunk) + " is cut off in its 8-byte header");
        const uint64_t length = u32(at);
        if (length > bytes.size() - at - 8)
            throw InputError(where + "chunk " + std::to_string(chunk) + " says " + std::to_string(length) +
                             " bytes, " + std::to_string(bytes.size() - at - 8) + " are left in the file");
        if (chunk == 0 && u32(at + 4) != 0x4E4F534Au) throw InputError(where + "the first chunk is not JSON");
        at += 8 + size_t(length);
    }
}

std::string trimmed(const std::string& s) {
    const size_t b = s.find_first_not_of(" \t\r");
    if (b == std::string::npos) return "";
    return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// The keyword of an OBJ/MTL line (case-insensitive, as Assimp reads them) and the rest.
bool keyword(const std::string& line, const char* word, std::string& rest) {
    const std::string t = trimmed(line);
    const size_t n = std::strlen(word);
    if (t.size() <= n || !std::isspace(static_cast<unsigned char>(t[n]))) return false;
    for (size_t i = 0; i < n; ++i)
        if (std::tolower(static_cast<unsigned char>(t[i])) != std::tolower(static_cast<unsigned char>(word[i])))
            return false;
    rest = trimmed(t.substr(n));
    return true;
}

// What Assimp 5.2 does with an OBJ's materials without a word, checked here first:
// - a `mtllib` it cannot open (nor its fallback, the .obj's name with .mtl) leaves every face
//   grey; here it is an error naming the line;
// - `usemtl` of a name no .mtl defines gets a new grey material: an error when the file has
//   .mtl files (a typo), a note when it has none (a bare mesh with group names);
// - `map_Kd` options other than -clamp (scale, offset, boost, range...) are parsed and dropped:
//   an error naming the option, since the texture would be placed or toned differently.
// Returns the .mtl files read, so that no output may replace them.
std::vector<std::string> checkObjMaterials(const std::string& path, std::vector<std::string>& notes) {
    std::ifstream in(path, std::ios::binary);
    std::vector<std::string> libs;
    std::set<std::string> defined;
    std::vector<std::pair<size_t, std::string>> used;  // line, name
    const fs::path dir = fs::path(path).parent_path();
    std::string line, rest;
    for (size_t lineNo = 1; std::getline(in, line); ++lineNo) {
        if (line.empty() || (line[0] != 'm' && line[0] != 'u' && line[0] != 'M' && line[0] != 'U' &&
                             line[0] != ' ' && line[0] != '\t'))
            continue;
        if (keyword(line, "usemtl", rest)) {
            used.emplace_back(lineNo, rest);
            continue;
        }
        if (!keyword(line, "mtllib", rest)) continue;
        const std::string where = path + ":" + std::to_string(lineNo) + ": mtllib '" + rest + "'";
        std::error_code ec;
        fs::path lib = fs::path(rest).is_absolute() ? fs::path(rest) : dir / rest;
        if (!fs::is_regular_file(lib, ec)) {
            const fs::path fallback = path.substr(0, path.size() - 3) + "mtl";
            if (!fs::is_regular_file(fallback, ec))
                throw InputError(where + ": no such file (nor " + fallback.string() +
                                 ", Assimp's fallback); its materials would all be grey");
            notes.push_back(where + ": no such file; read " + fallback.string() + " instead (Assimp's fallback)");
            lib = fallback;
        }
        const std::string mtl = lib.lexically_normal().string();
        libs.push_back(mtl);
        std::ifstream m(mtl, std::ios::binary);
        if (!m) throw InputError(mtl + ": cannot open for reading (" + where + ")");
        std::string mline;
        for (size_t mNo = 1; std::getline(m, mline); ++mNo) {
            if (keyword(mline, "newmtl", rest)) defined.insert(rest);
            if (!keyword(mline, "map_Kd", rest)) continue;
            std::istringstream tokens(rest);
            for (std::string tok; tokens >> tok && tok.size() > 1 && tok[0] == '-';) {
                std::string arg;
                if ((tok == "-clamp" || tok == "-blendu" || tok == "-blendv") && (tokens >> arg)) continue;
                throw InputError(mtl + ":" + std::to_string(mNo) + ": map_Kd option '" + tok +
                                 "' is not supported (vdb_bake reads -clamp, -blendu and -blendv); "
                                 "put a scale or offset into the mesh's texture coordinates");
            }
        }
    }
    for (const auto& [lineNo, name] : used)
        if (!defined.count(name)) {
            const std::string where = path + ":" + std::to_string(lineNo) + ": usemtl '" + name + "'";
            if (!libs.empty())
                throw InputError(where + ": no material of that name in " + libs.front() +
                                 (libs.size() > 1 ? " or the other .mtl files" : ""));
            notes.push_back(where + ": the file names no .mtl, so its faces get the default grey material");
            break;  // one note for the file
        }
    return libs;
}

Scene importMesh(const std::string& path, const glm::dmat4& transform) {
    checkReadable(path);
    if (!isMeshExtension(path))
        throw InputError(path + ": unsupported format '" + lowerExtension(path) +
                         "' (supported: .obj, .ply, .gltf, .glb, .json)");
    const bool isGltf = lowerExtension(path) == ".gltf" || lowerExtension(path) == ".glb";
    size_t vertexCounter = 0;
    if (isPlyFile(path)) {
        // PLY carries no materials: the same default as an OBJ file without a .mtl.
        PlyMesh ply = readPly(path);
        Scene scene;
        scene.sourcePath = path;
        scene.inputFiles.push_back(path);
        scene.materials.push_back(Material{"DefaultMaterial", glm::vec3(0.6f), glm::vec3(0.f)});
        scene.skippedDegenerate = ply.skippedFaces;
        appendMesh(scene, path, ply.positions, ply.triangles, 0, transform, vertexCounter);
        return scene;
    }

    if (fileHead(path, 4) == "glTF") checkGlbContainer(path);
    // Lights and cameras from the glTF JSON, not from Assimp (gltf_lights.h says why); read
    // first, as the walk also refuses a node hierarchy with a cycle, which Assimp would recurse
    // into without end.
    Scene gltfLights;
    if (isGltf) readGltfLightsAndCameras(path, transform, gltfLights);
    std::vector<std::string> objNotes, mtlFiles;
    if (!isGltf) mtlFiles = checkObjMaterials(path, objNotes);
    Assimp::Importer importer;
    keepOnlyObjAndGltf(importer);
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
    scene.inputFiles.push_back(path);
    scene.inputFiles.insert(scene.inputFiles.end(), mtlFiles.begin(), mtlFiles.end());
    // A glTF's external buffers (.bin), found by readGltfLightsAndCameras.
    scene.inputFiles.insert(scene.inputFiles.end(), gltfLights.inputFiles.begin(), gltfLights.inputFiles.end());
    scene.importNotes = std::move(objNotes);
    std::vector<unsigned> uvSet;  // per material: the UV set its texture reads
    for (unsigned i = 0; i < as->mNumMaterials; ++i) {
        scene.materials.push_back(convertMaterial(as->mMaterials[i], isGltf));
        validateMaterial(path, scene.materials.back());
        uvSet.push_back(0);
        scene.materials.back().albedoTexture = convertTexture(
            path, as, as->mMaterials[i], scene.materials.back().name, isGltf, uvSet.back());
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
    if (isGltf) {
        scene.metersPerUnit = 1.0;  // glTF is in metres
        scene.pointLights = std::move(gltfLights.pointLights);
        scene.spotLights = std::move(gltfLights.spotLights);
        scene.directionalLights = std::move(gltfLights.directionalLights);
        scene.cameras = std::move(gltfLights.cameras);
        scene.importNotes = std::move(gltfLights.importNotes);
    } else if (as->mNumLights > 0) {
        const aiLight* l = as->mLights[0];
        const char* type = l->mType == aiLightSource_AREA      ? "area"
                           : l->mType == aiLightSource_AMBIENT ? "ambient"
                                                               : "punctual";
        throw InputError(path + ": light '" + std::string(l->mName.C_Str()) + "' (" + type +
                         "): vdb_bake reads lights from glTF files and JSON scenes only");
    }

    for (unsigned mi = 0; mi < as->mNumMeshes; ++mi) {
        const aiMesh* mesh = as->mMeshes[mi];
        if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
        std::vector<glm::dvec3> vertices(mesh->mNumVertices);
        for (unsigned v = 0; v < mesh->mNumVertices; ++v)
            vertices[v] = glm::dvec3(mesh->mVertices[v].x, mesh->mVertices[v].y, mesh->mVertices[v].z);
        std::vector<std::array<uint32_t, 3>> triangles;
        for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
            const aiFace& face = mesh->mFaces[f];
            if (face.mNumIndices != 3) continue;
            for (int k = 0; k < 3; ++k)
                if (face.mIndices[k] >= mesh->mNumVertices)
                    throw InputError(path + ": face " + std::to_string(f + 1) + " references vertex " +
                                     std::to_string(face.mIndices[k] + 1) + " of " + std::to_string(mesh->mNumVertices));
            triangles.push_back({face.mIndices[0], face.mIndices[1], face.mIndices[2]});
        }
        const uint32_t mat = mesh->mMaterialIndex < scene.materials.size() ? mesh->mMaterialIndex : 0;
        const Material& material = scene.materials[mat];
        const unsigned set = mat < uvSet.size() ? uvSet[mat] : 0;
        if (material.isTextured() &&
            (set >= AI_MAX_NUMBER_OF_TEXTURECOORDS || !mesh->HasTextureCoords(set)))
            throw InputError(path + ": mesh '" + mesh->mName.C_Str() + "' has no texture coordinates" +
                             (set ? " (set " + std::to_string(set) + ")" : std::string()) +
                             " for the texture " + material.albedoTexture.file + " of material '" +
                             material.name + "'");
        // UVs are kept when the mesh has them (a JSON override may texture it); loadScene drops
        // them again when no material is textured.
        std::vector<glm::vec2> uvs;
        if (set < AI_MAX_NUMBER_OF_TEXTURECOORDS && mesh->HasTextureCoords(set)) {
            uvs.resize(mesh->mNumVertices);
            for (unsigned v = 0; v < mesh->mNumVertices; ++v) {
                uvs[v] = glm::vec2(mesh->mTextureCoords[set][v].x, mesh->mTextureCoords[set][v].y);
                if (!std::isfinite(uvs[v].x) || !std::isfinite(uvs[v].y))
                    throw InputError(path + ": vertex " + std::to_string(vertexCounter + v + 1) +
                                     " has a non-finite texture coordinate");
            }
        }
        appendMesh(scene, path, vertices, triangles, mat, transform, vertexCounter,
                   uvs.empty() ? nullptr : &uvs);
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
    if (lowerExtension(path) == ".json") scene.inputFiles.insert(scene.inputFiles.begin(), path);
    if (scene.triangles.empty()) {
        std::string why = scene.skippedDegenerate
                              ? " (all " + std::to_string(scene.skippedDegenerate) +
                                    " triangles are degenerate)"
                              : "";
        throw InputError(path + ": scene has no triangles" + why);
    }
    checkSceneLimits(scene);
    openSceneTextures(scene);
    return scene;
}

}  // namespace vdb_bake
