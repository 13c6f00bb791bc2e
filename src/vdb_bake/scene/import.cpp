#include "vdb_bake/scene/import.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <vector>

#include <assimp/BaseImporter.h>
#include <assimp/DefaultIOSystem.h>
#include <assimp/DefaultLogger.hpp>
#include <assimp/LogStream.hpp>
#include <assimp/MemoryIOWrapper.h>
#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "vdb_bake/scene/gltf_lights.h"
#include "vdb_bake/scene/material_ranges.h"
#include "vdb_bake/scene/ply.h"
#include "vdb_bake/scene/texture.h"
#include "vdb_bake/util/decimal.h"
#include "vdb_bake/util/error.h"

namespace fs = std::filesystem;

namespace vdb_bake {

namespace {

std::string lowerExtension(const std::string& path) {
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return std::tolower(c); });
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
        throw InputError(path +
                         ": not a regular file (a device, FIFO or socket); scene and mesh "
                         "files must be regular files");
    if (fifo) return;  // opening it would wait for a writer; the JSON reader does that
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot open for reading");
    if (fs::file_size(path, ec) == 0) throw InputError(path + ": file is empty");
}

TextureRef::Wrap wrapMode(aiTextureMapMode m) {
    switch (m) {
        case aiTextureMapMode_Clamp:
            return TextureRef::Wrap::Clamp;
        case aiTextureMapMode_Mirror:
            return TextureRef::Wrap::Mirror;
        default:
            return TextureRef::Wrap::Repeat;
    }
}

// ---- glTF images (read from the glTF JSON, before Assimp) ----------------------------------

// glTF URIs are RFC 3986 URI references: %XX in a relative URI is the byte XX ("my%20tex.png"
// is the file "my tex.png"). Assimp 5.2 passes the URI on undecoded. Returns false for a '%'
// not followed by two hex digits.
bool percentDecode(const std::string& in, std::string& out) {
    out.clear();
    auto hex = [](char c) {
        if (c >= '0' && c <= '9') return c - '0';
        if (c >= 'a' && c <= 'f') return c - 'a' + 10;
        if (c >= 'A' && c <= 'F') return c - 'A' + 10;
        return -1;
    };
    for (size_t i = 0; i < in.size(); ++i) {
        if (in[i] != '%') {
            out.push_back(in[i]);
            continue;
        }
        if (i + 2 >= in.size() || hex(in[i + 1]) < 0 || hex(in[i + 2]) < 0) return false;
        out.push_back(char(hex(in[i + 1]) * 16 + hex(in[i + 2])));
        i += 2;
    }
    return true;
}

bool startsWithNoCase(const std::string& s, const char* prefix) {
    const size_t n = std::strlen(prefix);
    if (s.size() < n) return false;
    for (size_t i = 0; i < n; ++i)
        if (std::tolower(static_cast<unsigned char>(s[i])) != prefix[i]) return false;
    return true;
}

// A data URI (RFC 2397): data:[<media type>][;base64],<data>. Its bytes in @p bytes and the
// image type ("png", "jpg") in @p hint; otherwise the reason it is malformed.
std::string decodeDataUri(const std::string& uri, std::string& bytes, std::string& hint) {
    const size_t comma = uri.find(',');
    if (comma == std::string::npos) return "no ',' before the data";
    std::string header = uri.substr(5, comma - 5);  // after "data:"
    const std::string data = uri.substr(comma + 1);
    bool base64 = false;
    if (header.size() >= 7 && startsWithNoCase(header.substr(header.size() - 7), ";base64")) {
        base64 = true;
        header.resize(header.size() - 7);
    }
    const std::string type = header.substr(0, header.find(';'));
    hint = startsWithNoCase(type, "image/") ? type.substr(6) : "";
    for (char& c : hint) c = char(std::tolower(static_cast<unsigned char>(c)));
    if (hint == "jpeg") hint = "jpg";
    if (hint.empty()) hint = "png";
    if (!base64) {
        if (!percentDecode(data, bytes)) return "a '%' not followed by two hex digits";
    } else {
        // Strict RFC 4648 alphabet and padding (Assimp 5.2's decoder is not exported).
        size_t pad = 0;
        for (size_t i = 0; i < data.size(); ++i) {
            const char c = data[i];
            if (c == '=') {
                ++pad;
                continue;
            }
            if (pad || !(std::isalnum(static_cast<unsigned char>(c)) || c == '+' || c == '/'))
                return "base64 data has a character '" + std::string(1, c) + "' at offset " +
                       std::to_string(i) + " (only A-Z, a-z, 0-9, +, / and = padding)";
        }
        if (data.size() % 4 != 0 || pad > 2)
            return "base64 data of " + std::to_string(data.size()) +
                   " characters is not a whole number of 4-character groups";
        auto value = [](char c) -> uint32_t {
            if (c >= 'A' && c <= 'Z') return uint32_t(c - 'A');
            if (c >= 'a' && c <= 'z') return uint32_t(c - 'a' + 26);
            if (c >= '0' && c <= '9') return uint32_t(c - '0' + 52);
            return c == '+' ? 62u : 63u;
        };
        bytes.clear();
        for (size_t i = 0; i < data.size(); i += 4) {
            uint32_t v = 0;
            int n = 0;
            for (size_t k = 0; k < 4; ++k)
                if (data[i + k] != '=') {
                    v |= value(data[i + k]) << (18 - 6 * k);
                    ++n;
                }
            for (int k = 0; k < n - 1; ++k) bytes.push_back(char((v >> (16 - 8 * k)) & 0xff));
        }
    }
    if (bytes.empty()) return "no data";
    return "";
}

// What the glTF JSON says of material i's baseColorTexture (metallicRoughnessTexture,
// emissiveTexture) image.
struct GltfImage {
    long image = -1;       // images[] index; -1: none or not found
    bool hasUri = false;   // the image is a URI (else a bufferView)
    bool dataUri = false;  // a data: URI, decoded into `bytes`
    std::string file;      // a relative or absolute file URI, percent-decoded
    std::string bytes, hint;
};

// The image of texture @p textureKey (pbrMetallicRoughness's baseColorTexture and
// metallicRoughnessTexture, the material's own emissiveTexture) of every material of glTF file @p
// path, checked before Assimp reads the file: Assimp 5.2 turns a malformed data URI into an empty
// texture name (reported as "missing texture file ''"), ignores a data URI without ";base64" and
// does not decode %XX. Throws InputError naming the material, the key and the image for a malformed
// URI.
std::vector<GltfImage> gltfTextureImages(const std::string& path, const nlohmann::json& j,
                                         const char* textureKey) {
    std::vector<GltfImage> out;
    if (!j.is_object() || !j.contains("materials") || !j["materials"].is_array()) return out;
    const nlohmann::json empty = nlohmann::json::array();
    auto array = [&](const char* key) -> const nlohmann::json& {
        return j.contains(key) && j[key].is_array() ? j[key] : empty;
    };
    auto index = [](const nlohmann::json& o, const char* key, size_t size) -> long {
        if (!o.is_object() || !o.contains(key) || !o[key].is_number_integer()) return -1;
        const long long v = o[key].get<long long>();
        return v >= 0 && size_t(v) < size ? long(v) : -1;
    };
    const nlohmann::json& textures = array("textures");
    const nlohmann::json& images = array("images");
    for (size_t mi = 0; mi < j["materials"].size(); ++mi) {
        GltfImage g;
        const nlohmann::json& m = j["materials"][mi];
        const bool topLevel = std::string(textureKey) == "emissiveTexture";
        const nlohmann::json* holder = nullptr;
        if (topLevel && m.is_object()) holder = &m;
        if (!topLevel && m.is_object() && m.contains("pbrMetallicRoughness") &&
            m["pbrMetallicRoughness"].is_object())
            holder = &m["pbrMetallicRoughness"];
        if (holder) {
            const long ti = holder->contains(textureKey)
                                ? index((*holder)[textureKey], "index", textures.size())
                                : -1;
            if (ti >= 0) g.image = index(textures[size_t(ti)], "source", images.size());
        }
        if (g.image >= 0) {
            const nlohmann::json& img = images[size_t(g.image)];
            if (img.is_object() && img.contains("uri") && img["uri"].is_string()) {
                g.hasUri = true;
                const std::string uri = img["uri"].get<std::string>();
                std::string name = "material " + std::to_string(mi);
                if (m.contains("name") && m["name"].is_string())
                    name += " '" + m["name"].get<std::string>() + "'";
                const std::string where = path + ": " + name + ": " + textureKey + " images[" +
                                          std::to_string(g.image) + "]: ";
                if (startsWithNoCase(uri, "data:")) {
                    g.dataUri = true;
                    const std::string why = decodeDataUri(uri, g.bytes, g.hint);
                    if (!why.empty()) throw InputError(where + "malformed data URI: " + why);
                } else {
                    if (!percentDecode(uri, g.file))
                        throw InputError(where + "malformed URI '" + uri +
                                         "': a '%' not followed by two hex digits");
                    if (g.file.empty()) throw InputError(where + "the image's uri is empty");
                    if (g.file.find('\0') != std::string::npos)
                        throw InputError(where + "the URI '" + uri + "' decodes to a NUL byte");
                }
            }
        }
        out.push_back(std::move(g));
    }
    return out;
}

// Assimp reads a glTF's cameras and KHR_lights_punctual lights as well, and its validation
// refuses legal files with them (two light or camera nodes of one name: "aiScene::mLights[0]:
// there are more than one nodes with L as name"). vdb_bake reads them from the JSON itself
// (gltf_lights.h), so Assimp is given the file without them: the JSON with the cameras, lights
// and their node references removed (a .glb's other chunks as they are). Returns "" when the
// file has none (Assimp reads the file itself).
std::string gltfWithoutLightsAndCameras(const std::string& path, nlohmann::json j) {
    if (!j.is_object()) return "";
    bool removed = j.erase("cameras") > 0;
    if (j.contains("extensions") && j["extensions"].is_object())
        removed = j["extensions"].erase("KHR_lights_punctual") > 0 || removed;
    if (j.contains("nodes") && j["nodes"].is_array())
        for (auto& n : j["nodes"]) {
            if (!n.is_object()) continue;
            removed = n.erase("camera") > 0 || removed;
            if (n.contains("extensions") && n["extensions"].is_object())
                removed = n["extensions"].erase("KHR_lights_punctual") > 0 || removed;
        }
    if (!removed) return "";
    std::string text;
    try {
        text = j.dump();
    } catch (const nlohmann::json::exception&) {
        return "";  // not valid UTF-8: Assimp gets the file as it is
    }
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (bytes.compare(0, 4, "glTF") != 0) return text;
    // .glb: header, the JSON chunk (padded with spaces to 4 bytes), then the other chunks.
    while (text.size() % 4) text.push_back(' ');
    uint32_t jsonLength = 0;
    std::memcpy(&jsonLength, bytes.data() + 12, 4);
    const std::string rest = bytes.substr(20 + size_t(jsonLength));
    std::string glb = bytes.substr(0, 12);
    auto u32 = [](std::string& s, size_t at, uint32_t v) { std::memcpy(s.data() + at, &v, 4); };
    glb.resize(20);
    u32(glb, 8, uint32_t(20 + text.size() + rest.size()));
    u32(glb, 12, uint32_t(text.size()));
    u32(glb, 16, 0x4E4F534Au);
    return glb + text + rest;
}

// Assimp's file system with one file, the glTF being imported, replaced by @p bytes.
class ReplacedFileIOSystem : public Assimp::DefaultIOSystem {
public:
    ReplacedFileIOSystem(std::string path, std::string bytes)
        : mPath(std::move(path)), mBytes(std::move(bytes)) {}
    Assimp::IOStream* Open(const char* file, const char* mode = "rb") override {
        if (file && mPath == file)
            return new Assimp::MemoryIOStream(reinterpret_cast<const uint8_t*>(mBytes.data()),
                                              mBytes.size(), /*own=*/false);
        return Assimp::DefaultIOSystem::Open(file, mode);
    }

private:
    std::string mPath, mBytes;
};

// The texture of @p am in @p slot, if any, with the UV set it reads (@p uvSet): the base colour
// (glTF baseColorTexture, OBJ/MTL map_Kd), the glTF metallicRoughnessTexture (Assimp 5.2's glTF2
// importer gives it as aiTextureType_UNKNOWN 0:
// AI_MATKEY_GLTF_PBRMETALLICROUGHNESS_METALLICROUGHNESS_TEXTURE) or the emission (glTF
// emissiveTexture, MTL map_Ke: aiTextureType_EMISSIVE). A file is read now (its content hash, and a
// missing file fails at import); an embedded image ("*N", a .glb's or a data URI's) is copied from
// Assimp.
TextureRef convertTexture(const std::string& path, const aiScene* as, const aiMaterial* am,
                          const std::string& materialName, bool isGltf, unsigned& uvSet,
                          const GltfImage* gltfImage = nullptr,
                          TextureSlot slot = TextureSlot::BaseColour) {
    TextureRef ref;
    uvSet = 0;
    aiTextureType type = aiTextureType_NONE;
    if (slot == TextureSlot::MetallicRoughness) {
        if (am->GetTextureCount(aiTextureType_UNKNOWN) > 0) type = aiTextureType_UNKNOWN;
    } else if (slot == TextureSlot::Emission) {
        if (am->GetTextureCount(aiTextureType_EMISSIVE) > 0) type = aiTextureType_EMISSIVE;
    } else {
        for (aiTextureType t : {aiTextureType_BASE_COLOR, aiTextureType_DIFFUSE})
            if (am->GetTextureCount(t) > 0) {
                type = t;
                break;
            }
    }
    if (type == aiTextureType_NONE) return ref;
    aiString texPath;
    aiTextureMapping mapping = aiTextureMapping_UV;
    unsigned uvIndex = 0;
    aiTextureMapMode modes[2] = {aiTextureMapMode_Wrap, aiTextureMapMode_Wrap};
    if (am->GetTexture(type, 0, &texPath, &mapping, &uvIndex, nullptr, nullptr, modes) !=
        AI_SUCCESS)
        return ref;
    const std::string where =
        path + ": material '" + materialName + "': " +
        (slot == TextureSlot::MetallicRoughness ? "metallicRoughnessTexture"
         : slot == TextureSlot::Emission        ? (isGltf ? "emissiveTexture" : "map_Ke")
         : isGltf                               ? "baseColorTexture"
                                                : "map_Kd") +
        " '" + texPath.C_Str() + "': ";
    if (mapping != aiTextureMapping_UV)
        throw InputError(where + "only UV-mapped textures are supported");
    aiUVTransform transform;
    if (am->Get(AI_MATKEY_UVTRANSFORM(type, 0), transform) == AI_SUCCESS)
        throw InputError(where +
                         "KHR_texture_transform (a UV offset, scale or rotation) is not "
                         "supported; bake the transform into the mesh's UVs");
    uvSet = uvIndex;
    ref.wrapS = wrapMode(modes[0]);
    ref.wrapT = wrapMode(modes[1]);
    std::string name = texPath.C_Str();
    if (gltfImage && gltfImage->dataUri && (name.empty() || name[0] != '*')) {
        // A data URI Assimp did not decode (no ";base64"): its bytes as decoded here.
        ref.embedded = std::make_shared<const std::string>(gltfImage->bytes);
        ref.formatHint = gltfImage->hint;
        ref.file = path + ":image" + std::to_string(gltfImage->image) + "." + ref.formatHint;
        ref.contentHash = hashBytes(ref.embedded->data(), ref.embedded->size());
        return ref;
    }
    if (gltfImage && gltfImage->hasUri && !gltfImage->dataUri)
        name = gltfImage->file;  // %XX decoded
    if (const aiTexture* tex = as->GetEmbeddedTexture(name.c_str())) {
        if (tex->mHeight != 0)
            throw InputError(where +
                             "uncompressed embedded textures are not supported (only "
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
        if (!kAlbedoRange.admits(m.albedo[k]))
            throw InputError(path + ": material '" + m.name + "' has albedo outside [0, 1]");
        if (!std::isfinite(m.emission[k]) || m.emission[k] < 0.f)
            throw InputError(path + ": material '" + m.name +
                             "' has negative or non-finite emission");
    }
    // The BSDF's parameters (materials/bsdf.h): NaN fails every comparison, so each test is
    // written to fail for it too.
    // The shortest digits that read back as the float held, so a value just beyond a limit
    // never prints as the limit ("roughness 1.0000001", not "roughness 1").
    const auto value = [](float v) {
        char buf[32];
        for (int digits = 6; digits <= 9; ++digits) {
            std::snprintf(buf, sizeof buf, "%.*g", digits, double(v));
            if (!std::isfinite(v) || std::strtof(buf, nullptr) == v) break;
        }
        return std::string(buf);
    };
    for (const MaterialParameter& p : kMaterialParameters) {
        const float v = m.*p.field;
        if (!p.range.admits(v))
            throw InputError(path + ": material '" + m.name + "': " + p.key + " " + value(v) +
                             " is not " + p.range.text);
    }
}

namespace {

// The glTF material parameters vdb_bake takes from the glTF JSON (the .gltf file itself or the
// JSON chunk of a .glb), with glTF's defaults where a value is not given: Assimp 5.2 does not read
// KHR_materials_emissive_strength, and for the others it does not tell a default from a given
// value. Index i is glTF material i, which is also Assimp's material i.
struct GltfMaterialParameters {
    float emissiveStrength = 1.f;  // KHR_materials_emissive_strength
    float metallic = 1.f;          // pbrMetallicRoughness.metallicFactor (glTF's default: 1)
    float roughness = 1.f;         // pbrMetallicRoughness.roughnessFactor (default 1)
    // KHR_materials_specular's specularFactor (default 1) as Material::specular: glTF's dielectric
    // F0 is specularFactor x ((ior-1)/(ior+1))^2, Material's 2 x specular x the same, so
    // specular = specularFactor / 2 (Blender's "Specular IOR Level" 0.5 is glTF's default).
    // glTF's specularColorFactor and the factor's effect on F90 are not modelled.
    float specular = 0.5f;
    float ior = 1.5f;                 // KHR_materials_ior (default 1.5)
    float transmission = 0.f;         // KHR_materials_transmission.transmissionFactor (default 0)
    std::vector<std::string> unread;  // texture keys whose maps are not read (their factors are)
};

// Reads one factor of a material: absent keeps @p value; anything but a number in [lo, hi]
// (@p range says it) is refused naming the material and the key.
void gltfFactor(const nlohmann::json& object, const char* key, double lo, double hi,
                const char* range, const std::string& where, float& value) {
    if (!object.is_object() || !object.contains(key)) return;
    const nlohmann::json& v = object[key];
    const double x = v.is_number() ? v.get<double>() : std::nan("");
    if (!(x >= lo && x <= hi))
        throw InputError(where + ": " + key + " must be " + range + ", got " + v.dump());
    value = float(x);
}

std::vector<GltfMaterialParameters> gltfMaterialParameters(const std::string& path) {
    const std::string text = gltfJsonText(path);
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
    std::vector<GltfMaterialParameters> out;
    if (!j.is_object() || !j.contains("materials") || !j["materials"].is_array()) return out;
    for (const auto& m : j["materials"]) {
        GltfMaterialParameters p;
        std::string where = path + ": material " + std::to_string(out.size());
        if (m.is_object() && m.contains("name") && m["name"].is_string())
            where += " ('" + m["name"].get<std::string>() + "')";
        if (m.is_object() && m.contains("pbrMetallicRoughness")) {
            const auto& pbr = m["pbrMetallicRoughness"];
            gltfFactor(pbr, "metallicFactor", 0, 1, "a number in [0, 1]", where, p.metallic);
            gltfFactor(pbr, "roughnessFactor", 0, 1, "a number in [0, 1]", where, p.roughness);
        }
        const nlohmann::json none = nlohmann::json::object();
        const auto& ext = m.is_object() && m.contains("extensions") ? m["extensions"] : none;
        const auto extension = [&](const char* name) -> const nlohmann::json& {
            return ext.is_object() && ext.contains(name) ? ext[name] : none;
        };
        gltfFactor(extension("KHR_materials_emissive_strength"), "emissiveStrength", 0,
                   std::numeric_limits<double>::max(), "a finite number >= 0", where,
                   p.emissiveStrength);
        float specularFactor = 1.f;
        gltfFactor(extension("KHR_materials_specular"), "specularFactor", 0, 1,
                   "a number in [0, 1]", where, specularFactor);
        p.specular = 0.5f * specularFactor;
        gltfFactor(extension("KHR_materials_ior"), "ior", 1, 1e6, "a number in [1, 1e6]", where,
                   p.ior);
        gltfFactor(extension("KHR_materials_transmission"), "transmissionFactor", 0, 1,
                   "a number in [0, 1]", where, p.transmission);
        for (const char* key : {"specularTexture", "specularColorTexture"})
            if (extension("KHR_materials_specular").contains(key)) p.unread.push_back(key);
        if (extension("KHR_materials_transmission").contains("transmissionTexture"))
            p.unread.push_back("transmissionTexture");
        out.push_back(std::move(p));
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
        throw InputError(path +
                         ": not a binary glTF file (it does not start with the 'glTF' magic)");
    std::string magic = head.substr(0, 3);
    for (char& ch : magic) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return ext == ".ply" || magic == "ply";
}

// Assimp's warnings during one import. Assimp logs through one process-wide logger
// (DefaultLogger), so imports that listen are serialised by a mutex, and the logger is created
// for the import and killed after it (Assimp's own default is the silent NullLogger).
class AssimpWarnings {
public:
    explicit AssimpWarnings(bool listen) {
        if (!listen) return;
        mLock = std::unique_lock<std::mutex>(mutex());
        // A program that set a logger of its own keeps it (and this check is not made).
        if (!Assimp::DefaultLogger::isNullLogger()) {
            mLock.unlock();
            return;
        }
        Assimp::DefaultLogger::create("", Assimp::Logger::NORMAL, 0);
        Assimp::DefaultLogger::get()->attachStream(new Stream(mMessages),
                                                   Assimp::Logger::Warn | Assimp::Logger::Err);
    }
    ~AssimpWarnings() {
        if (mLock.owns_lock()) Assimp::DefaultLogger::kill();
    }
    AssimpWarnings(const AssimpWarnings&) = delete;
    AssimpWarnings& operator=(const AssimpWarnings&) = delete;
    bool said(const std::string& part) const { return !first(part).empty(); }
    std::string first(const std::string& part) const {
        for (const std::string& m : mMessages)
            if (m.find(part) != std::string::npos) return conciseMessage(m);
        return "";
    }

private:
    class Stream : public Assimp::LogStream {
    public:
        explicit Stream(std::vector<std::string>& out) : mOut(out) {}
        // Assimp prefixes its severity and thread ("Warn,  T0: "): the message is after it.
        void write(const char* message) override {
            std::string m = message ? message : "";
            const size_t colon = m.find(": ");
            if ((m.rfind("Warn", 0) == 0 || m.rfind("Error", 0) == 0) && colon != std::string::npos)
                m.erase(0, colon + 2);
            mOut.push_back(std::move(m));
        }

    private:
        std::vector<std::string>& mOut;
    };
    static std::mutex& mutex() {
        static std::mutex m;
        return m;
    }
    std::unique_lock<std::mutex> mLock;
    std::vector<std::string> mMessages;
};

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

/// A mesh's lightmap UVs and objects (Scene::triangleLightmapUV), one per vertex each.
struct VertexLightmap {
    std::vector<glm::vec2> uvs;
    std::vector<uint32_t> object;  ///< index into Scene::lightmapObjects
};

/// Checks and transforms one mesh's vertices and appends its non-degenerate triangles.
/// @p uvs: one per vertex (kept per triangle corner in Scene::triangleUV), or null; likewise
/// @p lightmap (a triangle takes its first corner's object).
void appendMesh(Scene& scene, const std::string& path, const std::vector<glm::dvec3>& vertices,
                const std::vector<std::array<uint32_t, 3>>& triangles, uint32_t material,
                const glm::dmat4& transform, size_t& vertexCounter,
                const std::vector<glm::vec2>* uvs = nullptr,
                const VertexLightmap* lightmap = nullptr) {
    const bool keepUV = uvs || !scene.triangleUV.empty();
    const float nan = std::nanf("");
    if (keepUV)
        scene.triangleUV.resize(scene.triangles.size(),
                                {glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)});
    const bool keepLightmap = lightmap || !scene.triangleLightmapUV.empty();
    if (keepLightmap) {
        scene.triangleLightmapUV.resize(scene.triangles.size(),
                                        {glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)});
        scene.triangleLightmapObject.resize(scene.triangles.size(), Scene::kNoLightmap);
    }
    const uint32_t base = static_cast<uint32_t>(scene.positions.size());
    for (const glm::dvec3& v : vertices) {
        ++vertexCounter;
        const glm::dvec4 w = transform * glm::dvec4(v, 1.0);
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(v[k]) || !std::isfinite(w[k]))
                throw InputError(path + ": vertex " + std::to_string(vertexCounter) +
                                 " has a non-finite coordinate");
            if (std::abs(w[k]) > kMaxWorldCoordinate)
                throw InputError(path + ": vertex " + std::to_string(vertexCounter) +
                                 " has a coordinate beyond " + kMaxWorldCoordinateText);
        }
        scene.positions.emplace_back(float(w.x), float(w.y), float(w.z));
    }
    for (const auto& tri : triangles) {
        const std::array<uint32_t, 3> t{base + tri[0], base + tri[1], base + tri[2]};
        const glm::dvec3 a(scene.positions[t[0]]), b(scene.positions[t[1]]),
            c(scene.positions[t[2]]);
        if (glm::length(glm::cross(b - a, c - a)) == 0.0) {
            ++scene.skippedDegenerate;
            continue;
        }
        scene.triangles.push_back(t);
        scene.triangleMaterial.push_back(material);
        if (keepUV) {
            std::array<glm::vec2, 3> uv{glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)};
            if (uvs)
                for (int k = 0; k < 3; ++k) uv[size_t(k)] = (*uvs)[tri[size_t(k)]];
            scene.triangleUV.push_back(uv);
        }
        if (keepLightmap) {
            std::array<glm::vec2, 3> uv{glm::vec2(nan), glm::vec2(nan), glm::vec2(nan)};
            uint32_t object = Scene::kNoLightmap;
            if (lightmap) {
                for (int k = 0; k < 3; ++k) uv[size_t(k)] = lightmap->uvs[tri[size_t(k)]];
                object = lightmap->object[tri[0]];
            }
            scene.triangleLightmapUV.push_back(uv);
            scene.triangleLightmapObject.push_back(object);
        }
    }
}

// Lightmap objects through Assimp's PreTransformVertices, which joins the meshes of one
// material and vertex format into one and so forgets which node (object) a triangle came from:
// each lightmap UV vertex of the unprocessed scene gets its mesh's number in its unused third
// component (glTF UVs have two; the step copies all three and compares only which channels
// exist), and the step's output is read back in its order (its CollectData: materials in
// order, then a depth-first walk of the nodes, a node's meshes before its children, each
// reference copying the mesh's vertices in order). The k-th copy of mesh m is then the k-th node
// of that walk that references m. The step's result is otherwise what ReadFile with the same
// flags gives (the same steps, in the same order, on the same scene).
struct LightmapTags {
    std::vector<unsigned> vertexCount;           // per unprocessed mesh
    std::vector<std::vector<uint32_t>> nodesOf;  // per unprocessed mesh: the nodes that use it
    std::vector<std::string> nodeNames;          // per node of the walk
    bool any = false;
};

LightmapTags tagLightmapMeshes(aiScene& as) {
    LightmapTags tags;
    tags.vertexCount.resize(as.mNumMeshes);
    tags.nodesOf.resize(as.mNumMeshes);
    for (unsigned m = 0; m < as.mNumMeshes; ++m) {
        aiMesh* mesh = as.mMeshes[m];
        tags.vertexCount[m] = mesh->mNumVertices;
        if (!mesh->HasTextureCoords(1)) continue;
        tags.any = true;
        for (unsigned v = 0; v < mesh->mNumVertices; ++v)
            mesh->mTextureCoords[1][v].z = float(m + 1);
    }
    if (!tags.any || !as.mRootNode) return tags;
    std::vector<const aiNode*> stack{as.mRootNode};
    while (!stack.empty()) {
        const aiNode* node = stack.back();
        stack.pop_back();
        const uint32_t id = uint32_t(tags.nodeNames.size());
        tags.nodeNames.emplace_back(node->mName.C_Str());
        for (unsigned i = 0; i < node->mNumMeshes; ++i)
            if (node->mMeshes[i] < as.mNumMeshes) tags.nodesOf[node->mMeshes[i]].push_back(id);
        for (unsigned c = node->mNumChildren; c-- > 0;) stack.push_back(node->mChildren[c]);
    }
    return tags;
}

// The lightmap UVs and objects of one processed mesh (channel 1, tagged as above), objects
// numbered in @p scene (added to Scene::lightmapObjects on first use, via @p objectOfNode);
// @p copiesSeen counts the copies of each unprocessed mesh read so far.
VertexLightmap readLightmapTags(const aiMesh& mesh, const LightmapTags& tags, Scene& scene,
                                std::map<uint32_t, uint32_t>& objectOfNode,
                                std::vector<unsigned>& copiesSeen) {
    VertexLightmap out;
    out.uvs.resize(mesh.mNumVertices);
    out.object.assign(mesh.mNumVertices, Scene::kNoLightmap);
    unsigned runMesh = ~0u, inCopy = 0;
    uint32_t object = Scene::kNoLightmap;
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
        const aiVector3D& t = mesh.mTextureCoords[1][v];
        out.uvs[v] = glm::vec2(t.x, t.y);
        const float z = t.z;
        const unsigned m = z >= 1.f && z <= float(tags.vertexCount.size()) ? unsigned(z) - 1 : ~0u;
        if (m == ~0u || tags.nodesOf[m].empty()) {
            runMesh = ~0u;
            continue;
        }
        if (m != runMesh || inCopy == tags.vertexCount[m]) {
            // A new copy of mesh m: the next node that references it (the last one again if
            // the walk found fewer, which the overlap check of the export then reports).
            runMesh = m;
            inCopy = 0;
            const unsigned k =
                std::min<unsigned>(copiesSeen[m]++, unsigned(tags.nodesOf[m].size()) - 1);
            const uint32_t node = tags.nodesOf[m][k];
            auto it = objectOfNode.find(node);
            if (it == objectOfNode.end()) {
                std::string name = tags.nodeNames[node];
                if (name.empty())
                    name = "object " + std::to_string(scene.lightmapObjects.size() + 1);
                scene.lightmapObjects.push_back(name);
                it = objectOfNode.emplace(node, uint32_t(scene.lightmapObjects.size() - 1)).first;
            }
            object = it->second;
        }
        ++inCopy;
        out.object[v] = object;
    }
    return out;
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
    if (u32(4) != 2)
        throw InputError(where + "version " + std::to_string(u32(4)) + ", vdb_bake reads glTF 2.0");
    if (u32(8) != bytes.size())
        throw InputError(where + "the header says " + std::to_string(u32(8)) +
                         " bytes, the file has " + std::to_string(bytes.size()));
    size_t at = 12;
    for (int chunk = 0; at < bytes.size(); ++chunk) {
        if (bytes.size() - at < 8)
            throw InputError(where + "chunk " + std::to_string(chunk) +
                             " is cut off in its 8-byte header");
        const uint64_t length = u32(at);
        if (length > bytes.size() - at - 8)
            throw InputError(where + "chunk " + std::to_string(chunk) + " says " +
                             std::to_string(length) + " bytes, " +
                             std::to_string(bytes.size() - at - 8) + " are left in the file");
        if (chunk == 0 && u32(at + 4) != 0x4E4F534Au)
            throw InputError(where + "the first chunk is not JSON");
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
        if (std::tolower(static_cast<unsigned char>(t[i])) !=
            std::tolower(static_cast<unsigned char>(word[i])))
            return false;
    rest = trimmed(t.substr(n));
    return true;
}

// The physically based parameters of one MTL material, read here rather than from Assimp, which
// gives a default it does not tell from a value (Ni 1 when there is none: no specular layer).
// Read as Blender's OBJ exporter writes them and its importer reads them: Ks is the specular
// level (its largest channel; absent or 0: no specular layer, a Lambert material as before), Ns
// the roughness as Ns = 1000 (1 - roughness)^2 (above 1000: roughness 0) unless the PBR key Pr
// gives it, Pm the metallic, Ni the IOR; the dissolve d (or 1 - Tr) is read as 1 - transmission,
// a dissolved surface being vdb_bake's smooth glass (there is no alpha). Each value is checked
// where it is read, naming the file and line.
struct MtlParameters {
    std::optional<float> specular, roughness, metallic, ior, transmission;
    bool roughnessFromPr = false;  // Pr wins over Ns, in whichever order they come
};

// Reads the MTL key @p key's value(s) on line @p where; refuses any that is not a number in
// [lo, hi] (@p range says it) and returns the largest.
float mtlValue(const std::string& rest, const std::string& where, const char* key, double lo,
               double hi, const char* range) {
    std::istringstream in(rest);
    double largest = -std::numeric_limits<double>::infinity();
    std::string token;
    while (in >> token) {  // at least one: keyword() matched a word and a value after it
        // util/decimal.h: a finite decimal number only (no hex, no "nan" or "inf").
        const std::optional<double> parsed = parseDecimal(token);
        const double v = parsed ? *parsed : std::nan("");
        if (!(v >= lo && v <= hi))
            throw InputError(where + ": " + key + " " + token + " is not " + range);
        largest = std::max(largest, v);
    }
    return float(largest);
}

void readMtlParameter(const std::string& line, const std::string& where, MtlParameters& p) {
    std::string rest;
    if (keyword(line, "Ks", rest)) {
        p.specular = mtlValue(rest, where, "Ks", 0, 1, "a reflectance in [0, 1]");
    } else if (keyword(line, "Ns", rest)) {
        const float ns = mtlValue(rest, where, "Ns", 0, std::numeric_limits<double>::max(),
                                  "a specular exponent >= 0");
        if (!p.roughness || !p.roughnessFromPr)
            p.roughness = 1.f - std::sqrt(std::min(ns, 1000.f) / 1000.f);
    } else if (keyword(line, "Pr", rest)) {
        p.roughness = mtlValue(rest, where, "Pr", 0, 1, "a roughness in [0, 1]");
        p.roughnessFromPr = true;
    } else if (keyword(line, "Pm", rest)) {
        p.metallic = mtlValue(rest, where, "Pm", 0, 1, "a metallic in [0, 1]");
    } else if (keyword(line, "Ni", rest)) {
        p.ior = mtlValue(rest, where, "Ni", 1, 1e6, "an index of refraction in [1, 1e6]");
    } else if (keyword(line, "d", rest)) {
        p.transmission = 1.f - mtlValue(rest, where, "d", 0, 1, "a dissolve in [0, 1]");
    } else if (keyword(line, "Tr", rest)) {
        p.transmission = mtlValue(rest, where, "Tr", 0, 1, "a transparency in [0, 1]");
    }
}

// What Assimp 5.2 does with an OBJ's materials without a word, checked here first:
// - a `mtllib` it cannot open (nor its fallback, the .obj's name with .mtl) leaves every face
//   grey; here it is an error naming the line;
// - `usemtl` of a name no .mtl defines gets a new grey material: an error when the file has
//   .mtl files (a typo), a note when it has none (a bare mesh with group names);
// - `map_Kd` (`map_Ke`) options other than -clamp (scale, offset, boost, range...) are parsed and
// dropped:
//   an error naming the option, since the texture would be placed or toned differently.
// Returns the .mtl files read, so that no output may replace them.
std::vector<std::string> checkObjMaterials(const std::string& path, std::vector<std::string>& notes,
                                           std::map<std::string, MtlParameters>& parameters) {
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
            notes.push_back(where + ": no such file; read " + fallback.string() +
                            " instead (Assimp's fallback)");
            lib = fallback;
        }
        const std::string mtl = lib.lexically_normal().string();
        libs.push_back(mtl);
        std::ifstream m(mtl, std::ios::binary);
        if (!m) throw InputError(mtl + ": cannot open for reading (" + where + ")");
        std::string mline;
        MtlParameters* current = nullptr;
        for (size_t mNo = 1; std::getline(m, mline); ++mNo) {
            if (keyword(mline, "newmtl", rest)) {
                defined.insert(rest);
                current = &parameters[rest];
                continue;
            }
            if (current) readMtlParameter(mline, mtl + ":" + std::to_string(mNo), *current);
            const char* mapKey = keyword(mline, "map_Kd", rest)   ? "map_Kd"
                                 : keyword(mline, "map_Ke", rest) ? "map_Ke"
                                                                  : nullptr;
            if (!mapKey) continue;
            std::istringstream tokens(rest);
            for (std::string tok; tokens >> tok && tok.size() > 1 && tok[0] == '-';) {
                std::string arg;
                if ((tok == "-clamp" || tok == "-blendu" || tok == "-blendv") && (tokens >> arg))
                    continue;
                throw InputError(mtl + ":" + std::to_string(mNo) + ": " + mapKey + " option '" +
                                 tok +
                                 "' is not supported (vdb_bake reads -clamp, -blendu and -blendv); "
                                 "put a scale or offset into the mesh's texture coordinates");
            }
        }
    }
    for (const auto& [lineNo, name] : used)
        if (!defined.count(name)) {
            const std::string where =
                path + ":" + std::to_string(lineNo) + ": usemtl '" + name + "'";
            if (!libs.empty())
                throw InputError(where + ": no material of that name in " + libs.front() +
                                 (libs.size() > 1 ? " or the other .mtl files" : ""));
            notes.push_back(where +
                            ": the file names no .mtl, so its faces get the default grey material");
            break;  // one note for the file
        }
    return libs;
}

Scene importMesh(const std::string& path, const glm::dmat4& transform) {
    checkReadable(path);
    if (!isMeshExtension(path))
        throw InputError(
            path + ": unsupported format '" + lowerExtension(path) +
            (lowerExtension(path) == ".json"
                 ? "' for a mesh (a .json scene is not a mesh of another scene; meshes: "
                   ".obj, .ply, .gltf, .glb)"
                 : "' (supported: .obj, .ply, .gltf, .glb, .json)"));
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
    std::vector<GltfImage> gltfImages, gltfMrImages, gltfEmissiveImages;
    std::string gltfForAssimp;
    if (isGltf) {
        readGltfLightsAndCameras(path, transform, gltfLights);  // parses the JSON strictly first
        const nlohmann::json j = nlohmann::json::parse(gltfJsonText(path), nullptr, false);
        gltfImages = gltfTextureImages(path, j, "baseColorTexture");
        gltfMrImages = gltfTextureImages(path, j, "metallicRoughnessTexture");
        gltfEmissiveImages = gltfTextureImages(path, j, "emissiveTexture");
        gltfForAssimp = gltfWithoutLightsAndCameras(path, j);
    }
    std::vector<std::string> objNotes, mtlFiles;
    std::map<std::string, MtlParameters> mtlParameters;
    if (!isGltf) mtlFiles = checkObjMaterials(path, objNotes, mtlParameters);
    Assimp::Importer importer;
    keepOnlyObjAndGltf(importer);
    if (!gltfForAssimp.empty())
        importer.SetIOHandler(new ReplacedFileIOSystem(path, std::move(gltfForAssimp)));
    // Keep points and lines out of the mesh list; we only want triangles.
    importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                                aiPrimitiveType_POINT | aiPrimitiveType_LINE);
    const unsigned flags = aiProcess_Triangulate | aiProcess_PreTransformVertices |
                           aiProcess_SortByPType | aiProcess_ValidateDataStructure;
    const aiScene* as = nullptr;
    LightmapTags lightmapTags;
    {
        AssimpWarnings warnings(isGltf);
        if (isGltf) {
            // ReadFile(path, flags) in two halves, the lightmap meshes tagged between them.
            as = importer.ReadFile(path, aiProcess_ValidateDataStructure);
            if (as) {
                lightmapTags = tagLightmapMeshes(*const_cast<aiScene*>(as));
                as = importer.ApplyPostProcessing(flags &
                                                  ~unsigned(aiProcess_ValidateDataStructure));
            }
        } else {
            as = importer.ReadFile(path, flags);
        }
        // Assimp's glTF importer drops a triangle with an index past its vertices and only logs
        // it; OBJ and PLY refuse such a face, and so does a glTF here.
        if (as && warnings.said("out-of-range indices"))
            throw InputError(path +
                             ": a triangle's index is past the vertices of its mesh (Assimp: " +
                             warnings.first("out-of-range indices") + ")");
    }
    if (!as) {
        std::string why = importer.GetErrorString();
        why = conciseMessage(why);
        if (why.empty()) why = "unknown import error";
        throw InputError(path + ": cannot import: " + why);
    }
    // Assimp flags a scene without meshes incomplete; a glTF's JSON was checked strictly above,
    // so there that means a legal file with nothing to bake (the add-on on an empty scene).
    if ((as->mFlags & AI_SCENE_FLAGS_INCOMPLETE) && isGltf && as->mNumMeshes == 0)
        throw InputError(path + ": scene has no triangles (the glTF holds no meshes)");
    if (as->mFlags & AI_SCENE_FLAGS_INCOMPLETE)
        throw InputError(path + ": file is incomplete or malformed");

    Scene scene;
    scene.sourcePath = path;
    scene.inputFiles.push_back(path);
    scene.inputFiles.insert(scene.inputFiles.end(), mtlFiles.begin(), mtlFiles.end());
    // A glTF's external buffers (.bin), found by readGltfLightsAndCameras.
    scene.inputFiles.insert(scene.inputFiles.end(), gltfLights.inputFiles.begin(),
                            gltfLights.inputFiles.end());
    scene.importNotes = std::move(objNotes);
    std::vector<unsigned> uvSet;           // per material: the UV set its texture reads
    std::set<unsigned> unreadEmissionMap;  // materials whose emission map has a zero factor
    for (unsigned i = 0; i < as->mNumMaterials; ++i) {
        scene.materials.push_back(convertMaterial(as->mMaterials[i], isGltf));
        const auto mtl = mtlParameters.find(scene.materials.back().name);
        if (mtl != mtlParameters.end()) {
            Material& m = scene.materials.back();
            const MtlParameters& p = mtl->second;
            m.specular = p.specular.value_or(m.specular);
            m.roughness = p.roughness.value_or(m.roughness);
            m.metallic = p.metallic.value_or(m.metallic);
            m.ior = p.ior.value_or(m.ior);
            m.transmission = p.transmission.value_or(m.transmission);
        }
        validateMaterial(path, scene.materials.back());
        uvSet.push_back(0);
        Material& m = scene.materials.back();
        m.albedoTexture = convertTexture(path, as, as->mMaterials[i], m.name, isGltf, uvSet.back(),
                                         i < gltfImages.size() ? &gltfImages[i] : nullptr);
        // The emission map (glTF emissiveTexture, MTL map_Ke) on the same UV set as the others;
        // under a zero emission factor it cannot emit, and is not opened (a note says so).
        unsigned emissionSet = 0;
        if (!m.isEmissive()) {
            if (as->mMaterials[i]->GetTextureCount(aiTextureType_EMISSIVE) > 0)
                unreadEmissionMap.insert(i);
        } else {
            m.emissionTexture =
                convertTexture(path, as, as->mMaterials[i], m.name, isGltf, emissionSet,
                               i < gltfEmissiveImages.size() ? &gltfEmissiveImages[i] : nullptr,
                               TextureSlot::Emission);
        }
        if (m.hasEmissionMap()) {
            if (m.isTextured() && emissionSet != uvSet.back())
                throw InputError(
                    path + ": material '" + m.name +
                    "': " + (isGltf ? "emissiveTexture" : "map_Ke") + " reads texCoord " +
                    std::to_string(emissionSet) + " but " +
                    (isGltf ? "baseColorTexture" : "map_Kd") + " reads texCoord " +
                    std::to_string(uvSet.back()) +
                    "; vdb_bake keeps one UV set per material, so both must read the same");
            if (!m.isTextured()) uvSet.back() = emissionSet;
        }
    }
    std::vector<std::string> materialNotes;
    const auto noteUnreadEmissionMaps = [&] {  // after KHR_materials_emissive_strength
        for (size_t i = 0; i < scene.materials.size(); ++i) {
            const Material& m = scene.materials[i];
            if ((!m.emissionTexture.empty() || unreadEmissionMap.count(unsigned(i))) &&
                !m.isEmissive())
                materialNotes.push_back(path + ": material '" + m.name + "': its " +
                                        (isGltf ? "emissiveTexture" : "map_Ke") +
                                        " is not read: the emission factor (" +
                                        (isGltf ? "emissiveFactor" : "Ke") + ") is 0");
        }
    };
    if (isGltf) {
        const std::vector<GltfMaterialParameters> params = gltfMaterialParameters(path);
        for (size_t i = 0; i < params.size() && i < scene.materials.size(); ++i) {
            const GltfMaterialParameters& p = params[i];
            Material& m = scene.materials[i];
            m.emission *= p.emissiveStrength;
            m.metallic = p.metallic;
            m.roughness = p.roughness;
            m.specular = p.specular;
            m.ior = p.ior;
            m.transmission = p.transmission;  // each range-checked as it was read
            unsigned mrSet = 0;
            m.metallicRoughnessTexture =
                convertTexture(path, as, as->mMaterials[i], m.name, isGltf, mrSet,
                               i < gltfMrImages.size() ? &gltfMrImages[i] : nullptr,
                               TextureSlot::MetallicRoughness);
            // The scene keeps one UV set per triangle, so every texture must read the same one.
            if (m.hasMetallicRoughnessMap()) {
                if ((m.isTextured() || m.hasEmissionMap()) && mrSet != uvSet[i])
                    throw InputError(
                        path + ": material '" + m.name +
                        "': metallicRoughnessTexture reads texCoord " + std::to_string(mrSet) +
                        " but " + (m.isTextured() ? "baseColorTexture" : "emissiveTexture") +
                        " reads texCoord " + std::to_string(uvSet[i]) +
                        "; vdb_bake keeps one UV set per material, so both must read the same");
                if (!m.isTextured() && !m.hasEmissionMap()) uvSet[i] = mrSet;
            }
            for (const std::string& key : p.unread)
                materialNotes.push_back(path + ": material '" + m.name + "': its " + key +
                                        " is not read (the factor is used)");
        }
    }
    noteUnreadEmissionMaps();
    if (!isGltf)
        scene.importNotes.insert(scene.importNotes.end(), materialNotes.begin(),
                                 materialNotes.end());
    if (scene.materials.empty()) scene.materials.push_back(Material{"default"});
    if (isGltf) {
        scene.metersPerUnit = 1.0;  // glTF is in metres
        scene.pointLights = std::move(gltfLights.pointLights);
        scene.spotLights = std::move(gltfLights.spotLights);
        scene.directionalLights = std::move(gltfLights.directionalLights);
        scene.cameras = std::move(gltfLights.cameras);
        scene.importNotes = std::move(gltfLights.importNotes);
        scene.importNotes.insert(scene.importNotes.end(), materialNotes.begin(),
                                 materialNotes.end());
    } else if (as->mNumLights > 0) {
        const aiLight* l = as->mLights[0];
        const char* type = l->mType == aiLightSource_AREA      ? "area"
                           : l->mType == aiLightSource_AMBIENT ? "ambient"
                                                               : "punctual";
        throw InputError(path + ": light '" + std::string(l->mName.C_Str()) + "' (" + type +
                         "): vdb_bake reads lights from glTF files and JSON scenes only");
    }

    std::map<uint32_t, uint32_t> objectOfNode;  // lightmap tags' node -> Scene::lightmapObjects
    std::vector<unsigned> copiesSeen(lightmapTags.vertexCount.size(), 0);
    for (unsigned mi = 0; mi < as->mNumMeshes; ++mi) {
        const aiMesh* mesh = as->mMeshes[mi];
        if (!(mesh->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
        std::vector<glm::dvec3> vertices(mesh->mNumVertices);
        for (unsigned v = 0; v < mesh->mNumVertices; ++v)
            vertices[v] =
                glm::dvec3(mesh->mVertices[v].x, mesh->mVertices[v].y, mesh->mVertices[v].z);
        std::vector<std::array<uint32_t, 3>> triangles;
        for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
            const aiFace& face = mesh->mFaces[f];
            if (face.mNumIndices != 3) continue;
            for (int k = 0; k < 3; ++k)
                if (face.mIndices[k] >= mesh->mNumVertices)
                    throw InputError(path + ": face " + std::to_string(f + 1) +
                                     " references vertex " + std::to_string(face.mIndices[k] + 1) +
                                     " of " + std::to_string(mesh->mNumVertices));
            triangles.push_back({face.mIndices[0], face.mIndices[1], face.mIndices[2]});
        }
        const uint32_t mat =
            mesh->mMaterialIndex < scene.materials.size() ? mesh->mMaterialIndex : 0;
        const Material& material = scene.materials[mat];
        const unsigned set = mat < uvSet.size() ? uvSet[mat] : 0;
        if (material.readsUVs() &&
            (set >= AI_MAX_NUMBER_OF_TEXTURECOORDS || !mesh->HasTextureCoords(set)))
            throw InputError(
                path + ": mesh '" + mesh->mName.C_Str() + "' has no texture coordinates" +
                (set ? " (set " + std::to_string(set) + ")" : std::string()) + " for the texture " +
                (material.isTextured()                ? material.albedoTexture.file
                 : material.hasMetallicRoughnessMap() ? material.metallicRoughnessTexture.file
                                                      : material.emissionTexture.file) +
                " of material '" + material.name + "'");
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
        // The second UV set is a lightmap's unless a texture reads it.
        std::optional<VertexLightmap> lightmap;
        if (lightmapTags.any && mesh->HasTextureCoords(1)) {
            if (material.readsUVs() && set == 1)
                scene.importNotes.push_back(
                    path + ": mesh '" + mesh->mName.C_Str() + "': its second UV set is read by " +
                    "material '" + material.name + "''s texture, so it is not a lightmap's");
            else
                lightmap = readLightmapTags(*mesh, lightmapTags, scene, objectOfNode, copiesSeen);
        }
        appendMesh(scene, path, vertices, triangles, mat, transform, vertexCounter,
                   uvs.empty() ? nullptr : &uvs, lightmap ? &*lightmap : nullptr);
    }
    return scene;
}

Scene loadScene(const std::string& path, const TextureBudgetCheck& beforeTextures) {
    checkReadable(path);
    Scene scene;
    if (lowerExtension(path) == ".json")
        scene = loadSceneJson(path);
    else
        scene = importMesh(path);
    scene.sourcePath = path;
    if (lowerExtension(path) == ".json") scene.inputFiles.insert(scene.inputFiles.begin(), path);
    if (scene.triangles.empty()) {
        std::string why =
            scene.skippedDegenerate
                ? " (all " + std::to_string(scene.skippedDegenerate) + " triangles are degenerate)"
                : "";
        throw InputError(path + ": scene has no triangles" + why);
    }
    checkSceneLimits(scene);
    openSceneTextures(scene, beforeTextures);
    return scene;
}

}  // namespace vdb_bake
